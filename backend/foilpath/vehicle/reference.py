"""The project's reference vehicle for the 6DOF plant, its trim, and its shipped fit.

Provenance: **synthesised, tuned to the Fowler–Rogers polar** (docs/vehicle.md).  The
paper's own vehicle (its Appendix) is lost, so the coefficient set of a published small
parafoil (yuliangzhong/6dof_parafoil_simulation, ``ParamSetup.m``: 2.2 kg, 1.5 m²) was
resized to a Snowflake-class canopy (1.0 m², span 1.35 m, chord 0.75 m, 2.4 kg) and four
values were tuned so that the plant trims at V_h = 7.56 m/s, V_z = 4.11 m/s (paper
Sec. II.B: 24.8 ft/s, 13.5 ft/s) with the brakes up, and turns at 0.76 rad/s with one
brake fully down, and its symmetric brakes raise the sink rate as the source's do.  The
tuning is reproducible with ``tune_reference`` below.

Contents
--------
SixDofParams       frozen parameter set of the 6DOF plant (SI units)
REFERENCE_VEHICLE  the synthesised reference vehicle
params_array(p)    flat float64 array for the compiled kernels (layout ``sixdof.P_*``)
mass_matrix(p)     the constant 6×6 mass matrix (rigid body + apparent mass)
trim(p)            steady straight glide (scipy.optimize.root on ẋ = 0)
initial_state(…)   trimmed state at a given position, heading and wind
steady_turn(p, δa) settled turn flown through the actuators
tune_reference(…)  the tuning that produced REFERENCE_VEHICLE's four tuned values
VehicleFit         planner/MPC parameters identified from the plant
REFERENCE_FIT      the fit shipped with the reference vehicle (re-checked by a test)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from foilpath.vehicle import sixdof as sd
from foilpath.vehicle.apparent_mass import (
    RHO_SEA_LEVEL,
    ApparentMass,
    CanopyGeometry,
    lissaman_brown,
)
from foilpath.vehicle.parameters import KinematicParams, TurnDynamics

G0 = 9.80665
"""Standard gravity, m/s²."""


@dataclass(frozen=True)
class SixDofParams:
    """Parameters of the 6DOF parafoil–payload plant (``foilpath.vehicle.sixdof``).

    Body axes: origin at the system mass centre (CG), x forward, y right, z down.
    Aerodynamic coefficients are those of the model written out in ``sixdof``'s module
    docstring (angles in rad, rates non-dimensionalised with b/2V or c/2V).

    Attributes
    ----------
    name : str
    mass_kg : float
        Total mass m (canopy + payload), kg.
    inertia_kgm2 : tuple (J11, J22, J33, J13)
        Inertia tensor about the CG in body axes, kg·m²; J13 is the tensor element
        J[0, 2] = J[2, 0] (= −∫xz dm).
    area_m2, span_m, chord_m : float
        Canopy reference area S (m²), span b (m), chord c (m).
    arc_height_m, thickness_m : float
        Canopy arc depth and inflated thickness, m (apparent-mass geometry).
    rigging_rad : float
        Rigging (incidence) angle Γ, rad: the canopy frame is pitched nose-down by Γ from
        the body x axis, so the canopy angle of attack is the body one minus Γ.
    canopy_x_m, canopy_z_m : float
        Canopy aerodynamic point r_A in body axes, m (z < 0: above the CG).
    payload_x_m, payload_z_m : float
        Payload drag point r_P in body axes, m.
    payload_area_m2, payload_cd : float
        Payload reference area S_p (m²) and drag coefficient C_Dp.
    c_lift_0, c_lift_alpha, c_lift_ds : float
        C_L0, C_Lα (/rad), C_Lδs.
    c_drag_0, c_drag_alpha2, c_drag_ds : float
        C_D0, C_Dα² (/rad²), C_Dδs.
    c_side_beta : float
        C_Yβ (/rad); negative opposes sideslip (F_y = q̄ S C_Yβ β, β > 0 wind from the right).
    c_roll_beta, c_roll_p, c_roll_da : float
        C_lβ (/rad), C_lp, C_lδa.
    c_pitch_0, c_pitch_alpha, c_pitch_q, c_pitch_ds : float
        C_m0, C_mα (/rad), C_mq, C_mδs (< 0: brakes pitch the canopy nose-down, as a
        trailing-edge flap does).
    c_yaw_beta, c_yaw_r, c_yaw_da : float
        C_nβ (/rad), C_nr, C_nδa (> 0: right brake yaws right).
    apparent_mass : ApparentMass
        Lissaman–Brown terms in the canopy frame (``apparent_mass.lissaman_brown``).
    rho_kgm3 : float
        Air density, kg/m³ (constant over a flight).
    gravity_mps2 : float
        Gravity, m/s².
    """

    name: str
    mass_kg: float
    inertia_kgm2: tuple
    area_m2: float
    span_m: float
    chord_m: float
    arc_height_m: float
    thickness_m: float
    rigging_rad: float
    canopy_x_m: float
    canopy_z_m: float
    payload_x_m: float
    payload_z_m: float
    payload_area_m2: float
    payload_cd: float
    c_lift_0: float
    c_lift_alpha: float
    c_lift_ds: float
    c_drag_0: float
    c_drag_alpha2: float
    c_drag_ds: float
    c_side_beta: float
    c_roll_beta: float
    c_roll_p: float
    c_roll_da: float
    c_pitch_0: float
    c_pitch_alpha: float
    c_pitch_q: float
    c_pitch_ds: float
    c_yaw_beta: float
    c_yaw_r: float
    c_yaw_da: float
    apparent_mass: ApparentMass
    rho_kgm3: float = RHO_SEA_LEVEL
    gravity_mps2: float = G0

    def __post_init__(self) -> None:
        if not (self.mass_kg > 0.0 and math.isfinite(self.mass_kg)):
            raise ValueError(f"mass_kg must be positive, got {self.mass_kg!r}")
        if len(self.inertia_kgm2) != 4:
            raise ValueError("inertia_kgm2 must be (J11, J22, J33, J13)")
        j11, j22, j33, j13 = self.inertia_kgm2
        if not (j11 > 0 and j22 > 0 and j33 > 0 and j11 * j33 > j13 * j13):
            raise ValueError("inertia tensor must be positive definite")
        for name in ("area_m2", "payload_area_m2", "payload_cd", "rho_kgm3"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0")
        for name in ("span_m", "chord_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive")

    @property
    def geometry(self) -> CanopyGeometry:
        """Canopy geometry for the apparent-mass estimates."""
        return CanopyGeometry(self.span_m, self.chord_m, self.arc_height_m, self.thickness_m)

    @property
    def weight_n(self) -> float:
        """m g, N."""
        return self.mass_kg * self.gravity_mps2

    def with_lissaman_brown(self) -> SixDofParams:
        """Copy with the apparent mass recomputed from the geometry and ``rho_kgm3``."""
        return replace(self, apparent_mass=lissaman_brown(self.geometry, self.rho_kgm3))

    def to_json(self) -> dict:
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, ApparentMass):
                out[k] = v.to_json()
            elif isinstance(v, tuple):
                out[k] = list(v)
            else:
                out[k] = v
        return out


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def mass_matrix(p: SixDofParams) -> np.ndarray:
    """The constant 6×6 generalised mass matrix of ``sixdof`` (kg, kg·m, kg·m²).

    [[m 1 + A_m, −A_m S(r_A)], [S(r_A) A_m, J + A_i − S(r_A) A_m S(r_A)]], with A_m, A_i the
    canopy-frame Lissaman–Brown diagonals rotated to body axes by the rigging angle.
    """
    cg, sg = math.cos(p.rigging_rad), math.sin(p.rigging_rad)
    r_bc = np.array([[cg, 0.0, -sg], [0.0, 1.0, 0.0], [sg, 0.0, cg]])  # canopy → body
    am = r_bc @ np.diag(p.apparent_mass.masses) @ r_bc.T
    ai = r_bc @ np.diag(p.apparent_mass.inertias) @ r_bc.T
    j11, j22, j33, j13 = p.inertia_kgm2
    jm = np.array([[j11, 0.0, j13], [0.0, j22, 0.0], [j13, 0.0, j33]])
    s = _skew(np.array([p.canopy_x_m, 0.0, p.canopy_z_m]))
    mm = np.zeros((6, 6))
    mm[:3, :3] = p.mass_kg * np.eye(3) + am
    mm[:3, 3:] = -am @ s
    mm[3:, :3] = s @ am
    mm[3:, 3:] = jm + ai - s @ am @ s
    return mm


def params_array(p: SixDofParams) -> np.ndarray:
    """Flatten ``p`` into the float64 array the compiled kernels take (``sixdof.P_*``).

    Parameters
    ----------
    p : SixDofParams

    Returns
    -------
    ndarray (sixdof.N_PARAMS,)
    """
    a = np.zeros(sd.N_PARAMS)
    a[sd.P_MASS] = p.mass_kg
    a[sd.P_G] = p.gravity_mps2
    a[sd.P_RHO] = p.rho_kgm3
    a[sd.P_S] = p.area_m2
    a[sd.P_B] = p.span_m
    a[sd.P_C] = p.chord_m
    a[sd.P_COS_RIG] = math.cos(p.rigging_rad)
    a[sd.P_SIN_RIG] = math.sin(p.rigging_rad)
    a[sd.P_XA] = p.canopy_x_m
    a[sd.P_ZA] = p.canopy_z_m
    a[sd.P_XP] = p.payload_x_m
    a[sd.P_ZP] = p.payload_z_m
    a[sd.P_CDA_P] = p.payload_area_m2 * p.payload_cd
    a[sd.P_CL0] = p.c_lift_0
    a[sd.P_CLA] = p.c_lift_alpha
    a[sd.P_CLDS] = p.c_lift_ds
    a[sd.P_CD0] = p.c_drag_0
    a[sd.P_CDA2] = p.c_drag_alpha2
    a[sd.P_CDDS] = p.c_drag_ds
    a[sd.P_CYB] = p.c_side_beta
    a[sd.P_CLB] = p.c_roll_beta
    a[sd.P_CLP] = p.c_roll_p
    a[sd.P_CLDA] = p.c_roll_da
    a[sd.P_CM0] = p.c_pitch_0
    a[sd.P_CMA] = p.c_pitch_alpha
    a[sd.P_CMQ] = p.c_pitch_q
    a[sd.P_CMDS] = p.c_pitch_ds
    a[sd.P_CNB] = p.c_yaw_beta
    a[sd.P_CNR] = p.c_yaw_r
    a[sd.P_CNDA] = p.c_yaw_da
    a[sd.P_J11], a[sd.P_J22], a[sd.P_J33], a[sd.P_J13] = p.inertia_kgm2
    cg, sg = math.cos(p.rigging_rad), math.sin(p.rigging_rad)
    r_bc = np.array([[cg, 0.0, -sg], [0.0, 1.0, 0.0], [sg, 0.0, cg]])
    a[sd.P_AM:sd.P_AM + 9] = (r_bc @ np.diag(p.apparent_mass.masses) @ r_bc.T).ravel()
    a[sd.P_AI:sd.P_AI + 9] = (r_bc @ np.diag(p.apparent_mass.inertias) @ r_bc.T).ravel()
    a[sd.P_MINV:sd.P_MINV + 36] = np.linalg.inv(mass_matrix(p)).ravel()
    return a


# --- the reference vehicle -----------------------------------------------------------
_SOURCE_SPAN_M = 1.88    # ParamSetup.m span
_SOURCE_MASS_KG = 2.2    # ParamSetup.m mass
_SPAN_M = 1.35
_MASS_KG = 2.4
_L = _SPAN_M / _SOURCE_SPAN_M                         # length scale 0.718
_J = (_MASS_KG / _SOURCE_MASS_KG) * _L**2             # inertia scale m L² = 0.5625
_GEOMETRY = CanopyGeometry(span_m=_SPAN_M, chord_m=0.75, arc_height_m=0.10, thickness_m=0.10)

REFERENCE_VEHICLE = SixDofParams(
    name="foilpath-reference-snowflake-class (synthesised, tuned to the Fowler-Rogers polar)",
    mass_kg=_MASS_KG,
    inertia_kgm2=(round(1.68 * _J, 4), round(0.80 * _J, 4), round(0.32 * _J, 4),
                  round(0.09 * _J, 4)),
    area_m2=1.0,
    span_m=_GEOMETRY.span_m,
    chord_m=_GEOMETRY.chord_m,
    arc_height_m=_GEOMETRY.arc_height_m,
    thickness_m=_GEOMETRY.thickness_m,
    rigging_rad=0.3737,                    # tuned (21.4°)
    canopy_x_m=0.0,
    canopy_z_m=round(-1.2 * _L, 3),        # source 1.2 m above the CG, × length scale
    payload_x_m=0.0,
    payload_z_m=round(0.1 * _L, 3),        # source 0.1 m below, × length scale
    payload_area_m2=0.04,                  # 0.06 m² × (1.0 / 1.5) area scale
    payload_cd=3.2,                        # source value, kept as published
    c_lift_0=0.24,
    c_lift_alpha=2.14,
    c_lift_ds=0.2783,
    c_drag_0=0.1165,                       # tuned
    c_drag_alpha2=0.33,
    c_drag_ds=0.43,
    c_side_beta=-0.23,                     # source prints +0.23; sign fixed (opposes β)
    c_roll_beta=0.0,                       # not in the source set
    c_roll_p=-0.84,
    c_roll_da=-0.005,
    c_pitch_0=0.1,
    c_pitch_alpha=-0.72,
    c_pitch_q=-1.49,
    c_pitch_ds=-0.3417,                    # tuned (added term)
    c_yaw_beta=0.0,                        # not in the source set
    c_yaw_r=-0.27,
    c_yaw_da=0.02751,                      # tuned
    apparent_mass=lissaman_brown(_GEOMETRY, RHO_SEA_LEVEL),
)
"""Synthesised Snowflake-class reference vehicle (docs/vehicle.md has the derivation)."""


# --- trim ----------------------------------------------------------------------------
@dataclass(frozen=True)
class TrimResult:
    """Steady straight glide in still air.

    Attributes
    ----------
    state : ndarray (12,)
        Trimmed state at the origin, heading north (layout ``sixdof.X_*``).
    delta_s : float
        Symmetric brake of the trim.
    airspeed_mps, horizontal_speed_mps, sink_rate_mps : float
        |v|, horizontal and downward components, m/s.
    glide_angle_rad : float
        atan(V_z / V_h), rad.
    theta_rad : float
        Body pitch angle, rad.
    alpha_canopy_rad : float
        Canopy angle of attack (body α − Γ), rad.
    residual : float
        Largest |u̇|, |ẇ| (m/s²), |q̇| (rad/s²) left at the solution.
    """

    state: np.ndarray
    delta_s: float
    airspeed_mps: float
    horizontal_speed_mps: float
    sink_rate_mps: float
    glide_angle_rad: float
    theta_rad: float
    alpha_canopy_rad: float
    residual: float

    @property
    def glide_ratio(self) -> float:
        """V_h / V_z."""
        return self.horizontal_speed_mps / self.sink_rate_mps

    def to_json(self) -> dict:
        return {"delta_s": self.delta_s, "airspeed_mps": self.airspeed_mps,
                "horizontal_speed_mps": self.horizontal_speed_mps,
                "sink_rate_mps": self.sink_rate_mps,
                "glide_angle_deg": math.degrees(self.glide_angle_rad),
                "theta_deg": math.degrees(self.theta_rad),
                "alpha_canopy_deg": math.degrees(self.alpha_canopy_rad),
                "residual": self.residual}


def trim(p: SixDofParams = REFERENCE_VEHICLE, delta_s: float = 0.0) -> TrimResult:
    """Steady straight glide of the 6DOF plant (still air, δ_a = 0).

    Solves u̇ = ẇ = q̇ = 0 for (u, w, θ) with φ = v = p = q = r = 0 (the lateral equations
    are then satisfied by symmetry) using ``scipy.optimize.root`` (MINPACK hybrd).

    Parameters
    ----------
    p : SixDofParams
    delta_s : float
        Symmetric brake, in [0, 1].

    Returns
    -------
    TrimResult

    Raises
    ------
    RuntimeError
        If the solver does not converge to a residual below 1e-9.
    """
    pa = params_array(p)
    u_in = np.zeros(sd.N_INPUTS)
    u_in[sd.U_DS] = delta_s

    def state_of(z: np.ndarray) -> np.ndarray:
        x = np.zeros(sd.N_STATES)
        x[sd.X_U], x[sd.X_W], x[sd.X_THETA] = z
        return x

    def resid(z: np.ndarray) -> np.ndarray:
        xd = sd.rhs(0.0, state_of(z), u_in, pa)
        return np.array([xd[sd.X_U], xd[sd.X_W], xd[sd.X_Q]])

    best = None
    # first guesses about the reference's airspeed, scaled by √(wing loading / ρ) (exactly
    # 1 for the reference vehicle)
    k = (math.sqrt((p.mass_kg / p.area_m2) / (_MASS_KG / 1.0) * (RHO_SEA_LEVEL / p.rho_kgm3))
         if p.area_m2 > 0.0 and p.rho_kgm3 > 0.0 else 1.0)
    for v0, g0 in ((8.6, 0.5), (6.0, 0.4), (11.0, 0.6), (8.0, 0.2)):
        v0 = v0 * k
        sol = optimize.root(resid, np.array([v0 * math.cos(g0), v0 * math.sin(g0), 0.0]),
                            method="hybr", options={"xtol": 1e-13})
        r = float(np.max(np.abs(resid(sol.x))))
        if best is None or r < best[1]:
            best = (sol.x, r)
        if r < 1e-10:
            break
    z, r = best
    if not r < 1e-9:
        raise RuntimeError(f"trim did not converge (residual {r:.3g})")
    x = state_of(z)
    vn, _ve, vd = sd.ned_velocity(x)
    vv = math.hypot(z[0], z[1])
    alpha_body = math.atan2(z[1], z[0])
    return TrimResult(state=x, delta_s=float(delta_s), airspeed_mps=vv,
                      horizontal_speed_mps=float(abs(vn)), sink_rate_mps=float(vd),
                      glide_angle_rad=math.atan2(float(vd), float(abs(vn))),
                      theta_rad=float(z[2]), alpha_canopy_rad=alpha_body - p.rigging_rad,
                      residual=r)


def initial_state(p: SixDofParams = REFERENCE_VEHICLE, north_m: float = 0.0,
                  east_m: float = 0.0, altitude_m: float = 0.0, heading_rad: float = 0.0,
                  wind_ned_mps: tuple = (0.0, 0.0, 0.0), delta_s: float = 0.0,
                  trimmed: TrimResult | None = None) -> np.ndarray:
    """Trimmed 6DOF state at a position and heading, flying in a steady wind.

    The air-relative motion is the still-air trim; the inertial body velocity is that
    plus the wind in body axes (so the ground velocity is air velocity + W).

    Parameters
    ----------
    p : SixDofParams
    north_m, east_m : float
        CG position, m.
    altitude_m : float
        Height (up), m; the state stores down = −altitude.
    heading_rad : float
        Yaw ψ, rad, clockwise from north.
    wind_ned_mps : tuple (w_n, w_e, w_d)
        Wind the air moves with, m/s.
    delta_s : float
        Symmetric brake of the trim.
    trimmed : TrimResult, optional
        A trim already computed for ``p`` and ``delta_s`` (saves the solve).

    Returns
    -------
    ndarray (12,)
    """
    tr = trimmed if trimmed is not None else trim(p, delta_s)
    x = tr.state.copy()
    x[sd.X_N], x[sd.X_E], x[sd.X_D] = north_m, east_m, -altitude_m
    x[sd.X_PSI] = heading_rad
    c = sd.dcm_body_from_ned(x[sd.X_PHI], x[sd.X_THETA], heading_rad)
    x[sd.X_U:sd.X_W + 1] += c @ np.asarray(wind_ned_mps, dtype=float)
    return x


# --- steady turns and the tuning that produced REFERENCE_VEHICLE -------------------
@dataclass(frozen=True)
class SteadyTurn:
    """A steady turn flown by the 6DOF plant through the brake actuators (still air).

    Attributes
    ----------
    delta_a : float
        Asymmetric brake δ_a = δ_r − δ_l held (one brake down: δ_s = |δ_a|/2).
    yaw_rate_rad_s : float
        Mean heading rate ψ̇ over the averaging window, rad/s (> 0 right).
    horizontal_speed_mps, sink_rate_mps : float
        Mean horizontal speed and sink rate, m/s.
    bank_rad : float
        Mean roll angle φ, rad.
    """

    delta_a: float
    yaw_rate_rad_s: float
    horizontal_speed_mps: float
    sink_rate_mps: float
    bank_rad: float

    def to_json(self) -> dict:
        return {"delta_a": self.delta_a, "yaw_rate_rad_s": self.yaw_rate_rad_s,
                "horizontal_speed_mps": self.horizontal_speed_mps,
                "sink_rate_mps": self.sink_rate_mps, "bank_deg": math.degrees(self.bank_rad)}


def steady_turn(p: SixDofParams, delta_a: float, dt: float = 0.02, duration_s: float = 40.0,
                average_s: float = 10.0, rate_max: float = sd.ACTUATOR_RATE_MAX,
                trimmed: TrimResult | None = None) -> SteadyTurn:
    """Fly one brake down from the straight trim and average the settled turn.

    δ_a > 0 commands the right brake to δ_a (left up); δ_a < 0 the left brake to |δ_a|.

    Parameters
    ----------
    p : SixDofParams
    delta_a : float
        Asymmetric brake in [−1, 1].
    dt : float
        Integration step, s.
    duration_s, average_s : float
        Flight length and the final window averaged, s.
    rate_max : float
        Actuator slew-rate limit, 1/s.
    trimmed : TrimResult, optional
        Straight trim of ``p`` (δ_s = 0).

    Returns
    -------
    SteadyTurn
    """
    tr = trimmed if trimmed is not None else trim(p)
    pa = params_array(p)
    n = int(round(duration_s / dt))
    cmd = np.zeros((n, 2))
    cmd[:, 1 if delta_a >= 0.0 else 0] = abs(delta_a)
    xs, _ = sd.simulate_brakes(tr.state, np.zeros(2), cmd, np.zeros((n, 3)), dt, pa, rate_max)
    k = int(round(average_s / dt))
    tail = xs[-k:]
    vel = sd.ned_velocity(tail)
    return SteadyTurn(delta_a=float(delta_a),
                      yaw_rate_rad_s=float(np.mean(sd.heading_rate(tail))),
                      horizontal_speed_mps=float(np.mean(np.hypot(vel[:, 0], vel[:, 1]))),
                      sink_rate_mps=float(np.mean(vel[:, 2])),
                      bank_rad=float(np.mean(tail[:, sd.X_PHI])))


TUNING_TARGETS = {
    "horizontal_speed_mps": 7.56,       # Fowler & Rogers Sec. II.B: 24.8 ft/s
    "sink_rate_mps": 4.11,              # 13.5 ft/s
    "full_brake_yaw_rate_rad_s": 0.76,  # Table 1: psi_dot_max
    "full_symmetric_brake_sink_ratio": 1.653 / 1.515,  # source set, ParamSetup.m vel_info_mpcc
}
"""What ``tune_reference`` matches (each a relative residual)."""

TUNED_FIELDS = ("rigging_rad", "c_drag_0", "c_yaw_da", "c_pitch_ds")
"""The four values of ``REFERENCE_VEHICLE`` that were tuned; everything else is the
resized source set."""


def tune_reference(base: SixDofParams, x0: tuple = (0.37, 0.12, 0.0275, -0.3),
                   dt: float = 0.02) -> SixDofParams:
    """Re-run the tuning that produced ``REFERENCE_VEHICLE`` from its resized base.

    Solves four equations for ``TUNED_FIELDS`` (scipy.optimize.least_squares, relative
    residuals): straight trim V_h = 7.56 m/s and V_z = 4.11 m/s; steady yaw rate
    0.76 rad/s with one brake fully down (``steady_turn(p, 1.0)``); and the source set's
    sink-rate ratio between full symmetric brake and no brake (1.653/1.515, both trims).

    Parameters
    ----------
    base : SixDofParams
        Vehicle whose other values are kept.
    x0 : tuple
        Starting values of (Γ rad, C_D0, C_nδa, C_mδs).
    dt : float
        Step of the turn simulation, s.

    Returns
    -------
    SixDofParams
        ``base`` with the tuned values (unrounded).
    """
    tgt = TUNING_TARGETS

    def make(z: np.ndarray) -> SixDofParams:
        return replace(base, **dict(zip(TUNED_FIELDS, (float(v) for v in z))))

    def resid(z: np.ndarray) -> np.ndarray:
        p = make(z)
        t0 = trim(p)
        t1 = trim(p, 1.0)
        turn = steady_turn(p, 1.0, dt=dt, trimmed=t0)
        return np.array([
            t0.horizontal_speed_mps / tgt["horizontal_speed_mps"] - 1.0,
            t0.sink_rate_mps / tgt["sink_rate_mps"] - 1.0,
            turn.yaw_rate_rad_s / tgt["full_brake_yaw_rate_rad_s"] - 1.0,
            t1.sink_rate_mps / t0.sink_rate_mps / tgt["full_symmetric_brake_sink_ratio"] - 1.0,
        ])

    sol = optimize.least_squares(resid, np.asarray(x0, dtype=float), diff_step=1e-4,
                                 x_scale=np.array([0.1, 0.05, 0.01, 0.1]), xtol=1e-12,
                                 ftol=1e-12, gtol=1e-12)
    return make(sol.x)


# --- fitted planner / MPC parameters ---------------------------------------------------
@dataclass(frozen=True)
class VehicleFit:
    """Planner and MPC parameters identified from a 6DOF vehicle.

    Attributes
    ----------
    kinematic : KinematicParams
        V_ss, V_z, k_yr, ψ̇_max for the kinematic planner (Fowler & Rogers Eqs. 6-7).
    tau_t_s : float
        Turn time constant τ_T of the MPC turn model (Eq. 16), s.
    turn_gain_rad_s : float
        Control sensitivity B of Eq. 16, rad/s per unit δ_a.
    turn_discretisation : {"euler", "zoh"}
        How the MPC samples Eq. 16: ``"euler"`` as printed in the paper (default),
        ``"zoh"`` exactly, the way τ_T and B were identified.
    turn_dynamics : TurnDynamics or None
        Optional third-order turn model (``identify``); when given the MPC
        (``TurnModel.from_fit``) uses it instead of Eq. 16.
    """

    kinematic: KinematicParams
    tau_t_s: float
    turn_gain_rad_s: float
    turn_discretisation: str = "euler"
    turn_dynamics: TurnDynamics | None = None

    def __post_init__(self) -> None:
        if self.turn_discretisation not in ("euler", "zoh"):
            raise ValueError("turn_discretisation must be 'euler' or 'zoh', "
                             f"got {self.turn_discretisation!r}")

    def to_json(self) -> dict:
        k = self.kinematic
        d = {"v_ss_mps": k.v_ss_mps, "v_z_mps": k.v_z_mps,
             "k_yr_m_per_rad": k.k_yr_m_per_rad, "yaw_rate_max_rad_s": k.yaw_rate_max_rad_s,
             "turn_polar": list(k.turn_polar),
             "tau_t_s": self.tau_t_s, "turn_gain_rad_s": self.turn_gain_rad_s,
             "turn_discretisation": self.turn_discretisation}
        if self.turn_dynamics is not None:
            d["turn_dynamics"] = self.turn_dynamics.to_json()
        return d


REFERENCE_FIT = VehicleFit(
    kinematic=KinematicParams(v_ss_mps=7.560, v_z_mps=4.110, k_yr_m_per_rad=3.377,
                              yaw_rate_max_rad_s=0.7600,
                              turn_polar=(-2.495, -0.3512, 1.815, 0.2942)),
    tau_t_s=0.07066,
    turn_gain_rad_s=0.7487,
)
"""Identified from ``REFERENCE_VEHICLE`` by ``identify.identify()`` at dt = 0.02 s, brake
rate limit 1.5 /s (k_yr is the path-following k_yr,path; the sink-rate slope is 1.999
m/s per rad/s; the turn polar is used by the planner only with
``PlannerConfig.turn_dependent_speed``); re-checked by ``tests/test_identify.py``."""

REFERENCE_TURN_DYNAMICS = TurnDynamics(gain_rad_s=0.7766, b1_s=0.3829, b2_s2=0.2811,
                                       tau_s=0.6558, zeta=0.4758, omega_rad_s=4.278,
                                       rate_max_per_s=1.5)
"""Third-order turn model of ``REFERENCE_VEHICLE`` (``identify.identify()``, dt = 0.02 s;
rms 0.019 rad/s over the brake steps against 0.050 for Eq. 16)."""

REFERENCE_FIT_ZOH = replace(REFERENCE_FIT, turn_discretisation="zoh")
"""``REFERENCE_FIT`` with the MPC sampling Eq. 16 exactly (ZOH), as it was identified."""

REFERENCE_FIT_THIRD_ORDER = replace(REFERENCE_FIT, turn_dynamics=REFERENCE_TURN_DYNAMICS)
"""``REFERENCE_FIT`` with the MPC on the third-order turn model."""
