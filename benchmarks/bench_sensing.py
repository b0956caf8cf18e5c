"""`make bench-sensing`: what realistic sensing and a flare cost or buy (issue 15).

The first ``SENS_N`` (default 100) draws of the ``paper-flat`` campaign (Fowler & Rogers
Sec. IV.B: hand-off in an 800 ft square, 500 ft up, wind U(0, 0.9 V_ss) from anywhere,
the paper's gusts) are flown four ways:

(a) the paper's estimator: a 4 s moving average of the **true** wind plus 10 % noise,
    guidance on the true state;
(a') the new GNSS least-squares estimator fed the true ground velocity and heading
    (perfect sensors: the estimator's own cost);
(b) the new estimator on simulated sensors (GNSS, barometer, magnetometer at their
    defaults, docs/sensing.md): the guidance and the MPC read only sensed values;
(c) (b) plus the flare (both brakes at 3 m above the ground).

Printed per arm: CEP50 / CEP90 (median and 90th percentile of the horizontal miss over
the landed runs), the into-wind share, the estimator's wind error (RMS over the flight
against the true wind at the vehicle and against the mean wind, and at the last replan),
the touchdown speeds (median and 90th percentile) and the wall time.  Runs are spread over
``SENS_WORKERS`` (default 2) processes.  ``SENS_SEEDS`` ("2014 77 78 79") draws the
``SENS_N`` runs from each of those master seeds of the campaign instead of the preset's own
and pools them, with 95 % bootstrap intervals on CEP50, CEP90 and the into-wind share
(issue 32's targets are over ≥ 4 seeds); ``SENS_ARMS`` picks arms.  4 x 100 flights
took 72 s on two shared cores (load ≈ 5), 4 x 200 took 415 s at load ≈ 7: a few minutes.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

N = int(os.environ.get("SENS_N", "100"))
WORKERS = int(os.environ.get("SENS_WORKERS", "2"))
FLARE_M = 3.0
ALL_ARMS = ("a", "a'", "b", "c", "d'", "d")
ARMS = tuple(a for a in os.environ.get("SENS_ARMS", " ".join(ALL_ARMS)).split()
             if a in ALL_ARMS)
START = int(os.environ.get("SENS_START", "0"))
EST_EXTRA = json.loads(os.environ.get("SENS_EST", "{}"))
"""Extra keys of arms (d') and (d)'s ``gnss-heading`` spec (``SENS_EST``, JSON), for tuning."""
SEEDS = tuple(int(v) for v in os.environ.get("SENS_SEEDS", "").replace(",", " ").split())
"""Master seeds of the paper-flat campaign to draw from (``SENS_SEEDS``, e.g. "2014 77 78
79"; empty: the preset's own, 2014); every arm's figures are then pooled over the seeds,
with 95 % bootstrap intervals."""
LABELS = {"a": "(a) paper: moving average of the true wind, true state",
          "a'": "(a') GNSS least squares, perfect sensors",
          "b": "(b) GNSS least squares on simulated sensors",
          "c": f"(c) (b) + flare at {FLARE_M:g} m",
          "d'": "(d') GNSS + heading Kalman (gnss-heading), perfect sensors",
          "d": "(d) GNSS + heading Kalman on simulated sensors"}


def fly(job):
    seed, k, arm = job
    from foilpath.campaign.dispersions import make_run_scenario
    from foilpath.campaign.spec import load_campaign
    from foilpath.scenario import build, mean_wind_of, parse_scenario
    from foilpath.sim.closed_loop import simulate

    camp = load_campaign("paper-flat")
    if seed is not None:
        camp = camp.with_overrides(seed=seed)
    doc = make_run_scenario(camp, k).to_json()
    if arm in ("a'", "b", "c"):
        doc["estimator"] = {"kind": "gnss-ls"}
    if arm in ("d'", "d"):
        doc["estimator"] = {"kind": "gnss-heading", **EST_EXTRA}
    if arm in ("b", "c", "d"):
        doc["sensors"] = {"enabled": True}
    if arm == "c":
        doc["guidance"]["flare_height_m"] = FLARE_M
    sc = parse_scenario(doc, f"bench#{k}")
    t0 = time.perf_counter()
    r = simulate(build(sc))
    wall = time.perf_counter() - t0
    h = r.histories
    en = h["wind_est_north_mps"] - h["wind_true_north_mps"]
    ee = h["wind_est_east_mps"] - h["wind_true_east_mps"]
    mean = mean_wind_of(sc)
    wm = np.array([mean.at(a) for a in h["altitude_m"]])
    mn = h["wind_est_north_mps"] - wm[:, 0]
    me = h["wind_est_east_mps"] - wm[:, 1]
    last = r.plans[-1]
    tl = last.t_s
    wt = (np.interp(tl, h["t_s"], h["wind_true_north_mps"]),
          np.interp(tl, h["t_s"], h["wind_true_east_mps"]))
    wu = last.plan.wind_used_mps
    return {"k": k, "arm": arm, "miss": r.miss_distance_m,
            "rel": r.landing_heading_rel_wind_deg, "into": r.landed_into_wind,
            "sq_err": float(np.sum(en ** 2 + ee ** 2)), "sq_err_mean": float(np.sum(mn ** 2
                                                                                + me ** 2)),
            "n_hist": int(en.size),
            "err_last": (math.hypot(wu[0] - wt[0], wu[1] - wt[1]) if wu is not None
                         else math.nan),
            "vz": r.touchdown_vertical_speed_mps, "vh": r.touchdown_horizontal_speed_mps,
            "fallbacks": r.fallback_plans, "wall": wall}


def pct(a, q):
    a = np.asarray([v for v in a if math.isfinite(v)], dtype=float)
    return float(np.percentile(a, q)) if a.size else math.nan


def main() -> int:
    seeds = SEEDS or (None,)
    jobs = [(seed, k, arm) for seed in seeds for k in range(START, START + N) for arm in ARMS]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(WORKERS) as ex:
        res = list(ex.map(fly, jobs, chunksize=4))
    total = time.perf_counter() - t0
    print(f"bench-sensing: paper-flat draws {START}..{START + N - 1} of master seeds "
          f"{list(SEEDS) or 'the preset seed 2014'}, {len(ARMS)} arms, "
          f"{len(jobs)} "
          f"flights, {WORKERS} processes, {total:.0f} s wall")
    print(f"{'arm':<58} {'CEP50':>6} {'CEP90':>6} {'into':>5} {'wRMS':>5} {'wRMSm':>5} "
          f"{'wLast':>5} {'vz50':>5} {'vz90':>5} {'vh50':>5} {'vh90':>5} {'fb':>3} {'s/run':>5}")
    for arm in ARMS:
        rs = [r for r in res if r["arm"] == arm]
        miss = [r["miss"] for r in rs]
        rel = [r for r in rs if math.isfinite(r["rel"])]
        into = sum(bool(r["into"]) for r in rel) / max(len(rel), 1)
        n_h = sum(r["n_hist"] for r in rs)
        rms = math.sqrt(sum(r["sq_err"] for r in rs) / n_h)
        rms_m = math.sqrt(sum(r["sq_err_mean"] for r in rs) / n_h)
        last = float(np.sqrt(np.nanmean([r["err_last"] ** 2 for r in rs])))
        print(f"{LABELS[arm]:<58} {pct(miss, 50):6.1f} {pct(miss, 90):6.1f} {into:5.0%} "
              f"{rms:5.2f} {rms_m:5.2f} {last:5.2f} {pct([r['vz'] for r in rs], 50):5.2f} "
              f"{pct([r['vz'] for r in rs], 90):5.2f} {pct([r['vh'] for r in rs], 50):5.2f} "
              f"{pct([r['vh'] for r in rs], 90):5.2f} {sum(r['fallbacks'] for r in rs):3d} "
              f"{np.median([r['wall'] for r in rs]):5.2f}")
    print("CEP in m (horizontal miss, landed runs); into: share landed within 45 deg of "
          "into-wind; wRMS: RMS |estimate - true wind at the vehicle| over the flight, "
          "m/s; wRMSm: the same against the mean (gust-free) wind; wLast: RMS error of the "
          "wind the last plan used vs the true wind then; vz/vh: touchdown sink rate and "
          "ground speed, median and 90th percentile, m/s; fb: fallback plans flown.")
    rng = np.random.default_rng(20261224)  # the bootstrap's own, fixed
    for arm in ARMS:
        miss = np.array([r["miss"] for r in res if r["arm"] == arm and math.isfinite(r["miss"])])
        into = np.array([bool(r["into"]) for r in res
                         if r["arm"] == arm and math.isfinite(r["rel"])], dtype=float)
        b50, b90, bin_ = [], [], []
        for _ in range(2000):
            m = miss[rng.integers(0, miss.size, miss.size)]
            b50.append(np.percentile(m, 50))
            b90.append(np.percentile(m, 90))
            bin_.append(into[rng.integers(0, into.size, into.size)].mean())
        lo_hi = [np.percentile(b, [2.5, 97.5]) for b in (b50, b90, bin_)]
        print(f"{LABELS[arm]}: n {miss.size}, CEP50 {np.percentile(miss, 50):.1f} m "
              f"[{lo_hi[0][0]:.1f}, {lo_hi[0][1]:.1f}], CEP90 {np.percentile(miss, 90):.1f} m "
              f"[{lo_hi[1][0]:.1f}, {lo_hi[1][1]:.1f}], into wind {into.mean():.0%} "
              f"[{lo_hi[2][0]:.0%}, {lo_hi[2][1]:.0%}] (95 % bootstrap, 2000 resamples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
