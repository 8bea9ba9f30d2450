"""The report: Figures 5-8 (written, non-empty, byte-reproducible) and summary.md's verdicts."""

import warnings

import matplotlib
import numpy as np
import pandas as pd
import pytest

from octotune import analysis, figures, summary

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GRID = (0.5, 0.62, 0.74, 0.86, 0.98)
LOW = (0.02, 0.14, 0.26, 0.38)


def _weights(point_cloud, octomap, n_datasets=4):
    """NCA weights: every point cloud parameter gets ``point_cloud``, every OctoMap one ``octomap``."""
    rows = []
    for i in range(n_datasets):
        for metric in ("TPR", "FDR"):
            for p in ("block_size", "uniqueness_ratio", "speckle_range"):
                rows.append({"dataset": f"d{i}", "metric": metric, "parameter": p, "normalised_weight": point_cloud})
            for p in ("p_max", "p_hit", "p_miss", "p_min", "p_t"):
                rows.append({"dataset": f"d{i}", "metric": metric, "parameter": p, "normalised_weight": octomap})
    return pd.DataFrame(rows).assign(environment="building", texture="plain", weight=lambda t: t["normalised_weight"])


def _best(cases):
    """best_settings-like table from (dataset, environment, texture, rank, default AUC, improvement %)."""
    rows = []
    for dataset, environment, texture, rank, auc_default, improvement in cases:
        rows.append({"dataset": dataset, "environment": environment, "texture": texture, "layout": "T", "rank": rank,
                     "cloud_set": f"{dataset}-{rank}", "p_max": 0.98, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02,
                     "auc_best": auc_default * (1 + improvement / 100), "auc_default": auc_default,
                     "improvement_percent": improvement, "n_settings": 150, "status": "ok"})
    return pd.DataFrame(rows)


def _validation(cases):
    return _best(cases).rename(columns={"auc_best": "auc_optimised"}).drop(columns="n_settings")


TRAIN = [("b-v", "building", "voronoi", 1, 0.80, 5.0), ("b-v", "building", "voronoi", 16, 0.70, 12.0),
         ("p-p", "parking", "plain", 1, 0.60, 8.0), ("p-p", "parking", "plain", 16, 0.50, 14.0),
         ("o-v", "yard", "voronoi", 1, 0.65, 3.0)]
TEST = [("b-p", "building", "plain", 1, 0.90, -2.0), ("b-p", "building", "plain", 16, 0.60, 9.0),
        ("p-v", "parking", "voronoi", 1, 0.70, 4.0)]


def _frequency():
    best = pd.DataFrame([{"rank": r, "p_max": a, "p_hit": b, "p_miss": c, "p_min": d, "status": "ok"}
                         for r, a, b, c, d in [(1, 0.98, 0.62, 0.26, 0.14), (1, 0.98, 0.62, 0.14, 0.14),
                                               (16, 0.98, 0.62, 0.02, 0.02), (16, 0.86, 0.62, 0.02, 0.02)]])
    return analysis.optimum_frequency(best), analysis.most_frequent_optimum(best)


def _draw_all(directory, svg=False):
    frequency, _ = _frequency()
    validation = _validation(TEST)
    validation.loc[2, ["status", "improvement_percent"]] = ["all_auc_nan", np.nan]  # an excluded case is drawn too
    written = figures.figure5(_weights(0.1, 0.8), directory / "fig5.png", svg=svg)
    written += figures.figure6(_best(TRAIN), directory / "fig6.png", svg=svg)
    written += figures.figure7(frequency, directory / "fig7.png", svg=svg)
    written += figures.figure8(validation, directory / "fig8.png", svg=svg)
    return written


def test_figures_are_written_as_png_and_svg_and_byte_identical_across_runs(tmp_path):
    first, second = tmp_path / "one", tmp_path / "two"
    written = _draw_all(first, svg=True)
    assert sorted(p.name for p in written) == sorted(f"fig{n}.{ext}" for n in "5678" for ext in ("png", "svg"))
    assert sorted(p.name for p in first.iterdir()) == sorted(p.name for p in written)  # no temporary left over
    # A user's matplotlib settings must not leak into the figures.
    user_settings = {"lines.linewidth": 4.0, "font.size": 20, "axes.prop_cycle": matplotlib.cycler(color="k")}
    with matplotlib.rc_context(user_settings):
        _draw_all(second, svg=True)
    for path in written:
        data = path.read_bytes()
        assert len(data) > 5000, path.name
        if path.suffix == ".png":
            assert data.startswith(PNG_SIGNATURE)
        else:
            assert b"<svg" in data and b"<dc:date>" not in data
        assert data == (second / path.name).read_bytes(), f"{path.name} differs between runs"


def test_figure_content_depends_on_the_data(tmp_path):
    figures.figure5(_weights(0.1, 0.8), tmp_path / "a.png")
    figures.figure5(_weights(0.8, 0.1), tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() != (tmp_path / "b.png").read_bytes()


def test_figure6_gives_unknown_environments_their_own_panel(tmp_path):
    two = _best([c for c in TRAIN if c[1] != "yard"])
    figures.figure6(two, tmp_path / "two.png")
    figures.figure6(_best(TRAIN), tmp_path / "three.png")
    height = lambda p: int.from_bytes(p.read_bytes()[20:24], "big")  # PNG IHDR height
    assert height(tmp_path / "three.png") > height(tmp_path / "two.png")


# ------------------------------------------------------------------------------------------ summary
def _verdicts(weights, train=TRAIN, test=TEST, optimum=None):
    frequency, found_optimum = _frequency()
    found = summary.findings(analysis.weights_summary(weights), _best(train), frequency,
                             found_optimum if optimum is None else optimum, _validation(test))
    return {f.claim: f.verdict for f in found}, found


def test_summary_weight_verdicts_follow_the_numbers():
    verdicts, _ = _verdicts(_weights(point_cloud=0.1, octomap=0.8))
    assert verdicts["TPR: mapping (OctoMap) parameters weigh more than point cloud parameters"] == "agrees"
    assert verdicts["TPR: OctoMap weights mostly > 0.6, point cloud weights mostly < 0.2"] == "agrees"
    verdicts, _ = _verdicts(_weights(point_cloud=0.9, octomap=0.3))
    assert verdicts["TPR: mapping (OctoMap) parameters weigh more than point cloud parameters"] == "does not agree"
    assert verdicts["FDR: mapping (OctoMap) parameters weigh more than point cloud parameters"] == "does not agree"
    # OctoMap higher, but only 0.55: more than point cloud, yet not "mostly > 0.6" (TPR); is > 0.5 (FDR).
    verdicts, _ = _verdicts(_weights(point_cloud=0.1, octomap=0.55))
    assert verdicts["TPR: mapping (OctoMap) parameters weigh more than point cloud parameters"] == "agrees"
    assert verdicts["TPR: OctoMap weights mostly > 0.6, point cloud weights mostly < 0.2"] == "does not agree"
    assert verdicts["FDR: OctoMap weights mostly > 0.5, point cloud weights mostly < 0.2"] == "agrees"


def test_summary_optimisation_and_validation_verdicts_follow_the_numbers():
    verdicts, _ = _verdicts(_weights(0.1, 0.8))
    assert verdicts["optimisation improves on the defaults in every training case"] == "agrees"
    assert verdicts["highest improvement on training data sets (Figure 6)"] == "agrees"  # 14 in [7.5, 30]
    # building 0.75 vs parking 0.55 (training); Voronoi vs plain: building 0.75 vs 0.75 -> not better.
    assert verdicts["default AUC is better in front of buildings than in the parking lot (training)"] == "agrees"
    assert verdicts["default AUC is better with Voronoi boxes than plain ones, in each environment (all data sets)"] \
        == "does not agree"
    assert verdicts["higher improvement when the point cloud quality degrades (training)"] == "agrees"
    assert verdicts["training: the improvement grows as the default AUC falls"] == "agrees"
    assert verdicts["highest improvement on test data sets (Figure 8)"] == "agrees"  # 9 in [4.5, 18]
    assert verdicts["validation: the improvement is negative where the default AUC is already high"] == "agrees"
    # p_max 0.98 and p_hit 0.62 as the paper; p_miss 0.02 (0.02 x2, 0.14 x1, 0.26 x1) and p_min 0.02.
    assert verdicts["most frequent optimal p_max"] == "agrees"
    assert verdicts["most frequent optimal p_miss"] == "does not agree"
    assert verdicts["most frequent optimal p_min"] == "agrees"
    assert verdicts["optimal p_max does not change with the cloud set rank (dominated by 0.98)"] == "agrees"
    assert verdicts["optimal p_miss gets smaller as the point clouds get worse"] == "agrees"

    worse = [c[:5] + (-1.0 if i == 0 else 40.0,) for i, c in enumerate(TRAIN)]
    no_negative = [c[:5] + (abs(c[5]),) for c in TEST]
    verdicts, _ = _verdicts(_weights(0.1, 0.8), train=worse, test=no_negative)
    assert verdicts["optimisation improves on the defaults in every training case"] == "does not agree"
    assert verdicts["highest improvement on training data sets (Figure 6)"] == "does not agree"  # 40 > 30
    assert verdicts["validation: the improvement is negative where the default AUC is already high"] == "does not agree"


def test_summary_marks_untestable_findings():
    verdicts, _ = _verdicts(_weights(0.1, 0.8), train=[c for c in TRAIN if c[1] == "building"], test=TEST[:1])
    assert verdicts["default AUC is better in front of buildings than in the parking lot (training)"] == "not tested"
    assert verdicts["validation: the improvement grows as the default AUC falls"] == "not tested"


def test_write_summary_states_verdicts_and_run_size_deterministically(tmp_path):
    frequency, optimum = _frequency()
    best = _best(TRAIN)
    best.loc[4, ["status", "improvement_percent"]] = ["all_auc_nan", np.nan]
    arguments = (analysis.weights_summary(_weights(point_cloud=0.9, octomap=0.3)), best, frequency, optimum,
                 _validation(TEST), {"datasets": ["b-v", "p-p", "o-v", "b-p", "p-v"], "n_cloud_sets": 16,
                                     "ranks": [1, 16], "n_settings_optimisation": 150, "seed": 0,
                                     "verification": [{"graph": "g1", "n_settings": 3, "identical": True,
                                                       "replay_seconds": 0.123},
                                                      {"graph": "g2", "n_settings": 4, "identical": False,
                                                       "replay_seconds": 0.456}]})
    found = summary.write_summary(tmp_path / "summary.md", *arguments)
    text = (tmp_path / "summary.md").read_text(encoding="utf-8")
    line = next(l for l in text.splitlines() if "TPR: mapping (OctoMap) parameters weigh more" in l)
    assert "does not agree" in line and "median 0.30 vs 0.90" in line
    assert "- cloud sets per data set: 16" in text and "- data sets: b-v, p-p, o-v, b-p, p-v (5)" in text
    assert "- OctoMap settings (optimisation): 150" in text
    # Records are counted and totalled; wall-clock timings are left out (they differ between runs).
    assert "- replay vs graph2tree verification: 2 records; identical: 1 of 2; n_settings: 7 in total\n" in text
    assert "0.123" not in text
    assert "training: 3 data sets, 5 (data set, rank) cases, 1 excluded" in text and "o-v/rank 1 all_auc_nan" in text
    n_agree = sum(f.verdict == "agrees" for f in found)
    assert f"**{n_agree} of {len(found)} findings agree with the paper" in text
    assert text.count("**This reproduction does not agree**") == sum(f.verdict == "does not agree" for f in found)
    summary.write_summary(tmp_path / "again.md", *arguments)
    assert (tmp_path / "again.md").read_bytes() == (tmp_path / "summary.md").read_bytes()


def test_end_to_end_from_auc_tables_to_summary(tmp_path):
    """best_settings -> frequency -> summary on an optimisation table built by hand."""
    rows = []
    for dataset, environment in (("b1", "building"), ("p1", "parking")):
        for rank in (1, 16):
            common = {"dataset": dataset, "environment": environment, "texture": "voronoi", "layout": "L", "rank": rank,
                      "cloud_set": f"{dataset}-{rank}"}
            rows.append({**common, "p_max": 0.971, "p_hit": 0.7, "p_miss": 0.4, "p_min": 0.1192, "auc": 0.5,
                         "is_default": True})
            for p_max in GRID:
                for p_miss in LOW:
                    # The AUC peaks at p_max 0.98, p_miss 0.14: the optimum is known in advance.
                    auc = 0.55 - 0.1 * abs(p_max - 0.98) - 0.1 * abs(p_miss - 0.14)
                    rows.append({**common, "p_max": p_max, "p_hit": 0.62, "p_miss": p_miss, "p_min": 0.02, "auc": auc,
                                 "is_default": False})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no group is excluded here
        best = analysis.best_settings(pd.DataFrame(rows))
    assert best["improvement_percent"].tolist() == pytest.approx([10.0] * 4)
    optimum = analysis.most_frequent_optimum(best)
    assert optimum == {"p_max": 0.98, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02}
    found = summary.write_summary(tmp_path / "s.md", analysis.weights_summary(_weights(0.1, 0.8)), best,
                                  analysis.optimum_frequency(best), optimum, _validation(TEST), {})
    verdicts = {f.claim: f.verdict for f in found}
    assert all(verdicts[f"most frequent optimal {p}"] == "agrees" for p in ("p_max", "p_hit", "p_miss", "p_min"))
    assert verdicts["highest improvement on training data sets (Figure 6)"] == "agrees"


def test_summary_rank_stability_needs_the_optimum_to_lead_every_rank_group():
    best = pd.DataFrame([{"rank": r, "p_max": a, "p_hit": 0.62, "p_miss": 0.14, "p_min": 0.02, "status": "ok"}
                         for r, a in [(1, 0.98), (1, 0.98), (16, 0.86), (16, 0.86), (16, 0.98), (400, 0.98)]])
    frequency, optimum = analysis.optimum_frequency(best), analysis.most_frequent_optimum(best)
    assert optimum["p_max"] == 0.98  # 4 of 6 overall, but rank 16 is led by 0.86
    found = summary.findings(analysis.weights_summary(_weights(0.1, 0.8)), _best(TRAIN), frequency, optimum,
                             _validation(TEST))
    verdicts = {f.claim: f for f in found}
    p_max = verdicts["optimal p_max does not change with the cloud set rank (dominated by 0.98)"]
    assert p_max.verdict == "does not agree" and "not in rank 16" in p_max.reproduction
    assert verdicts["optimal p_hit does not change with the cloud set rank (dominated by 0.62)"].verdict == "agrees"
