"""Glide-slope control of the final approach (sim.settings.GlideSettings): the brake law
against the plant's trimmed polar, and its effect in closed loop."""

from __future__ import annotations

import re

import numpy as np
import pytest

from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.sim.glide_control import brake_polar, glide_brake
from foilpath.sim.results import EventKind
from foilpath.vehicle.reference import REFERENCE_VEHICLE, trim


def test_brake_polar_is_the_trim_of_the_plant():
    ds, vh, vz = brake_polar(REFERENCE_VEHICLE)
    assert ds[0] == 0.0 and ds[-1] == 1.0
    t = trim(REFERENCE_VEHICLE, 0.5)
    i = int(np.argmin(abs(ds - 0.5)))
    assert (vh[i], vz[i]) == (t.horizontal_speed_mps, t.sink_rate_mps)
    # braking steepens the glide over the whole range (what the control relies on)
    assert np.all(np.diff(vh / vz) < 0.0)


@pytest.mark.parametrize("delta", [0.0, 0.3, 0.55, 1.0])
def test_brake_law_inverts_the_polar_in_still_air(delta):
    """The deflection whose still-air glide ratio V_h/V_z equals dist/height is δ itself
    (linear interpolation between grid points: within a grid step's error)."""
    polar = brake_polar(REFERENCE_VEHICLE)
    t = trim(REFERENCE_VEHICLE, delta)
    height = 12.0
    dist = height * t.horizontal_speed_mps / t.sink_rate_mps
    assert glide_brake(dist, height, 0.0, 0.0, polar, 1.0) == pytest.approx(delta, abs=0.01)


def test_brake_law_in_a_headwind_and_at_its_limits():
    polar = brake_polar(REFERENCE_VEHICLE)
    t = trim(REFERENCE_VEHICLE, 0.4)
    w = -3.0  # 3 m/s on the nose
    dist = 10.0 * (t.horizontal_speed_mps + w) / t.sink_rate_mps
    assert glide_brake(dist, 10.0, w, 0.0, polar, 1.0) == pytest.approx(0.4, abs=0.01)
    assert glide_brake(1000.0, 10.0, 0.0, 0.0, polar, 1.0) == 0.0  # short: no brake
    assert glide_brake(0.5, 10.0, 0.0, 0.0, polar, 0.7) == 0.7  # long: the limit
    assert glide_brake(-2.0, 10.0, 0.0, 0.0, polar, 0.8) == 0.8  # target behind


@pytest.mark.parametrize("delta", [0.8, 0.9, 1.0])
def test_brake_law_backs_onto_a_target_behind_in_a_headwind_above_the_braked_airspeed(
        delta):
    """A headwind W above the braked airspeed V_h(δ): the vehicle facing into it drifts
    backwards at W − V_h(δ) over the ground, so a target ``dist`` < 0 behind it is met
    from ``height`` by the δ with (V_h(δ) − W) / V_z(δ) = dist / height (the polar read
    directly at δ, against the law's interpolation); a target behind that no brake reaches
    (W below every V_h) still gets the full brake."""
    polar = brake_polar(REFERENCE_VEHICLE)
    t = trim(REFERENCE_VEHICLE, delta)
    w = -(trim(REFERENCE_VEHICLE, 0.7).horizontal_speed_mps + 0.1)  # on the nose
    height = 15.0
    dist = height * (t.horizontal_speed_mps + w) / t.sink_rate_mps
    assert dist < 0.0
    assert glide_brake(dist, height, w, 0.0, polar, 1.0) == pytest.approx(delta, abs=0.01)
    assert glide_brake(dist, height, -3.0, 0.0, polar, 0.9) == 0.9


def test_a_vehicle_that_arrives_high_lands_nearer_with_glide_control():
    """The planner believes the vehicle sinks 8 % faster than it does (planner.kinematics),
    so it arrives high at the FAP and lands long; the glide control takes most of it out."""
    doc = load_scenario("paper-nominal").to_json()
    doc["estimator"] = {"kind": "true"}  # the true state and wind: only the polar is off
    doc["sensors"] = {"enabled": False}
    doc["planner"]["kinematics"] = {"v_z_mps": 4.11 * 1.08}
    doc["guidance"]["replan_period_s"] = 0.0
    doc["guidance"]["glide_homing_wind_ratio"] = 0.0  # the Bézier final approach's brake
    doc["guidance"]["glide_control"] = False
    doc["guidance"]["glide_reserve_m"] = 0.0
    off = simulate(build(parse_scenario(doc)))
    doc["guidance"]["glide_control"] = True
    on = simulate(build(parse_scenario(doc)))
    assert off.miss_distance_m > 8.0
    assert on.miss_distance_m < 0.5 * off.miss_distance_m
    assert any(e.kind == EventKind.GLIDE_CONTROL for e in on.events)
    assert not any(e.kind == EventKind.GLIDE_CONTROL for e in off.events)


def test_reserve_as_a_distance_along_the_final_approach():
    """``reserve_along_m``: the height that buys d metres of straight glide over the
    ground into a wind W is V_z d / (V − W) (Eqs. 6-7 on a straight leg), floored at
    ``reserve_m`` and capped at ``reserve_max_m``; off, the constant ``reserve_m``."""
    from foilpath.sim.settings import GlideSettings

    v, vz = 7.56, 4.11
    assert GlideSettings(reserve_m=6.0, reserve_along_m=0.0).reserve_height_m(v, vz, 5.0) == 6.0
    g = GlideSettings(reserve_m=4.0, reserve_along_m=10.0, reserve_max_m=20.0)
    assert g.reserve_height_m(v, vz, 0.0) == pytest.approx(max(4.0, 10.0 * vz / v))
    assert g.reserve_height_m(v, vz, 4.0) == pytest.approx(10.0 * vz / (v - 4.0))
    assert g.reserve_height_m(v, vz, 7.0) == 20.0  # capped (ground speed floor 0.25 V)
    # more height for the same distance as the headwind grows
    hs = [g.reserve_height_m(v, vz, w) for w in (1.0, 2.0, 3.0, 4.0, 5.0)]
    assert np.all(np.diff(hs) > 0.0)


def test_brake_commands_keep_the_turn_when_the_symmetric_brake_yields():
    """Each brake is the turn's share plus δ_s, clipped at 1: with δ_s = 1 the clip
    eats the whole turn (right − left = 0), with δ_s ≤ 1 − |δ_a| (steering priority)
    right − left = δ_a exactly."""
    from foilpath.sim.glide_control import brake_commands

    left, right = brake_commands(0.5, 1.0)
    assert right - left == 0.0
    for da in (-0.7, -0.2, 0.3, 0.6):
        for ds in (0.0, 0.2, 1.0):
            left, right = brake_commands(da, min(ds, 1.0 - abs(da)))
            assert right - left == pytest.approx(da)
            assert 0.0 <= left <= 1.0 and 0.0 <= right <= 1.0


def _straight_plan(v=7.56, vz=4.11, t_end=20.0):
    from foilpath.guidance.plan import Plan, PlanPath

    t = np.linspace(0.0, t_end, 101)
    path = PlanPath(t, v * t, np.zeros_like(t), 100.0 - vz * t, np.zeros_like(t))
    return Plan(kind="drift", n_curves=0, control_points=np.zeros((0, 4, 2)),
                final_approach_point=np.array([v * t_end, 0.0]), path=path,
                predicted_miss_m=0.0, max_yaw_rate_rad_s=0.0,
                min_terrain_clearance_m=np.inf, solve_time_s=0.0, evaluations=0)


def test_height_above_the_nearest_plan_point_reads_a_lead_on_the_timeline():
    """On a straight plan flown at V, sinking V_z: a vehicle Δt ahead of the timeline at
    the timeline's height is V_z Δt high for where it is; on the timeline, 0; beyond the
    search window (8 s ahead) the lead is not seen."""
    from foilpath.sim.reference import ActivePlan

    v, vz = 7.56, 4.11
    a = ActivePlan(_straight_plan(v, vz), 0.0, 0.02)
    t = 5.0
    h_t = 100.0 - vz * t
    assert a.height_above_nearest(t, v * t, 0.0, h_t) == pytest.approx(0.0, abs=1e-9)
    for lead in (1.0, 2.6, 4.0):
        got = a.height_above_nearest(t, v * (t + lead), 0.0, h_t)
        assert got == pytest.approx(vz * lead, abs=vz * 0.2 / 2 + 1e-9)  # sample spacing
    assert a.height_above_nearest(t, v * (t + 12.0), 0.0, h_t) == pytest.approx(vz * 8.0,
                                                                               abs=0.5)
    assert a.height_above_nearest(t, v * t, 0.0, h_t - 3.0) == pytest.approx(-3.0)


def test_energy_brake_takes_out_the_height_a_cut_turn_leaves_at_the_fap():
    """Four ``paper-flat`` draws (seed 2014; gusts, moving-average estimator) in which
    the vehicle cuts its last turn (the MPC's 1.4 s preturn), gets seconds ahead of the
    plan's timeline and, without the energy brake, reaches the FAP so high for the
    distance left that the glide-slope brake saturates and it lands long (measured:
    17-19 m for two of them).  With the brake before the FAP (``energy_gain_per_m``) the
    glide needed at the FAP (distance to go over height) is flatter, and the misses
    smaller on average; steering priority in both arms."""
    from foilpath.campaign.montecarlo import make_run_scenario
    from foilpath.campaign.spec import load_campaign, parse_campaign

    doc = load_campaign("paper-flat").with_overrides(seed=2014).to_json()
    out = {}
    for gain in (0.0, 0.1):
        doc["base"].setdefault("guidance", {}).update(
            {"glide_steering_priority": True, "glide_energy_gain_per_m": gain,
             "glide_homing_wind_ratio": 0.0})  # the brakes of the Bézier plans
        camp = parse_campaign(doc, "energy")
        misses, ratios = [], []
        for i in (4, 6, 23, 39):
            r = simulate(build(make_run_scenario(camp, i, "bezier")))
            misses.append(r.miss_distance_m)
            ev = next(e for e in r.events if e.kind == EventKind.GLIDE_CONTROL)
            m = re.search(r"([-\d.]+) m to go from ([-\d.]+) m", ev.detail)
            ratios.append(float(m.group(1)) / float(m.group(2)))
        out[gain] = (np.mean(misses), np.mean(ratios))
    assert out[0.1][0] < 0.8 * out[0.0][0]
    assert out[0.1][1] > out[0.0][1]
