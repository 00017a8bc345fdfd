"""Config flags shared by `replay`, `regress` and `live`: `--config FILE`, named shortcuts, `--set k=v`."""

from __future__ import annotations

import argparse
import importlib
from typing import Any, Callable

from scenevggt.config import PipelineConfig, load_config
from scenevggt.errors import ConfigError
from scenevggt.geometry.config import BACKENDS
from scenevggt.semantics.config import SEGMENTERS

# flag dest -> config key path
SHORTCUTS = {
    "block_size": "geometry.block_size",
    "keyframes": "geometry.keyframes",
    "backend": "geometry.backend",
    "weights": "geometry.weights",
    "segmenter": "semantics.segmenter",
    "device": "device",
    "seed": "seed",
    "threads": "threads",
}


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("pipeline config (defaults < --config file < flags < --set)")
    g.add_argument("--config", metavar="FILE", help="TOML config file ([geometry], [semantics], seed, ...)")
    g.add_argument("--block-size", type=int, dest="block_size", help="frames per block (geometry.block_size)")
    g.add_argument("--keyframes", type=int, help="keyframes carried between blocks (geometry.keyframes)")
    g.add_argument("--backend", choices=BACKENDS,
                   help="geometry backend: rgbd (CPU, sensor depth; the default) or vggt (needs --weights)")
    g.add_argument("--weights", help="VGGT weights: local .safetensors/.pt or a hub id")
    g.add_argument("--segmenter", choices=SEGMENTERS,
                   help="instance masks: none (the default: no objects or seats), recorded (masks in the input) "
                        "or yolo (the [yolo] extra)")
    g.add_argument("--device", help="cpu, cuda or cuda:N")
    g.add_argument("--seed", type=int, help="seed for every random choice")
    g.add_argument("--threads", type=int, help="CPU threads for torch / OpenCV")
    g.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="any config value, e.g. --set geometry.block_size=8 (repeatable)")
    g.add_argument("--pipeline", metavar="MODULE:FUNCTION",
                   help="advanced: build the pipeline with this factory(config) instead of the built-in one")


def config_from_args(args: argparse.Namespace) -> PipelineConfig:
    overrides = {key: getattr(args, dest, None) for dest, key in SHORTCUTS.items()}
    return load_config(args.config, sets=args.set, overrides=overrides)


def load_factory(ref: str | None) -> Callable[[PipelineConfig], Any] | None:
    """`package.module:function` -> the callable (None stays None: use the built-in factory)."""
    if not ref:
        return None
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"pipeline factory {ref!r}: expected module:function")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"pipeline factory {ref!r}: cannot import {module_name} ({exc})") from None
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise ConfigError(f"pipeline factory {ref!r}: {module_name} has no callable {attr!r}")
    return factory


def built_in_factory() -> Callable[[PipelineConfig], Any]:
    """The real pipeline's factory, imported only when a run needs it (torch & co. are heavy)."""
    try:
        from scenevggt.pipeline.factory import build_pipeline
    except ImportError as exc:
        raise ConfigError(f"the built-in pipeline is not available ({exc}); give --pipeline MODULE:FUNCTION") from exc
    return build_pipeline
