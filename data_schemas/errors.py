"""One exception base for the whole toolkit, subclassed per concern.

They live here, on the ground floor, because `data_schemas` depends on nothing of ours: converters,
recorders and the pipeline all raise them without importing `scenevggt` (which re-exports them).
The CLI catches `ScenevggtError` once and prints its message as one line, without a traceback.
"""


class ScenevggtError(Exception):
    """A user-facing error: the message names the file and the problem."""


class McapFormatError(ScenevggtError):
    """A file is not a readable MCAP (not MCAP at all, truncated, corrupt)."""


class ContractError(ScenevggtError):
    """An MCAP is readable but does not hold what the contract needs (a channel, a field)."""


class OutputError(ScenevggtError):
    """The output cannot be written (exists without --force, unwritable folder)."""


class InputError(ScenevggtError):
    """A dataset folder or file given to a converter is missing or malformed."""


class ConfigError(ScenevggtError):
    """A pipeline configuration (TOML or flags) is invalid."""


class ModelError(ScenevggtError):
    """The geometry model cannot be built or run."""


class CheckpointError(ModelError):
    """Weights are missing, unreadable, or do not fit the model."""


class PipelineError(ScenevggtError):
    """The pipeline was fed something it cannot process."""
