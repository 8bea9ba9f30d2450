"""Neighbourhood Component Analysis (NCA) feature weighting for regression, after MATLAB's ``fsrnca``.

The model is neighbourhood component feature selection (Yang, Wang & Zuo 2012, J. Computers 7(1)) for
regression, as ``fsrnca`` implements it: every column of ``X`` is standardised, and a row ``i`` picks a
reference row ``j != i`` with probability

    p_ij = exp(-D_ij / sigma) / sum_{k != i} exp(-D_ik / sigma),   D_ij = sum_r w_r^2 |x_ir - x_jr|,

so that its expected loss is ``l_i = sum_j p_ij |y_i - y_j|``.  The weights ``w`` minimise

    f(w) = (1/|T|) sum_{i in T} l_i + lambda sum_r w_r^2

over query rows ``T`` (all rows for L-BFGS, a minibatch for SGD), always against *all* reference rows;
an ``n x n`` matrix is never formed.  ``|w_r|`` is the weight of feature ``r``; ``|w| / max |w|`` the
normalised weight the paper plots (Figure 5).

Choices the paper and ``fsrnca`` leave open, written down here:

- standardisation uses the population standard deviation (``ddof=0``, as scikit-learn's
  ``StandardScaler``); means and deviations are summed with ``math.fsum`` so they do not depend on row
  order in the last bit;
- the SGD minibatch schedule is drawn on a canonical row order (sort by ``y``, then by the row's
  standardised values sorted, then by the row itself), so the result does not depend on the order of the
  input rows (bit-identical) nor, up to rounding, on the order or positive scale of the columns;
- reference rows are processed in fixed chunks of ``_CHUNK`` rows whose partial sums are merged in chunk
  order, so the result is bit-identical whatever the number of threads;
- SGD (``fsrnca``'s solver for n > 1000) takes minibatches of 10 query rows, a step that decays as
  ``1/sqrt(t)`` from an initial size set from the first gradients, and returns the average of the iterates
  over the second half of the steps.  At n = 80,000 and d = 11 a step costs about 6 ms of CPU
  (7 ns per query-reference pair), so the default 4000 steps take about 35 CPU-seconds
  (``benchmarks/bench_nca.py``).
"""

from __future__ import annotations

import math
import numbers

import numba
import numpy as np
import scipy.optimize
from sklearn.base import BaseEstimator
from sklearn.utils.validation import validate_data

__all__ = ["NCAFeatureSelection", "canonical_row_order", "objective_and_gradient", "standardize"]

#: Reference rows per work item: the item's distance buffer (8 * _CHUNK bytes) stays in L1/L2 cache.
_CHUNK = 2048
#: Distance given to the query row itself so that exp(-(D_ii - min) / sigma) underflows to 0.
_SELF_DISTANCE = 1.0e300
#: Query rows per call of the kernel when the full objective is evaluated (bounds the partial sums).
_QUERY_BLOCK = 512
#: Groups of work items the kernel's parallel loop is split into (a few per thread, for balance).
_ITEM_GROUPS = 64
# Reassociation lets LLVM vectorise the sums over reference rows; no 'nnan'/'ninf' (inputs are checked
# finite, and _SELF_DISTANCE must keep its meaning).
_FASTMATH = {"reassoc", "contract", "nsz", "arcp"}


# exp(x) for x <= 0 as 2**k * exp(f), |f| <= ln(2)/2, with a degree-13 Taylor polynomial (truncation
# error < 2e-17): unlike math.exp, LLVM vectorises it.  Below _EXP_MIN the result is flushed to 0.
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split in two so that k * _LN2_HI is exact (fdlibm's split)
_LN2_LO = 1.90821492927058770002e-10
_EXP_MIN = -708.0
_EXP_TAYLOR = tuple(1.0 / math.factorial(k) for k in range(14))


@numba.njit(fastmath=_FASTMATH, cache=True)
def _exp_nonpositive(x, out, exponent_bits):  # pragma: no cover - compiled
    """``out[j] = exp(x[j])`` for float64 ``x <= 0`` (1-D, same length); ``exponent_bits`` is int64 scratch."""
    c = _EXP_TAYLOR
    for j in range(x.size):
        xj = max(x[j], _EXP_MIN)
        k = math.floor(xj * _LOG2E + 0.5)
        f = (xj - k * _LN2_HI) - k * _LN2_LO
        p = c[13]
        for power in range(12, -1, -1):
            p = p * f + c[power]
        out[j] = p
        exponent_bits[j] = (np.int64(k) + 1023) << 52
    two_to_k = exponent_bits.view(np.float64)
    for j in range(x.size):
        out[j] = out[j] * two_to_k[j] if x[j] > _EXP_MIN else 0.0


@numba.njit(fastmath=_FASTMATH, cache=True)
def _item_sums(Xt, y, squared_weights, inv_sigma, i, j0, j1, dist, e, e_loss, exponent_bits, s_dist,
               s_loss_dist):  # pragma: no cover - compiled
    """Shifted sums of query row ``i`` over reference rows ``j0 <= j < j1`` (see _chunk_partial_sums).

    ``dist``, ``e``, ``e_loss``, ``exponent_bits`` are scratch of length >= j1 - j0; ``s_dist`` and
    ``s_loss_dist`` (d,) receive the per-feature sums.  Returns ``(dmin, z, loss)``.
    """
    m = j1 - j0
    dist = dist[:m]
    e = e[:m]
    e_loss = e_loss[:m]
    dist[:] = 0.0
    # Loops run over 1-D slices: indexing Xt[r, j0 + j] directly defeats LLVM's vectorisation.
    for r in range(Xt.shape[0]):
        x_ir = Xt[r, i]
        w2 = squared_weights[r]
        row = Xt[r, j0:j1]
        for j in range(m):
            dist[j] += w2 * abs(row[j] - x_ir)
    self_in_chunk = j0 <= i < j1
    if self_in_chunk:
        dist[i - j0] = _SELF_DISTANCE
    d_lo = dist.min()
    for j in range(m):
        dist[j] = (d_lo - dist[j]) * inv_sigma
    _exp_nonpositive(dist, e, exponent_bits[:m])
    if self_in_chunk:
        e[i - j0] = 0.0
    y_i = y[i]
    y_chunk = y[j0:j1]
    z_sum = 0.0
    loss_sum = 0.0
    for j in range(m):
        e_loss[j] = e[j] * abs(y_i - y_chunk[j])
        z_sum += e[j]
        loss_sum += e_loss[j]
    for r in range(Xt.shape[0]):
        x_ir = Xt[r, i]
        row = Xt[r, j0:j1]
        acc_dist = 0.0
        acc_loss_dist = 0.0
        for j in range(m):
            a = abs(row[j] - x_ir)
            acc_dist += e[j] * a
            acc_loss_dist += e_loss[j] * a
        s_dist[r] = acc_dist
        s_loss_dist[r] = acc_loss_dist
    return d_lo, z_sum, loss_sum


def _make_chunk_kernel(parallel):
    """Compile the chunk kernel with or without threads.

    Starting threads costs more than small problems take, and under load an OpenMP region can stall for
    milliseconds, so small problems use the serial build.  Both builds call the same compiled _item_sums,
    so they agree bitwise.  ``group_range`` is a closure variable because numba's cache keys on the
    bytecode and closure, not on ``parallel``: the two builds must differ in one of them.
    """
    group_range = numba.prange if parallel else range

    @numba.njit(parallel=parallel, fastmath=_FASTMATH, cache=True)
    def chunk_partial_sums(Xt, y, squared_weights, query_idx, inv_sigma):  # pragma: no cover
        """Per (reference chunk, query row): the shifted sums the objective and gradient are made of.

        Xt : (d, n) float64, standardised features, one row per feature (columns contiguous in j).
        Returns ``dmin (c, b)``, ``z (c, b)`` = sum_j e_ij, ``loss (c, b)`` = sum_j e_ij l_ij,
        ``s_dist (c, b, d)`` = sum_j e_ij |x_ir - x_jr| and ``s_loss_dist (c, b, d)`` = sum_j e_ij l_ij
        |x_ir - x_jr|, with e_ij = exp(-(D_ij - dmin) / sigma) and dmin the chunk's minimum of D_ij, j != i.
        Each item's sums depend only on its inputs, never on which thread computes them.
        """
        n_features, n_rows = Xt.shape
        n_queries = query_idx.size
        n_chunks = (n_rows + _CHUNK - 1) // _CHUNK
        dmin = np.empty((n_chunks, n_queries))
        z = np.empty((n_chunks, n_queries))
        loss = np.empty((n_chunks, n_queries))
        s_dist = np.empty((n_chunks, n_queries, n_features))
        s_loss_dist = np.empty((n_chunks, n_queries, n_features))
        n_items = n_chunks * n_queries
        n_groups = min(n_items, _ITEM_GROUPS)
        # Items are chunk-major, so a group of consecutive items reuses its chunks from cache; each group
        # allocates its scratch once.
        for group in group_range(n_groups):
            dist = np.empty(_CHUNK)
            e = np.empty(_CHUNK)
            e_loss = np.empty(_CHUNK)
            exponent_bits = np.empty(_CHUNK, dtype=np.int64)
            for item in range(group * n_items // n_groups, (group + 1) * n_items // n_groups):
                c = item // n_queries
                q = item % n_queries
                j0 = c * _CHUNK
                dmin[c, q], z[c, q], loss[c, q] = _item_sums(
                    Xt, y, squared_weights, inv_sigma, query_idx[q], j0, min(n_rows, j0 + _CHUNK), dist, e,
                    e_loss, exponent_bits, s_dist[c, q], s_loss_dist[c, q])
        return dmin, z, loss, s_dist, s_loss_dist

    return chunk_partial_sums


_chunk_partial_sums_parallel = _make_chunk_kernel(parallel=True)
_chunk_partial_sums_serial = _make_chunk_kernel(parallel=False)
#: Query-reference pairs from which the parallel kernel is used (~1 ms of work).
_PARALLEL_MIN_PAIRS = 200_000


def _query_terms(Xt, y, weights, query_idx, sigma):
    """Expected loss ``l_i`` (b,) and ``g_ir = sum_j p_ij (l_i - l_ij) |x_ir - x_jr|`` (b, d) per query."""
    inv_sigma = 1.0 / sigma
    kernel = (_chunk_partial_sums_parallel if len(query_idx) * y.size >= _PARALLEL_MIN_PAIRS
              else _chunk_partial_sums_serial)
    dmin, z, loss, s_dist, s_loss_dist = kernel(
        Xt, y, np.square(weights), np.ascontiguousarray(query_idx, dtype=np.int64), inv_sigma)
    # Merge chunks in a fixed order: rescale each chunk's sums to the row minimum over all chunks.
    row_min = dmin.min(axis=0)
    scale = np.exp((row_min - dmin) * inv_sigma)  # (c, b); 0 for a chunk holding only the query row
    z_all = np.einsum("cb,cb->b", scale, z)
    expected_loss = np.einsum("cb,cb->b", scale, loss) / z_all
    s_dist_all = np.einsum("cb,cbr->br", scale, s_dist)
    s_loss_dist_all = np.einsum("cb,cbr->br", scale, s_loss_dist)
    g = (expected_loss[:, None] * s_dist_all - s_loss_dist_all) / z_all[:, None]
    return expected_loss, g


def objective_and_gradient(w, Xs, y, query_idx=None, sigma=1.0, lambda_=None):
    """NCA regression objective ``f(w)`` and its gradient, for query rows against all reference rows.

    Parameters
    ----------
    w : array-like of shape (d,), float
        Feature weights (may be negative; only ``w**2`` enters the distances).
    Xs : array-like of shape (n, d), float
        Standardised features (see :func:`standardize`); every row is a reference row.
    y : array-like of shape (n,), float
        Response, in its own unit; the loss is ``|y_i - y_j|`` in that unit.
    query_idx : array-like of int, shape (b,), optional
        Rows ``T`` whose expected loss is averaged; all ``n`` rows if omitted.
    sigma : float
        Kernel width, in units of ``D`` (weighted standardised distance).
    lambda_ : float, optional
        Regularisation strength; ``1 / n`` if omitted.

    Returns
    -------
    f : float
        ``(1/|T|) sum_{i in T} l_i + lambda_ * sum_r w_r**2``, in the unit of ``y``.
    grad : ndarray of shape (d,), float64
        ``df/dw_r = (2 w_r / sigma) (1/|T|) sum_i sum_j p_ij (l_i - l_ij) |x_ir - x_jr| + 2 lambda_ w_r``.
    """
    w = np.asarray(w, dtype=np.float64)
    Xt = np.ascontiguousarray(np.asarray(Xs, dtype=np.float64).T)
    y = np.ascontiguousarray(y, dtype=np.float64)
    n_rows = y.shape[0]
    query_idx = np.arange(n_rows) if query_idx is None else np.asarray(query_idx, dtype=np.int64)
    return _objective(w, Xt, y, query_idx, sigma, 1.0 / n_rows if lambda_ is None else lambda_)


def _objective(w, Xt, y, query_idx, sigma, lambda_):
    """:func:`objective_and_gradient` on transposed features ``Xt`` (d, n) and int64 ``query_idx``."""
    loss_sum = 0.0
    g_sum = np.zeros_like(w)
    for start in range(0, query_idx.size, _QUERY_BLOCK):
        expected_loss, g = _query_terms(Xt, y, w, query_idx[start:start + _QUERY_BLOCK], sigma)
        loss_sum += expected_loss.sum()
        g_sum += g.sum(axis=0)
    n_queries = query_idx.size
    f = loss_sum / n_queries + lambda_ * float(w @ w)
    grad = (2.0 * w / sigma) * (g_sum / n_queries) + 2.0 * lambda_ * w
    return f, grad


def _fsum_columns(a):
    """Exactly rounded column sums of (n, d) ``a``: independent of row order."""
    return np.array([math.fsum(column) for column in a.T])


def standardize(X, feature_names=None):
    """Standardise the columns of ``X`` to mean 0 and (population) standard deviation 1.

    Parameters
    ----------
    X : ndarray of shape (n, d), float64, finite, no constant column.
    feature_names : sequence of str of length d, optional
        Column names, only to name constant columns in the error message.

    Returns
    -------
    Xs : ndarray of shape (n, d), float64
    mean : ndarray of shape (d,), float64, in the unit of each column
    scale : ndarray of shape (d,), float64, in the unit of each column

    Raises
    ------
    ValueError
        If a column is constant (its index, and name if given, are named): it carries no information and
        has no scale.
    """
    constant = np.flatnonzero(X.max(axis=0) == X.min(axis=0))
    if constant.size:
        names = "" if feature_names is None else f" ({', '.join(str(feature_names[r]) for r in constant)})"
        raise ValueError(f"column(s) {constant.tolist()}{names} of X are constant; exclude constant "
                         "parameters before NCA")
    n_rows = X.shape[0]
    mean = _fsum_columns(X) / n_rows
    scale = np.sqrt(_fsum_columns(np.square(X - mean)) / n_rows)
    return (X - mean) / scale, mean, scale


def canonical_row_order(Xs, y, decimals=9):
    """A row order of ``(Xs, y)`` that does not depend on the order of the rows or of the columns.

    Rows are sorted by ``y``, then by their standardised values sorted (a key blind to column order),
    then by the values in column order (reached only by rows that are column-permutations of each other
    with equal ``y``).  Values are rounded to ``decimals`` first so that rounding noise from rescaling a
    column does not reorder rows.

    Xs : (n, d) float64 standardised; y : (n,) float64.  Returns (n,) int64 indices.
    """
    rounded = np.round(Xs, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    sorted_values = np.sort(rounded, axis=1)
    # np.lexsort sorts by the last key first.
    keys = [rounded[:, r] for r in reversed(range(rounded.shape[1]))]
    keys += [sorted_values[:, r] for r in reversed(range(rounded.shape[1]))]
    keys.append(y)
    return np.lexsort(keys)


class NCAFeatureSelection(BaseEstimator):
    """NCA feature weights for regression (MATLAB ``fsrnca``-style).

    Parameters
    ----------
    sigma : float, default=1.0
        Kernel width, in units of the weighted standardised L1 distance ``D``.
    lambda_ : float or None, default=None
        Regularisation strength; ``1 / n_samples`` if None (``fsrnca``'s default).
    solver : {"auto", "sgd", "lbfgs"}, default="auto"
        "lbfgs": scipy's L-BFGS-B on the full objective (all rows as queries), for small n.
        "sgd": minibatch stochastic gradient descent, minibatches of ``batch_size`` query rows against all
        reference rows.  "auto": "lbfgs" for ``n_samples <= 1000``, else "sgd" (as ``fsrnca``).
    batch_size : int, default=10
        Query rows per SGD step (``fsrnca``'s MiniBatchSize).
    max_iter : int or None, default=None
        SGD steps (default 4000) or L-BFGS iterations (default 1000).
    learning_rate : float or "auto", default="auto"
        SGD's initial step ``eta0`` in weight units per unit gradient.  "auto" sets it so that the first
        steps change the largest weight by about 0.5 (from a gradient averaged over 10 minibatches), which
        makes it independent of the unit of ``y``.  The step decays as ``eta0 / sqrt(1 + t / 100)``.
    tol : float, default=1e-6
        L-BFGS: tolerance on the projected gradient (``gtol``) and relative change of ``f`` (``ftol``).
        SGD: stop when the averaged weights move less than ``tol`` (max-norm, relative to max ``|w|``)
        over 500 steps.
    random_state : int, default=0
        Seed of the SGD minibatch schedule (drawn on the canonical row order).
    n_jobs : int or None, default=None
        Threads of the numba kernel during ``fit`` (-1: all numba threads; None: numba's current setting,
        e.g. from ``NUMBA_NUM_THREADS``).  The result does not depend on it, bit for bit.

    Attributes
    ----------
    feature_weights_ : ndarray of shape (n_features,), float64
        Raw weights ``|w|`` (dimensionless: they multiply standardised features).
    normalized_weights_ : ndarray of shape (n_features,), float64
        ``|w| / max |w|``, in [0, 1].
    n_features_in_ : int
    feature_names_in_ : ndarray of str, only when ``X`` has string column names.
    n_iter_ : int
        SGD steps or L-BFGS iterations done.
    loss_curve_ : ndarray of shape (n_iter_,), float64
        SGD: the minibatch objective at each step; L-BFGS: the objective after each iteration.
    mean_, scale_ : ndarray of shape (n_features,), float64
        Column means and (population) standard deviations used for standardisation.
    solver_ : str
        The solver used ("sgd" or "lbfgs").
    """

    def __init__(self, sigma=1.0, lambda_=None, solver="auto", batch_size=10, max_iter=None,
                 learning_rate="auto", tol=1e-6, random_state=0, n_jobs=None):
        self.sigma = sigma
        self.lambda_ = lambda_
        self.solver = solver
        self.batch_size = batch_size
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.tol = tol
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _check_params(self, n_rows):
        def positive(name, value, kind=numbers.Real):
            if not isinstance(value, kind) or isinstance(value, bool) or not value > 0:
                raise ValueError(f"{name} must be a positive {kind.__name__}, got {value!r}")

        positive("sigma", self.sigma)
        if self.lambda_ is not None and not (isinstance(self.lambda_, numbers.Real) and self.lambda_ >= 0):
            raise ValueError(f"lambda_ must be None or a non-negative number, got {self.lambda_!r}")
        if self.solver not in ("auto", "sgd", "lbfgs"):
            raise ValueError(f"solver must be 'auto', 'sgd' or 'lbfgs', got {self.solver!r}")
        positive("batch_size", self.batch_size, numbers.Integral)
        if self.max_iter is not None:
            positive("max_iter", self.max_iter, numbers.Integral)
        if self.learning_rate != "auto":
            positive("learning_rate", self.learning_rate)
        if not (isinstance(self.tol, numbers.Real) and self.tol >= 0):
            raise ValueError(f"tol must be a non-negative number, got {self.tol!r}")
        if self.n_jobs is not None and (not isinstance(self.n_jobs, numbers.Integral) or self.n_jobs == 0
                                        or self.n_jobs < -1):
            raise ValueError(f"n_jobs must be None, -1 or a positive int, got {self.n_jobs!r}")
        solver = self.solver if self.solver != "auto" else ("lbfgs" if n_rows <= 1000 else "sgd")
        lambda_ = 1.0 / n_rows if self.lambda_ is None else float(self.lambda_)
        return solver, lambda_

    def fit(self, X, y):
        """Learn the feature weights.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features), float, finite, n_samples >= 2, no constant column
            Parameter values, any unit per column (standardised here).
        y : array-like of shape (n_samples,), float, finite
            Response (e.g. TPR or FDR).

        Returns
        -------
        self
        """
        X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True, ensure_min_samples=2,
                             ensure_all_finite=True)
        solver, lambda_ = self._check_params(X.shape[0])
        Xs, self.mean_, self.scale_ = standardize(X, getattr(self, "feature_names_in_", None))
        order = canonical_row_order(Xs, y)
        Xt = np.ascontiguousarray(Xs[order].T)
        y_sorted = np.ascontiguousarray(y[order])
        threads = numba.get_num_threads()
        if self.n_jobs is not None:
            available = numba.config.NUMBA_NUM_THREADS
            numba.set_num_threads(available if self.n_jobs == -1 else min(self.n_jobs, available))
        try:
            fit_solver = self._fit_lbfgs if solver == "lbfgs" else self._fit_sgd
            w = fit_solver(Xt, y_sorted, lambda_)
        finally:
            numba.set_num_threads(threads)
        self.solver_ = solver
        self.feature_weights_ = np.abs(w)
        top = self.feature_weights_.max()
        self.normalized_weights_ = self.feature_weights_ / top if top > 0 else np.zeros_like(w)
        return self

    def _fit_lbfgs(self, Xt, y, lambda_):
        all_rows = np.arange(y.size)
        curve = []
        result = scipy.optimize.minimize(
            _objective, np.ones(Xt.shape[0]), args=(Xt, y, all_rows, self.sigma, lambda_), jac=True,
            method="L-BFGS-B", callback=lambda intermediate_result: curve.append(intermediate_result.fun),
            options={"maxiter": self.max_iter or 1000, "gtol": self.tol, "ftol": self.tol})
        self.n_iter_ = int(result.nit)
        self.loss_curve_ = np.asarray(curve, dtype=np.float64)
        return result.x

    def _fit_sgd(self, Xt, y, lambda_):
        n_rows = y.size
        max_iter = self.max_iter or 4000
        batch_size = min(self.batch_size, n_rows)
        rng = np.random.default_rng(self.random_state)

        def batches():
            # Epochs of a permutation of the canonical row positions, cut into minibatches.
            while True:
                permutation = rng.permutation(n_rows)
                for start in range(0, n_rows - batch_size + 1, batch_size):
                    yield permutation[start:start + batch_size]

        schedule = batches()
        w = np.ones(Xt.shape[0])
        if self.learning_rate == "auto":
            warmup = np.concatenate([next(schedule) for _ in range(10)])
            _, grad = _objective(w, Xt, y, warmup, self.sigma, lambda_)
            eta0 = 0.5 / max(np.abs(grad).max(), np.finfo(np.float64).tiny)
        else:
            eta0 = float(self.learning_rate)
        # Tail (Polyak) averaging over the second half of the steps damps the minibatch noise.
        average = np.zeros_like(w)
        n_averaged = 0
        tail_start = max_iter // 2
        curve = []
        check_every = 500
        previous_average = None
        for t in range(max_iter):
            f, grad = _objective(w, Xt, y, next(schedule), self.sigma, lambda_)
            curve.append(f)
            w = w - eta0 / math.sqrt(1.0 + t / 100.0) * grad
            if t >= tail_start:
                n_averaged += 1
                average += (w - average) / n_averaged
                if n_averaged % check_every == 0:
                    if previous_average is not None:
                        change = np.abs(average - previous_average).max()
                        if change <= self.tol * max(np.abs(average).max(), np.finfo(np.float64).tiny):
                            break
                    previous_average = average.copy()
        self.n_iter_ = len(curve)
        self.loss_curve_ = np.asarray(curve, dtype=np.float64)
        return average if n_averaged else w

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags
