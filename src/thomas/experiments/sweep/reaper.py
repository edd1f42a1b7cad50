"""The reaper of a local Ray: a process that outlives a killed sweep and kills what its Ray left.

Ray's agents (``ray::DashboardAgent``, ``ray::RuntimeEnvAgent``) survive a ``SIGKILL`` of the
driver for minutes. The reaper waits for the sweep process (its parent) to die, then for a grace
period kills every process that holds a file open in that sweep's Ray session folder
(``<out>/.ray/session_<date>_<sweep pid>``; a sweep that took the folder over since has its own
session). Linux only: it reads ``/proc``.

It is started as a script, ``python -I reaper.py PARENT_PID FOLDER POLL_S GRACE_S``
(:func:`thomas.experiments.sweep.ray_engine.start_reaper`), and imports only the standard
library, so it starts in milliseconds.
"""

import os
import signal
import sys
import time
from collections.abc import Iterator

PROC = "/proc"
KILL_INTERVAL_S = 0.5
"""Pause between two rounds of killing, seconds."""


def holders(folder: str, parent: int, proc: str = PROC) -> Iterator[int]:
    """Processes other than this one with a file open in the dead sweep's Ray session.

    Parameters
    ----------
    folder : str
        The sweep's Ray folder (``<out>/.ray``, absolute).
    parent : int
        The pid of the sweep process: its session folder ends in ``_<pid>``.
    proc : str
        The proc file system.

    Yields
    ------
    int
        Process ids.
    """
    for pid in filter(str.isdigit, os.listdir(proc)):
        if int(pid) == os.getpid():
            continue
        try:
            links = [os.readlink(f"{proc}/{pid}/fd/{fd}") for fd in os.listdir(f"{proc}/{pid}/fd")]
        except OSError:
            continue
        # only the dead sweep's session (session_<date>_<driver pid>), not a newer sweep's Ray
        if any(link.startswith(folder) and f"_{parent}/" in link for link in links):
            yield int(pid)


def reap(parent: int, folder: str, poll_s: float, grace_s: float) -> None:
    """Wait until ``parent`` is gone (this process's parent pid changes), then kill the holders
    of its Ray session for ``grace_s`` seconds."""
    while os.getppid() == parent:
        time.sleep(poll_s)
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline:
        for pid in holders(folder, parent):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        time.sleep(KILL_INTERVAL_S)


def main(argv: list[str]) -> None:
    """``PARENT_PID FOLDER POLL_S GRACE_S``."""
    parent, folder, poll_s, grace_s = argv
    reap(int(parent), folder, float(poll_s), float(grace_s))


if __name__ == "__main__":
    main(sys.argv[1:])
