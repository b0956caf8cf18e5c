"""Mean wind profiles, WindField stepping, and the paper's magnitude/direction gusts
(Fowler & Rogers Sec. IV: sigma = 4 ft/s in magnitude, 30 deg in direction)."""

import math

import numpy as np
import pytest

from foilpath.environment.dryden import DrydenConfig, DrydenTurbulence
from foilpath.environment.gusts import (
    PaperGustConfig,
    PaperGusts,
    dryden_time_scales,
    ou_coefficients,
)
from foilpath.environment.wind import (
    LayeredProfile,
    PowerLawProfile,
    SteadyWind,
    WindField,
    WindSample,
    gust_config_from_spec,
    make_gusts,
)

FT = 0.3048


def test_steady_wind_from_meteorological_points_where_air_goes():
    # docs/conventions.md: from_deg 270 (from the west) -> air moves east
    w = SteadyWind.from_meteorological(5.0, 270.0)
    assert w.at(123.0) == pytest.approx((0.0, 5.0), abs=1e-12)
    # "wind to the north" = from 180
    assert SteadyWind.from_meteorological(3.0, 180.0).at(0.0) == pytest.approx((3.0, 0.0))
    assert w.to_json()["from_deg"] == pytest.approx(270.0)


def test_power_law_profile():
    p = PowerLawProfile.from_meteorological(4.0, 0.0, ref_height_m=10.0, exponent=1 / 7)
    assert p.at(10.0) == pytest.approx((-4.0, 0.0), abs=1e-12)
    n, e = p.at(40.0)
    assert n == pytest.approx(-4.0 * 4.0 ** (1 / 7)) and e == pytest.approx(0.0, abs=1e-12)
    assert p.at(0.0) == (0.0, 0.0) and p.at(-5.0) == (0.0, 0.0)
    q = PowerLawProfile(1.0, 2.0, exponent=0.0)
    assert q.at(0.0) == (1.0, 2.0) and q.at(500.0) == (1.0, 2.0)
    with pytest.raises(ValueError):
        PowerLawProfile(1.0, 0.0, ref_height_m=0.0)


def test_layered_profile_interpolates_and_holds():
    p = LayeredProfile((0.0, 100.0, 300.0), (0.0, 4.0, 4.0), (2.0, 0.0, -6.0))
    assert p.at(50.0) == pytest.approx((2.0, 1.0))
    assert p.at(200.0) == pytest.approx((4.0, -3.0))
    assert p.at(-10.0) == (0.0, 2.0)
    assert p.at(1000.0) == (4.0, -6.0)
    assert p.at(100.0) == pytest.approx((4.0, 0.0))
    with pytest.raises(ValueError):
        LayeredProfile((0.0, 0.0), (1.0, 1.0), (0.0, 0.0))
    with pytest.raises(ValueError):
        LayeredProfile((0.0, 1.0), (1.0,), (0.0, 0.0))


def test_wind_field_without_gusts_returns_mean():
    f = WindField(SteadyWind(1.0, -2.0, 0.5))
    s = f.sample(0.0, 100.0, 8.6, 0.02)
    assert isinstance(s, WindSample) and s == (1.0, -2.0, 0.5)
    with pytest.raises(ValueError):
        f.sample(-1.0, 100.0, 8.6, 0.02)


def test_wind_field_adds_dryden_gust_along_mean_wind():
    mean = LayeredProfile((0.0, 200.0), (3.0, 3.0), (4.0, 4.0))
    f = WindField.create(mean, DrydenConfig(), np.random.default_rng(9))
    ref = DrydenTurbulence(DrydenConfig(), np.random.default_rng(9))
    c, s = 0.6, 0.8
    for k in range(100):
        w = f.sample(k * 0.02, 60.0, 8.6, 0.02)
        u, v, wz = ref.step_axes(60.0, 8.6, 0.02)
        assert w == pytest.approx((3.0 + u * c - v * s, 4.0 + u * s + v * c, wz), abs=1e-12)


def test_wind_field_same_seed_identical():
    def run(seed, gusts):
        f = WindField.create(PowerLawProfile(-3.0, 1.0), gusts, np.random.default_rng(seed))
        return np.array([f.sample(k * 0.02, 150.0 - 0.08 * k, 8.6, 0.02) for k in range(1500)])

    for g in (DrydenConfig(), PaperGustConfig()):
        assert np.array_equal(run(4, g), run(4, g))
        assert not np.allclose(run(4, g), run(5, g))


def test_make_gusts_requires_generator():
    with pytest.raises(ValueError):
        make_gusts(DrydenConfig(), None)
    assert make_gusts(None, None) is None


def test_paper_gust_perturbs_magnitude_and_direction():
    # Fowler & Rogers Sec. IV: W = (|W| + dm) (cos(chi + dchi), sin(chi + dchi))
    g = PaperGusts(PaperGustConfig(), np.random.default_rng(1))
    f = WindField(SteadyWind(3.0, 4.0), g)
    dm, dchi = g.dm, g.dchi
    w = f.sample(0.0, 100.0, 8.6, 0.02)
    chi = math.atan2(4.0, 3.0)
    assert (w.w_n, w.w_e) == pytest.approx(((5 + dm) * math.cos(chi + dchi),
                                            (5 + dm) * math.sin(chi + dchi)), abs=1e-12)
    assert (g.dm, g.dchi) != (dm, dchi)  # advanced after the sample


@pytest.mark.parametrize("dt", [0.02, 0.5])
def test_paper_gust_sigma_independent_of_dt(dt):
    # sigma = 4 ft/s (1.2192 m/s) and 30 deg at two steps (exact OU discretisation);
    # 20 000 s = 2500 correlation times (tau = 8 s) -> sampling error of sigma ~ 1.4 %
    cfg = PaperGustConfig()
    assert cfg.tau_speed_s == cfg.tau_direction_s == 8.0
    g = PaperGusts(cfg, np.random.default_rng(17))
    n = int(round(20_000.0 / dt))
    dm = np.empty(n)
    dchi = np.empty(n)
    for k in range(n):
        dm[k], dchi[k] = g.dm, g.dchi
        g.advance(dt)
    assert dm.std() == pytest.approx(4 * FT, rel=0.05)
    assert dchi.std() == pytest.approx(math.radians(30.0), rel=0.05)
    # correlation time: autocorrelation at lag tau = 8 s is exp(-1)
    lag = int(round(8.0 / dt))
    rho = np.corrcoef(dm[:-lag], dm[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.05)


def test_paper_gust_sigma_seen_in_wind_field():
    # end to end: |W| - |W_mean| and the direction about the mean, 10 m/s mean wind
    f = WindField.create(SteadyWind(10.0, 0.0), PaperGustConfig(tau_speed_s=1.0,
                                                                  tau_direction_s=1.0),
                         np.random.default_rng(8))
    w = np.array([f.sample(k * 0.1, 50.0, 8.6, 0.1)[:2] for k in range(40_000)])
    assert (np.hypot(w[:, 0], w[:, 1]) - 10.0).std() == pytest.approx(4 * FT, rel=0.05)
    assert np.arctan2(w[:, 1], w[:, 0]).std() == pytest.approx(math.radians(30), rel=0.05)


def test_ou_coefficients_preserve_variance():
    a, b = ou_coefficients(0.37, 5.0)
    assert a == pytest.approx(math.exp(-0.37 / 5.0))
    assert a * a + b * b == pytest.approx(1.0, abs=1e-15)


def test_gust_config_from_spec():
    assert gust_config_from_spec(None) is None
    assert gust_config_from_spec({"kind": "none"}) is None
    d = gust_config_from_spec({"kind": "dryden", "intensity": "light",
                               "form": "MIL-HDBK-1797"})
    assert isinstance(d, DrydenConfig) and d.form == "MIL-HDBK-1797"
    p = gust_config_from_spec({"kind": "paper", "sigma_direction_deg": 20, "tau_s": 8})
    assert p.sigma_direction_rad == pytest.approx(math.radians(20))
    assert p.tau_speed_s == p.tau_direction_s == 8.0
    assert p.sigma_speed_mps == pytest.approx(4 * FT)
    with pytest.raises(ValueError):
        gust_config_from_spec({"kind": "paper", "sigma": 1})
    with pytest.raises(ValueError):
        gust_config_from_spec({"kind": "vonkarman"})


def test_gust_config_from_scenario_style_spec():
    # the scenario schema's GustSpec dump: "model", "correlation_time_s", keys of the
    # other gust model present, None meaning "default"
    dump = {"model": "paper", "form": "MIL-F-8785C", "intensity": None, "w20_mps": None,
            "sigma_speed_mps": 1.0, "sigma_direction_deg": 25.0, "correlation_time_s": 6.0}
    p = gust_config_from_spec(dump)
    assert isinstance(p, PaperGustConfig) and p.sigma_speed_mps == 1.0
    assert p.tau_speed_s == p.tau_direction_s == 6.0
    d = gust_config_from_spec({**dump, "model": "dryden"})
    assert isinstance(d, DrydenConfig) and d.intensity == "moderate" and d.w20_mps is None
    d = gust_config_from_spec({**dump, "model": "dryden", "w20_mps": 9.0})
    assert d.w20 == 9.0
    assert gust_config_from_spec({**dump, "model": "none"}) is None


def test_gust_config_json_round_trip():
    for cfg in (DrydenConfig(form="MIL-HDBK-1797", intensity="severe"),
                PaperGustConfig(tau_speed_s=7.0, sigma_direction_rad=0.3)):
        back = gust_config_from_spec(cfg.to_json())
        assert back.to_json() == pytest.approx(cfg.to_json())
    assert gust_config_from_spec(DrydenConfig().to_json()).w20 == pytest.approx(30 * 1852 / 3600)


def test_zero_dt_reads_without_advancing():
    f = WindField.create(SteadyWind(2.0, 0.0), DrydenConfig(), np.random.default_rng(3))
    a = f.sample(0.0, 80.0, 8.6, 0.0)
    b = f.sample(0.0, 80.0, 8.6, 0.02)
    c = f.sample(0.02, 80.0, 8.6, 0.02)
    assert a == b and c != b
    with pytest.raises(ValueError):
        f.sample(0.04, 80.0, 8.6, -0.02)


def test_dryden_time_scales_are_the_8785c_lengths_over_airspeed():
    # MIL-F-8785C low altitude: L_u = L_v = h / (0.177 + 0.000823 h)^1.2, h in ft
    # (MIL-HDBK-1797 / MIL-F-8785C, environment/dryden.py); 500 ft at 7.56 m/s: 945.3 ft / V
    h_ft = 500.0
    l_ft = h_ft / (0.177 + 0.000823 * h_ft) ** 1.2
    tm, tc = dryden_time_scales(h_ft * FT, 7.56)
    assert tm == tc == pytest.approx(l_ft * FT / 7.56, rel=1e-12)
    assert tm == pytest.approx(38.1, abs=0.1)
    # clamped at 10 ft and at the airspeed floor
    assert dryden_time_scales(0.0, 7.56) == dryden_time_scales(10 * FT, 7.56)
    assert dryden_time_scales(30.0, 0.0) == dryden_time_scales(30.0, 1.0)


@pytest.mark.parametrize("height_m", [6.1, 150.0])
def test_paper_gust_dryden_time_scale(height_m):
    # time_scale "dryden": the same exact OU step with tau = L_u(h)/V, so sigma holds at
    # every height and the autocorrelation at lag tau(h) is exp(-1)
    cfg = PaperGustConfig(time_scale="dryden")
    g = PaperGusts(cfg, np.random.default_rng(5))
    tau = dryden_time_scales(height_m, 7.56)[0]
    dt = 0.1
    n = int(round(2500 * tau / dt))
    dm = np.empty(n)
    for k in range(n):
        dm[k] = g.dm
        g.step(3.0, 0.0, height_m, 7.56, dt)
    assert dm.std() == pytest.approx(4 * FT, rel=0.06)
    lag = int(round(tau / dt))
    rho = np.corrcoef(dm[:-lag], dm[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.05)


def test_gust_spec_dryden_time_scale():
    p = gust_config_from_spec({"model": "paper", "correlation_time_s": "dryden"})
    assert p.time_scale == "dryden" and p.to_json()["time_scale"] == "dryden"
    assert gust_config_from_spec({"kind": "paper", "tau_s": 3}).time_scale == "fixed"
    with pytest.raises(ValueError, match="time_scale"):
        PaperGustConfig(time_scale="slow")
