"""`make bench-plan`: planner solve time over a fixed, seeded corpus (issue: guidance core).

Targets on one core: median ≤ 5 ms, p95 ≤ 50 ms, max ≤ 300 ms; a valid Bézier plan for
≥ 97 % of the paper-like states (all have positive altitude margin).  The paper's C++
planner: median 1.05 s, mean 1.32 s (Fowler & Rogers 2014, Sec. IV.B).  With
``--margin-study``: the yaw-rate margin against valid plans and closed-loop miss instead.
"""

from __future__ import annotations

import collections
import os
import sys
import time
from pathlib import Path

import numpy as np

from foilpath.progress import progress_iter

sys.path.insert(0, str(Path(__file__).parent))
from corpus import hard_cases, paper_like  # noqa: E402
from foilpath.guidance.planner import plan, warmup  # noqa: E402
from foilpath.scenario import reference_kinematics  # noqa: E402

REPEATS = 3
"""Each state is planned this many times (same plan every time: the planner is
deterministic); its solve time is the median of the repeats, which damps the noise of a
shared machine."""


def main() -> None:
    params = reference_kinematics()
    cases = paper_like(300, params) + hard_cases(params)
    warmup()
    times, evals, kinds, ncs = [], [], collections.Counter(), collections.Counter()
    per_label = collections.defaultdict(list)
    kinds_in_order = []
    for label, st, w in progress_iter(cases, sys.stderr, "planning", unit="plan"):
        reps = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            p = plan(st, (0.0, 0.0), w, params)
            reps.append(time.perf_counter() - t0)
        dt = float(np.median(reps))
        kinds_in_order.append((p.kind, p.n_curves, p.evaluations))
        times.append(dt)
        evals.append(p.evaluations)
        kinds[p.kind] += 1
        if p.kind == "bezier":
            ncs[p.n_curves] += 1
        per_label[label].append((p.kind, p.n_curves, dt))
    t = np.array(times) * 1e3
    print(f"\nplanner benchmark: {len(cases)} hand-off states (300 paper-like + "
          f"{len(cases) - 300} hard), one process, one core; per state the median of "
          f"{REPEATS} runs")
    print(f"  solve time  median {np.median(t):.2f} ms   p95 {np.percentile(t, 95):.2f} ms   "
          f"max {t.max():.2f} ms   mean {t.mean():.2f} ms   (targets 5 / 50 / 300 ms)")
    print(f"  evaluations median {np.median(evals):.0f}   p95 {np.percentile(evals, 95):.0f}   "
          f"max {max(evals)}")
    print("  kinds: " + ", ".join(f"{k} {100 * v / len(cases):.1f}%" for k, v in kinds.items()))
    nb = sum(ncs.values())
    print("  Bézier N_C: " + ", ".join(f"{k}: {100 * v / nb:.1f}%" for k, v in sorted(ncs.items())))
    for label, rows in per_label.items():
        lt = np.array([r[2] for r in rows]) * 1e3
        kc = collections.Counter(r[0] for r in rows)
        print(f"  {label:13s} n={len(rows):3d} median {np.median(lt):6.2f} ms  "
              f"max {lt.max():7.2f} ms  " + ", ".join(f"{k} {v}" for k, v in kc.items()))
    # the same corpus once more through NLopt's Python wrapper (same plans, slower)
    same = 0
    t_wrap = []
    for (label, st, w), kind_nc in zip(cases, kinds_in_order, strict=True):
        t0 = time.perf_counter()
        p = plan(st, (0.0, 0.0), w, params, use_native=False)
        t_wrap.append(time.perf_counter() - t0)
        if (p.kind, p.n_curves, p.evaluations) == kind_nc:
            same += 1
        else:
            print(f"  differs: {label} state {st} ({1e3 * t_wrap[-1]:.1f} ms, "
                  f"timed_out={p.timed_out}): wrapper {p.kind}/{p.evaluations} evaluations, "
                  f"compiled {kind_nc[0]}/{kind_nc[2]}", file=sys.stderr)
    tw = np.array(t_wrap) * 1e3
    print(f"  through NLopt's Python wrapper instead (1 run): median {np.median(tw):.2f} ms, "
          f"p95 {np.percentile(tw, 95):.2f} ms; same plan for {same}/{len(cases)} states; "
          f"compiled-callback route {np.median(tw) / np.median(t):.2f}x faster at the median")
    mc = per_label["paper-mc"]
    ok = sum(1 for r in mc if r[0] == "bezier") / len(mc)
    print(f"  valid Bézier plans on the paper-like states (positive margin): {100 * ok:.1f}% "
          "(target ≥ 97%)")


def margin_study(margins=(1.0, 1.05, 1.10)) -> None:
    """``--margin-study``: the yaw-rate margin κ (``PlannerConfig.yaw_rate_margin``; the
    optimiser plans at ψ̇_max / κ, accepted plans are checked on the dense resample
    against ψ̇_max) against valid Bézier plans (the 300 paper-like states) and the
    closed-loop miss (the 30 gusty ``bench-sim`` flights from 500 ft)."""
    import dataclasses

    from bench_sim import N_RUNS, scenario_doc
    from foilpath.guidance.plan import PlannerConfig
    from foilpath.scenario import build, parse_scenario
    from foilpath.sim.closed_loop import simulate

    params = reference_kinematics()
    cases = paper_like(300, params)
    flights = [build(parse_scenario(scenario_doc(st, w, k + 1))).flight
               for k, (_, st, w) in enumerate(paper_like(N_RUNS, params, seed=4242))]
    warmup()
    print("yaw-rate margin study: valid Bézier on 300 paper-like states; closed-loop miss "
          f"on {N_RUNS} gusty flights (paper gusts, moving-average estimator)")
    for m in margins:
        cfg = PlannerConfig(yaw_rate_margin=m)
        ok = sum(plan(st, (0.0, 0.0), w, params, cfg).kind == "bezier" for _, st, w in cases)
        miss, into = [], 0
        for fs in flights:
            r = simulate(dataclasses.replace(fs, planner=dataclasses.replace(
                fs.planner, yaw_rate_margin=m)))
            miss.append(r.miss_distance_m)
            into += bool(r.landed_into_wind)
        print(f"  kappa {m:.2f}: valid Bézier {100 * ok / len(cases):.1f}%   miss median "
              f"{np.median(miss):.1f} m  p90 {np.percentile(miss, 90):.1f} m  mean "
              f"{np.mean(miss):.1f} m   into wind {into}/{len(flights)}", flush=True)


def _plan_corpus(cases, params, cfg, repeats: int = REPEATS):
    out = []
    for _, st, w in cases:
        reps = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            p = plan(st, (0.0, 0.0), w, params, cfg)
            reps.append(time.perf_counter() - t0)
        out.append((p, float(np.median(reps))))
    return out


def reach_study(n_wide: int = 300, n_flights: int = 40) -> None:
    """``--reach``: ``PlannerConfig.reach_rule`` "eq12" (the paper) against "fap" (the
    FAP-aware bound, issue 13 §3) on the paper-like states, the hard cases and the wide
    corpus (``corpus.wide``): solve time, kinds, and every state the bound refuses
    checked against the paper rule's answer; then closed loop (the ``bench-sim`` setup:
    paper gusts, moving-average estimator) on ``n_flights`` wide and paper-like flights."""
    import dataclasses

    from bench_sim import scenario_doc
    from corpus import wide
    from foilpath.guidance.plan import PlannerConfig
    from foilpath.scenario import build, parse_scenario
    from foilpath.sim.closed_loop import simulate

    params = reference_kinematics()
    warmup()
    corpora = {"paper-like": paper_like(300, params), "hard": hard_cases(params),
               "wide": wide(n_wide, params)}
    rules = ("eq12", "fap")
    print("reach-rule study: per state the median of "
          f"{REPEATS} runs; kinds; states the FAP-aware bound refuses (skips the tiers)")
    for name, cases in corpora.items():
        res = {r: _plan_corpus(cases, params, PlannerConfig(reach_rule=r)) for r in rules}
        for r in rules:
            t = np.array([dt for _, dt in res[r]]) * 1e3
            kinds = collections.Counter(p.kind for p, _ in res[r])
            ev = [p.evaluations for p, _ in res[r]]
            print(f"  {name:10s} n={len(cases):3d} {r:4s}: median {np.median(t):6.2f} ms  "
                  f"p95 {np.percentile(t, 95):6.2f} ms  max {t.max():6.2f} ms  mean "
                  f"{t.mean():6.2f} ms  evaluations mean {np.mean(ev):6.0f}   "
                  + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())), flush=True)
        refused = [i for i, (p, _) in enumerate(res["fap"]) if "no approach into the wind"
                   in p.reason]
        solved = [i for i in refused if res["eq12"][i][0].kind == "bezier"]
        changed = sum(1 for a, b in zip(res["eq12"], res["fap"], strict=True)
                      if a[0].kind != b[0].kind and "no approach" not in b[0].reason)
        print(f"  {name:10s} refused by the bound: {len(refused)}; of those the paper rule "
              f"solves (Bézier): {len(solved)}; other kind changes: {changed}", flush=True)
    flights = {"wide": wide(n_flights, params, seed=1313),
               "paper-like": paper_like(n_flights, params, seed=4242)}
    for name, cases in flights.items():
        setups = [build(parse_scenario(scenario_doc(st, w, k + 1))).flight
                  for k, (_, st, w) in enumerate(cases)]
        for r, be in (("eq12", "closest"), ("fap", "closest"), ("fap", "into_wind")):
            miss, into, ptimes, best = [], 0, [], 0
            for fs in setups:
                res = simulate(dataclasses.replace(fs, planner=dataclasses.replace(
                    fs.planner, reach_rule=r, best_effort=be)))
                miss.append(res.miss_distance_m)
                into += bool(res.landed_into_wind)
                ptimes += list(res.planner_solve_times_s)
                best += any("no approach into the wind" in rec.plan.reason for rec in res.plans)
            pt = np.array(ptimes) * 1e3
            print(f"  closed loop {name:10s} n={len(setups)} {r:4s} {be:9s}: miss median "
                  f"{np.median(miss):5.1f} m  p90 {np.percentile(miss, 90):5.1f} m  mean "
                  f"{np.mean(miss):5.1f} m  into wind {into}/{len(setups)}  planner calls "
                  f"{len(pt)} p95 {np.percentile(pt, 95):5.1f} ms max {pt.max():5.1f} ms  "
                  f"flights with a best-effort plan {best}", flush=True)


def reach_map_speed(grid: int = 15, headings: int = 8, scenario: str = "paper-nominal") -> None:
    """``--reach-map``: the reach map (``foilpath.reach.reach_map``, one local worker) on a
    ``grid`` x ``grid`` x ``headings`` map of ``scenario`` with ``reach_rule`` "eq12" and
    "fap": plans/s, planner time per cell, cells of each kind and time spent in each."""
    import dataclasses

    from foilpath.campaign.executors import LocalExecutor
    from foilpath.reach import reach_map
    from foilpath.scenario import build, load_scenario

    setup = build(load_scenario(scenario))
    print(f"reach map {grid} x {grid} x {headings} of {scenario}, one local worker")
    for rule in ("eq12", "fap"):
        s = dataclasses.replace(setup, planner=dataclasses.replace(setup.planner,
                                                                   reach_rule=rule))
        with LocalExecutor(workers=1) as ex:
            t0 = time.perf_counter()
            res = reach_map(s, grid=grid, headings=headings, executor=ex)
            wall = time.perf_counter() - t0
        cells = [c for c in res.cells if c.planned]
        st = np.array([c.solve_time_s for c in cells])
        kinds = collections.Counter(c.kind for c in cells)
        share = {k: 100 * sum(c.solve_time_s for c in cells if c.kind == k) / st.sum()
                 for k in kinds}
        print(f"  {rule:4s}: {len(cells)} plans in {wall:.1f} s wall = {len(cells) / wall:.1f} "
              f"plans/s; planner {len(cells) / st.sum():.1f} plans/s, per cell median "
              f"{1e3 * np.median(st):.2f} ms p95 {1e3 * np.percentile(st, 95):.2f} ms; "
              + ", ".join(f"{k} {v} ({share[k]:.0f}% of the time)"
                          for k, v in sorted(kinds.items())), flush=True)


def fap_study(n_wide: int = 300, seed: int = 2032) -> None:
    """``--fap``: the adaptive final approach (issue 32 §4) on a held-out wide corpus
    (``corpus.wide`` with a seed no tuning used) and the paper-like states, under the
    ``foilpath`` profile's planner (FAP 4 s into the wind, at most 30 m), with
    ``fap_adapt`` off (its default) and on.

    A state counts as reachable via the FAP when its Eq. 12 margin is positive and the
    FAP-aware bound (:func:`foilpath.guidance.fap_reach.fap_reach`, an independent
    search: the shortest air-frame Dubins path to the drifting FAP) does not refute a
    path with the paper's 60 ft final approach.  Printed per corpus: how many of those
    get a Bézier plan with the profile's FAP and ``fap_adapt`` off (before), on (after),
    and with the FAP pinned to 60 ft; the solve times of the profile with and without
    the adaptation; and the FAP lengths the adaptive plans used.  Also with the chains
    seeded from the Dubins path (``dubins_seeds``), alone and with ``fap_adapt``;
    ``FAP_ONLY`` (comma-separated labels) runs only those configurations."""
    import dataclasses

    from corpus import wide
    from foilpath.guidance.fallback import altitude_margin
    from foilpath.guidance.fap_reach import fap_reach
    from foilpath.guidance.plan import PlannerConfig
    from foilpath.guidance.planner import FAP_PAPER_M, REACH_SLACK_M, make_problem
    from foilpath.sim.settings import profile_defaults

    params = reference_kinematics()
    warmup()
    _, planner_over = profile_defaults("foilpath")
    prof = PlannerConfig(**planner_over)
    cfgs = {"before (fap_adapt off)": dataclasses.replace(prof, fap_adapt=False),
            "after (fap_adapt on)": dataclasses.replace(prof, fap_adapt=True),
            "60 ft pinned": dataclasses.replace(prof, fap_distance_m=FAP_PAPER_M,
                                                fap_time_s=0.0, fap_adapt=False),
            "Dubins seeds": dataclasses.replace(prof, fap_adapt=False, dubins_seeds=True),
            "fap_adapt + seeds": dataclasses.replace(prof, fap_adapt=True,
                                                     dubins_seeds=True)}
    if os.environ.get("FAP_ONLY"):  # e.g. FAP_ONLY="fap_adapt + seeds,Dubins seeds"
        keep = os.environ["FAP_ONLY"].split(",")
        cfgs = {k: v for k, v in cfgs.items() if k in keep or k == "60 ft pinned"}
    pinned = cfgs["60 ft pinned"]
    corpora = {f"wide seed {seed}": wide(n_wide, params, seed=seed),
               "paper-like": paper_like(300, params)}
    print(f"adaptive final approach: foilpath profile planner {planner_over}; per state the "
          f"median of {REPEATS} runs")
    for name, cases in corpora.items():
        reach = []
        for _, st, w in cases:
            prob = make_problem(st, (0.0, 0.0), w, params, pinned, None)
            ok = (not prob.high_wind and altitude_margin(st, prob.target, prob.wind, params)
                  >= 0.0 and fap_reach(st, prob.fap, prob.final_heading_rad,
                                       prob.fap_distance_m, prob.final_speed_mps, prob.wind,
                                       params, slack_m=pinned.z_r_m + REACH_SLACK_M).reachable)
            reach.append(ok)
        n_reach = sum(reach)
        for label, cfg in cfgs.items():
            res = _plan_corpus(cases, params, cfg)
            t = np.array([dt for _, dt in res]) * 1e3
            bez = sum(1 for (p, _), r in zip(res, reach, strict=True)
                      if r and p.kind == "bezier")
            bez_all = sum(1 for p, _ in res if p.kind == "bezier")
            lengths = collections.Counter(round(p.fap_length_m, 1) for p, _ in res
                                          if p.kind == "bezier" and p.extras.get("fap_adapted"))
            print(f"  {name:16s} {label:22s}: Bézier {bez}/{n_reach} reachable "
                  f"({100 * bez / max(n_reach, 1):.1f} %), {bez_all}/{len(cases)} in all; "
                  f"median {np.median(t):6.2f} ms  p95 {np.percentile(t, 95):6.2f} ms  max "
                  f"{t.max():6.2f} ms" + (f"; other FAPs used (m: plans) {dict(lengths)}"
                                          if lengths else ""), flush=True)


if __name__ == "__main__":
    if "--fap" in sys.argv[1:]:
        fap_study()
    elif "--margin-study" in sys.argv[1:]:
        margin_study()
    elif "--reach" in sys.argv[1:]:
        reach_study()
    elif "--reach-map" in sys.argv[1:]:
        reach_map_speed()
    else:
        main()
