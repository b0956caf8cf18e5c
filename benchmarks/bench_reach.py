"""`make bench-reach`: the default reach map (41 x 41 positions x 8 headings) and its speed.

For each scenario (default ``paper-nominal``):

1. the default map on a local process pool (``--workers``, default 2): wall time (target
   ≤ 60 s on this 2-core machine), plans/s, cells of each kind, planner time per cell
   (median, p95, max, and the share of the total spent in each plan kind);
2. a serial sample (every ``--stride``-th planned cell of the same map, planned again in
   this process): single-process plans/s, the pool's speed-up over it, and a check that
   the sample's answers equal the pool's bit for bit.

Writes ``out/bench-reach/<scenario>/reach.json`` and ``reach.png``.

BLAS runs single-threaded (``OMP/MKL/OPENBLAS_NUM_THREADS=1`` unless already set), as in
``bench_campaign.py``: one plan per core.  Wall times are measured on whatever else the
machine is doing; the load average is printed beside them.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from foilpath.campaign.executors import LocalExecutor  # noqa: E402
from foilpath.guidance.planner import warmup  # noqa: E402
from foilpath.progress import progress_bar  # noqa: E402
from foilpath.reach import inputs_of, plan_cell, reach_map  # noqa: E402
from foilpath.reach.report import write_outputs  # noqa: E402
from foilpath.scenario import build, load_scenario  # noqa: E402

WALL_TARGET_S = 60.0
OUT = Path(__file__).resolve().parents[1] / "out" / "bench-reach"


def _bar(desc: str):
    bar = progress_bar(0, sys.stderr, desc, unit="plan")  # lines, not a bar, in logs

    def progress(done: int, total: int) -> None:
        if bar.total != total:
            bar.total = total
        bar.update(done - bar.n)
    return bar, progress


def _load() -> str:
    try:
        one, five, fifteen = os.getloadavg()
        return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"
    except OSError:
        return "load average unknown"


def bench(name: str, workers: int, stride: int) -> dict:
    setup = build(load_scenario(name))
    ex = LocalExecutor(workers)
    t0 = time.perf_counter()
    with ex:
        t_start = time.perf_counter() - t0
        bar, progress = _bar(f"reach {name}")
        try:
            res = reach_map(setup, executor=ex, progress=progress)
        finally:
            bar.close()
    out = OUT / name
    write_outputs(res, out)
    planned = [c for c in res.cells if c.planned]
    st = np.array([c.solve_time_s for c in planned])
    print(f"\n== {name}: {res.grid.n} x {res.grid.n} positions x {len(res.grid.headings_deg)} "
          f"headings at {res.grid.altitudes_m[0]:.1f} m ({_load()})")
    print(f"   grid: centre ({res.grid.center_north_m:.1f}, {res.grid.center_east_m:.1f}) m, "
          f"half side {res.grid.half_width_m:.1f} m, spacing {res.grid.spacing_m:.1f} m")
    print(f"   cells: {res.counts()}; {sum(c.timed_out for c in planned)} hit a planner "
          "time guard")
    verdict = "meets" if res.plan_wall_time_s <= WALL_TARGET_S else "MISSES"
    print(f"   wall time {res.plan_wall_time_s:.1f} s for {res.n_planned} plans on "
          f"{res.executor} ({verdict} the {WALL_TARGET_S:.0f} s target); pool start-up "
          f"{t_start:.1f} s not included")
    print(f"   plans/s {res.plans_per_s:.1f}")
    print(f"   planner time per cell: median {np.median(st) * 1e3:.1f} ms, "
          f"p95 {np.percentile(st, 95) * 1e3:.1f} ms, max {st.max() * 1e3:.1f} ms")
    total = st.sum()
    shares = []
    for kind in ("bezier", "circle", "dubins"):
        t = sum(c.solve_time_s for c in planned if c.kind == kind)
        n = sum(c.kind == kind for c in planned)
        if n:
            shares.append(f"{kind} {n} cells, {t / n * 1e3:.1f} ms each, "
                          f"{100 * t / total:.0f} % of the time")
    print("   by kind: " + "; ".join(shares))
    # serial sample: single-process speed and bit-for-bit agreement with the pool
    warmup()
    inputs = inputs_of(setup)
    sample = planned[::stride]
    t1 = time.perf_counter()
    same = 0
    for c in sample:
        p = plan_cell(inputs, c.north_m, c.east_m, c.altitude_m, c.heading_deg)
        same += (p.kind, p.n_curves, p.predicted_miss_m, p.evaluations) == (
            c.kind, c.n_curves, c.predicted_miss_m, c.evaluations)
    t_serial = time.perf_counter() - t1
    serial_rate = len(sample) / t_serial
    print(f"   serial sample: {len(sample)} plans in {t_serial:.1f} s = {serial_rate:.1f} "
          f"plans/s in one process; pool speed-up x{res.plans_per_s / serial_rate:.2f} on "
          f"{workers} workers; {same}/{len(sample)} identical to the pool's cells")
    print(f"   wrote {out}/reach.json, reach.png")
    return {"scenario": name, "wall_s": res.plan_wall_time_s, "plans_per_s": res.plans_per_s,
            "identical": same == len(sample)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append",
                    help="scenario file or embedded name (repeatable; default paper-nominal)")
    ap.add_argument("--workers", type=int, default=2, help="local pool processes (default 2)")
    ap.add_argument("--stride", type=int, default=20,
                    help="serial sample: every STRIDE-th planned cell (default 20)")
    args = ap.parse_args(argv)
    rows = [bench(name, args.workers, args.stride)
            for name in (args.scenario or ["paper-nominal"])]
    print()
    for r in rows:
        print(f"bench-reach {r['scenario']}: {r['plans_per_s']:.1f} plans/s, wall "
              f"{r['wall_s']:.1f} s (target {WALL_TARGET_S:.0f} s), serial sample "
              f"{'identical' if r['identical'] else 'DIFFERS'}")
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
