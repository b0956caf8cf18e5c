"""Named objects of the guidance layer: the state handed to the planner, its settings,
and the plan it returns (JSON form: docs/contracts.md, "Plan")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from ..declare import setting
from ..units import FT


class PlanKind(StrEnum):
    """What a :class:`Plan` is (its ``kind``; equal to the plain strings)."""

    BEZIER = "bezier"
    """1-3 chained cubic Bézier curves to the FAP, then the final approach (Sec. II)."""
    CIRCLE = "circle"
    """Circling fallback, positive Eq. 12 margin (Sec. II.D)."""
    DUBINS = "dubins"
    """Wind-aware Dubins fallback, negative margin (Sec. II.D)."""
    SPIRAL = "spiral"
    """The baseline guidance (foilpath.guidance.baseline), not the Bézier method."""
    DRIFT = "drift"
    """The high-wind approach (foilpath.guidance.high_wind: wind above the airspeed)."""
    HOMING = "homing"
    """The homing approach of the loop in a strong wind (foilpath.guidance.homing)."""


PLAN_KINDS = tuple(k.value for k in PlanKind)
"""The values of :class:`PlanKind`."""


FAP_MIN_M = 3.0
"""Shortest final approach of ``PlannerConfig.fap_time_s``, m."""

FAP_PAPER_M = 60 * FT
"""The paper's final approach, 60 ft = 18.288 m (Fowler & Rogers Sec. II.B): the one
``PlannerConfig.fap_adapt`` ends its retries with."""

RATE_MARGIN = 1.05
"""κ: planned paths turn at most at ψ̇_max / κ (5 % of the yaw-rate authority left to the
tracking controller); the default of ``PlannerConfig.yaw_rate_margin`` and the fallbacks'
radius factor."""

HIGH_WIND_MODES = ("drift", "paper")
"""``PlannerConfig.high_wind_mode`` values."""

REACH_RULES = ("eq12", "fap")
"""``PlannerConfig.reach_rule`` values."""

BEST_EFFORT_RULES = ("closest", "into_wind")
"""``PlannerConfig.best_effort`` values."""


@dataclass(frozen=True)
class GuidanceState:
    """Where the parafoil is when the planner is called.

    Attributes
    ----------
    north_m, east_m : float
        Horizontal position in the local frame, m.
    altitude_m : float
        Height above the target's ground level, m (up).
    heading_rad : float
        Yaw ψ, clockwise from north, rad.  The first control point lies on the *ground
        course*, computed from heading and wind (Fowler & Rogers Sec. II.B).
    """

    north_m: float
    east_m: float
    altitude_m: float
    heading_rad: float

    @property
    def position(self) -> np.ndarray:
        """Horizontal position (north, east), m."""
        return np.array([self.north_m, self.east_m])


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings (Fowler & Rogers Table 1 and Sec. II; readings in the notes §14).

    Attributes
    ----------
    n_per_curve : int
        Arc-length samples per Bézier curve, N (paper: 50).
    fap_distance_m : float
        Final approach point distance downwind of the target, m (paper: 60 ft); with
        ``fap_time_s`` its upper bound.
    fap_time_s : float
        0 (the paper): the final approach is ``fap_distance_m`` long in every wind.
        > 0: it is this long in time instead, L = clip(T (V_ss − W), FAP_MIN_M,
        ``fap_distance_m``), m with W the planning wind.  A fixed length takes
        L / (V_ss − W) to fly, which grows without bound as W nears V_ss (30 m in a
        0.9 V_ss wind: 40 s, more than a 500 ft hand-off lasts), s.
    z_r_m : float
        Acceptance threshold on the predicted altitude miss, m (paper: 2 ft).
    k_m : float
        Junction-distance penalty gain, m of cost per m (Eq. 11).
    k_cp : float
        Control-distance-balance penalty gain (Eq. 11).
    ftol_rel : float
        COBYLA relative cost tolerance.
    ftol_abs_m : float
        Absolute stop: the optimiser stops once z_miss is below this, m.
    max_evals : int
        Evaluation cap per attempt (the limit that shapes the result).
    max_total_evals : int
        Evaluation cap over all attempts of one call (screening included); when spent,
        the planner goes to its fallback.
    attempt_time_cap_s : float
        Wall-clock last guard per attempt, s (paper: 1.5 s).
    total_time_cap_s : float
        Wall-clock last guard for one whole planner call, s.
    clearance_buffer_m : float
        Required height of every path sample above the terrain, m.
    circle_radius_m : float
        Radius r_t of the circling fallback, m (paper: 150 ft).
    max_curves : int
        Largest number of chained curves tried (paper: 3).
    high_wind_factor : float
        Wind above V_ss is planned at this fraction of V_ss (Sec. II.E: 0.95).
    grouped_rate_constraints : bool
        Give COBYLA one yaw-rate constraint per third of each curve
        (``cost.RATE_GROUPS``) rather than the paper's single max |ψ̇| < ψ̇_max; the
        accepted plans satisfy the same bound either way, more are found this way.
    fap_aware_fallback : bool
        Off (the paper's rule, Sec. II.D): with no Bézier path, a positive Eq. 12 margin
        means the circle.  On: when the margin is positive but the vehicle is too low to
        glide to the FAP and fly the final approach (Eq. 12 with the FAP as the target,
        less the final approach's sink), the Dubins path instead — circling then only
        loses height.  Measured on paper-flat campaigns: docs/benchmarks.md.
    yaw_rate_margin : float
        κ >= 1: COBYLA keeps the yaw rate of the N samples per curve below ψ̇_max / κ,
        and a plan is accepted only if its yaw rate from the exact curvature at 400
        points per curve (``planner.dense_max_yaw_rate``) stays below ψ̇_max.  1.05 = the
        fallbacks' margin (``RATE_MARGIN``).
    high_wind_mode : {"drift", "paper"}
        What the planner does when the wind is stronger than V_ss.  ``"drift"`` (the
        default): the high-wind approach of :mod:`foilpath.guidance.high_wind`, planned in
        the wind as estimated (run downwind, turn into the wind, drift onto the target).
        ``"paper"``: Sec. II.E, the Bézier planner in a wind of ``high_wind_factor`` V_ss
        with the FAP moved upwind.  Measured: docs/benchmarks.md ("bench-highwind").
    reach_rule : {"eq12", "fap"}
        How the planner decides, with a positive Eq. 12 margin, that no Bézier plan is
        left.  ``"eq12"`` (the paper, Sec. II.D-F): every tier runs until the evaluation
        budget is spent, then the circle (or, with ``fap_aware_fallback``, the Dubins path
        when too low for the FAP).  ``"fap"``: once the first single-curve tier has
        failed, the FAP-aware bound of :func:`foilpath.guidance.fap_reach.fap_reach`
        (the shortest air-frame Dubins path to the drifting FAP on the final-approach
        heading, the turn sink and the final approach against the altitude); when it
        proves no path via the FAP exists, the remaining tiers are skipped and the
        best-effort approach of ``best_effort`` is flown.  Measured: docs/benchmarks.md.
    best_effort : {"closest", "into_wind"}
        The approach flown when ``reach_rule="fap"`` finds no approach into the wind left:
        ``"closest"`` the wind-aware Dubins path that lands nearest the target (either
        final heading); ``"into_wind"`` the Dubins path with the into-wind final heading
        (lands short, but into the wind).
    drop_zone_guesses : bool
        On (Foilpath): after the paper's N_C = 3 tier, the drop-zone pattern guesses of
        ``planner.energy_guesses`` (downwind leg, base leg, racetrack) are tried before the
        fallback.  Off: the paper's tiers only (Sec. II.F, Fig. 8).
    turn_dependent_speed : bool
        On: the Bézier kernel times and sinks each path segment with the vehicle's
        steady-turn polar V_h(ψ̇), V_z(ψ̇) (``KinematicParams.turn_polar``; docs/vehicle.md)
        instead of V_ss and V_z + k_yr |ψ̇| (Eqs. 6-7).  Off (default): the paper's model.
    downwind_excursion_gain : float
        0 (default, the paper): off.  > 0: a Bézier plan's curves may run at most
        D = max(``downwind_excursion_min_m``, k (V_ss − W)²) downwind of the FAP (or of
        the start, when that is farther), k this gain in m per (m/s)², W the planning
        wind.  A leg run downwind is flown back at V_ss − W, and a wind that strengthens
        by δW meanwhile costs about V_z D δW / (V_ss − W)² of height: in a strong wind a
        plan that burns its height downwind of the target is the one a gust leaves short.
        When no tier finds a plan within the bound, the planner runs again without it
        (its Bézier plan or fallback is the answer; a quick refresh does not retry).
    downwind_excursion_min_m : float
        The least D, m.
    fap_adapt : bool
        On: when no Bézier path is accepted with the final approach of ``fap_distance_m``
        / ``fap_time_s`` and that approach is longer than the paper's 60 ft
        (:data:`FAP_PAPER_M`), the planner tries shorter ones (halfway, then 60 ft) before
        it falls back; when it is shorter (the 4 s rule in a strong wind), it tries 60 ft;
        the plan's ``fap_length_m`` says which it used.  No effect with the paper's
        final approach of 60 ft (the dataclass default, off).  On in the ``foilpath``
        profile: with ``dubins_seeds`` it gives a Bézier plan to 96 % of the wide corpus's
        states reachable via the FAP (88 % without either), and over 800 paired
        ``paper-flat`` flights it moved CEP50 / CEP90 by +0.06 / −0.10 m, within the
        bootstrap intervals (docs/benchmarks.md, "Chains seeded from the Dubins path");
        on one pinned draw a plan on a shortened final lands worse than the
        circle-and-retry (seed 2014 run 93: 10.4 m against 3.2 m).
    dubins_seeds : bool
        On: when every tier has failed with a positive Eq. 12 margin and the FAP-aware
        bound finds a path via the FAP (:func:`foilpath.guidance.fap_reach.fap_reach`),
        chains seeded from that shortest Dubins path are tried before the fallback
        (``guesses.dubins_seeds``: N_C = 3 with one curve per Dubins segment, and N_C = 2,
        at turn radii 1.05 and 1.15 V_ss / ψ̇_max), with their own evaluation budget
        ``dubins_seed_evals`` (the closed loop's periodic refreshes of a Bézier plan,
        which keep it when they find none, run without the seeds and ``fap_adapt``:
        ``sim.closed_loop.Flight.refresh_cfg``).  The paper's tiers find no path for
        such states when the
        height to spare over the shortest path is small (docs/benchmarks.md, "Chains
        seeded from the Dubins path").  On by default (Foilpath); off: the fallback at
        once, as in the paper (the ``paper`` profile).
    dubins_seed_evals : int
        Evaluation budget of those seeds, over all of them (each attempt at most
        ``guesses.DUBINS_SEED_ATTEMPT_EVALS``).
    terrain_best_effort : bool
        On (Foilpath): when the Dubins fallback's path to the target would come down on
        ground more than the strike height above the target's
        (``fallback.TERRAIN_STRIKE_HEIGHT_M``), it flies the landing nearest the target
        on low ground instead (``fallback.terrain_safe_glide``).  Off: the paper's Dubins
        path to the target, whatever it meets (Sec. II.D).  The homing approach's
        landing turn is kept off high ground whatever this says
        (``homing.glide_landing_height``).
    """

    n_per_curve: int = setting(50, ge=5, le=500)
    fap_distance_m: float = setting(60 * FT, unit="m", ge=0.0, le=2000.0, disperse=True)
    fap_time_s: float = setting(0.0, unit="s", ge=0.0, le=600.0, disperse=True)
    z_r_m: float = setting(2 * FT, unit="m", gt=0.0, le=100.0, disperse=True)
    k_m: float = setting(1e-3, ge=0.0, le=10.0)
    k_cp: float = setting(1e-3, ge=0.0, le=10.0)
    ftol_rel: float = setting(1e-6, gt=0.0, lt=1.0)
    ftol_abs_m: float = setting(0.05, unit="m", ge=0.0, le=100.0)
    max_evals: int = setting(250, ge=10, le=100_000)
    max_total_evals: int = setting(2000, ge=10, le=1_000_000)
    attempt_time_cap_s: float = setting(1.5, unit="s", gt=0.0, le=60.0)
    total_time_cap_s: float = setting(3.0, unit="s", gt=0.0, le=300.0)
    clearance_buffer_m: float = setting(5.0, unit="m", ge=0.0, le=500.0, disperse=True)
    circle_radius_m: float = setting(150 * FT, unit="m", gt=1.0, le=5000.0, disperse=True)
    max_curves: int = setting(3, ge=1, le=6)
    high_wind_factor: float = setting(0.95, gt=0.1, lt=1.0, disperse=True)
    grouped_rate_constraints: bool = setting(True)
    fap_aware_fallback: bool = setting(False)
    high_wind_mode: str = setting("drift", choices=HIGH_WIND_MODES)
    yaw_rate_margin: float = setting(RATE_MARGIN, ge=1.0, lt=10.0, disperse=True)
    reach_rule: str = setting("fap", choices=REACH_RULES)
    best_effort: str = setting("closest", choices=BEST_EFFORT_RULES)
    drop_zone_guesses: bool = setting(True)
    turn_dependent_speed: bool = setting(False)
    downwind_excursion_gain: float = setting(0.0, unit="m/(m/s)^2", ge=0.0, le=1000.0,
                                             disperse=True)
    downwind_excursion_min_m: float = setting(10.0, unit="m", gt=0.0, le=10_000.0,
                                              disperse=True)
    terrain_best_effort: bool = setting(True)
    fap_adapt: bool = setting(False)
    dubins_seeds: bool = setting(True)
    dubins_seed_evals: int = setting(1600, ge=10, le=100_000)

    def __post_init__(self) -> None:
        if not (1.0 <= self.yaw_rate_margin < 10.0):
            raise ValueError(f"yaw_rate_margin must be in [1, 10), got {self.yaw_rate_margin!r}")
        if self.high_wind_mode not in HIGH_WIND_MODES:
            raise ValueError(f"high_wind_mode must be one of {HIGH_WIND_MODES}, "
                             f"got {self.high_wind_mode!r}")
        if self.reach_rule not in REACH_RULES:
            raise ValueError(f"reach_rule must be one of {REACH_RULES}, "
                             f"got {self.reach_rule!r}")
        if not (self.downwind_excursion_gain >= 0.0 and self.downwind_excursion_min_m > 0.0):
            raise ValueError("downwind_excursion_gain must be >= 0 and downwind_excursion_min_m"
                             f" > 0, got {self.downwind_excursion_gain!r}, "
                             f"{self.downwind_excursion_min_m!r}")
        if self.best_effort not in BEST_EFFORT_RULES:
            raise ValueError(f"best_effort must be one of {BEST_EFFORT_RULES}, "
                             f"got {self.best_effort!r}")


@dataclass(frozen=True)
class PlanPath:
    """Kinematic prediction of a plan from the hand-off to the target (final approach
    included), sampled finely enough to draw and to check.  All arrays have one length."""

    t_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    altitude_m: np.ndarray
    heading_rad: np.ndarray

    def to_json(self) -> dict:
        return {
            "t_s": _round(self.t_s, 4),
            "north_m": _round(self.north_m, 3),
            "east_m": _round(self.east_m, 3),
            "altitude_m": _round(self.altitude_m, 3),
            "heading_deg": _round(np.degrees(self.heading_rad) % 360.0, 3),
        }


@dataclass(frozen=True)
class Attempt:
    """One optimiser attempt of the tiered search (Fowler & Rogers Sec. II.D, Fig. 8)."""

    tier: str
    n_curves: int
    evaluations: int
    z_miss_m: float
    max_yaw_rate_rad_s: float
    min_clearance_m: float
    converged: bool
    accepted: bool
    timed_out: bool
    solve_time_s: float

    def to_json(self) -> dict:
        return {
            "tier": self.tier, "n_curves": self.n_curves, "evaluations": self.evaluations,
            "z_miss_m": _f(self.z_miss_m), "max_yaw_rate_rad_s": _f(self.max_yaw_rate_rad_s),
            "min_clearance_m": _f(self.min_clearance_m), "converged": self.converged,
            "accepted": self.accepted, "timed_out": self.timed_out,
            "solve_time_s": round(self.solve_time_s, 6),
        }


@dataclass(frozen=True)
class Plan:
    """A terminal-guidance plan.

    Attributes
    ----------
    kind : {"bezier", "circle", "dubins", "spiral", "drift", "homing"}
    n_curves : int
        Number of chained cubic Bézier curves (0 for fallbacks).
    control_points : ndarray (n_curves, 4, 2)
        Bézier control points (north, east), m.
    final_approach_point : ndarray (2,)
        FAP (north, east), m.
    path : PlanPath
        Sampled kinematic prediction to the target.
    predicted_miss_m : float
        |predicted altitude over the target − target altitude|, m (Eq. 10); for Dubins,
        the predicted horizontal miss at ground contact.
    max_yaw_rate_rad_s, min_terrain_clearance_m : float
        Re-computed on the sampled path.
    solve_time_s : float
        Wall time of the whole planner call, s (measured; not part of determinism).
    evaluations : int
        Cost evaluations over all attempts.
    attempts : tuple of Attempt
    altitude_margin_m : float
        z_mar of Eq. 12 at the planning state, m.
    wind_used_mps : tuple (w_n, w_e)
        Wind the plan assumes (after the high-wind clamp), m/s.
    high_wind : bool
        True when the wind exceeded V_ss and the Sec. II.E rule was applied.
    timed_out : bool
        True when a wall-clock guard fired during the call.
    reason : str
        Why this kind was chosen (e.g. "converged", "negative altitude margin").
    extras : dict
        Kind-specific details (not in :meth:`to_json`).
    fap_length_m : float
        Length of the final approach a Bézier plan flies, FAP to target, m (shorter than
        the configured one when ``PlannerConfig.fap_adapt`` shortened it); NaN for the
        other kinds.
    """

    kind: str
    n_curves: int
    control_points: np.ndarray
    final_approach_point: np.ndarray
    path: PlanPath
    predicted_miss_m: float
    max_yaw_rate_rad_s: float
    min_terrain_clearance_m: float
    solve_time_s: float
    evaluations: int
    attempts: tuple = ()
    altitude_margin_m: float = math.nan
    wind_used_mps: tuple = (0.0, 0.0)
    high_wind: bool = False
    timed_out: bool = False
    reason: str = ""
    extras: dict = field(default_factory=dict)
    fap_length_m: float = math.nan

    def __post_init__(self) -> None:
        if self.kind not in PLAN_KINDS:
            raise ValueError(f"kind must be one of {PLAN_KINDS}, got {self.kind!r}")

    def summary(self) -> str:
        """One-line human summary (CLI)."""
        return (f"{self.kind} n_curves={self.n_curves} miss={self.predicted_miss_m:.2f} m "
                f"max_yaw_rate={self.max_yaw_rate_rad_s:.3f} rad/s "
                f"clearance={self.min_terrain_clearance_m:.1f} m "
                f"evals={self.evaluations} solve={self.solve_time_s * 1e3:.1f} ms "
                f"({self.reason})")

    def to_json(self) -> dict:
        cps = [[{"north_m": round(float(p[0]), 3), "east_m": round(float(p[1]), 3)}
                for p in curve] for curve in np.asarray(self.control_points).reshape(-1, 4, 2)]
        fap = np.asarray(self.final_approach_point, dtype=float)
        return {
            "kind": self.kind,
            "n_curves": int(self.n_curves),
            "control_points": cps,
            "final_approach_point": {"north_m": round(float(fap[0]), 3),
                                     "east_m": round(float(fap[1]), 3)},
            "path": self.path.to_json(),
            "predicted_miss_m": _f(self.predicted_miss_m),
            "max_yaw_rate_rad_s": _f(self.max_yaw_rate_rad_s),
            "min_terrain_clearance_m": _f(self.min_terrain_clearance_m),
            "solve_time_s": round(float(self.solve_time_s), 6),
            "evaluations": int(self.evaluations),
            "attempts": [a.to_json() for a in self.attempts],
            "altitude_margin_m": _f(self.altitude_margin_m),
            "wind_used": {"north_mps": round(float(self.wind_used_mps[0]), 4),
                          "east_mps": round(float(self.wind_used_mps[1]), 4)},
            "high_wind": bool(self.high_wind),
            "timed_out": bool(self.timed_out),
            "reason": self.reason,
            "fap_length_m": _f(self.fap_length_m),
        }


def _f(x: float, nd: int = 4):
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


def _round(a, nd):
    return [round(float(v), nd) for v in np.asarray(a, dtype=float)]
