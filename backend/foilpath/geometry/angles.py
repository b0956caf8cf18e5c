"""Angles: the one wrap of the code base (docs/conventions.md: angles in rad, (−π, π])."""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap angle(s) in rad to (−π, π] (scalar or array).

    The modulo of a tiny negative number rounds to 2π, which would give −π: it is folded
    back onto +π, so the range is exactly (−π, π] (a Hypothesis-found regression).
    """
    if type(a) is float or np.ndim(a) == 0:
        r = math.pi - (math.pi - float(a)) % _TWO_PI
        return r + _TWO_PI if r <= -math.pi else r
    r = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), _TWO_PI)
    return np.where(r <= -np.pi, r + _TWO_PI, r)


def unwrap_near(angle: float, reference: float) -> float:
    """``angle`` (rad) shifted by a multiple of 2π to lie within π of ``reference``
    (in (reference − π, reference + π])."""
    return reference + wrap_angle(angle - reference)
