"""The Ray engine: Ray tasks, on a local Ray whose every file is under the sweep folder, or on a
cluster. Ray is imported only when the engine starts."""

from __future__ import annotations

import os
import secrets
import subprocess
import sys
from os import PathLike
from pathlib import Path

from thomas.experiments.sweep import reaper
from thomas.experiments.sweep.engine import (DEFAULT_MAX_ATTEMPTS, PARENT_POLL_S, Outcome,
                                              SweepEngine, _execute, _format_error)

RAY_FOLDER = ".ray"
RAY_OBJECT_STORE_BYTES = 100 * 2**20
"""Object store of a local Ray (results are small tables)."""
RAY_TOKEN_VARIABLE = "RAY_AUTH_TOKEN_PATH"
"""Ray >= 2.5x token authentication: a local Ray reads (and we write) its token there, not in
``~/.ray/auth_token``."""
UNIX_SOCKET_PATH_BYTES = 107
RAY_SESSION_SOCKET_BYTES = 64
"""Length Ray appends to its temp folder for a socket (``/session_<date>_<pid>/sockets/...``)."""
RAY_MAX_FOLDER_BYTES = UNIX_SOCKET_PATH_BYTES - RAY_SESSION_SOCKET_BYTES


class RayEngine(SweepEngine):
    """Ray tasks, one CPU each; a local Ray keeps every file under ``<out>/.ray``.

    Parameters
    ----------
    out : path
        Sweep folder (a local Ray's session, logs, spill and auth token go to ``out/.ray``).
    address : str, optional
        An existing cluster (``"ray://host:10001"`` or ``"host:6379"``); ``None`` starts a local one.
    workers : int, optional
        CPUs of a local Ray.
    max_attempts : int
        Tries per run (Ray retries tasks whose worker died).
    """

    def __init__(self, *, out: str | PathLike, address: str | None = None,
                 workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS):
        self.out = Path(out)
        self.address = address
        self.workers = workers
        self.max_attempts = max_attempts
        self._started = False
        self._saved_token_path: str | None = None
        self._reaper = None

    def _start(self):
        import ray  # lazily: the core works without ray

        if ray.is_initialized():
            return ray
        options = {"include_dashboard": False, "log_to_driver": False,
                   "configure_logging": False}
        if self.address is None:
            folder = (self.out / RAY_FOLDER).resolve()
            if len(str(folder).encode()) > RAY_MAX_FOLDER_BYTES:
                raise ValueError(
                    f"Ray's socket paths under {folder} would exceed the {UNIX_SOCKET_PATH_BYTES}-"
                    "byte limit of Unix sockets; use a shorter sweep folder path")
            folder.mkdir(parents=True, exist_ok=True)
            token = folder / "auth_token"
            if not token.exists():
                token.write_text(secrets.token_hex(32))
                token.chmod(0o600)
            self._saved_token_path = os.environ.get(RAY_TOKEN_VARIABLE)
            os.environ[RAY_TOKEN_VARIABLE] = str(token)  # restored by close()
            options.update(num_cpus=self.workers or os.cpu_count() or 1,
                           _temp_dir=str(folder), _plasma_directory=str(folder),
                           object_store_memory=RAY_OBJECT_STORE_BYTES)
        else:
            options["address"] = self.address
        if self.address is None:
            self._reaper = start_reaper(folder)
        ray.init(**options)
        self._started = True
        return ray

    def run(self, function, tasks):
        ray = self._start()
        remote = ray.remote(num_cpus=1, max_retries=self.max_attempts - 1)(_execute)
        refs = {remote.remote(function, t.config, t.seed): t for t in tasks}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                task = refs.pop(ref)
                try:
                    frame, elapsed = ray.get(ref)
                except Exception as error:  # RayTaskError (the experiment raised) or a crash
                    yield Outcome(task, error=_format_error(error))
                else:
                    yield Outcome(task, frame=frame, elapsed_s=elapsed)

    def close(self):
        if self._reaper is not None:  # a clean shutdown needs no reaping
            self._reaper.kill()
            self._reaper.wait()
            self._reaper = None
        if self._started:
            import ray

            ray.shutdown()
            self._started = False
            if self.address is None:
                if self._saved_token_path is None:
                    os.environ.pop(RAY_TOKEN_VARIABLE, None)
                else:
                    os.environ[RAY_TOKEN_VARIABLE] = self._saved_token_path


REAPER_GRACE_S = 10.0
"""How long the reaper of a local Ray keeps killing its leftovers after the sweep died, seconds."""


def start_reaper(folder: Path) -> subprocess.Popen | None:
    """Start the reaper (:mod:`thomas.experiments.sweep.reaper`) of this sweep's local Ray.

    It waits for the sweep process to die, then for :data:`REAPER_GRACE_S` kills every process
    that holds a file open in the sweep's Ray session folder under ``folder``. Linux only (it
    reads ``/proc``); elsewhere no reaper is started and ``None`` is returned.
    """
    if not Path("/proc/self/fd").is_dir():
        return None
    return subprocess.Popen(
        [sys.executable, "-I", reaper.__file__, str(os.getpid()), str(folder), str(PARENT_POLL_S),
         str(REAPER_GRACE_S)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)
