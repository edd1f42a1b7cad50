"""The button-learning loop: on a small synthetic doorbell env (tests only), and on the real env.

The synthetic env implements only the part of the Gymnasium interface the loop uses (``reset``,
``step``, ``action_space.low/high/dtype``, ``unwrapped``), without importing gymnasium, so these
tests run on a core-only install; the real-env test skips without the ``sim`` extra.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from thomas.buttons import ButtonsConfig, detection_auc, patch_labels, run_buttons

HEIGHT, WIDTH = 120, 160
BUTTON = (slice(40, 80), slice(60, 110))  # rows, columns of the functional region
NOISE_PX = 2.0


class _FakeDoorbell:
    """A flat grey panel with one textured button; the finger lands at an affine map of b."""

    def __init__(self, panel_seed: int):
        self.panel_seed = panel_seed
        self.action_space = SimpleNamespace(low=np.full(2, -1.0), high=np.full(2, 1.0), dtype=np.float64)
        self.np_random = np.random.default_rng()
        shift = panel_seed % 3 * 10
        self.rows = slice(BUTTON[0].start - shift, BUTTON[0].stop - shift)
        self.cols = slice(BUTTON[1].start + shift, BUTTON[1].stop + shift)
        pattern = np.random.default_rng(panel_seed).integers(0, 256, (HEIGHT, WIDTH, 3))
        image = np.full((HEIGHT, WIDTH, 3), 120, np.uint8)
        image[self.rows, self.cols] = pattern[self.rows, self.cols]
        self.image = image

    @property
    def unwrapped(self):
        return self

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        return self.image.copy(), {}

    def close(self):
        pass

    def functional_mask(self):
        mask = np.zeros((HEIGHT, WIDTH), bool)
        mask[self.rows, self.cols] = True
        return mask

    def board_mask(self):
        mask = np.zeros((HEIGHT, WIDTH), bool)
        mask[10:110, 20:150] = True
        return mask

    def button_mask(self):
        mask = self.functional_mask().copy()
        mask[self.rows.start - 10 : self.rows.stop + 10, self.cols.start - 10 : self.cols.stop + 10] = True
        return mask

    def patch_truth(self):
        """Live = cap patches, look-alike = the housing rim around them, reachable = the board."""
        live = patch_labels(self.functional_mask())
        return SimpleNamespace(live=live, lookalike=patch_labels(self.button_mask()) & ~live,
                               reachable=patch_labels(self.board_mask()))

    def step(self, action):
        action = np.asarray(action, float)
        x = (action[0] + 1.0) / 2.0 * (WIDTH - 1) + self.np_random.normal(0, NOISE_PX)
        y = (action[1] + 1.0) / 2.0 * (HEIGHT - 1) + self.np_random.normal(0, NOISE_PX)
        inside = self.functional_mask()[int(np.clip(y, 0, HEIGHT - 1)), int(np.clip(x, 0, WIDTH - 1))]
        info = {"press_location_px": (x, y), "buzzer_detected": bool(inside),
                "buzzer_true": bool(inside), "pressed_button": 0 if inside else None}
        return self.image.copy(), 0.0, True, False, info


def _config(**overrides):
    settings = dict(strategy="uncertainty_reduction", n_pushes=40, seed=3, panel_seed=0,
                    n_candidates=50, checkpoints=(10, 40), n_eval_pushes=10,
                    novel_panel_seeds=(1,), push_depth=None)
    settings.update(overrides)
    return ButtonsConfig(**settings)


@pytest.mark.parametrize("landing", ["point", "distribution"])
def test_loop_learns_on_synthetic_panel_and_logs_every_push(landing):
    result = run_buttons(_config(landing=landing), env_factory=_FakeDoorbell)
    pushes = result.pushes
    assert (pushes.phase == "train").sum() == 40
    assert (pushes.phase == "eval").sum() == 20
    for column in ("b0", "b1", "chosen_patch", "observed_x", "buzzer_detected", "buzzer_true",
                   "visual_p_buzzer", "forward_error_px"):
        assert column in pushes
    train = pushes[pushes.phase == "train"]
    # the forward model learns the affine map: late predictions within a few patches
    assert train.forward_error_px.iloc[-10:].median() < 15.0
    final = result.evaluation.iloc[-1]
    chance = _FakeDoorbell(0).functional_mask().mean()
    assert final.success_rate > chance + 0.3
    assert result.novel_buzzer_probability.shape == (HEIGHT // 10, WIDTH // 10)


def test_landing_distribution_loop_records_every_measure_at_every_checkpoint():
    result = run_buttons(_config(landing="distribution", strategy="uncertainty_then_exploit",
                                 switch_threshold_bits=1e9, switch_patience=3, checkpoints=(10, 20, 30, 40)),
                         env_factory=_FakeDoorbell)
    evaluation = result.evaluation
    assert list(evaluation.training_pushes) == [10, 20, 30, 40]
    for column in ("success_rate", "landing_in_chosen_rate", "auc_mean", "auc_board_mean",
                   "auc_in_buttons_mean", "h_m_given_v_image_bits", "eval_forward_error_px",
                   "train_forward_error_px", "switch_push", "ap_mean", "lookalike_ap_mean",
                   "precision_at_k_mean", "log_loss_bits_mean", "brier_mean", "h_m_reachable_bits",
                   "h_m_given_v_reachable_bits", "i_m_v_reachable_bits", "surprise_bits_mean"):
        assert evaluation[column].notna().all(), column
    train = result.pushes[result.pushes.phase == "train"]
    used = train[train.forward_model_used]
    # the switch comes from the strategy's own signal: patience decisions after the warm-up
    assert result.summary["switch_push"] == used.training_pushes.iloc[2]
    assert not used.exploring.iloc[2:].any() and used.exploring.iloc[:2].all()
    assert (evaluation.switch_push == result.summary["switch_push"]).all()
    assert used.landing_p_chosen.between(0, 1).all()
    final = evaluation.iloc[-1]
    assert final.success_rate > _FakeDoorbell(0).functional_mask().mean() + 0.3
    for key in ("final_success_rate", "final_auc_mean", "final_auc_in_buttons_mean",
                "pushes_to_first_reliable", "final_auc_board_mean", "final_landing_in_chosen_rate"):
        assert key in result.summary


def test_checkpoints_without_evaluation_pushes_still_record_the_models_measures():
    result = run_buttons(_config(n_pushes=20, n_eval_pushes=0, checkpoints=(10, 20)),
                         env_factory=_FakeDoorbell)
    evaluation = result.evaluation
    assert evaluation.success_rate.isna().all() and evaluation.landing_in_chosen_rate.isna().all()
    assert evaluation[["auc_mean", "auc_board_mean", "h_m_given_v_image_bits", "ap_mean"]].notna().all().all()
    assert (result.pushes.phase == "train").all()


def test_evaluation_never_changes_training():
    with_eval = run_buttons(_config(n_pushes=20), env_factory=_FakeDoorbell).pushes
    without = run_buttons(_config(n_pushes=20, n_eval_pushes=0, checkpoints=()),
                          env_factory=_FakeDoorbell).pushes
    columns = ["b0", "b1", "chosen_patch", "observed_x", "observed_y", "buzzer_detected"]
    a = with_eval.loc[with_eval.phase == "train", columns].reset_index(drop=True)
    b = without.loc[without.phase == "train", columns].reset_index(drop=True)
    assert a.equals(b)


def test_same_seed_same_run_other_seed_other_run():
    first = run_buttons(_config(n_pushes=15, checkpoints=()), env_factory=_FakeDoorbell).pushes
    again = run_buttons(_config(n_pushes=15, checkpoints=()), env_factory=_FakeDoorbell).pushes
    other = run_buttons(_config(n_pushes=15, checkpoints=(), seed=4), env_factory=_FakeDoorbell).pushes
    assert first[["b0", "b1"]].equals(again[["b0", "b1"]])
    assert not first[["b0", "b1"]].equals(other[["b0", "b1"]])


@pytest.mark.parametrize(
    ("overrides", "message"),
    [({"n_pushes": 0}, "n_pushes"), ({"smoothing": -1.0}, "smoothing"),
     ({"strategy": "curiosity"}, "uncertainty_reduction"), ({"novel_panel_seeds": (0,)}, "novel"),
     ({"landing": "gaussian"}, "point, distribution"), ({"exploit_criterion": "x"}, "seed, ring"),
     ({"switch_threshold_bits": -0.1}, "switch_threshold_bits"), ({"switch_patience": 0}, "switch_patience"),
     ({"n_candidates": 0}, "n_candidates")],
)
def test_impossible_settings_rejected(overrides, message):
    with pytest.raises(ValueError, match=message):
        _config(**overrides)


def test_patch_labels_majority_and_auc():
    mask = np.zeros((20, 30), bool)
    mask[0:10, 0:6] = True  # 60% of patch 0
    mask[10:20, 20:24] = True  # 40% of patch 5
    np.testing.assert_array_equal(patch_labels(mask), [1, 0, 0, 0, 0, 0])
    labels = np.array([0, 1, 0, 1], bool)
    assert detection_auc(np.array([0.1, 0.9, 0.2, 0.8]), labels) == 1.0
    assert np.isnan(detection_auc(np.ones(4), np.zeros(4, bool)))


def test_cli_rejects_impossible_settings_with_exit_2(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    runner = CliRunner()
    for arguments, message in (
        (["--pushes", "0"], "--pushes"),
        (["--smoothing", "-0.5"], "--smoothing"),
        (["--strategy", "curiosity"], "uncertainty_reduction"),
        (["--strategy", "curiosity"], "uncertainty_then_exploit"),
        (["--landing", "gaussian"], "point, distribution"),
        (["--exploit-criterion", "greedy"], "seed, ring"),
        (["--candidates", "0"], "--candidates"),
        (["--candidates", "1000000000"], "--candidates: must be an integer in [1, 100000], got 1000000000"),
        (["--eval-pushes", "99999999"], "--eval-pushes: must be an integer in [0, 10000], got 99999999"),
        (["--pushes", "10000000"], "--pushes: must be an integer in [1, 1000000], got 10000000"),
        (["--switch-threshold", "-0.1"], "--switch-threshold"),
        (["--switch-patience", "0"], "--switch-patience"),
    ):
        out = tmp_path / "out"
        result = runner.invoke(app, ["buttons", *arguments, "--out", str(out)])
        assert result.exit_code == 2, result.output
        assert message in result.output
        assert not out.exists()  # nothing written


def test_real_env_few_pushes_end_to_end(tmp_path):
    """The shipped loop on the MuJoCo doorbell panel: a few pushes, results and figures on disk."""
    pytest.importorskip("gymnasium")
    pytest.importorskip("mujoco")
    from thomas.buttons.figures import write_figures
    from thomas.buttons import save_result

    config = ButtonsConfig(strategy="uncertainty_reduction", n_pushes=8, seed=0,
                           checkpoints=(8,), n_eval_pushes=3, novel_panel_seeds=(1001,))
    result = run_buttons(config)
    pushes = result.pushes
    assert len(pushes) == 11
    train = pushes[pushes.phase == "train"]
    assert train.observed_x.notna().all()  # the fingertip is tracked on every push
    assert train.forward_model_used.iloc[-1]  # past the random warm-up, predictions are used
    assert np.isfinite(result.evaluation.auc_mean.iloc[-1])
    assert np.isfinite(result.evaluation.auc_board_mean.iloc[-1])
    board = result.novel_board_patches
    assert 0.2 < board.mean() < 0.95  # the panel, not the walls around it
    assert board.reshape(-1)[result.novel_functional_patches.reshape(-1)].all()  # caps are on it
    assert set(pushes.buzzer_detected.unique()) <= {True, False}
    paths = save_result(result, tmp_path)
    figures = write_figures(tmp_path)
    assert all(path.stat().st_size > 0 for path in [*paths.values(), *figures.values()])


def test_detection_measures_over_reachable_patches_and_the_curve_summary():
    from sklearn.metrics import average_precision_score

    result = run_buttons(_config(checkpoints=(10, 20, 40)), env_factory=_FakeDoorbell)
    final = result.evaluation.iloc[-1]
    truth = _FakeDoorbell(1).patch_truth()
    scores = result.novel_buzzer_probability.reshape(-1)
    # AP over S (the board) only, against sklearn; look-alike AP over caps and rim only
    assert final.ap_mean == pytest.approx(average_precision_score(truth.live[truth.reachable],
                                                                  scores[truth.reachable]))
    confusable = truth.reachable & (truth.live | truth.lookalike)
    assert final.lookalike_ap_mean == pytest.approx(average_precision_score(truth.live[confusable],
                                                                            scores[confusable]))
    summary = result.summary
    assert summary["final_ap_mean"] == final.ap_mean
    assert summary["final_log_loss_mean"] == final.log_loss_bits_mean
    reached = result.evaluation.training_pushes[result.evaluation.success_rate >= 0.9]
    assert summary["pushes_to_success_90"] == (float(reached.iloc[0]) if len(reached) else None)
    assert summary["aulc_success"] is None  # checkpoints 10..150 not both in this run
    train = result.pushes[result.pushes.phase == "train"]
    # the first push is predicted by the untrained model, Pr = 1/2: one bit of surprise
    assert train.surprise_bits.iloc[0] == pytest.approx(1.0)
    assert (train.surprise_bits.dropna() >= 0).all()
    # I(M; V) = H(M) - H(M|V) >= 0 over S, and below H(M) <= 1 bit
    assert (train.i_m_v_reachable_bits >= 0).all()
    np.testing.assert_allclose(train.h_m_reachable_bits - train.h_m_given_v_reachable_bits,
                               train.i_m_v_reachable_bits, atol=1e-12)
    assert (train.h_m_reachable_bits <= 1.0 + 1e-12).all()


def test_learning_curves_draw_one_band_per_strategy_and_measure():
    import pandas as pd

    from thomas.buttons.figures import plot_learning_curves

    rows = [{"measure": m, "strategy": s, "training_pushes": p, "mean": 0.5, "low": 0.4, "high": 0.6}
            for m in ("ap_mean", "success_rate") for s in ("random", "uncertainty_reduction") for p in (10, 50, 150)]
    figure = plot_learning_curves(pd.DataFrame(rows), {"success_rate": "success", "ap_mean": "AP"})
    axes = figure.axes
    assert [ax.get_ylabel() for ax in axes] == ["success", "AP"]
    assert all(len(ax.lines) == 2 and len(ax.collections) == 2 for ax in axes)
    np.testing.assert_array_equal(axes[0].lines[0].get_xdata(), [10, 50, 150])
