"""A babbling law the recording contradicts is refused (schedule.RenewalLaw.check_gaps, --law).

Oracles: plain comparisons of the gaps with the law's support, and ``scipy.stats.kstest`` (exact
two-sided distribution) for the fit check with no clock tolerance.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import kstest
from typer.testing import CliRunner

from tests.recordings import write_recording
from thomas.cli import app
from thomas.errors import InputError
from thomas.selfdetect import SelfDetector, ShiftedExponentialGaps, UniformGaps, synthetic_recording
from thomas.selfdetect.schedule import LAW_REFUSAL_LEVEL, clock_tolerance_s, parse_law

runner = CliRunner()

positive = st.floats(min_value=1e-3, max_value=50.0, allow_nan=False)


@st.composite
def uniform_laws(draw):
    low = draw(positive)
    return UniformGaps(low, low + draw(st.floats(min_value=0.0, max_value=20.0)))


@st.composite
def laws(draw):
    if draw(st.booleans()):
        return draw(uniform_laws())
    return ShiftedExponentialGaps(draw(positive), draw(positive))


def _support_property(law, gaps, tolerance):
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    observed = np.diff(np.unique(times))
    outside = (observed < law.min_gap_s - tolerance) | (observed > law.max_gap_s + tolerance)
    if outside.any():
        with pytest.raises(InputError, match="outside this law's gaps") as caught:
            law.check_gaps(times, tolerance_s=tolerance, option="--law")
        assert caught.value.option == "--law"
    else:  # inside the support: refused only by the fit check, never with the support message
        try:
            law.check_gaps(times, tolerance_s=tolerance)
        except InputError as error:
            assert "do not fit" in str(error)


def _true_law_property(law, seed, n, tolerance):
    """Times drawn from the law and moved by up to tolerance / 2 each (gaps off by < tolerance)."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(law.sample_gaps(n, rng))
    times = times + rng.uniform(-0.49 * tolerance, 0.49 * tolerance, size=n)
    law.check_gaps(np.sort(times), tolerance_s=tolerance)  # refused with probability < 1e-6


def _ks_property(law, truth, seed, n):
    rng = np.random.default_rng(seed)
    gaps = truth.sample_gaps(n, rng)
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    gaps = np.diff(np.unique(times))
    if ((gaps < law.min_gap_s) | (gaps > law.max_gap_s)).any():
        return  # the support check answers first (previous test)
    if isinstance(law, UniformGaps) and law.max_s == law.min_s:
        return  # a point mass: no continuous CDF for scipy
    reference = kstest(gaps, law.cdf, method="exact").pvalue
    if abs(np.log10(max(reference, 1e-300)) - np.log10(LAW_REFUSAL_LEVEL)) < 0.01:
        return  # too close to the level to compare two float computations
    if reference < LAW_REFUSAL_LEVEL:
        with pytest.raises(InputError, match="do not fit"):
            law.check_gaps(times, tolerance_s=0.0)
    else:
        law.check_gaps(times, tolerance_s=0.0)


def _support(examples):
    return settings(max_examples=examples, deadline=None)(given(
        law=laws(), gaps=st.lists(positive, min_size=1, max_size=40),
        tolerance=st.floats(min_value=0.0, max_value=0.2))(_support_property))


def _true_law(examples):
    return settings(max_examples=examples, deadline=None)(given(
        law=laws(), seed=st.integers(0, 2**32 - 1), n=st.integers(2, 300),
        tolerance=st.floats(min_value=1e-3, max_value=0.1))(_true_law_property))


def _ks(examples):
    return settings(max_examples=examples, deadline=None)(given(
        law=laws(), truth=laws(), seed=st.integers(0, 2**32 - 1), n=st.integers(2, 200))(_ks_property))


# a few seconds in the default suite; ten times the examples under -m slow
test_a_gap_outside_the_support_is_always_refused = _support(60)
test_the_true_law_with_clock_jitter_is_accepted = _true_law(40)
test_without_tolerance_the_fit_check_is_the_kolmogorov_smirnov_test = _ks(40)
test_support_property_more_examples = pytest.mark.slow(_support(600))
test_true_law_property_more_examples = pytest.mark.slow(_true_law(400))
test_ks_property_more_examples = pytest.mark.slow(_ks(400))


@pytest.mark.parametrize("text", ["uniform:0.08,0.25", "uniform:1,1", "uniform:1e-300,1e-299",
                                  "shifted-exponential:0.01,0.01", "uniform:800,2500"])
def test_the_fuzz_campaign_laws_are_refused_by_the_detector(text):
    recording = synthetic_recording(4, duration_s=20.0, fps=20.0, law=UniformGaps(0.87, 2.23))
    detector = SelfDetector(test="schedule-redraw", law=parse_law(text), joints=False, estimate_delay=False)
    with pytest.raises(InputError) as caught:
        detector.fit(recording.commands, recording.tracks)
    assert caught.value.option == "law"


def test_clock_tolerance_is_at_least_a_frame():
    assert clock_tolerance_s(np.arange(0.0, 10.0, 0.1)) == pytest.approx(0.1)
    assert clock_tolerance_s(np.arange(0.0, 10.0, 0.01)) == 0.05
    assert clock_tolerance_s(np.zeros(1)) == 0.05


@pytest.fixture(scope="module")
def recording_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("law")
    write_recording(folder, 5, duration_s=30.0, fps=20.0, law=UniformGaps(0.87, 2.23))
    return folder


@pytest.mark.parametrize("text, message", [
    ("uniform:0.08,0.25", "outside this law's gaps"),
    ("shifted-exponential:0.01,0.01", "do not fit"),
    ("uniform:800,2500", "outside this law's gaps"),
    ("uniform:2", "uniform:MIN,MAX"),
    ("uniform:2,1", "min_s <= max_s"),
    ("uniform:-1,1", "must be a finite number > 0, got -1.0"),
])
def test_cli_refuses_a_contradicted_or_malformed_law_naming_the_option(recording_files, text, message):
    result = runner.invoke(app, ["selfdetect", str(recording_files / "commands.csv"),
                                 str(recording_files / "tracks.csv"), "--test", "schedule-redraw", "--law", text])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --law:"), result.output
    assert message in lines[0]


def test_cli_accepts_the_right_law(recording_files):
    result = runner.invoke(app, ["selfdetect", str(recording_files / "commands.csv"),
                                 str(recording_files / "tracks.csv"), "--test", "schedule-redraw",
                                 "--law", "uniform:0.87,2.23", "--json"])
    assert result.exit_code == 0, result.output
