"""Planner kinematic model (Fowler & Rogers 2014, Eqs. 6-7), in the ``(t, x, u, params)`` form.

State ``x = [north_m, east_m, altitude_m, heading_rad]``; input
``u = [yaw_rate_rad_s, w_n, w_e, w_up]`` (m/s); parameters :class:`KinematicParams`.

    ṅ = W_n + V_ss cos ψ
    ė = W_e + V_ss sin ψ
    ḣ = W_up − V_z − k_yr |ψ̇|
    ψ̇ = u₀

With ``turn_dependent=True`` (the planner's ``PlannerConfig.turn_dependent_speed``) the
vehicle flies at the steady-turn polar of ``params.turn_polar`` instead:
V_ss → V_h(ψ̇) = V_ss + a1|ψ̇| + a2 ψ̇² and V_z + k_yr|ψ̇| → V_z(ψ̇) = V_z + b1|ψ̇| + b2 ψ̇²
(|ψ̇| clipped to ψ̇_max; docs/vehicle.md §4.1).
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle.parameters import KinematicParams

N, E, H, PSI = 0, 1, 2, 3


def _climb(r: float, w_up: float, params: KinematicParams, turn_dependent: bool
           ) -> tuple[float, float]:
    """(horizontal airspeed, climb rate ḣ) at yaw rate ``r`` and vertical wind ``w_up``,
    m/s (the default in Eq. 7's own order of operations)."""
    if turn_dependent:
        return params.turn_horizontal_speed(r), w_up - params.turn_sink_rate(r)
    return params.v_ss_mps, w_up - params.v_z_mps - params.k_yr_m_per_rad * abs(r)


def rhs(t: float, x, u, params: KinematicParams, turn_dependent: bool = False) -> np.ndarray:
    """Time derivative of the kinematic state (Eq. 6; module docstring), m/s and rad/s."""
    r, w_n, w_e, w_up = u
    v, climb = _climb(r, w_up, params, turn_dependent)
    return np.array([w_n + v * math.cos(x[PSI]), w_e + v * math.sin(x[PSI]), climb, r])


def step_exact(x, u, dt: float, params: KinematicParams,
               turn_dependent: bool = False) -> np.ndarray:
    """Exact solution of Eq. 6 over ``dt`` (s) for a constant yaw rate and wind (arc or
    line); with ``turn_dependent`` at the polar's V_h(ψ̇), V_z(ψ̇)."""
    r, w_n, w_e, w_up = u
    v, climb = _climb(r, w_up, params, turn_dependent)
    psi0 = x[PSI]
    psi1 = psi0 + r * dt
    if abs(r) > 1e-12:
        dn = v / r * (math.sin(psi1) - math.sin(psi0))
        de = -v / r * (math.cos(psi1) - math.cos(psi0))
    else:
        dn = v * dt * math.cos(psi0)
        de = v * dt * math.sin(psi0)
    dh = climb * dt
    return np.array([x[N] + dn + w_n * dt, x[E] + de + w_e * dt, x[H] + dh, psi1])


def ground_course(heading_rad: float, wind_ne, params: KinematicParams) -> tuple[float, float]:
    """Ground course (rad) and ground speed (m/s) when flying ``heading_rad`` in ``wind_ne``
    (Eq. 6; the one ground course of the code base).  With zero ground speed the course
    is the heading."""
    gn = params.v_ss_mps * math.cos(heading_rad) + float(wind_ne[0])
    ge = params.v_ss_mps * math.sin(heading_rad) + float(wind_ne[1])
    vg = math.hypot(gn, ge)
    return (math.atan2(ge, gn) if vg > 0.0 else float(heading_rad)), vg
