"""Navigation sensors, the flare and the touchdown figures (issue 15; docs/sensing.md)."""

import math

import numpy as np
import pytest

from foilpath.campaign.dispersions import make_run_scenario, run_generators
from foilpath.campaign.spec import CampaignError, parse_campaign
from foilpath.environment.sensors import (
    BaroConfig,
    GnssConfig,
    HeadingConfig,
    NavSensors,
    SensorConfig,
)
from foilpath.scenario import ScenarioError, build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.sim.results import HISTORY_FIELDS, SENSED_HISTORY_FIELDS


def rngs(seed=1):
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]


def quiet(**over):
    """A sensor configuration with every error off but the ones given."""
    g = dict(position_noise_m=0.0, position_bias_m=0.0, position_bias_walk_m_per_sqrt_s=0.0,
             velocity_noise_mps=0.0, velocity_bias_walk_mps_per_sqrt_s=0.0, latency_s=0.0)
    b = dict(noise_m=0.0, bias_m=0.0, drift_mps=0.0)
    h = dict(noise_deg=0.0, bias_deg=0.0)
    g.update(over.get("gnss", {}))
    b.update(over.get("baro", {}))
    h.update(over.get("heading", {}))
    return SensorConfig(True, GnssConfig(**g), BaroConfig(**b), HeadingConfig(**h))


def fly_straight(nav, t_end=20.0, dt=0.02, v=(6.0, 2.0), yaw=0.3):
    out = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        out.append((t, nav.update(t, v[0] * t, v[1] * t, 200.0 - 4.0 * t, v[0], v[1], yaw)))
    return out


def test_gnss_rate_and_latency():
    # 5 Hz, 0.1 s latency, no noise: a fix of the state at t_k arrives at t_k + 0.1 s and
    # is dead-reckoned with its velocity, so in straight flight the position is exact
    nav = NavSensors(quiet(gnss={"rate_hz": 5.0, "latency_s": 0.1}), rngs())
    out = fly_straight(nav)
    fixes = [(t, s) for t, s in out if s.new_fix]
    assert len(fixes) == pytest.approx(5 * 20, abs=1)
    t1, s1 = fixes[1]
    assert t1 == pytest.approx(0.3, abs=1e-9) and s1.fix_t_s == pytest.approx(0.2, abs=1e-9)
    for t, s in out[::37]:
        assert s.north_m == pytest.approx(6.0 * t, abs=1e-9)
        assert s.east_m == pytest.approx(2.0 * t, abs=1e-9)


def test_gnss_noise_and_bias_statistics():
    cfg = quiet(gnss={"position_noise_m": 0.5, "velocity_noise_mps": 0.05})
    nav = NavSensors(cfg, rngs(4))
    out = fly_straight(nav, t_end=200.0)
    fixes = [(t, s) for t, s in out if s.new_fix]
    en = np.array([s.north_m - 6.0 * s.fix_t_s for _, s in fixes])
    ev = np.array([s.v_east_mps - 2.0 for _, s in fixes])
    assert np.std(en) == pytest.approx(0.5, rel=0.1)
    assert np.std(ev) == pytest.approx(0.05, rel=0.1)
    # a bias: constant offset of N(0, 1.5^2) per axis, the same for every fix
    nav = NavSensors(quiet(gnss={"position_bias_m": 1.5}), rngs(5))
    errs = {round(s.north_m - 6.0 * t, 12) for t, s in fly_straight(nav, 5.0)}
    assert len(errs) == 1 and next(iter(errs)) != 0.0


def test_baro_bias_and_drift_and_heading_sources():
    nav = NavSensors(quiet(baro={"bias_m": 1.0, "drift_mps": 0.01}), rngs(6))
    out = fly_straight(nav, t_end=40.0)
    err = np.array([s.altitude_m - (200.0 - 4.0 * t) for t, s in out])
    ts = np.array([t for t, _ in out])
    slope, icpt = np.polyfit(ts, err, 1)  # sample-and-hold at 25 Hz on a 4 m/s descent
    assert abs(slope) > 0.0 and icpt != 0.0
    assert np.allclose(err, icpt + slope * ts, atol=4.0 / 25.0 + 1e-9)
    # GNSS course: atan2 of the ground velocity, not the yaw
    nav = NavSensors(quiet(heading={"source": "gnss-course"}), rngs())
    s = fly_straight(nav, 1.0, yaw=2.5)[-1][1]
    assert s.yaw_rad == pytest.approx(math.atan2(2.0, 6.0), abs=1e-12)
    nav = NavSensors(quiet(heading={"source": "magnetometer", "bias_deg": 2.0}), rngs(8))
    s = fly_straight(nav, 1.0, yaw=2.5)[-1][1]
    assert 0.0 < abs(s.yaw_rad - 2.5) < math.radians(10.0)


def test_each_sensor_has_its_own_stream():
    a = fly_straight(NavSensors(SensorConfig(True), rngs(9)), 5.0)
    b = fly_straight(NavSensors(SensorConfig(True, baro=BaroConfig(noise_m=2.0)), rngs(9)), 5.0)
    assert [s.north_m for _, s in a] == [s.north_m for _, s in b]
    assert [s.yaw_rad for _, s in a] == [s.yaw_rad for _, s in b]
    assert [s.altitude_m for _, s in a] != [s.altitude_m for _, s in b]


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="gnss.rate_hz"):
        SensorConfig(True, GnssConfig(rate_hz=0.0))
    with pytest.raises(ValueError, match="heading.source"):
        SensorConfig(True, heading=HeadingConfig(source="compass"))
    with pytest.raises(TypeError, match="explicit numpy Generators"):
        NavSensors(SensorConfig(True), [None, None, None])


def nominal_doc(**over):
    doc = load_scenario("paper-nominal").to_json()
    for k, v in over.items():
        doc[k] = {**doc.get(k, {}), **v} if isinstance(v, dict) else v
    return doc


def test_scenario_sensor_errors_name_the_field():
    with pytest.raises(ScenarioError, match=r"sensors\.gnss\.rate_hz"):
        parse_scenario(nominal_doc(sensors={"gnss": {"rate_hz": 0}}))
    with pytest.raises(ScenarioError, match=r"sensors\.heading\.source"):
        parse_scenario(nominal_doc(sensors={"heading": {"source": "compass"}}))
    with pytest.raises(ScenarioError, match=r"guidance\.flare_brake"):
        parse_scenario(nominal_doc(guidance={"flare_brake": 1.5}))
    with pytest.raises(ScenarioError, match=r"sensors\.enabled"):
        parse_scenario(nominal_doc(sensors={"enabled": 1}))


@pytest.fixture(scope="module")
def sensed_flight():
    doc = nominal_doc(sensors={"enabled": True}, estimator={"kind": "gnss-ls"})
    doc["wind"]["gusts"] = {"model": "paper"}
    return doc, simulate(build(parse_scenario(doc)))


def test_sensed_flight_is_deterministic_and_keeps_both_histories(sensed_flight):
    doc, r = sensed_flight
    again = simulate(build(parse_scenario(doc)))
    for k in HISTORY_FIELDS + SENSED_HISTORY_FIELDS:
        assert np.array_equal(r.histories[k], again.histories[k], equal_nan=True), k
    h = r.histories
    dn = h["sensed_north_m"] - h["north_m"]
    dh = h["sensed_altitude_m"] - h["altitude_m"]
    # the sensed values differ from the truth by about the configured errors
    assert 0.05 < np.sqrt(np.mean(dn ** 2)) < 10.0
    assert 0.05 < np.sqrt(np.mean(dh ** 2)) < 5.0
    doc_json = r.to_json()
    assert set(HISTORY_FIELDS) | set(SENSED_HISTORY_FIELDS) == set(doc_json["histories"])
    # another seed: other sensor errors
    other = dict(doc, simulation={**doc["simulation"], "seed": 2})
    r2 = simulate(build(parse_scenario(other)))
    assert not np.array_equal(r2.histories["sensed_north_m"][:20] - r2.histories["north_m"][:20],
                              dn[:20])


def test_guidance_reads_the_sensed_state(sensed_flight):
    # with sensors on the flight differs from the same scenario flown on the true state
    doc, r = sensed_flight
    truth = dict(doc, sensors={"enabled": False})
    r0 = simulate(build(parse_scenario(truth)))
    assert r0.to_json()["histories"].keys() == set(HISTORY_FIELDS)
    assert r.impact_north_m != r0.impact_north_m
    assert r.touchdown_vertical_speed_mps > 0.0


def test_flare_lowers_touchdown_speeds_in_steady_wind():
    # reference vehicle, paper-nominal (steady 10 ft/s wind): brakes fully pulled 3 m
    # above the ground trade the descent rate and the ground speed for a lift transient.
    # The glide-slope brake is off in both flights (it lands with the brakes partly
    # pulled, spending its reserve), so the flare is the only difference.
    off = {"glide_control": False}
    plain = simulate(build(parse_scenario(nominal_doc(guidance=off))))
    flare = simulate(build(parse_scenario(nominal_doc(guidance={**off,
                                                               "flare_height_m": 3.0}))))
    assert math.isnan(plain.flare_start_s)
    ev = [e for e in flare.events if e.kind == "flare"]
    assert len(ev) == 1 and ev[0].t_s == flare.flare_start_s
    # it began about 3 m up: the sink rate is ~4.1 m/s, so < 1 s before contact
    assert 0.3 < flare.flight_time_s - flare.flare_start_s < 1.5
    assert flare.touchdown_vertical_speed_mps < plain.touchdown_vertical_speed_mps - 0.5
    assert flare.touchdown_horizontal_speed_mps < plain.touchdown_horizontal_speed_mps - 1.0
    td = flare.to_json()["touchdown"]
    assert td["vertical_speed_mps"] == pytest.approx(flare.touchdown_vertical_speed_mps,
                                                     abs=1e-3)
    assert td["heading_rel_wind_deg"] == flare.to_json()["landing_heading_rel_wind_deg"]


CAMPAIGN = {"base": "paper-nominal", "runs": 4, "seed": 3,
            "dispersions": {"wind": {"from_deg": {"min": 0, "max": 360}}}}


def test_campaign_sensing_dispersion_keeps_the_other_draws():
    plain = parse_campaign(CAMPAIGN)
    disp = dict(CAMPAIGN, dispersions={
        **CAMPAIGN["dispersions"], "estimator": {"kind": "gnss-ls", "fit_window_s": 25},
        "sensors": {"gnss": {"position_noise_m": {"min": 0.2, "max": 2.0}},
                    "heading": {"source": "gnss-course"}},
        "flare": {"height_m": {"min": 2.0, "max": 4.0}}})
    c = parse_campaign(disp)
    for k in range(3):
        a, b = make_run_scenario(plain, k), make_run_scenario(c, k)
        assert a.wind.from_deg == b.wind.from_deg
        assert a.simulation.seed == b.simulation.seed
        assert b.sensors.enabled and b.sensors.heading.source == "gnss-course"
        assert 0.2 <= b.sensors.gnss.position_noise_m <= 2.0
        assert 2.0 <= b.guidance.flare_height_m <= 4.0
        assert b.estimator.kind == "gnss-ls" and b.estimator.fit_window_s == 25
    assert set(run_generators(3, 0)) >= {"wind", "sensing"}
    with pytest.raises(CampaignError, match=r"dispersions\.sensors\.baro\.rate_hz"):
        parse_campaign(dict(CAMPAIGN, dispersions={"sensors": {"baro": {"rate_hz": -1}}}))
    with pytest.raises(CampaignError, match=r"dispersions\.flare\.brake"):
        parse_campaign(dict(CAMPAIGN, dispersions={"flare": {"brake": {"min": 0, "max": 1}}}))
