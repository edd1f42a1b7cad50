"""Information theory for thomas: entropy and mutual information estimators, the proposal's bounds,
and significance tests that stay valid on autocorrelated robot data. Knows nothing about robots.

The common entry points are re-exported here::

    from thomas.information import entropy, mutual_information, circular_shift_test
    from thomas.information import schedule_redraw_test, benjamini_hochberg, correct, p_star

The submodules stay importable by their paths (``from thomas.information.entropy import
ESTIMATORS``). Note that the package attributes ``entropy`` and ``mutual_information`` are the
*functions*; the modules of the same names are reached with ``from ... import`` or through
``sys.modules``, never as ``thomas.information.entropy.<name>``.

Modules
-------
entropy
    :func:`entropy` and the estimator registry ``ESTIMATORS``.
mutual_information
    :func:`mutual_information`, contingency tables.
conditional
    :func:`conditional_mutual_information`, :func:`transfer_entropy` and its tests.
bounds
    Bias bounds, concentration, the p-value bound p* and its inverses (the proposal's Appendix).
significance
    G-test, iid permutation, circular shift (masked, many features at once), schedule redraw
    (also for a stream), multiple-testing corrections (Benjamini–Hochberg, Holm, ...).
"""

from thomas.information.bounds import (
    concentration_tail,
    mi_bias_bound,
    min_certifiable_mi,
    mle_bias_bound,
    n_for_p_star,
    p_star,
)
from thomas.information.conditional import (
    TransferEntropyResult,
    conditional_mutual_information,
    conditional_mutual_information_table,
    transfer_entropy,
    transfer_entropy_test,
)
from thomas.information.entropy import ESTIMATORS, EntropyEstimator, entropy, get_estimator
from thomas.information.mutual_information import (
    contingency_table,
    mutual_information,
    mutual_information_table,
)
from thomas.information.significance import (
    CORRECTIONS,
    ScheduleRedrawNull,
    TestResult,
    available_corrections,
    benjamini_hochberg,
    benjamini_yekutieli,
    bonferroni,
    circular_shift_mi,
    circular_shift_p_values,
    circular_shift_test,
    correct,
    g_test,
    holm,
    iid_permutation_test,
    resampling_p_values,
    schedule_redraw_test,
)

__all__ = [
    # entropy
    "ESTIMATORS",
    "EntropyEstimator",
    "entropy",
    "get_estimator",
    # mutual information
    "contingency_table",
    "mutual_information",
    "mutual_information_table",
    # conditional and directed information
    "conditional_mutual_information",
    "conditional_mutual_information_table",
    "transfer_entropy",
    "transfer_entropy_test",
    "TransferEntropyResult",
    # bounds (the proposal's Appendix)
    "concentration_tail",
    "mi_bias_bound",
    "min_certifiable_mi",
    "mle_bias_bound",
    "n_for_p_star",
    "p_star",
    # significance
    "TestResult",
    "g_test",
    "iid_permutation_test",
    "circular_shift_mi",
    "circular_shift_p_values",
    "circular_shift_test",
    "schedule_redraw_test",
    "ScheduleRedrawNull",
    "resampling_p_values",
    # multiple testing
    "CORRECTIONS",
    "available_corrections",
    "correct",
    "benjamini_hochberg",
    "benjamini_yekutieli",
    "holm",
    "bonferroni",
]
