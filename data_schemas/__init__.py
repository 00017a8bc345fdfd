"""The MCAP contract: topic names, schemas, and encode/decode of every message we write or read."""

from .errors import ContractError, McapFormatError, OutputError, ScenevggtError
from .frames import FrameSource
from .reader import McapFile
from .records import CameraIntrinsics, ChangeEvent, Frame, ImuSample, ObjectState, SeatAnswer
from .writer import McapWriter

CONTRACT_VERSION = "1"

__all__ = ["CONTRACT_VERSION", "CameraIntrinsics", "ChangeEvent", "ContractError", "Frame", "FrameSource",
           "ImuSample", "McapFile", "McapFormatError", "McapWriter", "ObjectState", "OutputError", "ScenevggtError",
           "SeatAnswer"]
