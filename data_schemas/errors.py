"""One exception base for the whole toolkit, subclassed per concern.

It lives here because `data_schemas` depends on nothing of ours; `scenevggt.errors` re-exports it.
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
