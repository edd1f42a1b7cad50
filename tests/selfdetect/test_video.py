"""Self/other segmentation from frames: counts against explicit tables, calibration, power, robustness,
constant memory, the CLI's video branch and its error contract."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from thomas.cli import app
from thomas.errors import InputError
from thomas.information import mutual_information, mutual_information_table
from thomas.information.significance import declustered_p_values
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.regions import MIN_PAIR_FRACTION, RegionSelfDetector, clean_mask, g_statistics
from thomas.selfdetect.synthetic_video import synthetic_video
from thomas.selfdetect.variables import DelayBinning

runner = CliRunner()


def test_g_statistics_is_n_times_plugin_mi_in_nats():
    rng = np.random.default_rng(0)
    for _ in range(20):
        table = rng.integers(0, 30, size=(2, 7))
        table[:, rng.integers(7)] = 0  # an empty delay bin
        statistic, pairs = g_statistics(table[1][None, None, :], table.sum(axis=0)[None, :])
        n = table.sum()
        assert pairs[0] == n
        assert statistic[0, 0] == pytest.approx(n * mutual_information_table(table, base=np.e), rel=1e-10, abs=1e-10)


def _frames_for(moved: np.ndarray, fps: float, patch: int = 2):
    """Frames whose region k of the top row changes between frames t-1 and t exactly when moved[t, k].

    Five rows of mid-grey regions below keep the frame's median (the gain) constant.
    """
    n_frames, n_regions = moved.shape
    level = np.zeros((6, n_regions))
    level[1:] = 128.0
    for t in range(n_frames):
        level[0] = np.where(moved[t], 255.0 - level[0], level[0])
        yield t / fps, np.repeat(np.repeat(level, patch, axis=0), patch, axis=1).astype(np.uint8)


def test_stream_equals_explicit_shifted_tables():
    """MI and p-values from the streamed counts = the same computed from whole series by hand."""
    fps, n_frames, n_regions = 10.0, 400, 6
    rng = np.random.default_rng(1)
    commands = np.cumsum(rng.uniform(0.8, 2.5, size=40))
    commands = commands[commands < n_frames / fps]
    times = np.arange(n_frames) / fps
    binning = DelayBinning(0.2, 1.0)
    last = np.searchsorted(commands, times + 1e-9, side="right") - 1
    delay = np.where(last >= 0, times - commands[np.maximum(last, 0)], np.nan)
    codes = binning.bin(delay)
    moved = rng.random((n_frames, n_regions)) < 0.2
    moved[:, 0] |= (codes >= 0) & (codes <= 1)  # region 0 responds to the commands
    moved[0] = False  # frame 0 has no predecessor: M undefined
    detector = RegionSelfDetector(motion=RegionMotion(patch_px=2, window_s=0, pixel_threshold=100, changed_fraction=1,
                                                               noise_multiplier=0),
                                  binning=binning, min_shift_s=4.0, max_shift_s=12.0, shift_step_s=0.5,
                                  min_onsets=1, cleanup=False)
    results = detector.fit(_frames_for(moved, fps), commands, fps).results_
    m_defined = np.arange(n_frames) >= 1
    pairs0 = m_defined & (codes >= 0)
    for k in range(n_regions):
        expected = mutual_information(moved[pairs0, k].astype(int), codes[pairs0])
        assert results.mi_bits[0, k] == pytest.approx(expected, abs=1e-10)
    # the null, by hand: every shift s both ways, pairs where both sides are defined
    shifts = np.unique(np.round(np.arange(4.0, 12.0 + 1e-9, 0.5) * fps).astype(int))

    def statistic(m, d):
        ok = (d >= 0)
        table = np.zeros((2, binning.n_bins))
        np.add.at(table, (m[ok].astype(int), d[ok]), 1)
        return table.sum() * mutual_information_table(table, base=np.e), ok.sum()

    observed = np.array([statistic(moved[pairs0, k], codes[pairs0])[0] for k in range(n_regions)])
    null_columns, n0 = [], pairs0.sum()
    for s in shifts[::-1]:  # M earlier by s: (M_u, D_{u+s})
        u = np.arange(1, n_frames - s)
        column = [statistic(moved[u, k], codes[u + s]) for k in range(n_regions)]
        if column[0][1] >= MIN_PAIR_FRACTION * n0:
            null_columns.append([c[0] for c in column])
    for s in shifts:  # D earlier by s: (M_t, D_{t-s})
        t = np.arange(max(1, s), n_frames)
        column = [statistic(moved[t, k], codes[t - s]) for k in range(n_regions)]
        if column[0][1] >= MIN_PAIR_FRACTION * n0:
            null_columns.append([c[0] for c in column])
    null = np.array(null_columns).T
    assert results.n_null_shifts == null.shape[1]
    np.testing.assert_allclose(results.p_value[0], declustered_p_values(observed, null), rtol=1e-12)
    assert results.p_value[0, 0] == results.p_value[0].min() < 0.1  # the responding region ranks first


def _fit(video, **options):
    detector = RegionSelfDetector(motion=RegionMotion(patch_px=5), **options)
    return detector.fit(video.frames(), video.command_times_s, video.fps).results_


def _null_p_values(n_videos: int, first_seed: int):
    p_values, any_false = [], 0
    for seed in range(first_seed, first_seed + n_videos):
        video = synthetic_video(seed, width=120, height=90, duration_s=30, n_self=0, n_other=4,
                                blob_px=10, travel_px=6)
        results = _fit(video, cleanup=False)
        p_values.append(results.p_value[results.tested])
        any_false += bool(results.bh_mask.any())
    return np.concatenate(p_values), any_false


def test_calibrated_without_self_regions():
    """No self blob: regions of independent movers pass at about alpha (a coarse check, 6 videos;
    the slow test below is the precise one)."""
    p, any_false = _null_p_values(6, 100)
    assert p.size > 150
    assert np.mean(p <= 0.05) <= 0.12  # ~24 blobs, each region of a blob shares its blob's fate
    assert any_false <= 1


@pytest.mark.slow
def test_calibrated_without_self_regions_many_videos():
    p, any_false = _null_p_values(40, 200)
    assert np.mean(p <= 0.05) <= 0.05 + 0.025  # ~160 blobs: two standard errors
    assert np.mean(p <= 0.01) <= 0.01 + 0.012
    assert any_false <= 5  # P(any) <= alpha per video for BH with no self region: 40 x 0.05 = 2 expected


def test_power_and_no_never_moving_region_under_flicker_and_noise():
    video = synthetic_video(7, duration_s=60, n_self=3, n_other=3, flicker=0.1, noise_sd=3.0)
    results = _fit(video)
    mask = results.pixel_mask(video.height, video.width)
    still = ~video.self_mask & ~video.other_mask
    covered = (mask & video.self_mask).sum() / video.self_mask.sum()
    assert covered >= 0.7
    assert (mask & video.other_mask).sum() <= 0.05 * video.other_mask.sum()
    # a region of never-moving pixels: the grid cells with no self/other pixel in them
    cells = still[: results.shape[0] * 5, : results.shape[1] * 5].reshape(results.shape[0], 5, results.shape[1], 5)
    never = cells.all(axis=(1, 3))
    assert not (results.mask & never).any()


def test_flicker_alone_changes_no_region():
    video = synthetic_video(3, duration_s=12, n_self=0, n_other=0, flicker=0.2)
    stream = RegionMotion(patch_px=5).stream(video.fps, video.height, video.width)
    changed = [stream.update(frame) for _, frame in video.frames()]
    assert sum(c.size for c in changed if c is not None) == 0


def test_memory_does_not_grow_with_length():
    video = synthetic_video(4, width=40, height=40, duration_s=200, n_self=1, n_other=0, blob_px=8, travel_px=4)
    detector = RegionSelfDetector(motion=RegionMotion(patch_px=5)).start(video.fps, 40, 40)
    commands = iter(video.command_times_s)
    next_command = next(commands)
    sizes = {}
    for t, frame in video.frames():
        while next_command is not None and next_command <= t:
            detector.command(next_command)
            next_command = next(commands, None)
        detector.update(t, frame)
        if round(t * video.fps) in (int(60 * video.fps), int(199 * video.fps)):
            sizes[round(t)] = detector.nbytes
    assert sizes[199] <= sizes[60] * 1.05  # the count rows of regions that moved; nothing per frame
    assert detector.results().look_times_s.size < 25


def test_decision_times_and_looks():
    video = synthetic_video(5, duration_s=45, n_self=3, n_other=2)
    results = _fit(video)
    assert results.look_times_s.tolist() == [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0]
    decided = results.decided_at_s[results.mask]
    assert decided.size and np.all(decided <= 45.0)
    assert np.isnan(results.decided_at_s[~results.mask]).all()
    for index in np.flatnonzero(results.mask.ravel()):  # stays self from its decision on
        row, col = divmod(index, results.shape[1])
        later = results.look_times_s >= results.decided_at_s[row, col]
        assert results.look_masks[later, row, col].all()


def test_clean_mask_drops_isolated_regions_and_fills_holes():
    mask = np.zeros((7, 7), dtype=bool)
    mask[1:6, 1:6] = True
    mask[3, 3] = False  # a hole
    mask[0, 6] = True  # isolated
    cleaned = clean_mask(mask)
    assert cleaned[3, 3] and not cleaned[0, 6] and cleaned[1:6, 1:6].all() and cleaned.sum() == 25


@pytest.mark.parametrize("patch", [1, 5, 16, 20])
def test_changed_pixels_per_region_equal_block_sums(patch):
    """The slice-wise region counts = a plain block sum, including patches of more than 255 pixels."""
    rng = np.random.default_rng(patch)
    stream = RegionMotion(patch_px=patch).stream(30.0, 4 * patch - 1, 5 * patch - 1)  # a 3 x 4 grid and a remainder
    changed = rng.random((3 * patch, 4 * patch)) < 0.7
    changed[:patch, :patch] = True  # one region entirely changed: patch**2 pixels
    expected = changed.reshape(3, patch, 4, patch).sum(axis=(1, 3))
    np.testing.assert_array_equal(stream._region_counts(changed), expected)


@pytest.mark.parametrize("options", [dict(patch_px=0), dict(pixel_threshold=0), dict(changed_fraction=1.5),
                                     dict(window_s=-1)])
def test_bad_motion_options(options):
    with pytest.raises(InputError):
        RegionMotion(**options)


@pytest.mark.parametrize("options", [dict(shift_step_s=0), dict(min_shift_s=5, max_shift_s=4), dict(alpha=1.0),
                                     dict(min_onsets=0)])
def test_bad_detector_options(options):
    with pytest.raises(InputError):
        RegionSelfDetector(**options)


def test_frames_out_of_time_order_are_input_error():
    detector = RegionSelfDetector().start(30.0, 20, 20)
    detector.update(1.0, np.zeros((20, 20), np.uint8))
    with pytest.raises(InputError, match="not after the previous frame"):
        detector.update(1.0, np.zeros((20, 20), np.uint8))


def test_frame_of_another_size_is_input_error():
    stream = RegionMotion(patch_px=5).stream(30.0, 20, 20)
    stream.update(np.zeros((20, 20), np.uint8))
    with pytest.raises(InputError, match="frame 1 has shape"):
        stream.update(np.zeros((20, 21), np.uint8))


# --- the CLI's video branch ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def video_files(tmp_path_factory):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    folder = tmp_path_factory.mktemp("video")
    video = synthetic_video(11, width=160, height=120, duration_s=40, n_self=3, n_other=2)
    writer = imageio_ffmpeg.write_frames(str(folder / "video.mp4"), (video.width, video.height), fps=video.fps,
                                         pix_fmt_in="gray", quality=None, macro_block_size=1,
                                         output_params=["-crf", "18"], ffmpeg_log_level="error")
    writer.send(None)
    for _, frame in video.frames():
        writer.send(frame)
    writer.close()
    pd.DataFrame({"t": video.command_times_s, "joint": "waist", "target": 0.1}).to_csv(
        folder / "commands.csv", index=False)
    return folder, video


def test_cli_video_mask_plot_and_json(video_files, tmp_path):
    folder, video = video_files
    mask_path, plot_path = tmp_path / "self.png", tmp_path / "fig.png"
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "video.mp4"),
                                 "--mask", str(mask_path), "--plot", str(plot_path), "--json"])
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    assert document["width"] == 160 and document["height"] == 120 and document["fps"] == 30.0
    assert document["grid"] == {"rows": 12, "columns": 16, "patch_px": 10}
    from PIL import Image

    mask = np.asarray(Image.open(mask_path)) > 0
    assert mask.shape == (120, 160)
    assert (mask & video.self_mask).sum() >= 0.6 * video.self_mask.sum()
    assert (mask & video.other_mask).sum() <= 0.05 * video.other_mask.sum()
    assert plot_path.stat().st_size > 10_000
    selfs = [r for r in document["regions"] if r["self"]]
    assert selfs and all(r["decided_at_s"] is not None for r in selfs)


def test_cli_clocks_that_do_not_overlap_exit_2(video_files, tmp_path):
    folder, video = video_files
    late = tmp_path / "late.csv"
    pd.DataFrame({"t": video.command_times_s + 1000.0, "joint": "waist", "target": 0.1}).to_csv(late, index=False)
    mask_path = tmp_path / "self.png"
    result = runner.invoke(app, ["selfdetect", str(late), str(folder / "video.mp4"), "--mask", str(mask_path)])
    assert result.exit_code == 2
    assert "do not overlap in time" in result.output and len(result.output.strip().splitlines()) == 1
    assert not mask_path.exists()


def test_cli_corrupt_video_exit_2(video_files, tmp_path):
    folder, _ = video_files
    data = (folder / "video.mp4").read_bytes()
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(data[: len(data) // 2])
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(broken)])
    assert result.exit_code == 2 and "error:" in result.output and str(broken) in result.output


def test_cli_patch_must_be_a_multiple_of_downscale(video_files):
    folder, _ = video_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "video.mp4"),
                                 "--patch", "5", "--downscale", "2"])
    assert result.exit_code == 2 and "--patch" in result.output


@pytest.mark.slow
def test_babble_record_video_writes_video_and_truth(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "run"
    result = runner.invoke(app, ["babble", "--duration", "4", "--out", str(out), "--record-video", "--json",
                                 "--test", "circular-shift"])
    assert result.exit_code == 0, result.output
    truth = np.load(out / "truth.npz")
    assert truth["self_share"].shape == (480, 640) and truth["other_share"].shape == (480, 640)
    assert int(truth["n_frames"]) == 121
    assert 0.02 < (truth["self_share"] > 0).mean() < 0.5 and (truth["other_share"] > 0).mean() > 0.01
    assert not ((truth["self_share"] > 0) & (truth["other_share"] > 0)).all()
    from thomas.io.video import VideoFile

    source = VideoFile(out / "video.mp4")
    assert (source.info.width, source.info.height, source.info.fps) == (640, 480, 30.0)
    assert sum(1 for _ in source) == 121
