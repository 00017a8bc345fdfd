"""Reading a Record3D `.r3d` file: a zip with `metadata` (JSON) and `rgbd/<i>.jpg|.depth|.conf` per frame.

- `K`: 9 floats, column-major (so `reshape(3, 3).T`), for the RGB image of size `w` x `h`.
- `poses`: one `[qx, qy, qz, qw, tx, ty, tz]` per frame, camera-to-world, ARKit (OpenGL) camera axes.
- `.depth`: LZFSE-compressed float32 metres, `dh` x `dw` values row by row (the orientation the file stores,
  portrait on LiDAR iPhones: 192 wide, 256 high); `.conf`: LZFSE-compressed uint8 0/1/2, same size.
- `fps`; newer files may also carry `frameTimestamps` (uptime seconds per frame), used when present.
Members are read one at a time, each capped by what the metadata implies it can hold (a zip bomb, a member
far larger than its image, is refused from its header before any of it is inflated): memory stays bounded
whatever the file holds.
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from data_schemas.errors import InputError

REQUIRED_KEYS = ("K", "w", "h", "dw", "dh", "poses")
_FRAME = re.compile(r"^rgbd/(\d+)\.jpg$")
METADATA_MAX_BYTES = 64 * 1024 * 1024  # JSON with K and one pose per frame: ~400k frames
_MAX_SIDE = 16384  # pixels; phone cameras are far below, and the member caps follow from the sizes
_SLACK_BYTES = 1024 * 1024  # headers and incompressible worst cases above a member's raw payload


@dataclass(frozen=True)
class R3DMetadata:
    K: np.ndarray  # 3x3 row-major, for the RGB image
    width: int
    height: int
    depth_width: int
    depth_height: int
    fps: float | None
    poses: np.ndarray  # N x 7: qx, qy, qz, qw, tx, ty, tz (ARKit camera axes)
    timestamps_s: list | None  # per-frame uptime seconds, when the file has them
    extra: dict  # other keys, kept for the notes (cameraType, ...)


class R3DArchive:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"{self.path}: no such file")
        try:
            self._zip = zipfile.ZipFile(self.path)
        except (zipfile.BadZipFile, OSError) as exc:
            raise InputError(f"{self.path}: not a Record3D .r3d file (not a zip archive: {exc})") from None
        names = set(self._zip.namelist())
        if "metadata" not in names:
            self._zip.close()
            raise InputError(f"{self.path}: zip archive without a 'metadata' entry: not a Record3D .r3d file")
        self.metadata = self._read_metadata()
        self.frames = sorted(int(m.group(1)) for m in map(_FRAME.match, names) if m)
        if not self.frames:
            self._zip.close()
            raise InputError(f"{self.path}: no rgbd/<i>.jpg frames in the archive")
        self._names = names

    def _read_metadata(self) -> R3DMetadata:
        where = f"{self.path}: metadata"
        try:
            meta = json.loads(self.read("metadata", METADATA_MAX_BYTES))
        except (ValueError, UnicodeDecodeError) as exc:
            raise InputError(f"{where}: not valid JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise InputError(f"{where}: not a JSON object")
        missing = [k for k in REQUIRED_KEYS if k not in meta]
        if missing:
            raise InputError(f"{where}: missing key(s) {', '.join(missing)} (has {', '.join(sorted(meta)) or 'none'})")
        try:
            K = np.asarray(meta["K"], dtype=np.float64).reshape(3, 3).T  # stored column-major
            width, height, dw, dh = (int(meta[k]) for k in ("w", "h", "dw", "dh"))
            poses = np.asarray(meta["poses"], dtype=np.float64)
            fps = float(meta["fps"]) if meta.get("fps") else None
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: malformed K / w / h / dw / dh / poses / fps ({exc})") from None
        if poses.ndim != 2 or poses.shape[1] != 7:
            raise InputError(f"{where}: poses have shape {poses.shape}, expected N x 7 (qx qy qz qw tx ty tz)")
        if min(width, height, dw, dh) <= 0 or not (K[0, 0] > 0 and K[1, 1] > 0):
            raise InputError(f"{where}: non-positive image size or focal length")
        if not np.all(np.isfinite(K)):
            raise InputError(f"{where}: K has NaN or infinite values")
        if fps is not None and not (math.isfinite(fps) and fps > 0):
            raise InputError(f"{where}: fps must be a finite number > 0, got {fps}")
        if max(width, height, dw, dh) > _MAX_SIDE:
            raise InputError(f"{where}: image size {width}x{height} / depth {dw}x{dh} above {_MAX_SIDE} pixels a side")
        stamps = meta.get("frameTimestamps")
        if stamps is not None and not isinstance(stamps, list):
            raise InputError(f"{where}: frameTimestamps is not a list")
        extra = {k: v for k, v in meta.items() if k not in REQUIRED_KEYS + ("fps", "frameTimestamps", "initPose")}
        return R3DMetadata(K, width, height, dw, dh, fps, poses, stamps, extra)

    def has(self, name: str) -> bool:
        return name in self._names

    def read(self, name: str, max_bytes: int) -> bytes:
        """One member, refused when its header declares more than `max_bytes` and read no further than that."""
        try:
            info = self._zip.getinfo(name)
            if info.file_size > max_bytes:
                raise InputError(f"{self.path}: {name} declares {info.file_size} bytes, more than the "
                                 f"{max_bytes} its kind can hold here (a damaged or malicious archive)")
            with self._zip.open(info) as member:
                data = member.read(max_bytes + 1)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, KeyError, NotImplementedError, RuntimeError,
                EOFError, ValueError) as exc:  # also a bad CRC, encryption, an unknown compression method
            raise InputError(f"{self.path}: cannot read {name} ({exc})") from None
        if len(data) > max_bytes:
            raise InputError(f"{self.path}: {name} holds more than {max_bytes} bytes")
        return data

    def _lzfse(self, name: str, dtype, count: int) -> np.ndarray:
        import lzfse

        try:
            raw = lzfse.decompress(self.read(name, count * np.dtype(dtype).itemsize + _SLACK_BYTES))
        except lzfse.error as exc:
            detail = str(exc) or "the decoder rejects it"
            raise InputError(f"{self.path}: {name} is not LZFSE-compressed data ({detail})") from None
        itemsize = np.dtype(dtype).itemsize
        if len(raw) != count * itemsize:
            m = self.metadata
            raise InputError(f"{self.path}: {name} holds {len(raw) // itemsize} values, expected "
                             f"{m.depth_width} x {m.depth_height} = {count} (dw x dh)")
        return np.frombuffer(raw, dtype=dtype).reshape(self.metadata.depth_height, self.metadata.depth_width).copy()

    def depth(self, index: int) -> np.ndarray | None:
        """float32 metres (dh, dw), as stored; None when the frame has no depth member."""
        name = f"rgbd/{index}.depth"
        if not self.has(name):
            return None
        m = self.metadata
        return self._lzfse(name, "<f4", m.depth_width * m.depth_height).astype(np.float32)

    def confidence(self, index: int) -> np.ndarray | None:
        name = f"rgbd/{index}.conf"
        if not self.has(name):
            return None
        m = self.metadata
        conf = self._lzfse(name, np.uint8, m.depth_width * m.depth_height)
        if conf.size and int(conf.max()) > 2:
            raise InputError(f"{self.path}: {name} has values up to {int(conf.max())}; ARKit confidence is 0, 1 or 2")
        return conf

    def color(self, index: int) -> bytes:
        m = self.metadata
        return self.read(f"rgbd/{index}.jpg", m.width * m.height * 3 + _SLACK_BYTES)

    def close(self) -> None:
        self._zip.close()
