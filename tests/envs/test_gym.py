"""Gymnasium environments: check_env, determinism, bad actions, info contract, masks."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("mujoco")

import thomas.envs  # noqa: E402,F401  (registers the ids)
from gymnasium.utils.env_checker import check_env  # noqa: E402


#: Every env registered under the ``thomas/`` namespace, with the kwargs the checks use
#: (MotorBabbling at 5 fps so that a short rollout outlasts the second arm's first gap, 2.5 s at most).
REGISTERED = sorted(env_id for env_id in gym.registry if env_id.startswith("thomas/"))
ROLLOUT = {"thomas/DoorbellPanel-v0": ({}, 3), "thomas/MotorBabbling-v0": ({"fps": 5.0}, 14)}


def test_every_registered_env_is_listed_and_checked():
    assert REGISTERED == sorted(thomas.envs.ENV_IDS) == sorted(ROLLOUT)


@pytest.mark.parametrize("env_id", REGISTERED)
def test_check_env(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
    env.close()


def test_check_env_projected_markers_observation():
    env = gym.make("thomas/MotorBabbling-v0", obs_type="markers").unwrapped
    check_env(env)
    obs, info = env.reset(seed=0)
    assert obs["visible"].sum() >= 9  # most of the 14 markers are in view at the start
    names = [m.name for m in env.world.markers]
    for k in np.flatnonzero(obs["visible"]):  # jitter 0.3 px: visible rows lie on the true projection
        assert np.hypot(*(obs["markers_px"][k] - info["markers_px"][names[k]])) < 3.0
    assert np.all(obs["markers_px"][obs["visible"] == 0] == 0.0)
    env.close()


def _rollout(env_id, seed, **kwargs):
    """Observations, rewards and per-step audio of a rollout of random actions (action seed 5)."""
    options, n_steps = ROLLOUT[env_id]
    env = gym.make(env_id, **options, **kwargs)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(5)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    out = [obs]
    for action in actions:
        obs, reward, _, _, info = env.step(action)
        out += [obs, np.array([reward])]
        if "audio" in info:
            out.append(info["audio"])
    env.close()
    return out


def _same(first, second):
    def equal(a, b):
        if isinstance(a, dict):
            return a.keys() == b.keys() and all(equal(a[k], b[k]) for k in a)
        return np.array_equal(a, b)

    return len(first) == len(second) and all(equal(a, b) for a, b in zip(first, second))


@pytest.mark.parametrize("env_id", REGISTERED)
def test_same_seed_same_rollout(env_id):
    assert _same(_rollout(env_id, 11), _rollout(env_id, 11))


@pytest.mark.parametrize("env_id", REGISTERED)
def test_different_seeds_different_rollouts(env_id):
    """Same actions, different env seeds: the env's own randomness (microphone noise, the second
    arm's schedule and targets) shows in the rollout."""
    assert not _same(_rollout(env_id, 11), _rollout(env_id, 12))


def test_projected_markers_are_deterministic_and_seed_dependent():
    first = _rollout("thomas/MotorBabbling-v0", 3, obs_type="markers")
    assert _same(first, _rollout("thomas/MotorBabbling-v0", 3, obs_type="markers"))
    assert not _same(first, _rollout("thomas/MotorBabbling-v0", 4, obs_type="markers"))


@pytest.mark.parametrize("env_id", REGISTERED)
def test_actions_outside_the_space_raise(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    bad = np.zeros(env.action_space.shape)
    bad[1] = 1.5
    with pytest.raises(ValueError, match="outside the action space"):
        env.step(bad)
    with pytest.raises(ValueError, match="shape|5 finite numbers"):
        env.step(np.zeros(env.action_space.shape[0] + 1))
    env.close()


@pytest.fixture(scope="module")
def doorbell():
    env = gym.make("thomas/DoorbellPanel-v0", panel_seed=0).unwrapped
    env.reset(seed=0)
    yield env
    env.close()


def test_doorbell_info_contract(doorbell):
    centre = doorbell.panel.buttons[0]
    from thomas.sim.panel import PANEL_CENTRE_Z_M

    b = doorbell.controller.behaviour_for_point(-centre.centre_m[0], PANEL_CENTRE_Z_M + centre.centre_m[1])
    obs, reward, terminated, truncated, info = doorbell.step(b.astype(np.float32))
    assert obs.shape == (480, 640, 3) and obs.dtype == np.uint8
    assert info["buzzer_true"] and info["pressed_button"] == 0
    assert info["audio"].dtype == np.float32 and info["audio"].ndim == 1
    assert info["audio_rate_hz"] == 16000
    assert len(info["audio"]) == pytest.approx(info["push_duration_s"] * 16000, abs=2)
    assert reward == float(info["buzzer_detected"])
    x, y = info["press_location_px"]
    tx, ty = info["press_location_true_px"]
    assert np.hypot(x - tx, y - ty) < 3.0
    # The press lands on the cap: its location lies on the functional mask (within a few px).
    mask = doorbell.functional_mask()
    rows, cols = np.nonzero(mask[int(ty) - 4:int(ty) + 5, int(tx) - 4:int(tx) + 5])
    assert rows.size > 0
    assert not terminated and not truncated


def test_observation_is_cached_and_arm_is_parked_out_of_view(doorbell):
    obs1, _ = doorbell.reset(seed=1)
    n_renders = doorbell.camera.n_renders
    obs2, *_ = doorbell.step(doorbell.action_space.sample())
    assert np.array_equal(obs1, obs2)
    assert doorbell.camera.n_renders == n_renders + 1  # only the press frame was rendered
    tracked = doorbell.tracker.track(obs1)
    assert "fingertip" not in tracked


def test_masks(doorbell):
    functional, buttons, board = doorbell.functional_mask(), doorbell.button_mask(), doorbell.board_mask()
    assert functional.shape == (480, 640) and functional.dtype == bool
    assert functional.sum() > 500
    assert np.all(buttons[functional]) and np.all(board[buttons])
    assert board.sum() > buttons.sum() > functional.sum()
    # The panel's extent in the image is that of the board box's 8 corners projected by the camera:
    # the outermost mask pixels' centres lie within one pixel of it.
    from thomas.sim.panel import (PANEL_CENTRE_Z_M, PANEL_FRONT_X_M, PANEL_HALF_HEIGHT_M, PANEL_HALF_WIDTH_M,
                                  PANEL_THICKNESS_M)

    corners = [(x, u, PANEL_CENTRE_Z_M + v) for x in (PANEL_FRONT_X_M, PANEL_FRONT_X_M + PANEL_THICKNESS_M)
               for u in (-PANEL_HALF_WIDTH_M, PANEL_HALF_WIDTH_M) for v in (-PANEL_HALF_HEIGHT_M, PANEL_HALF_HEIGHT_M)]
    pixels, _ = doorbell.camera.project(np.array(corners))
    assert pixels.min() > 0 and pixels[:, 0].max() < 640 and pixels[:, 1].max() < 480  # all in view
    rows, cols = np.nonzero(board)
    assert np.allclose([cols.min() + 0.5, rows.min() + 0.5], pixels.min(axis=0), atol=1.0)
    assert np.allclose([cols.max() + 0.5, rows.max() + 0.5], pixels.max(axis=0), atol=1.0)


def test_novel_panel_differs():
    env = gym.make("thomas/DoorbellPanel-v0", panel_seed=123).unwrapped
    obs, _ = env.reset(seed=0)
    default = gym.make("thomas/DoorbellPanel-v0").unwrapped
    obs0, _ = default.reset(seed=0)
    assert env.panel != default.panel
    assert not np.array_equal(obs, obs0)
    env.close()
    default.close()


def test_random_pushes_ring_sometimes_and_detector_agrees(doorbell):
    doorbell.reset(seed=3)
    rng = np.random.default_rng(3)
    outcomes = []
    for _ in range(40):
        _, _, _, _, info = doorbell.step(rng.uniform(-1, 1, 4))
        outcomes.append((info["buzzer_true"], info["buzzer_detected"]))
    truth, detected = np.array(outcomes).T
    assert 0.025 <= truth.mean() <= 0.4
    assert (truth == detected).mean() >= 0.9


@pytest.mark.slow
def test_detector_accuracy_over_many_env_pushes():
    """The acoustic detector against the physics' ground truth, pushes aimed near caps."""
    from thomas.sim.panel import PANEL_CENTRE_Z_M

    rng = np.random.default_rng(21)
    outcomes = []
    for panel_seed in (7, 8, 9):
        env = gym.make("thomas/DoorbellPanel-v0", panel_seed=panel_seed).unwrapped
        env.reset(seed=panel_seed)
        for _ in range(100):
            button = env.panel.buttons[int(rng.integers(len(env.panel.buttons)))]
            du, dv = rng.uniform(-1.0, 1.0, 2) * np.array(button.housing_half_m)
            try:
                b = env.controller.behaviour_for_point(-(button.centre_m[0] + du),
                                                       PANEL_CENTRE_Z_M + button.centre_m[1] + dv,
                                                       depth=float(rng.uniform(-1, 1)))
            except ValueError:  # housing edge outside the behaviour box: a random push instead
                b = rng.uniform(-1, 1, 4)
            info = env.step(b)[4]
            outcomes.append((info["buzzer_true"], info["buzzer_detected"]))
        env.close()
    truth, detected = np.array(outcomes, dtype=bool).T
    assert truth.sum() >= 50 and (~truth).sum() >= 50
    assert (truth & ~detected).sum() / truth.sum() <= 0.1
    assert (~truth & detected).sum() / (~truth).sum() <= 0.02
