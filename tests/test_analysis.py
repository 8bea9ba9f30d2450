"""octotune.analysis on small hand-made tables whose answers can be worked out by hand."""

import numpy as np
import pandas as pd
import pytest

from octotune import analysis
from octotune.errors import InputError

DEFAULT = {"p_max": 0.971, "p_hit": 0.7, "p_miss": 0.4, "p_min": 0.1192}


# ------------------------------------------------------------------------------------------ ranking
def _naive():
    return pd.DataFrame({"dataset": ["d"] * 5, "cloud_set": ["e", "b", "c", "a", "d"],
                         "FDR": [0.3, np.nan, 0.1, 0.3, np.nan], "TP": np.arange(5, dtype=np.int64)})


def test_rank_cloud_sets_orders_by_fdr_with_nan_last_and_ties_by_id():
    ranked = analysis.rank_cloud_sets(_naive())
    # c has the lowest FDR; a and e tie at 0.3 (a first by id); b and d have NaN FDR (b first by id).
    assert ranked["cloud_set"].tolist() == ["c", "a", "e", "b", "d"]
    assert ranked["rank"].tolist() == [1, 2, 3, 4, 5]
    assert ranked["rank"].dtype == np.int64
    assert ranked.set_index("cloud_set").loc["a", "TP"] == 3  # other columns travel with their row


def test_rank_cloud_sets_ranks_each_dataset_separately_and_ignores_row_order():
    two = pd.concat([_naive(), _naive().assign(dataset="c", FDR=[0.5, 0.4, 0.3, 0.2, 0.1])])
    ranked = analysis.rank_cloud_sets(two.sample(frac=1.0, random_state=3))
    assert ranked[ranked["dataset"] == "c"]["cloud_set"].tolist() == ["d", "a", "c", "b", "e"]
    assert ranked[ranked["dataset"] == "d"]["cloud_set"].tolist() == ["c", "a", "e", "b", "d"]
    pd.testing.assert_frame_equal(ranked, analysis.rank_cloud_sets(two))


@pytest.mark.parametrize("change, message", [
    (lambda t: t.drop(columns="FDR"), "missing column"),
    (lambda t: t.assign(FDR=[0.1, 1.5, 0.2, 0.3, 0.4]), "'FDR' row 1"),
    (lambda t: t.assign(FDR=["x", 0.1, 0.2, 0.3, 0.4]), "'FDR'"),
    (lambda t: t.assign(cloud_set=["a", "a", "b", "c", "d"]), "more than one row"),
])
def test_rank_cloud_sets_rejects_bad_tables_naming_table_and_column(change, message):
    with pytest.raises(InputError, match=message) as info:
        analysis.rank_cloud_sets(change(_naive()), source="naive/d.csv")
    assert "naive/d.csv" in str(info.value)


def test_selected_ranks_full_grid_and_scaled_grids():
    assert analysis.selected_ranks(1600) == [1, 400, 800, 1200, 1600]
    assert analysis.selected_ranks(16) == [1, 4, 8, 12, 16]
    # 5 cloud sets: 1 -> 0.003 -> at least 1; 400 -> 1.25 -> 1 (merged); 800 -> 2.5 -> 3 (half up,
    # not to even); 1200 -> 3.75 -> 4; 1600 -> 5.
    assert analysis.selected_ranks(5) == [1, 3, 4, 5]
    assert analysis.selected_ranks(1) == [1]
    assert analysis.selected_ranks(8, ranks=(2, 3), n_reference=4) == [4, 6]


@pytest.mark.parametrize("kwargs", [{"n_cloud_sets": 0}, {"n_cloud_sets": 2.5}, {"n_cloud_sets": 16, "ranks": ()},
                                    {"n_cloud_sets": 16, "ranks": (1, 1601)}])
def test_selected_ranks_rejects_bad_arguments(kwargs):
    with pytest.raises(ValueError):
        analysis.selected_ranks(**kwargs)


def test_select_cloud_sets_takes_the_requested_ranks_of_every_dataset():
    ranked = analysis.rank_cloud_sets(pd.concat([_naive(), _naive().assign(dataset="c", FDR=0.2)]))
    chosen = analysis.select_cloud_sets(ranked, [5, 1])
    assert list(zip(chosen["dataset"], chosen["rank"], chosen["cloud_set"])) == [
        ("c", 1, "a"), ("c", 5, "e"), ("d", 1, "c"), ("d", 5, "d")]
    with pytest.raises(InputError, match=r"dataset 'c'.*\[6\] missing"):
        analysis.select_cloud_sets(ranked, [1, 6])


# -------------------------------------------------------------------------------------------- split
NAMES = [f"set-{i:02d}" for i in range(20)]


def test_split_datasets_sizes_disjoint_and_documented_permutation():
    train, test = analysis.split_datasets(NAMES)
    assert (len(train), len(test)) == (14, 6)
    assert set(train).isdisjoint(test) and set(train) | set(test) == set(NAMES)
    assert train == sorted(train) and test == sorted(test)
    # The documented procedure: sorted names, default_rng(seed).permutation, first round(0.7 n) train.
    permutation = np.random.default_rng(0).permutation(20)
    assert train == sorted(sorted(NAMES)[i] for i in permutation[:14])


def test_split_datasets_is_deterministic_order_independent_and_seeded():
    shuffled = list(reversed(NAMES))
    assert analysis.split_datasets(NAMES, seed=5) == analysis.split_datasets(shuffled, seed=5)
    assert analysis.split_datasets(NAMES, seed=5) == analysis.split_datasets(NAMES, seed=5)
    assert analysis.split_datasets(NAMES, seed=5) != analysis.split_datasets(NAMES, seed=6)


def test_split_datasets_keeps_both_groups_non_empty():
    assert [len(g) for g in analysis.split_datasets(["a", "b"])] == [1, 1]
    assert [len(g) for g in analysis.split_datasets(["a", "b", "c"], train_fraction=0.99)] == [2, 1]
    assert [len(g) for g in analysis.split_datasets(list("abcdefghij"), train_fraction=0.05)] == [1, 9]
    assert [len(g) for g in analysis.split_datasets(list("abcdefghij"), train_fraction=0.35)] == [4, 6]  # 3.5 up


@pytest.mark.parametrize("names, kwargs, message", [
    (["only"], {}, "at least 2"), ([], {}, "at least 2"), (["a", "a", "b"], {}, "duplicate"),
    (["a", "b"], {"train_fraction": 1.0}, "train_fraction"), (["a", "b"], {"seed": 0.5}, "seed")])
def test_split_datasets_rejects_bad_arguments(names, kwargs, message):
    with pytest.raises(ValueError, match=message):
        analysis.split_datasets(names, **kwargs)


# ----------------------------------------------------------------------------------- optimisation
def _opt_rows(dataset, rank, default_auc, settings, environment="building", texture="voronoi"):
    common = {"dataset": dataset, "environment": environment, "texture": texture, "layout": "T", "rank": rank,
              "cloud_set": f"cs-{dataset}-{rank}"}
    rows = [{**common, **DEFAULT, "auc": default_auc, "is_default": True}]
    for (p_max, p_hit, p_miss, p_min), auc in settings:
        rows.append({**common, "p_max": p_max, "p_hit": p_hit, "p_miss": p_miss, "p_min": p_min, "auc": auc,
                     "is_default": False})
    return rows


def _opt_table():
    return pd.DataFrame(
        _opt_rows("A", 1, 0.80, [((0.98, 0.62, 0.14, 0.02), 0.88), ((0.86, 0.62, 0.14, 0.02), 0.88),
                                 ((0.74, 0.62, 0.14, 0.02), np.nan), ((0.98, 0.5, 0.02, 0.02), 0.5)])
        + _opt_rows("A", 400, 0.90, [((0.98, 0.62, 0.26, 0.14), 0.81), ((0.98, 0.62, 0.38, 0.02), 0.45)])
        + _opt_rows("B", 1, np.nan, [((0.98, 0.62, 0.14, 0.02), np.nan), ((0.86, 0.62, 0.14, 0.02), np.nan)],
                    environment="parking")
        + _opt_rows("B", 400, np.nan, [((0.98, 0.62, 0.14, 0.02), 0.70)], environment="parking"))


def test_best_settings_picks_highest_auc_breaks_ties_and_reports_improvement():
    with pytest.warns(RuntimeWarning) as record:
        best = analysis.best_settings(_opt_table())
    messages = " | ".join(str(w.message) for w in record)
    assert len(record) == 2
    assert "NaN for every setting: B/rank 1" in messages and "default setting's AUC is NaN: B/rank 400" in messages
    best = best.set_index(["dataset", "rank"])
    a1 = best.loc[("A", 1)]
    # 0.88 twice: the smaller (p_max, ...) tuple wins; the NaN setting never does.
    assert (a1["p_max"], a1["p_hit"], a1["p_miss"], a1["p_min"]) == (0.86, 0.62, 0.14, 0.02)
    assert a1["auc_best"] == 0.88 and a1["auc_default"] == 0.80 and a1["status"] == "ok"
    assert a1["improvement_percent"] == pytest.approx(10.0)
    assert a1["n_settings"] == 4
    a400 = best.loc[("A", 400)]
    assert a400["improvement_percent"] == pytest.approx(-10.0)  # (0.81 - 0.90) / 0.90
    assert a400["p_miss"] == 0.26
    b1 = best.loc[("B", 1)]
    assert b1["status"] == "all_auc_nan" and np.isnan(b1["improvement_percent"]) and np.isnan(b1["p_max"])
    b400 = best.loc[("B", 400)]
    assert b400["status"] == "default_auc_nan" and np.isnan(b400["improvement_percent"])
    assert b400["environment"] == "parking" and b400["cloud_set"] == "cs-B-400"


def test_best_settings_is_independent_of_row_order():
    with pytest.warns(RuntimeWarning):
        first = analysis.best_settings(_opt_table())
    with pytest.warns(RuntimeWarning):
        second = analysis.best_settings(_opt_table().iloc[::-1].reset_index(drop=True))
    pd.testing.assert_frame_equal(first, second)


def _no_nan(table):
    return table[table["dataset"] == "A"].reset_index(drop=True)


@pytest.mark.parametrize("change, message", [
    (lambda t: t.assign(is_default=False), "has 0 rows with is_default True"),
    (lambda t: t.assign(is_default=True), "has 5 rows with is_default True"),
    (lambda t: t.assign(cloud_set=[f"x{i}" for i in range(len(t))]), "more than one value in column 'cloud_set'"),
    (lambda t: pd.concat([t, t.iloc[[1]]]), "more than one non-default row"),
    (lambda t: t.assign(auc=t["auc"].fillna(2.0)), "column 'auc'"),
    (lambda t: t.assign(rank=1.5), "column 'rank'"),
    (lambda t: t.drop(columns="p_min"), "missing column.*p_min"),
])
def test_best_settings_rejects_bad_tables(change, message):
    with pytest.raises(InputError, match=message):
        analysis.best_settings(change(_no_nan(_opt_table())))


# --------------------------------------------------------------------------------------- frequency
def _best(rows):
    """A best-settings table from (rank, p_max, p_hit, p_miss, p_min, status) tuples."""
    return pd.DataFrame([{"dataset": f"d{i}", "rank": r, "p_max": a, "p_hit": b, "p_miss": c, "p_min": d,
                          "status": s} for i, (r, a, b, c, d, s) in enumerate(rows)])


def test_optimum_frequency_counts_per_rank_with_zero_filled_grid_and_skips_excluded():
    best = _best([(1, 0.98, 0.62, 0.14, 0.02, "ok"), (1, 0.98, 0.74, 0.14, 0.02, "ok"),
                  (2, 0.86, 0.62, 0.02, 0.02, "ok"), (2, 0.5, 0.5, 0.38, 0.38, "all_auc_nan")])
    frequency = analysis.optimum_frequency(best)
    p_max = frequency[frequency["parameter"] == "p_max"]
    assert list(zip(p_max["rank"], p_max["value"], p_max["count"])) == [
        (1, 0.86, 0), (1, 0.98, 2), (2, 0.86, 1), (2, 0.98, 0)]  # 0.5 only in an excluded row
    assert p_max["share"].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert frequency["parameter"].unique().tolist() == ["p_max", "p_hit", "p_miss", "p_min"]
    assert frequency.groupby("parameter")["count"].sum().tolist() == [3, 3, 3, 3]
    assert frequency["count"].dtype == np.int64


def test_most_frequent_optimum_ties_go_to_mode_of_most_groups_then_smaller_value():
    best = _best([
        # p_max: totals 0.98 x4, 0.86 x4; 0.98 is the mode of ranks 1 and 2, 0.86 only of rank 3 -> 0.98,
        #   although it is the larger value.
        # p_hit: 0.62 x5 beats 0.74 x3 outright.
        # p_miss: 0.14 and 0.26 x4 each; 0.14 is the mode of ranks 1 and 2, 0.26 of ranks 2 (a three-way
        #   tie) and 3 -> the smaller, 0.14.
        # p_min: 0.02 x4 beats 0.14 x3 and 0.26 x2.
        (1, 0.98, 0.62, 0.14, 0.02, "ok"), (1, 0.98, 0.62, 0.14, 0.02, "ok"), (1, 0.86, 0.74, 0.26, 0.02, "ok"),
        (1, 0.5, 0.5, 0.14, 0.02, "ok"),
        (2, 0.98, 0.62, 0.14, 0.14, "ok"), (2, 0.98, 0.62, 0.26, 0.14, "ok"), (2, 0.86, 0.74, 0.38, 0.14, "ok"),
        (3, 0.86, 0.62, 0.26, 0.26, "ok"), (3, 0.86, 0.74, 0.26, 0.26, "ok"),
        # Excluded rows are not counted; counted, this one would make p_max 0.86 and p_miss 0.26.
        (3, 0.86, 0.5, 0.26, 0.26, "default_auc_nan"),
    ])
    assert analysis.most_frequent_optimum(best) == {"p_max": 0.98, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02}


def test_most_frequent_optimum_needs_a_valid_group():
    with pytest.raises(ValueError, match="no .dataset, rank. group"):
        analysis.most_frequent_optimum(_best([(1, 0.98, 0.62, 0.14, 0.02, "all_auc_nan")]))


# -------------------------------------------------------------------------------------- validation
def _validation_table():
    rows = []
    optimised = {"p_max": 0.98, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02}
    for dataset, rank, default_auc, optimised_auc in [("T1", 1, 0.8, 0.72), ("T1", 4, 0.5, 0.55),
                                                      ("T2", 1, np.nan, np.nan)]:
        for setting, auc, params in (("default", default_auc, DEFAULT), ("optimised", optimised_auc, optimised)):
            rows.append({"dataset": dataset, "environment": "parking", "texture": "plain", "layout": "I", "rank": rank,
                         "cloud_set": f"{dataset}-{rank}", **params, "auc": auc, "setting": setting})
    return pd.DataFrame(rows)


def test_validation_improvement_per_dataset_and_rank():
    with pytest.warns(RuntimeWarning, match="T2/rank 1"):
        result = analysis.validation_improvement(_validation_table())
    assert list(zip(result["dataset"], result["rank"])) == [("T1", 1), ("T1", 4), ("T2", 1)]
    np.testing.assert_allclose(result["improvement_percent"].to_numpy()[:2], [-10.0, 10.0])
    assert result["auc_default"].tolist()[:2] == [0.8, 0.5] and result["auc_optimised"].tolist()[:2] == [0.72, 0.55]
    assert result["status"].tolist() == ["ok", "ok", "all_auc_nan"]
    assert result["p_miss"].tolist() == [0.14] * 3  # the optimised setting, not the default


@pytest.mark.parametrize("change, message", [
    (lambda t: t.drop(index=1), "needs one 'default' and one 'optimised'"),
    (lambda t: t.assign(setting=t["setting"].replace("optimised", "best")), "expected 'default' or 'optimised'"),
    (lambda t: pd.concat([t, t.iloc[[0]]]), "more than one row per setting"),
])
def test_validation_improvement_rejects_bad_tables(change, message):
    with pytest.raises(InputError, match=message):
        analysis.validation_improvement(change(_validation_table()), source="validation.csv")


# ----------------------------------------------------------------------------------------- weights
def _weights(values):
    """NCA weights table from {parameter: [normalised weight per data set]} for both metrics."""
    return pd.DataFrame([{"dataset": f"d{i}", "environment": "building", "texture": "plain", "metric": m,
                          "parameter": p, "weight": 2.0 * w, "normalised_weight": w}
                         for m in ("TPR", "FDR") for p, ws in values.items() for i, w in enumerate(ws)])


def test_weights_summary_quartiles_groups_and_shares():
    summary = analysis.weights_summary(_weights({"p_hit": [1.0, 0.7, 0.9, 0.8], "block_size": [0.0, 0.1, 0.2, 0.3],
                                                 "speckle_range": [0.3, 0.3, 0.3, 0.3]}))
    tpr = summary[summary["metric"] == "TPR"].set_index(["level", "parameter"])
    assert tpr.index.tolist() == [("parameter", "block_size"), ("parameter", "speckle_range"),
                                  ("parameter", "p_hit"), ("group", "(all)"), ("group", "(all)")]
    block = tpr.loc[("parameter", "block_size")]
    assert (block["median"], block["q1"], block["q3"]) == pytest.approx((0.15, 0.075, 0.225))
    assert block["share_lt_0.2"] == 0.5 and block["share_gt_0.2"] == 0.25  # 0.2 itself is neither
    groups = summary[(summary["metric"] == "FDR") & (summary["level"] == "group")].set_index("group")
    assert groups.loc["point_cloud", "mean"] == pytest.approx(1.8 / 8) and groups.loc["point_cloud", "n"] == 8
    assert groups.loc["octomap", "mean"] == pytest.approx(0.85) and groups.loc["octomap", "share_gt_0.6"] == 1.0


def test_weights_summary_drops_nan_with_warning_and_rejects_bad_rows():
    table = _weights({"p_hit": [1.0, np.nan], "block_size": [0.5, 0.25]})
    with pytest.warns(RuntimeWarning, match="d1/TPR/p_hit"):
        summary = analysis.weights_summary(table)
    assert summary.set_index(["metric", "parameter"]).loc[("TPR", "p_hit"), "n"] == 1
    with pytest.raises(InputError, match="unknown parameter 'P1'"):
        analysis.weights_summary(table.assign(parameter="P1"))
    with pytest.raises(InputError, match="'metric'"):
        analysis.weights_summary(table.assign(metric="FPR"))
    with pytest.raises(InputError, match="'normalised_weight'"):
        analysis.weights_summary(table.assign(normalised_weight=1.5))
    with pytest.raises(InputError, match="more than one weight"):
        analysis.weights_summary(pd.concat([table, table.iloc[[0]]]))
