"""The viewer's one place for display units (docs/conventions.md: feet and knots exist
only at the edges, converted in one place).

Everything the viewer computes is in metres and m/s; these turn a figure into the feet
or knots an operator also reads.
"""

from __future__ import annotations

import numpy as np

M_PER_FT = 0.3048
"""Metres per international foot (exact)."""
MPS_PER_KT = 1852.0 / 3600.0
"""Metres per second per knot (exact)."""


def ft_from_m(m):
    """Feet from metres."""
    return np.asarray(m, dtype=float) / M_PER_FT if np.ndim(m) else float(m) / M_PER_FT


def kt_from_mps(v):
    """Knots from m/s."""
    return np.asarray(v, dtype=float) / MPS_PER_KT if np.ndim(v) else float(v) / MPS_PER_KT


def m_ft(m: float, digits: int = 1) -> str:
    """``"12.3 m (40 ft)"``: a length in metres with its feet."""
    return f"{m:.{digits}f} m ({ft_from_m(m):.0f} ft)"
