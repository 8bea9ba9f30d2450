"""Parameter spaces of eqs (6)-(13): integer step counts, eq. (10), the pairing of eq. (13), file ids."""

import numpy as np
import pytest

from octotune import params as P
from octotune.errors import InputError

TABLE2 = {"p_max": {"min": 0.5, "max": 0.98, "step": 0.12}, "p_hit": {"min": 0.5, "max": 0.98, "step": 0.12},
          "p_miss": {"min": 0.02, "max": 0.38, "step": 0.12}, "p_min": {"min": 0.02, "max": 0.38, "step": 0.12},
          "p_t_step": 0.12, "p_t_points": 9}


def test_axis_values_from_integer_step_counts():
    assert P.axis_values({"min": 0.5, "max": 0.98, "step": 0.12}) == [0.5, 0.62, 0.74, 0.86, 0.98]
    assert P.axis_values({"min": 0.02, "max": 0.38, "step": 0.12}) == [0.02, 0.14, 0.26, 0.38]
    assert P.axis_values({"min": 3, "max": 15, "step": 4}) == [3, 7, 11, 15]
    assert P.axis_values({"min": 80, "max": 80}) == [80]
    assert P.axis_values([True]) == [True]
    # a max that is not on the grid is not reached
    assert P.axis_values({"min": 0.1, "max": 0.35, "step": 0.1}) == [0.1, 0.2, 0.3]
    with pytest.raises(InputError, match="step"):
        P.axis_values({"min": 1, "max": 3, "step": 0}, "k")
    with pytest.raises(InputError, match="below min"):
        P.axis_values({"min": 3, "max": 1, "step": 1}, "k")


def test_table2_counts_and_eq10():
    settings = P.octomap_settings(TABLE2)
    assert len(settings) == 150
    p_max, p_hit, p_miss, p_min = settings.T
    assert np.all((p_max >= p_hit) & (p_hit >= 0.5) & (0.5 > p_miss) & (p_miss >= p_min))
    reduction = P.reduction_settings(TABLE2)
    assert len(reduction) == 1000
    assert np.all((reduction[:, 4] >= reduction[:, 3] - 1e-12) & (reduction[:, 4] <= reduction[:, 0] + 1e-12))
    assert (reduction[:, 4] == 0.98).sum() > 0                   # p_t reaches p_max exactly
    assert len(P.optimisation_settings(TABLE2)) == 1350


def test_reduction_pairs_partition_all_pairs():
    groups = [P.reduction_pairs(6, 5, 3, d, seed=1) for d in range(3)]
    assert all(len(g) == 10 for g in groups)
    flat = np.concatenate([g[:, 0] * 5 + g[:, 1] for g in groups])
    assert len(np.unique(flat)) == 30                            # disjoint and complete
    assert np.array_equal(groups[0], P.reduction_pairs(6, 5, 3, 0, seed=1))
    assert not np.array_equal(groups[0], P.reduction_pairs(6, 5, 3, 0, seed=2))
    with pytest.raises(InputError):
        P.reduction_pairs(6, 5, 3, 3, seed=1)


def test_cloud_set_ids_round_trip():
    grid = P.point_cloud_grid({"min_disparity": {"min": 0, "max": 0}, "num_disparities": {"min": 80, "max": 80},
                               "block_size": {"min": 3, "max": 7, "step": 4}, "disp12_max_diff": [0, 1],
                               "pre_filter_cap": [10], "uniqueness_ratio": [5], "speckle_window_size": [200],
                               "speckle_range": [1, 2], "mode": [True, False]})
    sets = P.cloud_sets(grid)
    assert len(sets) == 16
    ids = [P.cloud_set_id(c) for c in sets]
    assert len(set(ids)) == 16
    assert all(P.parse_cloud_set_id(i) == c for i, c in zip(ids, sets))
    assert ids[0] == "md0_nd80_bs3_dm0_c10_ru5_hh_dw200_dv1"
    with pytest.raises(InputError):
        P.parse_matcher_id("bs7_dm1")
