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

The issue-32 §3 set (``HW_SET=issue32`` runs only it; ``HW_SET=issue13`` only the sets
above; unset: both): wind 0.9-1.3 V_ss, hand-offs drawn as :func:`high_wind_cases` draws
them (:func:`issue32_cases`, own seeds ``ISSUE32_SEEDS``, ``HW32_N`` drops per seed, default
10), each flown in light and in moderate MIL-F-8785C Dryden turbulence with the sensors
on and the ``gnss-heading`` estimator, under the default (``foilpath``) profile as the
product flies it (``FlightSetup``'s defaults).  It prints median / p90 / max miss and the
fraction landing within 45° of into-the-wind with 95 % bootstrap intervals (resampling
drops, seeded generator), per intensity and pooled, then the worst drops: seed, W / V,
intensity, miss, the farthest the vehicle went downwind of the target more than
``LAST_S`` before touchdown (and whether the true wind then exceeded the airspeed), and
the plan kinds flown.  ``HW32_JSON=path`` also writes every drop's row there.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from corpus import timed_flights  # noqa: E402
from foilpath.environment.dryden import DrydenConfig
from foilpath.environment.gusts import PaperGustConfig
from foilpath.environment.sensors import SensorConfig
from foilpath.environment.terrain import Heightfield
from foilpath.environment.wind import SteadyWind
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.sim.closed_loop import FlightSetup, simulate
from foilpath.sim.settings import GuidanceSettings
from foilpath.vehicle.reference import REFERENCE_FIT

N_CASES = int(os.environ.get("HW_N", "40"))
HW_SET = os.environ.get("HW_SET", "")
ISSUE32_SEEDS = (3201, 3202, 3203, 3204)
"""Corpus seeds of the issue-32 set (one hand-off draw each)."""
ISSUE32_N = int(os.environ.get("HW32_N", "10"))
ISSUE32_INTENSITIES = ("light", "moderate")
LAST_S = 5.0
"""The last seconds before touchdown in which being downwind of the target is not
counted, s."""
BOOT_N = 2000


def high_wind_cases(n: int, seed: int = 1305, ratio_range=(1.05, 1.35)) -> list:
    """``n`` (state, wind (w_n, w_e)) hand-offs upwind of a target at the origin, the
    wind ``ratio_range`` × V_ss."""
    k = REFERENCE_FIT.kinematic
    v, vz = k.v_ss_mps, k.v_z_mps
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ratio = rng.uniform(*ratio_range)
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


def setups(cases, gusts, estimator: dict, planner: PlannerConfig,
           turbulent_mode: str = "planner") -> list:
    """The issue-13 flights; ``turbulent_mode``: ``ReplanSettings.turbulent_high_wind_mode``
    ("planner": the mode asked for is flown in gusts too, as before that setting)."""
    g = GuidanceSettings()
    g = dataclasses.replace(g, replanning=dataclasses.replace(
        g.replanning, turbulent_high_wind_mode=turbulent_mode))
    out = []
    for i, (st, w) in enumerate(cases):
        out.append(FlightSetup(
            name=f"hw-{i}", seed=1000 + i, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
            state=st, mean_wind=SteadyWind(*w), gusts=gusts, estimator=dict(estimator),
            planner=planner, guidance=g))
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


def issue32_cases(n: int, seed: int) -> list:
    """The issue-32 §3 hand-offs: :func:`high_wind_cases` with the wind 0.9-1.3 V_ss."""
    return high_wind_cases(n, seed, ratio_range=(0.9, 1.3))


def issue32_setup(seed: int, i: int, state, wind, intensity: str, **kw) -> FlightSetup:
    """Drop ``i`` of corpus seed ``seed``: Dryden ``intensity``, sensors on, the
    ``gnss-heading`` estimator, the default profile (``kw`` overrides FlightSetup fields)."""
    return FlightSetup(
        name=f"hw32-{seed}-{i}-{intensity}", seed=100 * seed + i, terrain=Heightfield.flat(),
        target_ne=(0.0, 0.0), state=state, mean_wind=SteadyWind(*wind),
        gusts=DrydenConfig(intensity=intensity), estimator={"kind": "gnss-heading"},
        sensors=SensorConfig(enabled=True), **kw)


def downwind_excursion(r, wind_ne, v_ss: float) -> tuple:
    """(farthest along the mean wind past the target more than ``LAST_S`` before
    touchdown (m, ≤ 0: never downwind), the true along-wind wind then minus V_ss (m/s),
    the time it first went 5 m downwind (s, NaN: never), the landing's along-wind offset
    (m, < 0: short, upwind of the target))."""
    h = r.histories
    t = np.asarray(h["t_s"])
    wm = math.hypot(*wind_ne)
    u = (wind_ne[0] / wm, wind_ne[1] / wm)
    along = np.asarray(h["north_m"]) * u[0] + np.asarray(h["east_m"]) * u[1]
    keep = t <= t[-1] - LAST_S
    if not keep.any():
        return -math.inf, math.nan, math.nan, float(along[-1])
    k = int(np.argmax(np.where(keep, along, -np.inf)))
    w_al = h["wind_true_north_mps"][k] * u[0] + h["wind_true_east_mps"][k] * u[1]
    dw = np.nonzero(keep & (along > 5.0))[0]
    return (float(along[k]), float(w_al - v_ss), float(t[dw[0]]) if dw.size else math.nan,
            float(along[-1]))


def boot(x, stat, rng) -> tuple:
    """(stat(x), 2.5 %, 97.5 % of stat over ``BOOT_N`` resamples of x)."""
    x = np.asarray(x, dtype=float)
    idx = rng.integers(0, x.size, size=(BOOT_N, x.size))
    bs = np.array([stat(x[j]) for j in idx])
    return float(stat(x)), float(np.percentile(bs, 2.5)), float(np.percentile(bs, 97.5))


def summarise32(label: str, rows: list, seed: int = 32) -> dict:
    """Print and return the issue-32 figures of ``rows`` with bootstrap intervals."""
    rng = np.random.default_rng(seed)
    miss = np.array([r["miss"] for r in rows])
    into = np.array([r["into"] for r in rows], dtype=float)
    out = {"n": len(rows),
           "median": boot(miss, np.median, rng),
           "p90": boot(miss, lambda a: np.percentile(a, 90), rng),
           "max": boot(miss, np.max, rng),
           "into": boot(into, np.mean, rng)}
    f = "{:6.1f} [{:5.1f}, {:5.1f}]"
    print(f"{label:22s} {out['n']:3d} " + " ".join(f.format(*out[k]) for k in
                                                 ("median", "p90", "max"))
          + " {:5.0%} [{:4.0%}, {:4.0%}]".format(*out["into"]), flush=True)
    return out


def run_issue32(n: int = ISSUE32_N, seeds=ISSUE32_SEEDS, worst: int = 10, **kw) -> list:
    """Fly the issue-32 set; print the figures and the worst drops; return the rows."""
    v = REFERENCE_FIT.kinematic.v_ss_mps
    print(f"issue-32 set: {len(seeds)} seeds x {n} hand-offs x {ISSUE32_INTENSITIES}, wind "
          "0.9-1.3 V_ss, Dryden MIL-F-8785C, sensors on, gnss-heading estimator, "
          "foilpath profile, 6DOF, dt = 0.02 s")
    rows = []
    for seed in seeds:
        for i, (st, w) in enumerate(issue32_cases(n, seed)):
            for inten in ISSUE32_INTENSITIES:
                [(r, wall)] = timed_flights([issue32_setup(seed, i, st, w, inten, **kw)])
                dw, wex, t_dw, land = downwind_excursion(r, w, v)
                kinds = []
                for p in r.plans:
                    if not kinds or kinds[-1] != str(p.plan.kind):
                        kinds.append(str(p.plan.kind))
                rows.append({"seed": seed, "i": i, "ratio": math.hypot(*w) / v,
                             "intensity": inten, "miss": r.miss_distance_m,
                             "into": bool(r.landed_into_wind),
                             "rel": r.landing_heading_rel_wind_deg, "dw": dw, "wex": wex,
                             "t_dw": t_dw, "land": land, "t_end": float(r.histories["t_s"][-1]),
                             "kinds": ">".join(kinds), "wall": wall})
    print(f"{'set':22s} {'n':>3s} {'median m [95% CI]':>20s} {'p90 m':>20s} "
          f"{'max m':>20s} {'into wind':>18s}")
    for inten in ISSUE32_INTENSITIES:
        summarise32(inten, [r for r in rows if r["intensity"] == inten])
    summarise32("pooled", rows)
    print("target: median <= 10 m, p90 <= 30 m, max <= 60 m, >= 90 % into the wind")
    print(f"worst {worst}: seed/i, W/V, intensity, miss m (along-wind offset, < 0 short), "
          "|rel| deg, farthest downwind "
          f"before the last {LAST_S:g} s (m; W_along - V then, m/s; first >5 m at t s "
          "of t_end), plan kinds")
    for r in sorted(rows, key=lambda r: -r["miss"])[:worst]:
        stuck = " STUCK" if r["dw"] > 5.0 and r["wex"] > 0.0 else ""
        print(f"  {r['seed']}/{r['i']:<2d} {r['ratio']:4.2f} {r['intensity']:8s} "
              f"{r['miss']:6.1f} ({r['land']:+6.1f}) {abs(r['rel']):4.0f} {r['dw']:7.1f} "
              f"({r['wex']:+5.1f}; "
              f"{r['t_dw']:5.1f} of {r['t_end']:5.1f}){stuck} {r['kinds']}")
    n_dw = sum(1 for r in rows if r["dw"] > 5.0 and r["wex"] > 0.0)
    short = sum(1 for r in rows if r["miss"] > 15.0 and r["land"] < 0.0)
    long_ = sum(1 for r in rows if r["miss"] > 15.0 and r["land"] >= 0.0)
    print(f"misses over 15 m: {short} short (upwind of the target), {long_} past it")
    print(f"downwind of the target by > 5 m before the last {LAST_S:g} s with the true "
          f"along-wind above V_ss: {n_dw}/{len(rows)}; wall median "
          f"{np.median([r['wall'] for r in rows]):.2f} s/run")
    if os.environ.get("HW32_JSON"):  # every drop, for paired before/after comparisons
        Path(os.environ["HW32_JSON"]).write_text(json.dumps(rows, indent=1))
    return rows


def main() -> None:
    if HW_SET not in ("", "issue13", "issue32"):
        raise SystemExit(f"HW_SET must be '', 'issue13' or 'issue32', got {HW_SET!r}")
    if HW_SET != "issue32":
        run_issue13()
    if HW_SET != "issue13":
        run_issue32()


def run_issue13() -> None:
    """The issue-13 sets (steady wind, paper gusts; both high-wind modes)."""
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
    if "high_wind_mode" in fields:  # the default: drift, and Sec. II.E in gusts (issue 32)
        for name, gusts, est in conditions[1:]:
            run(f"default, Sec. II.E in gusts: {name}"[:54],
                setups(cases, gusts, est, PlannerConfig(), "paper"))
    print("target (steady, true wind): median <= 15 m, every miss <= 40 m, every landing "
          "within 45 deg of into-wind", file=sys.stdout)


if __name__ == "__main__":
    main()
