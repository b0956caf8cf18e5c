"""Bézier terminal-guidance planner (Fowler & Rogers 2014, Sec. II.B-F, Fig. 8).

:func:`plan` is the entry point: from the state at hand-off (or at a replanning point),
the target, the wind and the terrain it returns a :class:`~foilpath.guidance.plan.Plan`:
a chain of 1-3 cubic Bézier curves to the final approach point (FAP) downwind of the
target then straight into the wind, or a labelled fallback (Dubins / circle, Sec. II.D).

The optimiser is NLopt's COBYLA (``LN_COBYLA``).  Each attempt stops on a relative cost
tolerance, on an absolute criterion (a feasible point with z_miss below
``config.ftol_abs_m``), or on the evaluation cap; a wall-clock cap per attempt and per
call are last guards only and are recorded in the result when they fire.  Attempts run
through NLopt's C API with compiled callbacks (:mod:`.native`) when it is bound, else
through NLopt's Python wrapper; both visit the same points.  COBYLA sees one yaw-rate
constraint per third of each curve (``PlannerConfig.grouped_rate_constraints``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple

import nlopt
import numpy as np

from ..environment.terrain import Heightfield
from ..geometry import bezier
from ..vehicle.parameters import KinematicParams
from . import cost as K
from . import memo, native
from .fallback import altitude_margin, circle_fallback, dubins_fallback, into_wind_fallback
from .fap_reach import REACH_SLACK_M, FapReach, fap_reach
from .guesses import (
    DUBINS_SEED_ATTEMPT_EVALS,
    dubins_seeds,
    energy_guesses,
    initial_guesses,
    warm_start_guess,
)
from .high_wind import continuation_hint, drift_plan
from .plan import (
    FAP_PAPER_M,
    Attempt,
    GuidanceState,
    Plan,
    PlanKind,
    PlannerConfig,
    PlanPath,
)
from .problem import PlanningProblem, make_problem

N_FINAL_APPROACH = 10
"""Samples on the straight final approach FAP → target."""


_WARM = []


def warmup() -> None:
    """Compile (or load from numba's cache) the cost kernel, outside any time budget."""
    if _WARM:
        return
    st = GuidanceState(-200.0, 50.0, 120.0, 0.0)
    prob = make_problem(st, (0.0, 0.0), (1.0, 0.0), KinematicParams(), PlannerConfig(), None)
    ev = _Evaluator(prob, 1)
    x = np.array([50.0, 50.0])
    ev.evaluate(x)
    K.control_points(x, 1, prob.start, prob.course_unit, prob.fap, prob.downwind_unit)
    _attempt(prob, "warm-up", 1, x, 1.0, 3)  # NLopt hands the callbacks its own arrays
    _WARM.append(True)


_CONVERGED = {nlopt.SUCCESS, nlopt.STOPVAL_REACHED, nlopt.FTOL_REACHED, nlopt.XTOL_REACHED}


class _Evaluator:
    """The compiled kernel's arguments for one candidate family (problem, N_C), and the
    state of one optimiser attempt through NLopt's Python wrapper (the same compiled
    core as the native route: :func:`cost.point_values`)."""

    def __init__(self, prob: PlanningProblem, nc: int, n_per: int | None = None):
        self.prob = prob
        self.nc = nc
        cfg = prob.config
        self.n_per = n_per or cfg.n_per_curve
        self.path = np.zeros((K.path_rows(nc, self.n_per, N_FINAL_APPROACH), 5))
        self.n_groups = nc * K.RATE_GROUPS if cfg.grouped_rate_constraints else 0
        self.out = np.zeros(K.OUT_SIZE + nc * K.RATE_GROUPS)
        self.work = np.zeros(K.work_size(nc, self.n_per, N_FINAL_APPROACH))  # kernel scratch
        hf = prob.terrain
        prm = prob.params
        self.geo = np.array([prob.start, prob.course_unit, prob.fap, prob.downwind_unit,
                             prob.target, prob.wind], dtype=float)
        scal = np.zeros(K.N_SCAL)
        scal[K.S_V], scal[K.S_VZ], scal[K.S_KYR] = prm.v_ss_mps, prm.v_z_mps, prm.k_yr_m_per_rad
        scal[K.S_Z0], scal[K.S_PSI0] = prob.altitude_m, prob.heading_rad
        scal[K.S_FA_SPEED], scal[K.S_FA_HEADING] = prob.final_speed_mps, prob.final_heading_rad
        scal[K.S_BUFFER], scal[K.S_ZR] = cfg.clearance_buffer_m, cfg.z_r_m
        scal[K.S_KM], scal[K.S_KCP] = cfg.k_m, cfg.k_cp
        if cfg.turn_dependent_speed:
            scal[K.S_TURN] = 1.0
            scal[K.S_VH1], scal[K.S_VH2], scal[K.S_VZ1], scal[K.S_VZ2] = prm.turn_polar
            scal[K.S_RATE_CAP] = prm.yaw_rate_max_rad_s
        if cfg.downwind_excursion_gain > 0.0:
            slack = max(prm.v_ss_mps - float(np.hypot(*prob.wind)), 0.0)
            scal[K.S_DOWN_MAX] = max(cfg.downwind_excursion_min_m,
                                     cfg.downwind_excursion_gain * slack * slack)
        heights, scal[K.S_HN0], scal[K.S_HE0], scal[K.S_HDN], scal[K.S_HDE] = hf.kernel_args
        self.scal = scal
        self.heights = heights
        self.rate_limit = prob.params.yaw_rate_max_rad_s / cfg.yaw_rate_margin
        self.state = K.new_state(bezier.n_variables(nc), self.rate_limit, cfg.ftol_abs_m)
        self.stop_code: int | None = None  # NLopt's result code, set by _attempt
        self.cap: int | None = None  # the attempt's evaluation cap, set by _attempt
        # (x bytes, control points, dense_max_yaw_rate) of the point _attempt accepted,
        # for _bezier_plan (the same pure computations at the same x)
        self.accepted_check: tuple | None = None

    def evaluate(self, x: np.ndarray, headings: bool = False) -> np.ndarray:
        """Kernel outputs at ``x``; ``headings`` also fills the path's heading column."""
        self.scal[K.S_HEADINGS] = 1.0 if headings else 0.0
        K.evaluate_packed(x, self.nc, self.n_per, N_FINAL_APPROACH, self.geo, self.scal,
                          self.heights, self.path, self.out, self.work)
        self.scal[K.S_HEADINGS] = 0.0
        return self.out

    def _values(self, x):
        return K.point_values(x, self.nc, self.n_per, N_FINAL_APPROACH, self.geo, self.scal,
                              self.heights, self.path, self.out, self.state, self.work)

    def objective(self, x, grad):
        cost = self._values(x)[0]
        if self.state[K.ST_ABS] > 0.0:
            raise nlopt.ForcedStop
        return cost

    def mconstraint(self, result, x, grad):
        _, c_rate, c_clear = self._values(x)
        K.point_constraints(self.out, self.state, self.n_groups, c_rate, c_clear, result)

    @property
    def bound_hit(self) -> bool:
        """True once the downwind bound set (or tied) the clearance constraint at a
        point of the attempt (``cost.ST_DOWN_HIT``)."""
        return self.state[K.ST_DOWN_HIT] > 0.0

    @property
    def evals(self) -> int:
        """Distinct points evaluated in the attempt."""
        return int(self.state[K.ST_EVALS])

    @property
    def best_x(self) -> np.ndarray | None:
        """Best feasible point of the attempt, None if none was feasible."""
        if self.state[K.ST_HAVE_BEST] <= 0.0:
            return None
        nx = bezier.n_variables(self.nc)
        return self.state[K.ST_LAST_X + nx:K.ST_LAST_X + 2 * nx].copy()


def _bounds(prob: PlanningProblem, nc: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r = prob.distance_m
    d_hi = 6.0 * r + 50.0
    span = 2.0 * r + 200.0
    lb, ub, step = [], [], []
    for _ in range(2 * nc):
        lb.append(0.0)
        ub.append(d_hi)
        step.append(0.3 * r)
    for _ in range(nc - 1):
        lb += [prob.target[0] - span, prob.target[1] - span, -4 * math.pi]
        ub += [prob.target[0] + span, prob.target[1] + span, 4 * math.pi]
        step += [0.25 * r, 0.25 * r, 0.5]
    return np.array(lb), np.array(ub), np.array(step)


def _attempt(prob: PlanningProblem, tier: str, nc: int, x0: np.ndarray, time_left: float,
             max_evals: int | None = None, use_native: bool | None = None):
    """One COBYLA attempt from ``x0``; returns (Attempt, evaluator, best feasible x).

    ``use_native`` picks the compiled-callback route (:mod:`.native`, the default when
    NLopt's C API is bound) or NLopt's Python wrapper; both visit the same points."""
    cfg = prob.config
    ev = _Evaluator(prob, nc)
    nv = bezier.n_variables(nc)
    lb, ub, step = _bounds(prob, nc)
    x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
    cap = max_evals or cfg.max_evals
    max_time = max(min(cfg.attempt_time_cap_s, time_left), 1e-3)
    if use_native is None:
        use_native = native.available()
    t0 = time.perf_counter()
    if use_native:
        code, _, _ = native.cobyla(
            x0, lb, ub, step, nc=nc, n_per=ev.n_per, n_fa=N_FINAL_APPROACH, geo=ev.geo,
            scal=ev.scal, heights=ev.heights, path=ev.path, out=ev.out,
            rate_limit=ev.rate_limit, ftol_abs=cfg.ftol_abs_m, ftol_rel=cfg.ftol_rel,
            max_evals=cap, max_time_s=max_time, n_groups=ev.n_groups, state=ev.state,
            work=ev.work)
        if code < 0:  # roundoff-limited, invalid arguments, out of memory
            code = nlopt.FAILURE
    else:
        opt = nlopt.opt(nlopt.LN_COBYLA, nv)
        opt.set_lower_bounds(lb)
        opt.set_upper_bounds(ub)
        opt.set_initial_step(step)
        opt.set_min_objective(ev.objective)
        opt.add_inequality_mconstraint(ev.mconstraint, [1e-9] * (ev.n_groups + 1 if ev.n_groups
                                                                 else 2))
        opt.set_ftol_rel(cfg.ftol_rel)
        opt.set_maxeval(cap)
        opt.set_maxtime(max_time)
        try:
            opt.optimize(x0)
            code = opt.last_optimize_result()
        except nlopt.ForcedStop:
            code = nlopt.STOPVAL_REACHED  # the absolute stop (what the native route reports)
        except (nlopt.RoundoffLimited, ValueError, RuntimeError):
            code = nlopt.FAILURE
    elapsed = time.perf_counter() - t0
    ev.stop_code, ev.cap = code, cap
    timed_out = code == nlopt.MAXTIME_REACHED
    converged = code in _CONVERGED
    best_x = ev.best_x
    if best_x is not None:
        out = ev.evaluate(best_x)
        zmiss = float(out[K.OUT_ZMISS])
        rate = float(out[K.OUT_MAX_RATE])
        accepted = converged and zmiss < cfg.z_r_m
        if accepted:  # the whole curve, not only its samples, within ψ̇_max
            cps = K.control_points(best_x, nc, prob.start, prob.course_unit, prob.fap,
                                   prob.downwind_unit)
            dense = dense_max_yaw_rate(cps, prob.wind, prob.params.v_ss_mps)
            ev.accepted_check = (best_x.tobytes(), cps, dense)
            rate = max(rate, dense)
            accepted = rate <= prob.params.yaw_rate_max_rad_s
        att = Attempt(tier, nc, ev.evals, zmiss, rate,
                      float(out[K.OUT_MIN_CLEARANCE]), converged, accepted, timed_out, elapsed)
        return att, ev, best_x
    att = Attempt(tier, nc, ev.evals, math.inf, math.nan, math.nan, converged, False,
                  timed_out, elapsed)
    return att, ev, None


DENSE_SAMPLES_PER_CURVE = 400
"""τ samples per curve of :func:`dense_max_yaw_rate` (the check of accepted plans; on
100 paper-like plans the maximum differs from that at 5000 samples by < 0.1 %)."""


def dense_max_yaw_rate(control_points, wind_ne, v_air: float,
                       n_per_curve: int = DENSE_SAMPLES_PER_CURVE) -> float:
    """Largest yaw rate (rad/s) needed to fly a Bézier chain's ground track, from its
    curvature at ``n_per_curve`` parameter values per curve.

    With ground course γ, crosswind c and ground speed V_g of the wind triangle (Fig. 4),
    γ̇ = κ V_g and dψ/dγ = V_g / √(V² − c²) (:mod:`.fallback.circle`, Eq. F7), so

        ψ̇ = κ V_g² / √(V² − c²)

    exactly at each sample: unlike differences of sampled headings it cannot miss a
    tight hook between two of the optimiser's N samples.  The chain is C¹ (headings are
    continuous at the junctions, at the FAP and at the start, where the first tangent is
    the current ground course), so this is the rate of the whole plan.  inf where the
    course cannot be held or the curve has a cusp.
    """
    cps = np.asarray(control_points, dtype=float).reshape(-1, 4, 2)
    t = np.linspace(0.0, 1.0, int(n_per_curve))[None, :, None]
    # power form of all curves at once (bezier.power_coefficients): B' and B''
    c = 3.0 * (cps[:, 1] - cps[:, 0])
    b = 3.0 * (cps[:, 2] - cps[:, 1]) - c
    a = cps[:, 3] - cps[:, 0] - c - b
    d1 = 3.0 * a[:, None] * t * t + 2.0 * b[:, None] * t + c[:, None]
    d2 = 6.0 * a[:, None] * t + 2.0 * b[:, None]
    speed = np.hypot(d1[..., 0], d1[..., 1])
    if not np.all(speed > 0.0):
        return math.inf  # a cusp
    kappa = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / speed**3
    gn, ge = d1[..., 0] / speed, d1[..., 1] / speed
    wn, we = (float(v) for v in np.asarray(wind_ne, dtype=float).reshape(2))
    cross = -wn * ge + we * gn
    root2 = v_air * v_air - cross * cross
    if not np.all(root2 > 0.0):
        return math.inf
    root = np.sqrt(root2)
    vg = wn * gn + we * ge + root
    if not np.all(vg > 0.0):
        return math.inf
    return float(np.max(kappa * vg * vg / root))


def _bezier_plan(prob: PlanningProblem, ev: _Evaluator, x: np.ndarray) -> Plan:
    out = ev.evaluate(x, headings=True)
    rows = int(out[K.OUT_ROWS])
    p = ev.path[:rows]
    known = ev.accepted_check
    if known is not None and known[0] == np.asarray(x, dtype=float).tobytes():
        _, cps, dense = known  # computed by _attempt at this x
    else:
        cps = K.control_points(x, ev.nc, prob.start, prob.course_unit, prob.fap,
                               prob.downwind_unit)
        dense = dense_max_yaw_rate(cps, prob.wind, prob.params.v_ss_mps)
    path = PlanPath(p[:, K.COL_T].copy(), p[:, K.COL_N].copy(), p[:, K.COL_E].copy(),
                    p[:, K.COL_Z].copy(), p[:, K.COL_PSI].copy())
    return Plan(kind="bezier", n_curves=ev.nc, control_points=cps,
                final_approach_point=prob.fap.copy(), path=path,
                predicted_miss_m=float(out[K.OUT_ZMISS]),
                max_yaw_rate_rad_s=max(float(out[K.OUT_MAX_RATE]), dense),
                min_terrain_clearance_m=float(out[K.OUT_MIN_CLEARANCE]),
                solve_time_s=0.0, evaluations=0, wind_used_mps=tuple(prob.wind.tolist()),
                high_wind=prob.high_wind, reason="converged",
                fap_length_m=float(prob.fap_distance_m))


def plan(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
         config: PlannerConfig | None = None, terrain: Heightfield | None = None,
         previous: Plan | None = None, quick: bool = False,
         use_native: bool | None = None, approach_wind_ne=None, reserve_m: float = 0.0,
         fallback_if=None, _replay: dict | None = None) -> Plan | None:
    """Plan a terminal-guidance path (Fowler & Rogers 2014, Fig. 8).

    Parameters
    ----------
    state : GuidanceState
        Position (m), altitude above the target's ground (m) and heading (rad).
    target_ne : array_like (2,)
        Target (north, east), m.
    wind_ne : array_like (2,)
        Wind the planner assumes (estimated), m/s, the air's velocity.
    params : KinematicParams
        Kinematic model (Eqs. 6-7).
    config : PlannerConfig, optional
    terrain : Heightfield, optional
        Heights relative to the target's ground level; flat ground when omitted.
    previous : Plan, optional
        The plan being flown, for the warm start (Eq. 15).
    quick : bool
        Refresh mode for periodic replanning: only the warm start and the first
        single-curve guess are tried, and ``None`` is returned when neither is accepted
        (the caller keeps the plan it is flying; no fallback is computed).
    use_native : bool, optional
        COBYLA route: None (default) the compiled callbacks (:mod:`.native`) when NLopt's
        C API is bound, False NLopt's Python wrapper (same plans; ``make bench-plan``
        times both).  A per-call argument, not a module setting, so threads that plan at
        once do not share it.
    approach_wind_ne : array_like (2,), optional
        The final approach is laid into this wind's direction (m/s) instead of
        ``wind_ne``'s (:func:`make_problem`).
    reserve_m : float
        Energy reserve, m (``sim.settings.GlideSettings.reserve_height_m``): the Bézier
        plan is made from this much lower and arrives that much high, for the glide
        control to spend on the final approach (its path's altitudes are the ones flown,
        ``extras["energy_reserve_m"]`` says how much).  When no Bézier plan exists from the
        lower state, the answer is the plan from ``state`` itself.  0: none.
    fallback_if : callable, optional
        ``fallback_if(kind, margin_m) -> bool``: when no Bézier plan is accepted, the
        fallback of ``kind`` ("dubins" or "circle") that the Eq. 12 margin ``margin_m``
        (m) selects is computed and returned only if this is true, else ``None`` is
        returned (a caller that would discard that fallback saves computing it).  None
        (default): always.
    _replay : dict, optional
        Internal: the rejected attempts of the first pass that the downwind bound never
        touched, for the second pass without it (see Notes).

    Returns
    -------
    Plan or None
        The first accepted Bézier plan of the tiers, else the Dubins fallback (negative
        altitude margin, Eq. 12) or the circling fallback (positive margin).  With
        ``config.reach_rule == "fap"`` (the default) a positive margin with no path via
        the FAP (:func:`.fap_reach.fap_reach`, checked after the first single-curve
        tier) skips the remaining tiers and returns the best-effort Dubins approach
        (``extras["best_effort"]``, reason "no approach into the wind left").  In a wind
        above V_ss with ``config.high_wind_mode == "drift"``: the high-wind approach
        (:func:`.high_wind.drift_plan`, also in ``quick`` mode).  Never raises on finite
        input.  ``None`` only in ``quick`` mode or for a fallback ``fallback_if`` declines.

    Notes
    -----
    With ``config.downwind_excursion_gain > 0`` a call whose tiers find no plan within
    the downwind bound plans again without it.  An attempt of that second pass starts
    from the same point as the first pass's attempt of the same tier; where the bound
    never set the clearance constraint (``cost.ST_DOWN_HIT``) the optimiser saw the same
    values at the same points, so it would retrace the same path to the same rejection.
    Such an attempt is not run again: its record is reused (``solve_time_s`` 0), when its
    evaluation cap is the same or it stopped before its cap and did not time out.  The
    answer is the one the second pass would give running every attempt.

    Pure helpers asked the same question twice within the call (the Eq. 12 margin, the
    FAP-aware bound) answer from a table the second time (:func:`.memo.call_scope`).
    """
    with memo.call_scope():
        return _plan(state, target_ne, wind_ne, params, config, terrain, previous, quick,
                     use_native, approach_wind_ne, reserve_m, _replay, fallback_if)


def _plan(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
          config: PlannerConfig | None, terrain: Heightfield | None, previous: Plan | None,
          quick: bool, use_native: bool | None, approach_wind_ne, reserve_m: float,
          _replay: dict | None, fallback_if=None) -> Plan | None:
    """:func:`plan` (within its memo scope)."""
    if reserve_m > 0.0:
        return _plan_with_reserve(state, target_ne, wind_ne, params, config, terrain,
                                  previous, quick, use_native, approach_wind_ne, reserve_m,
                                  fallback_if)
    cfg = config or PlannerConfig()
    warmup()
    t_start = time.perf_counter()
    deadline = t_start + cfg.total_time_cap_s
    prob = make_problem(state, target_ne, wind_ne, params, cfg, terrain, approach_wind_ne)
    if prob.high_wind and cfg.high_wind_mode == "drift":
        # wind above V_ss: the drift approach in the wind as estimated (quick or not)
        p = drift_plan(state, prob.target, wind_ne, params, cfg, terrain,
                       hint=continuation_hint(previous, state))
        return dataclasses.replace(p, solve_time_s=time.perf_counter() - t_start)
    checks = _MarginChecks(state, prob)
    run = _TierRun(record={} if cfg.downwind_excursion_gain > 0.0 and not quick else None)
    accepted = run.fly(prob, _tier_sequence(prob, previous, quick, checks), deadline,
                       use_native, _replay)
    if accepted is not None:
        return run.finish(accepted, t_start, altitude_margin_m=checks.margin_if_known(),
                          timed_out=run.timed_out)
    if quick:
        return None
    if cfg.downwind_excursion_gain > 0.0:
        # no Bézier plan within the downwind bound: the planner again without it (its
        # plan, or the fallback it finds, is the call's answer; its evaluations count too)
        left = max(deadline - time.perf_counter(), 0.05)
        free = _plan(state, target_ne, wind_ne, params,
                     dataclasses.replace(cfg, downwind_excursion_gain=0.0, total_time_cap_s=left),
                     terrain, previous, False, use_native, approach_wind_ne, 0.0, run.record,
                     fallback_if)
        if free is None:
            return None  # no Bézier plan, and the caller declined the fallback
        return dataclasses.replace(
            free, attempts=tuple(run.attempts) + free.attempts,
            evaluations=run.evaluations() + free.evaluations,
            timed_out=run.timed_out or free.timed_out,
            solve_time_s=time.perf_counter() - t_start,
            reason=f"{free.reason}; none within the downwind bound")
    seeded = _seeded(prob, checks, run, deadline, use_native)
    if seeded is not None:
        return run.finish(seeded, t_start, altitude_margin_m=checks.margin_if_known(),
                          timed_out=run.timed_out)
    if (cfg.fap_adapt and fap_lengths(prob.fap_distance_m)
            and checks.margin() >= 0.0):
        # no Bézier path with the profile's final approach: shorter ones, down to 60 ft,
        # or the paper's 60 ft when the profile's is shorter (not below a negative Eq. 12
        # margin: its straight glide to the target is the shortest path whatever the FAP)
        short = _other_fap(state, prob, previous, run, deadline, use_native)
        if short is not None:
            return run.finish(short, t_start, altitude_margin_m=checks.margin_if_known(),
                              timed_out=run.timed_out)
    fb, why = _fallback(state, prob, wind_ne, terrain, checks, fallback_if)
    if fb is None:
        return None  # the caller declined this fallback (fallback_if)
    return run.finish(fb, t_start, altitude_margin_m=checks.margin(),
                      timed_out=run.timed_out or fb.timed_out, reason=why)


FAP_ADAPT_MIN_STEP_M = 1.0
"""``PlannerConfig.fap_adapt`` changes a final approach only when it differs from the
paper's 60 ft by more than this, m; shortening one, an intermediate length is tried when
the gap is more than twice it (halfway), then 60 ft."""


def fap_lengths(length_m: float) -> tuple[float, ...]:
    """The other final approaches ``fap_adapt`` tries after ``length_m`` (m): longer than
    the paper's 60 ft, shorter ones, longest first (halfway to 60 ft when the gap allows,
    then 60 ft); shorter than 60 ft (the profile's 4 s rule in a strong wind), 60 ft
    itself; none when ``length_m`` is within :data:`FAP_ADAPT_MIN_STEP_M` of 60 ft."""
    gap = length_m - FAP_PAPER_M
    if gap < -FAP_ADAPT_MIN_STEP_M:
        return (FAP_PAPER_M,)
    if gap <= FAP_ADAPT_MIN_STEP_M:
        return ()
    if gap > 2.0 * FAP_ADAPT_MIN_STEP_M:
        return (FAP_PAPER_M + 0.5 * gap, FAP_PAPER_M)
    return (FAP_PAPER_M,)


def _other_fap(state: GuidanceState, prob: PlanningProblem, previous: Plan | None,
                 run: _TierRun, deadline: float, use_native: bool | None) -> Plan | None:
    """The tiers again with each other final approach of :func:`fap_lengths` (the FAP
    moved along the same final line), each with its own evaluation budget
    (``max_total_evals``: the first pass has usually spent the call's) within the call's
    deadline; their attempts are added to ``run``'s.  The first accepted Bézier plan
    (``fap_length_m`` its length, ``extras["fap_adapted"]`` True) or None.  Each length
    first passes the FAP-aware bound (its tiers are skipped when it refutes a path)."""
    for length in fap_lengths(prob.fap_distance_m):
        if deadline - time.perf_counter() <= 0.0:
            run.timed_out = True
            return None
        fap = prob.target + (-length if prob.high_wind else length) * prob.downwind_unit
        sub = dataclasses.replace(prob, fap=fap, fap_distance_m=float(length))
        checks = _MarginChecks(state, sub)
        before = len(run.attempts)
        part = _TierRun(record=None)
        accepted = part.fly(sub, _tier_sequence(sub, previous, False, checks), deadline,
                            use_native, None)
        run.attempts.extend(part.attempts)
        run.timed_out = run.timed_out or part.timed_out
        if accepted is None:
            accepted = _seeded(sub, checks, run, deadline, use_native)
        if accepted is not None:
            verb = "shortened" if length < prob.fap_distance_m else "lengthened"
            return dataclasses.replace(
                accepted, reason=f"{accepted.reason}, final approach {verb} to "
                f"{length:.1f} m (none with {prob.fap_distance_m:.1f} m)",
                extras={**accepted.extras, "fap_adapted": True,
                        "fap_attempts_from": before})
    return None


def _seeded(prob: PlanningProblem, checks: _MarginChecks, run: _TierRun, deadline: float,
            use_native: bool | None) -> Plan | None:
    """``dubins_seeds``: after every tier failed, with a positive Eq. 12 margin and a path
    via the FAP by the FAP-aware bound, the chains of :func:`.guesses.dubins_seeds` with
    their own budget (``dubins_seed_evals``, each attempt at most
    ``DUBINS_SEED_ATTEMPT_EVALS``); their attempts are added to ``run``'s.  The accepted
    Bézier plan or None."""
    cfg = prob.config
    if not cfg.dubins_seeds or checks.margin() < 0.0:
        return None
    reach = checks.reach()
    if not reach.reachable:
        return None
    sub = dataclasses.replace(prob, config=dataclasses.replace(
        cfg, max_evals=DUBINS_SEED_ATTEMPT_EVALS, max_total_evals=cfg.dubins_seed_evals))
    part = _TierRun(record=None)
    accepted = part.fly(sub, dubins_seeds(prob, reach.arrival_time_s), deadline,
                        use_native, None)
    run.attempts.extend(part.attempts)
    run.timed_out = run.timed_out or part.timed_out
    return accepted


def no_fallback(kind: str, margin_m: float) -> bool:
    """``fallback_if`` of a call whose fallback would be discarded: none wanted."""
    return False


def _plan_with_reserve(state, target_ne, wind_ne, params, config, terrain, previous, quick,
                       use_native, approach_wind_ne, reserve_m: float,
                       fallback_if=None) -> Plan | None:
    """:func:`plan` with an energy reserve of ``reserve_m`` (m): from that much lower
    (at least 0.1 m up, with the configured final approach only), the Bézier plan
    shifted back up; otherwise the plan from ``state`` (where ``fap_adapt`` may shorten
    the final approach).  The solve time counts both calls."""
    t_call = time.perf_counter()
    kw = dict(previous=previous, quick=quick, use_native=use_native,
              approach_wind_ne=approach_wind_ne)
    low = dataclasses.replace(state, altitude_m=max(state.altitude_m - reserve_m, 0.1))
    cfg = config or PlannerConfig()
    # the final approach is shortened (fap_adapt) only once neither the reserve nor the
    # full height has a plan with the profile's: measured on paper-flat draws, a plan
    # with the reserve on a shortened final lands worse than one without the reserve on
    # the full final (the glide-slope brake needs the leg to spend the reserve on); the
    # Dubins seeds likewise come after the full height's tiers
    # only a Bézier plan from the lower state is used: its fallback is not computed
    low_cfg = (dataclasses.replace(cfg, fap_adapt=False, dubins_seeds=False)
               if cfg.fap_adapt or cfg.dubins_seeds else cfg)
    p = _plan(low, target_ne, wind_ne, params, low_cfg, terrain,
              previous, quick, use_native, approach_wind_ne, 0.0, None, no_fallback)
    if p is not None and p.kind == PlanKind.BEZIER:
        shift = state.altitude_m - low.altitude_m
        return dataclasses.replace(p, path=dataclasses.replace(
            p.path, altitude_m=np.asarray(p.path.altitude_m) + shift),
            solve_time_s=time.perf_counter() - t_call,
            extras={**p.extras, "energy_reserve_m": shift})
    p = plan(state, target_ne, wind_ne, params, config, terrain, fallback_if=fallback_if, **kw)
    return None if p is None else dataclasses.replace(
        p, solve_time_s=time.perf_counter() - t_call)


class _MarginChecks:
    """Eq. 12 and the FAP-aware bound of one planner call, each computed once, when first
    asked: they are needed only once the first tiers have failed (the margin sizes the
    later guesses and picks the fallback); a plan accepted before that reports the
    margin as NaN."""

    def __init__(self, state: GuidanceState, prob: PlanningProblem):
        self.state = state
        self.prob = prob
        self._margin: float | None = None
        self._reach: FapReach | None = None

    def margin(self) -> float:
        """z_mar of Eq. 12 in the planning wind, m (:func:`.fallback.altitude_margin`)."""
        if self._margin is None:
            self._margin = altitude_margin(self.state, self.prob.target, self.prob.wind,
                                           self.prob.params)
        return self._margin

    def margin_if_known(self) -> float:
        """The margin if it has been asked for already, else NaN."""
        return math.nan if self._margin is None else self._margin

    def reach(self) -> FapReach:
        """The FAP-aware bound of :func:`.fap_reach.fap_reach` (Eq. R1)."""
        if self._reach is None:
            prob, cfg = self.prob, self.prob.config
            self._reach = fap_reach(
                self.state, prob.fap, prob.final_heading_rad, prob.fap_distance_m,
                prob.final_speed_mps, prob.wind, prob.params,
                slack_m=cfg.z_r_m + REACH_SLACK_M)
        return self._reach

    def no_fap_route(self) -> bool:
        """reach_rule "fap": a positive Eq. 12 margin, but the bound of fap_reach proves
        that no plan reaches the FAP and flies the final approach (issue 13 §3)."""
        if self.prob.config.reach_rule != "fap" or self.margin() < 0.0:
            return False
        return not self.reach().reachable


def _tier_sequence(prob: PlanningProblem, previous: Plan | None, quick: bool,
                   checks: _MarginChecks):
    """The guesses ``(tier, N_C, x0)`` in the order they are tried (Sec. II.F, Fig. 8).

    The warm start and the first single curve; then, knowing the margin, the rest: none
    when no path via the FAP is left (the best-effort approach, budget unspent), the
    other single curves, and with a positive margin the multi-curve tiers and the
    drop-zone guesses.  ``quick``: only the warm start, else the first single curve.
    """
    cfg = prob.config
    tiers: list[tuple[str, int, np.ndarray]] = []
    warm = warm_start_guess(previous, prob)
    if warm is not None and warm[0] <= cfg.max_curves:
        tiers.append(("warm-start", warm[0], warm[1]))
    guesses = initial_guesses(prob)
    singles = [g for g in guesses if g[1] == 1]
    multi = [g for g in guesses if g[1] > 1]
    if quick:
        tiers = tiers[:1] if warm is not None else singles[:1]
        singles, multi = [], []
    yield from tiers
    yield from singles[:1]
    if quick:
        return
    margin = checks.margin()
    if checks.no_fap_route():
        return  # no path via the FAP: the best-effort approach, budget unspent
    yield from singles[1:]
    if margin < 0.0:
        # even the direct turn-and-glide cannot reach the target: longer multi-curve
        # paths cannot either, so the multi-curve tiers are skipped
        return
    yield from multi  # the paper's tiers end here (Sec. II.F, Fig. 8) ...
    if cfg.drop_zone_guesses:
        yield from energy_guesses(prob, margin)  # ... extra guesses before the fallback


class _Rejection(NamedTuple):
    """A first-pass attempt the downwind bound never touched (:func:`plan`, Notes)."""

    attempt: Attempt
    cap: int  # its evaluation cap
    stop_code: int  # NLopt's result code


@dataclasses.dataclass
class _TierRun:
    """The attempts of one pass over the tiers.

    ``record`` (None: not kept) collects the rejections that a second pass without the
    downwind bound would retrace point for point (:func:`plan`, Notes)."""

    record: dict | None
    attempts: list[Attempt] = dataclasses.field(default_factory=list)
    timed_out: bool = False

    def evaluations(self) -> int:
        """Optimiser evaluations of the attempts so far."""
        return sum(a.evaluations for a in self.attempts)

    def fly(self, prob: PlanningProblem, sequence, deadline: float,
            use_native: bool | None, replay: dict | None) -> Plan | None:
        """Run the attempts of ``sequence`` until one is accepted (its Bézier plan is
        returned), the evaluation budget or the time is spent, or the guesses run out
        (None).  An attempt found in ``replay`` is not run again: its record is reused."""
        cfg = prob.config
        for tier, nc, x0 in sequence:
            time_left = deadline - time.perf_counter()
            if time_left <= 0.0:
                self.timed_out = True
                return None
            budget = cfg.max_total_evals - self.evaluations()
            if budget < 10:
                return None
            cap = min(cfg.max_evals, budget)
            key = ((tier, nc, np.asarray(x0, dtype=float).tobytes())
                   if self.record is not None or replay else None)
            seen = replay.get(key) if replay else None
            if seen is not None and (seen.cap == cap or (
                    seen.cap < cap and seen.stop_code != nlopt.MAXEVAL_REACHED)):
                self.attempts.append(dataclasses.replace(seen.attempt, solve_time_s=0.0))
                continue  # the first pass's rejection, retraced point for point (Notes)
            att, ev, x = _attempt(prob, tier, nc, x0, time_left, cap, use_native)
            self.attempts.append(att)
            if (self.record is not None and not att.accepted and not att.timed_out
                    and not ev.bound_hit):
                self.record[key] = _Rejection(att, ev.cap, ev.stop_code)
            self.timed_out = self.timed_out or att.timed_out
            if att.accepted:
                return dataclasses.replace(_bezier_plan(prob, ev, x),
                                           reason=f"converged ({tier})")
        return None

    def finish(self, result: Plan, t_start: float, *, altitude_margin_m: float,
               timed_out: bool, reason: str | None = None) -> Plan:
        """``result`` with this run's attempts, evaluations and the call's solve time."""
        return dataclasses.replace(
            result, attempts=tuple(self.attempts), evaluations=self.evaluations(),
            altitude_margin_m=altitude_margin_m, timed_out=timed_out,
            solve_time_s=time.perf_counter() - t_start,
            reason=result.reason if reason is None else reason)


def _fallback(state: GuidanceState, prob: PlanningProblem, wind_ne,
              terrain: Heightfield | None, checks: _MarginChecks,
              fallback_if=None) -> tuple[Plan | None, str]:
    """The fallback when no Bézier plan was accepted, and why: the best-effort Dubins
    approach when no path via the FAP is left, the Dubins fallback for a negative Eq. 12
    margin (or, with ``fap_aware_fallback``, too low to fly via the FAP), else the
    circle.  ``(None, why)`` when ``fallback_if(kind, margin)`` declines it."""
    cfg, params = prob.config, prob.params
    margin = checks.margin()
    short_for_fap = False
    if margin >= 0.0 and cfg.fap_aware_fallback:
        # Eq. 12 glides straight to the target; a Bézier plan must reach the FAP and fly
        # the final approach into the wind: too low for that, circling only loses height
        fa_len = float(np.hypot(*(prob.target - prob.fap)))
        m_fap = altitude_margin(state, prob.fap, prob.wind, params)
        short_for_fap = m_fap - params.v_z_mps * fa_len / prob.final_speed_mps < 0.0
    def declined(kind: str) -> bool:
        return fallback_if is not None and not fallback_if(kind, margin)

    if checks.no_fap_route():
        if declined(PlanKind.DUBINS):
            return None, "declined"
        rule = "closest" if cfg.best_effort == "closest" else "into_wind"
        fb = (dubins_fallback(state, prob.target, wind_ne, params, cfg, terrain)
              if rule == "closest" else
              into_wind_fallback(state, prob.target, wind_ne, params, cfg, terrain))
        fb = dataclasses.replace(fb, extras={**fb.extras, "best_effort": rule,
                                             "fap_reach_t_max_s": checks.reach().t_max_s})
        aim = "land as close as possible" if rule == "closest" else "land short, into the wind"
        return fb, (f"no approach into the wind left: Eq. 12 margin {margin:.1f} m > 0, but "
                    f"no path reaches the FAP and flies the final approach (FAP-aware bound); "
                    f"best effort: {aim}")
    if margin < 0.0 or short_for_fap:
        if declined(PlanKind.DUBINS):
            return None, "declined"
        fb = dubins_fallback(state, prob.target, wind_ne, params, cfg, terrain)
        return fb, ("no Bézier path and negative altitude margin" if margin < 0.0 else
                    "no Bézier path; positive altitude margin but too low to fly via the FAP")
    if declined(PlanKind.CIRCLE):
        return None, "declined"
    return (circle_fallback(state, prob.target, wind_ne, params, cfg, terrain),
            "no Bézier path and positive altitude margin")
