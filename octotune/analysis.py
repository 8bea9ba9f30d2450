"""Ranking, split, optimisation results and weight statistics of the paper's sections 3.3 and 4.6.

Pure functions on pandas DataFrames; the workflow's scripts read the tables, call these and write the
results.  Every function validates its input table at the edge and raises
:class:`octotune.errors.InputError` (a ``ValueError``) naming the table (``source``: pass the file's
path) and the column or key that is wrong.  Nothing here is random except :func:`split_datasets`, which
is seeded; outputs are sorted, so the same inputs give the same rows in the same order.

Input tables (contracts of the workflow):

- *naive table*: ``dataset``, ``cloud_set``, the point cloud parameters, ``TP FP TN FN`` (int64),
  ``TPR``, ``FDR`` (float64, NaN possible): the naive map's classification of each cloud set.
- *NCA weights table*: ``dataset``, ``environment``, ``texture``, ``metric`` ("TPR" | "FDR"),
  ``parameter``, ``weight`` (raw |w|), ``normalised_weight`` (|w| / max |w|, in [0, 1]).
- *optimisation AUC table*: ``dataset``, ``environment``, ``texture``, ``layout``, ``rank``,
  ``cloud_set``, ``p_max``, ``p_hit``, ``p_miss``, ``p_min``, ``auc`` (float64, NaN possible),
  ``is_default`` (bool: the one row per (dataset, rank) with OctoMap's defaults).
- *validation AUC table*: the same with ``setting`` ("default" | "optimised") instead of ``is_default``.

Status of a (dataset, rank) group in :func:`best_settings` and :func:`validation_improvement`:
``"ok"``, or why its improvement is undefined: ``"all_auc_nan"`` (every setting's AUC is NaN),
``"optimised_auc_nan"``, ``"default_auc_nan"``, ``"default_auc_zero"``.  Groups that are not ``"ok"``
are kept in the output (with a warning) and left out of every downstream statistic, figure value and
frequency count.
"""

from __future__ import annotations

import math
import numbers
import warnings
from fractions import Fraction

import numpy as np
import pandas as pd

from . import OCTOMAP_PARAMETERS, POINT_CLOUD_PARAMETERS
from .errors import InputError

#: The OctoMap parameters optimised by the grid search (p_t is swept to draw each TPR-FDR curve).
OPTIMISED_PARAMETERS = OCTOMAP_PARAMETERS[:4]
#: Cloud set ranks the paper optimises on (section 4.6), out of its 1600 cloud sets.
PAPER_RANKS = (1, 400, 800, 1200, 1600)
PAPER_N_CLOUD_SETS = 1600
#: Parameter groups of the NCA weights.
POINT_CLOUD_GROUP, OCTOMAP_GROUP = "point_cloud", "octomap"
PARAMETER_GROUP = {**{p: POINT_CLOUD_GROUP for p in POINT_CLOUD_PARAMETERS},
                   **{p: OCTOMAP_GROUP for p in OCTOMAP_PARAMETERS}}
METRICS = ("TPR", "FDR")
#: Cut points of the weight shares reported by :func:`weights_summary`: the paper's claims are
#: "TPR: OctoMap mostly > 0.6, point cloud mostly < 0.2; FDR: > 0.5 and < 0.2".
WEIGHT_CUTS = (0.2, 0.5, 0.6)
OK = "ok"
#: Largest accepted AUC: a trapezoid sum of a curve inside the unit square may round a hair above 1.
AUC_MAX = 1.0 + 1e-9
_LABELS = ("environment", "texture", "layout", "cloud_set")


# ----------------------------------------------------------------------------------------- validation
def _check_table(table, columns, source):
    if not isinstance(table, pd.DataFrame):
        raise InputError(f"{source}: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise InputError(f"{source}: missing column(s) {', '.join(missing)} "
                         f"(has: {', '.join(map(str, table.columns))})")


def _check_labels(table, columns, source):
    """Key and label columns: present in every row, and strings (ids compare as text)."""
    for column in columns:
        values = table[column]
        bad = values.isna() | ~values.map(lambda v: isinstance(v, str))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(f"{source}: column {column!r} row {row}: expected a non-empty string, "
                             f"got {values.iloc[row]!r}")


def _numeric(table, column, source, *, allow_nan, lo=None, hi=None):
    """Column as float64; raise on text, on NaN unless allowed, and outside [lo, hi]."""
    try:
        values = pd.to_numeric(table[column], errors="raise").astype(np.float64).to_numpy()
    except (ValueError, TypeError) as exc:
        raise InputError(f"{source}: column {column!r} must be numeric ({exc})") from None
    bad = np.isinf(values)
    if not allow_nan:
        bad |= np.isnan(values)
    with np.errstate(invalid="ignore"):
        if lo is not None:
            bad |= values < lo
        if hi is not None:
            bad |= values > hi
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        span = f" in [{lo}, {hi}]" if lo is not None or hi is not None else ""
        raise InputError(f"{source}: column {column!r} row {row}: expected a finite number{span}"
                         f"{' or NaN' if allow_nan else ''}, got {values[row]!r}")
    return values


def _integers(table, column, source, *, minimum):
    values = _numeric(table, column, source, allow_nan=False, lo=minimum)
    if not np.all(values == np.round(values)):
        row = int(np.flatnonzero(values != np.round(values))[0])
        raise InputError(f"{source}: column {column!r} row {row}: expected an integer, got {values[row]!r}")
    return values.astype(np.int64)


def _booleans(table, column, source):
    values = table[column]
    if values.dtype == bool:
        return values.to_numpy()
    bad = ~values.map(lambda v: isinstance(v, (bool, np.bool_)) or (isinstance(v, numbers.Integral) and v in (0, 1)))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"{source}: column {column!r} row {row}: expected True/False, got {values.iloc[row]!r}")
    return values.astype(bool).to_numpy()


def _check_unique(table, keys, source, what="row"):
    duplicated = table.duplicated(list(keys), keep=False)
    if duplicated.any():
        first = table.loc[duplicated, list(keys)].iloc[0].to_dict()
        raise InputError(f"{source}: more than one {what} for {first}")


def _check_consistent_labels(table, keys, labels, source):
    """Every (dataset, rank) group must carry one environment, texture, layout and cloud set."""
    counts = table.groupby(list(keys), sort=True)[list(labels)].nunique()
    bad = counts[(counts > 1).any(axis=1)]
    if len(bad):
        key = dict(zip(keys, np.atleast_1d(bad.index[0])))
        column = next(c for c in labels if bad.iloc[0][c] > 1)
        raise InputError(f"{source}: {key} has more than one value in column {column!r}")


# ----------------------------------------------------------------------------------- 1. ranking
def rank_cloud_sets(naive, *, source="naive table"):
    """Rank each data set's cloud sets by the FDR of their naive map (section 3.3).

    Parameters
    ----------
    naive : DataFrame
        One row per (``dataset``, ``cloud_set``) with ``FDR`` (float, NaN where the naive map has no
        occupied voxel); other columns are carried along.  Several data sets are ranked separately.
    source : str
        Name of the table in error messages (e.g. its path).

    Returns
    -------
    DataFrame
        A copy with an int64 column ``rank``: 1 = lowest FDR (cleanest cloud set); NaN FDR ranks after
        every number; equal FDRs are ordered by ``cloud_set`` id (string order).  Rows are sorted by
        (``dataset``, ``rank``) with a fresh index.
    """
    _check_table(naive, ("dataset", "cloud_set", "FDR"), source)
    _check_labels(naive, ("dataset", "cloud_set"), source)
    fdr = _numeric(naive, "FDR", source, allow_nan=True, lo=0.0, hi=1.0)
    _check_unique(naive, ("dataset", "cloud_set"), source, "row")
    keyed = naive.assign(_fdr_missing=np.isnan(fdr), _fdr=np.nan_to_num(fdr, nan=0.0))
    # mergesort is stable, and (missing flag, FDR, id) is a total order: the ranking is unique.
    keyed = keyed.sort_values(["dataset", "_fdr_missing", "_fdr", "cloud_set"], kind="mergesort")
    keyed["rank"] = (keyed.groupby("dataset", sort=False).cumcount() + 1).astype(np.int64)
    return keyed.drop(columns=["_fdr_missing", "_fdr"]).reset_index(drop=True)


def _positive_int(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def selected_ranks(n_cloud_sets, ranks=PAPER_RANKS, n_reference=PAPER_N_CLOUD_SETS):
    """The cloud set ranks to optimise on, for a grid of ``n_cloud_sets`` cloud sets.

    The paper takes ranks 1, 400, 800, 1200 and 1600 of 1600.  A grid of another size takes the same
    quantiles: rank ``r`` of ``n_reference`` becomes ``round_half_up(r * n_cloud_sets / n_reference)``
    (exact integer arithmetic), at least 1; duplicates are merged.  For 1600 cloud sets the ranks are
    returned unchanged; for 16 they are [1, 4, 8, 12, 16].

    Returns
    -------
    list of int, sorted ascending, each in [1, n_cloud_sets].
    """
    n = _positive_int(n_cloud_sets, "n_cloud_sets")
    n_ref = _positive_int(n_reference, "n_reference")
    ranks = list(ranks)
    if not ranks:
        raise ValueError("ranks must not be empty")
    for r in ranks:
        if _positive_int(r, "each rank") > n_ref:
            raise ValueError(f"rank {r} exceeds n_reference {n_ref}")
    # floor(x + 1/2) with x = r n / n_ref, in integers: floor((2 r n + n_ref) / (2 n_ref)).
    return sorted({max(1, (2 * int(r) * n + n_ref) // (2 * n_ref)) for r in ranks})


def select_cloud_sets(ranked, ranks, *, source="ranked table"):
    """The rows of ``ranked`` (from :func:`rank_cloud_sets`) whose ``rank`` is in ``ranks``.

    Every data set must have every requested rank (else InputError naming the data set).  Rows are
    sorted by (``dataset``, ``rank``).
    """
    _check_table(ranked, ("dataset", "cloud_set", "rank"), source)
    rank = _integers(ranked, "rank", source, minimum=1)
    wanted = sorted({_positive_int(r, "each rank") for r in ranks})
    if not wanted:
        raise ValueError("ranks must not be empty")
    chosen = ranked[np.isin(rank, wanted)]
    for dataset, group in ranked.groupby("dataset", sort=True):
        missing = sorted(set(wanted) - set(group["rank"].astype(np.int64)))
        if missing:
            raise InputError(f"{source}: dataset {dataset!r} has {len(group)} ranked cloud sets; "
                             f"rank(s) {missing} missing")
    _check_unique(chosen, ("dataset", "rank"), source, "cloud set")
    return chosen.sort_values(["dataset", "rank"], kind="mergesort").reset_index(drop=True)


# ------------------------------------------------------------------------------------- 2. split
def split_datasets(names, train_fraction=0.7, seed=0):
    """Split data set names at random into training and test groups (section 4.6: 70 % / 30 %).

    The names are sorted first, so the split does not depend on their input order; a permutation from
    ``numpy.random.default_rng(seed)`` then picks ``round_half_up(train_fraction * n)`` of them for
    training, clipped so that both groups are non-empty.  For 20 data sets: 14 and 6.

    Returns
    -------
    (train, test) : two sorted lists of str.
    """
    names = list(names)
    if any(not isinstance(n, str) or not n for n in names):
        raise ValueError(f"data set names must be non-empty strings, got {names!r}")
    if len(set(names)) != len(names):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"duplicate data set name(s): {duplicates}")
    if len(names) < 2:
        raise ValueError(f"need at least 2 data sets to split into training and test groups, got {len(names)}")
    if isinstance(train_fraction, bool) or not isinstance(train_fraction, numbers.Real) \
            or not 0 < train_fraction < 1:
        raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    ordered = sorted(names)
    n = len(ordered)
    # Decimal fraction as written (0.7 is 7/10, not 0.69999...) so exact halves round up reliably.
    fraction = Fraction(str(float(train_fraction)))
    n_train = min(max(math.floor(fraction * n + Fraction(1, 2)), 1), n - 1)
    permutation = np.random.default_rng(int(seed)).permutation(n)
    train = sorted(ordered[i] for i in permutation[:n_train])
    test = sorted(ordered[i] for i in permutation[n_train:])
    return train, test


# ------------------------------------------------------------------------------ 3. optimisation
def _status(auc_optimised, auc_default):
    """Per group: "ok" or why the improvement is undefined (see the module docstring)."""
    opt_nan, def_nan = np.isnan(auc_optimised), np.isnan(auc_default)
    status = np.full(len(auc_default), OK, dtype=object)
    status[def_nan & ~opt_nan] = "default_auc_nan"
    status[~def_nan & (auc_default == 0)] = "default_auc_zero"
    status[opt_nan & ~def_nan] = "optimised_auc_nan"
    status[opt_nan & def_nan] = "all_auc_nan"
    return status


def _improvement_percent(auc_optimised, auc_default, status):
    with np.errstate(divide="ignore", invalid="ignore"):
        improvement = 100.0 * (auc_optimised - auc_default) / auc_default
    return np.where(status == OK, improvement, np.nan)


def _warn_excluded(result, source):
    excluded = result[result["status"] != OK]
    for status, group in excluded.groupby("status", sort=True):
        cases = ", ".join(f"{d}/rank {r}" for d, r in zip(group["dataset"], group["rank"]))
        reason = {"all_auc_nan": "the AUC is NaN for every setting",
                  "optimised_auc_nan": "the AUC is NaN for every optimised setting",
                  "default_auc_nan": "the default setting's AUC is NaN",
                  "default_auc_zero": "the default setting's AUC is 0"}[status]
        warnings.warn(f"{source}: {len(group)} (dataset, rank) group(s) excluded from the statistics "
                      f"because {reason}: {cases}", RuntimeWarning, stacklevel=3)


def best_settings(opt, *, source="optimisation AUC table"):
    """Per training (dataset, rank): the best non-default OctoMap setting by AUC, against the default.

    Parameters
    ----------
    opt : DataFrame
        The optimisation AUC table (module docstring): per (``dataset``, ``rank``) exactly one row with
        ``is_default`` True and any number of non-default settings, each (p_max, p_hit, p_miss, p_min)
        at most once.

    Returns
    -------
    DataFrame, one row per (dataset, rank), sorted by them, with columns ``dataset``, ``environment``,
    ``texture``, ``layout``, ``rank`` (int64), ``cloud_set``, ``p_max``, ``p_hit``, ``p_miss``,
    ``p_min`` (the best setting; NaN if none has an AUC), ``auc_best``, ``auc_default``,
    ``improvement_percent`` = 100 (auc_best - auc_default) / auc_default, ``n_settings`` (non-default
    settings tried), ``status``.  The best is the highest AUC; equal AUCs go to the smallest
    (p_max, p_hit, p_miss, p_min) tuple.  NaN AUCs never win.  Groups whose status is not "ok" raise a
    RuntimeWarning and carry NaN improvement.
    """
    columns = ("dataset", *_LABELS[:3], "rank", "cloud_set", *OPTIMISED_PARAMETERS, "auc", "is_default")
    _check_table(opt, columns, source)
    _check_labels(opt, ("dataset", *_LABELS), source)
    table = opt.loc[:, list(columns)].copy()
    table["rank"] = _integers(opt, "rank", source, minimum=1)
    for p in OPTIMISED_PARAMETERS:
        table[p] = _numeric(opt, p, source, allow_nan=False, lo=0.0, hi=1.0)
    table["auc"] = _numeric(opt, "auc", source, allow_nan=True, lo=0.0, hi=AUC_MAX)
    table["is_default"] = _booleans(opt, "is_default", source)
    keys = ["dataset", "rank"]
    _check_consistent_labels(table, keys, _LABELS, source)
    n_default = table.groupby(keys, sort=True)["is_default"].sum()
    if (n_default != 1).any():
        key = n_default.index[np.flatnonzero((n_default != 1).to_numpy())[0]]
        raise InputError(f"{source}: dataset {key[0]!r} rank {key[1]} has {int(n_default[key])} rows with "
                         f"is_default True; expected exactly 1")
    candidates = table[~table["is_default"]]
    _check_unique(candidates, (*keys, *OPTIMISED_PARAMETERS), source, "non-default row")

    defaults = table[table["is_default"]].set_index(keys).sort_index()
    result = defaults[list(_LABELS)].copy()
    result["auc_default"] = defaults["auc"]
    ranked = candidates.assign(_neg_auc=-candidates["auc"]).sort_values(
        [*keys, "_neg_auc", *OPTIMISED_PARAMETERS], kind="mergesort", na_position="last")
    best = ranked.groupby(keys, sort=True).head(1).set_index(keys)
    for p in OPTIMISED_PARAMETERS:
        result[p] = best[p].where(best["auc"].notna())
    result["auc_best"] = best["auc"]
    result["n_settings"] = candidates.groupby(keys, sort=True).size()
    result = result.reset_index()
    result["n_settings"] = result["n_settings"].fillna(0).astype(np.int64)
    auc_best, auc_default = result["auc_best"].to_numpy(float), result["auc_default"].to_numpy(float)
    result["status"] = _status(auc_best, auc_default)
    result["improvement_percent"] = _improvement_percent(auc_best, auc_default, result["status"].to_numpy())
    result["rank"] = result["rank"].astype(np.int64)
    order = ["dataset", *_LABELS[:3], "rank", "cloud_set", *OPTIMISED_PARAMETERS, "auc_best", "auc_default",
             "improvement_percent", "n_settings", "status"]
    result = result[order]
    _warn_excluded(result, source)
    return result


def _ok_rows(best, source, columns):
    _check_table(best, (*columns, "status"), source)
    return best[best["status"] == OK]


# ------------------------------------------------------------------------------------ 4. frequency
def optimum_frequency(best, *, source="best settings table"):
    """How often each value is optimal, per parameter and cloud set rank group (Figure 7).

    Parameters
    ----------
    best : DataFrame from :func:`best_settings`; only rows with status "ok" are counted.

    Returns
    -------
    DataFrame with columns ``parameter`` (p_max, p_hit, p_miss, p_min, in that order), ``rank``
    (int64), ``value`` (float64, the exact values of the table: the grid is built from integer steps,
    so equal values compare equal), ``count`` (int64) and ``share`` (count / groups of that rank).
    Every value optimal in some group appears in every rank group, with count 0 where it is never
    optimal, so rows are a complete (parameter, rank, value) grid sorted in that order.
    """
    ok = _ok_rows(best, source, ("rank", *OPTIMISED_PARAMETERS))
    rows = []
    if len(ok):
        rank_of_row = _integers(ok, "rank", source, minimum=1)
        for p in OPTIMISED_PARAMETERS:
            values = _numeric(ok, p, source, allow_nan=False, lo=0.0, hi=1.0)
            for r in np.unique(rank_of_row):
                in_rank = values[rank_of_row == r]
                for v in np.unique(values):
                    count = int(np.sum(in_rank == v))
                    rows.append((p, int(r), float(v), count, count / len(in_rank)))
    frequency = pd.DataFrame(rows, columns=["parameter", "rank", "value", "count", "share"])
    return frequency.astype({"parameter": object, "rank": np.int64, "value": np.float64, "count": np.int64,
                             "share": np.float64})


def most_frequent_optimum(best, *, source="best settings table"):
    """The most frequent optimal value of each of p_max, p_hit, p_miss, p_min (section 4.6).

    Counted over all rank groups together (status "ok" rows of :func:`best_settings`).  Ties: first the
    value that is most frequent (the mode, ties included) in the most rank groups, then the smaller
    value.

    Returns
    -------
    dict from parameter name to float.  Raises ValueError when no group is "ok".
    """
    frequency = optimum_frequency(best, source=source)
    if frequency.empty:
        raise ValueError(f"{source}: no (dataset, rank) group with a valid AUC; no optimum to count")
    optimum = {}
    for p in OPTIMISED_PARAMETERS:
        f = frequency[frequency["parameter"] == p]
        total = f.groupby("value")["count"].sum()
        group_max = f.groupby("rank")["count"].transform("max")
        modes = f[(f["count"] == group_max) & (f["count"] > 0)].groupby("value").size()
        scores = pd.DataFrame({"value": total.index.to_numpy(), "total": total.to_numpy(),
                               "modes": modes.reindex(total.index, fill_value=0).to_numpy()})
        scores = scores.sort_values(["total", "modes", "value"], ascending=[False, False, True], kind="mergesort")
        optimum[p] = float(scores["value"].iloc[0])
    return optimum


# ----------------------------------------------------------------------------------- 5. validation
def validation_improvement(validation, *, source="validation AUC table"):
    """Per test (dataset, rank): the AUC of the default and of the optimised setting (Figure 8).

    Parameters
    ----------
    validation : DataFrame
        The validation AUC table: per (``dataset``, ``rank``) exactly one row with ``setting``
        "default" and one with "optimised".

    Returns
    -------
    DataFrame, one row per (dataset, rank), sorted, with ``dataset``, ``environment``, ``texture``,
    ``layout``, ``rank``, ``cloud_set``, the optimised ``p_max``, ``p_hit``, ``p_miss``, ``p_min``,
    ``auc_default``, ``auc_optimised``, ``improvement_percent`` and ``status`` (NaN improvement and a
    RuntimeWarning unless "ok").
    """
    columns = ("dataset", *_LABELS[:3], "rank", "cloud_set", *OPTIMISED_PARAMETERS, "auc", "setting")
    _check_table(validation, columns, source)
    _check_labels(validation, ("dataset", *_LABELS, "setting"), source)
    table = validation.loc[:, list(columns)].copy()
    table["rank"] = _integers(validation, "rank", source, minimum=1)
    for p in OPTIMISED_PARAMETERS:
        table[p] = _numeric(validation, p, source, allow_nan=False, lo=0.0, hi=1.0)
    table["auc"] = _numeric(validation, "auc", source, allow_nan=True, lo=0.0, hi=AUC_MAX)
    unknown = ~table["setting"].isin(["default", "optimised"])
    if unknown.any():
        row = int(np.flatnonzero(unknown.to_numpy())[0])
        raise InputError(f"{source}: column 'setting' row {row}: expected 'default' or 'optimised', "
                         f"got {table['setting'].iloc[row]!r}")
    keys = ["dataset", "rank"]
    _check_consistent_labels(table, keys, _LABELS, source)
    _check_unique(table, (*keys, "setting"), source, "row per setting")
    counts = table.groupby(keys, sort=True)["setting"].nunique()
    if (counts != 2).any():
        key = counts.index[np.flatnonzero((counts != 2).to_numpy())[0]]
        raise InputError(f"{source}: dataset {key[0]!r} rank {key[1]} needs one 'default' and one "
                         f"'optimised' row")
    wide = table.pivot(index=keys, columns="setting", values="auc").sort_index()
    optimised = table[table["setting"] == "optimised"].set_index(keys).sort_index()
    result = optimised[list(_LABELS) + list(OPTIMISED_PARAMETERS)].copy()
    result["auc_default"] = wide["default"]
    result["auc_optimised"] = wide["optimised"]
    result = result.reset_index()
    auc_opt, auc_def = result["auc_optimised"].to_numpy(float), result["auc_default"].to_numpy(float)
    result["status"] = _status(auc_opt, auc_def)
    result["improvement_percent"] = _improvement_percent(auc_opt, auc_def, result["status"].to_numpy())
    result["rank"] = result["rank"].astype(np.int64)
    order = ["dataset", *_LABELS[:3], "rank", "cloud_set", *OPTIMISED_PARAMETERS, "auc_default",
             "auc_optimised", "improvement_percent", "status"]
    result = result[order]
    _warn_excluded(result, source)
    return result


# -------------------------------------------------------------------------------------- 6. weights
def weights_summary(weights, cuts=WEIGHT_CUTS, *, source="NCA weights table"):
    """Distribution over data sets of the normalised NCA weights (Figure 5), per metric.

    Parameters
    ----------
    weights : DataFrame
        The NCA weights table: one row per (``dataset``, ``metric``, ``parameter``) with
        ``normalised_weight`` in [0, 1] (NaN rows, e.g. when every weight is 0, are dropped with a
        RuntimeWarning).
    cuts : sequence of float
        Cut points c for the share columns ``share_gt_<c>`` (fraction of weights > c) and
        ``share_lt_<c>`` (fraction < c).

    Returns
    -------
    DataFrame with, per metric (TPR then FDR), one ``level`` "parameter" row per parameter (point cloud
    parameters in Table 1 order, then OctoMap's in Table 2 order) and one ``level`` "group" row per
    parameter group pooling that group's weights over parameters and data sets (``parameter`` is
    "(all)"); columns ``metric``, ``level``, ``group`` ("point_cloud" | "octomap"), ``parameter``,
    ``n`` (weights), ``mean``, ``median``, ``q1``, ``q3`` (linear-interpolated quartiles), ``min``,
    ``max`` and the share columns.
    """
    _check_table(weights, ("dataset", "metric", "parameter", "normalised_weight"), source)
    _check_labels(weights, ("dataset", "metric", "parameter"), source)
    cuts = [float(c) for c in cuts]
    bad_metric = ~weights["metric"].isin(METRICS)
    if bad_metric.any():
        row = int(np.flatnonzero(bad_metric.to_numpy())[0])
        raise InputError(f"{source}: column 'metric' row {row}: expected one of {METRICS}, "
                         f"got {weights['metric'].iloc[row]!r}")
    bad_parameter = ~weights["parameter"].isin(list(PARAMETER_GROUP))
    if bad_parameter.any():
        row = int(np.flatnonzero(bad_parameter.to_numpy())[0])
        raise InputError(f"{source}: column 'parameter' row {row}: unknown parameter "
                         f"{weights['parameter'].iloc[row]!r}")
    _check_unique(weights, ("dataset", "metric", "parameter"), source, "weight")
    # 1 + 1e-9: |w|/max|w| may round a hair above 1 in a writer's arithmetic.
    value = _numeric(weights, "normalised_weight", source, allow_nan=True, lo=0.0, hi=1.0 + 1e-9)
    table = weights.assign(normalised_weight=value)
    if np.isnan(value).any():
        dropped = table[np.isnan(value)]
        warnings.warn(f"{source}: {len(dropped)} NaN normalised weight(s) left out: " + ", ".join(
            f"{d}/{m}/{p}" for d, m, p in zip(dropped["dataset"], dropped["metric"], dropped["parameter"])),
            RuntimeWarning, stacklevel=2)
        table = table[~np.isnan(value)]

    def stats(v):
        v = np.asarray(v, dtype=np.float64)
        row = {"n": len(v), "mean": v.mean(), "median": np.median(v), "q1": np.percentile(v, 25),
               "q3": np.percentile(v, 75), "min": v.min(), "max": v.max()}
        for c in cuts:
            row[f"share_gt_{c:g}"] = float(np.mean(v > c))
            row[f"share_lt_{c:g}"] = float(np.mean(v < c))
        return row

    rows = []
    for metric in METRICS:
        of_metric = table[table["metric"] == metric]
        for group, names in ((POINT_CLOUD_GROUP, POINT_CLOUD_PARAMETERS), (OCTOMAP_GROUP, OCTOMAP_PARAMETERS)):
            for p in names:
                v = of_metric.loc[of_metric["parameter"] == p, "normalised_weight"]
                if len(v):
                    rows.append({"metric": metric, "level": "parameter", "group": group, "parameter": p, **stats(v)})
        for group, names in ((POINT_CLOUD_GROUP, POINT_CLOUD_PARAMETERS), (OCTOMAP_GROUP, OCTOMAP_PARAMETERS)):
            v = of_metric.loc[of_metric["parameter"].isin(names), "normalised_weight"]
            if len(v):
                rows.append({"metric": metric, "level": "group", "group": group, "parameter": "(all)", **stats(v)})
    columns = ["metric", "level", "group", "parameter", *stats([0.0]).keys()]
    summary = pd.DataFrame(rows, columns=columns)
    return summary.astype({"n": np.int64})
