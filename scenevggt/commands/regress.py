"""`scenevggt regress SUITE_DIR`: replay a suite of recordings and diff each against its golden output."""

from __future__ import annotations

import argparse

HELP = "run a regression suite (suite.toml): replay each recording, diff against its golden output"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("suite", help="suite folder (with suite.toml) or the suite file itself")
    parser.add_argument("--update", action="store_true",
                        help="rewrite the golden files after an intended change (shows what moved)")
    parser.add_argument("--only", action="append", default=[], metavar="NAME", help="run only this entry (repeatable)")
    parser.add_argument("--work", metavar="DIR", help="keep generated inputs and outputs here (default: temporary)")
    parser.add_argument("--verbose", action="store_true", help="print every section of each diff")
    parser.add_argument("--engine", choices=["local", "ray"],
                        help="run the entries in parallel: local worker processes, one per core, or Ray tasks "
                             "(default: one after another in this process)")
    parser.add_argument("--address", help="Ray cluster address (auto, ray://HEAD:10001); default: a local Ray instance")
    parser.add_argument("--max-parallel", type=int, metavar="N", help="at most N entries at once (with --engine)")


def _moved(report) -> list[str]:
    return [f"    {s.name}: {s.summary}" for s in report.sections if not s.ok]


def _brief(result) -> str:
    if result.status == "error":
        return result.error or ""
    if result.report is None:
        return "golden written" if result.status == "new-golden" else "no golden file"
    pose = next((s for s in result.report.sections if s.name.startswith("poses")), None)
    moved = len(_moved(result.report))
    return (pose.summary if pose else "no poses") + (f"; {moved} sections moved" if moved else "")


def format_table(results) -> str:
    """One row per entry, in suite order (a parallel run prints its lines in finishing order)."""
    rows = [(r.entry.name, r.status, _brief(r)) for r in results]
    w0 = max(len("entry"), *(len(r[0]) for r in rows))
    w1 = max(len("status"), *(len(r[1]) for r in rows))
    lines = [f"{'entry'.ljust(w0)}  {'status'.ljust(w1)}  summary", f"{'-' * w0}  {'-' * w1}  -------"]
    lines += [f"{a.ljust(w0)}  {b.ljust(w1)}  {c}".rstrip() for a, b, c in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from scenevggt.replay.regression import run_suite

    engine = None
    if args.engine:
        from scenevggt.batch.engine import EngineSpec

        engine = EngineSpec(args.engine, args.address, args.max_parallel)
        engine.validate()
    elif args.address or args.max_parallel:
        from scenevggt.errors import ConfigError

        raise ConfigError("--address / --max-parallel need --engine local or --engine ray")

    def show(result) -> None:
        name, report = result.entry.name, result.report
        if result.status == "missing-golden":
            print(f"FAIL  {name}: no golden file {result.entry.golden} (run with --update to create it)")
            return
        if result.status == "error":
            print(f"FAIL  {name}: {result.error}")
            return
        if result.status == "new-golden":
            print(f"NEW   {name}: golden file written to {result.entry.golden}")
            return
        pose = next((s for s in report.sections if s.name.startswith("poses")), None)
        brief = pose.summary if pose else "no poses"
        if result.status == "updated":
            moved = _moved(report)
            print(f"UPDATED {name}: " + ("nothing moved" if not moved else f"{len(moved)} sections moved"))
            for line in moved:
                print(line)
            return
        tag = "PASS " if result.ok else "FAIL "
        print(f"{tag} {name}: {brief}")
        lines = [f"    {s.name}: {s.summary}" for s in report.sections] if args.verbose else _moved(report)
        for line in lines:
            print(line)

    results = run_suite(args.suite, update=args.update, work_dir=args.work, only=args.only or None, on_result=show,
                        engine=engine)
    print(format_table(results))
    failed = [r for r in results if not r.ok]
    verb = "updated" if args.update else "passed"
    print(f"{len(results)} recordings: {len(results) - len(failed)} {verb}, {len(failed)} regressed")
    return 1 if failed else 0
