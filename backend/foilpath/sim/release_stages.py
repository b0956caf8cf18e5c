"""The release phases of a flight from a release point (docs/release.md): the deployment
record, homing and energy management flown as heading holds on a slow MPC, the exit test
and the hand-off to terminal guidance (``sim.release`` has the guidance itself:
:class:`~foilpath.sim.release.ReleaseGuide`).

:class:`ReleaseStages` is the part of :class:`~foilpath.sim.closed_loop.Flight` that runs
them: a flight whose scenario starts from ``handoff`` never calls it.
"""

from __future__ import annotations

import math

from ..geometry.angles import unwrap_near
from ..guidance.plan import GuidanceState, Plan, PlanKind
from ..vehicle import sixdof as sd
from .glide_control import brake_commands
from .loop_state import Nav, low_pass, lp_gain, make_controller
from .release import PHASE_CODES, WIND_FILTER_S, HeadingHold, ReleaseGuide, release_step_multiple
from .results import EventKind, PhaseRecord, ReplanReason

__all__ = ["RELEASE_MPC_DT_S", "ReleaseStages"]

RELEASE_MPC_DT_S = 0.1
"""Update period of the MPC during the release phases (homing, energy management), s."""



class ReleaseStages:
    """The release stages of :class:`~foilpath.sim.closed_loop.Flight` (a mixin: it uses
    the flight's state, estimator, planner call and logs)."""

    def _phase(self, t: float, phase: str, reason: str, n: float, e: float, h: float) -> None:
        """The flight enters ``phase``: a PhaseRecord and, in a flight from a release
        point, an event of kind ``phase`` (a hand-off flight's event log is unchanged)."""
        self.phases.append(PhaseRecord(phase, float(t), float(h), float(n), float(e), reason))
        self.s.phase = PHASE_CODES[phase]
        if self.fs.release is not None:
            self._event(t, EventKind.PHASE, f"{phase}: {reason}")

    def _start_release(self, st0: GuidanceState, agl0: float, psi_nav: float) -> None:
        """A flight from the release point: the estimator's first sample at the open
        canopy, the deployment and first phase records (sim.release)."""
        fs, s, dep, rp = self.fs, self.s, self.deploy, self.fs.release
        t0 = s.t
        # the release phases step at step_multiple × dt_s (from the first sample on), at
        # most MAX_RELEASE_STEP_S
        self._step_size(release_step_multiple(fs.release_settings.step_multiple,
                                              self.dt_base))
        self.w_first = self.wind.sample(t0, self.h0, self.v_air_trim, self.dt,
                                        height_agl_m=agl0)
        self.est.update(t0, (self.w_first.w_n, self.w_first.w_e), self.dt)
        x = s.x
        if self.nav is not None or self.est.uses_navigation:
            v0 = sd.ned_velocity(x)
            sol = (self.nav.update(t0, st0.north_m, st0.east_m, self.h0, v0[0], v0[1],
                                   psi_nav) if self.nav is not None else None)
            if self.est.uses_navigation:
                self.est.observe(t0, (sol.v_north_mps, sol.v_east_mps) if sol
                                 else (v0[0], v0[1]),
                                 unwrap_near(sol.yaw_rad, psi_nav) if sol else psi_nav)
        w0 = self.est.estimate()
        s.wind_plan = [w0[0], w0[1]]
        s.wind_app = [w0[0], w0[1]]
        s.wind_lp, s.psi_nav = [w0[0], w0[1]], psi_nav
        self._phase(0.0, "deployment",
                    f"release at {rp.altitude_m:.0f} m, {rp.aircraft_speed_mps:.0f} m/s: "
                    f"forward throw {dep.forward_throw_m:.0f} m, height lost "
                    f"{dep.height_loss_m:.0f} m in {dep.time_s:g} s",
                    rp.north_m, rp.east_m, rp.altitude_m)
        forecast = fs.forecast_wind if fs.forecast_wind is not None else fs.mean_wind
        kin = fs.kinematics
        self.guide = ReleaseGuide(fs.release_settings, self.target, forecast, kin.v_ss_mps,
                                  kin.v_z_mps, fs.terrain)
        self.hold = HeadingHold(float(x[sd.X_PSI]))
        # the release phases fly slow heading holds: the same MPC at RELEASE_MPC_DT_S
        # (its command held in between), a fifth of the terminal loop's cost per step
        self.mpc_release = make_controller(fs.fit, max(self.dt_base, RELEASE_MPC_DT_S), self.g)
        self.mpc_release.reset()
        s.wind_slow = [w0[0], w0[1]]
        phase, why = self.guide.start(st0.north_m, st0.east_m, st0.altitude_m,
                                      (w0[0], w0[1]), t0)
        if phase == "terminal":
            self._step_size(1)
            p = self._solve(t0, st0, ReplanReason.INITIAL, None)
            self._handoff(t0, st0, p, why)
        else:
            self._phase(t0, phase, why, st0.north_m, st0.east_m, st0.altitude_m)

    def _step_size(self, multiple: int) -> None:
        """Loop steps of ``multiple`` × dt_s from now on (``ReleaseSettings.step_multiple``
        in the release phases, 1 in terminal guidance), and the low-pass gains for it."""
        self.step_base = int(multiple)
        self.dt = dt = self.dt_base * multiple
        g = self.g
        self.a_plan = lp_gain(dt, g.replanning.plan_wind_filter_s)
        self.a_app = lp_gain(dt, g.replanning.approach_wind_filter_s)
        self.a_lp = lp_gain(dt, g.tracking.crab_filter_s)
        self.a_ct = lp_gain(dt, g.tracking.cross_track_filter_s)
        self.a_slow = lp_gain(dt, WIND_FILTER_S)
        self.a_mean = lp_gain(dt, g.glide.homing_mean_filter_s)

    def _handoff(self, t: float, state: GuidanceState, plan: Plan, reason: str) -> None:
        """Terminal guidance takes over at ``t`` from ``state`` with ``plan`` (its initial
        plan, flown at once), as at a scenario's hand-off."""
        s = self.s
        s.handoff_altitude_m = state.altitude_m  # Eq. 14 scales d_max by the height over it
        self._commit(t, plan, ReplanReason.INITIAL)
        west = self.est.estimate()
        s.active = self._active(plan, t)
        s.bezier_planning_over = plan.kind == PlanKind.DUBINS
        s.planner_timed_out = s.planner_timed_out or bool(plan.timed_out)
        s.wind_lp = [west[0], west[1]]
        s.wind_mean = [west[0], west[1]]
        s.last_replan = s.last_plan_made = s.last_retry = t
        s.homing_check = t - 1.0
        if plan.kind in (PlanKind.CIRCLE, PlanKind.DUBINS):
            self._event(t, EventKind.FALLBACK_ENTRY, plan.kind)
        self._phase(t, "terminal", reason, state.north_m, state.east_m, state.altitude_m)

    def release_stage(self, nav: Nav) -> bool:
        """The release phases' guidance this step (homing, energy management; the exit
        test once a check period).  False once terminal guidance has taken over."""
        s, gd = self.s, self.guide
        west = self.est.estimate()
        low_pass(s.wind_lp, west, self.a_lp)
        low_pass(s.wind_slow, west, self.a_slow)
        w = (s.wind_lp[0], s.wind_lp[1])
        if gd.check_due(s.t):
            why = gd.update_mode(s.t, nav.north_m, nav.east_m, nav.altitude_m,
                                 (s.wind_slow[0], s.wind_slow[1]))
            if why is not None:
                self._phase(s.t, "homing", why, nav.north_m, nav.east_m, nav.altitude_m)
            why = gd.update_phase(nav.north_m, nav.east_m, nav.altitude_m, w)
            if why is not None:
                self._phase(s.t, gd.phase, why, nav.north_m, nav.east_m, nav.altitude_m)
            cfg = gd.cfg
            low = nav.height_m <= cfg.terrain_margin_m  # close to the ground under it
            if nav.altitude_m <= cfg.try_altitude_m or low:
                psi = math.atan2(math.sin(nav.yaw_rad), math.cos(nav.yaw_rad))
                st = GuidanceState(nav.north_m, nav.east_m, nav.altitude_m, psi)
                p = self._solve(s.t, st, ReplanReason.INITIAL, None)
                ok = (p.kind == PlanKind.BEZIER and p.altitude_margin_m > 0.0) or (
                    gd.high_wind and p.kind == PlanKind.DRIFT)
                if ok:
                    why = (f"the terminal planner returns a {p.kind} path"
                           + (f" ({p.n_curves} curves)" if p.n_curves else "")
                           + f" with margin {p.altitude_margin_m:.1f} m at "
                           f"{nav.altitude_m:.0f} m")
                elif nav.altitude_m <= cfg.decision_altitude_m:
                    ok = True
                    why = (f"decision altitude {cfg.decision_altitude_m:.0f} m reached "
                           f"({nav.altitude_m:.0f} m, {nav.height_m:.0f} m above the ground)")
                elif low:
                    ok = True
                    why = (f"{nav.height_m:.0f} m above the ground under the vehicle, within "
                           f"the terrain margin {cfg.terrain_margin_m:.0f} m")
                if ok:
                    self._handoff(s.t, st, p, why)
                    return False
        self.hold.yaw = gd.command(s.t, nav.north_m, nav.east_m, nav.altitude_m, w)
        return True

    def release_control(self, nav: Nav) -> float:
        """The MPC on the release guidance's yaw, no symmetric brake; the plant's inputs.
        Returns δ_a."""
        s = self.s
        da = self.mpc_release.command(s.t, nav.yaw_rad, nav.yaw_rate_rad_s, self.hold)
        s.cmd[0], s.cmd[1] = brake_commands(da, 0.0)
        self._actuate()
        return da

