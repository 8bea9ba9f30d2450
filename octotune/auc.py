"""The area under the TPR-FDR curve, the optimisation's performance measure (paper section 3.3;
DESIGN.md "TPR-FDR AUC").

A curve is the points (x = FDR, y = TPR) of one map at the thresholds ``p_t,i = p_min + i (p_max -
p_min) / 8``, i = 0..8.  Points with a NaN coordinate are dropped, the rest sorted by FDR then TPR,
(0, 0) is put first and (1, 1) last, and the area is the trapezoid rule over them.  A perfect map
(FDR 0, TPR 1) gives 1, a chance one (TPR = FDR) 0.5; with no point left the AUC is NaN.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: Number of threshold intervals between p_min and p_max.
N_INTERVALS = 8


def optimisation_thresholds(p_min, p_max, points=N_INTERVALS + 1) -> np.ndarray:
    """The occupancy thresholds ``p_min + i (p_max - p_min) / (points - 1)``, i = 0..points-1: float64
    (points,); the paper's 9 by default."""
    p_min, p_max = float(p_min), float(p_max)
    if not 0.0 < p_min < p_max < 1.0:
        raise InputError(f"need 0 < p_min < p_max < 1 for the thresholds, got p_min={p_min!r}, p_max={p_max!r}")
    if int(points) < 2:
        raise InputError(f"need at least 2 thresholds, got {points!r}")
    return p_min + np.arange(int(points)) * (p_max - p_min) / (int(points) - 1)


def _check_rates(fdr, tpr):
    fdr, tpr = np.asarray(fdr, dtype=np.float64), np.asarray(tpr, dtype=np.float64)
    if fdr.shape != tpr.shape:
        raise InputError(f"fdr and tpr must have the same shape, got {fdr.shape} and {tpr.shape}")
    for name, r in (("fdr", fdr), ("tpr", tpr)):
        if np.any(np.isinf(r) | (r < 0) | (r > 1)):
            raise InputError(f"{name} values must lie in [0, 1] or be NaN")
    return fdr, tpr


def _trapezoid(x, y):
    """Trapezoid areas summed left to right along the last axis (one fixed order, so that the scalar
    and the batched functions agree to the bit)."""
    area = np.zeros(x.shape[:-1])
    for i in range(x.shape[-1] - 1):
        area = area + (x[..., i + 1] - x[..., i]) * (y[..., i] + y[..., i + 1]) * 0.5
    return area


def tpr_fdr_auc(fdr, tpr) -> float:
    """AUC of one TPR-FDR curve: ``fdr``, ``tpr`` (K,) float (NaN allowed) -> float (NaN if all dropped)."""
    fdr, tpr = _check_rates(fdr, tpr)
    if fdr.ndim != 1:
        raise InputError(f"fdr and tpr must be 1-D, got shape {fdr.shape}")
    keep = ~(np.isnan(fdr) | np.isnan(tpr))
    if not keep.any():
        return float("nan")
    fdr, tpr = fdr[keep], tpr[keep]
    order = np.lexsort((tpr, fdr))
    x = np.concatenate([[0.0], fdr[order], [1.0]])
    y = np.concatenate([[0.0], tpr[order], [1.0]])
    return float(_trapezoid(x, y))


def tpr_fdr_auc_many(fdr, tpr) -> np.ndarray:
    """AUC of many curves at once: ``fdr``, ``tpr`` (M, K) -> float64 (M,), equal to :func:`tpr_fdr_auc`
    row by row.

    Dropped points become (1, 1): they sort last and add trapezoids of zero width, so the running sum
    is the same number as the scalar function's.
    """
    fdr, tpr = _check_rates(fdr, tpr)
    if fdr.ndim != 2:
        raise InputError(f"fdr and tpr must be 2-D (M curves, K points), got shape {fdr.shape}")
    dropped = np.isnan(fdr) | np.isnan(tpr)
    x, y = np.where(dropped, 1.0, fdr), np.where(dropped, 1.0, tpr)
    order = np.lexsort((y, x), axis=-1)
    x, y = np.take_along_axis(x, order, axis=-1), np.take_along_axis(y, order, axis=-1)
    m = len(x)
    x = np.concatenate([np.zeros((m, 1)), x, np.ones((m, 1))], axis=1)
    y = np.concatenate([np.zeros((m, 1)), y, np.ones((m, 1))], axis=1)
    area = _trapezoid(x, y)
    area[dropped.all(axis=1)] = np.nan
    return area
