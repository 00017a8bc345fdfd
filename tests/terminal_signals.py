"""Children that hear Ctrl-C as a terminal's job does, however the test run was started.

A shell without job control starts background commands with SIGINT ignored (POSIX), and an ignored signal
stays ignored in every process started below: a suite launched as `.ci/run &` would then see its Ctrl-C
tests fail. Tests that send SIGINT start their subprocesses with `preexec_fn=hear_ctrl_c`.
"""

from __future__ import annotations

import signal


def hear_ctrl_c() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
