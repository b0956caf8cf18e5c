"""`make records`: fingerprints of the flights and plans that a behaviour-preserving change
must leave identical (issue 29: "prove it the way you already do").

Three record sets, each written whole to JSON and summarised by a SHA-256:

1. ``paper-flat``: the ``foilpath`` profile's 200 runs of the paper's flat Monte Carlo
   (Fowler & Rogers 2014, Sec. IV.B) for each master seed of ``--seeds`` (default 2014, 77,
   78, 79) on a 2-worker local pool, records without timings;
2. ``reach``: every 20th position above ground of ``paper-nominal``'s default reach grid
   (41 x 41 x 8 headings), planned serially with :func:`foilpath.reach.plan_cell`: kind,
   N_C, predicted miss, evaluations;
3. ``bench-sim``: the 30 seeded gusty flights of ``make bench-sim``: impact, miss, flight
   time and every plan's kind and N_C.

Usage::

    python benchmarks/records.py --out before.json            # on the old commit
    python benchmarks/records.py --out after.json --compare before.json

``--quick`` flies one seed of 50 runs instead of four of 200 (a smoke check, not a proof).
Exit status 1 when ``--compare`` finds a difference; the first differing record is printed.
Bit-for-bit comparison is honest here: the same code paths on the same machine.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from bench_sim import N_RUNS, scenario_doc  # noqa: E402
from corpus import paper_like  # noqa: E402
from foilpath.campaign.executors import LocalExecutor  # noqa: E402
from foilpath.campaign.montecarlo import run_campaign  # noqa: E402
from foilpath.campaign.spec import load_campaign  # noqa: E402
from foilpath.reach import inputs_of, plan_cell  # noqa: E402
from foilpath.reach.grid import default_grid, even_headings  # noqa: E402
from foilpath.scenario import build, load_scenario, parse_scenario, reference_kinematics  # noqa: E402,E501
from foilpath.sim.closed_loop import simulate  # noqa: E402


def _sha(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def paper_flat(seeds, runs: int) -> dict:
    base = load_campaign("paper-flat")
    out = {}
    with LocalExecutor(2) as ex:
        for seed in seeds:
            c = base.with_overrides(runs=runs, seed=seed, profile="foilpath")
            res = run_campaign(c, ex)
            out[str(seed)] = [r.to_json(timings=False) for r in res.records]
    return out


def reach_sample(stride: int = 20) -> list:
    setup = build(load_scenario("paper-nominal"))
    inputs = inputs_of(setup)
    alt = setup.scenario.handoff.altitude_m
    g = default_grid(inputs.target_ne, inputs.mean_wind.at, inputs.kinematics.v_ss_mps,
                     inputs.kinematics.v_z_mps, (alt,), n=41, headings=even_headings(8))
    cells = []
    for n in g.north_m:
        for e in g.east_m:
            gr = float(inputs.terrain.height(float(n), float(e)))
            if math.isnan(gr) or alt <= gr:
                continue
            for h in g.headings_deg:
                cells.append((float(n), float(e), alt, float(h)))
    out = []
    for n, e, z, h in cells[::stride]:
        p = plan_cell(inputs, n, e, z, h)
        out.append([n, e, h, p.kind, p.n_curves, p.predicted_miss_m, p.evaluations])
    return out


def bench_sim() -> list:
    cases = paper_like(N_RUNS, reference_kinematics(), seed=4242)
    out = []
    for k, (_, st, w) in enumerate(cases):
        r = simulate(build(parse_scenario(scenario_doc(st, w, k + 1))))
        doc = json.loads(json.dumps(r.to_json(with_histories=False, with_paths=True),
                                    default=float))
        out.append(_without_timings(doc))
    return out


WALL_CLOCK_KEYS = ("solve_time_s", "planner_solve_times_s", "wall_time_s")
"""Measured wall-clock fields: the part of a result that is not reproducible."""


def _without_timings(x):
    if isinstance(x, dict):
        return {k: _without_timings(v) for k, v in x.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(x, list):
        return [_without_timings(v) for v in x]
    return x


def _first_diff(a, b, path="") -> str | None:
    if type(a) is not type(b):
        return f"{path}: {a!r} != {b!r}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}/{k}: only in one"
            d = _first_diff(a[k], b[k], f"{path}/{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_diff(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b)) \
        else f"{path}: {a!r} != {b!r}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/records.json"))
    ap.add_argument("--compare", type=Path, help="a records file to compare against")
    ap.add_argument("--seeds", type=int, nargs="+", default=[2014, 77, 78, 79])
    ap.add_argument("--quick", action="store_true", help="one seed of 50 runs")
    ap.add_argument("--only", nargs="+", choices=["paper-flat", "reach", "bench-sim"],
                    default=["paper-flat", "reach", "bench-sim"])
    args = ap.parse_args(argv)
    seeds, runs = ([args.seeds[0]], 50) if args.quick else (args.seeds, 200)
    doc = {}
    for name in args.only:
        t0 = time.perf_counter()
        if name == "paper-flat":
            doc[name] = paper_flat(seeds, runs)
        elif name == "reach":
            doc[name] = reach_sample()
        else:
            doc[name] = bench_sim()
        print(f"{name:10s} sha {_sha(doc[name])}  ({time.perf_counter() - t0:.1f} s)",
              flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc))
    print(f"wrote {args.out}")
    if args.compare:
        old = json.loads(args.compare.read_text())
        bad = 0
        for name in doc:
            if name not in old:
                print(f"{name}: not in {args.compare}")
                continue
            ref = old[name]
            if name == "paper-flat":
                ref = {k: v for k, v in ref.items() if k in doc[name]}
                ref = {k: v[: len(doc[name][k])] for k, v in ref.items()}
            d = _first_diff(ref, doc[name])
            print(f"{name:10s} {'IDENTICAL' if d is None else 'DIFFERS ' + d}")
            bad += d is not None
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
