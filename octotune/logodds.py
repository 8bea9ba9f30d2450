"""OctoMap's log-odds arithmetic, in its own precision.

OctoMap computes ``(float) log(p / (1 - p))`` in double and stores the result as float32; the map's
values are float32 sums.  Using these helpers everywhere keeps thresholds and updates bit-identical to
OctoMap's ``setProbHit``, ``setClampingThresMin`` and ``setOccupancyThres``.
"""

from __future__ import annotations

import numpy as np


def logodds(probability):
    """float32 log-odds of ``probability`` (scalar or array), computed as OctoMap does."""
    p = np.asarray(probability, dtype=np.float64)
    return (np.log(p / (1.0 - p))).astype(np.float32)


def probability(log_odds):
    """Probability of float32 ``log_odds`` (float64 result), as OctoMap's ``probability()``."""
    l = np.asarray(log_odds, dtype=np.float64)
    return 1.0 - 1.0 / (1.0 + np.exp(l))
