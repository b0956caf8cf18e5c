"""The release phases' step size against the same drop stepped at ``dt_s`` all the way
(docs/release.md, "Step size").

``waimea-canyon-release`` in its steady layered wind with the true state (no gusts, no
sensors, the sample's seed), flown with ``release_guidance.step_multiple`` 1..5: the time
and position of the energy-management entry and of the hand-off to terminal guidance,
their offsets from the step-1 drop (m), the miss (m) and the CPU time of the flight (s).

With ``--speed``: instead, the 20 speed flights of ``make bench-release`` (seeds
9001-9020, sensed, gusty as the sample is) flown at 2 × and 5 × ``dt_s`` interleaved,
three times each; the fastest CPU time of the three per flight and step (the machine's
other tenants only ever add time), their median / p95 / max, and the median per-flight
ratio.  Each step size draws its own gust and sensor realisation per step, so the ratio
is of costs, not of the same flights.

Run: ``PYTHONPATH=backend:frontend python benchmarks/release_step.py [--speed]``
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate


def speed(reps: int = 3, multiples=(2, 5)) -> None:
    base = load_scenario("waimea-canyon-release").to_json()
    simulate(build(parse_scenario(base)))  # warm the kernels, not timed
    cpu = {m: [] for m in multiples}
    for seed in range(9001, 9021):
        best = dict.fromkeys(multiples, math.inf)
        for _ in range(reps):
            for m in multiples:
                doc = json.loads(json.dumps(base))
                doc["simulation"]["seed"] = seed
                doc["release_guidance"]["step_multiple"] = m
                setup = build(parse_scenario(doc))
                c0 = time.process_time()
                simulate(setup)
                best[m] = min(best[m], time.process_time() - c0)
        for m in multiples:
            cpu[m].append(best[m])
        print(f"seed {seed}: " + ", ".join(f"{m} x dt_s {best[m]:.2f} s" for m in multiples),
              flush=True)
    for m in multiples:
        c = np.array(cpu[m])
        print(f"{m} x dt_s: fastest of {reps}, CPU median {np.median(c):.2f} s, p95 "
              f"{np.percentile(c, 95):.2f} s, max {c.max():.2f} s")
    a, b = multiples
    print(f"median ratio {b} x / {a} x per flight: "
          f"{np.median(np.array(cpu[b]) / np.array(cpu[a])):.3f}")


def main() -> int:
    if "--speed" in sys.argv[1:]:
        speed()
        return 0
    base = load_scenario("waimea-canyon-release").to_json()
    base["wind"]["gusts"] = {"model": "none"}
    base["sensors"] = {"enabled": False}
    base["estimator"] = {"kind": "true"}
    ref = None
    print("multiple  EM entry: t s, offset m   hand-off: t s, offset m   miss m   CPU s")
    for m in (1, 2, 3, 4, 5):
        doc = json.loads(json.dumps(base))
        doc["release_guidance"]["step_multiple"] = m
        setup = build(parse_scenario(doc))
        c0 = time.process_time()
        r = simulate(setup)
        cpu = time.process_time() - c0
        em = next(p for p in r.phases if p.phase == "energy-management")
        ho = next(p for p in r.phases if p.phase == "terminal")
        if ref is None:
            ref = (em, ho)
        d_em = math.hypot(em.north_m - ref[0].north_m, em.east_m - ref[0].east_m)
        d_ho = math.hypot(ho.north_m - ref[1].north_m, ho.east_m - ref[1].east_m)
        print(f"{m:8d}  {em.start_s:9.1f} {d_em:10.2f}   {ho.start_s:12.1f} {d_ho:10.2f}"
              f"   {r.miss_distance_m:6.2f}   {cpu:5.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
