"""`make bench-highwind`: closed-loop drops in a wind above the airspeed (issue 13 §1).

Corpus (seeded, :func:`high_wind_cases`): steady wind 1.05-1.35 × V_ss from any
direction, 110-200 m up, any heading, up to 60 m across the wind line, and upwind of the
target by a distance inside what the vehicle can cover along the wind: facing the wind
for the whole descent it drifts (|W| - V) h / V_z, running downwind (|W| + V) h / V_z
(Eq. 6 in straight flight); the hand-off is at 15-60 % of the way from the first to the
second, which leaves room for the turns (a 180° turn costs ≈ 4 s and k_yr π ≈ 11 m).

Each case is flown on the 6DOF plant three ways: steady wind and the true wind given to
guidance (the issue's target: median miss ≤ 15 m, every miss ≤ 40 m, every landing
within 45° of into-wind), the paper's gusts (σ 4 ft/s, 30°; Sec. IV) with the true
wind, and those gusts with the paper's 4 s moving-average estimator (10 % noise).  When
the planner has ``PlannerConfig.high_wind_mode`` it is run in both modes ("drift", the
high-wind approach, and "paper", Sec. II.E); on an older tree the script runs what that
tree has (that is how the "before" figures were taken).

``HW_N`` (environment) sets the number of cases (default 40).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from corpus import timed_flights  # noqa: E402
from foilpath.environment.gusts import PaperGustConfig
from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import SteadyWind
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.vehicle.reference import REFERENCE_FIT

N_CASES = int(os.environ.get("HW_N", "40"))


def high_wind_cases(n: int, seed: int = 1305) -> list:
    """``n`` (state, wind (w_n, w_e)) hand-offs upwind of a target at the origin."""
    k = REFERENCE_FIT.kinematic
    v, vz = k.v_ss_mps, k.v_z_mps
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ratio = rng.uniform(1.05, 1.35)
        w = ratio * v
        wdir = rng.uniform(0.0, 2.0 * math.pi)  # direction the wind blows towards
        h = rng.uniform(110.0, 200.0)
        t_air = h / vz  # time to the ground in straight flight, s
        drift_only = (w - v) * t_air  # along-wind ground distance facing the wind all the way
        run_only = (w + v) * t_air  # ... running downwind all the way, m
        along = drift_only + rng.uniform(0.15, 0.6) * (run_only - drift_only)
        across = rng.uniform(-60.0, 60.0)
        c, s = math.cos(wdir), math.sin(wdir)
        # upwind of the target by ``along``, ``across`` to the right of the wind line
        pn = -along * c - across * s
        pe = -along * s + across * c
        hdg = rng.uniform(-math.pi, math.pi)
        out.append((GuidanceState(pn, pe, h, hdg), (w * c, w * s)))
    return out


def setups(cases, gusts, estimator: dict, planner: PlannerConfig) -> list:
    out = []
    for i, (st, w) in enumerate(cases):
        out.append(FlightSetup(
            name=f"hw-{i}", seed=1000 + i, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
            state=st, mean_wind=SteadyWind(*w), gusts=gusts, estimator=dict(estimator),
            planner=planner))
    return out


def run(label: str, fs_list: list) -> dict:
    miss, rel, into, plan_ms, wall = [], [], [], [], []
    for r, w in timed_flights(fs_list):
        wall.append(w)
        miss.append(r.miss_distance_m)
        rel.append(abs(r.landing_heading_rel_wind_deg))
        into.append(bool(r.landed_into_wind))
        plan_ms.extend(1e3 * np.asarray(r.planner_solve_times_s))
    miss, rel = np.array(miss), np.array(rel)
    res = {"label": label, "n": len(miss), "median": float(np.median(miss)),
           "p90": float(np.percentile(miss, 90)), "max": float(np.max(miss)),
           "le40": int(np.sum(miss <= 40.0)), "into": int(np.sum(into)),
           "rel_max": float(np.max(rel)), "plan_med": float(np.median(plan_ms)),
           "plan_p95": float(np.percentile(plan_ms, 95)), "wall": float(np.median(wall))}
    print(f"{label:54s} {res['median']:7.1f} {res['p90']:7.1f} {res['max']:7.1f} "
          f"{res['le40']:3d}/{res['n']:<3d} {res['into']:3d}/{res['n']:<3d} "
          f"{res['rel_max']:6.0f} {res['plan_med']:7.2f} {res['plan_p95']:7.2f} "
          f"{res['wall']:6.2f}", flush=True)
    return res


def main() -> None:
    cases = high_wind_cases(N_CASES)
    fields = {f.name for f in dataclasses.fields(PlannerConfig)}
    modes = ["drift", "paper"] if "high_wind_mode" in fields else ["(this tree)"]
    gust = PaperGustConfig()
    conditions = (("steady, true wind", None, {"kind": "true"}),
                  ("paper gusts, true wind", gust, {"kind": "true"}),
                  ("paper gusts, moving-average estimator", gust, {"kind": "moving-average"}))
    print(f"high-wind closed loop: {N_CASES} hand-offs upwind of the target, steady wind "
          "1.05-1.35 V_ss, 110-200 m up, 6DOF plant, dt = 0.02 s")
    print(f"{'mode / condition':54s} {'median':>7s} {'p90':>7s} {'max':>7s} {'<=40m':>7s} "
          f"{'into':>7s} {'|rel|':>6s} {'plan50':>7s} {'plan95':>7s} {'wall':>6s}")
    print(f"{'':54s} {'m':>7s} {'m':>7s} {'m':>7s} {'':>7s} {'wind':>7s} {'deg':>6s} "
          f"{'ms':>7s} {'ms':>7s} {'s/run':>6s}")
    simulate(setups(cases[:1], None, {"kind": "true"}, PlannerConfig())[0])  # warm caches
    for mode in modes:
        cfg = (PlannerConfig(high_wind_mode=mode) if mode in ("drift", "paper")
               else PlannerConfig())
        for name, gusts, est in conditions:
            run(f"{mode}: {name}", setups(cases, gusts, est, cfg))
    print("target (steady, true wind): median <= 15 m, every miss <= 40 m, every landing "
          "within 45 deg of into-wind", file=sys.stdout)


if __name__ == "__main__":
    main()
