"""Brake laws of the closed loop: the plant's brake polar, the glide-slope brake of the
final approach, the energy brake before the FAP, and the mixing of the MPC's turn
command with the symmetric brake (``GlideSettings``, docs/guidance-profiles.md).

Pure functions of their arguments; the plant's trim results are cached per vehicle
(``SixDofParams`` is frozen: keyed by value).
"""

from __future__ import annotations

import functools

import numpy as np

from ..vehicle.reference import SixDofParams, params_array, trim

__all__ = ["brake_commands", "brake_polar", "energy_brake", "glide_brake", "vehicle_trim"]


@functools.lru_cache(maxsize=32)
def _trim_of(p: SixDofParams):
    """Trim glide and the kernel parameter array of ``p``, once per distinct vehicle
    (``SixDofParams`` is frozen: keyed by value, not by ``id()``); shared read-only."""
    return trim(p), params_array(p)


def vehicle_trim(p: SixDofParams):
    """The shared trim result of ``p`` and this run's own copy of its parameter array
    (``vehicle.reference.trim``, ``params_array``)."""
    tr, arr = _trim_of(p)
    return tr, arr.copy()


@functools.lru_cache(maxsize=32)
def brake_polar(p: SixDofParams, n: int = 21) -> tuple:
    """Steady straight glide of the plant against symmetric brake: (δ_s, V_h m/s, V_z m/s)
    at ``n`` deflections from 0 to 1 (``vehicle.reference.trim``), once per vehicle."""
    ds = np.linspace(0.0, 1.0, n)
    tr = [trim(p, float(d)) for d in ds]
    vh = np.array([t.horizontal_speed_mps for t in tr])
    vz = np.array([t.sink_rate_mps for t in tr])
    for a in (ds, vh, vz):
        a.setflags(write=False)
    return ds, vh, vz


def glide_brake(dist_m: float, height_m: float, wind_along_mps: float, wind_cross_mps: float,
                polar: tuple, max_brake: float) -> float:
    """Symmetric brake whose steady glide covers ``dist_m`` over the ground from
    ``height_m`` (glide-slope control of the final approach, ``GlideSettings``).

    The ground glide ratio at δ_s is G(δ_s) = (√(V_h² − w_c²) + w_a) / V_z (w_a the wind
    along the approach, positive behind; w_c across it), decreasing in δ_s on the
    reference polar; the δ_s with G = dist / height is interpolated, clipped to
    [0, ``max_brake``]: 0 when even the flattest glide falls short, ``max_brake`` when even
    the steepest lands long or the target is already behind (dist ≤ 0) and no brake
    drifts back onto it (G > 0 at full brake; in a headwind stronger than the braked
    airspeed G < 0 there, and a target behind is reached by backing onto it).
    """
    ds, vh, vz = polar
    g = (np.sqrt(np.maximum(vh * vh - wind_cross_mps * wind_cross_mps, 0.0))
         + wind_along_mps) / vz
    if dist_m <= 0.0 and not g[-1] < 0.0:
        return max_brake  # the target is behind and no brake drifts back onto it
    if height_m <= 0.1:
        return 0.0
    req = dist_m / height_m
    # g decreases with δ_s: interpolate on the reversed arrays
    d = float(np.interp(req, g[::-1], ds[::-1]))
    return min(max(d, 0.0), max_brake)


def brake_commands(delta_a: float, delta_s: float) -> tuple[float, float]:
    """(left, right) brake commands in [0, 1] for the MPC's asymmetric command
    ``delta_a`` (positive: right brake, a right turn) on top of the symmetric
    ``delta_s``: each brake is the turn's share plus ``delta_s``, clipped at 1.  With
    ``delta_s`` ≤ 1 − |δ_a| (``GlideSettings.steering_priority``) the clip never eats the
    turn: right − left = δ_a exactly."""
    left = -delta_a if delta_a < 0.0 else 0.0
    right = delta_a if delta_a > 0.0 else 0.0
    return min(1.0, left + delta_s), min(1.0, right + delta_s)



def energy_brake(height_above_plan_m: float, gain_per_m: float, deadband_m: float,
                 max_brake: float) -> float:
    """The energy brake before the FAP: δ_s = gain · (Δz − deadband), clipped to
    [0, ``max_brake``], where Δz is the height above the nearest point of the plan, m
    (``GlideSettings.energy_gain_per_m``; 0 with a gain ≤ 0)."""
    if gain_per_m <= 0.0:
        return 0.0
    return min(max(gain_per_m * (height_above_plan_m - deadband_m), 0.0), max_brake)
