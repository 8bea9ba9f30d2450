"""``results/summary.md``: this run's findings beside the paper's (sections 4.6 and 4.7).

Each finding of the paper is checked by one explicit comparison, written in :func:`findings` and
stated in the summary's text, that decides the verdict "agrees" or "does not agree" ("not tested"
when the run has too little data for the comparison).  The thresholds are the paper's own numbers;
where the paper gives a magnitude ("up to 15 %"), the run agrees when its maximum lies within a
factor of :data:`MAGNITUDE_FACTOR` of it.  Nothing is tuned: the verdicts follow from the tables.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from .analysis import OCTOMAP_GROUP, OK, OPTIMISED_PARAMETERS, POINT_CLOUD_GROUP, _check_table
from .errors import InputError
from .fileio import atomic_open

AGREES, DISAGREES, NOT_TESTED = "agrees", "does not agree", "not tested"
#: Section 4.6: "for TPR, the majority of OctoMap parameter weights are over 0.6 while most point cloud
#: parameter weights are under 0.2"; for FDR "mostly being above 0.5 and under 0.2".
PAPER_WEIGHT_LEVELS = {"TPR": (0.6, 0.2), "FDR": (0.5, 0.2)}
#: Section 4.6: the most frequent optimal values found by training.
PAPER_OPTIMUM = {"p_max": 0.98, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02}
#: Section 4.6: highest improvement over the defaults, training (Figure 6) and validation (Figure 8), %.
PAPER_MAX_TRAINING_IMPROVEMENT = 15.0
PAPER_MAX_VALIDATION_IMPROVEMENT = 9.0
#: A magnitude agrees when the run's value lies in [paper / factor, paper * factor].
MAGNITUDE_FACTOR = 2.0
#: Keys of ``run_info`` shown first, in this order, with these labels; other keys follow, sorted.
RUN_INFO_LABELS = {
    "config": "config", "datasets": "data sets", "train": "training data sets", "test": "test data sets",
    "seed": "split seed", "train_fraction": "training fraction",
    "cloud_sets": "cloud sets per data set", "n_cloud_sets": "cloud sets per data set",
    "ranks": "selected cloud set ranks",
    "reduction_settings": "OctoMap settings (reduction)", "n_settings_reduction": "OctoMap settings (reduction)",
    "optimisation_settings": "OctoMap settings (optimisation)",
    "n_settings_optimisation": "OctoMap settings (optimisation)",
    "pairs_per_dataset": "(cloud set, OctoMap setting) pairs per data set",
    "n_thresholds": "thresholds per AUC curve", "width": "image width (px)", "height": "image height (px)",
    "keyframes": "keyframes per data set", "verification": "replay vs graph2tree verification",
}


@dataclass(frozen=True)
class Finding:
    """One of the paper's findings, the run's numbers and the comparison that decides the verdict."""

    claim: str
    paper: str
    reproduction: str
    comparison: str
    verdict: str


def _verdict(condition):
    return AGREES if condition else DISAGREES


def _pct(x):
    return f"{x:+.1f} %"


def _mean_default_auc(table, column, label):
    values = table.loc[table[column] == label, "auc_default"].to_numpy(float)
    return float(values.mean()) if len(values) else np.nan


def _spearman(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return np.nan
    return float(spearmanr(x, y).statistic)


def _weight_findings(weights_summary):
    found = []
    groups = weights_summary[weights_summary["level"] == "group"]
    for metric, (high, low) in PAPER_WEIGHT_LEVELS.items():
        rows = groups[groups["metric"] == metric].set_index("group")
        claim = f"{metric}: mapping (OctoMap) parameters weigh more than point cloud parameters"
        if not {POINT_CLOUD_GROUP, OCTOMAP_GROUP} <= set(rows.index):
            found.append(Finding(claim, "Figure 5", "no weights for both groups", "-", NOT_TESTED))
            found.append(Finding(f"{metric}: OctoMap weights mostly > {high:g}, point cloud mostly < {low:g}",
                                 f"> {high:g} / < {low:g}", "no weights for both groups", "-", NOT_TESTED))
            continue
        om, pc = rows.loc[OCTOMAP_GROUP], rows.loc[POINT_CLOUD_GROUP]
        found.append(Finding(
            claim, "OctoMap higher (Figure 5)",
            f"median {om['median']:.2f} vs {pc['median']:.2f}; mean {om['mean']:.2f} vs {pc['mean']:.2f}",
            "OctoMap median > point cloud median and OctoMap mean > point cloud mean",
            _verdict(om["median"] > pc["median"] and om["mean"] > pc["mean"])))
        claim = f"{metric}: OctoMap weights mostly > {high:g}, point cloud weights mostly < {low:g}"
        gt, lt = f"share_gt_{high:g}", f"share_lt_{low:g}"
        if gt not in rows.columns or lt not in rows.columns:
            found.append(Finding(claim, f"> {high:g} / < {low:g}", f"columns {gt}, {lt} missing", "-", NOT_TESTED))
            continue
        found.append(Finding(
            claim, f"majority > {high:g} / majority < {low:g}",
            f"{100 * om[gt]:.0f} % of OctoMap weights > {high:g}; "
            f"{100 * pc[lt]:.0f} % of point cloud weights < {low:g}",
            "both shares > 50 %", _verdict(om[gt] > 0.5 and pc[lt] > 0.5)))
    return found


def _magnitude_finding(claim, paper_max, improvements):
    lo, hi = paper_max / MAGNITUDE_FACTOR, paper_max * MAGNITUDE_FACTOR
    comparison = f"maximum in [{lo:g}, {hi:g}] % (factor {MAGNITUDE_FACTOR:g} of the paper's)"
    if not len(improvements):
        return Finding(claim, f"up to {paper_max:g} %", "no valid case", comparison, NOT_TESTED)
    top = float(np.max(improvements))
    return Finding(claim, f"up to {paper_max:g} %", f"up to {_pct(top)}", comparison, _verdict(lo <= top <= hi))


def _correlation_finding(claim, paper, default_auc, improvement):
    rho = _spearman(default_auc, improvement)
    comparison = "Spearman correlation of improvement with default AUC < 0"
    if np.isnan(rho):
        return Finding(claim, paper, "fewer than 3 varying cases", comparison, NOT_TESTED)
    return Finding(claim, paper, f"rho = {rho:+.2f} (n = {len(default_auc)})", comparison, _verdict(rho < 0))


def _is_mode_everywhere(frequency, parameter, value):
    """Per rank group: is ``value`` among the most frequent optimal values (ties count)?"""
    rows = frequency[frequency["parameter"] == parameter]
    top = rows.groupby("rank", sort=True)["count"].max()
    of_value = rows[np.isclose(rows["value"], value, rtol=0, atol=1e-9)].set_index("rank")["count"]
    return (of_value.reindex(top.index, fill_value=0) == top) & (top > 0)


def _rank_mean(frequency, parameter):
    """Mean optimal value per rank group, from the counts."""
    rows = frequency[frequency["parameter"] == parameter]
    weighted = (rows["value"] * rows["count"]).groupby(rows["rank"]).sum()
    counts = rows.groupby("rank")["count"].sum()
    return (weighted / counts)[counts > 0]


def _frequency_findings(frequency, optimum):
    found = []
    for p in OPTIMISED_PARAMETERS:
        value = optimum.get(p)
        found.append(Finding(
            f"most frequent optimal {p}", f"{PAPER_OPTIMUM[p]:g}",
            "none" if value is None else f"{value:g}", "equal (to 1e-9)",
            NOT_TESTED if value is None else _verdict(abs(value - PAPER_OPTIMUM[p]) <= 1e-9)))
    for p in ("p_max", "p_hit"):
        claim = f"optimal {p} does not change with the cloud set rank (dominated by {PAPER_OPTIMUM[p]:g})"
        comparison = "the run's most frequent value is a most frequent value in every rank group"
        value = optimum.get(p)
        mode_in = _is_mode_everywhere(frequency, p, value) if value is not None else pd.Series(dtype=bool)
        if len(mode_in) < 2:
            found.append(Finding(claim, "no obvious change", "fewer than 2 rank groups", comparison, NOT_TESTED))
            continue
        text = f"{value:g} is the mode in {int(mode_in.sum())} of {len(mode_in)} rank groups"
        missed = [str(r) for r, ok in mode_in.items() if not ok]
        if missed:
            text += f" (not in rank {', '.join(missed)})"
        found.append(Finding(claim, "no obvious change", text, comparison, _verdict(bool(mode_in.all()))))
    for p in ("p_miss", "p_min"):
        means = _rank_mean(frequency, p)
        claim = f"optimal {p} gets smaller as the point clouds get worse"
        comparison = "mean optimum at the highest rank < at the lowest rank"
        if len(means) < 2:
            found.append(Finding(claim, "smaller for worse clouds", "fewer than 2 rank groups", comparison, NOT_TESTED))
        else:
            found.append(Finding(claim, "smaller for worse clouds",
                                 f"mean {means.iloc[0]:.3f} (rank {means.index[0]}) -> {means.iloc[-1]:.3f} "
                                 f"(rank {means.index[-1]})", comparison, _verdict(means.iloc[-1] < means.iloc[0])))
    return found


def findings(weights_summary, best, frequency, optimum, validation):
    """Check each of the paper's findings against this run's tables.

    Parameters
    ----------
    weights_summary : DataFrame from :func:`octotune.analysis.weights_summary`.
    best : DataFrame from :func:`octotune.analysis.best_settings` (training data sets).
    frequency : DataFrame from :func:`octotune.analysis.optimum_frequency`.
    optimum : dict from :func:`octotune.analysis.most_frequent_optimum` (may be empty).
    validation : DataFrame from :func:`octotune.analysis.validation_improvement` (test data sets).

    Returns
    -------
    list of :class:`Finding`, in the order of the paper's text.  Only rows with status "ok" count.
    """
    _check_table(weights_summary, ("metric", "level", "group", "median", "mean"), "weights summary")
    result_columns = ("dataset", "environment", "texture", "rank", "auc_default", "improvement_percent", "status")
    _check_table(best, (*result_columns, "auc_best"), "best settings table")
    _check_table(validation, (*result_columns, "auc_optimised"), "validation improvement table")
    _check_table(frequency, ("parameter", "rank", "value", "count"), "optimum frequency table")
    if not isinstance(optimum, Mapping):
        raise InputError(f"optimum: expected a dict from parameter to value, got {type(optimum).__name__}")
    train = best[best["status"] == OK]
    test = validation[validation["status"] == OK]

    found = _weight_findings(weights_summary)
    improvements = train["improvement_percent"].to_numpy(float)
    found.append(Finding(
        "optimisation improves on the defaults in every training case", "all cases improve",
        f"{int(np.sum(improvements > 0))} of {len(improvements)} improve; lowest "
        + (_pct(improvements.min()) if len(improvements) else "-"),
        "every improvement > 0", _verdict(bool(np.all(improvements > 0))) if len(improvements) else NOT_TESTED))
    found.append(_magnitude_finding("highest improvement on training data sets (Figure 6)",
                                    PAPER_MAX_TRAINING_IMPROVEMENT, improvements))
    building, parking = (_mean_default_auc(train, "environment", e) for e in ("building", "parking"))
    found.append(Finding(
        "default AUC is better in front of buildings than in the parking lot (training)", "building > parking",
        f"mean default AUC {building:.3f} vs {parking:.3f}", "mean building > mean parking",
        NOT_TESTED if np.isnan(building) or np.isnan(parking) else _verdict(building > parking)))
    everything = pd.concat([train, test], ignore_index=True)
    pairs = []
    for environment, rows in everything.groupby("environment", sort=True):
        voronoi, plain = (_mean_default_auc(rows, "texture", t) for t in ("voronoi", "plain"))
        if not (np.isnan(voronoi) or np.isnan(plain)):
            pairs.append((environment, voronoi, plain))
    found.append(Finding(
        "default AUC is better with Voronoi boxes than plain ones, in each environment (all data sets)",
        "Voronoi > plain",
        "; ".join(f"{e}: {v:.3f} vs {p:.3f}" for e, v, p in pairs) or "no environment with both textures",
        "mean Voronoi > mean plain in every environment",
        _verdict(all(v > p for _, v, p in pairs)) if pairs else NOT_TESTED))
    ranks = sorted(set(train["rank"]))
    claim = "higher improvement when the point cloud quality degrades (training)"
    comparison = "mean improvement at the highest rank > at the lowest rank (cleanest clouds)"
    if len(ranks) < 2:
        found.append(Finding(claim, "higher for worse clouds", "fewer than 2 rank groups", comparison, NOT_TESTED))
    else:
        first, last = (float(train.loc[train["rank"] == r, "improvement_percent"].mean())
                       for r in (ranks[0], ranks[-1]))
        found.append(Finding(claim, "higher for worse clouds",
                             f"mean {_pct(first)} (rank {ranks[0]}) -> {_pct(last)} (rank {ranks[-1]})",
                             comparison, _verdict(last > first)))
    found.append(_correlation_finding("training: the improvement grows as the default AUC falls", "yes (section 4.7)",
                                      train["auc_default"], train["improvement_percent"]))
    found.extend(_frequency_findings(frequency, optimum))
    validation_improvements = test["improvement_percent"].to_numpy(float)
    found.append(_magnitude_finding("highest improvement on test data sets (Figure 8)",
                                    PAPER_MAX_VALIDATION_IMPROVEMENT, validation_improvements))
    found.append(_correlation_finding("validation: the improvement grows as the default AUC falls", "yes (Figure 8)",
                                      test["auc_default"], test["improvement_percent"]))
    negative = test["improvement_percent"] < 0
    claim = "validation: the improvement is negative where the default AUC is already high"
    comparison = "some improvement < 0, and their mean default AUC > that of the others"
    if len(test) == 0:
        found.append(Finding(claim, "some negative", "no valid case", comparison, NOT_TESTED))
    elif not negative.any():
        found.append(Finding(claim, "some negative", f"none of {len(test)} is negative", comparison, DISAGREES))
    elif negative.all():
        found.append(Finding(claim, "some negative", f"all {len(test)} are negative", comparison, DISAGREES))
    else:
        high, rest = (float(test.loc[m, "auc_default"].mean()) for m in (negative, ~negative))
        found.append(Finding(claim, "some negative",
                             f"{int(negative.sum())} of {len(test)} negative; their mean default AUC {high:.3f} "
                             f"vs {rest:.3f}", comparison, _verdict(high > rest)))
    return found


def _md_table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return lines


def _fmt(x, spec):
    return "-" if x is None or (isinstance(x, float) and np.isnan(x)) else format(x, spec)


def _format_value(value):
    """A run_info value as text.  A list of records (dicts) is summarised by its count, per boolean
    field how many are true and per integer field the total; other fields (wall-clock timings,
    paths) are left out so that the summary does not change between identical runs."""
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, Mapping) for v in value):
        keys = sorted({k for v in value for k in v})
        parts = [f"{len(value)} records"]
        for key in keys:
            column = [v.get(key) for v in value]
            if all(isinstance(c, (bool, np.bool_)) for c in column):
                parts.append(f"{key}: {sum(bool(c) for c in column)} of {len(value)}")
            elif all(isinstance(c, (int, np.integer)) and not isinstance(c, bool) for c in column):
                parts.append(f"{key}: {sum(int(c) for c in column)} in total")
        return "; ".join(parts)
    if isinstance(value, (list, tuple)):
        return ", ".join(str(v) for v in value) + f" ({len(value)})"
    return str(value)


def write_summary(path, weights_summary, best, frequency, optimum, validation, run_info):
    """Write the findings of this run beside the paper's as Markdown at ``path`` (atomically).

    Parameters
    ----------
    path : str or Path, usually ``results/summary.md``.
    weights_summary, best, frequency, optimum, validation : the analysis results (see :func:`findings`).
    run_info : mapping
        The run's size and set-up; the keys of :data:`RUN_INFO_LABELS` (``datasets``, ``train``,
        ``test``, ``cloud_sets``, ``ranks``, ``optimisation_settings``, ...) come first with readable
        labels, any other key after them.  Lists of records (e.g. ``verification``) are summarised
        (see ``_format_value``); the summary has no timestamp, so identical runs give identical bytes.

    Returns
    -------
    list of :class:`Finding`, as written.
    """
    if not isinstance(run_info, Mapping):
        raise InputError(f"run_info: expected a mapping, got {type(run_info).__name__}")
    found = findings(weights_summary, best, frequency, optimum, validation)
    tally = {v: sum(f.verdict == v for f in found) for v in (AGREES, DISAGREES, NOT_TESTED)}
    lines = ["# octotune: reproduction summary", "",
             "Reproduction of Sensors 2021, 21(21), 7004 (parameter reduction and optimisation for StereoSGBM "
             "point clouds and OctoMap maps), sections 3.3 and 4.6. Every verdict below comes from the explicit "
             "comparison written beside it; nothing was tuned to make the numbers agree.", "",
             f"**{tally[AGREES]} of {len(found)} findings agree with the paper, {tally[DISAGREES]} do not agree, "
             f"{tally[NOT_TESTED]} could not be tested.**", "", "## Run size", ""]
    for key, label in RUN_INFO_LABELS.items():
        if key in run_info:
            lines.append(f"- {label}: {_format_value(run_info[key])}")
    for key in sorted(k for k in run_info if k not in RUN_INFO_LABELS):
        lines.append(f"- {key}: {_format_value(run_info[key])}")
    for name, table in (("training", best), ("validation", validation)):
        excluded = table[table["status"] != OK]
        cases = ", ".join(f"{d}/rank {r} {s}" for d, r, s in
                          zip(excluded["dataset"], excluded["rank"], excluded["status"]))
        lines.append(f"- {name}: {table['dataset'].nunique()} data sets, {len(table)} (data set, rank) cases, "
                     f"{len(excluded)} excluded (NaN or zero AUC{': ' + cases if cases else ''})")
    if "n_settings" in best.columns and len(best):
        lines.append(f"- non-default OctoMap settings per training case: {int(best['n_settings'].min())}"
                     f"-{int(best['n_settings'].max())}")

    lines += ["", "## Findings", ""]
    for i, f in enumerate(found, 1):
        verdict = "**Not tested** here" if f.verdict == NOT_TESTED else f"**This reproduction {f.verdict}**"
        lines.append(f"{i}. {f.claim}: paper {f.paper}; this run {f.reproduction}. Test: {f.comparison}. "
                     f"{verdict}.")
    lines += ["", "## NCA weights (Figure 5)", ""]
    shown = pd.concat([weights_summary[weights_summary["metric"] == m] for m in ("TPR", "FDR")])
    lines += _md_table(["metric", "parameter", "group", "n", "median", "q1", "q3", "mean"],
                       [(r.metric, r.parameter, r.group, r.n, _fmt(r.median, ".2f"), _fmt(r.q1, ".2f"),
                         _fmt(r.q3, ".2f"), _fmt(r.mean, ".2f")) for r in shown.itertuples()])
    lines += ["", "## Optimisation on training data sets (Figure 6)", ""]
    lines += _md_table(["data set", "environment", "texture", "rank", "default AUC", "best AUC", "improvement",
                        *OPTIMISED_PARAMETERS, "status"],
                       [(r.dataset, r.environment, r.texture, r.rank, _fmt(r.auc_default, ".3f"),
                         _fmt(r.auc_best, ".3f"),
                         _fmt(r.improvement_percent, "+.1f"),
                         *(_fmt(getattr(r, p), "g") for p in OPTIMISED_PARAMETERS), r.status)
                        for r in best.itertuples()])
    lines += ["", "## Frequency of the optimal values (Figure 7)", ""]
    ranks = sorted({int(r) for r in frequency["rank"]})
    rows = []
    for p in OPTIMISED_PARAMETERS:
        of_p = frequency[frequency["parameter"] == p]
        for value in sorted({float(v) for v in of_p["value"]}):
            counts = of_p[of_p["value"] == value].set_index("rank")["count"]
            rows.append((p, f"{value:g}", *(int(counts.get(r, 0)) for r in ranks), int(counts.sum())))
    lines += _md_table(["parameter", "value", *(f"rank {r}" for r in ranks), "all"], rows)
    lines += ["", "Most frequent optimum (all rank groups; ties: the mode of the most rank groups, then the "
              "smaller value): " + (", ".join(f"{p} = {optimum[p]:g}" for p in OPTIMISED_PARAMETERS if p in optimum)
                                   or "none") + "; paper: "
              + ", ".join(f"{p} = {v:g}" for p, v in PAPER_OPTIMUM.items()) + ".",
              "", "## Validation on test data sets (Figure 8)", ""]
    lines += _md_table(["data set", "environment", "texture", "rank", "default AUC", "optimised AUC", "improvement",
                        "status"],
                       [(r.dataset, r.environment, r.texture, r.rank, _fmt(r.auc_default, ".3f"),
                         _fmt(r.auc_optimised, ".3f"), _fmt(r.improvement_percent, "+.1f"),
                         r.status) for r in validation.itertuples()])
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as handle:
        handle.write("\n".join(lines) + "\n")
    return found
