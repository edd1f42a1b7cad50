"""The self-detection control study: :mod:`thomas.analysis.control_study` with the protocol of
the registered ``selfdetect_move`` experiment (:data:`MOVE_PROTOCOL`).

The statistics live in :mod:`thomas.analysis` (per run: :mod:`thomas.analysis.control_response`;
across runs: :mod:`thomas.analysis.control_study`); the per-run ones are importable from here
too, for the experiments that use them.
"""

from __future__ import annotations

import pandas as pd

from thomas.analysis.control_response import (DEFAULT_LOOP_GRID, SWITCH_PERSISTENCE, fall_time,
                                               half_recovery_time, loop_area, settle_time,
                                               switch_index)
from thomas.analysis.control_study import ControlStudy, MoveProtocol, analyse_control_study
from thomas.experiments.perturbation import MOVE_DEFAULTS

__all__ = [
    "DEFAULT_LOOP_GRID",
    "SWITCH_PERSISTENCE",
    "MOVE_PROTOCOL",
    "loop_area",
    "switch_index",
    "settle_time",
    "half_recovery_time",
    "fall_time",
    "analyse_selfdetect_control_study",
]

MOVE_PROTOCOL = MoveProtocol.from_config(MOVE_DEFAULTS)
"""When the perturbation of a ``selfdetect_move`` run starts and ends, and its window."""


def analyse_selfdetect_control_study(sweep: pd.DataFrame, move: pd.DataFrame, delay: pd.DataFrame,
                                     *, seed: int = 0) -> ControlStudy:
    """:func:`thomas.analysis.control_study.analyse_control_study` of the three collected sweeps
    (coupling sweep, move, delay change) with :data:`MOVE_PROTOCOL`, seeded by ``seed``."""
    return analyse_control_study(sweep, move, delay, protocol=MOVE_PROTOCOL, seed=seed)
