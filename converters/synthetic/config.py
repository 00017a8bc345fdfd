"""What a synthetic recording is made of: one frozen dataclass, validated once, so every module agrees."""

from __future__ import annotations

from dataclasses import dataclass

from data_schemas.errors import ScenevggtError

SCENE_VERSION = "1"
FPS = 30
DEFAULT_FRAMES = 300  # 10 s: the whole story (look at the chairs, turn away, change, come back)
PHONE_DEPTH_SIZE = (256, 192)  # ARKit LiDAR depth-map size
EPOCH_NS = 1_700_000_000_000_000_000  # first frame's time: fixed so runs are byte-identical
PHONE_DEPTH_NOISE = 0.01  # relative depth noise (sigma = S * z) used by --phone-depth unless given
SENSORS = ("kinect", "ideal")  # kinect: the hand-held Kinect-like sensor model (sensor_model.py); ideal: perfect
MASKS = ("noisy", "exact")  # noisy: a real instance segmenter's faults (mask_noise.py); exact: ground truth
REALISTIC = {"sensor": "kinect", "masks": "noisy"}  # what `scenevggt synth`, the demo and CI use by default


class SynthConfigError(ScenevggtError):
    """The synthetic scene was asked for something it cannot make (bad frame count, size, noise)."""


@dataclass(frozen=True)
class SynthConfig:
    """Options of `scenevggt synth`. `depth_noise=None` means: 0 for a clean depth, PHONE_DEPTH_NOISE for phone depth.

    The dataclass defaults are the ideal scene (sensor="ideal", masks="exact"), so a test of one stage does
    not inherit another stage's faults; the `synth` command, the demo and the regression suite default to
    REALISTIC (sensor="kinect", masks="noisy").
    """

    seed: int = 0
    frames: int = DEFAULT_FRAMES
    width: int = 640
    height: int = 480
    phone_depth: bool = False
    depth_width: int = PHONE_DEPTH_SIZE[0]
    depth_height: int = PHONE_DEPTH_SIZE[1]
    depth_noise: float | None = None
    image_noise: float = 0.0  # Gaussian sigma in 8-bit grey levels
    fps: int = FPS
    sensor: str = "ideal"  # one of SENSORS
    masks: str = "exact"  # one of MASKS
    drop_unpaired: bool = False  # do not write colour frames that have no depth (as `convert tum --drop-unpaired`)

    def __post_init__(self) -> None:
        if int(self.frames) < 1:
            raise SynthConfigError(f"--frames must be at least 1 (got {self.frames})")
        for name in ("width", "height", "depth_width", "depth_height"):
            value = getattr(self, name)
            if not 16 <= int(value) <= 4096:
                raise SynthConfigError(f"{name} must be between 16 and 4096 pixels (got {value})")
        if self.depth_noise is not None and not 0 <= self.depth_noise <= 1:
            raise SynthConfigError(f"--depth-noise is a relative sigma between 0 and 1 (got {self.depth_noise})")
        if not 0 <= self.image_noise <= 100:
            raise SynthConfigError(f"--image-noise is a sigma in grey levels between 0 and 100 (got {self.image_noise})")
        if self.seed < 0:
            raise SynthConfigError(f"--seed must be non-negative (got {self.seed})")
        if not 1 <= self.fps <= 1000:
            raise SynthConfigError(f"fps must be between 1 and 1000 (got {self.fps})")
        if self.sensor not in SENSORS:
            raise SynthConfigError(f"--sensor must be one of {', '.join(SENSORS)} (got {self.sensor!r})")
        if self.masks not in MASKS:
            raise SynthConfigError(f"--masks must be one of {', '.join(MASKS)} (got {self.masks!r})")

    @property
    def realistic_sensor(self) -> bool:
        return self.sensor == "kinect"

    @property
    def effective_depth_noise(self) -> float:
        if self.depth_noise is not None:
            return float(self.depth_noise)
        return PHONE_DEPTH_NOISE if self.phone_depth else 0.0

    @property
    def depth_size(self) -> tuple[int, int]:
        return (self.depth_width, self.depth_height) if self.phone_depth else (self.width, self.height)

    def timestamp_ns(self, index: int) -> int:
        """Whole microseconds, so TUM's 6-decimal stamps carry them exactly."""
        return EPOCH_NS + (index * 1_000_000 // self.fps) * 1000

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps
