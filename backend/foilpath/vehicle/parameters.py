"""Frozen vehicle parameter objects.

``KinematicParams`` is what the planner sees (Fowler & Rogers Eqs. 6-7).  Defaults are the
paper's polar (V_ss = 24.8 ft/s = 7.56 m/s, V_z = 13.5 ft/s = 4.11 m/s, psi_dot_max =
0.76 rad/s); ``k_yr`` and the turn polar are identified from the project's 6DOF reference
vehicle (``foilpath identify``) and kept parameters.

``TurnDynamics`` is the optional higher-order MPC turn model identified from the plant's
brake steps (``foilpath.vehicle.identify``), read by ``control.turn_model.TurnModel``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TURN_POLAR_REFERENCE = (-2.495, -0.3512, 1.815, 0.2942)
"""(a1, a2, b1, b2) of the reference vehicle's steady turns (``identify``, dt = 0.02 s):
V_h(ψ̇) = V_ss + a1|ψ̇| + a2 ψ̇², V_z(ψ̇) = V_z + b1|ψ̇| + b2 ψ̇² (m/s, ψ̇ in rad/s)."""


@dataclass(frozen=True)
class KinematicParams:
    """Planner kinematic model, Fowler & Rogers Eqs. (6)-(7).

    Attributes
    ----------
    v_ss_mps : float
        Horizontal airspeed in steady flight, m/s.
    v_z_mps : float
        Sink rate in straight flight, m/s (positive down).
    k_yr_m_per_rad : float
        Extra sink per unit yaw rate, m/s per rad/s (= m/rad): z_dot = W_z - V_z - k_yr |psi_dot|.
    yaw_rate_max_rad_s : float
        Largest yaw rate the planner may ask for, rad/s.
    turn_polar : tuple of 4 float
        (a1, a2, b1, b2) of the steady-turn polar, used only when the planner's
        ``PlannerConfig.turn_dependent_speed`` is on (instead of V_ss and k_yr)::

            V_h(ψ̇) = V_ss + a1 |ψ̇| + a2 ψ̇²     (horizontal airspeed, m/s)
            V_z(ψ̇) = V_z  + b1 |ψ̇| + b2 ψ̇²     (sink rate, m/s)

        with |ψ̇| clipped to ``yaw_rate_max_rad_s``.  a1, b1 in m/s per rad/s (m/rad),
        a2, b2 in m/s per (rad/s)².  Default: the reference vehicle's identified values
        (:data:`TURN_POLAR_REFERENCE`); all zeros is the constant-airspeed, no-extra-sink
        polar.
    """

    v_ss_mps: float = 7.56
    v_z_mps: float = 4.11
    k_yr_m_per_rad: float = 1.2
    yaw_rate_max_rad_s: float = 0.76
    turn_polar: tuple = TURN_POLAR_REFERENCE

    def __post_init__(self) -> None:
        for name in ("v_ss_mps", "v_z_mps", "yaw_rate_max_rad_s"):
            v = getattr(self, name)
            if not (v > 0.0 and v < 1e6):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if not (0.0 <= self.k_yr_m_per_rad < 1e6):
            raise ValueError(f"k_yr_m_per_rad must be >= 0 and finite, got {self.k_yr_m_per_rad!r}")
        try:
            polar = tuple(float(c) for c in self.turn_polar)
        except (TypeError, ValueError):
            raise ValueError("turn_polar must be 4 numbers (a1, a2, b1, b2), "
                             f"got {self.turn_polar!r}") from None
        if len(polar) != 4 or not all(math.isfinite(c) and abs(c) < 1e3 for c in polar):
            raise ValueError("turn_polar must be 4 finite numbers (a1, a2, b1, b2), "
                             f"got {self.turn_polar!r}")
        object.__setattr__(self, "turn_polar", polar)
        r = self.yaw_rate_max_rad_s
        if not self.turn_horizontal_speed(r) > 0.0:
            raise ValueError(f"turn_polar gives a horizontal airspeed <= 0 at {r:g} rad/s")
        if not self.turn_sink_rate(r) > 0.0:
            raise ValueError(f"turn_polar gives a sink rate <= 0 at {r:g} rad/s")

    @property
    def glide_ratio(self) -> float:
        """Still-air glide ratio V_ss / V_z (dimensionless)."""
        return self.v_ss_mps / self.v_z_mps

    @property
    def min_turn_radius_m(self) -> float:
        """Air-frame turn radius at the largest yaw rate, m (V_ss / psi_dot_max)."""
        return self.v_ss_mps / self.yaw_rate_max_rad_s

    def turn_horizontal_speed(self, yaw_rate_rad_s: float) -> float:
        """V_h(ψ̇) of the turn polar, m/s (|ψ̇| clipped to ``yaw_rate_max_rad_s``)."""
        a = min(abs(yaw_rate_rad_s), self.yaw_rate_max_rad_s)
        return self.v_ss_mps + a * (self.turn_polar[0] + a * self.turn_polar[1])

    def turn_sink_rate(self, yaw_rate_rad_s: float) -> float:
        """V_z(ψ̇) of the turn polar, m/s positive down (|ψ̇| clipped)."""
        a = min(abs(yaw_rate_rad_s), self.yaw_rate_max_rad_s)
        return self.v_z_mps + a * (self.turn_polar[2] + a * self.turn_polar[3])


@dataclass(frozen=True)
class TurnDynamics:
    """Third-order continuous turn model from applied asymmetric brake to heading rate.

    ::

        ψ̇(s)/δ_a(s) = B (1 + b1 s + b2 s²) / ((1 + τ s)(1 + 2ζ s/ω + s²/ω²))

    δ_a is the brake deflection the actuator achieved (the actuator, rate-limited at
    ``rate_max_per_s``, is not part of it).  The real pole −1/τ and the complex pair
    (ω, ζ) are the plant's spiral and roll–yaw (Dutch-roll-like) modes seen through the
    brake steps; the zeros give the fast initial yaw response.

    Attributes
    ----------
    gain_rad_s : float
        Steady heading rate per unit δ_a, B, rad/s.
    b1_s, b2_s2 : float
        Numerator coefficients b1 (s) and b2 (s²).
    tau_s : float
        Real-pole time constant τ, s.
    zeta : float
        Damping ratio of the complex pair.
    omega_rad_s : float
        Natural frequency ω of the complex pair, rad/s.
    rate_max_per_s : float
        Slew-rate limit of each brake, 1/s (the MPC replays its own commands through it
        to know the δ_a the plant received).
    """

    gain_rad_s: float
    b1_s: float
    b2_s2: float
    tau_s: float
    zeta: float
    omega_rad_s: float
    rate_max_per_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("gain_rad_s", "tau_s", "zeta", "omega_rad_s", "rate_max_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        for name in ("b1_s", "b2_s2"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")

    def transfer_function(self) -> tuple[list, list]:
        """(num, den) polynomial coefficients in s, highest power first (den monic)."""
        w2 = self.omega_rad_s ** 2
        den3 = [self.tau_s / w2, self.tau_s * 2.0 * self.zeta / self.omega_rad_s + 1.0 / w2,
                self.tau_s + 2.0 * self.zeta / self.omega_rad_s, 1.0]
        lead = den3[0]
        num = [self.gain_rad_s * c / lead for c in (self.b2_s2, self.b1_s, 1.0)]
        return num, [c / lead for c in den3]

    def to_json(self) -> dict:
        return {"gain_rad_s": self.gain_rad_s, "b1_s": self.b1_s, "b2_s2": self.b2_s2,
                "tau_s": self.tau_s, "zeta": self.zeta, "omega_rad_s": self.omega_rad_s,
                "rate_max_per_s": self.rate_max_per_s}
