"""The `vggt` geometry backend: the model helper's VGGT, wrapped to the backend interface.

The aggregator runs once per list; camera and depth heads read it at once, and its layer outputs
stay cached until the semantic stage asks for tracks (the track head needs the same tokens and the
query points only exist after segmentation), then they are released: memory stays per list.
"""

from __future__ import annotations

import time
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any

import numpy as np

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.errors import ModelError
from scenevggt.block_types import ListPrediction, TrackResult

if TYPE_CHECKING:  # the model (torch) is imported when a backend is built, not with this module
    import torch

    from scenevggt.model.config import VGGTConfig
    from scenevggt.model.preprocess import PreprocessInfo
    from scenevggt.model.vggt import VGGT, EncodedFrames
    from scenevggt.model.weights import WeightsInfo



class VGGTGeometryBackend:
    name = "vggt"

    def __init__(self, model: VGGT, precision: str = "auto", mode: str = "crop", depth_interpolation: str = "nearest",
                 weights_info: WeightsInfo | None = None) -> None:
        self.model = model.eval()
        self.precision = precision
        self.mode = mode
        self.depth_interpolation = depth_interpolation
        self.weights_info = weights_info
        self._cache: tuple[EncodedFrames, PreprocessInfo] | None = None  # the list's tokens, for its tracks

    @classmethod
    def from_weights(cls, source: str, device: str = "cpu", config: VGGTConfig | None = None) -> "VGGTGeometryBackend":
        from scenevggt.model.weights import load_vggt

        model, info = load_vggt(source, config, device=device)
        return cls(model, weights_info=info)

    def _device(self) -> torch.device:
        return next(self.model.parameters()).device

    def _autocast(self) -> AbstractContextManager[Any]:
        from scenevggt.model.inference import inference_autocast

        return inference_autocast(self._device(), self.precision)

    def predict(self, frames: list[Frame]) -> ListPrediction:
        import torch

        from scenevggt.model.adapter import to_prediction
        from scenevggt.model.preprocess import preprocess_images

        self._cache = None  # release the previous list's tokens before allocating new ones
        t0 = time.perf_counter()
        shapes = {f.rgb.shape for f in frames}
        if len(shapes) != 1:
            raise ModelError(f"the vggt backend needs one image size per list, got {sorted(shapes)}")
        batch, infos = preprocess_images([f.rgb for f in frames], mode=self.mode)
        model = self.model
        device = self._device()
        t1 = time.perf_counter()
        with torch.inference_mode(), self._autocast():
            encoded = model.encode(batch.to(device, torch.float32)[None], keep_all_layers=False)
            heads = model.predict_heads(encoded, heads=("camera", "depth"))
        pose_enc, depth, depth_conf = heads["pose_enc"], heads["depth"], heads["depth_conf"]
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        t2 = time.perf_counter()
        pred = to_prediction({"pose_enc": pose_enc, "depth": depth, "depth_conf": depth_conf}, infos,
                             depth_interpolation=self.depth_interpolation)
        del depth, depth_conf, pose_enc, heads
        self._cache = (encoded, infos[0]) if model.track_head is not None else None
        del encoded
        depth_m = np.where(pred.depth > 0, pred.depth, np.nan).astype(np.float32)
        H, W = depth_m.shape[1:]
        intrinsics = [CameraIntrinsics.from_K(K, W, H) for K in pred.K]
        S = len(frames)

        def track(query_points: np.ndarray) -> TrackResult:
            q = np.asarray(query_points, dtype=np.float64).reshape(-1, 2)
            if len(q) == 0:
                z = np.zeros((S, 0), np.float32)
                return TrackResult(np.zeros((S, 0, 2), np.float32), z, z.copy())
            if self._cache is None:
                raise ModelError("VGGT tracks were asked for after the list's tokens were released "
                                 "(call track before the next block, and keep the track head enabled)")
            encoded_list, info = self._cache
            qm = torch.from_numpy(info.to_model(q).astype(np.float32))[None].to(device)
            with torch.inference_mode(), self._autocast():
                tracks, vis, conf = model.track(encoded_list, qm)
            points = info.to_recorded(tracks[0].float().cpu().numpy()).astype(np.float32)
            return TrackResult(points, vis[0].float().cpu().numpy(), conf[0].float().cpu().numpy())

        return ListPrediction(E_camera_world=np.linalg.inv(pred.T_world_camera), depth=depth_m,
                              depth_conf=pred.depth_conf.astype(np.float32), intrinsics=intrinsics, metric=False,
                              track=track, timings={"backend_preprocess_s": t1 - t0, "backend_model_s": t2 - t1,
                                                    "backend_convert_s": time.perf_counter() - t2})

    def release(self) -> None:
        self._cache = None


def build_vggt_backend(weights: str | None, device: str, model: VGGT | None = None) -> VGGTGeometryBackend:
    if model is not None:
        return VGGTGeometryBackend(model)
    if not weights:
        raise ModelError("the vggt backend needs weights: pass --weights PATH (a local VGGT-1B .safetensors/.pt) "
                         "or a model-hub id such as facebook/VGGT-1B when online")
    return VGGTGeometryBackend.from_weights(weights, device=device)
