"""The percentile of the campaign figures (CEP, miss and planner-time statistics).

The percentile is defined by linear interpolation between order statistics (Hyndman & Fan
type 7, numpy's default "linear"): with r sorted ascending, r_(0) ≤ … ≤ r_(n−1),

    h = (n − 1) p / 100,   P_p = r_(⌊h⌋) + (h − ⌊h⌋) (r_(⌊h⌋+1) − r_(⌊h⌋))

so P0 is the smallest value, P100 the largest, and for n = 1 every percentile is r_(0).
Below both the run records (:mod:`.montecarlo`) and the summary (:mod:`.summary`).
"""

from __future__ import annotations

import math

import numpy as np


def percentile(values, p: float) -> float:
    """Percentile ``p`` (0-100) of ``values`` by linear interpolation (module docstring).

    Returns NaN for no values.
    """
    x = np.sort(np.asarray(values, dtype=float).ravel())
    if x.size == 0:
        return math.nan
    if not 0.0 <= p <= 100.0:
        raise ValueError(f"percentile must be in [0, 100], got {p}")
    h = (x.size - 1) * p / 100.0
    lo = int(math.floor(h))
    hi = min(lo + 1, x.size - 1)
    return float(x[lo] + (h - lo) * (x[hi] - x[lo]))
