"""Angles: the wraps of the code base, one per range (docs/conventions.md: angles in rad).

* :func:`wrap_angle` -- to (−π, π], the conventions' range of headings and courses
  (scalar or array); :func:`wrap_angle_kernel` is the same scalar function compiled, for
  numba kernels.
* :func:`wrap_from_minus_pi` -- to [−π, π) (scalar; the MPC's error of the measured yaw).
* :func:`unwrap_near` -- an angle moved onto the branch of a reference.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_TWO_PI = 2.0 * math.pi


def _wrap_angle_scalar(a: float) -> float:
    """:func:`wrap_angle` of one float (also the compiled :func:`wrap_angle_kernel`)."""
    r = math.pi - (math.pi - a) % _TWO_PI
    return r + _TWO_PI if r <= -math.pi else r


wrap_angle_kernel = nb.njit(cache=True, inline="always")(_wrap_angle_scalar)
""":func:`wrap_angle` of one float, compiled for numba kernels (the same function, so
the same values: numpy's float ``mod`` and Python's ``%`` are the same fmod-based
operation)."""


def wrap_angle(a):
    """Wrap angle(s) in rad to (−π, π] (scalar or array).

    The modulo of a tiny negative number rounds to 2π, which would give −π: it is folded
    back onto +π, so the range is exactly (−π, π] (a Hypothesis-found regression).
    """
    if type(a) is float or np.ndim(a) == 0:
        return _wrap_angle_scalar(float(a))
    r = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), _TWO_PI)
    return np.where(r <= -np.pi, r + _TWO_PI, r)


def wrap_from_minus_pi(a: float) -> float:
    """Wrap an angle in rad to [−π, π) (scalar).

    An angle already in the range is returned as it is; others as
    a − 2π floor((a + π) / 2π), folded once more where that rounds onto the far end.
    """
    if -math.pi <= a < math.pi:
        return a
    r = a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)
    if r >= math.pi:
        return r - _TWO_PI
    return r + _TWO_PI if r < -math.pi else r


def unwrap_near(angle: float, reference: float) -> float:
    """``angle`` (rad) shifted by a multiple of 2π to lie within π of ``reference``
    (in [reference − π, reference + π), up to rounding)."""
    return reference + (angle - reference + math.pi) % (2.0 * math.pi) - math.pi
