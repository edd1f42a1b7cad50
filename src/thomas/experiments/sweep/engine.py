"""What a sweep engine is: it runs tasks and yields their outcomes as they finish."""

from __future__ import annotations

import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass

import pandas as pd

from thomas.experiments.sweep.registry import ExperimentFn
from thomas.experiments.sweep.spec import RunTask

DEFAULT_MAX_ATTEMPTS = 3
"""Times a run is tried when its worker dies before the run counts as failed."""
PARENT_POLL_S = 0.5
"""How often a worker (or the reaper of a local Ray) checks that the sweep process that started
it is still alive, seconds."""


@dataclass
class Outcome:
    """What one attempt at a run produced: a results table or an error message."""

    task: RunTask
    frame: pd.DataFrame | None = None
    elapsed_s: float = 0.0
    error: str | None = None


def _execute(function: ExperimentFn, config: dict, seed: int) -> tuple[pd.DataFrame, float]:
    start = time.perf_counter()
    frame = function(dict(config), int(seed))
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"experiment returned {type(frame).__name__}, not a pandas DataFrame")
    return frame, time.perf_counter() - start


def _format_error(error: BaseException) -> str:
    return "".join(traceback.format_exception(type(error), error, error.__traceback__))


class SweepEngine(ABC):
    """Runs tasks and yields their :class:`Outcome` as they finish (in any order)."""

    @abstractmethod
    def run(self, function: ExperimentFn, tasks: list[RunTask]) -> Iterator[Outcome]:
        """Execute ``function(task.config, task.seed)`` for every task."""

    def close(self) -> None:
        """Release resources (processes, a local Ray)."""
