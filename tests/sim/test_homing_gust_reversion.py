"""The homing law in the wind expected over the rest of the descent
(``GlideSettings.homing_gust_reversion``, issue 32 §3).

The expectation is that of a first-order Gauss-Markov departure from the mean: its
conditional mean decays as e^(−s/τ) (Gelb, "Applied Optimal Estimation", MIT 1974,
Table 3.8-1), so over the next T it averages w̄ + (w − w̄) (1 − e^(−T/τ)) / (T/τ).  The
independent answer below is that integral done by quadrature.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from foilpath.environment.dryden import DrydenConfig
from foilpath.environment.gusts import (
    PaperGustConfig,
    along_wind_time_s,
    dryden_time_scales,
    expected_mean_wind,
)
from foilpath.environment.sensors import SensorConfig
from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import SteadyWind
from foilpath.guidance.plan import GuidanceState
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.sim.settings import GuidanceSettings


@pytest.mark.parametrize("horizon,tau", [(5.0, 20.0), (20.0, 20.0), (60.0, 8.0), (1e-3, 30.0)])
def test_expected_mean_wind_is_the_average_of_the_decaying_expectation(horizon, tau):
    w, wb = (9.0, -2.0), (6.0, 1.0)
    got = expected_mean_wind(w, wb, horizon, tau)
    for k in range(2):
        def expectation(s, a=w[k], b=wb[k]):
            return b + (a - b) * math.exp(-s / tau)

        avg = quad(expectation, 0.0, horizon)[0]
        assert got[k] == pytest.approx(avg / horizon, rel=1e-9, abs=1e-12)


def test_expected_mean_wind_limits():
    w, wb = (9.0, -2.0), (6.0, 1.0)
    assert expected_mean_wind(w, wb, 0.0, 20.0) == w  # no time left: the wind now
    assert expected_mean_wind(w, wb, 10.0, 0.0) == w  # no gusts: the wind now
    far = expected_mean_wind(w, wb, 1e6, 1.0)
    assert far == pytest.approx(wb, abs=1e-5)  # long after τ: the mean


def test_along_wind_time_of_each_gust_model():
    assert along_wind_time_s(None, 50.0, 8.0) == 0.0
    assert along_wind_time_s(PaperGustConfig(), 50.0, 8.0) == pytest.approx(8.0)
    dryden = DrydenConfig(intensity="moderate")
    assert along_wind_time_s(dryden, 50.0, 8.0) == pytest.approx(
        dryden_time_scales(50.0, 8.0)[0])
    assert along_wind_time_s(dryden, 20.0, 8.0) < along_wind_time_s(dryden, 100.0, 8.0)
    with pytest.raises(TypeError, match="gusts must be"):
        along_wind_time_s("moderate", 30.0, 8.0)


# drop 3201/1 of the issue-32 set, drawn by
# benchmarks/bench_high_wind.issue32_cases(10, 3201)[1], flown in moderate Dryden
# turbulence with sensors on and gnss-heading
DROP_SEED = 100 * 3201 + 1
STATE = GuidanceState(-239.26521096278648, -197.88349326003578, 195.2548967061964,
                      -0.8806064785192103)
WIND = (8.194544335556424, 5.270702791997959)


def _fly(reversion: bool, gusts=True):
    g = GuidanceSettings()
    g = dataclasses.replace(g, glide=dataclasses.replace(
        g.glide, homing_gust_reversion=reversion, homing_mean_filter_s=60.0))
    return simulate(FlightSetup(
        name="rev", seed=DROP_SEED, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
        state=STATE, mean_wind=SteadyWind(*WIND),
        gusts=DrydenConfig(intensity="moderate") if gusts else None,
        estimator={"kind": "gnss-heading"}, sensors=SensorConfig(enabled=True), guidance=g))


def test_reversion_changes_a_turbulent_high_wind_drop_and_nothing_without_gusts():
    """In declared turbulence the homing law flies another wind than the estimate (the
    drop differs); without gusts the rule does not apply, and the drop is the same bit
    for bit."""
    off, on = _fly(False), _fly(True)
    assert not np.array_equal(off.histories["north_m"], on.histories["north_m"])
    assert math.isfinite(on.miss_distance_m)
    calm_off, calm_on = _fly(False, gusts=False), _fly(True, gusts=False)
    assert np.array_equal(calm_off.histories["north_m"], calm_on.histories["north_m"])
    assert calm_off.miss_distance_m == calm_on.miss_distance_m
