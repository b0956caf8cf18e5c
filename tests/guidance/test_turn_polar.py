"""The planner's turn-dependent kinematics (``PlannerConfig.turn_dependent_speed``): the
kernel flies each segment at the identified steady-turn airspeed V_h(ψ̇) and sink V_z(ψ̇)
(docs/vehicle.md §4).  Checked against the 6DOF plant's own steady turns (an independent
answer), against the default's formulas when the polar is flat, and route against route
(compiled callbacks vs NLopt's Python wrapper, bit for bit)."""

import math

import numpy as np
import pytest

from foilpath.environment.terrain import Heightfield
from foilpath.guidance import cost as K
from foilpath.guidance import planner as P
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.scenario import build, parse_scenario
from foilpath.vehicle.parameters import KinematicParams
from foilpath.vehicle.reference import REFERENCE_FIT, REFERENCE_VEHICLE, steady_turn

KIN = REFERENCE_FIT.kinematic
N_PER, N_FA = 50, 10
_NO_CLOCK_S = 3600.0
KAPPA = 0.5523
"""Control distance of the cubic Bézier quarter circle, × R (radius error < 0.03 %)."""


def _quarter_circle(radius_m, kin, polar):
    """Kernel on a right quarter circle of radius R (north → east) in still air from
    200 m; returns (time, altitude lost) at the end of the curve and the ``out`` vector."""
    x = np.array([KAPPA * radius_m, KAPPA * radius_m])
    geo = np.array([[0.0, 0.0], [1.0, 0.0], [radius_m, radius_m], [0.0, -1.0],
                    [radius_m, radius_m + 30.0], [0.0, 0.0]])
    scal = np.zeros(K.N_SCAL)
    scal[K.S_V], scal[K.S_VZ], scal[K.S_KYR] = kin.v_ss_mps, kin.v_z_mps, kin.k_yr_m_per_rad
    scal[K.S_Z0], scal[K.S_PSI0] = 200.0, 0.0
    scal[K.S_FA_SPEED], scal[K.S_FA_HEADING] = kin.v_ss_mps, 0.5 * math.pi
    scal[K.S_BUFFER], scal[K.S_ZR], scal[K.S_KM], scal[K.S_KCP] = 5.0, 0.6, 1e-3, 1e-3
    heights, scal[K.S_HN0], scal[K.S_HE0], scal[K.S_HDN], scal[K.S_HDE] = (
        Heightfield.flat().kernel_args)
    scal[K.S_VH1:K.S_VZ2 + 1] = kin.turn_polar
    scal[K.S_RATE_CAP] = kin.yaw_rate_max_rad_s
    scal[K.S_TURN] = 1.0 if polar else 0.0
    path = np.zeros((K.path_rows(1, N_PER, N_FA), 5))
    out = np.zeros(K.OUT_SIZE + K.RATE_GROUPS)
    K.evaluate_packed(x, 1, N_PER, N_FA, geo, scal, heights, path, out)
    return path[N_PER - 1, K.COL_T], 200.0 - path[N_PER - 1, K.COL_Z], path, out


@pytest.mark.parametrize("brake", [0.5, 0.9])
def test_quarter_circle_matches_the_plants_steady_turn(brake):
    """Fly one brake down on the 6DOF (brake levels the polar was not fitted on): radius
    R = V_h/|ψ̇|.  On a quarter circle of that radius the polar model's time and height
    lost agree with the plant's (π/2)/|ψ̇| and V_z (π/2)/|ψ̇| within 3 %; the constant-
    airspeed default is more than 10 % early (the vehicle falls behind its timeline)."""
    t = steady_turn(REFERENCE_VEHICLE, brake)
    radius = t.horizontal_speed_mps / abs(t.yaw_rate_rad_s)
    t_plant = 0.5 * math.pi / abs(t.yaw_rate_rad_s)
    h_plant = t.sink_rate_mps * t_plant
    t_pol, h_pol, _, _ = _quarter_circle(radius, KIN, True)
    t_def, _, _, _ = _quarter_circle(radius, KIN, False)
    assert t_pol == pytest.approx(t_plant, rel=0.03)
    assert h_pol == pytest.approx(h_plant, rel=0.03)
    assert t_def < 0.9 * t_plant


def test_flat_polar_is_the_constant_speed_model_without_k_yr():
    """With a flat polar the switch changes only the sink law: same timeline and
    geometry as the default; altitude lost V_z t (no k_yr Δψ term).  With the switch off
    the polar's values do not matter at all (bit for bit)."""
    flat = KinematicParams(v_ss_mps=7.56, v_z_mps=4.11, k_yr_m_per_rad=3.0,
                           turn_polar=(0.0, 0.0, 0.0, 0.0))
    _, _, p_on, _ = _quarter_circle(15.0, flat, True)
    _, _, p_off, _ = _quarter_circle(15.0, flat, False)
    np.testing.assert_allclose(p_on[:, K.COL_T], p_off[:, K.COL_T], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(p_on[:, K.COL_N], p_off[:, K.COL_N])
    np.testing.assert_allclose(200.0 - p_on[:, K.COL_Z], 4.11 * p_on[:, K.COL_T], rtol=1e-12)
    _, _, p_ref, o_ref = _quarter_circle(15.0, KIN, False)
    _, _, p_flat, o_flat = _quarter_circle(15.0, KinematicParams(
        v_ss_mps=KIN.v_ss_mps, v_z_mps=KIN.v_z_mps, k_yr_m_per_rad=KIN.k_yr_m_per_rad,
        yaw_rate_max_rad_s=KIN.yaw_rate_max_rad_s, turn_polar=(0.0, 0.0, 0.0, 0.0)), False)
    assert p_ref.tobytes() == p_flat.tobytes() and o_ref.tobytes() == o_flat.tobytes()


def test_polar_keeps_the_geometry_and_rate_constraints():
    """The option changes time and altitude only: path points and the yaw-rate outputs
    (constraints) are the constant-airspeed ones."""
    _, _, p_on, o_on = _quarter_circle(12.0, KIN, True)
    _, _, p_off, o_off = _quarter_circle(12.0, KIN, False)
    np.testing.assert_array_equal(p_on[:, K.COL_N:K.COL_Z], p_off[:, K.COL_N:K.COL_Z])
    np.testing.assert_array_equal(o_on[K.OUT_MAX_RATE], o_off[K.OUT_MAX_RATE])
    np.testing.assert_array_equal(o_on[K.OUT_SIZE:], o_off[K.OUT_SIZE:])
    assert p_on[-1, K.COL_T] > p_off[-1, K.COL_T]


@pytest.mark.parametrize("nc,state,wind", [
    (1, GuidanceState(-300.0, 100.0, 152.4, 0.0), (3.0, 0.0)),
    (2, GuidanceState(-50.0, 60.0, 152.4, 2.0), (-4.0, 2.0)),
])
def test_native_and_wrapper_agree_with_the_polar(nc, state, wind):
    """Both optimiser routes visit the same points with the option on (bit for bit)."""
    P.warmup()
    cfg = PlannerConfig(attempt_time_cap_s=_NO_CLOCK_S, total_time_cap_s=_NO_CLOCK_S,
                        turn_dependent_speed=True)
    prob = P.make_problem(state, (0.0, 0.0), wind, KIN, cfg, None)
    x0 = next(g[2] for g in P.initial_guesses(prob) if g[1] == nc)
    for use_native in (True, False):
        P._attempt(prob, "warm-up", nc, x0, _NO_CLOCK_S, 3, use_native=use_native)
    a_nat, _, x_nat = P._attempt(prob, "t", nc, x0, _NO_CLOCK_S, 400, use_native=True)
    a_py, _, x_py = P._attempt(prob, "t", nc, x0, _NO_CLOCK_S, 400, use_native=False)
    assert a_nat.evaluations == a_py.evaluations > 1
    assert (x_nat is None) == (x_py is None)
    if x_nat is not None:
        assert x_nat.tobytes() == x_py.tobytes() and a_nat.z_miss_m == a_py.z_miss_m


def test_plan_timeline_is_longer_in_turns_and_the_option_reaches_the_scenario():
    """A plan with the option on takes longer than the default's through its turns; the
    scenario's ``planner.turn_dependent_speed`` switches it (``PlannerConfig`` default
    off; both guidance profiles turn it on, sim.settings.SHARED_PLANNER)."""
    st = GuidanceState(-120.0, 80.0, 152.4, 1.5)
    off = P.plan(st, (0.0, 0.0), (2.0, 0.0), KIN, PlannerConfig())
    on = P.plan(st, (0.0, 0.0), (2.0, 0.0), KIN, PlannerConfig(turn_dependent_speed=True))
    assert off.kind == on.kind == "bezier"
    assert on.path.t_s[-1] > off.path.t_s[-1]
    doc = {"schema_version": 1, "name": "t", "terrain": {"builtin": "flat"},
           "target": {"north_m": 0.0, "east_m": 0.0},
           "handoff": {"north_m": -120.0, "east_m": 0.0, "altitude_m": 152.4,
                       "heading_deg": 0.0}}
    assert PlannerConfig().turn_dependent_speed is False
    assert build(parse_scenario(doc)).planner.turn_dependent_speed is True
    doc["planner"] = {"turn_dependent_speed": False}
    assert build(parse_scenario(doc)).planner.turn_dependent_speed is False


def test_python_kinematic_model_with_the_polar():
    """``kinematics.step_exact`` / ``rhs`` with ``turn_dependent``: a steady circle at the
    polar's V_h, V_z (radius V_h/ψ̇ closes after 2π/ψ̇); off, Eq. 6-7 as before."""
    from foilpath.guidance import kinematics

    r = 0.5
    period = 2.0 * math.pi / r
    x = kinematics.step_exact(np.array([0.0, 0.0, 300.0, 0.0]), (r, 0.0, 0.0, 0.0), period,
                              KIN, turn_dependent=True)
    assert np.allclose(x[:2], 0.0, atol=1e-9)
    assert 300.0 - x[2] == pytest.approx(KIN.turn_sink_rate(r) * period, rel=1e-12)
    half = kinematics.step_exact(np.array([0.0, 0.0, 300.0, 0.0]), (r, 0.0, 0.0, 0.0),
                                 0.5 * period, KIN, turn_dependent=True)
    assert half[1] == pytest.approx(2.0 * KIN.turn_horizontal_speed(r) / r, rel=1e-12)
    d = kinematics.rhs(0.0, x, (r, 0.0, 0.0, 0.0), KIN)
    assert d[2] == -(KIN.v_z_mps + KIN.k_yr_m_per_rad * r)
    d_on = kinematics.rhs(0.0, x, (r, 0.0, 0.0, 0.0), KIN, turn_dependent=True)
    assert math.hypot(d_on[0], d_on[1]) == pytest.approx(KIN.turn_horizontal_speed(r))
