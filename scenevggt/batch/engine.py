"""Run one function over many payloads on an engine: `local` (a process pool) or `ray` (Ray tasks).

The function must live at module level (the workers import it) and should catch its own errors, returning
a result that says what went wrong; the engine reports only what the function could not: a worker that
died (killed, out of memory) more often than `retries` allows, or an exception that escaped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from scenevggt.errors import ConfigError

ENGINES = ("local", "ray")


@dataclass(frozen=True)
class EngineSpec:
    kind: str = "local"
    address: str | None = None  # ray: cluster address ("auto", "ray://head:10001"); None: a local Ray instance
    max_parallel: int | None = None  # None: one task per core (local), as many as the cluster fits (ray)
    cpus_per_task: float = 1.0  # ray resources; also the thread count of a Ray task
    gpus_per_task: float = 0.0
    retries: int = 2  # re-runs of a task whose worker died

    def validate(self) -> None:
        if self.kind not in ENGINES:
            raise ConfigError(f"--engine {self.kind!r}: expected one of {', '.join(ENGINES)}")
        if self.max_parallel is not None and self.max_parallel < 1:
            raise ConfigError(f"--max-parallel must be >= 1, got {self.max_parallel}")
        if self.gpus_per_task < 0 or self.cpus_per_task <= 0:
            raise ConfigError("--gpus-per-task must be >= 0 and CPUs per task > 0")
        if self.retries < 0:
            raise ConfigError(f"--retries must be >= 0, got {self.retries}")
        if self.address and self.kind != "ray":
            raise ConfigError("--address is for --engine ray")


@dataclass
class Outcome:
    index: int  # position in the payload list
    value: Any = None  # what the function returned
    error: str | None = None  # one line, when there is no value
    attempts: int | None = None  # how many times a worker started it (local engine; Ray retries on its own)


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + "..."


def run_tasks(fn: Callable[[Any], Any], payloads: list[Any], spec: EngineSpec,
              on_done: Callable[[Outcome], None] | None = None,
              gpus: Callable[[Any], float] | None = None) -> list[Outcome]:
    """Outcomes in payload order; `on_done` is called as each one finishes (in finishing order).

    `gpus(payload)`: the GPUs a task asks Ray for (default `spec.gpus_per_task`); the local engine ignores it."""
    spec.validate()
    if not payloads:
        return []
    if spec.kind == "ray":
        from .ray_engine import run_ray

        outcomes = run_ray(fn, payloads, spec, on_done, gpus)
    else:
        from .local_engine import run_local

        outcomes = run_local(fn, payloads, spec, on_done)
    return sorted(outcomes, key=lambda o: o.index)
