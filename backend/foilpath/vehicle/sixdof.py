"""Six-degree-of-freedom parafoil–payload plant (compiled with numba).

Model (Fowler & Rogers 2014, Sec. III; the single-rigid-body form of Slegers & Costello,
"Aspects of Control for a Parafoil and Payload System", J. Guid. Control Dyn. 26(6),
2003, with the apparent-mass treatment of Lissaman & Brown 1993 / Barrows 2002):
one rigid body (canopy + payload) with its mass centre (CG) as the reference point;
canopy aerodynamics at a canopy point r_A fixed in the body, the canopy frame pitched
nose-down from the body x axis by a constant rigging (incidence) angle Γ; payload drag at
a payload point r_P; apparent mass and inertia (diagonal in the canopy frame) applied at
r_A.  All aerodynamics are computed from the velocity **relative to the air**
(inertial velocity minus wind).

Conventions: ``docs/conventions.md`` (NED, 3-2-1 Euler angles, body x forward, y right,
z down; ψ̇ > 0 is a right turn).

States ``x`` (12, index constants below)
    X_N, X_E, X_D       CG position north, east, down in NED, m
    X_PHI, X_THETA, X_PSI  Euler angles φ, θ, ψ (3-2-1, body from NED), rad;
                        ψ is *not* wrapped by the integrator (continuous)
    X_U, X_V, X_W       inertial CG velocity in body axes, m/s
    X_P, X_Q, X_R       body angular rates, rad/s
Inputs ``u`` (5)
    U_DS                symmetric brake δ_s = (δ_l + δ_r)/2, in [0, 1]
    U_DA                asymmetric brake δ_a = δ_r − δ_l, in [−1, 1]; δ_a > 0 turns right
    U_WN, U_WE, U_WD    wind (velocity of the air) in NED, m/s; may change every step.
                        Wind is part of ``u`` so one ``step`` signature serves still air,
                        steady wind and turbulence.  The wind is treated as quasi-steady
                        inside one step: its acceleration is not fed to the apparent-mass
                        terms (the fluid "buoyancy" term A_m ẇ is neglected).
Parameters ``p``
    flat float64 array from ``foilpath.vehicle.reference.params_array`` (layout: the
    ``P_*`` constants below; it carries the inverse of the constant 6×6 mass matrix).

Equations (body axes; v the inertial CG velocity, ω = (p, q, r), w_b the wind in body
axes, v_a = v − w_b, v_M = v_a + ω × r_A, A_m and A_i the apparent mass and inertia
matrices in body axes, P = A_m v_M the fluid momentum):

    ṗ_NED = C_BNᵀ v                                                  (position)
    φ̇ = p + (q sφ + r cφ) tθ,  θ̇ = q cφ − r sφ,  ψ̇ = (q sφ + r cφ)/cθ   (3-2-1 kinematics)
    (m 1 + A_m) v̇ − A_m S(r_A) ω̇ = F_g + F_A + F_P − m ω×v − A_m(ω×w_b) − ω×P
    S(r_A) A_m v̇ + (J + A_i − S(r_A) A_m S(r_A)) ω̇
        = M_A + r_A×F_A + r_P×F_P − ω×Jω − ω×A_iω − v_M×P − r_A×(A_m(ω×w_b) + ω×P)

(S(·) the cross-product matrix).  The fluid terms are Kirchhoff's equations for the
momentum P and angular momentum A_iω of the air carried along, written about r_A and
moved to the CG; v̇_a = v̇ + ω×w_b for a wind constant in NED.  The left-hand mass matrix
is constant and symmetric, so its inverse is precomputed.

Canopy aerodynamics (canopy frame, air-relative velocity (u_c, v_c, w_c) of r_A,
V = |·|, α = atan2(w_c, u_c), β = asin(v_c/V), q̄ = ½ρV²), in the coefficient form of
Slegers & Costello (2003):

    F_A = q̄ S [C_L ŵ − C_D û,  C_Yβ β − C_D v̂,  −C_L û − C_D ŵ],   (û, v̂, ŵ) = v_c / V
    C_L = C_L0 + C_Lα α + C_Lδs δ_s,     C_D = C_D0 + C_Dα² α² + C_Dδs δ_s
    M_A = q̄ S [b (C_lβ β + C_lp b p_c/2V + C_lδa δ_a),
               c (C_m0 + C_mα α + C_mq c q_c/2V + C_mδs δ_s),
               b (C_nβ β + C_nr b r_c/2V + C_nδa δ_a)]

Payload drag: F_P = −½ ρ S_p C_Dp |v_P| v_P with v_P = v_a + ω × r_P.

Integration: classical fixed-step RK4 with the input held over the step (``step``).

Brake actuators: commanded δ_l, δ_r ∈ [0, 1] are clipped to the range and slewed at most
``rate_max`` per second (default 1.5 /s, i.e. 0→1 in 0.67 s, an indicative small-winch
figure); ``actuator_step`` is the pure update and ``brake_mix`` maps (δ_l, δ_r) to
(δ_s, δ_a).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# --- state layout ------------------------------------------------------------------
X_N, X_E, X_D = 0, 1, 2
X_PHI, X_THETA, X_PSI = 3, 4, 5
X_U, X_V, X_W = 6, 7, 8
X_P, X_Q, X_R = 9, 10, 11
N_STATES = 12
STATE_NAMES = ("n_m", "e_m", "d_m", "phi_rad", "theta_rad", "psi_rad",
               "u_mps", "v_mps", "w_mps", "p_rad_s", "q_rad_s", "r_rad_s")

# --- input layout ------------------------------------------------------------------
U_DS, U_DA = 0, 1
U_WN, U_WE, U_WD = 2, 3, 4
N_INPUTS = 5
INPUT_NAMES = ("delta_s", "delta_a", "wind_n_mps", "wind_e_mps", "wind_d_mps")

# --- parameter-array layout (filled by reference.params_array) ----------------------
P_MASS = 0          # total mass m, kg
P_G = 1             # gravity, m/s²
P_RHO = 2           # air density, kg/m³
P_S = 3             # canopy reference area, m²
P_B = 4             # span, m
P_C = 5             # chord, m
P_COS_RIG = 6       # cos Γ (rigging angle, canopy nose-down from body x)
P_SIN_RIG = 7       # sin Γ
P_XA = 8            # canopy point r_A, body x, m
P_ZA = 9            # canopy point r_A, body z, m (negative: above the CG)
P_XP = 10           # payload point r_P, body x, m
P_ZP = 11           # payload point r_P, body z, m
P_CDA_P = 12        # payload drag area S_p C_Dp, m²
P_CL0 = 13
P_CLA = 14          # /rad
P_CLDS = 15
P_CD0 = 16
P_CDA2 = 17         # /rad²
P_CDDS = 18
P_CYB = 19          # /rad
P_CLB = 20          # roll, /rad
P_CLP = 21
P_CLDA = 22
P_CM0 = 23
P_CMA = 24          # /rad
P_CMQ = 25
P_CNB = 26          # /rad
P_CNR = 27
P_CNDA = 28
P_J11 = 29          # inertia tensor elements about the CG, body axes, kg·m²
P_J22 = 30
P_J33 = 31
P_J13 = 32          # tensor element J[0, 2] = J[2, 0] (= −∫xz dm)
P_AM = 33           # 9: apparent-mass matrix in body axes, row-major, kg
P_AI = 42           # 9: apparent-inertia matrix in body axes, row-major, kg·m²
P_MINV = 51         # 36: inverse of the 6×6 mass matrix, row-major
P_CMDS = 87         # pitch moment per unit symmetric brake
N_PARAMS = 88

ACTUATOR_RATE_MAX = 1.5
"""Default brake slew-rate limit, 1/s (full travel 0→1 in 1/1.5 s)."""

_V_MIN = 1e-6  # m/s: below this airspeed the aerodynamic loads are set to zero


# --- small helpers -----------------------------------------------------------------
@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def _mat3(p, k, x, y, z):
    return (p[k] * x + p[k + 1] * y + p[k + 2] * z,
            p[k + 3] * x + p[k + 4] * y + p[k + 5] * z,
            p[k + 6] * x + p[k + 7] * y + p[k + 8] * z)


@njit(cache=True)
def dcm_body_from_ned(phi, theta, psi):
    """Direction-cosine matrix C_BN (3-2-1), v_body = C_BN v_ned.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw, rad.

    Returns
    -------
    ndarray (3, 3)
    """
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    c = np.empty((3, 3))
    c[0, 0] = cth * cps
    c[0, 1] = cth * sps
    c[0, 2] = -sth
    c[1, 0] = sph * sth * cps - cph * sps
    c[1, 1] = sph * sth * sps + cph * cps
    c[1, 2] = sph * cth
    c[2, 0] = cph * sth * cps + sph * sps
    c[2, 1] = cph * sth * sps - sph * cps
    c[2, 2] = cph * cth
    return c


@njit(cache=True)
def _loads(x, u, p):
    """Air-relative loads.  Returns a tuple of body-axis vectors (as 3-tuples):
    F_A, M_A (pure aerodynamic moment), F_P, v_M (= air-relative velocity of r_A),
    v_P (air-relative velocity of r_P), w_b (wind in body axes)."""
    phi, theta, psi = x[X_PHI], x[X_THETA], x[X_PSI]
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    wn, we, wd = u[U_WN], u[U_WE], u[U_WD]
    wbx = cth * cps * wn + cth * sps * we - sth * wd
    wby = (sph * sth * cps - cph * sps) * wn + (sph * sth * sps + cph * cps) * we + sph * cth * wd
    wbz = (cph * sth * cps + sph * sps) * wn + (cph * sth * sps - sph * cps) * we + cph * cth * wd
    ua, va, wa = x[X_U] - wbx, x[X_V] - wby, x[X_W] - wbz
    pr, qr, rr = x[X_P], x[X_Q], x[X_R]
    xa, za = p[P_XA], p[P_ZA]
    # air-relative velocity of the canopy point: v_a + ω × r_A, r_A = (xa, 0, za)
    vax = ua + qr * za
    vay = va + rr * xa - pr * za
    vaz = wa - qr * xa
    cg, sg = p[P_COS_RIG], p[P_SIN_RIG]
    uc = cg * vax + sg * vaz
    vc = vay
    wc = -sg * vax + cg * vaz
    fax = fay = faz = 0.0
    max_ = may = maz = 0.0
    vv = math.sqrt(uc * uc + vc * vc + wc * wc)
    if vv > _V_MIN and p[P_S] > 0.0:
        ds, da = u[U_DS], u[U_DA]
        alpha = math.atan2(wc, uc)
        beta = math.asin(min(1.0, max(-1.0, vc / vv)))
        qs = 0.5 * p[P_RHO] * vv * vv * p[P_S]
        cl = p[P_CL0] + p[P_CLA] * alpha + p[P_CLDS] * ds
        cd = p[P_CD0] + p[P_CDA2] * alpha * alpha + p[P_CDDS] * ds
        uh, vh, wh = uc / vv, vc / vv, wc / vv
        fxc = qs * (cl * wh - cd * uh)
        fyc = qs * (p[P_CYB] * beta - cd * vh)
        fzc = qs * (-cl * uh - cd * wh)
        b, c = p[P_B], p[P_C]
        pc = cg * pr + sg * rr
        rc = -sg * pr + cg * rr
        lc = qs * b * (p[P_CLB] * beta + p[P_CLP] * b * pc / (2.0 * vv) + p[P_CLDA] * da)
        mc = qs * c * (p[P_CM0] + p[P_CMA] * alpha + p[P_CMQ] * c * qr / (2.0 * vv)
                       + p[P_CMDS] * ds)
        nc = qs * b * (p[P_CNB] * beta + p[P_CNR] * b * rc / (2.0 * vv) + p[P_CNDA] * da)
        fax = cg * fxc - sg * fzc
        fay = fyc
        faz = sg * fxc + cg * fzc
        max_ = cg * lc - sg * nc
        may = mc
        maz = sg * lc + cg * nc
    # payload
    xp, zp = p[P_XP], p[P_ZP]
    vpx = ua + qr * zp
    vpy = va + rr * xp - pr * zp
    vpz = wa - qr * xp
    k = -0.5 * p[P_RHO] * p[P_CDA_P] * math.sqrt(vpx * vpx + vpy * vpy + vpz * vpz)
    return ((fax, fay, faz), (max_, may, maz), (k * vpx, k * vpy, k * vpz),
            (vax, vay, vaz), (vpx, vpy, vpz), (wbx, wby, wbz))


@njit(cache=True)
def rhs(t, x, u, p):
    """State derivative ẋ = f(t, x, u, p) of the 6DOF plant (python-control order).

    Parameters
    ----------
    t : float
        Time, s (unused: the model is time-invariant; kept for the signature).
    x : ndarray (12,)
        State (layout ``X_*``).
    u : ndarray (5,)
        Input [δ_s, δ_a, w_n, w_e, w_d] (layout ``U_*``), wind in m/s.
    p : ndarray (N_PARAMS,)
        Parameter array from ``reference.params_array``.

    Returns
    -------
    ndarray (12,)
        ẋ in SI units (m/s, rad/s, m/s², rad/s²).
    """
    fa, ma, fp, vm, _vp, wb = _loads(x, u, p)
    phi, theta, psi = x[X_PHI], x[X_THETA], x[X_PSI]
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    uu, vv, ww = x[X_U], x[X_V], x[X_W]
    pr, qr, rr = x[X_P], x[X_Q], x[X_R]
    m, g = p[P_MASS], p[P_G]
    xa, za, xp, zp = p[P_XA], p[P_ZA], p[P_XP], p[P_ZP]

    # fluid momentum P = A_m v_M and the terms A_m (ω × w_b), ω × P
    px_, py_, pz_ = _mat3(p, P_AM, vm[0], vm[1], vm[2])
    owx, owy, owz = _cross(pr, qr, rr, wb[0], wb[1], wb[2])
    t1x, t1y, t1z = _mat3(p, P_AM, owx, owy, owz)
    t2x, t2y, t2z = _cross(pr, qr, rr, px_, py_, pz_)
    ovx, ovy, ovz = _cross(pr, qr, rr, uu, vv, ww)
    fx = m * g * (-sth) + fa[0] + fp[0] - m * ovx - t1x - t2x
    fy = m * g * sph * cth + fa[1] + fp[1] - m * ovy - t1y - t2y
    fz = m * g * cph * cth + fa[2] + fp[2] - m * ovz - t1z - t2z

    j11, j22, j33, j13 = p[P_J11], p[P_J22], p[P_J33], p[P_J13]
    hx, hy, hz = j11 * pr + j13 * rr, j22 * qr, j13 * pr + j33 * rr
    gx, gy, gz = _cross(pr, qr, rr, hx, hy, hz)
    ax_, ay_, az_ = _mat3(p, P_AI, pr, qr, rr)
    hax, hay, haz = _cross(pr, qr, rr, ax_, ay_, az_)
    mux, muy, muz = _cross(vm[0], vm[1], vm[2], px_, py_, pz_)
    rax, ray, raz = _cross(xa, 0.0, za, fa[0], fa[1], fa[2])
    rpx, rpy, rpz = _cross(xp, 0.0, zp, fp[0], fp[1], fp[2])
    rtx, rty, rtz = _cross(xa, 0.0, za, t1x + t2x, t1y + t2y, t1z + t2z)
    mx = ma[0] + rax + rpx - gx - hax - mux - rtx
    my = ma[1] + ray + rpy - gy - hay - muy - rty
    mz = ma[2] + raz + rpz - gz - haz - muz - rtz

    xd = np.empty(N_STATES)
    # position: C_BN^T v
    xd[X_N] = (cth * cps * uu + (sph * sth * cps - cph * sps) * vv
               + (cph * sth * cps + sph * sps) * ww)
    xd[X_E] = (cth * sps * uu + (sph * sth * sps + cph * cps) * vv
               + (cph * sth * sps - sph * cps) * ww)
    xd[X_D] = -sth * uu + sph * cth * vv + cph * cth * ww
    qs_rc = qr * sph + rr * cph
    xd[X_PHI] = pr + qs_rc * sth / cth
    xd[X_THETA] = qr * cph - rr * sph
    xd[X_PSI] = qs_rc / cth
    rhs6 = (fx, fy, fz, mx, my, mz)
    for i in range(6):
        acc = 0.0
        base = P_MINV + 6 * i
        for j in range(6):
            acc += p[base + j] * rhs6[j]
        xd[X_U + i] = acc
    return xd


@njit(cache=True)
def step(x, u, dt, p):
    """One classical RK4 step of ``rhs`` with the input held constant.

    Parameters
    ----------
    x : ndarray (12,)
        State at t (layout ``X_*``).
    u : ndarray (5,)
        Input over the step (layout ``U_*``).
    dt : float
        Step, s (0.02 s is the simulator's rate; errors are O(dt⁴)).
    p : ndarray (N_PARAMS,)
        Parameter array.

    Returns
    -------
    ndarray (12,)
        State at t + dt.
    """
    k1 = rhs(0.0, x, u, p)
    k2 = rhs(0.0, x + 0.5 * dt * k1, u, p)
    k3 = rhs(0.0, x + 0.5 * dt * k2, u, p)
    k4 = rhs(0.0, x + dt * k3, u, p)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True)
def actuator_step(brakes, command, dt, rate_max):
    """Advance the brake actuators one step (pure; range and rate limits).

    δ_{k+1} = δ_k + clip(clip(cmd, 0, 1) − δ_k, −rate_max·dt, +rate_max·dt), per side.

    Parameters
    ----------
    brakes : ndarray (2,)
        Current deflections [δ_l, δ_r], each in [0, 1].
    command : ndarray (2,)
        Commanded [δ_l, δ_r] (any values; clipped to [0, 1]).
    dt : float
        Step, s.
    rate_max : float
        Slew-rate limit, 1/s.

    Returns
    -------
    ndarray (2,)
        New [δ_l, δ_r].
    """
    out = np.empty(2)
    lim = rate_max * dt
    for i in range(2):
        c = min(1.0, max(0.0, command[i]))
        d = min(lim, max(-lim, c - brakes[i]))
        out[i] = min(1.0, max(0.0, brakes[i] + d))
    return out


@njit(cache=True)
def brake_mix(delta_l, delta_r):
    """(δ_l, δ_r) → (δ_s, δ_a) = ((δ_l + δ_r)/2, δ_r − δ_l); δ_a > 0 turns right.

    Parameters
    ----------
    delta_l, delta_r : float
        Left and right brake deflections, in [0, 1].

    Returns
    -------
    tuple of float
        (δ_s ∈ [0, 1], δ_a ∈ [−1, 1]).
    """
    return 0.5 * (delta_l + delta_r), delta_r - delta_l


@njit(cache=True)
def integrate(x0, inputs, dt, p):
    """Open-loop flight with a given input sequence (compiled loop of ``step``).

    Parameters
    ----------
    x0 : ndarray (12,)
        Initial state.
    inputs : ndarray (n, 5)
        Input for each step (layout ``U_*``).
    dt : float
        Step, s.
    p : ndarray (N_PARAMS,)
        Parameter array.

    Returns
    -------
    ndarray (n + 1, 12)
        States at t = 0, dt, …, n·dt.
    """
    n = inputs.shape[0]
    xs = np.empty((n + 1, N_STATES))
    xs[0] = x0
    x = x0.copy()
    for k in range(n):
        x = step(x, inputs[k], dt, p)
        xs[k + 1] = x
    return xs


@njit(cache=True)
def simulate_brakes(x0, brakes0, commands, wind_ned, dt, p, rate_max):
    """Open-loop flight from brake *commands* through the actuator model.

    At each step: brakes ← ``actuator_step``(brakes, command_k), then (δ_s, δ_a) from
    ``brake_mix`` and one ``step`` with the wind of that step.

    Parameters
    ----------
    x0 : ndarray (12,)
        Initial state.
    brakes0 : ndarray (2,)
        Initial [δ_l, δ_r].
    commands : ndarray (n, 2)
        Commanded [δ_l, δ_r] for each step.
    wind_ned : ndarray (n, 3)
        Wind (w_n, w_e, w_d) for each step, m/s.
    dt : float
        Step, s.
    p : ndarray (N_PARAMS,)
        Parameter array.
    rate_max : float
        Brake slew-rate limit, 1/s.

    Returns
    -------
    xs : ndarray (n + 1, 12)
        States at t = 0, dt, …, n·dt.
    brakes : ndarray (n + 1, 2)
        Deflections [δ_l, δ_r]; row k + 1 is the value applied over step k.
    """
    n = commands.shape[0]
    xs = np.empty((n + 1, N_STATES))
    br = np.empty((n + 1, 2))
    xs[0] = x0
    br[0] = brakes0
    x = x0.copy()
    b = brakes0.copy()
    u = np.zeros(N_INPUTS)
    for k in range(n):
        b = actuator_step(b, commands[k], dt, rate_max)
        ds, da = brake_mix(b[0], b[1])
        u[U_DS] = ds
        u[U_DA] = da
        u[U_WN] = wind_ned[k, 0]
        u[U_WE] = wind_ned[k, 1]
        u[U_WD] = wind_ned[k, 2]
        x = step(x, u, dt, p)
        xs[k + 1] = x
        br[k + 1] = b
    return xs, br


# --- diagnostics (not used by the integrator) --------------------------------------
def air_frame_energy(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> float:
    """Mechanical energy seen from the air mass (steady horizontal wind), J.

    E = ½ m |v_a|² + ½ ωᵀJω + ½ v_Mᵀ A_m v_M + ½ ωᵀ A_i ω − m g d, with v_a = v − w_b
    (for still air, the ordinary energy).  The fluid's kinetic energy is included, so the
    apparent-mass (Kirchhoff) loads are conservative and dE/dt = ``dissipated_power``.

    Parameters
    ----------
    x : ndarray (12,)
    u : ndarray (5,)
        Input (only the wind is used; it must be constant and horizontal).
    p : ndarray (N_PARAMS,)
    """
    _fa, _ma, _fp, vm, _vp, wb = _loads(x, u, p)
    va = np.array([x[X_U] - wb[0], x[X_V] - wb[1], x[X_W] - wb[2]])
    om = x[X_P:X_R + 1]
    jm = np.array([[p[P_J11], 0.0, p[P_J13]], [0.0, p[P_J22], 0.0], [p[P_J13], 0.0, p[P_J33]]])
    am = p[P_AM:P_AM + 9].reshape(3, 3)
    ai = p[P_AI:P_AI + 9].reshape(3, 3)
    vm = np.array(vm)
    return float(0.5 * p[P_MASS] * va @ va + 0.5 * om @ jm @ om + 0.5 * vm @ am @ vm
                 + 0.5 * om @ ai @ om - p[P_MASS] * p[P_G] * x[X_D])


def dissipated_power(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> float:
    """Power of the aerodynamic and payload-drag loads in the air frame, W (≤ 0 normally).

    P = F_A · v_M + M_A · ω + F_P · v_P, velocities relative to the air.

    Parameters
    ----------
    x : ndarray (12,)
    u : ndarray (5,)
    p : ndarray (N_PARAMS,)
    """
    fa, ma, fp, vm, vp, _wb = _loads(x, u, p)
    om = x[X_P:X_R + 1]
    return float(np.dot(fa, vm) + np.dot(ma, om) + np.dot(fp, vp))


def loads(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> dict:
    """Air-relative loads in body axes (diagnostics and tests).

    Returns
    -------
    dict
        ``canopy_force_n``, ``canopy_moment_nm`` (about r_A), ``payload_force_n``,
        ``canopy_air_velocity_mps``, ``payload_air_velocity_mps``, ``wind_body_mps``:
        each an ndarray (3,).
    """
    fa, ma, fp, vm, vp, wb = _loads(x, u, p)
    return {"canopy_force_n": np.array(fa), "canopy_moment_nm": np.array(ma),
            "payload_force_n": np.array(fp), "canopy_air_velocity_mps": np.array(vm),
            "payload_air_velocity_mps": np.array(vp), "wind_body_mps": np.array(wb)}


def heading_rate(x: np.ndarray) -> np.ndarray:
    """ψ̇ = (q sin φ + r cos φ)/cos θ for one state (12,) or many (n, 12), rad/s."""
    x = np.asarray(x, dtype=float)
    phi, th = x[..., X_PHI], x[..., X_THETA]
    return (x[..., X_Q] * np.sin(phi) + x[..., X_R] * np.cos(phi)) / np.cos(th)


def ned_velocity(x: np.ndarray) -> np.ndarray:
    """Inertial CG velocity in NED, m/s, for one state (12,) or many (n, 12) → (..., 3)."""
    x = np.asarray(x, dtype=float)
    phi, th, psi = x[..., X_PHI], x[..., X_THETA], x[..., X_PSI]
    u, v, w = x[..., X_U], x[..., X_V], x[..., X_W]
    cph, sph, cth, sth, cps, sps = (np.cos(phi), np.sin(phi), np.cos(th), np.sin(th),
                                    np.cos(psi), np.sin(psi))
    vn = cth * cps * u + (sph * sth * cps - cph * sps) * v + (cph * sth * cps + sph * sps) * w
    ve = cth * sps * u + (sph * sth * sps + cph * cps) * v + (cph * sth * sps - sph * cps) * w
    vd = -sth * u + sph * cth * v + cph * cth * w
    return np.stack([vn, ve, vd], axis=-1)


def ned_velocity_tuple(x) -> tuple[float, float, float]:
    """:func:`ned_velocity` of one state (12,) as three floats, m/s (the per-step path of
    the closed loop: no array temporaries).  The same operations in the same order, so
    the values are bit-identical to :func:`ned_velocity`'s where ``math.cos``/``math.sin``
    are numpy's (checked by tests/test_sixdof.py)."""
    phi, th, psi = float(x[X_PHI]), float(x[X_THETA]), float(x[X_PSI])
    u, v, w = float(x[X_U]), float(x[X_V]), float(x[X_W])
    cph, sph, cth, sth, cps, sps = (math.cos(phi), math.sin(phi), math.cos(th), math.sin(th),
                                    math.cos(psi), math.sin(psi))
    vn = cth * cps * u + (sph * sth * cps - cph * sps) * v + (cph * sth * cps + sph * sps) * w
    ve = cth * sps * u + (sph * sth * sps + cph * cps) * v + (cph * sth * sps - sph * cps) * w
    vd = -sth * u + sph * cth * v + cph * cth * w
    return vn, ve, vd
