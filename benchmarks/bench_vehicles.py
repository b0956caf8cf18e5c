"""`make bench-vehicles`: vehicles beyond the reference (issue 31, docs/vehicle.md §6).

1. **Synthesis + identification of a new vehicle** (target ≤ 10 s on one core): every
   preset but the reference is synthesised from its figures and identified from the
   plant from a cold vehicle cache (no disk cache, in-process caches cleared; the numba
   kernels' own cache stays warm, as in any process after the first: one untimed
   identification first), in this process, 3 repeats; the median CPU time is judged
   against the target (on a shared machine the wall time, printed beside it, is mostly
   waiting for a core).
2. **A flight of any preset** (target ≤ 2× the reference's wall time for the same flight
   time): each preset's embedded sample (``paper-nominal``, ``paper-nominal-uav-2.2kg``,
   ``paper-nominal-heavy-1555kg``) is
   flown closed loop after one warm-up flight, at least 3 times and until 3 s of CPU
   are spent; the median CPU (and wall) time per simulated second and its ratio to
   the reference's are printed, the verdict on CPU time.
3. ``--campaign [RUNS]`` (off by default: CPU-heavy): a paper-style campaign per preset,
   :func:`preset_campaign` (``paper-flat`` scaled to the vehicle, see there), on
   ``--workers`` (default 2) local processes; prints runs, landed, CEP50 and CEP90 with
   their 95 % bootstrap intervals, and the wall time.

Each line ends PASS or FAIL against its target; docs/benchmarks.md has the measured
figures.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import sys
import time
from pathlib import Path

from foilpath.campaign.presets import preset_path
from foilpath.campaign.spec import Campaign, parse_campaign
from foilpath.scenario import build, load_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle import catalog
from foilpath.vehicle.presets import PRESETS
from foilpath.vehicle.synthesis import REFERENCE_FIGURES

IDENTIFY_TARGET_S = 10.0
FLIGHT_RATIO_TARGET = 2.0
REPEATS = 3
FLIGHT_MIN_CPU_S = 3.0
SAMPLES = {"reference": "paper-nominal", "uav-2.2kg": "paper-nominal-uav-2.2kg",
           "heavy-1555kg": "paper-nominal-heavy-1555kg"}
"""The embedded sample flown for each preset."""


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _cold() -> None:
    catalog.fit_of.cache_clear()
    catalog._synthesised.cache_clear()


def time_identification(name: str, repeats: int = REPEATS) -> list[tuple[float, float]]:
    """(wall, CPU) times, s, of ``vehicle_of(name)`` + ``fit_of(plant)`` from a cold
    vehicle cache (``FOILPATH_CACHE_DIR`` set empty for the duration: no disk cache).

    The CPU time is this process's (``time.process_time``): on a shared machine it is
    the "one core" figure, the wall time also counts the time the core was lent to
    others."""
    old = os.environ.get("FOILPATH_CACHE_DIR")
    os.environ["FOILPATH_CACHE_DIR"] = ""
    try:
        out = []
        for _ in range(repeats):
            _cold()
            t0, c0 = time.perf_counter(), time.process_time()
            catalog.fit_of(catalog.vehicle_of(name))
            out.append((time.perf_counter() - t0, time.process_time() - c0))
        _cold()
        return out
    finally:
        if old is None:
            os.environ.pop("FOILPATH_CACHE_DIR", None)
        else:
            os.environ["FOILPATH_CACHE_DIR"] = old


def time_flight(sample: str, repeats: int = REPEATS, min_cpu_s: float = FLIGHT_MIN_CPU_S
                ) -> tuple[float, float, float, float, int]:
    """(median wall s, median CPU s, flight time s, miss m, flights timed) of the
    closed-loop flight of ``sample``: one warm-up flight first, untimed, then at least
    ``repeats`` flights and until ``min_cpu_s`` of CPU is spent (a short flight is timed
    more often: its median is otherwise at the mercy of one scheduling hiccup)."""
    setup = build(load_scenario(sample))
    r = simulate(setup)
    walls, cpus = [], []
    while len(cpus) < repeats or sum(cpus) < min_cpu_s:
        t0, c0 = time.perf_counter(), time.process_time()
        r = simulate(setup)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), r.flight_time_s, \
        r.miss_distance_m, len(cpus)


def turn_scale(name: str) -> float:
    """The vehicle's turn radius V_h / ψ̇_max over the reference's (from the figures)."""
    fig = REFERENCE_FIGURES if name == "reference" else PRESETS[name]
    ref = REFERENCE_FIGURES.polar
    return ((fig.polar.airspeed_mps / fig.polar.max_yaw_rate_rad_s)
            / (ref.airspeed_mps / ref.max_yaw_rate_rad_s))


def glide_ratio(name: str) -> float:
    fig = REFERENCE_FIGURES if name == "reference" else PRESETS[name]
    return fig.polar.airspeed_mps / fig.polar.sink_rate_mps


def preset_campaign(name: str, runs: int = 200) -> Campaign:
    """``paper-flat`` (Fowler & Rogers 2014 Sec. IV.B) flown by preset ``name``, scaled to
    the vehicle.

    With k = the turn-radius ratio :func:`turn_scale` (V_h / ψ̇_max against the
    reference's), the hand-off altitude is 500 ft × k (the same height in turn radii,
    as the ``paper-nominal-cargo`` sample is scaled), and the hand-off square's half-side
    400 ft × k × (L/D) / (L/D)_ref, so that the square is the same fraction of the
    vehicle's glide range h·L/D as the paper's is of the reference's. Everything else is
    the paper's: heading at the target ±90°, positive altitude margin only, wind from
    U(0, 360°) at U(0, 0.9 V_ss) of the vehicle's identified V_ss, gusts σ 4 ft/s and
    30°, moving-average estimator (4 s, 10 %), seed 2014. The reference gives
    ``paper-flat`` itself (with the new schema's ``vehicle``).
    """
    doc = json.loads(preset_path("paper-flat").read_text())
    doc = copy.deepcopy(doc)
    k = turn_scale(name)
    g = glide_ratio(name) / glide_ratio("reference")
    alt = round(152.4 * k, 2)
    half = round(121.92 * k * g, 2)
    doc["name"] = f"paper-flat-{name}"
    doc["description"] = (f"paper-flat scaled to the {name} preset: hand-off {alt} m up "
                          f"in a square of half-side {half} m (k = {k:.3f}, L/D ratio "
                          f"{g:.3f}); bench_vehicles.preset_campaign")
    doc["runs"] = int(runs)
    base = doc["base"]
    base["schema_version"] = 2
    base["vehicle"] = name
    base["name"] = doc["name"]
    base["handoff"] = {**base["handoff"], "altitude_m": alt, "north_m": -half}
    hd = doc["dispersions"]["handoff"]
    hd["altitude_m"] = alt
    hd["region"] = {**hd["region"], "half_side_m": half}
    return parse_campaign(doc, source=doc["name"])


def run_preset_campaigns(runs: int, workers: int) -> list[tuple]:
    from foilpath.campaign.executors import LocalExecutor
    from foilpath.campaign.montecarlo import run_campaign
    from foilpath.campaign.summary import summarize

    rows = []
    for name in SAMPLES:
        c = preset_campaign(name, runs)
        catalog.fit_of(catalog.vehicle_of(name))  # identified once, to the disk cache
        t0 = time.perf_counter()
        with LocalExecutor(workers) as ex:
            res = run_campaign(c, ex)
        wall = time.perf_counter() - t0
        s = summarize(res)
        ci = s.cep_interval
        rows.append((name, c, s, wall))
        print(f"  {name:12s} {c.base.handoff.altitude_m:6.1f} m up, half-side "
              f"{c.dispersions.handoff.region.half_side_m:6.1f} m: {s.runs} runs, "
              f"{s.landed_runs} landed, CEP50 {s.cep50_m:.1f} m "
              f"[{ci.cep50_m[0]:.1f}, {ci.cep50_m[1]:.1f}], CEP90 {s.cep90_m:.1f} m "
              f"[{ci.cep90_m[0]:.1f}, {ci.cep90_m[1]:.1f}], {wall:.0f} s wall "
              f"on {workers} workers", flush=True)
    return rows


def _write(rows, out: Path | None) -> None:
    if out is None:
        return
    doc = [{"preset": n, "altitude_m": c.base.handoff.altitude_m,
            "half_side_m": c.dispersions.handoff.region.half_side_m,
            "runs": s.runs, "landed": s.landed_runs, "cep50_m": s.cep50_m,
            "cep50_ci_m": list(s.cep_interval.cep50_m), "cep90_m": s.cep90_m,
            "cep90_ci_m": list(s.cep_interval.cep90_m), "wall_s": wall}
           for n, c, s, wall in rows]
    out.write_text(json.dumps(doc, indent=1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", nargs="?", type=int, const=200, default=None,
                    metavar="RUNS", help="also fly a paper-style campaign per preset")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--campaign-only", action="store_true",
                    help="skip the timings (with --campaign)")
    ap.add_argument("--out", type=Path, default=None,
                    help="write the campaigns' figures to this JSON file")
    args = ap.parse_args(argv)
    ok = True
    if args.campaign_only:
        rows = run_preset_campaigns(args.campaign or 200, args.workers)
        _write(rows, args.out)
        return 0

    print(f"load average {' / '.join(f'{x:.1f}' for x in os.getloadavg())} on "
          f"{os.cpu_count()} cores")
    print("synthesis + identification of a new vehicle, cold vehicle cache, one process "
          f"(median of {REPEATS}; target ≤ {IDENTIFY_TARGET_S:.0f} s of CPU, the wall "
          "time beside it)")
    time_identification(next(n for n in PRESETS if n != "reference"), 1)  # numba warm-up
    for name in PRESETS:
        if name == "reference":
            continue
        ts = time_identification(name)
        wall = statistics.median(t for t, _ in ts)
        cpu = statistics.median(c for _, c in ts)
        ok &= cpu <= IDENTIFY_TARGET_S
        print(f"  {name:12s} CPU {' / '.join(f'{c:.2f}' for _, c in ts)} s, median "
              f"{cpu:.2f} s (wall median {wall:.2f} s)  {_verdict(cpu <= IDENTIFY_TARGET_S)}",
              flush=True)

    print(f"\nclosed-loop flight of each preset's sample, CPU (and wall) time per simulated "
          f"second (median of ≥ {REPEATS} flights and ≥ {FLIGHT_MIN_CPU_S:.0f} s CPU; "
          f"target ≤ {FLIGHT_RATIO_TARGET:.0f}× the reference's, on CPU time)")
    per, per_wall = {}, {}
    for name, sample in SAMPLES.items():
        catalog.fit_of(catalog.vehicle_of(name))
        wall, cpu, ft, miss, n = time_flight(sample)
        per[name], per_wall[name] = cpu / ft, wall / ft
        ratio = per[name] / per["reference"]
        good = ratio <= FLIGHT_RATIO_TARGET
        ok &= good
        print(f"  {name:12s} {sample:20s} flight {ft:6.1f} s: CPU {cpu:.3f} s = "
              f"{1e3 * per[name]:.2f} ms per simulated s, {ratio:.2f}× the reference "
              f"(wall {1e3 * per_wall[name]:.2f} ms/s, "
              f"{per_wall[name] / per_wall['reference']:.2f}×; {n} flights); miss {miss:.2f} m  "
              f"{_verdict(good)}", flush=True)

    if args.campaign:
        print(f"\npaper-style campaign per preset ({args.campaign} runs each, "
              f"{args.workers} workers)")
        _write(run_preset_campaigns(args.campaign, args.workers), args.out)
    print(f"\n{'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
