"""Semantic-stage settings (segmenter, tracking, re-identification, object memory, ego answers).

Defaults follow the paper; where the paper is silent or differs from the authors' released code, the
authors' value is an option and the comment says so (see shared/reference/method.md, section 1).

The rules' own parameter dataclasses are the config's sections, so a value is written once and reaches
its rule by name: [semantics.tracking] is `TrackingParams`, [semantics.reid] `ReidParams`,
[semantics.decay] `DecayRules`, [semantics.seats] `SeatRule`. A few fields of those rules follow a
setting of the stage (`DERIVED`); `rules()` fills them in. The flat keys of the first release
(`semantics.reid_iou_threshold`, ...) still load for one release, with a warning (`LEGACY_KEYS`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal, get_args, overload

from scenevggt.choices import check_choices
from scenevggt.errors import ConfigError
from scenevggt.memory.change_detector import DecayRules
from scenevggt.semantics.reid import ReidParams
from scenevggt.semantics.seats import SeatRule
from scenevggt.semantics.tracking import TrackingParams

SegmenterName = Literal["none", "recorded", "yolo"]
VisibilityFrames = Literal["block", "last"]  # paper: every frame of the block; authors: the list's last frame only
SEGMENTERS = get_args(SegmenterName)  # for argparse choices


def pipeline_decay_rules() -> DecayRules:
    """The paper's decay rule (DecayRules' defaults) with our tolerances (issue 12): an object whose visible
    projection covers less than `min_missable_fraction` of the image cannot be "missed" (the segmenter drops
    masks that small; a share, not a pixel count, so 160x120 and 640x480 decide alike); the depth test allows
    depth_tolerance_m + pose sigma + depth_tolerance_per_m x z, and a same-class mask within the pixel radius
    the pose sigma implies counts as seeing the object (the block's sigma = these floors + how far its raw
    poses sit from the smoothed ones); absence needs the visible part to be `min_absence_share` of the in-view
    points, and one block takes at most `max_block_decay` of confidence."""
    return DecayRules(min_missable_fraction=0.0003, depth_tolerance_per_m=0.01, pose_sigma_m=0.02,
                      pose_sigma_deg=0.5, min_absence_share=0.4, max_block_decay=0.5)


def _legacy(section: str, names: dict[str, str] | tuple[str, ...]) -> dict[str, str]:
    pairs = names.items() if isinstance(names, dict) else ((n, n) for n in names)
    return {old: f"{section}.{new}" for old, new in pairs}


@dataclass
class SemanticsConfig:
    segmenter: SegmenterName = "none"  # "none", "recorded" (masks from the recording) or "yolo"

    # --- yolo segmenter (optional extra `ultralytics`, AGPL-3.0; imported lazily) ---
    yolo_weights: str = "yolov9e-seg.pt"  # local path, or a name Ultralytics downloads when online
    yolo_conf: float = 0.1  # authors' call (paper silent); Ultralytics' own default is 0.25
    yolo_iou: float = 0.2  # authors' NMS IoU (paper silent); Ultralytics' default is 0.7
    yolo_imgsz: int = 640
    yolo_device: str | None = None  # None: Ultralytics chooses
    yolo_half: bool = False  # fp16 inference (authors: True on CUDA)
    classes: list[str] | None = None  # keep only these COCO classes; None = all 80 (authors)

    # --- 2D masks ---
    erosion_px: int = 1  # iterations of a 3x3 erosion ("slight erosion"; authors: 3x3 once)
    min_mask_pixels: int = 10  # smaller masks are dropped as noise; erosion never shrinks a mask below this

    # --- query points and voting: [semantics.tracking] ---
    tracking: TrackingParams = field(default_factory=TrackingParams)

    # --- 3D instances and objects ---
    min_depth_conf: float = 0.0  # pixels with depth_conf below this are not lifted (invalid depth never is)
    # ours (issue 12): mask edges carry background depth; lifting drops pixels at depth jumps larger than
    # this share of the depth, then keeps the depths within max(lift_layer_floor_m, k x robust sigma) of the
    # mask's median depth. 0 disables either cut (the paper lifts every pixel).
    lift_edge_jump_rel: float = 0.1
    lift_layer_mad_k: float = 3.0
    lift_layer_floor_m: float = 0.15
    max_points_per_frame_instance: int = 3000  # subsample lifted pixels of one mask in one frame
    max_points_per_object: int = 4096  # the object's point set cap (bounded host memory)
    max_median_history: int = 64  # per-frame median points kept per object for re-identification
    box_quantile: float = 0.02  # boxes span the [q, 1-q] quantiles of the points (robust to mask bleed)
    # ours: a new tracklet seen only cut by the image border founds no object yet (its partial view would
    # not re-identify with the whole object later); it stays "untracked" until seen whole
    defer_border_objects: bool = True
    border_px: int = 2
    # ours: ... nor one within this distance of a same-class object nobody observed in the block (it may be
    # that object seen from a non-overlapping side); after max_defer_blocks blocks it is founded anyway
    ambiguity_radius_m: float = 0.6
    max_defer_blocks: int = 3
    max_objects: int = 512  # memory cap; REMOVED objects are forgotten first, oldest first

    # --- re-identification: [semantics.reid] ---
    reid: ReidParams = field(default_factory=ReidParams)

    # --- object memory / change detection: [semantics.decay] ---
    decay: DecayRules = field(default_factory=pipeline_decay_rules)
    visibility_frames: VisibilityFrames = "block"  # "block" (paper) or "last" (authors)

    # --- ego answers and seats: [semantics.seats] ---
    seats: SeatRule = field(default_factory=SeatRule)
    world_up: list[float] | None = None  # None: estimated from the cameras' -y axes (handheld, roughly level)
    ahead_deg: float = 10.0  # |bearing| below this reads "straight ahead"

    # Fields of the rules that follow a stage setting (key in a section -> the setting it follows); the
    # loader refuses them as keys and leaves them out of the written config.
    DERIVED: ClassVar[dict[str, str]] = {
        "decay.min_missable_pixels": "min_mask_pixels",  # a mask too small to keep is no evidence of absence
        "decay.min_moved_distance_m": "reid.chamfer_threshold_m",  # nearer, re-identification joins them
        "seats.quantile": "box_quantile",  # the seat test reads the boxes the memory reports
    }
    # The first release's flat keys -> their place now (accepted with a warning for one release).
    LEGACY_KEYS: ClassVar[dict[str, str]] = {
        **_legacy("tracking", ("grid_step_px", "min_query_points", "max_query_points", "track_conf_threshold",
                               "min_votes")),
        **_legacy("reid", {"reid_iou_threshold": "iou_threshold", "reid_use_iou": "use_iou",
                           "reid_containment_threshold": "containment_threshold",
                           "reid_containment_margin_m": "containment_margin_m",
                           "reid_chamfer_threshold_m": "chamfer_threshold_m", "reid_chamfer_mode": "chamfer_mode",
                           "reid_use_median": "use_median"}),
        **_legacy("decay", ("eta", "decay_unit", "depth_tolerance_m", "tau_vis", "tau_area", "min_missable_fraction",
                            "depth_tolerance_per_m", "pose_sigma_m", "pose_sigma_deg", "min_absence_share",
                            "max_block_decay", "untracked_counts_as_detection", "association_overlap",
                            "removed_epsilon", "moved_radius_m")),
        **_legacy("seats", {"seat_classes": "seat_classes", "occupant_classes": "occupant_classes",
                            "occupant_fraction": "occupant_fraction", "seat_margin_m": "margin_m",
                            "seat_headroom_m": "headroom_m", "seat_contact_m": "contact_m",
                            "seat_contact_fraction": "contact_fraction",
                            "seat_occupant_min_confidence": "occupant_min_confidence",
                            "seat_max_age_s": "max_age_s"}),
    }

    @overload
    def rules(self, section: Literal["tracking"]) -> TrackingParams: ...
    @overload
    def rules(self, section: Literal["reid"]) -> ReidParams: ...
    @overload
    def rules(self, section: Literal["decay"]) -> DecayRules: ...
    @overload
    def rules(self, section: Literal["seats"]) -> SeatRule: ...

    def rules(self, section: str) -> TrackingParams | ReidParams | DecayRules | SeatRule:
        """The section's rule with its DERIVED fields set from the settings they follow (by name)."""
        derived = {}
        for path, source in self.DERIVED.items():
            owner, _, name = path.partition(".")
            if owner == section:
                value = self
                for part in source.split("."):
                    value = getattr(value, part)
                derived[name] = value
        return replace(getattr(self, section), **derived)

    def validate(self) -> "SemanticsConfig":
        def check(ok: bool, what: str) -> None:
            if not ok:
                raise ConfigError(f"semantics: {what}")

        for problem in check_choices(self):
            check(False, problem)
        d = self.decay
        check(0.0 <= d.eta <= 1.0, f"decay.eta must be in [0, 1], got {d.eta}")
        check(self.tracking.grid_step_px >= 1, "tracking.grid_step_px must be >= 1")
        check(self.erosion_px >= 0, "erosion_px must be >= 0")
        check(self.max_points_per_object >= 16, "max_points_per_object must be >= 16")
        check(self.max_objects >= 1, "max_objects must be >= 1")
        check(0.0 <= self.box_quantile < 0.5, "box_quantile must be in [0, 0.5)")
        check(0.0 <= d.min_missable_fraction < 1.0, "decay.min_missable_fraction must be in [0, 1)")
        check(0.0 <= d.min_absence_share <= 1.0, "decay.min_absence_share must be in [0, 1]")
        check(0.0 < d.max_block_decay <= 1.0, "decay.max_block_decay must be in (0, 1]")
        check(d.pose_sigma_m >= 0 and d.pose_sigma_deg >= 0 and d.depth_tolerance_per_m >= 0,
              "decay.pose_sigma_m, decay.pose_sigma_deg and decay.depth_tolerance_per_m must be >= 0")
        check(self.world_up is None or len(self.world_up) == 3, "world_up must be three numbers")
        return self
