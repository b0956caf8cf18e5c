"""Bézier planner: accepted plans re-checked independently, the paper's nominal case,
fallback selection, warm start, determinism (Fowler & Rogers 2014, Sec. II)."""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foilpath.geometry import bezier
from foilpath.guidance import kinematics
from foilpath.guidance.fap_reach import REACH_SLACK_M, fap_reach
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.guidance.planner import make_problem, plan
from foilpath.scenario import build, load_scenario, reference_kinematics
from foilpath.units import FT

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from corpus import hard_cases, paper_like  # noqa: E402

PARAMS = reference_kinematics()


def dense_rate(p, wind, params, n=400):
    """Largest yaw rate of a Bézier plan by finite differences of the wind-triangle
    heading on an arc-length resample (``n`` points per curve; the planner's own check
    uses the exact curvature instead): the wind triangle is solved by rotating the air
    vector, a = V_g g − w with |a| = V (a different route from the kernel's)."""
    pts = bezier.chain_points(p.control_points, n)
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    keep = seg > 1e-9
    d, seg = d[keep], seg[keep]
    g = d / seg[:, None]
    w = np.asarray(wind, dtype=float)
    v = params.v_ss_mps
    wg = g @ w
    disc = wg**2 - (w @ w - v**2)
    assert np.all(disc > 0), "wind triangle infeasible on an accepted plan"
    vg = wg + np.sqrt(disc)
    assert np.all(vg > 0)
    a = vg[:, None] * g - w
    psi = np.unwrap(np.arctan2(a[:, 1], a[:, 0]))
    dt = seg / vg
    return float(np.max(np.abs(np.diff(psi)) / (0.5 * (dt[:-1] + dt[1:]))))


def fly_eq6(p, state, wind, params):
    """Fly the plan's heading samples through Eq. 6 (Fowler & Rogers 2014), independently
    of how the planner built them: each sample's heading is held for its time step
    (``kinematics.step_exact`` with no turn), the ground velocity is W + V (cos ψ, sin ψ),
    and each heading change costs k_yr |Δψ| of altitude.  Returns the positions (k, 2)
    and the altitude at the end, m."""
    t = np.asarray(p.path.t_s)
    psi = np.asarray(p.path.heading_rad)
    x = np.array([state.north_m, state.east_m, state.altitude_m, psi[0]])
    pos = [x[:2].copy()]
    z = state.altitude_m
    turn = abs(math.remainder(psi[0] - state.heading_rad, 2 * math.pi))
    for k in range(len(t) - 1):
        x[3] = psi[k]
        x = kinematics.step_exact(x, (0.0, wind[0], wind[1], 0.0), t[k + 1] - t[k], params)
        pos.append(x[:2].copy())
        if k + 1 < len(t) - 1:
            turn += abs(math.remainder(psi[k + 1] - psi[k], 2 * math.pi))
    z = state.altitude_m - params.v_z_mps * (t[-1] - t[0]) - params.k_yr_m_per_rad * turn
    return np.array(pos), z


def test_paper_nominal_case_is_one_curve_and_meets_z_r():
    """Fowler & Rogers Sec. IV.A, Fig. 12: single Bézier curve, impact ≈ on target."""
    setup = build(load_scenario("paper-nominal"))
    cfg = PlannerConfig()  # the paper's Table 1 planner (the profiles add the turn polar)
    p = plan(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics, cfg)
    assert p.kind == "bezier" and p.n_curves == 1
    assert p.predicted_miss_m < cfg.z_r_m
    assert p.max_yaw_rate_rad_s < setup.kinematics.yaw_rate_max_rad_s
    pos, z_end = fly_eq6(p, setup.state, setup.wind_ne, setup.kinematics)
    assert math.hypot(*pos[-1]) < 1.0 and abs(z_end) < 1.0
    assert dense_rate(p, setup.wind_ne, setup.kinematics) < setup.kinematics.yaw_rate_max_rad_s


PAPER40 = paper_like(40, PARAMS, seed=99)
HARD25 = hard_cases(PARAMS)[:25]


@pytest.mark.parametrize("case", PAPER40 + HARD25)
def test_every_plan_is_flown_to_its_end_by_an_independent_model(case):
    """Each plan, whatever its kind, is checked: a Bézier plan is re-flown through Eq. 6
    from its heading samples (positions and the altitude at the target), its yaw rate
    re-measured on an independent resample; a fallback matches the sign of Eq. 12."""
    label, st, w = case
    cfg = PlannerConfig()
    p = plan(st, (0.0, 0.0), w, PARAMS, cfg)
    assert p.kind in ("bezier", "circle", "dubins", "drift")
    if p.kind == "bezier":
        assert not p.high_wind  # above V_ss the drift approach plans (high_wind_mode)
        pos, z_end = fly_eq6(p, st, w, PARAMS)
        # the heading samples carry the vehicle along the planned track to the target...
        err = np.hypot(pos[:, 0] - p.path.north_m, pos[:, 1] - p.path.east_m)
        assert np.max(err) < 1.0, label
        assert math.hypot(*pos[-1]) < 1.0, label
        # ... and reach it at the target's altitude (Eq. 10: |z_N| < z_r)
        assert abs(z_end) < cfg.z_r_m + 0.05, label
        assert p.predicted_miss_m < cfg.z_r_m
        # the yaw rate of the whole curve, not only of the 50 samples, within ψ̇_max
        assert p.max_yaw_rate_rad_s <= PARAMS.yaw_rate_max_rad_s
        assert dense_rate(p, w, PARAMS) < 1.02 * PARAMS.yaw_rate_max_rad_s, label
    elif p.kind == "drift":
        assert math.hypot(*w) > PARAMS.v_ss_mps
    else:  # Sec. II.D: Dubins when the Eq. 12 margin is negative, the circle otherwise,
        # unless the FAP-aware bound (reach_rule "fap") proves no approach into the wind
        no_fap = p.altitude_margin_m >= 0.0 and "no approach into the wind left" in p.reason
        assert (p.kind == "dubins") == (p.altitude_margin_m < 0.0 or no_fap), label
        if no_fap:
            prob = make_problem(st, (0.0, 0.0), w, PARAMS, cfg, None)
            assert not fap_reach(st, prob.fap, prob.final_heading_rad, cfg.fap_distance_m,
                                 prob.final_speed_mps, prob.wind, PARAMS,
                                 slack_m=cfg.z_r_m + REACH_SLACK_M).reachable, label
        assert p.attempts and not any(a.accepted for a in p.attempts)


def test_paper_like_states_get_bezier_plans():
    """Not an always-circle planner: on the paper's distribution (positive margin by
    construction) nearly every state gets a Bézier plan (bench-plan: 98 %)."""
    kinds = [plan(st, (0.0, 0.0), w, PARAMS).kind for _, st, w in PAPER40]
    assert kinds.count("bezier") >= 37


def test_far_too_low_gets_dubins():
    st = GuidanceState(-900.0, 0.0, 40.0, 0.0)
    p = plan(st, (0.0, 0.0), (0.0, 1.0), PARAMS)
    assert p.kind == "dubins"
    assert p.altitude_margin_m < 0
    assert p.predicted_miss_m > 500


@pytest.mark.parametrize("hdg", [0.0, 1.5, 3.1])
def test_far_too_high_awkward_gets_circle_or_multicurve(hdg):
    st = GuidanceState(10.0, -5.0, 1500.0, hdg)
    p = plan(st, (0.0, 0.0), (2.0, 1.0), PARAMS)
    assert p.kind in ("circle", "bezier")
    if p.kind == "bezier":
        assert p.predicted_miss_m < PlannerConfig().z_r_m
    else:
        assert p.altitude_margin_m > 0


def test_wind_above_airspeed_uses_high_wind_rule_in_paper_mode():
    st = GuidanceState(-200.0, 30.0, 150.0, 0.0)
    w = (9.0, 0.0)  # to the north, faster than V_ss
    p = plan(st, (0.0, 0.0), w, PARAMS, PlannerConfig(high_wind_mode="paper"))
    assert p.high_wind
    assert math.hypot(*p.wind_used_mps) == pytest.approx(0.95 * PARAMS.v_ss_mps)
    if p.kind == "bezier":
        assert p.final_approach_point[0] < 0  # FAP moved upwind (south)


def test_warm_start_from_previous_plan():
    setup = build(load_scenario("paper-nominal"))
    p0 = plan(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics)
    k = 15
    st = GuidanceState(p0.path.north_m[k], p0.path.east_m[k], p0.path.altitude_m[k],
                       p0.path.heading_rad[k])
    p1 = plan(st, setup.target_ne, setup.wind_ne, setup.kinematics, previous=p0)
    assert p1.attempts[0].tier == "warm-start"
    assert p1.kind == "bezier" and p1.attempts[0].accepted
    # the split continuation is already nearly optimal: few evaluations
    assert p1.evaluations < p0.evaluations + 20


def test_same_input_same_plan_bit_for_bit():
    st = GuidanceState(-100.0, 80.0, 152.0, 0.4)
    a = plan(st, (0.0, 0.0), (1.0, -2.0), PARAMS).to_json()
    b = plan(st, (0.0, 0.0), (1.0, -2.0), PARAMS).to_json()
    for d in (a, b):
        d.pop("solve_time_s")
        for at in d["attempts"]:
            at.pop("solve_time_s")
    assert a == b


def test_paper_nominal_in_feet_reads_as_documented():
    sc = load_scenario("paper-nominal")
    assert sc.handoff.east_m == pytest.approx(350 * FT)
    assert sc.handoff.altitude_m == pytest.approx(500 * FT)
    assert sc.wind.speed_mps == pytest.approx(10 * FT) and sc.wind.from_deg == 180.0


@pytest.mark.parametrize("state,wind", [
    # hand-offs of the bench-plan corpus (seed 20140501) that the single max-rate
    # constraint missed: close to the target with 80-130 m of altitude to burn
    (GuidanceState(-56.32332261621674, -16.773778058375825, 152.4, 1.3618548523262426),
     (-0.11180138932181771, -0.4822917691433058)),
    (GuidanceState(-23.515683277396008, 82.60812899147977, 152.4, -1.5164203090817976),
     (-1.1551539621361369, 1.155329025344503)),
    (GuidanceState(98.20068371123112, -15.97164937958209, 152.4, 4.006161912312573),
     (-5.521844146473538, 2.9684365786456537)),
])
def test_grouped_rate_constraints_find_detours_the_single_max_misses(state, wind):
    """One yaw-rate constraint per third of each curve (PlannerConfig default) gives
    COBYLA a usable linear model where one constraint on max |ψ̇| does not; the plan
    found still meets the paper's bound when re-checked independently."""
    # the tiers alone (no Dubins seeds, which also find these): like against like
    single = plan(state, (0.0, 0.0), wind, PARAMS,
                  PlannerConfig(grouped_rate_constraints=False, dubins_seeds=False))
    grouped = plan(state, (0.0, 0.0), wind, PARAMS, PlannerConfig(dubins_seeds=False))
    assert single.kind == "circle"
    assert grouped.kind == "bezier" and grouped.n_curves >= 2
    assert grouped.predicted_miss_m < PlannerConfig().z_r_m
    pos, z_end = fly_eq6(grouped, state, wind, PARAMS)
    assert math.hypot(*pos[-1]) < 1.0 and abs(z_end) < PlannerConfig().z_r_m + 0.05
    assert dense_rate(grouped, wind, PARAMS) < 1.02 * PARAMS.yaw_rate_max_rad_s


@settings(max_examples=60, deadline=None)
@given(n=st.floats(-2000, 2000), e=st.floats(-2000, 2000), h=st.floats(0.0, 2000.0),
       hdg=st.floats(-10.0, 10.0), ws=st.floats(0.0, 1.5), wf=st.floats(-math.pi, math.pi))
def test_planner_never_raises_and_returns_a_labelled_plan(n, e, h, hdg, ws, wf):
    """Any finite hand-off (wind up to 1.5 V_ss): a plan of a known kind, within the
    whole-call budget, and a Bézier plan only when it meets its constraints."""
    cfg = PlannerConfig()
    v = PARAMS.v_ss_mps
    wind = (ws * v * math.cos(wf), ws * v * math.sin(wf))
    p = plan(GuidanceState(n, e, h, hdg), (0.0, 0.0), wind, PARAMS, cfg)
    assert p.kind in ("bezier", "circle", "dubins", "drift")
    assert p.evaluations <= cfg.max_total_evals
    assert p.solve_time_s < cfg.total_time_cap_s + 1.0
    # (a hand-off already on the ground gets a one-sample path)
    assert len(p.path.t_s) >= 1 and np.all(np.isfinite(p.path.north_m))
    if p.kind == "bezier":
        assert p.predicted_miss_m < cfg.z_r_m
        assert p.max_yaw_rate_rad_s < PARAMS.yaw_rate_max_rad_s


def test_fap_aware_fallback_flies_dubins_when_too_low_for_the_fap():
    """``paper-nominal-1000ft-upwind``: Eq. 12 (straight glide to the target) is positive,
    so the paper's rule circles; the path via the FAP and the final approach into the
    wind is out of reach, and with ``fap_aware_fallback`` the planner says so and flies
    the Dubins path instead."""
    setup = build(load_scenario("paper-nominal-1000ft-upwind"))
    args = (setup.state, setup.target_ne, setup.wind_ne, setup.kinematics)
    eq12 = dataclasses.replace(setup.planner, reach_rule="eq12")
    paper = plan(*args, dataclasses.replace(eq12, fap_aware_fallback=False))
    aware = plan(*args, dataclasses.replace(eq12, fap_aware_fallback=True))
    assert paper.kind == "circle" and paper.altitude_margin_m > 0
    assert aware.kind == "dubins" and aware.altitude_margin_m > 0
    assert "via the FAP" in aware.reason
    # a state with height to spare keeps the paper's answer either way
    st_high = GuidanceState(10.0, -5.0, 1500.0, 0.0)
    p = plan(st_high, (0.0, 0.0), (2.0, 1.0), PARAMS,
             PlannerConfig(fap_aware_fallback=True, reach_rule="eq12"))
    assert p.kind in ("circle", "bezier")


@settings(max_examples=40, deadline=None)
@given(n=st.floats(-250, 250), e=st.floats(-250, 250), h=st.floats(60.0, 250.0),
       off=st.floats(-math.pi, math.pi), ws=st.floats(0.0, 0.9), wf=st.floats(-math.pi, math.pi))
def test_accepted_plans_respect_the_yaw_rate_limit_between_samples(n, e, h, off, ws, wf):
    """Issue 13 §2: every accepted Bézier plan stays within ψ̇_max on a dense resample
    (an independent finite-difference check at 2000 points per curve), not only at the
    optimiser's 50 samples per curve."""
    v = PARAMS.v_ss_mps
    wind = (ws * v * math.cos(wf), ws * v * math.sin(wf))
    hdg = math.atan2(-e, -n) + off
    p = plan(GuidanceState(n, e, h, hdg), (0.0, 0.0), wind, PARAMS)
    if p.kind == "bezier":
        assert dense_rate(p, wind, PARAMS, n=2000) < 1.02 * PARAMS.yaw_rate_max_rad_s
        assert p.max_yaw_rate_rad_s <= PARAMS.yaw_rate_max_rad_s


def test_tiers_follow_section_II_F_in_order():
    """Fig. 8 / Sec. II.F: warm start, N_C = 1 at d = 0.4 r then 3 r, N_C = 2 with the
    junction halfway (pointing at the target), closer, farther, N_C = 3 on the line; the
    drop-zone guesses only after them; a state no tier solves shows the whole order."""
    from foilpath.guidance.planner import initial_guesses, make_problem
    st_ = GuidanceState(-120.0, 90.0, 160.0, 0.3)
    prob = make_problem(st_, (0.0, 0.0), (1.5, -2.0), PARAMS, PlannerConfig(), None)
    g = initial_guesses(prob)
    r = math.sqrt(120.0**2 + 90.0**2 + 160.0**2)
    assert [x[0] for x in g] == ["bezier1-near", "bezier1-far", "bezier2-mid",
                                 "bezier2-closer", "bezier2-farther", "bezier3-line"]
    assert np.allclose(g[0][2], [0.4 * r] * 2) and np.allclose(g[1][2], [3.0 * r] * 2)
    bearing = math.atan2(-90.0, 120.0)
    for (_, nc, x), f in zip(g[2:5], (0.5, 0.75, 0.25)):
        assert nc == 2
        assert np.allclose(x[4:6], [-120.0 + f * 120.0, 90.0 - f * 90.0])
        assert x[6] == pytest.approx(bearing)
    x3 = g[5][2]
    assert np.allclose(x3[6:8], [-80.0, 60.0]) and np.allclose(x3[9:11], [-40.0, 30.0])
    # a state no tier solves (docs/paper-readings.md): with the paper's rule the attempts
    # show the whole order; the FAP-aware rule stops after the first single curve
    s = build(load_scenario("paper-nominal-1000ft-upwind"))
    p_fap = plan(s.state, s.target_ne, s.wind_ne, s.kinematics,
                 dataclasses.replace(s.planner, max_total_evals=100_000, reach_rule="fap",
                                     downwind_excursion_gain=0.0))
    assert [a.tier for a in p_fap.attempts] == ["bezier1-near"] and p_fap.kind == "dubins"
    p = plan(s.state, s.target_ne, s.wind_ne, s.kinematics,
             dataclasses.replace(s.planner, max_total_evals=100_000, reach_rule="eq12",
                                 downwind_excursion_gain=0.0))
    assert p.kind == "circle"
    tiers = [a.tier for a in p.attempts]
    assert tiers[:6] == ["bezier1-near", "bezier1-far", "bezier2-mid", "bezier2-closer",
                         "bezier2-farther", "bezier3-line"]
    assert len(tiers) > 6 and all(t.startswith(("bezier2-downwind", "bezier2-base",
                                                "bezier3-racetrack")) for t in tiers[6:])
    # with a previous Bézier plan, the warm start comes first
    p0 = plan(st_, (0.0, 0.0), (1.5, -2.0), PARAMS)
    k = 10
    st1 = GuidanceState(p0.path.north_m[k], p0.path.east_m[k], p0.path.altitude_m[k],
                        p0.path.heading_rad[k])
    assert plan(st1, (0.0, 0.0), (1.5, -2.0), PARAMS, previous=p0).attempts[0].tier == \
        "warm-start"


@pytest.mark.parametrize("frac", [0.0, 0.3, 0.6, 0.8, 0.95])
def test_fap_time_sets_the_final_approach_length_by_the_headwind(frac):
    """``fap_time_s``: the final approach lasts T at the into-wind ground speed V_ss − W,
    L = clip(T (V_ss − W), FAP_MIN_M, fap_distance_m) (closed form of the wind triangle
    flown straight into the wind); 0 keeps the paper's fixed 60 ft."""
    from foilpath.guidance.plan import FAP_MIN_M
    v = PARAMS.v_ss_mps
    w = (frac * v, 0.0)  # to the north
    st = GuidanceState(-150.0, 40.0, 150.0, 0.0)
    cfg = PlannerConfig(fap_distance_m=30.0, fap_time_s=6.0)
    prob = make_problem(st, (0.0, 0.0), w, PARAMS, cfg, None)
    want = min(30.0, max(FAP_MIN_M, 6.0 * (v - frac * v)))
    assert prob.fap_distance_m == pytest.approx(want)
    if frac > 0.0:  # downwind (north) of the target
        assert prob.fap == pytest.approx([want, 0.0])
    paper = make_problem(st, (0.0, 0.0), w, PARAMS, PlannerConfig(), None)
    assert paper.fap_distance_m == pytest.approx(60 * FT)
    assert np.hypot(*paper.fap) == pytest.approx(60 * FT)


def test_fap_time_plan_ends_on_the_short_final_in_a_strong_wind():
    """In a 0.8 V_ss wind a fixed 30 m final approach alone takes 30 m / 1.5 m/s = 20 s
    (82 m of height): from 40 m upwind of the target and 80 m up, heading downwind, no
    path reaches that FAP (the best-effort Dubins path), while with ``fap_time_s`` = 6 s
    the final approach is 6 s x 1.5 m/s = 9.1 m and a Bézier plan nulls the miss."""
    v = PARAMS.v_ss_mps
    w = (0.8 * v, 0.0)
    st = GuidanceState(-40.0, 30.0, 80.0, 0.0)
    fixed = plan(st, (0.0, 0.0), w, PARAMS, PlannerConfig(fap_distance_m=30.0))
    assert fixed.kind == "dubins" and "no approach into the wind" in fixed.reason
    p = plan(st, (0.0, 0.0), w, PARAMS, PlannerConfig(fap_distance_m=30.0, fap_time_s=6.0))
    assert p.kind == "bezier"
    assert p.final_approach_point == pytest.approx([6.0 * 0.2 * v, 0.0], abs=1e-6)
    assert abs(p.predicted_miss_m) < PlannerConfig().z_r_m
    # the path ends on the target after the straight final approach into the wind (south)
    assert p.path.north_m[-1] == pytest.approx(0.0, abs=1e-6)
    assert math.cos(p.path.heading_rad[-1]) == pytest.approx(-1.0, abs=1e-6)


@pytest.mark.parametrize("ang_deg", [0.0, 25.0, -40.0, 70.0])
def test_approach_wind_lays_the_final_approach_and_crabs_through_the_cross_wind(ang_deg):
    """``approach_ne``: the FAP lies down the approach wind's direction, the planning wind
    keeps the kinematics, and the final approach's ground speed is the crab's of the
    wind triangle (closed form: √(V² − c²) + t, c and t the planning wind's components
    across and along the course FAP → target); along the wind itself it is V − W."""
    v = PARAMS.v_ss_mps
    w = np.array([3.0, 0.0])  # to the north
    a = math.radians(ang_deg)
    app = 0.7 * np.array([math.cos(a), math.sin(a)])  # a weaker wind of another direction
    st = GuidanceState(-150.0, 40.0, 150.0, 0.0)
    cfg = PlannerConfig(fap_distance_m=30.0, fap_time_s=4.0)
    prob = make_problem(st, (0.0, 0.0), tuple(w), PARAMS, cfg, None, approach_ne=tuple(app))
    down = app / np.hypot(*app)
    course = -down
    cross = w[0] * course[1] - w[1] * course[0]
    speed = math.sqrt(v * v - cross * cross) + float(w @ course)
    assert prob.downwind_unit == pytest.approx(down)
    assert prob.final_speed_mps == pytest.approx(speed)
    assert prob.fap == pytest.approx(down * min(30.0, 4.0 * speed))
    assert prob.wind == pytest.approx(w)
    if ang_deg == 0.0:
        assert prob.final_speed_mps == pytest.approx(v - 3.0)
    plain = make_problem(st, (0.0, 0.0), tuple(w), PARAMS, cfg, None)
    assert plain.downwind_unit == pytest.approx([1.0, 0.0])
    calm = make_problem(st, (0.0, 0.0), tuple(w), PARAMS, cfg, None, approach_ne=(0.0, 0.0))
    assert calm.downwind_unit == pytest.approx(plain.downwind_unit)
