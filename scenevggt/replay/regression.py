"""Regression suites: replay every recording of a `suite.toml`, diff each output against its golden file.

    [defaults]                      # optional, applies to every entry
    config = "config.toml"          # TOML pipeline config, relative to the suite folder
    set = ["geometry.block_size=4"]
    pipeline = "module:function"    # optional pipeline factory(config) (tests; default: the real one)
    align = "none"
    [defaults.tolerances]           # scenevggt.diff.Tolerances fields
    trans_m = 1e-6

    [[recording]]
    name = "synthetic-short"
    synth = { seed = 0, frames = 20, width = 160, height = 120 }   # generated, nothing big committed
    # input = "inputs/session.mcap"  # ... or a recording file
    golden = "golden/synthetic-short.mcap"
    every = 1                       # optional replay options: every, start, end
    [recording.tolerances]
    trans_m = 1e-4

`--update` replays, shows what moved against the old golden file, then replaces it.
With an engine (`scenevggt.batch`: a local process pool or Ray), the entries run in parallel, each in a worker
(input generation, replay, diff and `--update`'s install included); an entry that cannot run is an `error` row.
"""

from __future__ import annotations

import os
import shutil
import tempfile
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

from scenevggt.config import PipelineConfig, load_config
from scenevggt.diff import DiffReport, Tolerances, diff_files
from scenevggt.errors import ConfigError, ScenevggtError

from .config_args import built_in_factory, load_factory
from .options import ReplayOptions, parse_time_bound
from .runner import replay

ENTRY_KEYS = {"name", "input", "synth", "config", "set", "pipeline", "golden", "align", "tolerances", "every",
              "start", "end"}
DEFAULT_KEYS = {"config", "set", "pipeline", "align", "tolerances"}


@dataclass
class SuiteEntry:
    name: str
    golden: Path
    input: Path | None = None
    synth: dict[str, Any] | None = None
    config: Path | None = None
    sets: list[str] = field(default_factory=list)
    pipeline: str | None = None
    align: str = "none"
    tolerances: Tolerances = field(default_factory=Tolerances)
    every: int = 1
    start: str | None = None
    end: str | None = None


@dataclass
class EntryResult:
    entry: SuiteEntry
    status: str  # pass | regressed | missing-golden | updated | new-golden | error (parallel runs only)
    report: DiffReport | None
    output: Path | None
    error: str | None = None  # one line, status error

    @property
    def ok(self) -> bool:
        return self.status in ("pass", "updated", "new-golden")


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")


def _tolerances(values: dict[str, Any], base: Tolerances, where: str) -> Tolerances:
    merged = {**base.__dict__, **values}
    try:
        return Tolerances.from_dict(merged)
    except KeyError as exc:
        raise ConfigError(f"{where}: unknown tolerance {exc.args[0]!r} (known: {', '.join(Tolerances().__dict__)})") \
            from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: bad tolerance value ({exc})") from None


def load_suite(suite_dir: str | os.PathLike) -> list[SuiteEntry]:
    suite_dir = Path(suite_dir)
    path = suite_dir / "suite.toml" if suite_dir.is_dir() else suite_dir
    base = path.parent
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no suite file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    _check_keys(data, {"defaults", "recording"}, str(path))
    defaults = data.get("defaults", {})
    _check_keys(defaults, DEFAULT_KEYS, f"{path} [defaults]")
    base_tol = _tolerances(defaults.get("tolerances", {}), Tolerances(), f"{path} [defaults.tolerances]")
    entries, names = [], set()
    for k, raw in enumerate(data.get("recording", [])):
        where = f"{path} recording #{k + 1}"
        _check_keys(raw, ENTRY_KEYS, where)
        name = raw.get("name") or f"recording-{k + 1}"
        if name in names:
            raise ConfigError(f"{where}: duplicate name {name!r}")
        names.add(name)
        if ("input" in raw) == ("synth" in raw):
            raise ConfigError(f"{where} ({name}): give exactly one of input = FILE or synth = {{...}}")
        if "golden" not in raw:
            raise ConfigError(f"{where} ({name}): no golden = FILE")
        config = raw.get("config", defaults.get("config"))
        entries.append(SuiteEntry(
            name=name, golden=base / raw["golden"], input=base / raw["input"] if "input" in raw else None,
            synth=dict(raw["synth"]) if "synth" in raw else None, config=base / config if config else None,
            sets=list(defaults.get("set", [])) + list(raw.get("set", [])),
            pipeline=raw.get("pipeline", defaults.get("pipeline")), align=raw.get("align", defaults.get("align", "none")),
            tolerances=_tolerances(raw.get("tolerances", {}), base_tol, f"{where} ({name}) tolerances"),
            every=int(raw.get("every", 1)), start=raw.get("start"), end=raw.get("end")))
    if not entries:
        raise ConfigError(f"{path}: no [[recording]] entries")
    return entries


def _generate_input(entry: SuiteEntry, work: Path) -> Path:
    from converters.synthetic import SynthConfig, generate_synthetic_mcap

    try:
        config = SynthConfig(**entry.synth)
    except TypeError as exc:
        raise ConfigError(f"suite entry {entry.name}: bad synth parameters ({exc})") from None
    out = work / f"{entry.name}.input.mcap"
    if not out.exists():
        generate_synthetic_mcap(out, config)
    return out


def run_entry(entry: SuiteEntry, work: Path, *, update: bool = False,
              factory: Callable[[PipelineConfig], Any] | None = None) -> EntryResult:
    input_path = entry.input if entry.input is not None else _generate_input(entry, work)
    config = load_config(entry.config, sets=entry.sets)
    options = ReplayOptions(every=entry.every, start=parse_time_bound(entry.start) if entry.start else None,
                            end=parse_time_bound(entry.end) if entry.end else None, progress=False)
    output = work / f"{entry.name}.mcap"
    if output.exists():
        output.unlink()
    replay(input_path, output, config, options, pipeline_factory=factory or load_factory(entry.pipeline))
    if not entry.golden.exists():
        if update:
            _install(output, entry.golden)
            return EntryResult(entry, "new-golden", None, output)
        return EntryResult(entry, "missing-golden", None, output)
    report = diff_files(entry.golden, output, entry.tolerances, align=entry.align)
    if update:
        _install(output, entry.golden)
        return EntryResult(entry, "updated", report, output)
    return EntryResult(entry, "pass" if report.ok else "regressed", report, output)


def _install(output: Path, golden: Path) -> None:
    """Atomic replace of the golden file."""
    golden.parent.mkdir(parents=True, exist_ok=True)
    tmp = golden.with_name(f".{golden.name}.tmp")
    shutil.copyfile(output, tmp)
    os.replace(tmp, golden)


def _absolute(entry: SuiteEntry) -> SuiteEntry:
    """Paths a worker finds whatever its working folder (Ray workers do not share ours)."""
    def fix(p: Path | None) -> Path | None:
        return p.resolve() if p is not None else None

    return replace(entry, golden=fix(entry.golden), input=fix(entry.input), config=fix(entry.config))


def run_entry_task(payload: tuple[SuiteEntry, Path, bool]) -> EntryResult:
    """Worker side of a parallel suite; never raises (what stops an entry is its `error` row)."""
    from scenevggt.batch.engine import one_line
    from scenevggt.batch.threads import pinned

    entry, work, update = payload
    try:
        factory = pinned(load_factory(entry.pipeline) or built_in_factory())
        return run_entry(entry, work, update=update, factory=factory)
    except ScenevggtError as exc:
        return EntryResult(entry, "error", None, None, one_line(exc))
    except Exception as exc:  # a pipeline bug on this entry: the other entries still run
        return EntryResult(entry, "error", None, None, f"{type(exc).__name__}: {one_line(exc)}")


def _run_parallel(entries: list[SuiteEntry], work: Path, update: bool, engine,
                  on_result: Callable[[EntryResult], None] | None) -> list[EntryResult]:
    from scenevggt.batch.engine import run_tasks

    results: list[EntryResult | None] = [None] * len(entries)

    def done(outcome) -> None:
        result = outcome.value or EntryResult(entries[outcome.index], "error", None, None, outcome.error)
        results[outcome.index] = result
        if on_result:
            on_result(result)

    run_tasks(run_entry_task, [(_absolute(e), work.resolve(), update) for e in entries], engine, done)
    return [r for r in results if r is not None]


def run_suite(suite_dir: str | os.PathLike, *, update: bool = False, work_dir: str | os.PathLike | None = None,
              only: list[str] | None = None, on_result: Callable[[EntryResult], None] | None = None,
              engine=None) -> list[EntryResult]:
    """Entries in suite order. `engine`: a `scenevggt.batch.engine.EngineSpec` to run them in parallel;
    None runs them here, one after another (and a bad entry raises)."""
    entries = load_suite(suite_dir)
    if only:
        unknown = sorted(set(only) - {e.name for e in entries})
        if unknown:
            raise ConfigError(f"no suite entries named {', '.join(unknown)}")
        entries = [e for e in entries if e.name in only]
    temp = None
    if work_dir is None:
        temp = tempfile.TemporaryDirectory(prefix="scenevggt-regress-")
        work = Path(temp.name)
    else:
        work = Path(work_dir)
        work.mkdir(parents=True, exist_ok=True)
    try:
        if engine is not None:
            return _run_parallel(entries, work, update, engine, on_result)
        results = []
        for entry in entries:
            result = run_entry(entry, work, update=update)
            results.append(result)
            if on_result:
                on_result(result)
        return results
    finally:
        if temp is not None:
            temp.cleanup()
