"""Semantic-stage settings (segmenter, tracking, re-identification, object memory, ego answers).

Defaults follow the paper; where the paper is silent or differs from the authors' released code, the
authors' value is an option and the comment says so (see shared/reference/method.md, section 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from scenevggt.errors import ConfigError

SEGMENTERS = ("none", "recorded", "yolo")
CHAMFER_MODES = ("mean", "min")  # paper: symmetric Chamfer (mean of both directions); authors: min of the two
DECAY_UNITS = ("frame", "block")  # paper: per frame without an associated detection; authors: once per block
VISIBILITY_FRAMES = ("block", "last")  # paper: every frame of the block; authors: the list's last frame only


@dataclass
class SemanticsConfig:
    segmenter: str = "none"  # "none", "recorded" (masks from the recording) or "yolo"

    # --- yolo segmenter (optional extra `ultralytics`, AGPL-3.0; imported lazily) ---
    yolo_weights: str = "yolov9e-seg.pt"  # local path, or a name Ultralytics downloads when online
    yolo_conf: float = 0.1  # authors' call (paper silent); Ultralytics' own default is 0.25
    yolo_iou: float = 0.2  # authors' NMS IoU (paper silent); Ultralytics' default is 0.7
    yolo_imgsz: int = 640
    yolo_device: str | None = None  # None: Ultralytics chooses
    yolo_half: bool = False  # fp16 inference (authors: True on CUDA)
    classes: list[str] | None = None  # keep only these COCO classes; None = all 80 (authors)

    # --- 2D masks and query points ---
    erosion_px: int = 1  # iterations of a 3x3 erosion ("slight erosion"; authors: 3x3 once)
    min_mask_pixels: int = 10  # smaller masks are dropped as noise; erosion never shrinks a mask below this
    grid_step_px: int = 16  # uniform grid on colour pixels (authors: 20 px on the 518-wide model input)
    min_query_points: int = 8  # a mask with fewer grid points gets a finer grid of its own
    max_query_points: int = 4000  # bounds the track call's cost
    track_conf_threshold: float = 0.1  # paper and authors: keep tracked points with confidence > 0.1
    min_votes: int = 1  # a mask needs at least this many supporting points to take a tracklet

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

    # --- re-identification ---
    reid_iou_threshold: float = 0.3  # 3D box IoU above which a new tracklet joins an object (paper; absent in code)
    reid_use_iou: bool = True  # authors' code: False (Chamfer only)
    # ours, besides IoU: intersection over the smaller box. A partly occluded view (a chair behind its
    # sitter) has a small box inside the full view's box; IoU alone misses that. None = IoU only (paper).
    reid_containment_threshold: float | None = 0.6
    reid_containment_margin_m: float = 0.05  # boxes grow by this for the containment test
    reid_chamfer_threshold_m: float = 0.3  # paper and authors
    reid_chamfer_mode: str = "mean"  # "mean" (paper: Chamfer) or "min" (authors: min of directed means)
    reid_use_median: bool = True  # paper: per-frame median points; authors: per-frame mean

    # --- object memory / change detection ---
    eta: float = 0.1  # confidence decay per miss
    decay_unit: str = "frame"  # "frame" (paper) or "block" (authors)
    visibility_frames: str = "block"  # "block" (paper) or "last" (authors)
    depth_tolerance_m: float = 0.001  # delta of z_proj <= z_obs + delta (paper: 1 mm)
    tau_vis: float = 0.0  # decay only if f_vis > tau_vis (paper 0; authors 0.5)
    tau_area: float = 0.0  # skip decay when the visible projection covers <= this fraction of the image
    # ours: an object whose visible projection covers less than this share of the image (and never fewer
    # than min_mask_pixels) cannot be "missed" — the segmenter drops masks that small, so not seeing one is
    # no evidence. A share, not a pixel count, so 160x120 and 640x480 decide alike (issue 12; was 60 px).
    min_missable_fraction: float = 0.0003
    # ours (issue 12): tolerances for pose error. The depth test allows depth_tolerance_m + pose sigma +
    # depth_tolerance_per_m x z; a same-class mask within the pixel radius the pose sigma implies counts as
    # seeing the object. The block's sigma = these floors + how far its raw poses sit from the smoothed ones.
    depth_tolerance_per_m: float = 0.01
    pose_sigma_m: float = 0.02
    pose_sigma_deg: float = 0.5
    # ours (issue 12): absence needs the visible part to be this share of the in-view points, and one block
    # takes at most max_block_decay of confidence (one block of misses never removes a confidently seen object)
    min_absence_share: float = 0.4
    max_block_decay: float = 0.5
    untracked_counts_as_detection: bool = True  # an "untracked" same-class mask over the object's projection
    association_overlap: float = 0.25  # ... covering this fraction of its visible points counts as seeing it
    removed_epsilon: float = 1e-5  # c <= this is REMOVED (authors)
    moved_radius_m: float = 5.0  # a removed object and a same-class newcomer within this distance = "moved"

    # --- ego answers and seats ---
    seat_classes: list[str] = field(default_factory=lambda: ["chair", "couch", "bench"])
    occupant_classes: list[str] = field(default_factory=lambda: ["person", "backpack", "handbag", "suitcase"])
    occupant_fraction: float = 0.2  # share of an occupant's points inside the seat's column that occupies it
    seat_margin_m: float = 0.05  # the seat footprint grows by this before the test
    seat_headroom_m: float = 1.0  # how far above the seat's top an occupant's points may reach
    seat_contact_m: float = 0.1  # contact test: seat points this close to an occupant ...
    seat_contact_fraction: float = 0.5  # ... making up this share of the seat's points occupy it
    seat_occupant_min_confidence: float = 0.5  # remembered occupants decayed to this are not counted
    seat_max_age_s: float = 2.0  # a seat not observed within this time is "unknown"
    world_up: list[float] | None = None  # None: estimated from the cameras' -y axes (handheld, roughly level)
    ahead_deg: float = 10.0  # |bearing| below this reads "straight ahead"

    def validate(self) -> "SemanticsConfig":
        def check(ok: bool, what: str) -> None:
            if not ok:
                raise ConfigError(f"semantics: {what}")

        check(self.segmenter in SEGMENTERS, f"segmenter {self.segmenter!r} is not one of {SEGMENTERS}")
        check(self.reid_chamfer_mode in CHAMFER_MODES, f"reid_chamfer_mode must be one of {CHAMFER_MODES}")
        check(self.decay_unit in DECAY_UNITS, f"decay_unit must be one of {DECAY_UNITS}")
        check(self.visibility_frames in VISIBILITY_FRAMES, f"visibility_frames must be one of {VISIBILITY_FRAMES}")
        check(0.0 <= self.eta <= 1.0, f"eta must be in [0, 1], got {self.eta}")
        check(self.grid_step_px >= 1, "grid_step_px must be >= 1")
        check(self.erosion_px >= 0, "erosion_px must be >= 0")
        check(self.max_points_per_object >= 16, "max_points_per_object must be >= 16")
        check(self.max_objects >= 1, "max_objects must be >= 1")
        check(0.0 <= self.box_quantile < 0.5, "box_quantile must be in [0, 0.5)")
        check(0.0 <= self.min_missable_fraction < 1.0, "min_missable_fraction must be in [0, 1)")
        check(0.0 <= self.min_absence_share <= 1.0, "min_absence_share must be in [0, 1]")
        check(0.0 < self.max_block_decay <= 1.0, "max_block_decay must be in (0, 1]")
        check(self.pose_sigma_m >= 0 and self.pose_sigma_deg >= 0 and self.depth_tolerance_per_m >= 0,
              "pose_sigma_m, pose_sigma_deg and depth_tolerance_per_m must be >= 0")
        check(self.world_up is None or len(self.world_up) == 3, "world_up must be three numbers")
        return self
