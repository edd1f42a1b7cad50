"""A reference run: the default button-learning loop on classic panel 0 makes the same pushes as before.

``tests/data/buttons_reference_seed0.csv`` holds the first 20 training pushes and 5 evaluation pushes
of ``ButtonsConfig(n_pushes=20, seed=0, panel_seed=0, checkpoints=(20,), n_eval_pushes=5,
novel_panel_seeds=(1001,))``, recorded with the code before off-tip contacts, audio-density labels
and the other run options existed. With their defaults a run must stay the same push for push:
behaviours drawn, patch chosen, where the finger landed and what was heard.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("mujoco")

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "buttons_reference_seed0.csv"


def test_default_run_repeats_the_reference_pushes():
    from thomas.buttons.config import ButtonsConfig
    from thomas.buttons.loop import run_buttons

    reference = pd.read_csv(REFERENCE)
    config = ButtonsConfig(n_pushes=20, seed=0, panel_seed=0, checkpoints=(20,), n_eval_pushes=5,
                           novel_panel_seeds=(1001,))
    pushes = run_buttons(config).pushes.reset_index(drop=True)
    assert len(pushes) == len(reference)
    assert pushes["phase"].tolist() == reference["phase"].tolist()
    for column in ("training_pushes", "chosen_patch", "observed_patch", "pressed_button"):
        assert pushes[column].tolist() == reference[column].tolist(), column
    assert pushes["buzzer_detected"].astype(bool).tolist() == reference["buzzer_detected"].tolist()
    behaviours = pushes[["b0", "b1", "b2", "b3"]].to_numpy(float)
    np.testing.assert_allclose(behaviours, reference[["b0", "b1", "b2", "b3"]].to_numpy(float),
                               rtol=0, atol=1e-12)
