"""Closed-loop drops in a wind above the airspeed (issue 13 §1) on the 6DOF plant.

The crab compensation once took the downwind root of the wind triangle on a final
approach that drifts backwards (the canopy turned ~180° just before the final approach;
the embedded ``high-wind`` scenario missed by 75.5 m), and the planner planned in a wind
of 0.95 V_ss that was not there.  These flights fail if either comes back.
"""

import math

import numpy as np
import pytest

from foilpath.environment.gusts import PaperGustConfig
from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import SteadyWind
from foilpath.guidance.high_wind import drift_plan
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.scenario import build, load_scenario, parse_scenario, reference_kinematics
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.sim.reference import ActivePlan

PARAMS = reference_kinematics()
V = PARAMS.v_ss_mps


def _into_wind_deg(r):
    return abs(r.landing_heading_rel_wind_deg)


def test_crab_compensation_faces_the_wind_on_a_backward_drift():
    """On the final leg of a drift plan (ground course downwind, yaw into the wind) the
    desired yaw with crab compensation is the into-wind root, not the downwind one."""
    st = GuidanceState(-250.0, 0.0, 150.0, 0.0)
    wind = (9.0, 0.0)  # blowing to the north
    p = drift_plan(st, (0.0, 0.0), wind, PARAMS, PlannerConfig())
    a = ActivePlan(p, 0.0, 0.02)
    a.wind_now = wind
    a.v_air = V
    t_final = np.linspace(p.path.t_s[-1] - 0.8 * p.extras["final_leg_s"], p.path.t_s[-1] - 1.0,
                          20)
    des = np.asarray(a(t_final))
    rel = np.degrees(np.abs(np.angle(np.exp(1j * (des - math.pi)))))  # into the wind: 180°
    assert np.all(rel < 5.0)


def test_embedded_high_wind_scenario_lands_near_the_target_into_the_wind():
    """9 m/s (1.19 V_ss) from the south, hand-off 250 m upwind, 150 m up: was 75.5 m.
    The drift approach flies until the homing approach takes over (measured 2026-12-22:
    at 8 s, landing 0.0 m off; 9.6 m with the homing approach off).  The sample flies
    simulated sensors and the ``gnss-heading`` estimator since issue 32 (measured
    2026-12-24: 2.4 m off); the drift approach alone is checked with the true state and
    wind: with the sensors it circles once at 14 s and lands 41 m off (docs/sensing.md,
    "Samples fly with sensors on")."""
    r = simulate(build(load_scenario("high-wind")))
    assert r.miss_distance_m <= 15.0
    assert _into_wind_deg(r) <= 45.0
    kinds = [rec.plan.kind for rec in r.plans]
    assert all(k == "drift" for k in kinds[:-1]) and kinds[-1] in ("drift", "homing")
    doc = load_scenario("high-wind").to_json()
    doc["estimator"] = {"kind": "true"}
    doc["sensors"] = {"enabled": False}
    doc["guidance"]["glide_homing_wind_ratio"] = 0.0
    off = simulate(build(parse_scenario(doc)))
    assert all(rec.plan.kind == "drift" for rec in off.plans)
    assert off.miss_distance_m <= 15.0 and _into_wind_deg(off) <= 45.0


def _setup(state, wind, seed=3, **kw):
    return FlightSetup(name="hw", seed=seed, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
                       state=state, mean_wind=SteadyWind(*wind), **kw)


@pytest.mark.parametrize("state, wind", [
    (GuidanceState(-230.0, 40.0, 130.0, 2.0), (1.07 * V, 0.0)),
    (GuidanceState(30.0, -300.0, 170.0, -2.5), (0.0, 1.32 * V)),
    (GuidanceState(-160.0, -200.0, 150.0, 0.5), (0.85 * V, 0.85 * V)),
])
def test_upwind_hand_offs_in_steady_high_wind_land_within_40_m_into_the_wind(state, wind):
    r = simulate(_setup(state, wind))
    assert r.miss_distance_m <= 40.0
    assert _into_wind_deg(r) <= 45.0


def test_high_wind_flight_is_bit_identical_for_the_same_seed():
    st, w = GuidanceState(-230.0, 40.0, 130.0, 2.0), (1.07 * V, 0.0)
    a = simulate(_setup(st, w, gusts=PaperGustConfig(), estimator={"kind": "moving-average"}))
    b = simulate(_setup(st, w, gusts=PaperGustConfig(), estimator={"kind": "moving-average"}))
    assert a.miss_distance_m == b.miss_distance_m
    assert np.array_equal(a.histories["yaw_rad"], b.histories["yaw_rad"])
