"""TPR-FDR AUC (DESIGN.md "TPR-FDR AUC"): curves whose areas are computed by hand."""

import numpy as np
import pytest

from octotune.auc import optimisation_thresholds, tpr_fdr_auc, tpr_fdr_auc_many
from octotune.errors import InputError

NAN = float("nan")


def test_thresholds():
    t = optimisation_thresholds(0.1, 0.9)
    assert t.shape == (9,) and t.dtype == np.float64
    assert t[0] == 0.1 and t[-1] == 0.9
    assert np.allclose(np.diff(t), 0.1)
    # The paper's defaults: p_min 0.1192, p_max 0.971, midpoint at i = 4.
    assert optimisation_thresholds(0.1192, 0.971)[4] == pytest.approx((0.1192 + 0.971) / 2, abs=1e-15)
    for bad in ((0.5, 0.5), (0.9, 0.1), (0.0, 0.5), (0.2, 1.0)):
        with pytest.raises(InputError, match="p_min"):
            optimisation_thresholds(*bad)


@pytest.mark.parametrize("fdr, tpr, area", [
    ([0.0], [1.0], 1.0),                             # perfect: (0,0) (0,1) (1,1)
    ([0.25, 0.5, 0.75], [0.25, 0.5, 0.75], 0.5),    # chance: on the diagonal
    ([0.5], [0.5], 0.5),                             # single point on the diagonal
    ([0.2], [0.8], 0.2 * 0.4 + 0.8 * 0.9),           # single point: 0.08 + 0.72
    ([1.0], [0.0], 0.5 * 0.0 + 0.0),                 # (0,0) (1,0) (1,1): no area
    # Ties in FDR are ordered by TPR: (0,0) (0.5,0.2) (0.5,0.6) (1,1) -> 0.05 + 0 + 0.4
    ([0.5, 0.5], [0.6, 0.2], 0.5 * 0.1 + 0.0 + 0.5 * 0.8),
    # Unsorted input: (0,0) (0.1,0.5) (0.4,0.7) (1,1) -> 0.025 + 0.18 + 0.51
    ([0.4, 0.1], [0.7, 0.5], 0.1 * 0.25 + 0.3 * 0.6 + 0.6 * 0.85),
    # NaN points are dropped (either coordinate): leaves (0.2, 0.8)
    ([NAN, 0.2, 0.3], [0.9, 0.8, NAN], 0.2 * 0.4 + 0.8 * 0.9),
])
def test_hand_computed_curves(fdr, tpr, area):
    assert tpr_fdr_auc(fdr, tpr) == pytest.approx(area, abs=1e-15)
    many = tpr_fdr_auc_many(np.array([fdr]), np.array([tpr]))
    assert many.shape == (1,) and many[0] == tpr_fdr_auc(fdr, tpr)


def test_no_point_left_is_nan():
    assert np.isnan(tpr_fdr_auc([NAN, 0.3], [0.5, NAN]))
    assert np.isnan(tpr_fdr_auc([], []))
    assert np.isnan(tpr_fdr_auc_many(np.full((2, 9), NAN), np.zeros((2, 9)))).all()


def test_many_equals_scalar_to_the_bit():
    rng = np.random.default_rng(7)
    fdr, tpr = rng.random((500, 9)), rng.random((500, 9))
    fdr[rng.random(fdr.shape) < 0.2] = NAN
    tpr[rng.random(tpr.shape) < 0.2] = NAN
    fdr[:5] = NAN                                    # whole curves missing
    fdr[5:50] = np.round(fdr[5:50], 1)               # many ties in FDR
    many = tpr_fdr_auc_many(fdr, tpr)
    scalar = np.array([tpr_fdr_auc(f, t) for f, t in zip(fdr, tpr)])
    assert np.array_equal(many, scalar, equal_nan=True)
    assert np.isnan(many[:5]).all() and not np.isnan(many[5:]).any()
    assert np.all((many[5:] >= 0) & (many[5:] <= 1))


def test_bad_input():
    with pytest.raises(InputError, match="same shape"):
        tpr_fdr_auc([0.1, 0.2], [0.3])
    with pytest.raises(InputError, match="fdr"):
        tpr_fdr_auc([1.5], [0.3])
    with pytest.raises(InputError, match="2-D"):
        tpr_fdr_auc_many([0.1], [0.2])
