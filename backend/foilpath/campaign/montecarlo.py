"""Flying a campaign: per-run records and the blocking driver.

* :func:`fly_run` — run k alone: draws (:func:`~foilpath.campaign.dispersions.make_run_scenario`),
  ``scenario.build``, the closed-loop ``simulate``, a :class:`RunRecord`.  Any exception
  becomes a record with its error text and seed: a failed run is never dropped.
* :func:`run_campaign` — every run on an executor, records sorted by run index.

The same in a background thread, for the REST service, is
:func:`foilpath.campaign.jobs.start_campaign` (above this module and the summary).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..scenario import kinematics_of
from .dispersions import make_run_scenario, simulation_seed
from .executors import Executor, LocalExecutor, error_text, execute
from .spec import Campaign
from .stats import percentile

Progress = Callable[[int, int], None]
"""``progress(done, total)``: called in the driver thread after every finished run."""

METHODS = ("bezier", "baseline")


@dataclass(frozen=True)
class RunRecord:
    """One run of a campaign (units in the names; angles in degrees at this edge).

    ``seed`` is the run scenario's ``simulation.seed``; with the campaign's master seed and
    ``index`` it re-flies the run.  ``planner_times_s`` and ``wall_time_s`` are measured
    wall times, the only fields that differ between two flights of one run.  A failed
    run has ``error`` set and NaN / empty outcome fields.  A run that reached the
    simulation's time limit without ground contact has ``timed_out`` set and NaN impact,
    miss and landing heading (it is counted apart and left out of the CEP);
    ``planner_timed_out`` says a flown planner call stopped on its wall-clock cap.
    ``miss_m`` is the horizontal distance of the impact from the target.

    What explains a miss (docs/campaigns.md, "Miss breakdown"): ``final_plan_kind`` is the
    kind of the last plan actually flown (``PlanRecord.active_from_s`` finite; a plan made
    in the last ``replan_lead_s`` before ground contact never flew), e.g. ``bezier2``,
    ``circle``, ``dubins``, ``drift``, ``spiral``; empty when no plan flew.
    ``last_replan_reason`` and ``last_replan_height_m`` are the reason of the last flown
    plan after the initial one and the height above the target's ground, m, of the state
    it was planned from (the first sample of its path: the state predicted
    ``replan_lead_s`` ahead); empty / NaN when only the initial plan flew.
    ``last_event_replan_reason`` / ``last_event_replan_height_m``: the same for the last
    flown replan that an event triggered (tracking error, circle retry, Dubins exit:
    neither a periodic refresh nor a Dubins refresh, which only re-solve the plan being flown).
    ``planner_v_ss_mps`` is the run's planner airspeed V_ss, m/s (after the vehicle
    scatter).
    """

    index: int
    seed: int
    guidance: str
    handoff_north_m: float = math.nan
    handoff_east_m: float = math.nan
    handoff_altitude_m: float = math.nan
    handoff_heading_deg: float = math.nan
    wind_speed_mps: float = math.nan
    wind_from_deg: float = math.nan
    impact_north_m: float = math.nan
    impact_east_m: float = math.nan
    miss_m: float = math.nan
    landing_heading_rel_wind_deg: float = math.nan
    landed_into_wind: bool = False
    n_plans: int = 0
    plan_kinds: tuple = ()
    fallback_plans: int = 0
    terrain_strike: bool = False
    flight_time_s: float = math.nan
    timed_out: bool = False
    planner_timed_out: bool = False
    planner_times_s: tuple = ()
    wall_time_s: float = 0.0
    error: str | None = None
    final_plan_kind: str = ""
    last_replan_reason: str = ""
    last_replan_height_m: float = math.nan
    planner_v_ss_mps: float = math.nan
    last_event_replan_reason: str = ""
    last_event_replan_height_m: float = math.nan
    phase_times_s: tuple = ()

    @property
    def ok(self) -> bool:
        """The run flew to the ground without an error."""
        return self.error is None

    @property
    def landed(self) -> bool:
        """The run flew without error and reached the ground (an impact and a miss)."""
        return self.ok and not self.timed_out and math.isfinite(self.miss_m)

    @property
    def any_fallback(self) -> bool:
        """At least one plan of the run was a fallback (circle or Dubins)."""
        return self.fallback_plans > 0

    def planner_time_stats(self) -> dict:
        """Mean, median, p95, max of this run's planner calls, s (NaN without calls)."""
        t = np.asarray(self.planner_times_s, dtype=float)
        if t.size == 0:
            return {"calls": 0, "mean_s": math.nan, "median_s": math.nan, "p95_s": math.nan,
                    "max_s": math.nan}
        return {"calls": int(t.size), "mean_s": float(t.mean()),
                "median_s": percentile(t, 50.0), "p95_s": percentile(t, 95.0),
                "max_s": float(t.max())}

    def to_json(self, timings: bool = True) -> dict:
        """JSON form; ``timings=False`` leaves out the wall-clock fields (the part that is
        reproducible bit for bit)."""
        doc = {
            "index": self.index, "seed": self.seed, "guidance": self.guidance,
            "handoff": {"north_m": _j(self.handoff_north_m), "east_m": _j(self.handoff_east_m),
                        "altitude_m": _j(self.handoff_altitude_m),
                        "heading_deg": _j(self.handoff_heading_deg)},
            "wind": {"speed_mps": _j(self.wind_speed_mps), "from_deg": _j(self.wind_from_deg)},
            "impact": {"north_m": _j(self.impact_north_m), "east_m": _j(self.impact_east_m)},
            "miss_m": _j(self.miss_m),
            "landing_heading_rel_wind_deg": _j(self.landing_heading_rel_wind_deg),
            "landed_into_wind": (self.landed_into_wind
                                 if math.isfinite(self.landing_heading_rel_wind_deg) else None),
            "n_plans": self.n_plans, "plan_kinds": list(self.plan_kinds),
            "fallback_plans": self.fallback_plans, "fallback": self.any_fallback,
            "terrain_strike": self.terrain_strike, "flight_time_s": _j(self.flight_time_s),
            "timed_out": self.timed_out, "planner_timed_out": self.planner_timed_out,
            "error": self.error,
            "final_plan_kind": self.final_plan_kind or None,
            "last_replan": {"reason": self.last_replan_reason or None,
                            "height_m": _j(self.last_replan_height_m)},
            "last_event_replan": {"reason": self.last_event_replan_reason or None,
                                  "height_m": _j(self.last_event_replan_height_m)},
            "planner_v_ss_mps": _j(self.planner_v_ss_mps),
        }
        if self.phase_times_s:
            # a run from a release point (``handoff`` is then the hand-off flown)
            doc["phase_times_s"] = {k: _j(v) for k, v in self.phase_times_s}
        if timings:
            doc["planner_time"] = {k: _j(v) for k, v in self.planner_time_stats().items()}
            doc["planner_times_s"] = [float(t) for t in self.planner_times_s]
            doc["wall_time_s"] = _j(self.wall_time_s)
        return doc

    @classmethod
    def from_result(cls, index: int, scenario, result, wall_time_s: float) -> RunRecord:
        """Record of a finished flight (``scenario``: the run's Scenario; ``result``: its
        :class:`~foilpath.sim.results.SimulationResult`)."""
        flown = [p for p in result.plans if math.isfinite(p.active_from_s)]
        replans = [p for p in flown if p.reason != "initial"]
        events = [p for p in replans if p.reason not in ("periodic", "dubins refresh")]

        def start(recs) -> tuple[str, float]:
            """Reason and start height (first path sample: the planning state) of the
            last of ``recs``."""
            if not recs:
                return "", math.nan
            alt = np.asarray(recs[-1].plan.path.altitude_m, dtype=float)
            return str(recs[-1].reason), float(alt[0]) if alt.size else math.nan

        (last_reason, last_h), (event_reason, event_h) = start(replans), start(events)
        return cls(
            **{**_draw_fields(index, scenario), **_phase_fields(result)},
            final_plan_kind=_kind(flown[-1].plan) if flown else "",
            last_replan_reason=last_reason, last_replan_height_m=last_h,
            last_event_replan_reason=event_reason, last_event_replan_height_m=event_h,
            impact_north_m=float(result.impact_north_m),
            impact_east_m=float(result.impact_east_m),
            miss_m=float(result.miss_distance_m),
            landing_heading_rel_wind_deg=float(result.landing_heading_rel_wind_deg),
            landed_into_wind=bool(result.landed_into_wind),
            n_plans=len(result.plans),
            plan_kinds=tuple(_kind(p.plan) for p in result.plans),
            fallback_plans=int(result.fallback_plans),
            terrain_strike=bool(result.terrain_strike),
            flight_time_s=float(result.flight_time_s),
            timed_out=bool(result.timed_out),
            planner_timed_out=bool(getattr(result, "planner_timed_out", False)),
            planner_times_s=tuple(float(t) for t in result.planner_solve_times_s),
            wall_time_s=float(wall_time_s))

    @classmethod
    def failed(cls, campaign: Campaign, index: int, guidance: str, error: str,
               scenario=None) -> RunRecord:
        """Record of a run that raised (``scenario``: its Scenario if the draws worked)."""
        if scenario is not None:
            return cls(**_draw_fields(index, scenario), error=error)
        return cls(index=index, seed=simulation_seed(campaign.seed, index), guidance=guidance,
                   error=error)


def _phase_fields(result) -> dict:
    """A flight from a release point: the time in each phase, s, and the state at the
    hand-off to terminal guidance (as the run's ``handoff_*``); nothing for a flight from
    a hand-off (its record stays as it was)."""
    if getattr(result, "deployment", None) is None:
        return {}
    from ..sim.results import phase_durations

    dur = phase_durations(result.phases, float(result.flight_time_s))
    out = {"phase_times_s": tuple((k, float(v)) for k, v in dur.items())}
    term = [p for p in result.phases if p.phase == "terminal"]
    if term:
        p = term[0]
        out.update(handoff_north_m=p.north_m, handoff_east_m=p.east_m,
                   handoff_altitude_m=p.start_altitude_m, handoff_heading_deg=math.nan)
    return out


def _draw_fields(index: int, sc) -> dict:
    from ..scenario import kinematics_of

    h, w = sc.start, sc.wind
    return {"index": index, "seed": sc.simulation.seed, "guidance": sc.guidance.method,
            "handoff_north_m": h.north_m, "handoff_east_m": h.east_m,
            "handoff_altitude_m": h.altitude_m, "handoff_heading_deg": h.heading_deg,
            "wind_speed_mps": w.speed_mps, "wind_from_deg": w.from_deg,
            "planner_v_ss_mps": float(kinematics_of(sc).v_ss_mps)}


def _kind(plan) -> str:
    """Plan kind with the number of curves of a Bézier plan: ``bezier1``, ``circle``, …"""
    return f"bezier{plan.n_curves}" if plan.kind == "bezier" else str(plan.kind)


def _j(x):
    """JSON number: floats as they are (bit-exact through repr), NaN/inf as null."""
    if isinstance(x, (bool, int)):
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def fly_run(campaign: Campaign, k: int, guidance: str | None = None,
            simulate: Callable | None = None) -> RunRecord:
    """Fly run ``k`` of ``campaign`` alone.

    Parameters
    ----------
    campaign : Campaign
    k : int
        Run index.
    guidance : {"bezier", "baseline"}, optional
        Overrides the campaign's method (same draws).
    simulate : callable, optional
        ``simulate(ScenarioSetup) -> SimulationResult``; default
        :func:`foilpath.sim.closed_loop.simulate`.

    Returns
    -------
    RunRecord
        With ``error`` set (and the seed) if anything raised.
    """
    from ..scenario import build

    method = guidance or campaign.method
    t0 = time.perf_counter()
    sc = None
    try:
        if simulate is None:
            from ..sim.closed_loop import simulate
        sc = make_run_scenario(campaign, k, method)
        result = simulate(build(sc))
        return RunRecord.from_result(k, sc, result, time.perf_counter() - t0)
    except Exception as exc:
        return RunRecord.failed(campaign, k, method, error_text(exc), sc)


def _run_task(payload: tuple) -> RunRecord:
    """Executor task (module level, so picklable): ``(campaign, k, guidance, simulate)``."""
    campaign, k, guidance, simulate = payload
    return fly_run(campaign, k, guidance, simulate)


@dataclass(frozen=True)
class CampaignResult:
    """The records of one flown campaign (one guidance method).

    Attributes
    ----------
    campaign : Campaign
    guidance : str
    records : tuple of RunRecord
        Sorted by run index; failed runs included, runs not flown (cancel) absent.
    runs_requested : int
    cancelled : bool
    wall_time_s : float
        Wall time of the whole campaign, s.
    executor : str
        Description of where it ran.
    workers : int
    """

    campaign: Campaign
    guidance: str
    records: tuple
    runs_requested: int
    cancelled: bool = False
    wall_time_s: float = 0.0
    executor: str = ""
    workers: int = 1

    @property
    def runs_per_s(self) -> float:
        return len(self.records) / self.wall_time_s if self.wall_time_s > 0 else math.nan


def run_campaign(campaign: Campaign, executor: Executor | None = None, *,
                 guidance: str | None = None, indices: Sequence[int] | None = None,
                 simulate: Callable | None = None, progress: Progress | None = None,
                 cancel: threading.Event | None = None) -> CampaignResult:
    """Fly the runs of ``campaign`` and collect their records.

    Parameters
    ----------
    campaign : Campaign
    executor : Executor, optional
        Default: a :class:`~foilpath.campaign.executors.LocalExecutor` on every core.
    guidance : {"bezier", "baseline"}, optional
        Overrides the campaign's method (same draws).
    indices : sequence of int, optional
        Runs to fly; default ``range(campaign.runs)``.
    simulate : callable, optional
        Picklable ``simulate(ScenarioSetup) -> SimulationResult`` (tests); default the
        closed-loop simulator.
    progress : callable, optional
        ``progress(done, total)`` after every finished run.
    cancel : threading.Event, optional
        Set it to stop: no more runs are started, pending ones are cancelled, and the
        result holds the runs that finished (``cancelled=True``).

    Returns
    -------
    CampaignResult
    """
    ex = executor if executor is not None else LocalExecutor()
    method = guidance or campaign.method
    idx = list(range(campaign.runs)) if indices is None else [int(i) for i in indices]
    records: dict[int, RunRecord] = {}

    def on_result(i: int, rec, err: str | None) -> None:
        k = idx[i]
        records[k] = rec if err is None else RunRecord.failed(campaign, k, method, err)
        if progress is not None:
            progress(len(records), len(idx))

    t0 = time.perf_counter()
    if idx:  # synthesise and identify the base's vehicle here, once (disk-cached for the
        kinematics_of(campaign.base)  # workers; docs/vehicle.md §6.4)
    payloads = [(campaign, k, method, simulate) for k in idx]
    cancelled = execute(ex, _run_task, payloads, on_result, cancel)
    return CampaignResult(campaign, method, tuple(records[k] for k in sorted(records)),
                          len(idx), cancelled, time.perf_counter() - t0, ex.describe(),
                          ex.workers)
