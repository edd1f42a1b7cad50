"""Tests of thomas.learning.lwpr.LWPR (incremental Locally Weighted Projection Regression)."""

import itertools
import pickle

import numpy as np
import pytest

from thomas.learning.lwpr import LWPR


def cross(X):
    """The LWPR library's 2-D 'cross' test function."""
    return np.maximum.reduce(
        [
            np.exp(-10 * X[:, 0] ** 2),
            np.exp(-50 * X[:, 1] ** 2),
            1.25 * np.exp(-5 * (X**2).sum(axis=1)),
        ]
    )


def test_learns_1d_sine():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(400, 1))
    y = np.sin(3 * X[:, 0]) + rng.normal(0, 0.05, 400)
    model = LWPR(n_passes=5, shuffle=True, random_state=1).fit(X, y)
    grid = np.linspace(-0.95, 0.95, 101)[:, None]
    error = model.predict(grid) - np.sin(3 * grid[:, 0])
    assert np.sqrt(np.mean(error**2)) < 0.05
    assert model.predict(grid).shape == (101,)
    # far fewer receptive fields than samples
    assert 1 <= model.n_receptive_fields_[0] <= 30


def test_multi_output():
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(600, 2))
    Y = np.column_stack([np.sin(2 * X[:, 0]), 100.0 * np.cos(2 * X[:, 1])])
    model = LWPR(n_passes=5, shuffle=True, random_state=0).fit(X, Y)
    grid = rng.uniform(-0.9, 0.9, size=(200, 2))
    truth = np.column_stack([np.sin(2 * grid[:, 0]), 100.0 * np.cos(2 * grid[:, 1])])
    pred, conf = model.predict(grid, return_confidence=True)
    assert pred.shape == conf.shape == (200, 2)
    assert model.n_receptive_fields_.shape == (2,)
    nmse = np.mean((pred - truth) ** 2, axis=0) / np.var(truth, axis=0)
    assert np.all(nmse < 0.02), nmse
    # each output is learned in its own units: the output scale does not leak across outputs
    assert np.all(conf[:, 1] > 10 * conf[:, 0])


def test_confidence_grows_away_from_data():
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 0, size=(300, 1))
    y = X[:, 0] ** 2 + rng.normal(0, 0.05, 300)
    model = LWPR(n_passes=3, shuffle=True, random_state=0, norm_in=1.0, norm_out=1.0)
    model.fit(X, y)
    queries = np.array([[-0.5], [0.5], [1.5], [3.0]])
    _, conf = model.predict(queries, return_confidence=True)
    assert np.all(np.diff(conf) > 0), conf
    assert conf[0] < 0.2  # inside the data: of the order of the noise (0.05) and bias
    assert conf[-1] > 5 * conf[0]


def test_partial_fit_in_pieces_equals_one_call_and_fit():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, size=(150, 2))
    y = np.column_stack([np.sin(3 * X[:, 0]) * X[:, 1], X[:, 0] - X[:, 1] ** 2])
    params = dict(norm_in=[0.5, 0.5], norm_out=[0.3, 0.4])
    whole = LWPR(**params).partial_fit(X, y)
    pieces = LWPR(**params)
    for start in range(0, 150, 7):
        pieces.partial_fit(X[start : start + 7], y[start : start + 7])
    one_by_one = LWPR(**params)
    for row in range(150):
        one_by_one.partial_fit(X[row : row + 1], y[row : row + 1])
    fitted = LWPR(**params).fit(X, y)
    grid = rng.uniform(-1, 1, size=(50, 2))
    reference = whole.predict(grid)
    for other in (pieces, one_by_one, fitted):
        np.testing.assert_allclose(other.predict(grid), reference, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(other.n_receptive_fields_, whole.n_receptive_fields_)
    assert whole.n_samples_seen_ == one_by_one.n_samples_seen_ == 150


def test_partial_fit_continues_learning():
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, size=(1000, 1))
    y = np.sin(4 * X[:, 0])
    model = LWPR(norm_in=1.0, norm_out=1.0)
    grid = np.linspace(-0.9, 0.9, 50)[:, None]
    errors = []
    for chunk in np.array_split(np.arange(1000), 4):
        model.partial_fit(X[chunk], y[chunk])
        errors.append(np.mean((model.predict(grid) - np.sin(4 * grid[:, 0])) ** 2))
    assert errors[-1] < errors[0]


def test_receptive_fields_added_where_no_rf_is_active():
    model = LWPR(init_D=1.0, update_D=False, norm_in=1.0, norm_out=1.0, w_gen=0.2)
    model.partial_fit([[0.0]], [0.0])
    model.partial_fit([[0.0]], [0.0])
    assert model.n_receptive_fields_[0] == 1
    # activation exp(-0.5 * 3^2) = 0.011 < w_gen: a second RF
    model.partial_fit([[3.0]], [1.0])
    assert model.n_receptive_fields_[0] == 2
    # activation exp(-0.5 * 1.5^2) = 0.32 of both > w_gen: no new RF
    model.partial_fit([[1.5]], [0.5])
    assert model.n_receptive_fields_[0] == 2
    centers = np.sort(model.receptive_fields()["centers"][:, 0])
    np.testing.assert_allclose(centers, [0.0, 3.0])


def test_overlapping_receptive_fields_are_pruned():
    def run(w_prune):
        model = LWPR(
            init_D=1.0, update_D=False, norm_in=1.0, norm_out=1.0, w_gen=0.2, w_prune=w_prune
        )
        model.partial_fit([[0.0], [3.0], [1.5]], [0.0, 1.0, 0.5])
        return model.n_receptive_fields_[0]

    assert run(1.0) == 2  # pruning disabled
    assert run(0.3) == 1  # both activated 0.32 > w_prune by x = 1.5: one is removed


def test_new_rf_copies_metric_of_trusted_neighbour():
    rng = np.random.default_rng(5)
    X = rng.uniform(-0.2, 0.2, size=(300, 1))
    model = LWPR(init_D=4.0, norm_in=1.0, norm_out=1.0).fit(X, np.sin(20 * X[:, 0]))
    fields = model.receptive_fields()
    assert not np.allclose(fields["D"][:, 0, 0], 4.0)  # the metrics were learned
    # a point where the most active RF is activated 0.1 (between 0.1 w_gen and w_gen = 0.2)
    rightmost = np.argmax(fields["centers"][:, 0])
    x_new = fields["centers"][rightmost, 0] + np.sqrt(2 * np.log(10) / fields["D"][rightmost, 0, 0])
    activation = np.exp(-0.5 * fields["D"][:, 0, 0] * (x_new - fields["centers"][:, 0]) ** 2)
    assert 0.02 < activation.max() < 0.2
    template_D = fields["D"][np.argmax(activation), 0, 0]
    model.partial_fit([[x_new]], [0.0])
    fields = model.receptive_fields()
    newest = np.argmin(np.abs(fields["centers"][:, 0] - x_new))
    assert fields["centers"][newest, 0] == pytest.approx(x_new)
    assert fields["D"][newest, 0, 0] == pytest.approx(template_D)
    # far from every RF (activation < 0.1 w_gen) a new RF starts from init_D
    model.partial_fit([[5.0]], [0.0])
    fields = model.receptive_fields()
    far = np.argmin(np.abs(fields["centers"][:, 0] - 5.0))
    assert fields["D"][far, 0, 0] == pytest.approx(4.0)


def test_metric_learning_narrows_fields_on_a_sharp_function():
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, size=(2000, 1))
    y = np.sin(8 * X[:, 0]) + rng.normal(0, 0.05, 2000)
    # init_D = 25: RFs of width 0.2, too wide for a period of 0.79; the leave-one-out cost
    # falls steeply with narrower fields there.
    params = dict(
        init_D=25.0, init_alpha=250.0, meta=True, penalty=1e-6, norm_in=1.0, norm_out=1.0
    )
    fixed = LWPR(update_D=False, **params).fit(X, y)
    adapted = LWPR(update_D=True, **params).fit(X, y)
    assert np.median(adapted.receptive_fields()["D"][:, 0, 0]) > 2 * 25.0
    grid = np.linspace(-0.9, 0.9, 100)[:, None]
    truth = np.sin(8 * grid[:, 0])
    assert np.mean((adapted.predict(grid) - truth) ** 2) < 0.25 * np.mean(
        (fixed.predict(grid) - truth) ** 2
    )


def test_projections_are_added_by_the_ratio_test():
    rng = np.random.default_rng(7)
    X = rng.normal(size=(1500, 3))
    y = X @ np.array([1.0, -2.0, 3.0])
    params = dict(init_D=0.05, update_D=False, n_reg_init=2)
    eager = LWPR(add_threshold=10.0, **params).fit(X, y)
    never = LWPR(add_threshold=1e-12, **params).fit(X, y)
    assert eager.receptive_fields()["n_projections"].max() == 3
    assert never.receptive_fields()["n_projections"].max() == 2
    # with all three projections a linear function is fitted (nearly) exactly
    grid = rng.normal(size=(100, 3)) * 0.5
    error = eager.predict(grid) - grid @ np.array([1.0, -2.0, 3.0])
    assert np.sqrt(np.mean(error**2)) < 0.05 * np.std(y)


def test_shuffled_fit_is_reproducible_and_leaves_global_rng_alone():
    rng = np.random.default_rng(8)
    X = rng.uniform(-1, 1, size=(100, 2))
    y = cross(X)
    state = np.random.get_state()[1].copy()
    first = LWPR(n_passes=3, shuffle=True, random_state=11).fit(X, y)
    second = LWPR(n_passes=3, shuffle=True, random_state=11).fit(X, y)
    other = LWPR(n_passes=3, shuffle=True, random_state=12).fit(X, y)
    np.testing.assert_array_equal(np.random.get_state()[1], state)
    np.testing.assert_array_equal(first.predict(X), second.predict(X))
    assert not np.array_equal(first.predict(X), other.predict(X))


def test_pickle_round_trip_keeps_learning_state():
    rng = np.random.default_rng(9)
    X = rng.uniform(-1, 1, size=(200, 2))
    model = LWPR().fit(X, cross(X))
    clone = pickle.loads(pickle.dumps(model))
    more = rng.uniform(-1, 1, size=(50, 2))
    model.partial_fit(more, cross(more))
    clone.partial_fit(more, cross(more))
    np.testing.assert_array_equal(model.predict(X), clone.predict(X))


@pytest.mark.parametrize(
    "X, y",
    [
        ([[0.0, np.nan]], [1.0]),
        ([[0.0, 1.0]], [np.inf]),
        ([0.0, 1.0], [1.0, 2.0]),  # 1-D X
        ([[0.0, 1.0], [1.0, 0.0]], [1.0]),  # inconsistent lengths
        (np.zeros((0, 2)), np.zeros(0)),  # empty
    ],
)
def test_bad_training_input_raises(X, y):
    with pytest.raises(ValueError):
        LWPR().partial_fit(X, y)
    with pytest.raises(ValueError):
        LWPR().fit(X, y)


def test_bad_input_after_fitting_raises():
    model = LWPR().fit([[0.0, 1.0], [1.0, 0.0]], [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(ValueError, match="features"):
        model.predict([[0.0, 1.0, 2.0]])
    with pytest.raises(ValueError, match="outputs"):
        model.partial_fit([[0.0, 1.0]], [1.0])
    with pytest.raises(ValueError, match="features"):
        model.partial_fit([[0.0]], [[1.0, 2.0]])
    with pytest.raises(ValueError):
        model.predict([[np.nan, 0.0]])
    with pytest.raises(ValueError, match="output"):
        model.receptive_fields(output=2)


@pytest.mark.parametrize(
    "params, message",
    [
        (dict(w_gen=0.0), "w_gen"),
        (dict(w_gen=0.5, w_prune=0.4), "w_prune"),
        (dict(init_D=-1.0), "init_D"),
        (dict(init_D=[[1.0, 2.0], [2.0, 1.0]]), "positive definite"),
        (dict(init_D=np.eye(3)), "init_D"),
        (dict(init_lambda=1.5), "init_lambda"),
        (dict(n_reg_init=0), "n_reg_init"),
        (dict(n_passes=0), "n_passes"),
        (dict(norm_in=[1.0, -1.0]), "norm_in"),
        (dict(penalty=-1.0), "penalty"),
    ],
)
def test_bad_parameters_raise(params, message):
    X = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(ValueError, match=message):
        LWPR(**params).fit(X, [0.0, 1.0])


def cross_protocol(seed, **params):
    """The LWPR library's cross benchmark: 500 noisy samples, 20 shuffled passes, 41x41 grid."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(500, 2))
    y = cross(X) + rng.normal(0, 0.1, 500)
    model = LWPR(n_passes=20, shuffle=True, random_state=rng, **params).fit(X, y)
    axis = np.linspace(-1, 1, 41)
    grid = np.array(list(itertools.product(axis, axis)))
    truth = cross(grid)
    nmse = np.mean((model.predict(grid) - truth) ** 2) / np.var(truth)
    return nmse, int(model.n_receptive_fields_[0])


#: The reference library's own 2-D cross test (test_lwpr_2D.m): raw units, full metric, meta.
REFERENCE_CROSS_PARAMS = dict(
    norm_in=1.0,
    norm_out=1.0,
    init_D=25.0,
    init_alpha=250.0,
    diag_only=False,
    meta=True,
    meta_rate=250.0,
    penalty=1e-6,
    w_gen=0.2,
)


@pytest.mark.slow
def test_cross_benchmark_one_seed_regression_bound():
    """Guards the defaults: seed 0 gives nMSE 0.041 with 54 RFs (benchmarks/lwpr.py)."""
    nmse, n_rf = cross_protocol(seed=0)
    assert nmse <= 0.06
    assert n_rf <= 60


@pytest.mark.slow
def test_cross_benchmark_acceptance_median_of_five_seeds():
    """The acceptance target: median nMSE <= 0.040 over seeds 0-4 with <= 60 RFs.

    With the reference library's parameters these seeds give 0.060, 0.038, 0.043, 0.026, 0.026
    (median 0.038) with 35-40 RFs (docs/lwpr.md).
    """
    results = [cross_protocol(seed=seed, **REFERENCE_CROSS_PARAMS) for seed in range(5)]
    nmse = [result[0] for result in results]
    assert np.median(nmse) <= 0.040, nmse
    assert max(result[1] for result in results) <= 60


@pytest.mark.parametrize("X, y, name, words", [
    ([[0.3, 0.1]], [1.0], "norm_in", "1 sample"),
    ([[0.3, 0.1], [0.5, 0.1]], [1.0, 2.0], "norm_in", "input feature 1 is constant"),
])
def test_first_partial_fit_batch_without_scales_says_what_to_pass(X, y, name, words):
    """One sample at a time without norm_in/norm_out learnt a useless model silently (issue 13)."""
    from thomas.errors import InputError

    with pytest.raises(InputError, match=words) as caught:
        LWPR().partial_fit(X, y)
    assert caught.value.option == name and f"pass {name}=" in str(caught.value)
    with pytest.raises(InputError, match="norm_out"):
        LWPR(norm_in=1.0).partial_fit([[0.3, 0.1]], [1.0])
    with pytest.raises(InputError, match="output 0 is constant"):
        LWPR(norm_in=1.0).partial_fit([[0.3, 0.1], [0.5, 0.2]], [1.0, 1.0])
    LWPR(norm_in=1.0, norm_out=1.0).partial_fit([[0.3, 0.1]], [1.0])  # given scales: fine
    LWPR(normalize_input=False, normalize_output=False).partial_fit([[0.3, 0.1]], [1.0])


def test_cross_one_sample_at_a_time_with_given_scales_learns():
    """The documented online protocol: scales passed, one sample per partial_fit call."""
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, size=(3000, 2))
    y = cross(X) + rng.normal(0, 0.1, 3000)
    model = LWPR(norm_in=[0.577, 0.577], norm_out=0.3)  # std of U(-1, 1); about the std of y
    for row in range(3000):
        model.partial_fit(X[row : row + 1], y[row : row + 1])
    grid = rng.uniform(-1, 1, size=(500, 2))
    truth = cross(grid)
    nmse = np.mean((model.predict(grid) - truth) ** 2) / np.var(truth)
    assert nmse < 0.1, nmse  # the batch acceptance in docs/lwpr.md is a median of 0.04
    assert 5 < model.n_receptive_fields_[0] < 1000
