"""Exceptions by concern, all under `ScenevggtError` so the CLI catches one type."""

from data_schemas.errors import ContractError, McapFormatError, OutputError, ScenevggtError


class ConfigError(ScenevggtError):
    """A pipeline configuration (TOML or flags) is invalid."""


class InputError(ScenevggtError):
    """A dataset folder or file given to a converter is missing or malformed."""


class ModelError(ScenevggtError):
    """The geometry model cannot be built or run."""


class CheckpointError(ModelError):
    """Weights are missing, unreadable, or do not fit the model."""


class PipelineError(ScenevggtError):
    """The pipeline was fed something it cannot process."""


__all__ = ["CheckpointError", "ConfigError", "ContractError", "InputError", "McapFormatError", "ModelError",
           "OutputError", "PipelineError", "ScenevggtError"]
