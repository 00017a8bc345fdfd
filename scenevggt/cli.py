"""`scenevggt` console script: argument parsing only; each subcommand lives in `scenevggt.commands.<name>`.

A command module defines `HELP`, `add_arguments(parser)` and `run(args) -> int`. User errors
(`ScenevggtError`) become one line on stderr and exit code 2; Ctrl-C and SIGTERM exit 130 (143), after the
temporary files of the interrupted write are removed.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import signal
import sys
import threading
import warnings

from scenevggt import __version__
from scenevggt.errors import ScenevggtError
from scenevggt.runtime import apply_fast_io_settings

DESCRIPTION = ("Record, convert and deterministically replay RGB(-D) sessions as MCAP, and run SceneVGGT "
               "semantic SLAM on them.")

COMMANDS = ["demo", "synth", "convert", "info", "replay", "diff", "eval", "regress", "segment", "seats", "record",
            "recover", "live"]
COMMANDS.append("report")
COMMANDS.append("batch")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scenevggt", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"scenevggt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"scenevggt.commands.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so the same cleanup runs (temporary outputs removed, partial files finished)."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    apply_fast_io_settings()
    previous = None
    show_warning = warnings.showwarning
    warnings.showwarning = _one_line_config_warnings(args.command, show_warning)
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return int(args._run(args) or 0)
    except ScenevggtError as exc:
        # `_name`: a command with subcommands names the one that failed, e.g. "convert tum"
        print(f"scenevggt {getattr(args, '_name', args.command)}: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print(f"scenevggt {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"scenevggt {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a full disk or a vanished folder mid-write: the file and the reason, no traceback
        if exc.errno not in _ENVIRONMENT_ERRNOS:
            raise
        culprit = exc.filename or getattr(args, "output", None) or getattr(args, "output_opt", None)
        where = f"{culprit}: " if culprit else ""
        print(f"scenevggt {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = show_warning
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _one_line_config_warnings(command: str, show_warning):
    """A moved config key is the user's to fix: one line naming the key, like an error, not a source line."""

    def show(message, category, filename, lineno, file=None, line=None):
        from scenevggt.config import ConfigDeprecationWarning

        if issubclass(category, ConfigDeprecationWarning):
            print(f"scenevggt {command}: warning: {message}", file=file or sys.stderr)
        else:
            show_warning(message, category, filename, lineno, file, line)
    return show


# What the machine, not the program, gets wrong while writing or reading: reported as one line, not a traceback.
_ENVIRONMENT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOENT, errno.EIO,
                       errno.EFBIG, errno.ENOTDIR, errno.EISDIR}


if __name__ == "__main__":
    sys.exit(main())
