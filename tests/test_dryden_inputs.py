"""Dryden inputs tied to the flight (issue 11 §3): W20 from the scenario's own wind, and
the height above the ground under the vehicle (MIL-F-8785C's h), not above the target."""

from __future__ import annotations

import numpy as np
import pytest

from foilpath.environment.dryden import DrydenConfig, low_altitude_scales
from foilpath.environment.wind import SteadyWind, WindField
from foilpath.scenario import W20_HEIGHT_M, build, parse_scenario

DOC = {"schema_version": 1, "name": "w20",
       "handoff": {"north_m": 100.0, "east_m": 0.0, "altitude_m": 150.0, "heading_deg": 180.0}}


def _gusts(wind: dict):
    return build(parse_scenario({**DOC, "wind": wind})).flight.gusts


def test_w20_defaults_to_the_scenario_wind_at_20_ft():
    g = _gusts({"speed_mps": 5.0, "from_deg": 90.0, "gusts": {"model": "dryden"}})
    assert isinstance(g, DrydenConfig) and g.w20 == pytest.approx(5.0)
    # a power-law profile: the mean wind at 20 ft = 6.096 m (u(h) = u_ref (h/h_ref)^p)
    g = _gusts({"speed_mps": 6.0, "from_deg": 0.0,
                "profile": {"kind": "power-law", "reference_altitude_m": 10.0,
                            "exponent": 1 / 7},
                "gusts": {"model": "dryden", "intensity": "from-wind"}})
    assert g.w20 == pytest.approx(6.0 * (W20_HEIGHT_M / 10.0) ** (1 / 7), rel=1e-9)


def test_named_intensity_and_explicit_w20_still_win():
    g = _gusts({"speed_mps": 5.0, "gusts": {"model": "dryden", "intensity": "light"}})
    assert g.w20 == pytest.approx(15 * 0.514444, rel=1e-4)  # MIL-F-8785C: light = 15 kt
    g = _gusts({"speed_mps": 5.0, "gusts": {"model": "dryden", "w20_mps": 12.0}})
    assert g.w20 == 12.0


def test_gust_scales_follow_the_height_above_local_ground():
    """Two fields with the same seed at the same altitude above the target's ground, one
    20 m above a ridge: the ridge one's sigma_u/sigma_w follow h = 20 m (8785C Eq. set),
    so its along-wind gusts are stronger; with height_agl equal to the altitude the two
    are identical."""
    cfg = DrydenConfig(w20_mps=10.0)
    n = 60000  # 1200 s: many correlation times of L_u / V at both heights

    def run(h_agl):
        f = WindField.create(SteadyWind(5.0, 0.0), cfg, rng=np.random.default_rng(7))
        return np.array([f.sample(0.02 * k, 150.0, 8.0, 0.02, height_agl_m=h_agl)
                         for k in range(n)])

    same_a, same_b, ridge = run(None), run(150.0), run(20.0)
    assert np.array_equal(same_a, same_b)
    s150 = low_altitude_scales(150.0, 10.0)
    s20 = low_altitude_scales(20.0, 10.0)
    assert s20.sigma_u_mps > s150.sigma_u_mps  # 8785C: sigma_u grows toward the ground
    expected = s20.sigma_u_mps / s150.sigma_u_mps  # ≈ 1.45
    measured = np.std(ridge[:, 0]) / np.std(same_a[:, 0])  # the mean wind is along north
    assert measured == pytest.approx(expected, rel=0.2)
