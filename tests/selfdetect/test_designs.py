"""Babbling designs of the synthetic generator: which joints each command sets, and reaches that
grow with the carried joints' target changes (so every design carries the body schema)."""

import numpy as np
import pytest
from scipy import stats

from thomas.errors import InputError
from thomas.selfdetect import synthetic_recording
from thomas.selfdetect.synthetic import ARM_JOINT_PROBABILITY


@pytest.mark.parametrize("design", ["single", "all", "subset"])
def test_each_design_sets_the_joints_it_says(design):
    recording = synthetic_recording(0, duration_s=400.0, fps=15.0, n_arm=5, babbling=design)
    assert recording.babbling == design
    per_command = recording.commands.groupby("t")["joint"].agg(list)
    sizes = per_command.map(len).to_numpy()
    if design == "single":
        assert (sizes == 1).all()
        counts = recording.commands["joint"].value_counts().reindex([f"j{j}" for j in range(5)]).to_numpy()
        assert stats.chisquare(counts).pvalue > 0.001  # one joint, uniform
    elif design == "all":
        assert (sizes == 5).all()
    else:
        # Bernoulli(0.6) per joint, conditioned on at least one
        expected = stats.binom.pmf(np.arange(1, 6), 5, ARM_JOINT_PROBABILITY)
        expected[0] += (1 - ARM_JOINT_PROBABILITY) ** 5
        observed = np.bincount(sizes, minlength=6)[1:]
        assert stats.chisquare(observed, expected / expected.sum() * sizes.size).pvalue > 0.001
    assert recording.joints["arm0"] == ("j0",)
    assert recording.joints["hand0"] == tuple(f"j{j}" for j in range(5))
    assert recording.commands["target"].abs().max() <= 1.5


def test_unknown_design_is_refused():
    with pytest.raises(InputError, match="babbling"):
        synthetic_recording(0, babbling="some")


def test_single_joint_babbling_moves_a_link_only_with_the_joints_that_carry_it():
    """Net displacement of arm0 over each command's response window: large after j0's commands,
    jitter-sized after the others'; and growing with j0's target change (Spearman)."""
    recording = synthetic_recording(8, duration_s=300.0, fps=30.0, n_arm=5, babbling="single", jitter_px=0.5,
                                    max_dropout=0.0, delay_s=0.3)
    tracks = recording.tracks[recording.tracks["feature"] == "arm0"].set_index("t")[["x", "y"]]
    commands = recording.commands.reset_index(drop=True)
    previous = {}
    sizes, changes, carried = [], [], []
    times = commands["t"].to_numpy()
    for i, row in commands.iterrows():
        end = times[i + 1] if i + 1 < len(times) else np.inf
        window = tracks[(tracks.index >= row.t + 0.3) & (tracks.index < end + 0.3)]
        change = abs(row.target - previous.get(row.joint, 0.0))
        previous[row.joint] = row.target
        if len(window) < 2:
            continue
        sizes.append(float(np.hypot(*(window.iloc[-1] - window.iloc[0]))))
        changes.append(change)
        carried.append(row.joint == "j0")
    sizes, changes, carried = map(np.asarray, (sizes, changes, carried))
    assert np.median(sizes[~carried]) < 2.0  # jitter only
    assert np.median(sizes[carried]) > 5.0
    assert stats.spearmanr(changes[carried], sizes[carried]).statistic > 0.5
