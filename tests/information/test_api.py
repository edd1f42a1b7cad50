"""The public surface of thomas.information: the short imports work and the module paths too."""

from __future__ import annotations

import importlib

import numpy as np

import thomas.information as information


def test_short_imports_work():
    from thomas.information import (  # noqa: F401
        benjamini_hochberg,
        circular_shift_test,
        entropy,
        mutual_information,
        p_star,
        schedule_redraw_test,
    )

    assert entropy([5, 5, 5, 5]) == 2.0
    assert mutual_information([0, 1, 0, 1], [0, 1, 0, 1]) == 1.0


def test_all_names_exist_and_module_paths_still_work():
    for name in information.__all__:
        assert hasattr(information, name), name
    assert len(set(information.__all__)) == len(information.__all__)
    for module in ("entropy", "mutual_information", "significance", "bounds"):
        importlib.import_module(f"thomas.information.{module}")
    from thomas.information.entropy import ESTIMATORS
    from thomas.information.significance import circular_shift_mi

    assert ESTIMATORS is information.ESTIMATORS
    assert circular_shift_mi is information.circular_shift_mi
    assert np.isfinite(information.p_star(1000, 0.1))
