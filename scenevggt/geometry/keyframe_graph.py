"""A bounded pose graph over the tracker's keyframes, closed against earlier keyframes nearby.

Frame-to-keyframe tracking keeps per-frame noise from adding up inside one keyframe's life, but the
chain of keyframes still drifts (a few millimetres of noise per link on a real Kinect: rolling shutter,
disparity steps). A hand-held session keeps coming back to views it has seen, so each new keyframe is
also registered against the earlier keyframes its pose says overlap it; a good registration is a loop
edge, and the graph (odometry edges between consecutive keyframes, loop edges) is optimised with
Open3D's robust Levenberg-Marquardt, whose line process prunes loop edges that disagree with the rest.
Emitted poses are never rewritten: what is tracked after an optimisation sees its correction, and so do the
frames of the current block not yet emitted, re-expressed through their keyframes' optimised poses
(`optimised`, the backend's business). After the run, `final_poses` re-expresses every frame the same way
through the graph's last state: the final trajectory, which later loop closures have corrected too.

Memory and time stay flat in sequence length: the graph holds the last `window` keyframes; the oldest
of them is the fixed reference of the optimisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .rgbd_odometry import OdometryImage, StoredImage, information_matrix
from data_schemas.transforms import rotation_angle


@dataclass(frozen=True)
class GraphSettings:
    window: int = 240  # keyframes kept (poses, and images at 5 bytes a pixel); the oldest is the fixed reference
    loop_angle_deg: float = 20.0  # an earlier keyframe is a loop candidate within this viewing-direction angle
    loop_distance_m: float = 0.3  # ... and this distance between camera centres
    # Registrations tried per new keyframe, nearest first. More buy a little accuracy for frame rate: tracker alone
    # on TUM fr1/rpy from frames 0/4/9 and the realistic seeds 0/1/2, 2 gave ATE 27.5/27.7/32.8 and 24.2/20.0/22.5
    # mm, 3 gave 27.1/27.8/32.6 and 24.0/19.3/21.6, 4 gave 26.9/27.2/32.2 and 23.9/19.9/21.6; but the whole fr1/rpy
    # replay took 52-55 s with 2 against 56-62 s with 4, and the frame-rate target (3x Open3D) is the nearer one.
    loop_candidates: int = 2
    # The newest keyframe is already chained to the new one; the one before it is not, and its registration is a
    # second, independent measurement of the new link (1 instead of 2, tracker alone on TUM fr1/rpy from frames
    # 0/4/9 and the realistic seeds 0/1/2: ATE 27.5/27.7/32.8 and 24.2/20.0/22.5 mm against 27.6/32.5/32.8 and
    # 24.4/20.3/22.2 mm).
    skip_recent: int = 1
    loop_min_overlap: float = 0.8  # accepted above this fraction of the candidate's own reference fitness
    max_correspondence_m: float = 0.03  # the information matrices' inlier distance
    edge_prune: float = 0.25  # line-process weight below which a loop edge is dropped
    failed_link_weight: float = 1e-3  # information kept on the motion-model link of a keyframe whose tracking failed
    # Keyframes rebuilt from their compact store are kept for reuse, this many, the last used: consecutive keyframes
    # look for loops among the same neighbours, and each rebuilt image would otherwise grow its pyramid again.
    rebuilt_kept: int = 4


@dataclass
class _Node:
    key: int  # the tracker's keyframe serial number
    stored: StoredImage
    live: OdometryImage | None  # the Open3D image, kept for the newest keyframe only
    pose: np.ndarray  # camera-to-world
    reference_fitness: float  # fitness of the first frame registered against it (1.0 until known)


@dataclass
class _Edge:
    source: int  # node keys
    target: int
    T_target_source: np.ndarray  # maps source-camera points into the target camera
    information: np.ndarray
    loop: bool


#: register(source image, target image, guess of the target pose in the source) -> (pose or None, fitness)
Register = Callable[[OdometryImage, OdometryImage, np.ndarray], "tuple[np.ndarray | None, float]"]


def _side_by_side(register: Register, sources: list[OdometryImage], target: OdometryImage,
                  guesses: list[np.ndarray]) -> list["tuple[np.ndarray | None, float]"]:
    """Each source registered against the target, in order; the independent registrations run on threads
    side by side (Open3D's odometry releases the GIL and runs single-threaded, so each result is the one a
    lone call gives)."""
    if len(sources) < 2:
        return [register(source, target, guess) for source, guess in zip(sources, guesses)]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=len(sources) - 1, thread_name_prefix="loop-registration") as pool:
        others = [pool.submit(register, source, target, guess) for source, guess in zip(sources[1:], guesses[1:])]
        first = register(sources[0], target, guesses[0])
        return [first] + [job.result() for job in others]


@dataclass
class KeyframeGraph:
    settings: GraphSettings
    nodes: list[_Node] = field(default_factory=list)
    edges: list[_Edge] = field(default_factory=list)
    loops: int = 0  # loop edges accepted over the whole run
    optimisations: int = 0
    # Keyframe poses by key as the last optimisation left them: a new dict each time, never changed afterwards,
    # so a reader on another thread may keep one while the graph moves on.
    optimised: dict[int, np.ndarray] | None = None
    # Images rebuilt from `stored`, by key, least recently used first (`_image`): the same bytes as a fresh rebuild.
    rebuilt: dict[int, OdometryImage] = field(default_factory=dict)
    # Poses of the keyframes trimmed from the window, as the graph last had them (no optimisation moves them
    # again): 128 bytes a keyframe, for `final_poses`.
    retired: dict[int, np.ndarray] = field(default_factory=dict)

    def add(self, key: int, image: OdometryImage, pose: np.ndarray, register: Register,
            tracked_from: int | None = None, weak: bool = False) -> np.ndarray:
        """Add a keyframe tracked from keyframe `tracked_from`; returns its (possibly corrected) pose.

        `weak`: the pose is only a motion-model guess (its registration failed), so its link to
        `tracked_from` gets `failed_link_weight` of the information it would have.
        """
        s = self.settings
        previous = self._node(tracked_from) if tracked_from is not None else None
        if previous is not None:
            T_prev_new = np.linalg.inv(previous.pose) @ pose
            self._connect(self._image(previous), previous.key, key, image, T_prev_new, loop=False,
                          weight=s.failed_link_weight if weak else 1.0)
        node = _Node(key, StoredImage.of(image), image, np.array(pose, dtype=np.float64), 1.0)
        found = 0
        candidates = self._candidates(pose, {previous.key} if previous is not None else set())
        images = [self._image(candidate) for candidate in candidates]
        guesses = [np.linalg.inv(candidate.pose) @ pose for candidate in candidates]
        for candidate, candidate_image, (T, fitness) in zip(candidates, images,
                                                             _side_by_side(register, images, image, guesses)):
            if T is None or fitness < s.loop_min_overlap * candidate.reference_fitness:
                continue
            self._connect(candidate_image, candidate.key, key, image, T, loop=True)
            found += 1
        for older in self.nodes:
            older.live = None
        self.nodes.append(node)
        if found:
            self.loops += found
            self._optimise()
        self._trim()
        return node.pose

    def set_reference_fitness(self, key: int, fitness: float) -> None:
        node = self._node(key)
        if node is not None:
            node.reference_fitness = float(fitness)

    def replace_image(self, key: int, image: OdometryImage) -> None:
        node = self._node(key)
        self.rebuilt.pop(key, None)
        if node is not None:
            node.stored = StoredImage.of(image)
            node.live = image if node.live is not None else None

    def final_poses(self) -> dict[int, np.ndarray]:
        """Every keyframe's pose as the graph has it now: those in the window, and those trimmed from it."""
        poses = dict(self.retired)
        poses.update({node.key: node.pose for node in self.nodes})
        return poses

    @property
    def nbytes(self) -> int:
        """Host memory held by the stored keyframe images."""
        return sum(node.stored.nbytes for node in self.nodes)

    def _image(self, node: _Node) -> OdometryImage:
        if node.live is not None:
            return node.live
        image = self.rebuilt.pop(node.key, None)
        if image is None:
            image = node.stored.image()
        self.rebuilt[node.key] = image  # now the most recently used
        while len(self.rebuilt) > self.settings.rebuilt_kept:
            del self.rebuilt[next(iter(self.rebuilt))]
        return image

    def _node(self, key: int) -> _Node | None:
        for node in reversed(self.nodes):
            if node.key == key:
                return node
        return None

    def _connect(self, source_image: OdometryImage, source: int, target: int, target_image: OdometryImage,
                 T_source_target: np.ndarray, loop: bool, weight: float = 1.0) -> None:
        T_target_source = np.linalg.inv(T_source_target)
        info = weight * information_matrix(source_image, target_image, T_target_source,
                                           self.settings.max_correspondence_m)
        self.edges.append(_Edge(source, target, T_target_source, info, loop))

    def _candidates(self, pose: np.ndarray, exclude: set[int]) -> list[_Node]:
        s = self.settings
        older = [n for n in (self.nodes[:-s.skip_recent] if s.skip_recent else self.nodes) if n.key not in exclude]
        scored = []
        for node in older:
            rel = np.linalg.inv(node.pose) @ pose
            angle = float(np.degrees(rotation_angle(rel[:3, :3])))
            distance = float(np.linalg.norm(rel[:3, 3]))
            if angle <= s.loop_angle_deg and distance <= s.loop_distance_m:
                scored.append((angle / s.loop_angle_deg + distance / s.loop_distance_m, node.key, node))
        scored.sort(key=lambda item: (item[0], item[1]))
        return [node for _, _, node in scored[:s.loop_candidates]]

    def _optimise(self) -> None:
        import open3d as o3d

        reg = o3d.pipelines.registration
        index = {node.key: i for i, node in enumerate(self.nodes)}
        graph = reg.PoseGraph()
        for node in self.nodes:
            graph.nodes.append(reg.PoseGraphNode(node.pose))
        for edge in self.edges:
            if edge.source in index and edge.target in index:
                graph.edges.append(reg.PoseGraphEdge(index[edge.source], index[edge.target], edge.T_target_source,
                                                     edge.information, edge.loop))
        option = reg.GlobalOptimizationOption(max_correspondence_distance=self.settings.max_correspondence_m,
                                              edge_prune_threshold=self.settings.edge_prune,
                                              preference_loop_closure=1.0, reference_node=0)
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                    reg.GlobalOptimizationConvergenceCriteria(), option)
        for node, result in zip(self.nodes, graph.nodes):
            node.pose = np.array(result.pose, dtype=np.float64)
        self.optimisations += 1
        self.optimised = {node.key: node.pose.copy() for node in self.nodes}

    def _trim(self) -> None:
        if len(self.nodes) <= self.settings.window:
            return
        for node in self.nodes[:-self.settings.window]:
            self.retired[node.key] = node.pose
        self.nodes = self.nodes[-self.settings.window:]
        kept = {node.key for node in self.nodes}
        self.edges = [e for e in self.edges if e.source in kept and e.target in kept]
        self.rebuilt = {key: image for key, image in self.rebuilt.items() if key in kept}
