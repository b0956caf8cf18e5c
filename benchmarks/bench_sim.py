"""`make bench-sim`: wall time of closed-loop runs from 500 ft (issue: flight simulation).

A fixed set of seeded gusty scenarios drawn like the paper's flat Monte Carlo (Fowler &
Rogers 2014, Sec. IV.B): hand-off in an 800 × 800 ft square with positive altitude
margin, 500 ft up, heading at the target ±90°, wind from any direction at 0–90 % of
airspeed, paper gusts (σ 4 ft/s, 30°) and the 4 s moving-average wind estimator.
Target on one core: ≤ 0.25 s per run including planning (≥ 150× faster than real time).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from corpus import paper_like, timed_flights  # noqa: E402
from foilpath.progress import progress_iter  # noqa: E402
from foilpath.scenario import build, parse_scenario, reference_kinematics  # noqa: E402
from foilpath.sim.closed_loop import simulate  # noqa: E402

N_RUNS = 30


def scenario_doc(st, w, seed: int) -> dict:
    speed = math.hypot(*w)
    frm = math.degrees(math.atan2(-w[1], -w[0])) % 360.0
    return {"schema_version": 1, "name": f"bench-{seed}",
            "handoff": {"north_m": st.north_m, "east_m": st.east_m,
                        "altitude_m": st.altitude_m,
                        "heading_deg": math.degrees(st.heading_rad) % 360.0},
            "wind": {"speed_mps": speed, "from_deg": frm, "gusts": {"model": "paper"}},
            "estimator": {"kind": "moving-average"}, "simulation": {"seed": seed}}


def main() -> None:
    params = reference_kinematics()
    cases = paper_like(N_RUNS, params, seed=4242)
    setups = [build(parse_scenario(scenario_doc(st, w, k + 1))) for k, (_, st, w) in
              enumerate(cases)]
    simulate(setups[0])  # compile / load caches outside the timing
    wall, flight, plan_t, n_plans, misses = [], [], [], [], []
    for s in progress_iter(setups, sys.stderr, "flying"):
        r, w = timed_flights([s])[0]
        wall.append(w)
        flight.append(r.flight_time_s)
        plan_t.append(sum(r.planner_solve_times_s))
        n_plans.append(len(r.planner_solve_times_s))
        misses.append(r.miss_distance_m)
    wall, flight, plan_t = map(np.array, (wall, flight, plan_t))
    print(f"\nclosed-loop benchmark: {N_RUNS} seeded gusty runs from 500 ft, dt = 0.02 s, "
          "one process, one core")
    print(f"  wall time per run  median {np.median(wall):.3f} s   p95 "
          f"{np.percentile(wall, 95):.3f} s   max {wall.max():.3f} s   (target ≤ 0.25 s)")
    print(f"  of which planning  median {np.median(plan_t):.3f} s   "
          f"({np.median(n_plans):.0f} planner calls per run, median)")
    ratio = flight / wall
    print(f"  flight time        median {np.median(flight):.1f} s; faster than real time: "
          f"median {np.median(ratio):.0f}×, min {ratio.min():.0f}× (target ≥ 150×)")
    print(f"  miss distance      median {np.median(misses):.1f} m (CEP50 of this small set)")


if __name__ == "__main__":
    main()
