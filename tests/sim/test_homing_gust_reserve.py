"""High wind in turbulence (issue 32 §3): Sec. II.E in declared turbulence
(``ReplanSettings.turbulent_high_wind_mode``, the default) and the homing law's gust
reserve (``GlideSettings.homing_gust_reserve``, off by default).

All drops are of the issue-32 set of ``make bench-highwind`` (``HW_SET=issue32``:
moderate MIL-F-8785C Dryden turbulence, sensors on, ``gnss-heading`` estimator, the
``foilpath`` profile), drawn by ``benchmarks/bench_high_wind.issue32_cases(10, seed)``.

**Sec. II.E in turbulence.**  On the 80 drops the drift approach then the homing
approach lands at median 6.9 m, p90 36.6 m, max 75.2 m; Sec. II.E then the homing
approach at 6.3 / 26.4 / 61.3 m; after the estimator's airspeed stopped counting a
turn's brake twice, 5.9 / 35.1 / 79.2 m and 5.9 / 32.7 / 74.6 m (docs/benchmarks.md).
Pinned (after that fix): 3202/6 29.7 m with the drift approach → 8.8 m; 3204/5 42.1 m →
16.6 m.

**The gust reserve** (measured with the drift approach, ``turbulent_high_wind_mode =
"drift"``).

In a wind at or above the airspeed a vehicle pushed downwind of the target by a gust
cannot come back.  With the reserve the homing law flies in the wind estimate
strengthened along its direction by k σ (σ: the gust model's along-wind σ_u combined
with the estimate's own σ), released from 35 m down, which by Eq. K1 aims at a point
upwind of the target by k σ t_go.  Pinned: two drops (3204/4, 3202/6) that the vehicle
without the reserve loses downwind.  Measured after the airspeed fix: 3204/4 77.4 m off,
65 m past the target → 12.2 m with k = 1; 3202/6 29.7 m, 14 m past → 9.4 m.  Over the
whole set the reserve is *not* the default: it turns more drops short than it saves
(pooled median 6.9 → 12.7 m, p90 36.6 → 48.6 m at k = 1), docs/benchmarks.md.
"""

import dataclasses
import math

import numpy as np
import pytest

from foilpath.environment.dryden import DrydenConfig
from foilpath.environment.gusts import PaperGustConfig, along_wind_sigma_mps
from foilpath.environment.sensors import SensorConfig
from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import SteadyWind
from foilpath.guidance.plan import GuidanceState
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.sim.settings import GuidanceSettings
from foilpath.units import FT

# (corpus seed, drop, hand-off (north, east, altitude, heading), wind (w_n, w_e)), drawn by
# benchmarks/bench_high_wind.issue32_cases(10, seed)[drop]
SEC_IIE_DROPS = (
    (3202, 6, (-77.24112188781112, -109.94152090277514, 129.59106455101093,
               2.152594218035728), (6.192604972485971, 5.448989171001517)),
    (3204, 5, (-286.59876095334306, -189.4421738012136, 157.0538616615522,
               -0.8009187927171979), (6.658186174517585, 3.478191892290449)),
)
DROPS = (
    (3204, 4, (-244.57946017829298, 202.03850454396013, 161.51801016800454,
               0.4402267512868394), (7.974339384655369, -4.822387143300886)),
    (3202, 6, (-77.24112188781112, -109.94152090277514, 129.59106455101093,
               2.152594218035728), (6.192604972485971, 5.448989171001517)),
)
STEADY_DROP = (3203, 3, (120.06749992062605, 64.99593784460397, 123.37982766749452,
                         -2.2738755635250323), (-7.202386739208221, -4.7252897734033255))
"""1.14 V_ss: the drift approach's first plan in steady wind."""


def test_along_wind_sigma_of_each_gust_model():
    assert along_wind_sigma_mps(None, 50.0) == 0.0
    assert along_wind_sigma_mps(PaperGustConfig(), 50.0) == pytest.approx(4.0 * FT)
    light, moderate = DrydenConfig(intensity="light"), DrydenConfig(intensity="moderate")
    assert along_wind_sigma_mps(moderate, 30.0) == pytest.approx(
        moderate.scales(30.0).sigma_u_mps)
    assert 0.0 < along_wind_sigma_mps(light, 30.0) < along_wind_sigma_mps(moderate, 30.0)
    assert along_wind_sigma_mps(moderate, -5.0) == pytest.approx(
        moderate.scales(0.0).sigma_u_mps)  # below ground: read at the ground
    with pytest.raises(TypeError, match="gusts must be"):
        along_wind_sigma_mps("moderate", 30.0)


def _fly(seed, i, state, wind, reserve=0.0, mode=None):
    g = GuidanceSettings()
    # the glide settings these drops were measured with: no reversion, the reserve from
    # 0.9 V_ss (the defaults since are the reversion on, from 1.0 V_ss: docs/benchmarks.md)
    g = dataclasses.replace(g, glide=dataclasses.replace(
        g.glide, homing_gust_reserve=reserve, homing_gust_reversion=False,
        homing_gust_wind_ratio=0.9))
    if mode is not None:
        g = dataclasses.replace(g, replanning=dataclasses.replace(
            g.replanning, turbulent_high_wind_mode=mode))
    return simulate(FlightSetup(
        name=f"hw32-{seed}-{i}", seed=100 * seed + i, terrain=Heightfield.flat(),
        target_ne=(0.0, 0.0), state=GuidanceState(*state), mean_wind=SteadyWind(*wind),
        gusts=DrydenConfig(intensity="moderate"), estimator={"kind": "gnss-heading"},
        sensors=SensorConfig(enabled=True), guidance=g))


def _along(r, wind):
    """Along-wind position relative to the target (m, > 0 downwind), and time (s)."""
    wm = math.hypot(*wind)
    h = r.histories
    return (np.asarray(h["north_m"]) * wind[0] + np.asarray(h["east_m"]) * wind[1]) / wm, \
        np.asarray(h["t_s"])


@pytest.mark.parametrize("seed,i,state,wind", SEC_IIE_DROPS,
                         ids=[f"{d[0]}-{d[1]}" for d in SEC_IIE_DROPS])
def test_sec_iie_in_turbulence_lands_where_the_drift_approach_misses(seed, i, state, wind):
    default = _fly(seed, i, state, wind)
    drift = _fly(seed, i, state, wind, mode="planner")  # the planner's own mode: drift
    assert any(rec.plan.kind == "drift" for rec in drift.plans)
    assert not any(rec.plan.kind == "drift" for rec in default.plans)
    assert drift.miss_distance_m > 25.0
    assert default.miss_distance_m <= min(0.6 * drift.miss_distance_m, 20.0)


def test_steady_wind_keeps_the_planners_mode():
    """Without gusts the rule does not apply: the drift approach is flown."""
    seed, i, state, wind = STEADY_DROP
    g = GuidanceSettings()
    r = simulate(FlightSetup(name="steady", seed=1, terrain=Heightfield.flat(),
                             target_ne=(0.0, 0.0), state=GuidanceState(*state),
                             mean_wind=SteadyWind(*wind), guidance=g, max_time_s=3.0))
    assert r.plans[0].plan.kind == "drift"


def test_turbulent_high_wind_mode_is_checked():
    g = GuidanceSettings()
    with pytest.raises(ValueError, match="turbulent_high_wind_mode must be one of"):
        dataclasses.replace(g, replanning=dataclasses.replace(
            g.replanning, turbulent_high_wind_mode="bezier"))


@pytest.mark.parametrize("seed,i,state,wind", DROPS, ids=[f"{d[0]}-{d[1]}" for d in DROPS])
def test_the_reserve_keeps_the_vehicle_from_being_lost_downwind(seed, i, state, wind):
    off = _fly(seed, i, state, wind, 0.0, mode="drift")
    on = _fly(seed, i, state, wind, 1.0, mode="drift")
    a_off, _ = _along(off, wind)
    a_on, t_on = _along(on, wind)
    assert a_off[-1] > 10.0  # without the reserve: lands past the target, downwind
    assert off.miss_distance_m > 20.0
    assert on.miss_distance_m < 0.5 * off.miss_distance_m
    assert on.miss_distance_m <= 30.0
    assert a_on[-1] < a_off[-1] - 5.0
    assert on.landed_into_wind
    assert any(rec.plan.kind == "homing" for rec in on.plans)
