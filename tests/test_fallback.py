"""Tests of foilpath.guidance.fallback: altitude margin (Fowler & Rogers 2014, Eq. 12),
the wind-aware Dubins fallback and the circling fallback (Sec. II.D-E).

Kinematic model: Fowler & Rogers Eq. (6), x_dot = W + V (cos psi, sin psi),
z_dot = -V_z - k_yr |psi_dot|, with x = north, y = east (docs/conventions.md).  Closed
forms used as references are derived in the test docstrings."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from foilpath.environment.terrain import Heightfield
from foilpath.geometry.angles import wrap_angle
from foilpath.guidance.fallback import (
    DUBINS_RADIUS_FACTOR,
    altitude_margin,
    circle_fallback,
    dubins_fallback,
    planning_wind,
    required_circle_radius,
    wind_triangle,
)
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.vehicle.parameters import KinematicParams

P = KinematicParams()
CFG = PlannerConfig()
V, VZ, KYR, OM = P.v_ss_mps, P.v_z_mps, P.k_yr_m_per_rad, P.yaw_rate_max_rad_s
TARGET = np.array([0.0, 0.0])


def _simulated_margin(state, target, wind, dt=2e-3):
    """Eq. (12) by brute-force time stepping of Eq. (6): turn at +-psi_dot_max until the
    ground velocity points at the target (cross product of ground velocity and line of
    sight changes sign with positive dot product; the crossing is interpolated linearly
    between steps), then glide straight at |ground velocity|; best of both directions."""

    def cross_dot(n, e, psi):
        vg = (wind[0] + V * math.cos(psi), wind[1] + V * math.sin(psi))
        r = (target[0] - n, target[1] - e)
        return vg[0] * r[1] - vg[1] * r[0], vg[0] * r[0] + vg[1] * r[1], vg, r

    best = -math.inf
    for sigma in (1.0, -1.0):
        x = (state.north_m, state.east_m, state.heading_rad, state.altitude_m)
        prev = None
        for _ in range(int(4 * math.pi / OM / dt)):
            cross, dot, _, _ = cross_dot(*x[:3])
            if prev is not None and prev[0] * cross <= 0.0 and dot > 0.0:
                f = prev[0] / (prev[0] - cross)
                xi = tuple(a + f * (b - a) for a, b in zip(prev[1], x))
                _, _, vg, r = cross_dot(*xi[:3])
                best = max(best, xi[3] - VZ * math.hypot(*r) / math.hypot(*vg))
                break
            prev = (cross, x)
            n, e, psi, z = x
            mid = psi + 0.5 * sigma * OM * dt
            x = (n + (wind[0] + V * math.cos(mid)) * dt, e + (wind[1] + V * math.sin(mid)) * dt,
                 psi + sigma * OM * dt, z - (VZ + KYR * OM) * dt)
    return best


def _check_eq6(plan, wind, tol_v=0.02):
    """Samples obey Eq. (6): finite-difference ground velocity = W + V (cos, sin)(psi_mid)
    within tol_v (m/s), and each interval loses V_z dt + k_yr |d psi| of altitude."""
    p = plan.path
    dt = np.diff(p.t_s)
    keep = dt > 1e-6
    dpsi = wrap_angle(np.diff(p.heading_rad))
    mid = p.heading_rad[:-1] + 0.5 * dpsi
    vn = np.diff(p.north_m) / np.where(keep, dt, 1.0)
    ve = np.diff(p.east_m) / np.where(keep, dt, 1.0)
    err = np.hypot(vn - wind[0] - V * np.cos(mid), ve - wind[1] - V * np.sin(mid))
    assert np.all(err[keep] < tol_v)
    np.testing.assert_allclose(-np.diff(p.altitude_m), VZ * dt + KYR * np.abs(dpsi),
                               rtol=1e-9, atol=1e-9)
    assert np.all(dt >= 0.0)


# ------------------------------------------------------------------ wind handling


@settings(max_examples=100, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 0.99 * V), st.floats(-math.pi, math.pi))
def test_wind_triangle_holds_course(course, wspeed, wdir):
    """Eq. (F1): W + V (cos psi, sin psi) points along the course with length V_g."""
    w = (wspeed * math.cos(wdir), wspeed * math.sin(wdir))
    psi, vg = wind_triangle(course, w, V)
    gn, ge = w[0] + V * math.cos(psi), w[1] + V * math.sin(psi)
    assert float(vg) > 0.0
    assert math.hypot(gn, ge) == pytest.approx(float(vg), rel=1e-9)
    assert abs(wrap_angle(math.atan2(ge, gn) - course)) < 1e-9


def test_wind_triangle_infeasible_is_nan():
    psi, vg = wind_triangle(0.0, (-8.0, 0.0), V)  # headwind above airspeed
    assert np.isnan(psi) and np.isnan(vg)
    psi, vg = wind_triangle(0.0, (0.0, 9.0), V)  # crosswind above airspeed
    assert np.isnan(psi) and np.isnan(vg)


def test_planning_wind_high_wind_rule():
    """Sec. II.E: a wind above V_ss is planned at 0.95 V_ss in the same direction."""
    w, high = planning_wind((3.0, -4.0), P)
    assert not high and np.allclose(w, (3.0, -4.0))
    w, high = planning_wind((6.0, -8.0), P, 0.95)
    assert high
    assert math.hypot(*w) == pytest.approx(0.95 * V, rel=1e-12)
    assert math.atan2(w[1], w[0]) == pytest.approx(math.atan2(-8.0, 6.0), abs=1e-12)
    with pytest.raises(ValueError):
        planning_wind((1.0, 0.0), P, 1.2)


# ------------------------------------------------------------------ altitude margin


@pytest.mark.parametrize("n0,e0,z0", [(-500.0, 0.0, 100.0), (300.0, 400.0, 250.0),
                                      (0.0, -80.0, 20.0)])
def test_margin_straight_in_zero_wind(n0, e0, z0):
    """Heading at the target in still air: no turn, z_mar = z - V_z d / V_ss."""
    st_ = GuidanceState(n0, e0, z0, math.atan2(-e0, -n0))
    d = math.hypot(n0, e0)
    assert altitude_margin(st_, TARGET, (0.0, 0.0), P) == pytest.approx(z0 - VZ * d / V,
                                                                       rel=1e-12)


def test_margin_headwind_and_crosswind_closed_forms():
    """Ground speed of the glide is V - |W| into a headwind and sqrt(V^2 - W^2) when
    crabbing across a crosswind (heading already at the crab angle: no turn)."""
    z0, d, w = 200.0, 600.0, 3.0
    head = GuidanceState(-d, 0.0, z0, 0.0)  # target due north, wind blowing south
    assert altitude_margin(head, TARGET, (-w, 0.0), P) == pytest.approx(
        z0 - VZ * d / (V - w), rel=1e-12)
    crab = GuidanceState(-d, 0.0, z0, -math.asin(w / V))  # wind blowing east
    assert altitude_margin(crab, TARGET, (0.0, w), P) == pytest.approx(
        z0 - VZ * d / math.sqrt(V * V - w * w), rel=1e-9)


def test_margin_heading_away_still_air_matches_turn_geometry():
    """Still air, target behind: right turn of angle theta onto the tangent from the
    target to the turn circle (centre c = p + rho (-sin psi, cos psi), tangent length
    l = sqrt(|x_t - c|^2 - rho^2)), so z_mar = z - (V_z + k_yr w) theta / w - V_z l / V."""
    z0 = 300.0
    st_ = GuidanceState(0.0, 0.0, z0, 0.0)
    target = (-300.0, 50.0)
    rho = V / OM
    vn, ve = target[0] - 0.0, target[1] - rho
    tangent = math.sqrt(vn * vn + ve * ve - rho * rho)
    theta = (math.atan2(ve, vn) + math.atan2(rho, tangent)) % (2 * math.pi)
    expected = z0 - (VZ + KYR * OM) * theta / OM - VZ * tangent / V
    m_away = altitude_margin(st_, target, (0.0, 0.0), P)
    assert m_away == pytest.approx(expected, abs=1e-6)
    m_at = altitude_margin(GuidanceState(0.0, 0.0, z0, math.atan2(50.0, -300.0)), target,
                           (0.0, 0.0), P)
    assert m_away < m_at - (VZ + KYR * OM) * 2.5 / OM  # turned more than 2.5 rad


@settings(max_examples=25, deadline=None)
@given(st.floats(-500, 500), st.floats(-500, 500), st.floats(-math.pi, math.pi),
       st.floats(0.0, 5.0), st.floats(-math.pi, math.pi))
def test_margin_in_wind_matches_time_stepping(n0, e0, psi0, wspeed, wdir):
    """Eq. (12) with the turn integrated exactly (F2) equals brute-force time stepping
    (the target itself is covered by test_margin_edge_cases).  Starts within a turn
    diameter of the target are left out: there the ground velocity can graze the line of
    sight tangentially, and which alignment counts as "first" is ill-conditioned for the
    sign-change detection of the brute force (hypothesis found n0=-0.5, e0=-3.25)."""
    assume(math.hypot(n0, e0) > 2.0 * (V + 3.0) / OM)
    w = (wspeed * math.cos(wdir), wspeed * math.sin(wdir))
    st_ = GuidanceState(n0, e0, 400.0, psi0)
    assert altitude_margin(st_, TARGET, w, P) == pytest.approx(
        _simulated_margin(st_, TARGET, w), abs=0.01)


def _turn_then_glide_still_air(n0, e0, psi0, z0, target):
    """Closed form of "turn at once at psi_dot_max, then glide" in still air, best of both
    directions (test_margin_heading_away_still_air_matches_turn_geometry): in the frame of
    the vehicle (heading north at the origin; mirrored for a left turn) the turn circle's
    centre is (0, rho), the tangent length l = sqrt(|x_t - c|^2 - rho^2), the turn angle
    theta = atan2(ve, vn) + atan2(rho, l) (mod 2 pi).  -inf for a direction whose circle
    holds the target (no tangent: the turn never aims at it)."""
    rho = V / OM
    dn, de = target[0] - n0, target[1] - e0
    fwd = dn * math.cos(psi0) + de * math.sin(psi0)
    right = -dn * math.sin(psi0) + de * math.cos(psi0)
    best = -math.inf
    for side in (right, -right):
        vn, ve = fwd, side - rho
        q = vn * vn + ve * ve - rho * rho
        if q <= 0.0:
            continue
        tangent = math.sqrt(q)
        theta = (math.atan2(ve, vn) + math.atan2(rho, tangent)) % (2 * math.pi)
        best = max(best, z0 - (VZ + KYR * OM) * theta / OM - VZ * tangent / V)
    return best


def test_margin_target_inside_the_turn_circle_takes_a_straight_leg_first():
    """Still air, heading north, target 15 m away behind on the right, inside the right
    turn circle (|x_t - c| = 7.2 m < rho = 9.9 m): turning at once, only the left turn
    the long way ever aims at the target.  Eq. (12) then also tries a straight leg of s
    seconds (fallback.STRAIGHT_FIRST_S) before the turn; the margin must be the best of
    those straight-turn-glide paths in closed form (the leg costs V_z s), 14 m above
    that of the immediate turn."""
    from foilpath.guidance.fallback import STRAIGHT_FIRST_S

    z0, target = 80.0, (-6.0, 14.0)
    immediate = _turn_then_glide_still_air(0.0, 0.0, 0.0, z0, target)
    expected = max([immediate] + [_turn_then_glide_still_air(V * s, 0.0, 0.0, z0 - VZ * s,
                                                             target)
                                  for s in STRAIGHT_FIRST_S])
    m = altitude_margin(GuidanceState(0.0, 0.0, z0, 0.0), target, (0.0, 0.0), P)
    assert m == pytest.approx(expected, abs=1e-6)
    assert m > immediate + 10.0


def test_margin_near_the_target_in_wind_is_not_a_shortfall():
    """The state of a `paper`-profile replan (paper-flat, seed 2014, run 6): 5.2 m from
    the target at 80.8 m, in a 3.2 m/s wind.  The immediate turn passes the target at
    3 m without aiming at it and aims only after a revolution, 28 m away, which gave
    z_mar = -1.9 m and a Dubins path that landed 84 m off.  A revolution costs
    (V_z + k_yr w) 2 pi / w = 55 m, so the vehicle cannot be short of a target it is
    circling over: with the straight leg first the margin is positive, and below z."""
    st_ = GuidanceState(4.940366484993376, -1.4720065173923116, 80.77519857210923,
                        -2.4420714992730446)
    m = altitude_margin(st_, TARGET, (3.21, 0.36), P)
    assert 80.77 - (VZ + KYR * OM) * 2 * math.pi / OM < m < 80.77


def test_margin_edge_cases():
    st_ = GuidanceState(0.0, 0.0, 55.0, 1.0)
    assert altitude_margin(st_, TARGET, (2.0, 1.0), P) == 55.0  # over the target
    strong = (0.0, 12.0)  # above V_ss: planned at 0.95 V_ss
    far = GuidanceState(-400.0, 100.0, 150.0, 2.0)
    m = altitude_margin(far, TARGET, strong, P)
    assert math.isfinite(m)
    assert m == pytest.approx(altitude_margin(far, TARGET, (0.0, 0.95 * V), P), rel=1e-12)


# ------------------------------------------------------------------ Dubins fallback


def test_dubins_straight_in_shortfall():
    """Zero wind, heading at the target, too low: the glide lands z V_ss / V_z along the
    line, so the miss is d - z V_ss / V_z and the path ends at altitude 0."""
    d, z0 = 800.0, 100.0
    st_ = GuidanceState(-d, 0.0, z0, 0.0)
    plan = dubins_fallback(st_, TARGET, (0.0, 0.0), P, CFG)
    assert plan.kind == "dubins" and plan.n_curves == 0
    assert plan.control_points.shape == (0, 4, 2)
    np.testing.assert_array_equal(plan.final_approach_point, TARGET)
    assert plan.evaluations == 0 and plan.solve_time_s > 0.0 and not plan.high_wind
    shortfall = d - z0 * V / VZ
    assert plan.predicted_miss_m == pytest.approx(shortfall, rel=1e-9)
    assert plan.altitude_margin_m == pytest.approx(z0 - VZ * d / V, rel=1e-12)
    assert plan.altitude_margin_m < 0.0 and "planning stops" in plan.reason
    p = plan.path
    assert p.altitude_m[-1] == pytest.approx(0.0, abs=1e-9)
    assert p.north_m[-1] == pytest.approx(-shortfall, rel=1e-9)  # short of the target
    assert np.max(np.abs(p.east_m)) < 1e-9
    assert plan.max_yaw_rate_rad_s < 1e-9
    assert plan.min_terrain_clearance_m == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(p.altitude_m) < 0.0) and np.all(np.diff(p.t_s) > 0.0)
    json.dumps(plan.to_json())


def _turn_then_glide_best_miss(state, wind, omega):
    """Brute force over turn-then-straight flights of Eq. (6): turn at +-omega for tau,
    then straight until z = 0; smallest distance of the landing point to the target."""
    best = math.inf
    rho = V / omega
    for sigma in (1.0, -1.0):
        tau = np.linspace(0.0, 2 * math.pi / omega, 6001)
        z = state.altitude_m - (VZ + KYR * omega) * tau
        tau, z = tau[z >= 0], z[z >= 0]
        half = 0.5 * omega * tau
        mid = state.heading_rad + sigma * half
        n = state.north_m + wind[0] * tau + 2 * rho * np.sin(half) * np.cos(mid)
        e = state.east_m + wind[1] * tau + 2 * rho * np.sin(half) * np.sin(mid)
        psi = state.heading_rad + sigma * omega * tau
        n = n + (wind[0] + V * np.cos(psi)) * z / VZ
        e = e + (wind[1] + V * np.sin(psi)) * z / VZ
        best = min(best, float(np.min(np.hypot(n - TARGET[0], e - TARGET[1]))))
    return best


@pytest.mark.parametrize("seed", range(6))
def test_dubins_too_low_in_wind(seed):
    """Too low in wind: the path obeys Eq. (6), respects psi_dot_max, ends on the ground,
    and misses no more than the best turn-then-glide found by brute force."""
    rng = np.random.default_rng(seed)
    n0, e0 = rng.uniform(-600, 600, 2)
    st_ = GuidanceState(n0, e0, rng.uniform(20.0, 120.0), rng.uniform(-math.pi, math.pi))
    w = tuple(rng.uniform(-5.0, 5.0, 2))
    plan = dubins_fallback(st_, TARGET, w, P, CFG)
    assert plan.kind == "dubins" and plan.altitude_margin_m < 0.0
    _check_eq6(plan, w)
    p = plan.path
    assert (p.north_m[0], p.east_m[0], p.heading_rad[0]) == pytest.approx(
        (n0, e0, wrap_angle(st_.heading_rad)))
    assert p.altitude_m[-1] == pytest.approx(0.0, abs=1e-9)
    assert plan.max_yaw_rate_rad_s <= OM / DUBINS_RADIUS_FACTOR * (1 + 1e-9)
    assert plan.predicted_miss_m == pytest.approx(
        math.hypot(p.north_m[-1], p.east_m[-1]), rel=1e-12)
    assert not plan.extras["reaches_target"]
    # Aiming at the (drifted) target is optimal to first order only: ending the turn a
    # little early trades a quadratic pointing loss for a linear saving of k_yr sink,
    # worth < 0.05 % of the miss over 60 random cases; allow 0.1 %.
    brute = _turn_then_glide_best_miss(st_, w, OM / DUBINS_RADIUS_FACTOR)
    assert plan.predicted_miss_m <= brute * (1 + 1e-3) + 0.02


def test_dubins_time_to_go_arrives_at_target():
    """Enough altitude (fallback forced): the air-frame path to x_t - W T with L = V T
    brings the ground track over the target at t = T (Eq. F5)."""
    w = (2.5, -3.0)
    st_ = GuidanceState(-300.0, 250.0, 600.0, 2.0)
    plan = dubins_fallback(st_, TARGET, w, P, CFG)
    x = plan.extras
    assert x["reaches_target"]
    assert x["time_to_go_s"] == pytest.approx(x["arrival_time_s"], abs=1e-5)
    p = plan.path
    n_at = np.interp(x["time_to_go_s"], p.t_s, p.north_m)
    e_at = np.interp(x["time_to_go_s"], p.t_s, p.east_m)
    assert math.hypot(n_at, e_at) < 0.01
    if x["final_heading_rule"] == "into_wind":
        psi_at = np.interp(x["time_to_go_s"], p.t_s, np.unwrap(p.heading_rad))
        assert abs(wrap_angle(psi_at - math.atan2(-w[1], -w[0]))) < 1e-6
    assert "requested" in plan.reason and plan.altitude_margin_m > 0.0
    _check_eq6(plan, w)


def test_dubins_terrain_contact_on_ridge():
    """A 40 m ridge under the glide: contact where z reaches 40 m, miss = d - (z - 40)
    V_ss / V_z."""
    nodes = np.arange(-1000.0, 1001.0, 10.0)
    h = np.where((nodes >= -650.0) & (nodes <= -300.0), 40.0, 0.0)[:, None] * np.ones(201)
    ridge = Heightfield(h, -1000.0, -1000.0, 10.0, 10.0, name="ridge", datum="target ground")
    st_ = GuidanceState(-800.0, 0.0, 150.0, 0.0)
    aimed = dataclasses.replace(CFG, terrain_best_effort=False)  # the paper's path
    plan = dubins_fallback(st_, TARGET, (0.0, 0.0), P, aimed, terrain=ridge)
    assert plan.predicted_miss_m == pytest.approx(800.0 - 110.0 * V / VZ, rel=1e-9)
    assert plan.path.altitude_m[-1] == pytest.approx(40.0, abs=1e-9)
    assert plan.extras["contact_ground_height_m"] == pytest.approx(40.0)
    assert plan.min_terrain_clearance_m == pytest.approx(0.0, abs=1e-9)
    flat = dubins_fallback(st_, TARGET, (0.0, 0.0), P, CFG)
    assert flat.predicted_miss_m == pytest.approx(800.0 - 150.0 * V / VZ, rel=1e-9)
    # the default's best effort (tests/guidance/test_terrain_best_effort.py) lands on the
    # low ground short of the ridge instead of on it
    safe = dubins_fallback(st_, TARGET, (0.0, 0.0), P, CFG, terrain=ridge)
    assert safe.extras["final_heading_rule"] == "safe_ground"
    assert safe.extras["contact_ground_height_m"] == pytest.approx(0.0)
    assert safe.path.north_m[-1] < -650.0


def test_dubins_high_wind_and_degenerate_states():
    w = (-9.0, 4.0)  # |W| = 9.85 m/s > V_ss
    plan = dubins_fallback(GuidanceState(-200.0, 100.0, 60.0, 0.5), TARGET, w, P, CFG)
    assert plan.high_wind and "high wind" in plan.reason
    assert math.hypot(*plan.wind_used_mps) == pytest.approx(0.95 * V, rel=1e-12)
    assert math.isfinite(plan.predicted_miss_m)
    _check_eq6(plan, plan.wind_used_mps)
    on_ground = dubins_fallback(GuidanceState(30.0, 40.0, 0.0, 1.0), TARGET, (1.0, 0.0), P,
                                CFG)
    assert len(on_ground.path.t_s) == 1
    assert on_ground.predicted_miss_m == pytest.approx(50.0)
    over = dubins_fallback(GuidanceState(0.0, 0.0, 10.0, 1.0), TARGET, (0.0, 0.0), P, CFG)
    assert over.predicted_miss_m == pytest.approx(10.0 * V / VZ, rel=1e-9)


# ------------------------------------------------------------------ circle fallback


def _circle_part(plan):
    """Samples on the circle; a ground-contact point (interpolated on a chord, within the
    sagitta step^2 / (8 r) of the circle) is left off."""
    k = plan.extras["join_index"]
    end = len(plan.path.t_s) - (1 if plan.extras["ground_contact"] else 0)
    p = plan.path
    return p.north_m[k:end], p.east_m[k:end], p.altitude_m[k:end], p.t_s[k:end]


def test_circle_in_wind_tracks_ground_circle():
    w = (3.0, -4.0)
    st_ = GuidanceState(-400.0, 300.0, 1500.0, 0.7)
    plan = circle_fallback(st_, TARGET, w, P, CFG)
    x = plan.extras
    assert plan.kind == "circle" and plan.n_curves == 0 and not plan.high_wind
    assert x["radius_m"] == CFG.circle_radius_m and not x["radius_enlarged"]
    n, e, z, t = _circle_part(plan)
    np.testing.assert_allclose(np.hypot(n, e), CFG.circle_radius_m, rtol=1e-9)
    assert not x["ground_contact"]
    swept = np.abs(np.unwrap(np.arctan2(e, n)) - math.atan2(e[0], n[0]))
    assert swept[-1] == pytest.approx(3 * 2 * math.pi, rel=1e-9)  # 3 revolutions
    assert plan.max_yaw_rate_rad_s <= OM
    _check_eq6(plan, w)
    p = plan.path
    assert (p.north_m[0], p.east_m[0], p.heading_rad[0]) == pytest.approx((-400.0, 300.0, 0.7))
    # C1 ground track: course changes little from the entry into the circle
    k = x["join_index"]
    c_in = math.atan2(p.east_m[k] - p.east_m[k - 1], p.north_m[k] - p.north_m[k - 1])
    c_out = math.atan2(p.east_m[k + 1] - p.east_m[k], p.north_m[k + 1] - p.north_m[k])
    assert abs(wrap_angle(c_out - c_in)) < 2.0 / CFG.circle_radius_m
    # the miss of a circle plan is the altitude still to lose, z_mar of Eq. (12)
    m = altitude_margin(st_, TARGET, w, P)
    assert m > 0.0 and plan.predicted_miss_m == pytest.approx(m)
    assert plan.altitude_margin_m == pytest.approx(m)
    assert plan.min_terrain_clearance_m == pytest.approx(float(np.min(p.altitude_m)))
    json.dumps(plan.to_json())


def test_circle_revolution_time_and_altitude():
    """Eq. (F8) against the sampled circle: time and altitude of one revolution."""
    w = (-5.0, 2.0)
    plan = circle_fallback(GuidanceState(200.0, 200.0, 1500.0, -2.0), TARGET, w, P, CFG)
    n, e, z, t = _circle_part(plan)
    swept = np.abs(np.unwrap(np.arctan2(e, n)) - math.atan2(e[0], n[0]))
    t_rev = np.interp(2 * math.pi, swept, t) - t[0]
    dz_rev = z[0] - np.interp(2 * math.pi, swept, z)
    assert plan.extras["revolution_time_s"] == pytest.approx(t_rev, rel=1e-4)
    assert plan.extras["altitude_per_revolution_m"] == pytest.approx(dz_rev, rel=1e-4)
    # still air reference: 2 pi r / V and V_z T + 2 pi k_yr
    still = circle_fallback(GuidanceState(200.0, 200.0, 1500.0, -2.0), TARGET, (0.0, 0.0), P,
                            CFG)
    assert still.extras["revolution_time_s"] == pytest.approx(
        2 * math.pi * CFG.circle_radius_m / V, rel=1e-9)


@pytest.mark.parametrize("wspeed", [2.0, 4.0, 6.0])
def test_circle_radius_enlarged_for_wind(wspeed):
    """Eq. (F7): a ground circle needs psi_dot up to (V + |W|)^2 / (r V); with r_t = 15 m
    the radius grows to kappa (V + |W|)^2 / (V w) and the sampled peak yaw rate sits just
    under w / kappa."""
    cfg = PlannerConfig(circle_radius_m=15.0)
    w = (wspeed * math.cos(1.0), wspeed * math.sin(1.0))
    plan = circle_fallback(GuidanceState(-150.0, 80.0, 2000.0, 2.5), TARGET, w, P, cfg)
    r_req = DUBINS_RADIUS_FACTOR * (V + wspeed) ** 2 / (V * OM)
    assert plan.extras["radius_enlarged"] and plan.extras["radius_m"] == pytest.approx(r_req)
    assert "enlarged" in plan.reason
    n, e, _, _ = _circle_part(plan)
    np.testing.assert_allclose(np.hypot(n, e), r_req, rtol=1e-9)
    assert plan.max_yaw_rate_rad_s <= OM / DUBINS_RADIUS_FACTOR * (1 + 1e-3)
    assert plan.max_yaw_rate_rad_s >= 0.98 * OM / DUBINS_RADIUS_FACTOR
    _check_eq6(plan, w)


@pytest.mark.parametrize("wspeed", [0.0, 1.5, 4.0, 7.0])
def test_required_radius_is_peak_of_ground_circle_yaw_rate(wspeed):
    """Numerical d psi / dt around a ground circle (crab heading from F1, gamma_dot =
    V_g / r) peaks at (V + |W|)^2 / (r V), so r_req = kappa (V + |W|)^2 / (V w)."""
    r = 50.0
    g = np.linspace(-math.pi, math.pi, 200001)
    psi, vg = wind_triangle(g, (wspeed, 0.0), V)
    rate = np.gradient(np.unwrap(psi), g) * vg / r
    assert float(np.max(rate)) == pytest.approx((V + wspeed) ** 2 / (r * V), rel=1e-6)
    assert required_circle_radius(wspeed, P, 1.0) == pytest.approx(
        (V + wspeed) ** 2 / (V * OM), rel=1e-12)


def test_circle_low_altitude_high_wind_and_terrain():
    low = circle_fallback(GuidanceState(-100.0, 0.0, 30.0, 0.0), TARGET, (1.0, 1.0), P, CFG)
    assert low.extras["ground_contact"]
    assert low.path.altitude_m[-1] == pytest.approx(0.0, abs=1e-9)
    high = circle_fallback(GuidanceState(-100.0, 50.0, 400.0, 0.0), TARGET, (0.0, 9.0), P, CFG)
    assert high.high_wind and "high wind" in high.reason
    assert high.max_yaw_rate_rad_s <= OM
    n, e, _, _ = _circle_part(high)
    np.testing.assert_allclose(np.hypot(n, e), high.extras["radius_m"], rtol=1e-9)
    _check_eq6(high, high.wind_used_mps)
    ground10 = Heightfield.flat(10.0)
    plan = circle_fallback(GuidanceState(-100.0, 50.0, 400.0, 0.0), TARGET, (2.0, 0.0), P,
                           CFG, terrain=ground10)
    assert plan.min_terrain_clearance_m == pytest.approx(
        float(np.min(plan.path.altitude_m)) - 10.0, abs=1e-9)
