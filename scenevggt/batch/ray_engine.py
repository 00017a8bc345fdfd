"""The `ray` engine: one Ray task per payload, on a cluster (`address`) or a local Ray instance.

Ray does the scheduling: each task asks for `num_cpus` / `num_gpus`, so a vggt replay lands on a node with
a free GPU. A task whose worker process dies is re-run by Ray (`max_retries`); an exception inside the task
is not retried (the task function turns it into a failed result anyway). Ctrl-C cancels every task still
queued or running (`ray.cancel(force=True)`) and shuts down a Ray instance this process started.
Paths in the payloads must mean the same file on every node: a shared file system mounted at the same path.
"""

from __future__ import annotations

from typing import Any, Callable

from scenevggt.errors import ConfigError

from .engine import EngineSpec, Outcome, one_line
from .local_engine import cpu_count
from .threads import pin_task_threads


def _call(fn: Callable[[Any], Any], payload: Any, threads: int) -> Any:
    pin_task_threads(threads)
    return fn(payload)


def import_ray():
    try:
        import ray
    except ImportError:
        raise ConfigError("--engine ray needs Ray: pip install 'scenevggt[ray]'") from None
    return ray


def _init(ray, spec: EngineSpec) -> bool:
    """Connect (or start a local instance); True when this call started it, so we shut it down."""
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning", "log_to_driver": True}
    if spec.address:
        kwargs["address"] = spec.address
    else:
        kwargs["num_cpus"] = spec.max_parallel or cpu_count()
    try:
        ray.init(**kwargs)
    except ConnectionError as exc:
        raise ConfigError(f"--address {spec.address}: cannot connect to the Ray cluster ({one_line(exc)})") from None
    return True


def run_ray(fn: Callable[[Any], Any], payloads: list[Any], spec: EngineSpec,
            on_done: Callable[[Outcome], None] | None, gpus: Callable[[Any], float] | None = None
            ) -> list[Outcome]:
    ray = import_ray()
    started = _init(ray, spec)
    threads = max(1, int(spec.cpus_per_task))
    remote = ray.remote(_call)

    def submit(payload: Any):
        num_gpus = spec.gpus_per_task if gpus is None else gpus(payload)
        return remote.options(num_cpus=spec.cpus_per_task, num_gpus=num_gpus, max_retries=spec.retries,
                              retry_exceptions=False).remote(fn, payload, threads)

    limit = spec.max_parallel or len(payloads)
    todo = list(range(len(payloads)))
    running: dict[Any, int] = {}
    outcomes: list[Outcome] = []
    try:
        while todo or running:
            while todo and len(running) < limit:
                i = todo.pop(0)
                running[submit(payloads[i])] = i
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                i = running.pop(ref)
                try:
                    outcome = Outcome(i, value=ray.get(ref))
                except ray.exceptions.RayTaskError as exc:  # escaped the task function
                    cause = getattr(exc, "cause", None)
                    outcome = Outcome(i, error=one_line(cause if cause is not None else exc))
                except ray.exceptions.RayError as exc:  # worker / node died more often than max_retries
                    outcome = Outcome(i, error=f"Ray task lost after {spec.retries} retries: {one_line(exc)}")
                outcomes.append(outcome)
                if on_done:
                    on_done(outcome)
    except BaseException:
        for ref in running:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
    return outcomes
