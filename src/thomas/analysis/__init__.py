"""thomas.analysis: phase transitions in many runs' learning trajectories.

Per run:

- :mod:`~thomas.analysis.phase` -- transition test (logistic jump vs smooth exponential, power and
  linear learning, AR(1) likelihood, calibrated margin), onset with a profile-likelihood CI, width;
- :mod:`~thomas.analysis.curve_models`, :mod:`~thomas.analysis.ar1_projection` -- the model
  families and their vectorised AR(1) variable-projection fit;
- :mod:`~thomas.analysis.skill` -- state-space estimate of skill from success/failure data;
- :mod:`~thomas.analysis.early_warning` -- rolling variance / autocorrelation trends, surrogates.

Across runs:

- :mod:`~thomas.analysis.bimodality` -- dip test at fixed steps, jittered, BH-corrected;
- :mod:`~thomas.analysis.catastrophe` -- onset distribution and Gilmore's catastrophe flags;
- :mod:`~thomas.analysis.study` -- all of it for a sweep, coincidence across metrics, report;
- :mod:`~thomas.analysis.precedence` -- half-change times per run and their paired lag (which
  measure changes first, in every run, without needing a detected transition).

Data and figures: :mod:`~thomas.analysis.curves` (the ``run, step, value`` table),
:mod:`~thomas.analysis.generators` (synthetic curves with ground truth),
:mod:`~thomas.analysis.figures`.

The common entry points are re-exported here::

    from thomas.analysis import PhaseDetector, curve_collection, analyse_sweep
"""

from thomas.analysis.bimodality import bimodality_by_step
from thomas.analysis.catastrophe import catastrophe_flags, onset_distribution
from thomas.analysis.curves import DEFAULT_METRIC, RUN_COLUMN, STEP_COLUMN, read_curves, validate_curves
from thomas.analysis.early_warning import EarlyWarning, early_warning
from thomas.analysis.figures import plot_phase_runs
from thomas.analysis.generators import CurveTruth, curve_collection
from thomas.analysis.phase import PhaseDetector, RunPhase, detect_transitions, phase_report, results_frame
from thomas.analysis.skill import SkillEstimate, estimate_skill
from thomas.analysis.study import PhaseStudy, analyse_sweep, write_study

__all__ = [
    "PhaseDetector",
    "RunPhase",
    "detect_transitions",
    "phase_report",
    "results_frame",
    "read_curves",
    "validate_curves",
    "RUN_COLUMN",
    "STEP_COLUMN",
    "DEFAULT_METRIC",
    "CurveTruth",
    "curve_collection",
    "SkillEstimate",
    "estimate_skill",
    "EarlyWarning",
    "early_warning",
    "bimodality_by_step",
    "catastrophe_flags",
    "onset_distribution",
    "PhaseStudy",
    "analyse_sweep",
    "write_study",
    "plot_phase_runs",
]
