"""Loading VGGT weights from a local file or the Hugging Face hub, with checks that name every problem.

Licence note: the published `facebook/VGGT-1B` weights are CC BY-NC 4.0 (non-commercial use only);
`facebook/VGGT-1B-Commercial` is gated and under Meta's VGGT licence. This code (MIT) ships no weights.

A source is a path to `.safetensors` or `.pt`/`.pth` (a plain state dict, or one wrapped under
"model"/"state_dict"), or a hub id such as `facebook/VGGT-1B` (downloaded once into the hub cache;
offline, only the cache is used). The digest recorded in output metadata is the file's SHA-256.
"""

from __future__ import annotations

import hashlib
import os
import re
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import torch

from scenevggt.errors import CheckpointError

from .config import VGGTConfig
from .vggt import VGGT

DEFAULT_HUB_ID = "facebook/VGGT-1B"
HUB_FILENAMES = ("model.safetensors", "model.pt")
_HUB_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*/[A-Za-z0-9][A-Za-z0-9_.-]*$")
_SUFFIXES = (".safetensors", ".pt", ".pth", ".bin")


@dataclass(frozen=True)
class WeightsInfo:
    """Where the weights came from, for the run's metadata."""

    source: str
    path: str
    sha256: str
    num_tensors: int
    num_parameters: int
    dtype: str


def file_sha256(path: str | os.PathLike, chunk: int = 1 << 24) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def resolve_checkpoint(source: str | os.PathLike, cache_dir: str | None = None) -> Path:
    """A local checkpoint path, downloading a hub id into the hub cache if needed."""
    path = Path(source).expanduser()
    if path.is_file():
        return path
    text = str(source)
    if path.exists():
        raise CheckpointError(f"{text} is a directory, not a checkpoint file (.safetensors or .pt)")
    if path.suffix.lower() in _SUFFIXES or not _HUB_ID.match(text):
        raise CheckpointError(f"checkpoint file not found: {text}")
    return _download(text, cache_dir)


def _download(repo_id: str, cache_dir: str | None) -> Path:
    try:
        from huggingface_hub import hf_hub_download
    except ImportError as exc:  # pragma: no cover - huggingface_hub is a dependency
        raise CheckpointError(f"huggingface_hub is needed to fetch {repo_id}; or pass a local file") from exc
    errors = []
    for local_only in (True, False):
        if not local_only and os.environ.get("HF_HUB_OFFLINE", "0") in ("0", "", "false", "False"):
            problem = _hub_unreachable()
            if problem:  # the hub client would spend most of a minute in retries: say so now
                raise CheckpointError(
                    f"weights {repo_id!r} are not in the local hub cache and the hub is unreachable ({problem}). "
                    f"Download model.safetensors (https://huggingface.co/{repo_id}) on a machine with network "
                    f"and pass its local path with --weights, or set HF_HUB_OFFLINE=1 to use only the cache.")
        for name in HUB_FILENAMES:
            try:
                return Path(hf_hub_download(repo_id, name, cache_dir=cache_dir, local_files_only=local_only))
            except Exception as exc:  # noqa: BLE001 - the hub raises many types; all mean "not here"
                errors.append(f"{name}: {type(exc).__name__}")
        if os.environ.get("HF_HUB_OFFLINE", "0") not in ("0", "", "false", "False"):
            break
    raise CheckpointError(
        f"could not get weights {repo_id!r} from the Hugging Face hub or its local cache "
        f"({'; '.join(errors[-2:])}). If this machine is offline, download model.safetensors "
        f"(https://huggingface.co/{repo_id}) elsewhere and pass its local path instead of the hub id."
    )


HUB_CONNECT_TIMEOUT_S = 3.0
_SHOWN = 3  # keys listed per kind of mismatch


def _hub_unreachable(timeout_s: float = HUB_CONNECT_TIMEOUT_S) -> str | None:
    """Why a TCP connection to the hub (or the HTTPS proxy, when one is set) cannot be opened within
    `timeout_s`, or None when it can. Offline machines fail this in seconds instead of ~50 s of retries."""
    import socket
    from urllib.parse import urlparse

    try:
        from huggingface_hub import constants
        endpoint = constants.ENDPOINT
    except (ImportError, AttributeError):  # pragma: no cover - huggingface_hub is a dependency
        endpoint = "https://huggingface.co"
    proxy = os.environ.get("HTTPS_PROXY") or os.environ.get("https_proxy")
    url = urlparse(proxy if proxy and endpoint.startswith("https") else endpoint)
    host = url.hostname or "huggingface.co"
    port = url.port or (443 if url.scheme == "https" else 80)
    result: list[str | None] = []

    def probe() -> None:  # in a thread: name resolution has no timeout of its own
        try:
            socket.create_connection((host, port), timeout=timeout_s).close()
            result.append(None)
        except TimeoutError:
            result.append(f"no answer from {host}:{port} within {timeout_s:g} s")
        except OSError as exc:
            result.append(f"cannot connect to {host}:{port}: {exc.strerror or type(exc).__name__}")

    worker = threading.Thread(target=probe, name="hub-probe", daemon=True)
    worker.start()
    worker.join(timeout_s + 0.5)
    return result[0] if result else f"no answer from {host}:{port} within {timeout_s:g} s (name lookup)"


def read_state_dict(path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """Tensors of a .safetensors or torch checkpoint file; CheckpointError if it is neither."""
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(16)
    if len(head) >= 9 and head[8:9] == b"{":  # safetensors: u64 header length, then JSON
        try:
            from safetensors.torch import load_file
            return load_file(str(path))
        except Exception as exc:  # noqa: BLE001
            raise CheckpointError(f"{path} looks like safetensors but cannot be read: {exc}") from exc
    try:
        obj = torch.load(str(path), map_location="cpu", weights_only=True, mmap=head[:2] == b"PK")
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"{path} is not a checkpoint file (expected .safetensors or a torch state dict): "
                              f"{type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}") from exc
    for wrapper in ("model", "state_dict"):
        if isinstance(obj, Mapping) and wrapper in obj and isinstance(obj[wrapper], Mapping):
            obj = obj[wrapper]
    if not isinstance(obj, Mapping) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise CheckpointError(f"{path} does not hold a state dict of tensors (got {type(obj).__name__})")
    return dict(obj)


def check_state_dict(model: torch.nn.Module, state: Mapping[str, torch.Tensor],
                     path: str | os.PathLike | None = None) -> None:
    """Raise CheckpointError naming the file, how many keys are missing, unexpected or mis-shaped, and the
    first few of each (a whole list of a mismatched 1B model is several KB on one line)."""
    expected = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    missing = [k for k in expected if k not in state]
    unexpected = [k for k in state if k not in expected]
    wrong = [f"{k}: checkpoint {tuple(state[k].shape)} vs model {expected[k]}"
             for k in expected if k in state and tuple(state[k].shape) != expected[k]]
    if missing or unexpected or wrong:
        parts = []
        for title, items in (("missing keys", missing), ("unexpected keys", unexpected), ("shape mismatches", wrong)):
            if items:
                more = f", ... ({len(items) - _SHOWN} more)" if len(items) > _SHOWN else ""
                shown = ", ".join(items[:_SHOWN]) + more
                parts.append(f"{len(items)} {title}: {shown}")
        where = f"{path}: " if path is not None else ""
        raise CheckpointError(f"{where}checkpoint does not fit the model configuration: {'; '.join(parts)}; "
                              f"check that --weights is a VGGT checkpoint for this config (see --help)")


def load_weights(model: VGGT, source: str | os.PathLike, *, aggregator_dtype: torch.dtype | None = None,
                 cache_dir: str | None = None) -> WeightsInfo:
    """Load a checkpoint strictly into `model` (may live on the meta device; tensors are then assigned).

    aggregator_dtype: e.g. torch.bfloat16 to hold the backbone in half the memory; heads stay float32.
    """
    path = resolve_checkpoint(source, cache_dir)
    state = read_state_dict(path)
    check_state_dict(model, state, path)
    on_meta = any(p.is_meta for p in model.parameters())
    if aggregator_dtype is not None:
        state = {k: (v.to(aggregator_dtype) if k.startswith("aggregator.") and v.is_floating_point() else v)
                 for k, v in state.items()}
    model.load_state_dict(state, strict=True, assign=on_meta or aggregator_dtype is not None)
    dtype = str(aggregator_dtype or next(iter(state.values())).dtype).replace("torch.", "")
    return WeightsInfo(source=str(source), path=str(path), sha256=file_sha256(path), num_tensors=len(state),
                       num_parameters=sum(v.numel() for v in state.values()), dtype=dtype)


def load_vggt(source: str | os.PathLike = DEFAULT_HUB_ID, config: VGGTConfig | None = None, *,
              device: str | torch.device = "cpu", aggregator_dtype: torch.dtype | None = None,
              keep_all_layers: bool = False, cache_dir: str | None = None) -> tuple[VGGT, WeightsInfo]:
    """Build a model without allocating random weights, load `source` into it, move it to `device`."""
    with torch.device("meta"):
        model = VGGT(config or VGGTConfig(), keep_all_layers=keep_all_layers)
    info = load_weights(model, source, aggregator_dtype=aggregator_dtype, cache_dir=cache_dir)
    return model.to(device).eval(), info
