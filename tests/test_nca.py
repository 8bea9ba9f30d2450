"""NCA feature weighting: objective and gradient against a brute-force reference, feature recovery,
invariances, input validation."""

import numba
import numpy as np
import pytest
from sklearn.base import clone

from octotune import nca
from octotune.nca import NCAFeatureSelection, objective_and_gradient, standardize


def brute_force_objective(w, Xs, y, query_idx, sigma, lambda_):
    """The fsrnca objective written out with the full (b, n) probability matrix (small n only)."""
    distance = (np.abs(Xs[query_idx][:, None, :] - Xs[None, :, :]) * w**2).sum(axis=2)
    distance[np.arange(len(query_idx)), query_idx] = np.inf  # p_ii = 0
    shifted = -(distance - distance.min(axis=1, keepdims=True)) / sigma
    p = np.exp(shifted)
    p /= p.sum(axis=1, keepdims=True)
    loss = np.abs(y[query_idx][:, None] - y[None, :])
    return (p * loss).sum(axis=1).mean() + lambda_ * np.sum(w**2)


@pytest.fixture(scope="module")
def small_problem():
    rng = np.random.default_rng(11)
    X = rng.normal(size=(70, 4)) * [1.0, 3.0, 0.1, 10.0]
    y = rng.uniform(size=70)
    return standardize(X)[0], y, rng.normal(size=4)


@pytest.mark.parametrize("sigma", [1.0, 0.05])
def test_objective_matches_brute_force_and_gradient_matches_finite_differences(small_problem, sigma):
    Xs, y, w = small_problem
    query_idx = np.arange(3, 70, 4)
    lambda_ = 0.3
    f, grad = objective_and_gradient(w, Xs, y, query_idx, sigma=sigma, lambda_=lambda_)
    assert f == pytest.approx(brute_force_objective(w, Xs, y, query_idx, sigma, lambda_), rel=1e-12)
    step = 1e-6
    numeric = [(objective_and_gradient(w + step * e, Xs, y, query_idx, sigma, lambda_)[0]
                - objective_and_gradient(w - step * e, Xs, y, query_idx, sigma, lambda_)[0]) / (2 * step)
               for e in np.eye(w.size)]
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-9)


def test_defaults_use_all_rows_and_lambda_one_over_n(small_problem):
    Xs, y, w = small_problem
    f, _ = objective_and_gradient(w, Xs, y)
    assert f == pytest.approx(brute_force_objective(w, Xs, y, np.arange(70), 1.0, 1 / 70), rel=1e-12)


def test_many_reference_chunks_with_far_rows_match_brute_force():
    # More rows than one reference chunk (the last one holding only the last row), a narrow kernel and
    # weights large enough that exp(-D) without the row-minimum shift would underflow to 0 for every j:
    # the chunk merge must rescale exactly.
    rng = np.random.default_rng(5)
    n_rows = 2 * nca._CHUNK + 1
    Xs = standardize(rng.normal(size=(n_rows, 3)))[0]
    y = rng.uniform(size=n_rows)
    w = np.array([20.0, 15.0, 9.0])
    query_idx = np.array([0, 5, nca._CHUNK, n_rows - 1])
    f, grad = objective_and_gradient(w, Xs, y, query_idx, sigma=0.1, lambda_=0.0)
    assert np.isfinite(grad).all()
    assert f == pytest.approx(brute_force_objective(w, Xs, y, query_idx, 0.1, 0.0), rel=1e-10)


def test_parallel_and_serial_kernels_agree_bitwise():
    rng = np.random.default_rng(2)
    Xt = rng.normal(size=(5, 3 * nca._CHUNK))
    y = rng.uniform(size=Xt.shape[1])
    args = (Xt, y, rng.uniform(size=5), np.array([1, 4000, 6000], dtype=np.int64), 1.0)
    for serial, parallel in zip(nca._chunk_partial_sums_serial(*args), nca._chunk_partial_sums_parallel(*args)):
        np.testing.assert_array_equal(serial, parallel)


def two_relevant_features(n_rows=800, seed=0):
    """y depends on columns 0 and 3 of eleven uniform columns (plus small noise)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, size=(n_rows, 11))
    y = np.sin(2.0 * X[:, 0]) + X[:, 3] ** 2 + 0.02 * rng.normal(size=n_rows)
    return X, y


@pytest.mark.parametrize("solver", ["sgd", "lbfgs"])
def test_recovers_the_two_relevant_features(solver):
    X, y = two_relevant_features()
    model = NCAFeatureSelection(solver=solver).fit(X, y)
    assert model.solver_ == solver
    assert set(np.argsort(model.feature_weights_)[-2:]) == {0, 3}
    others = np.delete(model.normalized_weights_, [0, 3])
    assert others.max() < 0.2
    assert model.normalized_weights_.max() == 1.0
    np.testing.assert_allclose(model.normalized_weights_, model.feature_weights_ / model.feature_weights_.max())
    assert model.n_features_in_ == 11 and model.loss_curve_.shape == (model.n_iter_,)
    # The fit lowered the objective it reports from its value at the start, w = 1.
    Xs = (X - model.mean_) / model.scale_
    assert objective_and_gradient(model.feature_weights_, Xs, y)[0] < objective_and_gradient(np.ones(11), Xs, y)[0]


@pytest.fixture(scope="module")
def invariance_problem():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(300, 6))
    # y on a coarse grid, as TPR/FDR from small counts: many rows tie on y, so the schedule's canonical
    # order rests on the column-blind key that breaks ties.
    y = np.round(X[:, 1] ** 2 + 0.3 * X[:, 4] + 0.05 * rng.normal(size=300), 1)
    model = NCAFeatureSelection(solver="sgd", max_iter=600)
    return X, y, model, model.fit(X, y).feature_weights_


def test_invariant_to_row_order_bitwise(invariance_problem):
    X, y, model, weights = invariance_problem
    order = np.random.default_rng(0).permutation(len(y))
    np.testing.assert_array_equal(clone(model).fit(X[order], y[order]).feature_weights_, weights)


def test_column_permutation_permutes_the_weights(invariance_problem):
    X, y, model, weights = invariance_problem
    assert len(np.unique(y)) < len(y) // 5
    columns = np.array([4, 2, 0, 5, 1, 3])
    permuted = clone(model).fit(X[:, columns], y).feature_weights_
    np.testing.assert_allclose(permuted, weights[columns], rtol=1e-10, atol=1e-12)


def test_invariant_to_rescaling_and_shifting_a_column(invariance_problem):
    X, y, model, weights = invariance_problem
    rescaled = X * [1.0, 1e3, 1.0, 1.0, 0.01, 1.0] + [0.0, 0.0, 0.0, 0.0, 50.0, 0.0]
    np.testing.assert_allclose(clone(model).fit(rescaled, y).feature_weights_, weights, rtol=1e-10, atol=1e-12)


def test_result_does_not_depend_on_thread_count(invariance_problem):
    X, y, model, weights = invariance_problem
    large = NCAFeatureSelection(solver="sgd", max_iter=20, batch_size=80)  # pairs per step: parallel kernel
    Xl = np.tile(X, (10, 1)) + np.repeat(np.arange(10), 300)[:, None] * 1e-3
    yl = np.tile(y, 10)
    threads = numba.get_num_threads()
    one = clone(large).set_params(n_jobs=1).fit(Xl, yl).feature_weights_
    assert numba.get_num_threads() == threads  # restored after the fit
    np.testing.assert_array_equal(clone(large).set_params(n_jobs=-1).fit(Xl, yl).feature_weights_, one)


def test_seed_drives_the_schedule(invariance_problem):
    X, y, model, weights = invariance_problem
    np.testing.assert_array_equal(clone(model).fit(X, y).feature_weights_, weights)
    other = clone(model).set_params(random_state=1).fit(X, y).feature_weights_
    assert not np.array_equal(other, weights)
    # Both schedules find the same two features.
    assert set(np.argsort(other)[-2:]) == set(np.argsort(weights)[-2:]) == {1, 4}


@pytest.mark.parametrize("X, y, message", [
    ([[0.0, 1.0], [np.nan, 2.0], [1.0, 3.0]], [0.1, 0.2, 0.3], "NaN"),
    ([[0.0, 1.0], [2.0, 2.0], [1.0, 3.0]], [0.1, np.inf, 0.3], "infinity"),
    ([[0.0, 1.0]], [0.1], "minimum of 2"),
    ([[0.0, 1.0], [2.0, 2.0], [1.0, 3.0]], [0.1, 0.2], "inconsistent numbers of samples"),
    ([[0.0, 5.0, 1.0], [2.0, 5.0, 2.0], [1.0, 5.0, 3.0]], [0.1, 0.2, 0.3], r"column\(s\) \[1\]"),
])
def test_bad_input_is_rejected(X, y, message):
    with pytest.raises(ValueError, match=message):
        NCAFeatureSelection().fit(np.asarray(X), np.asarray(y))


@pytest.mark.parametrize("params, message", [
    ({"solver": "newton"}, "solver"), ({"sigma": 0.0}, "sigma"), ({"batch_size": 0}, "batch_size"),
    ({"lambda_": -1.0}, "lambda_"), ({"learning_rate": "fast"}, "learning_rate"), ({"n_jobs": 0}, "n_jobs"),
])
def test_bad_parameters_are_rejected(params, message):
    X, y = two_relevant_features(n_rows=20)
    with pytest.raises(ValueError, match=message):
        NCAFeatureSelection(**params).fit(X, y)


def test_feature_names_are_kept_and_name_a_constant_column():
    pandas = pytest.importorskip("pandas")
    X, y = two_relevant_features(n_rows=60)
    frame = pandas.DataFrame(X, columns=[f"p{i}" for i in range(11)])
    model = NCAFeatureSelection(solver="lbfgs", max_iter=5).fit(frame, y)
    assert list(model.feature_names_in_) == list(frame.columns)
    frame["p7"] = 0.5
    with pytest.raises(ValueError, match=r"\[7\] \(p7\)"):
        NCAFeatureSelection().fit(frame, y)


@pytest.mark.parametrize("solver", ["sgd", "lbfgs"])
def test_two_rows_are_enough(solver):
    # Each row's only neighbour is the other one: p = 1 whatever w, so only the penalty acts and the
    # weights shrink from 1 towards 0.
    model = NCAFeatureSelection(solver=solver, max_iter=50).fit([[0.0, 1.0], [1.0, 3.0]], [0.2, 0.7])
    assert np.all(model.feature_weights_ < 1.0)
