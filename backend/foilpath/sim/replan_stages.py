"""The replanning stage of :class:`~foilpath.sim.closed_loop.Flight` (Fowler & Rogers 2014
Sec. II.D): the prediction to the replanning lead, the triggers (Eq. 14's tracking error,
the periodic refresh, the circle retry), the Dubins refresh and the return from the Dubins
fallback to a Bézier path.  A mixin: it uses the flight's state, estimator, planner call
and logs.
"""

from __future__ import annotations

import dataclasses
import math
import time

from ..guidance.fallback import altitude_margin, dubins_fallback, into_wind_fallback
from ..guidance.plan import GuidanceState, PlanKind
from ..guidance.planner import no_fallback
from .loop_state import Nav
from .reference import predict_state
from .results import EventKind, ReplanReason

__all__ = ["RESUME_MARGIN_M", "ReplanStages"]

RESUME_MARGIN_M = 2.0
"""``dubins_resume`` runs the Bézier planner only while the Eq. 12 margin is above
−this, m (a Bézier plan is accepted at most z_r = 0.6 m low, and its path via the FAP is
longer than Eq. 12's direct turn and glide)."""

FLOWN_BY_PERIODIC = (PlanKind.BEZIER, PlanKind.DRIFT)
"""Plan kinds refreshed by the periodic replan (and warm-started from)."""


class ReplanStages:
    """Stage 3 of :class:`~foilpath.sim.closed_loop.Flight` and its helpers (a mixin)."""

    def _predict(self, nav: Nav) -> GuidanceState:
        """The state ``replan_lead_s`` ahead that a replan starts from (one prediction
        for every replan and refresh: :func:`~foilpath.sim.reference.predict_state`): the
        exact arc (with the turn polar when the planner uses it) while a Bézier plan is
        flown; under the drift, Dubins and circle plans (planned with constant speed) the
        position moves on along the heading (measured: the drift approach in wind above
        the airspeed is sensitive to the difference)."""
        return predict_state(nav.north_m, nav.east_m, nav.altitude_m, nav.yaw_rad,
                             nav.yaw_rate_rad_s, self.est.estimate(), self.fs.kinematics,
                             self.g.replanning.replan_lead_s,
                             turn_dependent=self.fs.planner.turn_dependent_speed,
                             arc=self.s.active.kind == PlanKind.BEZIER)

    def _trigger(self, nav: Nav) -> ReplanReason | None:
        """The replanning policy: why a new plan is wanted now, if at all."""
        s, rp = self.s, self.g.replanning
        kind = s.active.kind
        if self.g.method == "baseline":
            return ReplanReason.PERIODIC if s.t - s.last_replan >= self.g.baseline_period_s \
                else None
        if kind == PlanKind.CIRCLE:
            if s.t - s.last_retry >= rp.circle_retry_s:
                s.last_retry = s.t
                return ReplanReason.CIRCLE_RETRY
            return None
        d_max = (nav.altitude_m / s.handoff_altitude_m) * rp.d_tol_m + rp.d_0_m  # Eq. 14
        # the minimum interval runs from the last plan made to be flown, not from the last
        # periodic attempt (attempts that keep the plan, every second, would otherwise
        # hold the Eq. 14 trigger off for good); a tracking-error replan that kept the
        # plan (keep_bezier) spaces the next one too
        since = s.t - max(s.last_plan_made, s.last_kept)
        if s.d_err > d_max and since >= rp.min_replan_interval_s:
            return ReplanReason.TRACKING_ERROR
        if (rp.replan_period_s > 0.0 and kind in FLOWN_BY_PERIODIC
                and s.t - s.last_replan >= rp.replan_period_s
                and s.t + rp.replan_lead_s < s.active.fap_time - rp.periodic_stop_before_fap_s):
            return ReplanReason.PERIODIC
        return None

    def _periodic_fallback_if(self, kind: str, margin_m: float) -> bool:
        """The planner's ``fallback_if`` for a periodic refresh: the fallbacks that
        :meth:`replan` would fly (a Dubins path with a negative Eq. 12 margin under
        ``periodic_fallback``); it keeps the plan being flown for the others."""
        return bool(self.g.replanning.periodic_fallback and kind == PlanKind.DUBINS
                    and margin_m < 0.0)

    def _refresh_dubins(self, pred: GuidanceState) -> None:
        """The Dubins path re-solved from the predicted state ``pred`` with the newest
        estimate."""
        s, fs = self.s, self.fs
        lead = self.g.replanning.replan_lead_s
        west = self.est.estimate()
        t_call = time.perf_counter()
        # a best-effort approach (reach_rule "fap") keeps its final-heading rule
        rule = s.active.plan.extras.get("best_effort")
        # the refresh keeps the turn being flown unless the other way is much shorter
        # (fallback.TURN_HYSTERESIS_RAD: a turn-around re-solved every second flips)
        turn = int(s.active.plan.extras.get("first_turn", 0))
        if rule == "into_wind":
            newp = into_wind_fallback(pred, self.target, (west[0], west[1]), fs.kinematics,
                                      fs.planner, fs.terrain, turn=turn)
        else:  # a landing on safe ground away from the target keeps its heading too
            newp = dubins_fallback(pred, self.target, (west[0], west[1]), fs.kinematics,
                                   fs.planner, fs.terrain, turn=turn,
                                   course_rad=s.active.plan.extras.get("terrain_course_rad"))
        newp = dataclasses.replace(
            newp, solve_time_s=time.perf_counter() - t_call, reason="Dubins refresh",
            extras={**newp.extras, "best_effort": rule} if rule else newp.extras)
        self.solve_times.append(newp.solve_time_s)
        s.last_replan = s.t
        if (rule == "into_wind" and "aim_point_ne" not in newp.extras
                and "aim_point_ne" in s.active.plan.extras):
            # the refresh found no into-wind approach with its final leg any more (low,
            # late): the path being flown still ends into the wind, so it is kept
            self._event(s.t, EventKind.KEPT_PLAN, f"{ReplanReason.DUBINS_REFRESH}: no "
                        "into-wind approach left; the Dubins path being flown is kept")
            return
        self._commit(s.t, newp, ReplanReason.DUBINS_REFRESH, s.d_err)
        s.pending = self._active(newp, s.t + lead)

    def _resume_bezier(self, pred: GuidanceState) -> bool:
        """``dubins_resume``: the Bézier planner from the predicted state ``pred`` while the
        Dubins path is flown; True when it found a Bézier plan, which is then committed
        (planning resumes: the plan is flown and replanned as any other Bézier plan)."""
        s = self.s
        if (altitude_margin(pred, self.target, self._plan_wind(), self.fs.kinematics)
                < -RESUME_MARGIN_M):
            # short of the target even on the direct turn and glide (Eq. 12): no Bézier
            # path via the FAP can be accepted, so the planner is not run
            return False
        # only a Bézier plan is used: the fallback is not computed (``fallback_if``)
        newp = self._solve(s.t, pred, ReplanReason.DUBINS_EXIT, None,
                           fallback_if=no_fallback)
        if newp is None or newp.kind != PlanKind.BEZIER:
            return False
        s.last_replan = s.last_plan_made = s.t
        self._commit(s.t, newp, ReplanReason.DUBINS_EXIT, s.d_err)
        self._event(s.t, EventKind.FALLBACK_EXIT, "Bézier path found")
        s.bezier_planning_over = False
        s.planner_timed_out = s.planner_timed_out or bool(newp.timed_out)
        s.pending = self._active(newp, s.t + self.g.replanning.replan_lead_s)
        return True

    def replan(self, nav: Nav) -> None:
        """Stage 3: switch to a pending plan that is due, d_err (Eq. 13), replanning."""
        s, rp = self.s, self.g.replanning
        if s.pending is not None and s.t >= s.pending.t0 - 1e-9:
            s.active, s.pending = s.pending, None
            self.mpc.reset()
        s.d_err = s.active.d_err(s.t, nav.north_m, nav.east_m, nav.altitude_m)
        if s.homing:
            return  # the homing law flies the rest (Flight._homing)
        high_enough = nav.height_m > rp.replan_min_altitude_m
        if (s.bezier_planning_over and rp.dubins_refresh and s.pending is None
                and s.active.kind == PlanKind.DUBINS
                and s.t - s.last_replan >= rp.replan_period_s and high_enough):
            pred = self._predict(nav)  # one prediction for the attempt and the refresh
            if not (rp.dubins_resume and self._resume_bezier(pred)):
                self._refresh_dubins(pred)
        if s.bezier_planning_over or s.pending is not None or not high_enough:
            return
        reason = self._trigger(nav)
        if reason is None:
            return
        kind = s.active.kind
        pred = self._predict(nav)
        prev = s.active.plan if kind in FLOWN_BY_PERIODIC else None
        # a periodic refresh is quick (warm start and one guess) unless the wind regime
        # changed under a drift plan: the estimate fell below V_ss, so the approach must
        # be planned afresh (Sec. II.E's rule is the estimate against V_ss)
        west = self.est.estimate()
        regime_changed = (kind == PlanKind.DRIFT
                          and math.hypot(west[0], west[1]) < self.fs.kinematics.v_ss_mps)
        stale = s.t - s.last_plan_made >= rp.full_refresh_after_s
        quick = reason == ReplanReason.PERIODIC and not regime_changed and not stale
        # a full periodic refresh flies no fallback but a Dubins one short of the target
        # (periodic_fallback; the test below): the others are not computed
        keep = (self._periodic_fallback_if
                if reason == ReplanReason.PERIODIC and not regime_changed else None)
        # a periodic refresh that keeps a Bézier plan when it finds none runs the tiers
        # alone; one made while circling searches on (the seeds, other final approaches)
        newp = self._solve(s.t, pred, reason, prev, quick=quick, fallback_if=keep,
                           extra_searches=keep is None or kind != PlanKind.BEZIER)
        s.last_replan = s.t
        if newp is None or (reason == ReplanReason.PERIODIC and not regime_changed
                            and newp.kind not in FLOWN_BY_PERIODIC
                            and not (rp.periodic_fallback
                                     and newp.kind == PlanKind.DUBINS
                                     and newp.altitude_margin_m < 0.0)):
            # a periodic refresh found nothing better: keep flying the plan
            self._event(s.t, EventKind.PERIODIC_REPLAN, "kept the current plan")
            return
        if (reason == ReplanReason.PERIODIC and kind == PlanKind.BEZIER
                and newp.kind == PlanKind.DRIFT and math.hypot(west[0], west[1])
                < rp.drift_switch_ratio * self.fs.kinematics.v_ss_mps):
            self._event(s.t, EventKind.PERIODIC_REPLAN, "kept the current plan (wind "
                        f"estimate {math.hypot(west[0], west[1]):.2f} m/s, below "
                        f"{rp.drift_switch_ratio:g} V_ss for the drift approach)")
            return
        if reason == ReplanReason.CIRCLE_RETRY and newp.kind == PlanKind.CIRCLE:
            self._event(s.t, EventKind.CIRCLE_RETRY, "no Bézier path yet")  # circle kept
            return
        if rp.keep_bezier and kind == PlanKind.BEZIER and newp.kind != PlanKind.BEZIER:
            # Sec. II.D: "if a previous valid path exists, it may be kept"
            s.last_kept = s.t
            self._event(s.t, EventKind.KEPT_PLAN, f"{reason}: replan gave {newp.kind}; "
                        "the Bézier plan being flown is kept")
            return
        self._commit(s.t, newp, reason, s.d_err)
        s.last_plan_made = s.t
        s.planner_timed_out = s.planner_timed_out or bool(newp.timed_out)
        if kind == PlanKind.CIRCLE and newp.kind == PlanKind.BEZIER:
            self._event(s.t, EventKind.FALLBACK_EXIT, "Bézier path found")
        elif newp.kind in (PlanKind.CIRCLE, PlanKind.DUBINS) and kind != newp.kind:
            self._event(s.t, EventKind.FALLBACK_ENTRY, newp.kind)
        if newp.kind == PlanKind.DUBINS:
            s.bezier_planning_over = True
        if newp.kind == PlanKind.CIRCLE:
            s.last_retry = s.t
        s.pending = self._active(newp, s.t + rp.replan_lead_s)
