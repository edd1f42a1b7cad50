"""Local refinement of the candidates (issue 10, item 3): draws, decisions on a fixed model, runs."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from thomas.buttons import ButtonLearner, ButtonsConfig, run_buttons
from thomas.buttons.refinement import (
    DEFAULT_N_REFINED_CANDIDATES,
    REFINE_STD_FRACTION,
    elite_positions,
    refine_behaviours,
)
from thomas.errors import InputError
from thomas.exploration import make_strategy

HEIGHT, WIDTH = 120, 160
LOW, HIGH = np.full(2, -1.0), np.full(2, 1.0)


def test_elites_are_the_highest_scores_best_first_with_ties_in_order():
    scores = np.array([0.1, 0.9, 0.5, 0.9, -2.0, 0.7])
    np.testing.assert_array_equal(elite_positions(scores, 3), [1, 3, 5])
    np.testing.assert_array_equal(elite_positions(scores[:2], 5), [1, 0])
    with pytest.raises(InputError, match="n_elites"):
        elite_positions(scores, 0)
    with pytest.raises(InputError, match="NaN"):
        elite_positions(np.array([0.0, np.nan]))


def test_refined_behaviours_stay_in_the_box_and_keep_fixed_components():
    low, high = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 0.5, 3.0])
    free = np.array([True, True, False])
    elites = np.array([[1.0, 0.5, 2.5], [-1.0, 0.0, 2.5]])  # on the box's corners
    new = refine_behaviours(elites, 1000, low, high, free, np.random.default_rng(0), std_fraction=0.3)
    assert new.shape == (1000, 3)
    assert np.all(new >= low) and np.all(new <= high)
    np.testing.assert_array_equal(new[:, 2], 2.5)
    assert 0.4 < np.mean(new[0::2, 0] == 1.0) < 0.6  # about half of them clipped to the corner
    # round robin: even draws around the first elite, odd ones around the second
    narrow = refine_behaviours(elites, 100, low, high, free, np.random.default_rng(0), std_fraction=0.05)
    assert np.all(narrow[0::2, 0] > 0.5) and np.all(narrow[1::2, 0] < -0.5)
    assert refine_behaviours(elites, 0, low, high, free, np.random.default_rng(0)).shape == (0, 3)


def test_refinement_noise_is_gaussian_with_the_documented_std():
    rng = np.random.default_rng(1)
    n = 4000
    new = refine_behaviours(np.zeros((1, 2)), n, LOW, HIGH, np.ones(2, bool), rng)
    deviation = new / (REFINE_STD_FRACTION * (HIGH - LOW))
    for column in deviation.T:
        # the sample variance of n standard normals: (n - 1) s^2 ~ chi2(n - 1)
        statistic = (n - 1) * column.var(ddof=1)
        assert stats.chi2.ppf(0.0005, n - 1) < statistic < stats.chi2.ppf(0.9995, n - 1)
        assert stats.kstest(column, "norm").pvalue > 1e-3


def test_same_generator_same_draws():
    args = (np.array([[0.2, -0.3]]), 7, LOW, HIGH, np.ones(2, bool))
    first = refine_behaviours(*args, np.random.default_rng(5))
    np.testing.assert_array_equal(first, refine_behaviours(*args, np.random.default_rng(5)))
    assert not np.array_equal(first, refine_behaviours(*args, np.random.default_rng(6)))


@pytest.mark.parametrize(("kwargs", "message"), [({"n_new": -1}, "n_new"), ({"n_new": 2.5}, "n_new"),
                                                 ({"std_fraction": 0.0}, "std_fraction"),
                                                 ({"elites": np.zeros((0, 2))}, "elites")])
def test_refinement_rejects_bad_input(kwargs, message):
    arguments = {"elites": np.zeros((1, 2)), "n_new": 3, "low": LOW, "high": HIGH,
                 "free": np.ones(2, bool), "rng": np.random.default_rng(0), **kwargs}
    with pytest.raises(InputError, match=message):
        refine_behaviours(**arguments)


def _trained_learner(seed: int) -> ButtonLearner:
    """A learner after 60 synthetic presses: affine landing map, one rectangular button."""
    config = ButtonsConfig(n_pushes=1, seed=seed, n_candidates=40, checkpoints=(), n_eval_pushes=0,
                           novel_panel_seeds=(1,), push_depth=None, landing="distribution",
                           n_refined_candidates=0)
    rng = np.random.default_rng(seed)
    n_patches = (HEIGHT // 10) * (WIDTH // 10)
    features = rng.normal(size=(n_patches, 6))
    learner = ButtonLearner(features, (HEIGHT, WIDTH), LOW, HIGH, config, rng)
    for behaviour in rng.uniform(-1, 1, (60, 2)):
        x = (behaviour[0] + 1) / 2 * (WIDTH - 1) + rng.normal(0, 2)
        y = (behaviour[1] + 1) / 2 * (HEIGHT - 1) + rng.normal(0, 2)
        learner.learn(behaviour, (x, y), bool(60 <= x < 110 and 40 <= y < 80))
    return learner


@pytest.mark.parametrize("criterion", ["seed", "ring"])
def test_refined_exploitation_never_scores_worse_on_a_fixed_model(criterion):
    """Exploitation's behaviour scores do not depend on the other candidates, so the K + N
    candidates' best is at least the K candidates' best (the same K: drawn first, same stream)."""
    learner = _trained_learner(0)
    exploit = make_strategy("exploitation", criterion=criterion)
    refined_config = replace(learner.config, n_refined_candidates=30)
    better = 0
    for seed in range(20):
        plain = learner.propose(exploit, np.random.default_rng(seed))
        learner.config = refined_config
        refined = learner.propose(exploit, np.random.default_rng(seed))
        learner.config = replace(refined_config, n_refined_candidates=0)
        assert refined["score"] >= plain["score"]
        assert not plain["refined_choice"]
        better += refined["score"] > plain["score"]
    assert better >= 10  # refinement finds a better-aimed behaviour in most decisions


def _fake_env(panel_seed: int):
    """Minimal doorbell stand-in: the finger lands at an affine map of b (2-D box)."""
    image = np.full((HEIGHT, WIDTH, 3), 120, np.uint8)
    image[40:80, 60:110] = np.random.default_rng(panel_seed).integers(0, 256, (40, 50, 3))
    functional = np.zeros((HEIGHT, WIDTH), bool)
    functional[40:80, 60:110] = True
    env = SimpleNamespace(action_space=SimpleNamespace(low=LOW, high=HIGH, dtype=np.float64),
                          np_random=np.random.default_rng(), functional_mask=lambda: functional,
                          board_mask=lambda: np.ones((HEIGHT, WIDTH), bool),
                          button_mask=lambda: functional, close=lambda: None)
    env.unwrapped = env

    def reset(*, seed=None, options=None):
        if seed is not None:
            env.np_random = np.random.default_rng(seed)
        return image.copy(), {}

    def step(action):
        x = (action[0] + 1) / 2 * (WIDTH - 1) + env.np_random.normal(0, 2)
        y = (action[1] + 1) / 2 * (HEIGHT - 1) + env.np_random.normal(0, 2)
        inside = bool(functional[int(np.clip(y, 0, HEIGHT - 1)), int(np.clip(x, 0, WIDTH - 1))])
        return image.copy(), 0.0, True, False, {"press_location_px": (x, y), "buzzer_detected": inside,
                                                "buzzer_true": inside, "pressed_button": None}

    env.reset, env.step = reset, step
    return env


def test_refined_runs_are_reproducible_and_differ_from_unrefined():
    config = ButtonsConfig(n_pushes=15, seed=2, n_candidates=30, checkpoints=(15,), n_eval_pushes=5,
                           novel_panel_seeds=(1,), push_depth=None, n_refined_candidates=20)
    first = run_buttons(config, env_factory=_fake_env).pushes
    again = run_buttons(config, env_factory=_fake_env).pushes
    plain = run_buttons(replace(config, n_refined_candidates=0), env_factory=_fake_env).pushes
    assert first[["b0", "b1", "chosen_patch"]].equals(again[["b0", "b1", "chosen_patch"]])
    assert not first[["b0", "b1"]].equals(plain[["b0", "b1"]])
    assert first.refined_choice.any() and not plain.refined_choice.any()
    assert first[["b0", "b1"]].abs().le(1.0).all().all()


@pytest.mark.parametrize(("overrides", "message"),
                         [({"n_refined_candidates": -1}, "n_refined_candidates must be an integer >= 0"),
                          ({"n_refined_candidates": 1.5}, "n_refined_candidates must be an integer >= 0"),
                          ({"n_refined_candidates": True}, "n_refined_candidates must be an integer >= 0"),
                          ({"n_refined_candidates": 5, "landing": "point"}, "needs landing='distribution'")])
def test_config_rejects_bad_refinement(overrides, message):
    with pytest.raises(InputError, match=message):
        ButtonsConfig(**overrides)


def test_cli_rejects_bad_refine_with_exit_2_and_writes_nothing(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    runner = CliRunner()
    for arguments, message in ((["--refine", "-1"], "--refine: must be an integer in [0, 100000], got -1"),
                               (["--refine", "5", "--landing", "point"], "--refine needs --landing distribution")):
        out = tmp_path / "out"
        result = runner.invoke(app, ["buttons", *arguments, "--out", str(out)])
        assert result.exit_code == 2, result.output
        assert message in result.output
        assert len(result.output.strip().splitlines()) == 1
        assert not out.exists()


def test_default_refines_landing_aware_decisions_only():
    assert ButtonsConfig().refined_candidates == DEFAULT_N_REFINED_CANDIDATES == 100
    assert ButtonsConfig(landing="point").refined_candidates == 0
    assert ButtonsConfig(n_refined_candidates=0).refined_candidates == 0
    assert ButtonsConfig(landing="point", n_refined_candidates=0).refined_candidates == 0
