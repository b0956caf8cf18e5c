"""Compiled candidate-path evaluation and cost (Fowler & Rogers 2014, Sec. II.B, Eqs. 6-11).

One call of :func:`evaluate_chain` turns a decision vector into control points, samples
each cubic at ``N`` points equally spaced in arc length, solves the wind triangle on
every segment (crab angle, heading, ground speed), integrates the kinematic model
(Eq. 6-7) along the path and the straight final approach, checks terrain clearance of
every sample at its predicted altitude, and returns the cost of Eq. 9/11 with the two
constraint values.  The same call fills the sampled path (t, north, east, altitude,
heading), so the plan that is returned is exactly the one that was checked.

Everything is in SI units (m, s, rad) in the local (north, east) frame; altitude up
above the target's ground level.

Turn-dependent speeds (``turn_polar`` on, ``PlannerConfig.turn_dependent_speed``): the
path's geometry, headings and yaw-rate constraints are those of the constant-airspeed
model (V_ss), but each segment is then flown at the steady-turn airspeed and sink of
the 6DOF plant, V_h(ψ̇) = V_ss + a1|ψ̇| + a2 ψ̇² and V_z(ψ̇) = V_z + b1|ψ̇| + b2 ψ̇²
(|ψ̇| clipped at ψ̇_max; ``vehicle.identify``).  The yaw rate ψ̇ of a segment on a fixed
ground track depends on the speed it is flown at: with ψ̇_ss and V_g,ss the constant-
airspeed values, ψ̇ = ψ̇_ss V_g(V_h(ψ̇)) / V_g,ss (the heading change is fixed by the
track, the time scales with 1/V_g), solved by two fixed-point steps (in still air the
map's slope is ψ̇_ss |dV_h/dψ̇| / V_ss ≤ 0.31 for the reference vehicle up to ψ̇_max; it
is larger into a headwind, where V_g is more sensitive to V_h).  The segment time is then
seg / V_g(V_h(ψ̇)) and the altitude lost V_z(ψ̇) times it, which replaces the V_z Δt +
k_yr Δψ of Eq. 7.  Final-approach segments keep the constant-airspeed time (their
ground speed comes from the problem, and they are straight but for the FAP corner) and
lose V_z(ψ̇) per second.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic

from ..environment.terrain import bilinear_height

# indices of the ``out`` vector
OUT_COST = 0
OUT_ZMISS = 1
OUT_MAX_RATE = 2
OUT_MIN_MARGIN = 3
OUT_MIN_CLEARANCE = 4
OUT_ROWS = 5
OUT_WIND_INFEASIBLE = 6
OUT_Z_FINAL = 7
OUT_SIZE = 8
"""Length of the fixed part of ``out``; an ``out`` of OUT_SIZE + nc·RATE_GROUPS also
receives the maximum yaw rate of each group (see :data:`RATE_GROUPS`)."""
RATE_GROUPS = 3
"""Yaw-rate groups per curve: each curve's samples in thirds (the final approach joins
the last group).  The optimiser gets one constraint per group instead of one on the
overall maximum, so its linear models see which part of the path turns too fast — a
single max switches between distant samples from one point to the next, and COBYLA's
linear model of it is poor.  Measured with ``make bench-plan`` (valid Bézier plans on
the 300 paper-like states): one constraint 88.7 %, 1 group per curve 96.3 %, 2: 97.0 %,
3: 98.0 %, 4 and 6: 98.0 %."""

# columns of the path table
COL_T = 0
COL_N = 1
COL_E = 2
COL_Z = 3
COL_PSI = 4

FINE_FACTOR = 2
"""Fine τ samples per output sample used for the arc-length table."""


@nb.njit(cache=True, inline="always")
def _norm(a, b):
    """√(a² + b²) without hypot's overflow guard (lengths here are far from overflow)."""
    return math.sqrt(a * a + b * b)


@nb.njit(cache=True, inline="always")
def _air_velocity(gn, ge, w_n, w_e, v_air):
    """Air velocity (north, east) that holds ground course unit vector (gn, ge), the
    ground speed and whether the course can be flown (see :func:`wind_triangle`); when
    it cannot, the air velocity along the course is returned."""
    w_par = w_n * gn + w_e * ge
    w_perp = -w_n * ge + w_e * gn  # wind along n̂ = (−ge, gn), the normal of the course
    if abs(w_perp) >= v_air:
        return v_air * gn, v_air * ge, 0.0, False
    a_par = math.sqrt(v_air * v_air - w_perp * w_perp)
    vg = a_par + w_par
    return vg * gn - w_n, vg * ge - w_e, vg, vg > 1e-6


@nb.njit(cache=True)
def wind_triangle(gn, ge, w_n, w_e, v_air):
    """Heading and ground speed that hold ground course unit vector (gn, ge).

    Fowler & Rogers Fig. 4.  With crosswind w⊥ = w·n̂ and along-track wind w∥ = w·ĝ,
    the air velocity is a = V_g ĝ − w, so a⊥ = −w⊥, a∥ = √(V² − w⊥²) and
    V_g = a∥ + w∥.

    Returns
    -------
    heading : float
        Yaw ψ (rad, clockwise from north) = course + crab angle.
    ground_speed : float
        m/s; ≤ 0 when the course cannot be flown.
    feasible : bool
        False when |w⊥| ≥ V or V_g ≤ 0.
    """
    an, ae, vg, ok = _air_velocity(gn, ge, w_n, w_e, v_air)
    return math.atan2(ae, an), vg, ok


@nb.njit(cache=True, inline="always")
def _angle_between(an, ae, bn, be, v_air):
    """|angle| (rad) between two air velocities of magnitude ``v_air``: 2 asin(c / 2V)
    with c the chord (:func:`_chord_angle` of x = c/V)."""
    return _chord_angle(_norm(an - bn, ae - be) / v_air)


@nb.njit(cache=True, inline="always")
def _chord_angle(x):
    """2 asin(x / 2), x the chord between two air velocities over their magnitude; its
    series x + x³/24 + 3x⁵/640 (error < 2e-7 rad for x < 0.3) avoids the arcsine on
    the small steps of the fine grid."""
    if x < 0.3:
        x2 = x * x
        return x * (1.0 + x2 * (1.0 / 24.0 + x2 * (3.0 / 640.0)))
    return 2.0 * math.asin(min(0.5 * x, 1.0))


@nb.njit(cache=True)
def _chords(a_n, a_e, m, v_air, x_o):
    """x_o[j] = |a_j − a_(j−1)| / v_air for 1 ≤ j < m (the argument of
    :func:`_chord_angle` between successive air velocities; a loop to vectorise)."""
    for j in range(1, m):
        x_o[j] = _norm(a_n[j] - a_n[j - 1], a_e[j] - a_e[j - 1]) / v_air


@nb.njit(cache=True, inline="always")
def _curve_points(x, i, nc, p0n, p0e, t0n, t0e, fn, fe, dwn, dwe):
    """Control points P1, P2, P3 of curve ``i`` and its end tangent, from the decision
    vector ``x`` (m, rad), the curve's start P0 = (p0n, p0e) and start tangent (t0n, t0e):
    P3 and its tangent are ``x``'s for an inner junction, the FAP (fn, fe) and the
    into-wind direction −(dwn, dwe) for the last curve (Fowler & Rogers Sec. II.B).
    Returns (c1n, c1e, c2n, c2e, p3n, p3e, t3n, t3e)."""
    if i < nc - 1:
        base = 2 * nc + 3 * i
        p3n = x[base]
        p3e = x[base + 1]
        t3n = math.cos(x[base + 2])
        t3e = math.sin(x[base + 2])
    else:
        p3n, p3e = fn, fe
        t3n, t3e = -dwn, -dwe
    d_a = x[2 * i]
    d_b = x[2 * i + 1]
    return (p0n + d_a * t0n, p0e + d_a * t0e, p3n - d_b * t3n, p3e - d_b * t3e,
            p3n, p3e, t3n, t3e)


@nb.njit(cache=True)
def _control_points(x, nc, sn, se, cun, cue, fn, fe, dwn, dwe):
    cps = np.empty((nc, 4, 2))
    p0n, p0e, t0n, t0e = sn, se, cun, cue
    for i in range(nc):
        c1n, c1e, c2n, c2e, p3n, p3e, t3n, t3e = _curve_points(
            x, i, nc, p0n, p0e, t0n, t0e, fn, fe, dwn, dwe)
        cps[i, 0, 0] = p0n
        cps[i, 0, 1] = p0e
        cps[i, 1, 0] = c1n
        cps[i, 1, 1] = c1e
        cps[i, 2, 0] = c2n
        cps[i, 2, 1] = c2e
        cps[i, 3, 0] = p3n
        cps[i, 3, 1] = p3e
        p0n, p0e, t0n, t0e = p3n, p3e, t3n, t3e
    return cps


@nb.njit(cache=True, inline="always")
def _bern(t):
    """The cubic Bernstein weights (s³, 3s²t, 3st², t³) at ``t``, s = 1 − t.  The fine
    grid's table (:func:`_fine_table`) and every other point of a curve (:func:`_bez_c`)
    take them from here, so the weights of a τ are the same bits either way."""
    s = 1.0 - t
    return s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t


@nb.njit(cache=True, inline="always")
def _bez_c(c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, t):
    """The point at ``t`` of the cubic with control points (c0n, c0e) … (c3n, c3e), m."""
    b0, b1, b2, b3 = _bern(t)
    n = b0 * c0n + b1 * c1n + b2 * c2n + b3 * c3n
    e = b0 * c0e + b1 * c1e + b2 * c2e + b3 * c3e
    return n, e


@nb.njit(cache=True)
def work_size(nc, n_per, n_fa):
    """Length of the ``work`` scratch of :func:`evaluate_chain` (float64): the fine grid
    size, 14 tables of the fine grid (τ_k and its four Bernstein weights, kept between
    calls; arc length, points, and per segment length, air velocity, time step,
    flyable and the chord to the previous segment's air velocity), then 8 of the path
    rows (:func:`path_rows`: points, then per segment the same six)."""
    return 1 + 14 * FINE_FACTOR * n_per + 8 * (nc * (n_per - 1) + n_fa)


@nb.njit(cache=True)
def _fine_table(work, n_fine):
    """Fill ``work``'s fine-grid tables: τ_k = k / (n_fine − 1) and the Bernstein
    weights of each (:func:`_bern`); ``work[0] = n_fine``."""
    for k in range(n_fine):
        t = k / (n_fine - 1.0)
        b0, b1, b2, b3 = _bern(t)
        work[1 + k] = t
        work[1 + n_fine + k] = b0
        work[1 + 2 * n_fine + k] = b1
        work[1 + 3 * n_fine + k] = b2
        work[1 + 4 * n_fine + k] = b3
    work[0] = n_fine


@nb.njit(cache=True, error_model="numpy")
def _segments(q_n, q_e, m, w_n, w_e, v_air, seg_o, an_o, ae_o, dt_o, ok_o):
    """Length, air velocity and time step of segments j → j+1 of the points (q_n, q_e),
    j < m: :func:`_air_velocity` and ``seg / V_g`` (V_g = 0.1 m/s where the course
    cannot be flown, ``ok_o[j] = 0``), written branch-free so that the compiler can
    vectorise the loop.  The selects keep, lane by lane, what the branches of
    ``_air_velocity`` return; a lane's discarded side may divide by zero or take the
    root of a negative number (hence numpy's error model), and the caller discards
    the lanes of segments too short to have a direction."""
    for j in range(m):
        dn = q_n[j + 1] - q_n[j]
        de = q_e[j + 1] - q_e[j]
        seg = math.sqrt(dn * dn + de * de)
        gn = dn / seg
        ge = de / seg
        w_par = w_n * gn + w_e * ge
        w_perp = -w_n * ge + w_e * gn
        cross_ok = not (abs(w_perp) >= v_air)
        vg = math.sqrt(v_air * v_air - w_perp * w_perp) + w_par
        ok = cross_ok and vg > 1e-6
        seg_o[j] = seg
        an_o[j] = vg * gn - w_n if cross_ok else v_air * gn
        ae_o[j] = vg * ge - w_e if cross_ok else v_air * ge
        dt_o[j] = seg / (vg if ok else 0.1)
        ok_o[j] = 1.0 if ok else 0.0


@nb.njit(cache=True, inline="always")
def _col(work, offset, c, n):
    """Table ``c`` (length ``n``) of the scratch tables that start at ``work[offset]``."""
    return work[offset + c * n:offset + (c + 1) * n]


@nb.njit(cache=True, inline="always")
def _group(k, n):
    """min(k · RATE_GROUPS // n, RATE_GROUPS − 1) for 0 ≤ k, 0 < n, without an integer
    division: the largest g < RATE_GROUPS with g · n ≤ k · RATE_GROUPS."""
    g = 0
    m = k * RATE_GROUPS
    for q in range(1, RATE_GROUPS):
        if m >= q * n:
            g = q
    return g


@nb.njit(cache=True)
def control_points(x, nc, start, course_unit, fap, downwind_unit):
    """Control points ``(nc, 4, 2)`` of decision vector ``x`` (see geometry.bezier)."""
    return _control_points(x, nc, start[0], start[1], course_unit[0], course_unit[1],
                           fap[0], fap[1], downwind_unit[0], downwind_unit[1])


# rows of the ``geo`` argument of evaluate_packed
G_START, G_COURSE, G_FAP, G_DOWN, G_TARGET, G_WIND = 0, 1, 2, 3, 4, 5
# entries of the ``scal`` argument of evaluate_packed
(S_V, S_VZ, S_KYR, S_Z0, S_PSI0, S_FA_SPEED, S_FA_HEADING, S_BUFFER, S_ZR, S_KM, S_KCP,
 S_HN0, S_HE0, S_HDN, S_HDE, S_HEADINGS, S_TURN, S_VH1, S_VH2, S_VZ1, S_VZ2,
 S_RATE_CAP, S_DOWN_MAX) = range(23)
N_SCAL = 23
"""S_TURN > 0 switches the turn-dependent speeds on; S_VH1, S_VH2, S_VZ1, S_VZ2 are the
turn polar's a1, a2, b1, b2 and S_RATE_CAP the |ψ̇| it is clipped at (rad/s).
S_DOWN_MAX > 0: the curves may run at most this far downwind of the FAP (or of the
start, when it is farther), m; the excess joins the clearance constraint
(``OUT_MIN_MARGIN``; ``PlannerConfig.downwind_excursion_gain``)."""


@nb.njit(cache=True)
def evaluate_packed(x, nc, n_per, n_fa, geo, scal, heights, path, out, work=None):
    """:func:`evaluate_chain` with its arguments packed in two arrays (one cheap dispatch
    per evaluation from the optimiser's callback): ``geo`` (6, 2) rows G_*, ``scal``
    (N_SCAL,) entries S_*; ``work`` its scratch (optional, see :func:`work_size`)."""
    cost = evaluate_chain(x, nc, n_per, geo[G_START], geo[G_COURSE], geo[G_FAP],
                          geo[G_DOWN], geo[G_TARGET], geo[G_WIND], scal[S_V], scal[S_VZ],
                          scal[S_KYR], scal[S_Z0], scal[S_PSI0], scal[S_FA_SPEED],
                          scal[S_FA_HEADING], n_fa, heights, scal[S_HN0], scal[S_HE0],
                          scal[S_HDN], scal[S_HDE], scal[S_BUFFER], scal[S_ZR], scal[S_KM],
                          scal[S_KCP], path, out, scal[S_HEADINGS] > 0.0, scal[S_TURN] > 0.0,
                          scal[S_VH1], scal[S_VH2], scal[S_VZ1], scal[S_VZ2], scal[S_RATE_CAP],
                          work)
    if scal[S_DOWN_MAX] > 0.0:
        b = downwind_bound_margin(nc, n_per, geo, scal, path)
        if b < out[OUT_MIN_MARGIN]:
            out[OUT_MIN_MARGIN] = b
    return cost


@nb.njit(cache=True)
def downwind_bound_margin(nc, n_per, geo, scal, path):
    """How far inside the downwind bound (``S_DOWN_MAX``) the curves of ``path`` stay, m
    (negative: beyond it).  The bound is D downwind of the FAP, or 1 m past the start
    when the start lies farther downwind."""
    fap = geo[G_FAP]
    dn, de = geo[G_DOWN, 0], geo[G_DOWN, 1]
    allowed = max(scal[S_DOWN_MAX], (geo[G_START, 0] - fap[0]) * dn
                  + (geo[G_START, 1] - fap[1]) * de + 1.0)
    e_max = -1e30
    for k in range(nc * (n_per - 1) + 1):
        e = (path[k, COL_N] - fap[0]) * dn + (path[k, COL_E] - fap[1]) * de
        if e > e_max:
            e_max = e
    return allowed - e_max


@nb.njit(cache=True, inline="always")
def _polar(r, v0, c1, c2, r_cap):
    """v0 + c1 a + c2 a², a = min(|r|, r_cap): the turn polar's speed at yaw rate r."""
    a = min(abs(r), r_cap)
    return v0 + a * (c1 + a * c2)


@nb.njit(cache=True)
def _fine_curve(i, c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, n_fine, b0_f, b1_f, b2_f, b3_f,
                q_n, q_e, seg_f, fa_n, fa_e, fdt, fok, fx, s_fine, w_n, w_e, v_air, grouped,
                out, wind_bad, fine_rate, f_an, f_ae, f_dt):
    """Curve ``i`` (control points c0..c3, m) on the fine grid of :func:`evaluate_chain`:
    the fine points, each fine segment's length, air velocity and time step (the
    segments are independent: :func:`_segments` can vectorise), the arc-length table
    ``s_fine`` (m), and the yaw rates from one segment to the next (rad/s; the running
    maximum ``fine_rate`` and, when ``grouped``, the per-group maxima in ``out``).  A
    cusp or a tight loop between two of the N arc-length samples cannot hide from the
    constraint this way.  (f_an, f_ae, f_dt): the previous fine segment's air velocity
    (m/s) and time step (s), carried from curve to curve.  Returns the updated
    (wind_bad, fine_rate, f_an, f_ae, f_dt)."""
    for k in range(n_fine):
        q_n[k] = b0_f[k] * c0n + b1_f[k] * c1n + b2_f[k] * c2n + b3_f[k] * c3n
        q_e[k] = b0_f[k] * c0e + b1_f[k] * c1e + b2_f[k] * c2e + b3_f[k] * c3e
    _segments(q_n, q_e, n_fine - 1, w_n, w_e, v_air, seg_f, fa_n, fa_e, fdt, fok)
    _chords(fa_n, fa_e, n_fine - 1, v_air, fx)
    s_fine[0] = 0.0
    j_prev = -2  # the segment (k − 1) whose air velocity is (f_an, f_ae), if any
    for k in range(1, n_fine):
        seg = seg_f[k - 1]
        s_fine[k] = s_fine[k - 1] + seg
        if not seg > 1e-9:
            continue  # no direction: no yaw rate, the previous air velocity holds
        if fok[k - 1] == 0.0:
            wind_bad += 1.0
        an_k = fa_n[k - 1]
        ae_k = fa_e[k - 1]
        dt_k = fdt[k - 1]
        if j_prev == k - 2:  # the previous segment: its chord is in the table
            dpsi = _chord_angle(fx[k - 1])
        else:
            dpsi = _angle_between(an_k, ae_k, f_an, f_ae, v_air)
        j_prev = k - 1
        half = 0.5 * (dt_k + f_dt)
        if dpsi > 1e-12:
            rate = dpsi / half if half > 1e-12 else 1e3
            if rate > fine_rate:
                fine_rate = rate
            if grouped:
                g = OUT_SIZE + i * RATE_GROUPS + _group(k, n_fine)
                if rate > out[g]:
                    out[g] = rate
        f_an = an_k
        f_ae = ae_k
        f_dt = dt_k
    return wind_bad, fine_rate, f_an, f_ae, f_dt


@nb.njit(cache=True)
def _resample_curve(i, c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, n_per, n_fine, s_fine,
                    tau_fine, path, r_n, r_e, row):
    """The N samples of curve ``i`` equally spaced in arc length (by the fine grid's
    arc-length table ``s_fine`` over its parameters ``tau_fine``), written to ``path``
    (north, east) and to ``r_n``/``r_e`` from row ``row`` on; curve i > 0 skips its first
    sample (the previous curve's last).  Returns the next row."""
    total = s_fine[n_fine - 1]
    j0 = 0 if i == 0 else 1
    kk = 0
    for j in range(j0, n_per):
        target_s = total * j / (n_per - 1.0)
        while kk < n_fine - 2 and s_fine[kk + 1] < target_s:
            kk += 1
        ds = s_fine[kk + 1] - s_fine[kk]
        if ds > 0.0:
            f = (target_s - s_fine[kk]) / ds
        else:
            f = 0.0
        if f > 1.0:
            f = 1.0
        t = tau_fine[kk] + f * (tau_fine[kk + 1] - tau_fine[kk])
        qn, qe = _bez_c(c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, t)
        path[row, COL_N] = qn
        path[row, COL_E] = qe
        r_n[row] = qn
        r_e[row] = qe
        row += 1
    return row


@nb.njit(cache=True)
def _final_rows(fap, target, n_fa, path, r_n, r_e, row):
    """The straight final approach FAP → target in ``n_fa`` samples (the FAP's row is
    already written): rows ``row`` on of ``path`` (north, east) and ``r_n``/``r_e``.
    Returns the next row."""
    for j in range(1, n_fa):
        f = j / (n_fa - 1.0)
        qn = fap[0] + f * (target[0] - fap[0])
        qe = fap[1] + f * (target[1] - fap[1])
        path[row, COL_N] = qn
        path[row, COL_E] = qe
        r_n[row] = qn
        r_e[row] = qe
        row += 1
    return row


@nb.njit(cache=True)
def _air_and_times(r_n, r_e, n_rows, n_curve_rows, w_n, w_e, v_air, fa_speed, fa_heading,
                   course_unit, seg_r, air_n, air_e, dt_r, ok_r, x_r, path, wind_bad):
    """The air velocity (m/s) and the constant-airspeed time (s, ``path``'s time column)
    of every path segment, the final approach's at ``fa_speed`` along ``fa_heading``;
    a zero-length segment keeps the previous air velocity.  Fills ``air_n``/``air_e`` and
    the chord table ``x_r`` (:func:`_chords`); returns ``wind_bad`` plus the segments
    the wind makes infeasible."""
    t_acc = 0.0
    path[0, COL_T] = 0.0
    fa_an = v_air * math.cos(fa_heading)
    fa_ae = v_air * math.sin(fa_heading)
    _segments(r_n, r_e, n_rows - 1, w_n, w_e, v_air, seg_r, air_n, air_e, dt_r, ok_r)
    for k in range(n_rows - 1):
        seg = seg_r[k]
        if k >= n_curve_rows - 1:
            an, ae = fa_an, fa_ae
            dt = seg / fa_speed
        elif seg < 1e-9:
            if k > 0:
                an, ae = air_n[k - 1], air_e[k - 1]
            else:  # heading along the ground course
                an, ae = v_air * course_unit[0], v_air * course_unit[1]
            dt = 0.0
        else:
            an, ae = air_n[k], air_e[k]
            if ok_r[k] == 0.0:
                wind_bad += 1.0
            dt = dt_r[k]
        air_n[k] = an
        air_e[k] = ae
        t_acc += dt
        path[k + 1, COL_T] = t_acc
    air_n[n_rows - 1] = fa_an
    air_e[n_rows - 1] = fa_ae
    _chords(air_n, air_e, n_rows - 1, v_air, x_r)
    return wind_bad


@nb.njit(cache=True)
def _yaw_and_altitude(n_rows, n_curve_rows, nc, n_per, air_n, air_e, x_r, path, out,
                      grouped, psi0, v_air, v_z, k_yr, z0, w_n, w_e, turn_polar, vh1, vh2,
                      vz1, vz2, rate_cap):
    """Yaw rates (step 4 of Sec. II.B; rad/s) and altitudes (Eq. 6, or the turn polar's
    speeds and sinks with ``turn_polar``; m) along the path: writes ``path``'s altitude
    column (and, with the polar, its time column), the per-group maxima in ``out`` when
    ``grouped``; returns the largest yaw rate.  |Δψ| is the angle between successive air
    velocities (all of magnitude V): the chord table ``x_r``, and for the first row the
    turn from the current yaw ``psi0`` (rad)."""
    max_rate = 0.0
    z = z0
    path[0, COL_Z] = z0
    psi0_n = v_air * math.cos(psi0)
    psi0_e = v_air * math.sin(psi0)
    t_ss_k = 0.0  # constant-airspeed time of row k (path[k, COL_T] before any rewrite)
    dt_prev_ss = 0.0
    t_turn = 0.0
    ci = 0  # curve of row k, k // (n_per - 1) (below the final approach)
    kl = -1  # row k's index in curve ci, k - ci (n_per - 1)
    for k in range(n_rows - 1):
        kl += 1
        if kl == n_per - 1:
            kl = 0
            ci += 1
        t_ss_next = path[k + 1, COL_T]
        dt_k = t_ss_next - t_ss_k
        turn = 0.0
        if k == 0:
            dpsi = _angle_between(air_n[0], air_e[0], psi0_n, psi0_e, v_air)
            rate = 0.0
            if dpsi > 1e-9:
                rate = dpsi / (0.5 * dt_k) if dt_k > 1e-9 else 1e3
                if rate > max_rate:
                    max_rate = rate
            turn = dpsi
            if grouped and rate > out[OUT_SIZE]:
                out[OUT_SIZE] = rate
        else:
            dpsi = _chord_angle(x_r[k])  # _angle_between(air k, air k − 1)
            dt_half = 0.5 * (dt_prev_ss + dt_k)
            if dt_half > 1e-9:
                rate = dpsi / dt_half
            elif dpsi > 1e-9:
                rate = 1e3
            else:
                rate = 0.0
            if rate > max_rate:
                max_rate = rate
            if grouped:
                if k >= n_curve_rows - 1:
                    g = OUT_SIZE + nc * RATE_GROUPS - 1
                else:
                    g = OUT_SIZE + ci * RATE_GROUPS + _group(kl, n_per - 1)
                if rate > out[g]:
                    out[g] = rate
            turn = dpsi
        if turn_polar:
            dt_new = dt_k
            r_k = rate
            if k < n_curve_rows - 1 and rate > 0.0 and dt_k > 0.0:
                dn = path[k + 1, COL_N] - path[k, COL_N]
                de = path[k + 1, COL_E] - path[k, COL_E]
                seg = _norm(dn, de)
                gn = dn / seg
                ge = de / seg
                vg_ss = seg / dt_k
                for _it in range(2):
                    _an, _ae, vg, ok = _air_velocity(gn, ge, w_n, w_e,
                                                     _polar(r_k, v_air, vh1, vh2, rate_cap))
                    if not ok:
                        vg = 0.1
                    r_k = rate * vg / vg_ss
                dt_new = seg / vg
            t_turn += dt_new
            path[k + 1, COL_T] = t_turn
            z = z - _polar(r_k, v_z, vz1, vz2, rate_cap) * dt_new
        else:
            z = z - v_z * dt_k - k_yr * turn
        path[k + 1, COL_Z] = z
        dt_prev_ss = dt_k
        t_ss_k = t_ss_next
    return max_rate


@nb.njit(cache=True)
def _clearance(path, n_rows, n_curve_rows, heights, h_n0, h_e0, h_dn, h_de, buffer_m, z_r):
    """Terrain clearance of every sample at its predicted altitude (m): the least margin
    over the required min(buffer, z/2) − z_r, and the least clearance of the curve
    samples (−1e3 off the terrain grid)."""
    min_margin = 1e30
    min_clear = 1e30
    for k in range(n_rows - 1):
        zk = path[k, COL_Z]
        h = bilinear_height(heights, h_n0, h_e0, h_dn, h_de, path[k, COL_N], path[k, COL_E])
        if math.isnan(h):
            margin = -1e3
            c = -1e3
        else:
            c = zk - h
            req = min(buffer_m, 0.5 * max(zk, 0.0)) - z_r
            margin = c - req
        if margin < min_margin:
            min_margin = margin
        if k < n_curve_rows and c < min_clear:
            min_clear = c
    return min_margin, min_clear


@nb.njit(cache=True)
def evaluate_chain(x, nc, n_per, start, course_unit, fap, downwind_unit, target, wind,
                   v_air, v_z, k_yr, z0, psi0, fa_speed, fa_heading, n_fa,
                   heights, h_n0, h_e0, h_dn, h_de, buffer_m, z_r, k_m, k_cp, path, out,
                   headings=True, turn_polar=False, vh1=0.0, vh2=0.0, vz1=0.0, vz2=0.0,
                   rate_cap=1.0, work=None):
    """Evaluate one candidate chain (Eqs. 6-11); fills ``path`` and ``out``.

    Parameters
    ----------
    x : ndarray (5(nc−1)+2,)
        Decision vector (m, rad).
    nc, n_per : int
        Number of curves; samples per curve N.
    start, course_unit, fap, downwind_unit, target, wind : ndarray (2,)
        Current position (m), unit ground course, FAP (m), unit wind direction, target
        (m), planning wind (m/s).
    v_air, v_z, k_yr : float
        V_ss (m/s), V_z (m/s), k_yr (m/rad) of Eq. 6.
    z0 : float
        Current altitude above the target's ground, m.
    psi0 : float
        Current yaw, rad: the change from it to the first segment's yaw counts as a
        yaw rate over half the first interval (and costs altitude through k_yr), so a
        degenerate first control distance cannot hide an instant turn.
    fa_speed, fa_heading : float
        Ground speed (m/s) and heading (rad) on the straight final approach FAP → target.
    n_fa : int
        Samples on the final approach (≥ 2).
    heights, h_n0, h_e0, h_dn, h_de :
        Terrain grid relative to the target's ground (see environment.terrain).
    buffer_m, z_r : float
        Clearance buffer (m); a sample must satisfy z − h ≥ min(buffer, z/2) − z_r so
        that the final metres near the target are judged by the miss, not the buffer.
    k_m, k_cp : float
        Penalty gains of Eq. 11.
    path : ndarray (nc·(n_per−1)+n_fa, 5)
        Output: rows (t_s, north_m, east_m, altitude_m, heading_rad).
    out : ndarray (OUT_SIZE,)
        Output: cost, z_miss, max |ψ̇|, min clearance margin, min clearance of the curve
        samples, rows used, wind-infeasible flag, final altitude.
    headings : bool
        Fill the heading column of ``path`` (the optimiser's evaluations skip it: the
        cost and constraints need only the angles between successive air velocities).
    turn_polar : bool
        Turn-dependent airspeed and sink (module docstring) instead of V_ss and k_yr.
    vh1, vh2, vz1, vz2 : float
        The turn polar's a1, a2 (m/rad, m s/rad²) of V_h(ψ̇) and b1, b2 of V_z(ψ̇).
    rate_cap : float
        |ψ̇| at which the polar is clipped, rad/s.
    work : ndarray (work_size(nc, n_per, n_fa),), optional
        Scratch (float64, zeros or reused from an earlier call): the fine grid's
        Bernstein weights, kept between calls (rebuilt when ``work[0]`` is not the fine
        grid's size), and the per-call tables.  Allocated when omitted.

    Returns
    -------
    float
        The cost J_B (Eq. 9 for one curve, Eq. 11 for several).
    """
    n_fine = FINE_FACTOR * n_per
    if work is None:
        work = np.zeros(work_size(nc, n_per, n_fa))
    elif work.shape[0] < work_size(nc, n_per, n_fa):
        raise ValueError("work is shorter than work_size(nc, n_per, n_fa)")
    if work[0] != n_fine:
        _fine_table(work, n_fine)
    n_rows = nc * (n_per - 1) + n_fa
    o_r = 1 + 14 * n_fine  # the per-row tables follow the 14 of the fine grid
    tau_fine = _col(work, 1, 0, n_fine)  # the fine parameters τ_k = k / (n_fine − 1)
    b0_f = _col(work, 1, 1, n_fine)  # their Bernstein weights
    b1_f = _col(work, 1, 2, n_fine)
    b2_f = _col(work, 1, 3, n_fine)
    b3_f = _col(work, 1, 4, n_fine)
    s_fine = _col(work, 1, 5, n_fine)  # arc length at τ_k
    q_n = _col(work, 1, 6, n_fine)  # the fine points
    q_e = _col(work, 1, 7, n_fine)
    seg_f = _col(work, 1, 8, n_fine)  # fine segment k → k+1 (_segments)
    fa_n = _col(work, 1, 9, n_fine)
    fa_e = _col(work, 1, 10, n_fine)
    fdt = _col(work, 1, 11, n_fine)
    fok = _col(work, 1, 12, n_fine)
    fx = _col(work, 1, 13, n_fine)  # chord from segment k−1's air velocity to k's (_chords)
    r_n = _col(work, o_r, 0, n_rows)  # the path's (north, east), contiguous
    r_e = _col(work, o_r, 1, n_rows)
    seg_r = _col(work, o_r, 2, n_rows)  # path segment k → k+1 (_segments)
    air_n = _col(work, o_r, 3, n_rows)
    air_e = _col(work, o_r, 4, n_rows)
    dt_r = _col(work, o_r, 5, n_rows)
    ok_r = _col(work, o_r, 6, n_rows)
    x_r = _col(work, o_r, 7, n_rows)  # chord from row k−1's air velocity to k's (_chords)
    row = 0
    w_n = wind[0]
    w_e = wind[1]
    wind_bad = 0.0
    # yaw rate on the fine grid: a cusp or a tight loop between two of the N arc-length
    # samples cannot hide from the constraint (the N samples alone under-resolve them)
    fine_rate = 0.0
    grouped = out.shape[0] >= OUT_SIZE + nc * RATE_GROUPS
    if grouped:
        for g in range(nc * RATE_GROUPS):
            out[OUT_SIZE + g] = 0.0
    f_an = v_air * math.cos(psi0)  # air velocity of the previous fine segment
    f_ae = v_air * math.sin(psi0)
    f_dt = 0.0
    # control points of curve i (_curve_points, as _control_points computes them)
    p0n, p0e, t0n, t0e = start[0], start[1], course_unit[0], course_unit[1]
    for i in range(nc):
        c1n, c1e, c2n, c2e, p3n, p3e, t3n, t3e = _curve_points(
            x, i, nc, p0n, p0e, t0n, t0e, fap[0], fap[1], downwind_unit[0],
            downwind_unit[1])
        c0n, c0e = p0n, p0e
        c3n, c3e = p3n, p3e
        p0n, p0e, t0n, t0e = p3n, p3e, t3n, t3e
        # the fine points, each fine segment's length, air velocity and time step, the
        # arc-length table, and the yaw rates from one segment to the next
        wind_bad, fine_rate, f_an, f_ae, f_dt = _fine_curve(
            i, c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, n_fine, b0_f, b1_f, b2_f, b3_f,
            q_n, q_e, seg_f, fa_n, fa_e, fdt, fok, fx, s_fine, w_n, w_e, v_air, grouped,
            out, wind_bad, fine_rate, f_an, f_ae, f_dt)
        row = _resample_curve(i, c0n, c0e, c1n, c1e, c2n, c2e, c3n, c3e, n_per, n_fine,
                              s_fine, tau_fine, path, r_n, r_e, row)
    n_curve_rows = row
    # straight final approach FAP -> target (FAP row already present)
    row = _final_rows(fap, target, n_fa, path, r_n, r_e, row)
    n_rows = row

    # air velocity and time step per segment (the heading is its direction)
    wind_bad = _air_and_times(r_n, r_e, n_rows, n_curve_rows, w_n, w_e, v_air, fa_speed,
                              fa_heading, course_unit, seg_r, air_n, air_e, dt_r, ok_r, x_r,
                              path, wind_bad)
    if headings:
        for k in range(n_rows - 1):
            path[k, COL_PSI] = math.atan2(air_e[k], air_n[k])
        path[n_rows - 1, COL_PSI] = fa_heading

    # yaw rates (step 4 of Sec. II.B) and altitude (Eq. 6)
    max_rate = _yaw_and_altitude(n_rows, n_curve_rows, nc, n_per, air_n, air_e, x_r, path,
                                 out, grouped, psi0, v_air, v_z, k_yr, z0, w_n, w_e,
                                 turn_polar, vh1, vh2, vz1, vz2, rate_cap)

    # terrain clearance of every sample at its predicted altitude
    min_margin, min_clear = _clearance(path, n_rows, n_curve_rows, heights, h_n0, h_e0,
                                       h_dn, h_de, buffer_m, z_r)

    z_final = path[n_rows - 1, COL_Z]
    z_miss = abs(z_final)
    cost = z_miss
    for i in range(nc - 1):
        base = 2 * nc + 3 * i
        cost += k_m * _norm(x[base] - target[0], x[base + 1] - target[1])
        cost += k_cp * abs(x[2 * i + 1] - x[2 * i + 2])
    if wind_bad > 0.0:
        cost += 1e3 * wind_bad
    out[OUT_COST] = cost
    out[OUT_ZMISS] = z_miss
    out[OUT_MAX_RATE] = max(max_rate, fine_rate)
    out[OUT_MIN_MARGIN] = min_margin
    out[OUT_MIN_CLEARANCE] = min_clear
    out[OUT_ROWS] = n_rows
    out[OUT_WIND_INFEASIBLE] = wind_bad
    out[OUT_Z_FINAL] = z_final
    return cost


# ------------------------------------------------------- callbacks for NLopt's C API
# (used by foilpath.guidance.native; kept in this file so that numba's cache, which is
# keyed per source file, recompiles them whenever the kernel above changes)
# The callbacks receive one pointer: an int64 array ``hdr`` with sizes and the
# addresses of the arrays they work on.
I_NC, I_NPER, I_NFA, I_NX, I_HROWS, I_HCOLS, I_PROWS = range(7)
I_GEO, I_SCAL, I_HEIGHTS, I_PATH, I_OUT, I_STATE, I_NGROUPS, I_WORK = range(7, 15)
N_HDR = 15
"""``hdr[I_WORK]``: the address of the kernel's ``work`` scratch (:func:`work_size`)."""
# ``state`` (float64): counters, flags and the best point, written by the callbacks
ST_EVALS, ST_BEST_COST, ST_HAVE_BEST, ST_ABS, ST_FTOL_ABS, ST_RATE_LIMIT, ST_HAS_LAST = range(7)
ST_LAST_VALS = 7  # 3 values: cost, c_rate, c_clear
ST_DOWN_HIT = 10  # 1 once the downwind bound set c_clear at a point of the attempt
ST_LAST_X = 11  # nx values, then best_x (nx values)
STOP_SIGNAL = -1.0e300
"""Objective value reported at a point that meets the absolute stop."""
STOPVAL = -1.0e299
"""NLopt ``stopval``: only :data:`STOP_SIGNAL` is below it (costs are ≥ 0)."""


def state_size(nx: int) -> int:
    """Length of the ``state`` array for ``nx`` decision variables."""
    return ST_LAST_X + 2 * nx


@intrinsic
def _f64_ptr(typingctx, addr):
    """Reinterpret an integer address as ``double *`` (for ``numba.carray``)."""
    sig = types.CPointer(types.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


def new_state(nx: int, rate_limit: float, ftol_abs: float) -> np.ndarray:
    """A fresh ``state`` array for one optimiser attempt (see the ST_* layout)."""
    st = np.zeros(state_size(nx))
    st[ST_BEST_COST] = math.inf
    st[ST_FTOL_ABS] = ftol_abs
    st[ST_RATE_LIMIT] = rate_limit
    return st


@nb.njit(cache=True)
def point_values(x, nc, n_per, n_fa, geo, scal, heights, path, out, st, work=None):
    """What the optimiser's callbacks need at ``x``: (cost, c_rate, c_clear).

    The kernel runs once per distinct point (NLopt's COBYLA asks for the objective and
    then the constraints at the same x; the last point is kept in ``st``), the evaluation
    count and the best feasible point are kept in ``st``, and ``st[ST_ABS]`` is set once a
    feasible point misses by less than ``st[ST_FTOL_ABS]``.  Both optimiser routes (the
    compiled callbacks below and the Python wrapper in the planner) call this; ``work``
    is the kernel's scratch (:func:`evaluate_chain`).
    """
    n = x.shape[0]
    same = st[ST_HAS_LAST] > 0.0
    if same:
        for i in range(n):
            if st[ST_LAST_X + i] != x[i]:
                same = False
                break
    if same:
        return st[ST_LAST_VALS], st[ST_LAST_VALS + 1], st[ST_LAST_VALS + 2]
    evaluate_packed(x, nc, n_per, n_fa, geo, scal, heights, path, out, work)
    st[ST_EVALS] += 1.0
    if (scal[S_DOWN_MAX] > 0.0
            and downwind_bound_margin(nc, n_per, geo, scal, path) <= out[OUT_MIN_MARGIN]):
        # the bound set c_clear here (or tied): without it this attempt could differ
        st[ST_DOWN_HIT] = 1.0
    c_rate = out[OUT_MAX_RATE] - st[ST_RATE_LIMIT] + 10.0 * out[OUT_WIND_INFEASIBLE]
    c_clear = -out[OUT_MIN_MARGIN]
    cost = out[OUT_COST]
    for i in range(n):
        st[ST_LAST_X + i] = x[i]
    st[ST_HAS_LAST] = 1.0
    st[ST_LAST_VALS] = cost
    st[ST_LAST_VALS + 1] = c_rate
    st[ST_LAST_VALS + 2] = c_clear
    if c_rate <= 0.0 and c_clear <= 0.0 and cost < st[ST_BEST_COST]:
        st[ST_BEST_COST] = cost
        st[ST_HAVE_BEST] = 1.0
        for i in range(n):
            st[ST_LAST_X + n + i] = x[i]
        if out[OUT_ZMISS] < st[ST_FTOL_ABS]:
            st[ST_ABS] = 1.0
    return cost, c_rate, c_clear


@nb.njit(cache=True)
def point_constraints(out, st, n_groups, c_rate, c_clear, res):
    """Fill NLopt's constraint vector ``res`` for the point just given to
    :func:`point_values` (``out`` holds its kernel outputs): one yaw-rate constraint per
    rate group (or one on the maximum when ``n_groups`` is 0), then terrain clearance."""
    if n_groups == 0:
        res[0] = c_rate
    else:
        bad = 10.0 * out[OUT_WIND_INFEASIBLE]
        for g in range(n_groups):
            res[g] = out[OUT_SIZE + g] - st[ST_RATE_LIMIT] + bad
    res[res.shape[0] - 1] = c_clear


@nb.njit(cache=True)
def _views(hdr_ptr):
    """The arrays behind the callbacks' header pointer (sizes and addresses)."""
    hdr = nb.carray(hdr_ptr, N_HDR)
    nx = hdr[I_NX]
    st = nb.carray(_f64_ptr(hdr[I_STATE]), ST_LAST_X + 2 * nx)
    geo = nb.carray(_f64_ptr(hdr[I_GEO]), (6, 2))
    scal = nb.carray(_f64_ptr(hdr[I_SCAL]), N_SCAL)
    heights = nb.carray(_f64_ptr(hdr[I_HEIGHTS]), (hdr[I_HROWS], hdr[I_HCOLS]))
    path = nb.carray(_f64_ptr(hdr[I_PATH]), (hdr[I_PROWS], 5))
    out = nb.carray(_f64_ptr(hdr[I_OUT]), OUT_SIZE + hdr[I_NGROUPS])
    work = nb.carray(_f64_ptr(hdr[I_WORK]), work_size(hdr[I_NC], hdr[I_NPER], hdr[I_NFA]))
    return hdr, st, geo, scal, heights, path, out, work


_OBJ_SIG = types.float64(types.uint32, types.CPointer(types.float64),
                         types.CPointer(types.float64), types.CPointer(types.int64))
_CON_SIG = types.void(types.uint32, types.CPointer(types.float64), types.uint32,
                      types.CPointer(types.float64), types.CPointer(types.float64),
                      types.CPointer(types.int64))


@nb.cfunc(_OBJ_SIG, cache=True)
def objective_cfunc(n, x, grad, hdr_ptr):
    hdr, st, geo, scal, heights, path, out, work = _views(hdr_ptr)
    cost, _, _ = point_values(nb.carray(x, n), hdr[I_NC], hdr[I_NPER], hdr[I_NFA], geo, scal,
                              heights, path, out, st, work)
    if st[ST_ABS] > 0.0:
        return STOP_SIGNAL
    return cost


@nb.cfunc(_CON_SIG, cache=True)
def constraints_cfunc(m, result, n, x, grad, hdr_ptr):
    hdr, st, geo, scal, heights, path, out, work = _views(hdr_ptr)
    _, c_rate, c_clear = point_values(nb.carray(x, n), hdr[I_NC], hdr[I_NPER], hdr[I_NFA],
                                      geo, scal, heights, path, out, st, work)
    point_constraints(out, st, hdr[I_NGROUPS], c_rate, c_clear, nb.carray(result, m))


def path_rows(nc: int, n_per: int, n_fa: int) -> int:
    """Rows of the path table for ``nc`` curves of ``n_per`` samples and ``n_fa`` on the
    final approach."""
    return nc * (n_per - 1) + 1 + (n_fa - 1)
