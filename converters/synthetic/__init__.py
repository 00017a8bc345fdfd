"""The built-in synthetic assistive scene: a textured room with six chairs, people and bags, and a scripted change.

The sample `scenevggt demo` runs on and the ground truth of the pipeline tests. A hand-held camera
(30 Hz, 1.5 m high, OpenCV axes, world z up) looks at a 2x3 block of chairs, turns to a table so the
chairs are out of view for a few seconds, and comes back. While it looks away, the person on chair 1
leaves and the backpack moves from chair 3 to chair 4 (script.py has the timeline). Rendered with
Open3D ray casting on the CPU: colour, z-depth in metres, per-pixel instance ids; deterministic from
the seed (same config -> byte-identical MCAP).

Objects (instance id: COCO class): 1-6 chair (1-3 front row left to right as seen from the start,
4-6 back row), 7 person (on chair 1, leaves), 8 person (on chair 5), 9 backpack (chair 3 -> chair 4;
keeps its id), 10 handbag (chair 6), 11 dining table, 12 laptop (on the table). Id 0 = walls, floor,
ceiling. Seats before the changes: free 2, 4; after: free 1, 2, 3.

Sensor model (`SynthConfig(sensor="kinect")`, the `synth` command's default): a hand-held Kinect-like
camera (kinect_depth.py, sensor_timing.py, colour_camera.py, the hand-held extras of path.py); masks
(`masks="noisy"`, the command's default): a real instance segmenter's faults (mask_noise.py). The
dataclass defaults are the ideal scene. The README's "sensor model" section lists every effect.

Ground-truth semantics (GT_OBJECTS, GT_EVENTS, GT_SEATS, INSTANCE_CLASSES): see groundtruth.py; the
class table lists the objects present at a time and is written at frame 0 and when it changes.

Public API: `SynthConfig`, `iter_synthetic_frames(config)` (pure, no I/O), `SyntheticScene(config).view(i)`
(one frame alone), `generate_synthetic_mcap(path,
config, force=False)` and `generate_synthetic_tum(folder, config, force=False)` (both return a
`ConversionReport`).
"""

from .config import SCENE_VERSION, SynthConfig, SynthConfigError
from .generate import SynthFrame, SyntheticScene, View, colour_intrinsics, depth_intrinsics, iter_synthetic_frames
from .write_mcap import generate_synthetic_mcap
from .write_tum import generate_synthetic_tum

__all__ = ["SCENE_VERSION", "SynthConfig", "SynthConfigError", "SynthFrame", "SyntheticScene", "View", "colour_intrinsics", "depth_intrinsics",
           "generate_synthetic_mcap", "generate_synthetic_tum", "iter_synthetic_frames"]
