"""The release phases (issue 30; sim/release.py, docs/release.md): the deployment model
against independent integrations and its closed-form limits, the helpers, and whole
drops from the release point."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import LayeredProfile, SteadyWind
from foilpath.guidance.plan import GuidanceState
from foilpath.scenario import ScenarioError, build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.sim.release import (
    G0,
    PHASE_CODES,
    PHASES,
    ForecastError,
    ReleasePoint,
    ReleaseSettings,
    crab_heading,
    deployment,
    em_point,
    mean_wind_below,
    perturbed_profile,
)
from foilpath.sim.settings import FlareSettings, GuidanceSettings
from foilpath.units import wind_vector


def _integrate_opening(va, vc, tau, vt, T, n=200_000):
    """The opening by explicit integration of the two ODEs (independent of the closed
    forms): dV/dt = −(V − V_c)/τ for the airspeed, dv/dt = g (1 − v²/v_t²) for the fall."""
    dt = T / n
    V, v, x, z = va, 0.0, 0.0, 0.0
    for _ in range(n):
        # midpoint rule
        Vm = V - 0.5 * dt * (V - vc) / tau
        vm = v + 0.5 * dt * G0 * (1.0 - v * v / (vt * vt))
        x += Vm * dt
        z += vm * dt
        V -= dt * (Vm - vc) / tau
        v += dt * G0 * (1.0 - vm * vm / (vt * vt))
    return x, z


def test_deployment_matches_a_hand_integration():
    rp = ReleasePoint(0.0, 0.0, 1500.0, math.radians(30.0), aircraft_speed_mps=65.0,
                      opening_time_s=4.0)
    cfg = ReleaseSettings()
    d = deployment(rp, 7.9, SteadyWind(0.0, 0.0), cfg)
    x, z = _integrate_opening(65.0, 7.9, 4.0 * cfg.opening_speed_time_fraction,
                              cfg.opening_fall_speed_mps, 4.0)
    assert d.forward_throw_m == pytest.approx(x, rel=1e-6)
    assert d.height_loss_m == pytest.approx(z, rel=1e-6)
    assert d.altitude_m == pytest.approx(1500.0 - z, rel=1e-9)
    # along the track: 30 deg east of north
    assert d.north_m == pytest.approx(x * math.cos(math.radians(30.0)), rel=1e-6)
    assert d.east_m == pytest.approx(x * math.sin(math.radians(30.0)), rel=1e-6)


def test_deployment_limits():
    """Short openings fall freely (g T² / 2), long ones at the terminal speed
    (v_t T − v_t² ln 2 / g); the throw is V_c T + (V_a − V_c) τ (1 − e^-3)."""
    cfg = ReleaseSettings(opening_fall_speed_mps=25.0)
    short = deployment(ReleasePoint(0, 0, 1000, 0.0, 65.0, 0.05), 8.0, SteadyWind(), cfg)
    assert short.height_loss_m == pytest.approx(0.5 * G0 * 0.05 ** 2, rel=1e-4)
    long_ = deployment(ReleasePoint(0, 0, 5000, 0.0, 65.0, 60.0), 8.0, SteadyWind(), cfg)
    assert long_.height_loss_m == pytest.approx(25.0 * 60.0 - 25.0 ** 2 * math.log(2) / G0,
                                                rel=1e-9)
    # τ = T/3: the decay is 1 − e^-3 complete at full inflation whatever T
    assert long_.forward_throw_m == pytest.approx(8.0 * 60 + 57.0 * 20.0 * (1 - math.exp(-3)),
                                                  rel=1e-9)
    # the HAHO training figure of the reference notes: forward throw ~150-300 m at these
    # exit speeds; ours for 65 m/s (126 kt) and 4 s
    d = deployment(ReleasePoint(0, 0, 1000, 0.0), 7.9, SteadyWind(), ReleaseSettings())
    assert 80.0 < d.forward_throw_m < 300.0


def test_deployment_drifts_with_the_wind():
    w = SteadyWind.from_meteorological(5.0, 270.0)  # from the west: air moves east
    a = deployment(ReleasePoint(0, 0, 1000, 0.0), 7.9, w)
    b = deployment(ReleasePoint(0, 0, 1000, 0.0), 7.9, SteadyWind())
    assert a.east_m - b.east_m == pytest.approx(5.0 * 4.0)
    assert a.north_m == pytest.approx(b.north_m)


@pytest.mark.parametrize("course_deg", [0.0, 45.0, 170.0, -100.0])
@pytest.mark.parametrize("wind", [(0.0, 0.0), (3.0, -2.0), (-4.0, 5.0)])
def test_crab_heading_makes_the_course(course_deg, wind):
    v = 7.5
    chi = math.radians(course_deg)
    psi = crab_heading(chi, wind, v)
    g = (v * math.cos(psi) + wind[0], v * math.sin(psi) + wind[1])
    # the ground velocity points along the course (forward, not backward)
    assert math.atan2(g[1], g[0]) == pytest.approx(math.atan2(math.sin(chi), math.cos(chi)),
                                                   abs=1e-9)


def test_forecast_error_profile():
    base = LayeredProfile.from_meteorological([0, 1000], [4.0, 8.0], [180.0, 180.0])
    f = perturbed_profile(base, ForecastError(1.2, 20.0, 100.0))
    # at 600 m the shifted profile reads the base at 500 m: 6 m/s from 180 -> 7.2 from 200
    exp = wind_vector(7.2, 200.0)
    assert f.at(600.0) == pytest.approx(exp, abs=1e-12)
    assert perturbed_profile(base, ForecastError()) is base


def test_em_point_upwind_by_the_terminal_drift():
    cfg = ReleaseSettings()
    w = SteadyWind.from_meteorological(4.0, 0.0)  # from the north: air moves south
    c, r, text = em_point((100.0, 50.0), w, cfg, 4.0)
    t_d = cfg.decision_altitude_m / 4.0
    assert c == pytest.approx((100.0 + 4.0 * t_d, 50.0))
    assert r == cfg.em_radius_m
    assert "upwind" in text
    # layered: the mean below the decision altitude (linear 2 -> 6 m/s over 0..640 m:
    # mean 3 m/s over 0..320 m)
    lay = LayeredProfile.from_meteorological([0, 640], [2.0, 6.0], [0.0, 0.0])
    assert mean_wind_below(lay, 320.0)[0] == pytest.approx(-3.0)


def test_em_point_clears_terrain():
    """A ridge under the upwind centre: the pattern moves toward the target until the
    ground under it is ``terrain_margin_m`` below the decision altitude."""
    n = np.linspace(-3000, 3000, 121)  # rows north, 50 m apart
    hh = np.where(np.abs(n[:, None] - 410.0) < 150.0, 300.0, 0.0) * np.ones((1, 121))
    hf = Heightfield(hh, -3000.0, -3000.0, 50.0, 50.0)
    cfg = ReleaseSettings()
    w = SteadyWind.from_meteorological(4.0, 0.0)
    c, r, text = em_point((0.0, 0.0), w, cfg, 4.0, hf)
    ang = np.linspace(0, 2 * np.pi, 48)
    for rr in (0.0, r):
        hs = hf.height(c[0] + rr * np.cos(ang), c[1] + rr * np.sin(ang))
        assert np.nanmax(hs) <= cfg.decision_altitude_m - cfg.terrain_margin_m
    assert c[0] < 260.0 and "clear the terrain" in text


def _flat_setup(rp, prof, **kw):
    return FlightSetup(name="release", seed=3, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
                       state=GuidanceState(0, 0, 100, 0), mean_wind=prof, release=rp,
                       max_time_s=900.0, **kw)


LAYERS = LayeredProfile.from_meteorological([0, 300, 1000], [3.0, 4.0, 5.0],
                                            [180.0, 200.0, 230.0])


def test_whole_drop_phases_in_order():
    g = GuidanceSettings(flare=FlareSettings(height_m=6.0))
    r = simulate(_flat_setup(ReleasePoint(-1000.0, -200.0, 1000.0, 0.0), LAYERS, guidance=g))
    names = [p.phase for p in r.phases]
    assert names == ["deployment", "homing", "energy-management", "terminal", "flare"]
    starts = [p.start_s for p in r.phases]
    assert starts == sorted(starts) and starts[0] == 0.0 and starts[1] == 4.0
    cfg = ReleaseSettings()
    hand = r.phases[3]
    assert cfg.decision_altitude_m - 10.0 < hand.start_altitude_m <= cfg.try_altitude_m + 1.0
    # each change is an event of kind phase, with its reason
    ev = [e for e in r.events if e.kind == "phase"]
    assert [e.detail.split(":")[0] for e in ev] == names
    assert "surplus height" in r.phases[2].reason
    # the phase history: codes in flight order, never going back
    ph = r.histories["phase"]
    assert np.all(np.diff(ph) >= 0) and ph[0] == PHASE_CODES["homing"]
    assert set(np.unique(ph)) == {1, 2, 3, 4}
    # the terminal plan is made at the hand-off, not before
    assert r.plans[0].t_s == pytest.approx(hand.start_s)
    assert r.miss_distance_m < 30.0 and r.landed_into_wind
    doc = r.to_json(with_histories=False)
    assert [p["phase"] for p in doc["phases"]] == names
    assert doc["deployment"]["height_loss_m"] > 0.0
    json.dumps(doc)


def test_no_surplus_homes_straight_to_the_target():
    r = simulate(_flat_setup(ReleasePoint(-3500.0, 0.0, 800.0, 0.0), LAYERS))
    names = [p.phase for p in r.phases]
    assert "energy-management" not in names
    assert names[:3] == ["deployment", "homing", "terminal"]
    assert "no surplus height" in r.phases[1].reason


def test_high_wind_holds_into_the_wind():
    strong = SteadyWind.from_meteorological(9.0, 180.0)  # above 1.05 V_ss
    r = simulate(_flat_setup(ReleasePoint(-500.0, 0.0, 600.0, 0.0), strong))
    assert "holding into the wind" in r.phases[1].reason and "forecast" in r.phases[1].reason
    assert r.phases[2].phase == "terminal"
    # while holding, the vehicle faced south (into a wind from the south)
    sel = r.histories["phase"] == PHASE_CODES["homing"]
    yaw = r.histories["yaw_rad"][sel][-20:]
    assert np.all(np.abs(np.cos(yaw) + 1.0) < 0.05)


def test_hand_off_flights_keep_their_json():
    r = simulate(build(load_scenario("paper-nominal")))
    assert [p.phase for p in r.phases][0] == "terminal"
    doc = r.to_json(with_histories=False)
    assert "phases" not in doc and "deployment" not in doc
    assert not any(e.kind == "phase" for e in r.events)
    assert set(np.unique(r.histories["phase"])) <= {3, 4}


def test_scenario_needs_one_start():
    doc = json.loads(json.dumps(load_scenario("paper-flat-release").to_json()))
    doc["handoff"] = {"north_m": 0, "east_m": 0, "altitude_m": 100, "heading_deg": 0}
    with pytest.raises(ScenarioError, match="exactly one of 'handoff'"):
        parse_scenario(doc)
    del doc["handoff"], doc["release"]
    with pytest.raises(ScenarioError, match="exactly one of 'handoff'"):
        parse_scenario(doc)


def test_scenario_release_settings_checked():
    doc = load_scenario("paper-flat-release").to_json()
    doc["release_guidance"]["em_pattern"] = "loop"
    with pytest.raises(ScenarioError, match="release_guidance.em_pattern"):
        parse_scenario(doc)
    doc["release_guidance"]["em_pattern"] = "racetrack"
    doc["release_guidance"]["try_altitude_m"] = 100.0
    with pytest.raises(ScenarioError, match="try_altitude_m must be at least"):
        build(parse_scenario(doc))


def test_phase_table():
    assert PHASES == ("deployment", "homing", "energy-management", "terminal", "flare")


def test_a_wrong_high_wind_forecast_is_unlearned():
    """The forecast says 9 m/s (above 1.05 V_ss), the air moves at 4: the vehicle holds
    into the wind at first, then (after the settling time) the slow estimate ends the
    hold and it homes to the pattern."""
    truth = SteadyWind.from_meteorological(4.0, 180.0)
    fc = SteadyWind.from_meteorological(9.0, 180.0)
    r = simulate(_flat_setup(ReleasePoint(-1200.0, 0.0, 1000.0, 0.0), truth,
                             forecast_wind=fc))
    reasons = [(p.phase, p.reason) for p in r.phases]
    assert reasons[1][0] == "homing" and "holding into the wind" in reasons[1][1]
    assert reasons[2][0] == "homing" and "below the high-wind hold" in reasons[2][1]
    assert r.phases[2].start_s - r.phases[1].start_s >= 10.0
    assert r.miss_distance_m < 30.0


@pytest.mark.parametrize("pattern", ["racetrack", "figure-eight", "s-turns"])
def test_energy_management_patterns_stay_inside_their_radius(pattern):
    cfg = ReleaseSettings(em_pattern=pattern)
    r = simulate(_flat_setup(ReleasePoint(-700.0, -100.0, 1000.0, 0.0), LAYERS,
                             release_settings=cfg))
    names = [p.phase for p in r.phases]
    assert "energy-management" in names and names.index("terminal") > names.index(
        "energy-management")
    (cn, ce), radius, _ = em_point((0.0, 0.0), LAYERS, cfg, 4.11)
    h = r.histories
    sel = h["phase"] == PHASE_CODES["energy-management"]
    d = np.hypot(h["north_m"][sel] - cn, h["east_m"][sel] - ce)
    # the turns overshoot the pattern by about a turn radius (V / psi_dot_max ~ 10 m)
    assert d.max() <= radius + 60.0
    assert r.miss_distance_m < 30.0


def test_release_phases_step_at_the_multiple():
    """``ReleaseSettings.step_multiple``: homing and energy management step at 5 × dt_s
    (0.1 s, ``MAX_RELEASE_STEP_S``), terminal guidance at dt_s.  Independent answer: the
    same drop stepped at dt_s all the way (step_multiple 1); RK4's error is O(Δt⁴), so the
    hand-off point of a steady-wind drop moves by far less than a metre after minutes of
    flight (measured on waimea-canyon-release: 0.6 m after 265 s, docs/release.md)."""
    rp = ReleasePoint(-1000.0, -200.0, 1000.0, 0.0)
    one = simulate(_flat_setup(rp, LAYERS, release_settings=ReleaseSettings(step_multiple=1)))
    two = simulate(_flat_setup(rp, LAYERS))  # the default, 5
    assert ReleaseSettings().step_multiple == 5
    h1 = next(p for p in one.phases if p.phase == "terminal")
    h2 = next(p for p in two.phases if p.phase == "terminal")
    assert [p.phase for p in one.phases] == [p.phase for p in two.phases]
    assert abs(h1.start_s - h2.start_s) <= 1.0  # the exit test runs once a second
    assert math.hypot(h1.north_m - h2.north_m, h1.east_m - h2.east_m) < 2.0
    # the time steps of the histories: 0.1 s throughout (history_every = 5 base steps,
    # which every release-phase step lands on)
    t = two.histories["t_s"]
    assert np.allclose(np.diff(t), 5 * 0.02)
    assert np.allclose(np.diff(one.histories["t_s"]), 5 * 0.02)
    assert abs(two.histories["t_s"][-1] - one.histories["t_s"][-1]) < 1.0  # touchdown
    assert two.miss_distance_m < 30.0 and one.miss_distance_m < 30.0


def test_release_step_is_capped_at_a_tenth_of_a_second():
    """``release_step_multiple``: a coarse ``simulation.dt_s`` does not make the release
    phases step coarser than ``MAX_RELEASE_STEP_S`` (0.1 s)."""
    from foilpath.sim.release import MAX_RELEASE_STEP_S, release_step_multiple

    assert MAX_RELEASE_STEP_S == 0.1
    assert release_step_multiple(5, 0.02) == 5
    assert release_step_multiple(10, 0.02) == 5
    assert release_step_multiple(2, 0.02) == 2
    assert release_step_multiple(5, 0.05) == 2
    assert release_step_multiple(5, 0.1) == 1
    assert release_step_multiple(5, 0.2) == 1  # never below one base step
