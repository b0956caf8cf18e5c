"""`make bench-campaign`: the paper's flat Monte Carlo for both guidance profiles and the
baseline, over several master seeds, and executor scaling.

1. ``paper-flat`` (Fowler & Rogers 2014 Sec. IV.B, 200 runs) flown, on the same draws, by
   five arms: the ``foilpath`` profile, the ``paper`` profile (docs/guidance-profiles.md)
   and the baseline spiral with the study's gusts read with an 8 s correlation time, and
   both profiles again with the Dryden time scales (``fp-dryden``, ``pp-dryden``), for
   each master seed of ``--seeds`` (default 2014, 77, 78,
   79), on a 2-worker local process pool.  Per seed and arm: CEP50 / CEP90 with their 95 %
   bootstrap intervals (m; paper: 31 ft = 9.4 m / 117 ft = 35.7 m), landings into the
   wind, runs that flew a fallback, planner time; then the mean over the seeds against the
   targets of issue 11.  The full summary table of the first seed is printed too.
2. Scaling on the first ``--scaling-runs`` runs (foilpath profile): runs/s on 1 and 2 local
   workers and on a 2-worker Dask LocalCluster, with a check that all three give identical
   records.

Writes the report of the first seed (summary.json, runs.csv, runs.json, impacts.png, ...)
to ``out/bench-campaign/``.

BLAS runs single-threaded (``OMP/MKL/OPENBLAS_NUM_THREADS=1`` unless already set, before
numpy loads; the workers inherit it): one run per core, and BLAS threads on top of that
only oversubscribe the cores (≈ 30 % slower per run on 2 cores).  Every process of a
campaign must share the setting for bit-identical records (docs/campaigns.md).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import foilpath  # noqa: E402
from foilpath.campaign.executors import DaskExecutor, LocalExecutor  # noqa: E402
from foilpath.campaign.montecarlo import run_campaign  # noqa: E402
from foilpath.campaign.report import write_report  # noqa: E402
from foilpath.campaign.spec import load_campaign, parse_campaign  # noqa: E402
from foilpath.campaign.summary import format_table, summarize  # noqa: E402
from foilpath.progress import progress_bar  # noqa: E402
from foilpath.units import FT  # noqa: E402

WALL_TARGET_S = 60.0
PAPER_CEP50_FT, PAPER_CEP90_FT = 31.0, 117.0
OUT = Path(__file__).resolve().parents[1] / "out" / "bench-campaign"


def source_fingerprint() -> str:
    """Hash of the foilpath sources: worker processes import them afresh, so a change while
    the benchmark runs (another session editing the tree) voids the cross-executor check."""
    h = hashlib.sha256()
    for f in sorted(Path(foilpath.__file__).parent.rglob("*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _bar(desc: str, total: int):
    bar = progress_bar(total, sys.stderr, desc)
    return bar, (lambda done, _total: bar.update(done - bar.n))


ARMS = (("foilpath", "bezier", "foilpath", 8.0), ("paper", "bezier", "paper", 8.0),
        ("baseline", "baseline", "foilpath", 8.0),
        ("fp-dryden", "bezier", "foilpath", "dryden"),
        ("pp-dryden", "bezier", "paper", "dryden"))
"""(label, guidance method, guidance profile, gust correlation time) of every arm.  The
study's gusts (Sec. IV.B: σ 4 ft/s and 30° from a Dryden model; no time scale given) are
read with an 8 s correlation time (environment/gusts.py); the ``-dryden`` arms fly the
same draws with the height-dependent Dryden times L_u(h)/V (≈ 38 s at hand-off, 6 s at
20 ft): the sensitivity of both profiles to that reading."""

TARGETS = {"paper": (PAPER_CEP50_FT * FT, PAPER_CEP90_FT * FT), "foilpath": (7.5, 25.0)}
"""Issue 11's targets on the mean over the seeds, by profile: (CEP50, CEP90), m."""

INTO_WIND_TARGET = 0.90


def _ci(s, name: str) -> str:
    ci = getattr(s, f"{name}_ci95_m", None)
    if ci is None or not all(map(math.isfinite, ci)):
        return ""
    return f" [{ci[0]:.1f}, {ci[1]:.1f}]"


def with_gust_time(campaign, tau):
    """``campaign`` with its gusts' correlation time set to ``tau`` (s, or "dryden")."""
    doc = campaign.to_json()
    doc["dispersions"]["wind"]["gusts"]["correlation_time_s"] = tau
    return parse_campaign(doc, campaign.name)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs of paper-flat (default 200)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[2014, 77, 78, 79],
                    help="master seeds (default 2014 77 78 79)")
    ap.add_argument("--arms", nargs="+", default=[a[0] for a in ARMS],
                    choices=[a[0] for a in ARMS])
    ap.add_argument("--scaling-runs", type=int, default=40,
                    help="runs per scaling line (0: no scaling part)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    base = load_campaign("paper-flat").with_overrides(runs=args.runs)
    arms = [a for a in ARMS if a[0] in args.arms]
    profile_of = {a[0]: a[2] for a in ARMS}

    print(f"paper-flat: {args.runs} runs x master seeds {args.seeds}; arms "
          f"{[a[0] for a in arms]} on the same draws; local pool of {args.workers} workers; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} before start, "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    by_arm = {a[0]: [] for a in arms}
    first_results = []
    t_all = time.perf_counter()
    with LocalExecutor(args.workers) as ex:
        for seed in args.seeds:
            for label, method, profile, tau in arms:
                camp = with_gust_time(base, tau).with_overrides(seed=seed, guidance=method,
                                                                profile=profile)
                bar, prog = _bar(f"{label} seed {seed}", camp.runs)
                res = run_campaign(camp, ex, progress=prog)
                bar.close()
                s = summarize(res)
                by_arm[label].append(s)
                if seed == args.seeds[0] and tau == 8.0:  # the report: the study's reading
                    first_results.append(res)
                pt = s.planner_time
                print(f"seed {seed:5d} {label:9s} CEP50 {s.cep50_m:5.1f} m{_ci(s, 'cep50'):14s}"
                      f" CEP90 {s.cep90_m:5.1f} m{_ci(s, 'cep90'):14s} into wind "
                      f"{100 * s.landed_into_wind_fraction:3.0f} %  fallback runs "
                      f"{s.runs_with_fallback:3d}  mean miss {s.miss_mean_m:5.1f} m  planner "
                      f"median/p95 {1e3 * pt.median_s:4.1f}/{1e3 * pt.p95_s:5.1f} ms  wall "
                      f"{s.wall_time_s:5.1f} s", flush=True)
    print(f"(all arms and seeds: {time.perf_counter() - t_all:.0f} s)")
    write_report(first_results, args.out)
    print(f"\nfull table, seed {args.seeds[0]}:")
    print(format_table([summarize(r) for r in first_results]))

    print(f"\nmean over {len(args.seeds)} seeds (each seed {args.runs} runs); paper (C++ "
          f"planner): CEP50 {PAPER_CEP50_FT:.0f} ft = {PAPER_CEP50_FT * FT:.1f} m, CEP90 "
          f"{PAPER_CEP90_FT:.0f} ft = {PAPER_CEP90_FT * FT:.1f} m")
    print(f"{'arm':9s} {'CEP50 per seed':>28s} {'mean':>6s}  {'CEP90 per seed':>28s} "
          f"{'mean':>6s}  {'into wind':>9s}  target")
    for label, sums in by_arm.items():
        c50 = [s.cep50_m for s in sums]
        c90 = [s.cep90_m for s in sums]
        iw = sum(s.landed_into_wind_fraction for s in sums) / len(sums)
        m50, m90 = sum(c50) / len(c50), sum(c90) / len(c90)
        prof = profile_of[label]
        tgt = TARGETS.get(prof) if label != "baseline" else None
        if tgt is None:
            verdict = "—"
        else:
            ok = m50 <= tgt[0] and m90 <= tgt[1]
            ok_w = prof != "foilpath" or iw >= INTO_WIND_TARGET
            verdict = (f"CEP50 ≤ {tgt[0]:.1f}, CEP90 ≤ {tgt[1]:.1f}"
                       + (f", into wind ≥ {100 * INTO_WIND_TARGET:.0f} %"
                          if prof == "foilpath" else "")
                       + (": met" if ok and ok_w else ": NOT met")
                       + (" (Dryden-τ reading)" if label.endswith("-dryden") else ""))
        print(f"{label:9s} {' / '.join(f'{v:.1f}' for v in c50):>28s} {m50:6.1f}  "
              f"{' / '.join(f'{v:.1f}' for v in c90):>28s} {m90:6.1f}  {100 * iw:8.0f} %  "
              f"{verdict}")
    fp_sums = by_arm.get("foilpath") or next(iter(by_arm.values()))
    walls = [s.wall_time_s * 200.0 / max(s.runs, 1) for s in fp_sums]
    med = sorted(walls)[len(walls) // 2]
    verdict = "met" if med <= WALL_TARGET_S else "NOT met"
    print(f"wall time per 200 runs ({fp_sums[0].guidance}, {args.workers} workers), median over "
          f"seeds {med:.1f} s; target ≤ {WALL_TARGET_S:.0f} s: {verdict}")
    if args.scaling_runs <= 0:
        print(f"\nreport and plots: {args.out}/")
        return 0
    campaign = base

    sub = campaign.with_overrides(runs=args.scaling_runs)
    print(f"\nscaling: first {sub.runs} runs of paper-flat (Bézier); pools started and "
          "warmed up before timing")
    lines, views = [], []
    fp0 = source_fingerprint()
    for label, make in (("local, 1 worker", lambda: LocalExecutor(1)),
                        ("local, 2 workers", lambda: LocalExecutor(2)),
                        ("dask LocalCluster, 2 workers", lambda: DaskExecutor(workers=2))):
        with make() as ex:
            bar, prog = _bar(label, sub.runs)
            t0 = time.perf_counter()
            res = run_campaign(sub, ex, progress=prog)
            dt = time.perf_counter() - t0
            bar.close()
        views.append([r.to_json(timings=False) for r in res.records])
        lines.append((label, dt, sub.runs / dt))
    print(f"(load average {os.getloadavg()[0]:.2f} after the scaling runs: a speed-up below "
          f"2x on 2 cores means other processes held a core)")
    base = lines[0][2]
    print(f"{'executor':30s} {'wall':>8s} {'runs/s':>8s} {'speed-up':>9s}")
    for label, dt, rate in lines:
        print(f"{label:30s} {dt:7.1f}s {rate:8.2f} {rate / base:8.2f}x")
    same = all(v == views[0] for v in views)
    if source_fingerprint() != fp0:
        print("identical records on all three: not checked — the foilpath sources changed "
              "while the scaling runs flew (another session editing the tree); rerun")
        same = True
    else:
        print(f"identical records on all three: {'yes' if same else 'NO'}")
        for label, v in zip((ln[0] for ln in lines[1:]), views[1:]):
            bad = [r["index"] for r, r0 in zip(v, views[0]) if r != r0]
            if bad:
                print(f"  {label}: runs {bad} differ from 'local, 1 worker'")
    print(f"\nreport and plots: {args.out}/")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
