"""The local engine: a pool of spawned worker processes, rebuilt when a worker dies."""

from __future__ import annotations

import contextlib
import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context

from thomas.experiments.sweep.engine import (DEFAULT_MAX_ATTEMPTS, PARENT_POLL_S, Outcome,
                                              SweepEngine, _execute, _format_error)


def _die_with_parent(parent_pid: int) -> None:
    """Worker initializer: exit as soon as the sweep process is gone (killed, even by SIGKILL),
    instead of finishing its run as an orphan. A daemon thread polls the parent pid."""

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(PARENT_POLL_S)

    threading.Thread(target=watch, name="thomas-parent-watch", daemon=True).start()


class LocalEngine(SweepEngine):
    """A pool of spawned worker processes, rebuilt when a worker dies.

    Parameters
    ----------
    workers : int, optional
        Processes (default: CPU count).
    max_attempts : int
        Tries per run when workers die under it.
    """

    def __init__(self, *, workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS):
        self.workers = workers or os.cpu_count() or 1
        self.max_attempts = max_attempts

    def run(self, function, tasks):
        queue = list(reversed(tasks))  # pop() from the end keeps spec order
        attempts: dict[int, int] = {}
        context = get_context("spawn")
        while queue:
            in_flight: dict = {}
            with ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                     initializer=_die_with_parent,
                                     initargs=(os.getpid(),)) as pool, _stopped_on_exit(pool):
                broken = False
                while (queue or in_flight) and not broken:
                    # At most `workers` runs in flight, so a dead worker costs only those runs.
                    while queue and len(in_flight) < self.workers:
                        task = queue.pop()
                        try:
                            future = pool.submit(_execute, function, task.config, task.seed)
                        except BrokenProcessPool:  # a worker died since the last wait()
                            queue.append(task)
                            broken = True
                            break
                        in_flight[future] = task
                    if broken or not in_flight:
                        break
                    done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                    for future in done:
                        try:
                            frame, elapsed = future.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        except Exception as error:  # the experiment raised: a failed run
                            yield Outcome(in_flight.pop(future), error=_format_error(error))
                        else:
                            yield Outcome(in_flight.pop(future), frame=frame, elapsed_s=elapsed)
                for future in list(in_flight):  # finished before the pool broke: keep them
                    if future.done() and not isinstance(future.exception(), BrokenProcessPool):
                        task = in_flight.pop(future)
                        if future.exception() is None:
                            frame, elapsed = future.result()
                            yield Outcome(task, frame=frame, elapsed_s=elapsed)
                        else:
                            yield Outcome(task, error=_format_error(future.exception()))
            for task in in_flight.values():  # the pool broke under these runs
                attempts[id(task)] = attempts.get(id(task), 0) + 1
                if attempts[id(task)] >= self.max_attempts:
                    yield Outcome(task, error=f"worker process died {attempts[id(task)]} times")
                else:
                    queue.append(task)


@contextlib.contextmanager
def _stopped_on_exit(pool: ProcessPoolExecutor):
    """Kill the pool's workers when the sweep stops early (SIGTERM, Ctrl-C, an error): their runs
    are not recorded anyway, and waiting for them would delay the exit by a whole run."""
    try:
        yield
    except BaseException:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
