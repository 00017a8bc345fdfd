"""The toolkit's exceptions, re-exported where `scenevggt` code has always imported them.

They are defined in `data_schemas.errors` (the ground floor), so that `converters`, `recorders` and
`data_schemas` raise them without importing `scenevggt`.
"""

from data_schemas.errors import (CheckpointError, ConfigError, ContractError, InputError, McapFormatError,
                                 ModelError, OutputError, PipelineError, ScenevggtError)

__all__ = ["CheckpointError", "ConfigError", "ContractError", "InputError", "McapFormatError", "ModelError",
           "OutputError", "PipelineError", "ScenevggtError"]
