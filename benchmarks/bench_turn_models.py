"""Turn models against the default (issue 11 §3): closed-loop tracking and paper-flat CEPs.

Options measured against the default (``REFERENCE_FIT``, Eq. 16 with the Euler step, the
planner on V_ss and k_yr):

* ``zoh``     — the MPC samples Eq. 16 exactly (ZOH), as τ_T and B were identified;
* ``third``   — the MPC on the identified third-order turn model (``TurnDynamics``);
* ``polar``   — the planner's kernel on the steady-turn polar V_h(ψ̇), V_z(ψ̇)
  (``PlannerConfig.turn_dependent_speed``);
* ``polar+third`` — both.

``--tracking``: a few embedded scenarios flown once per option; yaw error (plant yaw minus
the yaw the MPC tracked, ``desired_yaw_rad``) RMS and max, the Eq. 13 tracking error d_err
(distance from the plan's position at the same time) RMS and max, and the miss.

``--tracking-runs N``: the first N runs of paper-flat (seed 2014: gusts, estimator
noise) flown per option; the mean over the runs of each flight's RMS yaw error and RMS
and max d_err, and the mean miss.

``--kernel``: the planner's cost per evaluation with and without the polar: the 300
paper-like states of ``make bench-plan`` planned by each (solve time / evaluations, per
state, median), and the compiled kernel alone (``evaluate_packed`` on each state's
plan, 2000 calls, median µs per call); plus the share of states whose two routes
(compiled callbacks and NLopt's Python wrapper) give the same plan bit for bit.

``--campaign``: paper-flat, ``--runs`` runs per master seed (default 200; seeds 2014, 77,
78, 79), CEP50 / CEP90 per seed and their mean, one campaign at a time on
``LocalExecutor(--workers)``.

Usage::

    .venv/bin/python benchmarks/bench_turn_models.py --tracking
    .venv/bin/python benchmarks/bench_turn_models.py --campaign --options default polar
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from corpus import paper_like  # noqa: E402
from foilpath.campaign.dispersions import make_run_scenario
from foilpath.campaign.executors import LocalExecutor
from foilpath.campaign.montecarlo import run_campaign
from foilpath.campaign.spec import load_campaign
from foilpath.campaign.summary import cep
from foilpath.guidance import cost as K
from foilpath.guidance import planner as P
from foilpath.guidance.plan import PlannerConfig
from foilpath.io.files import write_json_atomic
from foilpath.scenario import build, load_scenario, reference_kinematics
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle.reference import (
    REFERENCE_FIT,
    REFERENCE_FIT_THIRD_ORDER,
    REFERENCE_FIT_ZOH,
)

OPTIONS = {
    "default": (REFERENCE_FIT, False),
    "zoh": (REFERENCE_FIT_ZOH, False),
    "third": (REFERENCE_FIT_THIRD_ORDER, False),
    "polar": (REFERENCE_FIT, True),
    "polar+third": (REFERENCE_FIT_THIRD_ORDER, True),
}
SCENARIOS = ("paper-nominal", "paper-nominal-1000ft-upwind", "crosswind", "heading-away")
SEEDS = (2014, 77, 78, 79)


@dataclasses.dataclass(frozen=True)
class OptionSimulate:
    """Picklable ``simulate(ScenarioSetup)`` flying the setup with one option's MPC fit
    and planner switch (the plant and everything else unchanged)."""

    option: str
    preturn_s: float | None = None

    def flight(self, setup):
        fit, polar = OPTIONS[self.option]
        fs = setup.flight
        fs = dataclasses.replace(
            fs, fit=fit, planner=dataclasses.replace(fs.planner, turn_dependent_speed=polar))
        if self.preturn_s is None:
            return fs
        g = fs.guidance
        if hasattr(g, "mpc_preturn_s"):
            g = dataclasses.replace(g, mpc_preturn_s=self.preturn_s)
        else:  # the MPC settings grouped in g.mpc
            g = dataclasses.replace(g, mpc=dataclasses.replace(g.mpc, preturn_s=self.preturn_s))
        return dataclasses.replace(fs, guidance=g)

    def __call__(self, setup):
        return simulate(self.flight(setup))


def tracking(options) -> None:
    print("closed-loop tracking (one flight per scenario, its own seed; no dispersion)")
    print(f"{'scenario':30s} {'option':12s} {'yaw rms':>8s} {'yaw max':>8s} "
          f"{'d_err rms':>9s} {'d_err max':>9s} {'miss':>7s}  (deg, deg, m, m, m)")
    for name in SCENARIOS:
        setup = build(load_scenario(name))
        for opt in options:
            f = _tracking_figures(OptionSimulate(opt)(setup))
            print(f"{name:30s} {opt:12s} {f[0]:8.2f} {f[1]:8.2f} {f[2]:9.2f} {f[3]:9.2f} "
                  f"{f[4]:7.2f}")


def _decision_vector(cps: np.ndarray) -> np.ndarray:
    """The planner's decision vector of control points ``(nc, 4, 2)`` (layout of
    ``cost.control_points``: control distances, then each inner junction's point and
    tangent angle)."""
    nc = cps.shape[0]
    x = np.empty(5 * (nc - 1) + 2)
    for i in range(nc):
        x[2 * i] = np.hypot(*(cps[i, 1] - cps[i, 0]))
        x[2 * i + 1] = np.hypot(*(cps[i, 3] - cps[i, 2]))
        if i < nc - 1:
            t = cps[i, 3] - cps[i, 2]
            x[2 * nc + 3 * i:2 * nc + 3 * i + 3] = (*cps[i, 3], math.atan2(t[1], t[0]))
    return x


def _tracking_figures(res):
    h = res.histories
    err = np.angle(np.exp(1j * (np.asarray(h["yaw_rad"]) - np.asarray(h["desired_yaw_rad"]))))
    d = np.asarray(h["d_err_m"], dtype=float)
    d = d[np.isfinite(d)]
    return (math.degrees(np.sqrt(np.mean(err ** 2))), math.degrees(np.max(np.abs(err))),
            float(np.sqrt(np.mean(d ** 2))), float(np.max(d)), float(res.miss_distance_m))


def tracking_runs(options, n: int) -> None:
    c = load_campaign("paper-flat")
    setups = [build(make_run_scenario(c, k, c.method)) for k in range(n)]
    print(f"paper-flat runs 0-{n - 1} (seed {c.seed}), mean over runs of the per-flight "
          "figures")
    print(f"{'option':12s} {'yaw rms':>8s} {'yaw max':>8s} {'d_err rms':>9s} {'d_err max':>9s} "
          f"{'miss':>7s}  (deg, deg, m, m, m)")
    for opt in options:
        f = np.array([_tracking_figures(OptionSimulate(opt)(s)) for s in setups])
        m = f.mean(axis=0)
        print(f"{opt:12s} {m[0]:8.2f} {m[1]:8.2f} {m[2]:9.2f} {m[3]:9.2f} {m[4]:7.2f}")


def kernel() -> None:
    params = reference_kinematics()
    cases = paper_like(300, params)
    P.warmup()
    print("planner cost per evaluation, 300 paper-like states (one process)")
    for polar in (False, True):
        cfg = PlannerConfig(turn_dependent_speed=polar)
        per_eval, solve, kern, same, bez = [], [], [], 0, 0
        for _label, st, w in cases:
            reps = []
            for _ in range(3):
                t0 = time.perf_counter()
                p = P.plan(st, (0.0, 0.0), w, params, cfg)
                reps.append(time.perf_counter() - t0)
            dt = float(np.median(reps))
            solve.append(dt)
            if p.evaluations:
                per_eval.append(dt / p.evaluations)
            q = P.plan(st, (0.0, 0.0), w, params, cfg, use_native=False)
            same += bool(p.kind == q.kind and np.array_equal(p.path.t_s, q.path.t_s)
                         and np.array_equal(p.path.altitude_m, q.path.altitude_m)
                         and np.array_equal(p.path.north_m, q.path.north_m))
            if p.kind == "bezier":
                bez += 1
                prob = P.make_problem(st, (0.0, 0.0), w, params, cfg, None)
                ev = P._Evaluator(prob, p.n_curves)
                x = _decision_vector(np.asarray(p.control_points))
                args = (x, ev.nc, ev.n_per, P.N_FINAL_APPROACH, ev.geo, ev.scal, ev.heights,
                        ev.path, ev.out, ev.work)
                n = 2000
                t0 = time.perf_counter()
                for _ in range(n):
                    K.evaluate_packed(*args)
                kern.append((time.perf_counter() - t0) / n)
        print(f"  turn_dependent_speed={polar!s:5s}: solve median {1e3 * np.median(solve):.2f} "
              f"ms, per evaluation median {1e6 * np.median(per_eval):.2f} µs, kernel alone "
              f"median {1e6 * np.median(kern) if kern else math.nan:.2f} µs "
              f"({len(kern)} plans), Bézier {bez}/300, native = wrapper {same}/300")


def campaigns(options, runs: int, workers: int, seeds, preturn_s=None, save=None) -> None:
    base = load_campaign("paper-flat")
    table = {}
    ex = LocalExecutor(workers)
    for opt in options:
        for seed in seeds:
            c = base.with_overrides(runs=runs, seed=seed)
            t0 = time.perf_counter()
            res = run_campaign(c, ex, simulate=OptionSimulate(opt, preturn_s))
            miss = [r.miss_m for r in res.records if math.isfinite(r.miss_m)]
            into = np.mean([r.landed_into_wind for r in res.records])
            table[opt, seed] = (cep(miss, 0.5), cep(miss, 0.9))
            if save:
                write_json_atomic(Path(save) / f"paper-flat-{opt}-{seed}.json",
                                  [r.to_json(timings=False) for r in res.records])
            print(f"{opt:12s} seed {seed:5d}: CEP50 {table[opt, seed][0]:6.2f} m, "
                  f"CEP90 {table[opt, seed][1]:6.2f} m, into wind {100 * into:5.1f} %, "
                  f"{len(miss)}/{len(res.records)} landed, {time.perf_counter() - t0:5.1f} s",
                  flush=True)
    print(f"\n{'option':12s} " + " ".join(f"{s:>13d}" for s in seeds) + "   mean CEP50/CEP90")
    for opt in options:
        vals = [table[opt, s] for s in seeds]
        m50 = np.mean([v[0] for v in vals])
        m90 = np.mean([v[1] for v in vals])
        print(f"{opt:12s} " + " ".join(f"{v[0]:6.2f}/{v[1]:6.2f}" for v in vals)
              + f"   {m50:6.2f}/{m90:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracking", action="store_true")
    ap.add_argument("--campaign", action="store_true")
    ap.add_argument("--kernel", action="store_true")
    ap.add_argument("--tracking-runs", type=int, default=0)
    ap.add_argument("--save", help="folder for the per-run records (JSON) of --campaign")
    ap.add_argument("--preturn", type=float, default=None,
                    help="MPC preturn t_pre, s, for every option (default: the scenario's)")
    ap.add_argument("--options", nargs="+", default=list(OPTIONS), choices=list(OPTIONS))
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    a = ap.parse_args()
    if a.kernel:
        kernel()
    if a.tracking_runs:
        tracking_runs(a.options, a.tracking_runs)
    if a.tracking or not (a.campaign or a.kernel or a.tracking_runs):
        tracking(a.options)
    if a.campaign:
        if a.preturn is not None:
            print(f"MPC preturn {a.preturn:g} s")
        campaigns(a.options, a.runs, a.workers, a.seeds, a.preturn, a.save)


if __name__ == "__main__":
    main()
