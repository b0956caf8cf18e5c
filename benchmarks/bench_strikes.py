"""`make bench-strikes`: terrain strikes on the real-terrain campaigns, with and without
the Dubins fallback's terrain-aware best effort.

Flies, on the same draws, each terrain preset (``waimea-canyon``, ``mount-washington``,
``jacksboro``: docs/campaigns.md "Presets") and the campaign the viewer builds around its
sample drop (``waimea-canyon-drop``, 24 runs, hand-off altitude ±15 m, wind ±20° and
±1 m/s, seed 1: ``foilpath_viewer.drop.campaign_from_drop``'s defaults), twice: with the
``foilpath`` profile as it is (``planner.terrain_best_effort: true``) and with the best
effort off (the Dubins path aimed at the target, whatever it meets); both arms have
the homing approach's landing heading relaxed over high ground
(``homing.glide_landing_height``).  Per campaign and
arm: CEP50 / CEP90 (m), terrain strikes (ground contact more than
``TERRAIN_STRIKE_HEIGHT_M`` = 5 m above the target's ground), runs ending on the Dubins
path, wall time; then the runs whose landing changed, with their misses.

BLAS runs single-threaded, as in ``bench_campaign.py``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from foilpath.campaign.executors import LocalExecutor  # noqa: E402
from foilpath.campaign.montecarlo import run_campaign  # noqa: E402
from foilpath.campaign.spec import Campaign, load_campaign, parse_campaign  # noqa: E402
from foilpath.campaign.summary import summarize  # noqa: E402
from foilpath.guidance.fallback import TERRAIN_STRIKE_HEIGHT_M  # noqa: E402
from foilpath.scenario import SCENARIO_DIR, ScenarioError, read_json_file  # noqa: E402

PRESETS = ("waimea-canyon", "mount-washington", "jacksboro")
VIEWER = "viewer-drop"


def viewer_campaign(runs: int = 24, seed: int = 1) -> Campaign:
    """The viewer's campaign around ``waimea-canyon-drop`` (its default dispersions)."""
    sc = read_json_file(SCENARIO_DIR / "waimea-canyon-drop.json", ScenarioError, "scenario")
    h, w = sc["handoff"], sc["wind"]
    doc = {"schema_version": 1, "name": VIEWER, "base": sc, "runs": runs, "seed": seed,
           "dispersions": {
               "handoff": {"altitude_m": {"min": h["altitude_m"] - 15.0,
                                          "max": h["altitude_m"] + 15.0}},
               "wind": {"from_deg": {"min": w["from_deg"] - 20.0, "max": w["from_deg"] + 20.0},
                        "speed_mps": {"min": max(0.0, w["speed_mps"] - 1.0),
                                      "max": w["speed_mps"] + 1.0}}}}
    return parse_campaign(doc, VIEWER)


def with_best_effort(campaign: Campaign, on: bool) -> Campaign:
    doc = campaign.to_json()
    doc["base"]["planner"]["terrain_best_effort"] = on
    return parse_campaign(doc, campaign.name)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaigns", nargs="+", default=[VIEWER, *PRESETS],
                    choices=[VIEWER, *PRESETS])
    ap.add_argument("--runs", type=int, default=None, help="runs per campaign (default: "
                    "each campaign's own)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None,
                    help="write every run record of both arms here")
    args = ap.parse_args(argv)
    print(f"terrain strikes (contact > {TERRAIN_STRIKE_HEIGHT_M:.0f} m above the target's "
          f"ground); {args.workers} workers, load average {os.getloadavg()[0]:.2f}")
    totals = {True: 0, False: 0}
    runs_all = 0
    dump = {}
    with LocalExecutor(args.workers) as ex:
        for name in args.campaigns:
            base = viewer_campaign() if name == VIEWER else load_campaign(name)
            if args.runs:
                base = base.with_overrides(runs=args.runs)
            recs = {}
            for on in (False, True):
                camp = with_best_effort(base, on)
                t0 = time.perf_counter()
                res = run_campaign(camp, ex)
                s = summarize(res)
                recs[on] = res.records
                dump[f"{name} {'on' if on else 'off'}"] = [r.to_json() for r in res.records]
                strikes = [r.index for r in res.records if r.terrain_strike]
                totals[on] += len(strikes)
                dubins = sum(r.final_plan_kind == "dubins" for r in res.records)
                print(f"{name:17s} best effort {'on ' if on else 'off'}: runs {s.runs:3d}  CEP50 "
                      f"{s.cep50_m:5.1f} m  CEP90 {s.cep90_m:5.1f} m  strikes {len(strikes):2d} "
                      f"{strikes}  ending on Dubins {dubins:3d}  wall "
                      f"{time.perf_counter() - t0:5.1f} s", flush=True)
            runs_all += len(recs[True])
            for a, b in zip(recs[False], recs[True]):
                if (a.impact_north_m, a.impact_east_m) != (b.impact_north_m, b.impact_east_m):
                    print(f"    run {a.index:3d}: miss {a.miss_m:6.1f} -> {b.miss_m:6.1f} m, "
                          f"strike {a.terrain_strike} -> {b.terrain_strike}, ends "
                          f"{a.final_plan_kind} -> {b.final_plan_kind}")
    print(f"all {runs_all} runs: strikes without the best effort {totals[False]}, with it "
          f"{totals[True]}")
    if args.json is not None:
        args.json.write_text(json.dumps(dump))
    return 0


if __name__ == "__main__":
    sys.exit(main())
