"""The keys of the `recording` metadata record, defined once.

Every converter and recorder describes its output with these keys, and `info` / replay read them back,
so nobody spells a key string twice. Values are strings (MCAP metadata is str -> str). Nothing here may
depend on the wall clock or on absolute paths: converting the same input twice gives the same bytes.
"""

from __future__ import annotations

from .errors import ContractError

# --- what the recording is --------------------------------------------------------------------------
SOURCE_FORMAT = "source_format"  # e.g. "tum_rgbd", "7scenes", "stray", "record3d", "rosbag", "synthetic", "live"
DATASET = "dataset"  # e.g. "TUM RGB-D", "Microsoft 7-Scenes"
SEQUENCE = "sequence"  # e.g. "freiburg1_xyz", "redkitchen/seq-01"
SOURCE_NAME = "source_name"  # basename of the input (never an absolute path)
CONVERTER = "converter"  # module that wrote the file, e.g. "converters.tum"
CONVERTER_VERSION = "converter_version"
CONTRACT_VERSION = "contract_version"

# --- how to read its data ---------------------------------------------------------------------------
DEPTH_UNITS = "depth_units"  # DEPTH_UNITS_METRES | DEPTH_UNITS_MILLIMETRES | DEPTH_UNITS_NONE
DEPTH_ENCODING = "depth_encoding"  # "32FC1" | "16UC1" | "" (no depth)
DEPTH_INVALID = "depth_invalid"  # how an invalid depth pixel is stored, e.g. "0"
DEPTH_REGISTERED = "depth_registered"  # "true" when depth shares the colour image's pixel grid
CAMERA_MODEL = "camera_model"  # name of the intrinsics set, e.g. "tum_fr1", "7scenes_default", "user"
DISTORTION_MODEL = "distortion_model"  # "plumb_bob" etc., as in the calibration messages
TIME_SOURCE = "time_source"  # TIME_SOURCE_RECORDED | TIME_SOURCE_SYNTHESISED
TIME_SYNTHESIS = "time_synthesis"  # how synthesised stamps were made, e.g. "frame_index / 30 Hz from 0"
ASSOCIATION_MAX_DT_S = "association_max_dt_s"  # colour-depth pairing tolerance the converter used
UNPAIRED_COLOR = "unpaired_color"  # "kept" (colour-only frames) | "dropped"
# The colour camera's rolling-shutter readout, first row to last, in seconds ("0": a global shutter). Absent:
# not known, read as a global shutter. The rgbd backend undoes the shear it causes in fast turns.
COLOR_READOUT_S = "color_readout_s"
MAX_READOUT_S = 0.2  # a readout beyond this is not a camera's (milliseconds written as seconds, most likely)
HAS_GROUNDTRUTH = "has_groundtruth"  # "true" | "false"
HAS_IMU = "has_imu"  # "true" | "false"
COLOR_FRAMES = "color_frames"
DEPTH_FRAMES = "depth_frames"
PAIRED_FRAMES = "paired_frames"
NOTES = "notes"  # free text, "; "-separated

DEPTH_UNITS_METRES = "metres"
DEPTH_UNITS_MILLIMETRES = "millimetres"
DEPTH_UNITS_NONE = "none"
TIME_SOURCE_RECORDED = "recorded"
TIME_SOURCE_SYNTHESISED = "synthesised"

REQUIRED_KEYS = (SOURCE_FORMAT, DATASET, SEQUENCE, CONVERTER, CONVERTER_VERSION, CONTRACT_VERSION, DEPTH_UNITS,
                 CAMERA_MODEL, TIME_SOURCE)
KNOWN_KEYS = REQUIRED_KEYS + (SOURCE_NAME, DEPTH_ENCODING, DEPTH_INVALID, DEPTH_REGISTERED, DISTORTION_MODEL,
                              TIME_SYNTHESIS, ASSOCIATION_MAX_DT_S, UNPAIRED_COLOR, COLOR_READOUT_S, HAS_GROUNDTRUTH, HAS_IMU,
                              COLOR_FRAMES, DEPTH_FRAMES, PAIRED_FRAMES, NOTES)


def _text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def recording_metadata(**values: object) -> dict[str, str]:
    """The `recording` metadata dict, checked: every required key present, no unknown key.

    Call with the constants' values as keywords, e.g. `recording_metadata(**{SOURCE_FORMAT: "tum_rgbd", ...})`.
    Booleans become "true"/"false"; the contract version is filled in when absent.
    """
    from . import CONTRACT_VERSION as version

    out = {k: _text(v) for k, v in values.items() if v is not None}
    out.setdefault(CONTRACT_VERSION, version)
    unknown = sorted(set(out) - set(KNOWN_KEYS))
    if unknown:
        raise ContractError(f"unknown recording metadata key(s) {unknown} (add them to data_schemas/metadata.py)")
    missing = [k for k in REQUIRED_KEYS if k not in out]
    if missing:
        raise ContractError(f"recording metadata lacks required key(s) {missing}")
    return dict(sorted(out.items()))


def missing_keys(metadata: dict[str, str]) -> list[str]:
    """Required keys a file's `recording` record lacks (files from other writers lack them all)."""
    return [k for k in REQUIRED_KEYS if k not in metadata]
