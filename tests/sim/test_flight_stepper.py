"""The closed loop as a stepped sequence (issue 13 §4): ``Flight`` driven by a caller gives
the same flight as ``simulate``; a caller can stop it between steps; the replanning
policy's timers; one prediction of the state 1 s ahead."""

from __future__ import annotations

import math

import numpy as np
import pytest

from foilpath.guidance.kinematics import rhs
from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import Flight, simulate
from foilpath.sim.reference import predict_state
from foilpath.sim.results import EventKind, ReplanReason
from foilpath.vehicle.parameters import KinematicParams


def _gusty(seed=3, **guidance):
    doc = load_scenario("paper-nominal").to_json()
    doc["wind"] = {"speed_mps": 4.0, "from_deg": 200.0,
                   "gusts": {"model": "paper", "sigma_speed_mps": 1.2, "sigma_direction_deg": 30}}
    doc["estimator"] = {"kind": "moving-average"}
    doc["simulation"]["seed"] = seed
    doc["guidance"].update(guidance)
    return build(parse_scenario(doc))


def test_updates_reassemble_the_simulate_result_bit_for_bit():
    setup = _gusty()
    ref = simulate(setup)
    f = Flight(setup)
    plans, events, hist = [], [], {k: [] for k in ref.histories}
    ups = list(f.updates(every_steps=37))
    for u in ups:
        plans += u.plans
        events += u.events
        for k, v in u.history.items():
            hist[k].append(v)
    assert ups[-1].done and not any(u.done for u in ups[:-1])
    r = f.result()
    assert r.miss_distance_m == ref.miss_distance_m
    assert [p.t_s for p in plans] == [p.t_s for p in ref.plans]
    assert [(e.t_s, e.kind, e.detail) for e in events] == [
        (e.t_s, e.kind, e.detail) for e in ref.events]
    for k, v in ref.histories.items():
        assert np.array_equal(np.concatenate(hist[k]), v), k


def test_a_caller_can_stop_between_steps_and_an_unfinished_flight_has_no_result():
    f = Flight(_gusty())
    it = f.updates(every_steps=50)
    first = next(it)
    assert not first.done and first.t_s == pytest.approx(1.0)
    it.close()  # the caller stops: no further step is taken
    t_stop = f.s.t
    assert not f.done and t_stop == pytest.approx(1.0)
    with pytest.raises(RuntimeError, match="not ended"):
        f.result()


def test_event_kinds_and_reasons_are_the_named_enums():
    r = simulate(_gusty())
    assert all(isinstance(e.kind, EventKind) for e in r.events)
    assert all(isinstance(p.reason, ReplanReason) for p in r.plans)
    # one spelling: the refresh reason is the enum's (once "Dubins refresh" vs "dubins refresh")
    assert {str(p.reason) for p in r.plans} <= {m.value for m in ReplanReason}


def test_periodic_attempts_do_not_hold_off_the_eq_14_trigger():
    """With a periodic attempt every second and a 2 s minimum interval, the tracking-error
    trigger must still fire: the interval runs from the last tracking-error replan or plan
    switch, not from the last periodic attempt (it used to be reset every second)."""
    fired = flights = 0
    for seed in (3, 4, 5, 6, 7):
        # the homing approach off: in a 4 m/s wind it takes over and replanning stops
        r = simulate(_gusty(seed=seed, d_tol_m=3.0, d_0_m=1.0, glide_homing_wind_ratio=0.0))
        if r.plans[0].plan.kind != "bezier":
            continue  # no periodic refresh without a Bézier plan to refresh
        flights += 1
        reasons = [p.reason for p in r.plans]
        assert ReplanReason.PERIODIC in reasons or any(
            e.kind == EventKind.PERIODIC_REPLAN for e in r.events)
        fired += reasons.count(ReplanReason.TRACKING_ERROR)
    assert flights >= 3 and fired >= 3


@pytest.mark.parametrize("r_yaw", [0.0, 0.3, -0.76])
def test_predicted_state_is_the_kinematic_model_integrated_over_the_lead(r_yaw):
    """predict_state (the one prediction every replan starts from) against a fine Euler
    integration of Eqs. 6-7 (foilpath.guidance.kinematics.rhs) at constant yaw rate."""
    kin = KinematicParams()
    wind = (2.0, -1.5)
    x = np.array([10.0, -20.0, 120.0, 0.4])
    n = 20000
    dt = 1.0 / n
    for _ in range(n):
        x = x + dt * rhs(0.0, x, (r_yaw, wind[0], wind[1], 0.0), kin)
    p = predict_state(10.0, -20.0, 120.0, 0.4, r_yaw, wind, kin, 1.0)
    assert (p.north_m, p.east_m, p.altitude_m) == pytest.approx(tuple(x[:3]), abs=1e-3)
    assert math.remainder(p.heading_rad - x[3], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert -math.pi < p.heading_rad <= math.pi


@pytest.mark.parametrize("periodic_fallback", [False, True])
def test_periodic_refreshes_replace_a_bezier_plan_only_by_a_bezier_or_drift_plan(
        periodic_fallback):
    """Sec. II.D "a previous valid path may be kept": a periodic refresh (quick, or in full
    once the plan is older than full_refresh_after_s) that finds no Bézier path keeps the
    plan being flown instead of switching to a fallback; with ``periodic_fallback`` (the
    default) except for the Dubins fallback of a negative Eq. 12 margin, the target out of
    reach (tests/sim/test_dubins_endings.py)."""
    n_periodic = 0
    for seed in (3, 4, 5, 6):
        r = simulate(_gusty(seed=seed, full_refresh_after_s=1.5,
                            periodic_fallback=periodic_fallback))
        for prev, rec in zip(r.plans, r.plans[1:]):
            if rec.reason == ReplanReason.PERIODIC and prev.plan.kind == "bezier":
                n_periodic += 1
                assert rec.plan.kind in ("bezier", "drift") or (
                    periodic_fallback and rec.plan.kind == "dubins"
                    and rec.plan.altitude_margin_m < 0.0)
    # the count only shows the case occurs (measured 10 and 12 on an AVX2 machine, 9 with
    # numpy's transcendental functions an ulp off, tests/ulp_audit.py: flights differ
    # across CPUs, docs/develop.md "Across machines"); the property is the loop's assert
    assert n_periodic >= 6
