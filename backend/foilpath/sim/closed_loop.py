"""Closed-loop flight: 6DOF plant, MPC inner loop, winds, guidance with replanning.

Fowler & Rogers (2014) Sec. II.D and III: the initial plan is made at hand-off; every
step the tracking error d_err (Eq. 13) is compared with d_max = (z/z0) d_tol + d_0
(Eq. 14) and, when exceeded, a new plan is made from the state predicted ``replan_lead_s``
ahead, warm-started from the plan being flown (Eq. 15), and takes over after that lead
(planning latency).  Fallbacks are flown as planned: the circle with a Bézier retry every
``circle_retry_s``, the Dubins path to the ground.  The guidance only ever sees the
estimated wind.  The flight ends at ground contact with the terrain.

:class:`Flight` is the loop as a named sequence of stages over one state record
(:class:`LoopState`), one call of :meth:`Flight.step` per simulation step Δt (0.02 s by
default):

1. :meth:`~Flight.contact` — ground contact against the heightfield (terminal event);
2. :meth:`~Flight.sense` — true wind at the vehicle (mean profile + gusts), estimator,
   navigation sensors;
3. :meth:`~Flight.replan` — plan switching, d_err, the replanning policy (Eq. 14,
   periodic, circle retry, Dubins refresh); then, in a strong wind, the hand-over to the
   homing approach (``GlideSettings.homing_wind_ratio``, :mod:`foilpath.guidance.homing`),
   after which the homing law sets the yaw and both brakes and no more plans are made;
4. :meth:`~Flight.reference` — cross-track correction and crab compensation of the
   desired yaw;
5. :meth:`~Flight.control` — MPC (Eqs. 16-20) → asymmetric brake δ_a, flare → brake
   commands → rate/range-limited actuators;
6. :meth:`~Flight.record` — histories at the output rate;
7. :meth:`~Flight.advance` — one RK4 step of the 6DOF plant.

A flight from a release point (``FlightSetup.release``; :mod:`foilpath.sim.release`,
docs/release.md) starts after the canopy's opening (closed form) with no plan: until the
hand-off, stages 3-5 are :meth:`~Flight.release_stage` (homing, energy management, the
exit test once a second) and :meth:`~Flight.release_control` (the MPC on the release
guidance's yaw at 10 Hz, brakes off); the hand-off makes the terminal phase's initial
plan (:meth:`~Flight._handoff`) and the stages above take over.  A flight from a hand-off
runs exactly as before.

A caller can drive it (:meth:`Flight.updates` yields the new plans, events and history
samples every so many steps, and stops between two steps when the caller stops
iterating); :func:`simulate` runs it to the end and returns the
:class:`~foilpath.sim.results.SimulationResult`.

All randomness comes from generators spawned from ``FlightSetup.seed``: same setup →
bit-identical result (wall-clock fields aside).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Iterator

import numpy as np

from ..environment.estimator import make_estimator
from ..environment.gusts import along_wind_sigma_mps, along_wind_time_s, expected_mean_wind
from ..environment.sensors import NavSensors, SensorConfig
from ..environment.terrain import bilinear_height
from ..environment.wind import WindField
from ..geometry.angles import unwrap_near
from ..guidance.fallback import TERRAIN_STRIKE_HEIGHT_M as _STRIKE_HEIGHT_M
from ..guidance.homing import (
    HomingCommand,
    glide_landing_height,
    homing_command,
    terrain_is_low,
)
from ..guidance.plan import GuidanceState, Plan, PlanKind
from ..guidance.planner import plan as bezier_plan
from ..guidance.planner import warmup
from ..vehicle import sixdof as sd
from ..vehicle.reference import (
    initial_state,
)
from .glide_control import (
    brake_commands,
    brake_polar,
    energy_brake,
    glide_brake,
    turn_sideslip,
    vehicle_trim,
)
from .homing_handover import handover_plan, handover_wanted
from .loop_state import (
    FlightSetup,
    FlightUpdate,
    LoopState,
    Nav,
    low_pass,
    lp_gain,
    make_controller,
)
from .reference import ActivePlan
from .release import deployment
from .release_stages import ReleaseStages
from .replan_stages import ReplanStages
from .results import (
    CALM_WIND_MPS,
    HISTORY_FIELDS,
    INTO_WIND_TOLERANCE_DEG,
    SENSED_HISTORY_FIELDS,
    Event,
    EventKind,
    PhaseRecord,
    PlanRecord,
    ReplanReason,
    SimulationResult,
    landing_heading_rel_wind_deg,
    landing_wind,
    predicted_miss_text,
)
from .settings import GuidanceSettings

__all__ = ["TERRAIN_STRIKE_HEIGHT_M", "Flight", "FlightSetup", "FlightUpdate",
           "GuidanceSettings", "LoopState", "initial_plan", "simulate"]

TERRAIN_STRIKE_HEIGHT_M = _STRIKE_HEIGHT_M
"""Ground contact where the terrain is this much above the target's ground is a strike, m
(the Dubins fallback avoids such ground: ``guidance.fallback.terrain_safe_glide``)."""
_U_DS, _U_DA, _U_WN, _U_WE, _U_WD = sd.U_DS, sd.U_DA, sd.U_WN, sd.U_WE, sd.U_WD



class Flight(ReplanStages, ReleaseStages):
    """One closed-loop drop, stepped (module docstring for the stages).

    Parameters
    ----------
    setup : FlightSetup
        Or any object with a ``flight`` attribute holding one (``scenario.ScenarioSetup``).

    Notes
    -----
    Construction makes the initial plan at hand-off.  :meth:`step` advances one Δt and
    returns False once the flight has ended; :meth:`run` steps to the end;
    :meth:`result` assembles the :class:`SimulationResult` of an ended flight.
    """

    def __init__(self, setup):
        fs: FlightSetup = setup.flight if hasattr(setup, "flight") else setup
        self.fs = fs
        self.wall0 = time.perf_counter()
        warmup()
        self.dt = self.dt_base = self.dt_prev = fs.dt_s
        self.step_base = 1  # base steps (dt_s) per loop step: 1 but in the release phases
        self.g = fs.guidance
        ss = np.random.SeedSequence(fs.seed)
        rng_gust, rng_est = (np.random.default_rng(s) for s in ss.spawn(2))
        self.wind = WindField.create(fs.mean_wind, fs.gusts, rng=rng_gust)
        # sensors: a third child of the seed (the gust and estimator streams are unchanged)
        sens = fs.sensors if fs.sensors is not None else SensorConfig()
        self.est = make_estimator(fs.estimator, rng_est, airspeed_mps=fs.kinematics.v_ss_mps,
                                  sensors=sens)
        self.est_nav = bool(self.est.uses_navigation)  # fixed per estimator
        self.nav = (NavSensors(sens, [np.random.default_rng(c) for c in ss.spawn(1)[0].spawn(3)])
                    if sens.enabled else None)
        tr, self.p_arr = vehicle_trim(fs.vehicle)
        self.v_air_trim = float(tr.airspeed_mps)  # sets the Dryden time scales
        self.target = np.asarray(fs.target_ne, dtype=float)
        # above V_ss in declared turbulence a flight from a hand-off plans by ReplanSettings.
        # turbulent_high_wind_mode (Sec. II.E by default; issue 32 §3; not measured on
        # flights from a release point, which keep the planner's mode)
        self.planner_cfg = fs.planner
        mode = self.g.replanning.turbulent_high_wind_mode
        if (mode != "planner" and mode != fs.planner.high_wind_mode and fs.release is None
                and along_wind_sigma_mps(fs.gusts, fs.state.altitude_m) > 0.0):
            self.planner_cfg = dataclasses.replace(fs.planner, high_wind_mode=mode)
        # a periodic refresh of a Bézier plan keeps it when it finds none: it runs the
        # tiers alone, not the searches after them (PlannerConfig.dubins_seeds, fap_adapt:
        # in the near-ground refreshes of bench-release's flights they add 71 % to the
        # COBYLA evaluations and find nothing; docs/benchmarks.md)
        self.refresh_cfg = (dataclasses.replace(self.planner_cfg, dubins_seeds=False,
                                                fap_adapt=False)
                            if self.planner_cfg.dubins_seeds or self.planner_cfg.fap_adapt
                            else self.planner_cfg)
        self.hf_args = fs.terrain.kernel_args
        st0 = fs.state
        self.phases: list[PhaseRecord] = []
        self.guide = self.deploy = None
        t_start = 0.0
        if fs.release is not None:
            # a drop from the release point: the opening in closed form (sim.release)
            dep = deployment(fs.release, self.v_air_trim, fs.mean_wind, fs.release_settings)
            self.deploy = dep
            st0 = GuidanceState(dep.north_m, dep.east_m, dep.altitude_m,
                                math.atan2(math.sin(dep.heading_rad), math.cos(dep.heading_rad)))
            t_start = dep.time_s
        self.h0 = st0.altitude_m
        w0 = self.wind.mean_at(self.h0)
        x = initial_state(fs.vehicle, st0.north_m, st0.east_m, self.h0, st0.heading_rad,
                          (w0[0], w0[1], 0.0), trimmed=tr)
        # every mutable part of the flight; the plan flown is set once the initial plan is
        self.s = s = LoopState(t=t_start, k=0, x=x, x_prev=x, active=None,
                               handoff_altitude_m=self.h0)
        self.mpc = make_controller(fs.fit, self.dt, self.g)
        self.mpc.reset()
        self.events: list[Event] = []
        self.records: list[PlanRecord] = []
        self.solve_times: list[float] = []
        self.hist = {k: [] for k in HISTORY_FIELDS
                     + (SENSED_HISTORY_FIELDS if self.nav else ())}
        self._hist_lists = None  # record(): the history lists in HISTORY_FIELDS order
        self.n_max = int(math.ceil(fs.max_time_s / self.dt))
        self.polar = brake_polar(fs.vehicle) if self.g.glide.control else None
        # a heading-aided estimator subtracts the identified air velocity (speed, sideslip)
        self.sideslip = turn_sideslip(fs.vehicle) if self.est.uses_airspeed else None
        self.flat_terrain = not np.any(fs.terrain.heights_m)  # a DEM of zeros (paper-flat)
        # no ground high enough for a strike: the homing law needs no terrain check
        self.low_terrain = terrain_is_low(fs.terrain)

        g0 = bilinear_height(*self.hf_args, st0.north_m, st0.east_m)
        agl0 = self.h0 - (0.0 if math.isnan(g0) else g0)
        if fs.release is not None:
            self._start_release(st0, agl0, psi_nav=float(x[sd.X_PSI]))
            return
        warm = (float(getattr(self.est, "window_s", 0.0))
                if fs.estimator_warm_start and not self.est.uses_navigation else 0.0)
        for k in range(-int(round(warm / self.dt)), 0):
            # before the hand-off: the estimator averages the wind over its window
            w = self.wind.sample(k * self.dt, self.h0, self.v_air_trim, self.dt,
                                 height_agl_m=agl0)
            self.est.update(k * self.dt, (w.w_n, w.w_e), self.dt)
        # the initial plan at hand-off: the estimator has seen the wind (at least) once
        self.w_first = self.wind.sample(0.0, self.h0, self.v_air_trim, self.dt,
                                        height_agl_m=agl0)
        self.est.update(0.0, (self.w_first.w_n, self.w_first.w_e), self.dt)
        psi_nav = float(x[sd.X_PSI])  # the hand-off heading is known (unwrapping reference)
        if self.nav is not None or self.est.uses_navigation:
            v0 = sd.ned_velocity(x)
            sol = (self.nav.update(0.0, st0.north_m, st0.east_m, self.h0, v0[0], v0[1],
                                   psi_nav) if self.nav is not None else None)
            if self.est.uses_navigation:
                self.est.observe(0.0, (sol.v_north_mps, sol.v_east_mps) if sol
                                 else (v0[0], v0[1]),
                                 unwrap_near(sol.yaw_rad, psi_nav) if sol else psi_nav)
        self.a_plan = lp_gain(self.dt, self.g.replanning.plan_wind_filter_s)
        self.a_app = lp_gain(self.dt, self.g.replanning.approach_wind_filter_s)
        w0 = self.est.estimate()
        s.wind_plan = [w0[0], w0[1]]
        s.wind_app = [w0[0], w0[1]]
        first = self._solve(0.0, st0, ReplanReason.INITIAL, None)
        self._commit(0.0, first, ReplanReason.INITIAL)
        west = self.est.estimate()
        s.active = self._active(first, 0.0)
        s.bezier_planning_over = first.kind == PlanKind.DUBINS
        s.planner_timed_out = bool(first.timed_out)
        s.wind_lp, s.psi_nav = [west[0], west[1]], psi_nav
        s.wind_mean = [west[0], west[1]]
        if first.kind in (PlanKind.CIRCLE, PlanKind.DUBINS):
            self._event(0.0, EventKind.FALLBACK_ENTRY, first.kind)
        self.a_lp = lp_gain(self.dt, self.g.tracking.crab_filter_s)
        self.a_ct = lp_gain(self.dt, self.g.tracking.cross_track_filter_s)
        self.a_mean = lp_gain(self.dt, self.g.glide.homing_mean_filter_s)
        self._phase(0.0, "terminal", "hand-off to terminal guidance", st0.north_m,
                    st0.east_m, st0.altitude_m)

    # ----------------------------------------------------------------- logging
    def _event(self, t: float, kind: EventKind, detail: str = "") -> None:
        self.events.append(Event(t, kind, detail))

    def _active(self, plan: Plan, t0: float) -> ActivePlan:
        return ActivePlan(plan, t0, self.dt_base,
                          cross_limit=self.g.tracking.crab_cross_limit)

    def _plan_wind(self) -> tuple[float, float]:
        """The planning wind: the newest estimate, low-passed when ``plan_wind_filter_s``
        > 0, m/s."""
        if self.g.replanning.plan_wind_filter_s > 0.0:
            return (self.s.wind_plan[0], self.s.wind_plan[1])
        west = self.est.estimate()
        return (west[0], west[1])

    def _solve(self, t_now: float, state: GuidanceState, reason: ReplanReason,
               previous: Plan | None, quick: bool = False,
               fallback_if=None, extra_searches: bool = True) -> Plan | None:
        """A plan from ``state`` in the planning wind (the newest estimate, low-passed
        when ``plan_wind_filter_s`` > 0; not yet logged); None when a quick periodic
        refresh found nothing better than the plan being flown, or the Bézier planner
        found no plan and ``fallback_if`` declined its fallback (``plan``'s argument).
        ``extra_searches`` False: the planner without the searches after its tiers
        (:attr:`refresh_cfg`)."""
        fs = self.fs
        w_plan = self._plan_wind()
        if self.g.method == "baseline":
            from ..guidance.baseline import plan_baseline
            p = plan_baseline(state, self.target, w_plan, fs.kinematics, fs.planner,
                              fs.terrain)
        else:
            t_call = time.perf_counter()
            kin = fs.kinematics
            app = (tuple(self.s.wind_app) if self.a_app < 1.0 else None)
            # the energy reserve: the Bézier plan arrives that much high, for the glide
            # control to spend on the final approach (GlideSettings)
            reserve = (self.g.glide.reserve_height_m(kin.v_ss_mps, kin.v_z_mps,
                                                     math.hypot(*w_plan))
                       if self.polar is not None else 0.0)
            cfg = self.planner_cfg if extra_searches else self.refresh_cfg
            p = bezier_plan(state, self.target, w_plan, kin, cfg, fs.terrain,
                            previous=previous, quick=quick, approach_wind_ne=app,
                            reserve_m=reserve, fallback_if=fallback_if)
            if p is None:
                self.solve_times.append(time.perf_counter() - t_call)
                return None
        self.solve_times.append(p.solve_time_s)
        return p

    def _commit(self, t_now: float, p: Plan, reason: ReplanReason,
                d_err: float = math.nan) -> None:
        """Log a plan that will be flown (it takes over after the replanning lead)."""
        active_from = t_now if reason in (ReplanReason.INITIAL, ReplanReason.HOMING) else (
            t_now + self.g.replanning.replan_lead_s)
        self.records.append(PlanRecord(t_now, reason, p, d_err, active_from_s=active_from))
        if reason == ReplanReason.DUBINS_REFRESH:
            detail = f"{reason}: {predicted_miss_text(p)}"
        else:
            detail = (f"{reason}: {p.kind}{'' if not p.n_curves else f' ({p.n_curves} curves)'}"
                      f", {predicted_miss_text(p)}, {p.reason}")
        self._event(t_now, EventKind.PLAN, detail)

    # ----------------------------------------------------------------- stages
    def contact(self) -> tuple | None:
        """Stage 1: the true (n, e, h, ground) now, or None after ground contact (the
        contact is interpolated between the previous and this step)."""
        s = self.s
        x = s.x
        n_, e_, h_ = x[sd.X_N], x[sd.X_E], -x[sd.X_D]
        ground = bilinear_height(*self.hf_args, n_, e_)
        if math.isnan(ground):
            if not self.events or self.events[-1].kind != EventKind.OFF_GRID:
                self._event(s.t, EventKind.OFF_GRID,
                            "left the terrain grid; ground taken as the target's level")
            ground = 0.0
        if h_ <= ground:
            gp = s.ground_prev
            a_prev = -s.x_prev[sd.X_D] - gp if not math.isnan(gp) else 0.0
            a_now = h_ - ground
            f = a_prev / (a_prev - a_now) if a_prev > a_now and a_prev > 0 else 1.0
            xi = s.x_prev + f * (x - s.x_prev)
            s.impact = (s.t - (1.0 - f) * self.dt_prev, xi,
                        gp + f * (ground - gp) if not math.isnan(gp) else ground)
            self._finish(EventKind.GROUND_CONTACT, s.impact[0],
                         f"terrain {s.impact[2]:.1f} m above target ground")
            return None
        return n_, e_, h_, ground

    def sense(self, truth: tuple) -> Nav:
        """Stage 2: wind at the vehicle, estimator update, navigation sensors."""
        s, x = self.s, self.s.x
        n_, e_, h_, ground = truth
        if s.k == 0:
            w = self.w_first  # sampled for the initial plan
        else:
            t, dt, est = s.t, self.dt, self.est
            w = self.wind.sample(t, h_, self.v_air_trim, dt, height_agl_m=h_ - ground)
            est.update(t, (w.w_n, w.w_e), dt)
            if self.a_plan < 1.0:
                low_pass(s.wind_plan, est.estimate(), self.a_plan)
            if self.a_app < 1.0:
                low_pass(s.wind_app, est.estimate(), self.a_app)
        s.wind = w
        v_nav = vel = None
        if self.nav is not None or self.est_nav:
            vel = sd.ned_velocity_tuple(x)  # floats, bit-identical to ned_velocity's
            if self.nav is not None:
                sol = self.nav.update(s.t, n_, e_, h_, vel[0], vel[1], x[sd.X_PSI])
                n_, e_, h_ = sol.north_m, sol.east_m, sol.altitude_m
                s.psi_nav = unwrap_near(sol.yaw_rad, s.psi_nav)
                v_nav = (sol.v_north_mps, sol.v_east_mps)
                ground = bilinear_height(*self.hf_args, n_, e_)
                if math.isnan(ground):
                    ground = 0.0
            else:
                s.psi_nav = x[sd.X_PSI]
                v_nav = (vel[0], vel[1])
        else:
            s.psi_nav = x[sd.X_PSI]
        phi, theta = x[sd.X_PHI], x[sd.X_THETA]
        r_yaw = (x[sd.X_Q] * math.sin(phi) + x[sd.X_R] * math.cos(phi)) / math.cos(theta)
        # the identified airspeed and sideslip only for a sample the estimator takes
        if v_nav is not None and self.est_nav and self.est.accepts_sample(s.t):
            if self.sideslip is not None:
                self.est.observe(s.t, v_nav, s.psi_nav, self._identified_airspeed(r_yaw),
                                 self._identified_sideslip(r_yaw))
            else:
                self.est.observe(s.t, v_nav, s.psi_nav)
        return Nav(n_, e_, h_, s.psi_nav, r_yaw, ground, v_nav,
                   None if vel is None else (vel[0], vel[1]))

    def _identified_airspeed(self, yaw_rate_rad_s: float) -> float:
        """The horizontal airspeed the identified polars give now, m/s (what a
        heading-aided wind estimator subtracts): the planner's turn polar V_h(ψ̇) at the
        gyro's yaw rate, scaled by the brake polar's V_h(δ_s) / V_h(|δ_a|/2) when the
        glide control's polar is known (δ_s the mean of the brakes flown, δ_a their
        difference).  The turn polar is identified from turns flown with one brake down
        (``vehicle.identify``: δ_s = |δ_a|/2), so it already holds that much symmetric
        brake; only the brake beyond it slows the canopy further (two brakes equal: the
        straight-flight brake polar; one brake alone: the turn polar alone)."""
        kin = self.fs.kinematics
        v = kin.turn_horizontal_speed(yaw_rate_rad_s)
        if self.polar is not None:
            b_l, b_r = self.s.brakes[0], self.s.brakes[1]
            ds = 0.5 * (b_l + b_r)
            in_turn = 0.5 * abs(b_r - b_l)
            if ds > in_turn:
                ds_, vh_, _ = self.polar
                v *= float(np.interp(ds, ds_, vh_)) / float(np.interp(in_turn, ds_, vh_))
        return v

    def _identified_sideslip(self, yaw_rate_rad_s: float) -> float:
        """The steady-turn sideslip β(ψ̇) of the plant at the gyro's yaw rate
        (:func:`~foilpath.sim.glide_control.turn_sideslip`, mirrored for left turns), rad."""
        r_, b_ = self.sideslip
        b = float(np.interp(abs(yaw_rate_rad_s), r_, b_))
        return b if yaw_rate_rad_s >= 0.0 else -b

    def reference(self, nav: Nav) -> None:
        """Stage 4: the cross-track correction and the crab's wind on the active plan."""
        s, tk = self.s, self.g.tracking
        a = s.active
        if tk.cross_track_lookahead_m > 0.0:
            ct, vg = a.cross_track(s.t, nav.north_m, nav.east_m)
            look = max(tk.cross_track_lookahead_m, tk.cross_track_lookahead_s * vg)
            corr = -math.atan(ct / look)
            corr = max(-tk.cross_track_max_rad, min(tk.cross_track_max_rad, corr))
            # low-passed: each new plan starts at a *predicted* position, so the error
            # jumps by a metre or two at every switch; unfiltered, those steps ring the
            # roll-yaw mode at the replanning rate
            s.ct_lp += self.a_ct * (corr - s.ct_lp)
            a.corr = s.ct_lp
        if tk.crab_compensation:
            wlp = s.wind_lp
            low_pass(wlp, self.est.estimate(), self.a_lp)
            w_n, w_e = wlp[0], wlp[1]
            a.wind_now = (w_n, w_e)
            # facing into the (crab-filtered) estimate near the ground: on a Bézier final
            # approach in a light wind, or on the Dubins path within a cap
            w_mag = math.hypot(w_n, w_e)
            into = math.atan2(-w_e, -w_n) if w_mag >= CALM_WIND_MPS else None
            if (tk.align_height_m > 0.0 and nav.height_m < tk.align_height_m
                    and a.final_dir is not None and s.t >= a.fap_time):
                a.align_yaw = into if w_mag <= tk.align_max_wind_mps else None
            elif (tk.align_dubins_height_m > 0.0 and nav.height_m < tk.align_dubins_height_m
                  and a.plan.kind == PlanKind.DUBINS):
                a.align_yaw = into
                a.align_off = math.radians(tk.align_dubins_max_off_deg)
            a.v_air = self.fs.kinematics.v_ss_mps
            if self.polar is not None and s.glide_ds > 0.0:
                # under the glide brake the vehicle flies slower: the crab for its airspeed
                ds_, vh_, _ = self.polar
                a.v_air = float(np.interp(s.glide_ds, ds_, vh_))
        gl = self.g.glide
        if gl.homing_gust_reversion:
            low_pass(s.wind_mean, self.est.estimate(), self.a_mean)
        if s.homing:
            # the homing law sets the yaw and both brakes (GlideSettings.homing_wind_ratio)
            cmd = self._homing(nav)
            s.active.align_yaw, s.homing_ds = cmd.heading_rad, cmd.brake
            s.active.align_off = 0.0

    def control(self, nav: Nav) -> float:
        """Stage 5: MPC → δ_a, the flare, actuators; the plant's inputs.  Returns δ_a."""
        s, fl = self.s, self.g.flare
        da = self.mpc.command(s.t, nav.yaw_rad, nav.yaw_rate_rad_s, s.active)
        cmd = s.cmd
        ds = 0.0
        if self.polar is not None:
            ds = s.homing_ds if s.homing else self._glide(nav)
            if self.g.glide.steering_priority:
                ds = min(ds, max(1.0 - abs(da), 0.0))
            s.glide_ds = ds
        cmd[0], cmd[1] = brake_commands(da, ds)
        if fl.height_m > 0.0 and (s.t_flare is not None or nav.height_m <= fl.height_m):
            if s.t_flare is None:
                s.t_flare = s.t
                self._event(s.t, EventKind.FLARE, f"{nav.height_m:.1f} m above the ground "
                            f"(sensed): both brakes +{fl.brake:g}")
                self._phase(s.t, "flare", f"flare height {fl.height_m:g} m reached "
                            f"({nav.height_m:.1f} m sensed)", nav.north_m, nav.east_m,
                            nav.altitude_m)
            cmd[0] = min(1.0, cmd[0] + fl.brake)
            cmd[1] = min(1.0, cmd[1] + fl.brake)
        self._actuate()
        return da

    def _actuate(self) -> None:
        """The rate/range-limited actuators on this step's brake commands; the plant's
        inputs (brakes, true wind)."""
        s = self.s
        s.brakes = b = sd.actuator_step(s.brakes, s.cmd, self.dt, sd.ACTUATOR_RATE_MAX)
        u, w = s.u, s.wind
        bl, br = b[0], b[1]
        u[_U_DS] = 0.5 * (bl + br)
        u[_U_DA] = br - bl
        u[_U_WN] = w.w_n
        u[_U_WE] = w.w_e
        u[_U_WD] = -w.w_up

    def _glide(self, nav: Nav) -> float:
        """Both brakes on a Bézier plan (``GlideSettings``): the energy brake before its FAP,
        the glide-slope control on its final approach."""
        s, a, gl = self.s, self.s.active, self.g.glide
        if a.final_dir is None:
            return 0.0
        if s.t < a.fap_time:
            if gl.energy_gain_per_m <= 0.0:
                return 0.0
            dz = a.height_above_nearest(s.t, nav.north_m, nav.east_m, nav.altitude_m)
            return energy_brake(dz, gl.energy_gain_per_m, gl.energy_deadband_m,
                                gl.energy_max_brake)
        u = a.final_dir
        dist = ((self.target[0] - nav.north_m) * u[0] + (self.target[1] - nav.east_m) * u[1])
        w = self.est.estimate()
        ds = glide_brake(dist, nav.altitude_m, w[0] * u[0] + w[1] * u[1],
                         -w[0] * u[1] + w[1] * u[0], self.polar, self.g.glide.max_brake)
        if s.t_glide is None:
            s.t_glide = s.t
            self._event(s.t, EventKind.GLIDE_CONTROL, f"final approach: {dist:.1f} m to go "
                        f"from {nav.altitude_m:.1f} m (sensed), both brakes +{ds:.2f}")
        return ds

    def _homing_check(self, nav: Nav) -> None:
        """Hand over to the homing approach (``GlideSettings.homing_wind_ratio``;
        :func:`~foilpath.guidance.homing.homing_reachable`), checked once a second: in a
        wind estimate of at least that many V_ss, from the state after the turn onto the
        law's heading, with the target in reach and the height spendable by the brakes."""
        s, gl = self.s, self.g.glide
        if s.t - s.homing_check < 1.0 - 1e-9:
            return
        s.homing_check = s.t
        w = self._homing_wind()
        kin = self.fs.kinematics
        if not handover_wanted(w, nav.height_m, gl, kin.v_ss_mps):
            return
        cmd = self._homing(nav)
        w = self._homing_law_wind(nav)
        p = handover_plan(nav, cmd.heading_rad, self.target, w, self.polar, gl, kin,
                          self.fs.terrain, self.fs.planner.clearance_buffer_m,
                          self.flat_terrain)
        if p is None:
            return
        self.solve_times.append(p.solve_time_s)
        s.homing = True
        s.bezier_planning_over = True
        s.pending = None
        self._commit(s.t, p, ReplanReason.HOMING, s.d_err)
        s.active = self._active(p, s.t)  # at once: the law acts from this step on

    def _homing_wind(self) -> tuple:
        """The wind the homing approach flies in: the crab-filtered estimate
        (``TrackingSettings.crab_filter_s``), or the estimate without crab compensation."""
        if self.g.tracking.crab_compensation:
            return (self.s.wind_lp[0], self.s.wind_lp[1])
        w = self.est.estimate()
        return (w[0], w[1])

    def _homing_law_wind(self, nav: Nav) -> tuple:
        """The wind the homing law and its hand-over test fly in: :meth:`_homing_wind`,
        strengthened along its direction by ``GlideSettings.homing_gust_reserve`` σ
        × (1 − ``homing_gust_release_m`` / h)⁺ (h the sensed height above the ground) in a
        wind of at least ``homing_gust_wind_ratio`` V_ss; σ combines the gust model's
        along-wind σ_u at the sensed height (``environment.gusts.along_wind_sigma_mps``)
        with the estimate's along-wind σ (the estimator's covariance, when it has one),
        m/s."""
        w = self._homing_wind()
        gl = self.g.glide
        k = gl.homing_gust_reserve
        wm = math.hypot(w[0], w[1])
        strong = wm >= max(gl.homing_gust_wind_ratio * self.fs.kinematics.v_ss_mps, 1e-6)
        if gl.homing_gust_reversion and strong and self.fs.gusts is not None:
            w = self._expected_wind(w, nav.height_m)
            wm = math.hypot(w[0], w[1])
        if k <= 0.0 or not strong or wm < 1e-6:
            return w
        un, ue = w[0] / wm, w[1] / wm
        var = along_wind_sigma_mps(self.fs.gusts, nav.height_m) ** 2
        cov = getattr(self.est, "covariance", None)
        if cov is not None:
            p = cov()
            var += max(float(un * un * p[0, 0] + 2.0 * un * ue * p[0, 1] + ue * ue * p[1, 1]),
                       0.0)
        rel = gl.homing_gust_release_m
        add = k * math.sqrt(var) * (max(1.0 - rel / nav.height_m, 0.0) if nav.height_m > 0.0
                                    else 0.0)
        return (w[0] + add * un, w[1] + add * ue)

    def _expected_wind(self, w: tuple, height_m: float) -> tuple:
        """``homing_gust_reversion``: the wind ``w`` (m/s) expected on average over the
        rest of the descent from ``height_m`` (m above the ground): w̄ + (w − w̄) f(x),
        f(x) = (1 − e^(−x)) / x, x = t_go / τ (``GlideSettings.homing_gust_reversion``)."""
        kin = self.fs.kinematics
        tau = along_wind_time_s(self.fs.gusts, height_m, kin.v_ss_mps)
        return expected_mean_wind(w, self.s.wind_mean, max(height_m, 0.0) / kin.v_z_mps, tau)

    def _homing(self, nav: Nav) -> HomingCommand:
        """The homing law (:func:`~foilpath.guidance.homing.homing_command`) at the
        sensed state in the crab-filtered wind estimate (with the gust reserve of
        :meth:`_homing_law_wind`)."""
        s = self.s
        w = self._homing_law_wind(nav)
        ok = (None if self.low_terrain else functools.partial(
            glide_landing_height, self.fs.terrain, nav.north_m, nav.east_m, nav.altitude_m,
            wind_ne=w, polar=self.polar))
        cmd = homing_command((self.target[0] - nav.north_m, self.target[1] - nav.east_m),
                             nav.altitude_m, nav.height_m, w, self.polar,
                             self.g.glide.max_brake, s.homing_side, ok)
        s.homing_side = cmd.side
        return cmd

    def record(self, truth: tuple, nav: Nav, da: float) -> None:
        """Stage 6: history samples every ``history_every`` steps."""
        s = self.s
        if s.k % self.fs.history_every:
            return
        x, w = s.x, s.wind
        hist = self.hist
        west = self.est.estimate()
        if self.nav is not None:
            for name, val in zip(SENSED_HISTORY_FIELDS, (
                    nav.north_m, nav.east_m, nav.altitude_m, nav.yaw_rad, nav.v_ne[0],
                    nav.v_ne[1], nav.true_v_ne[0], nav.true_v_ne[1])):
                hist[name].append(float(val))
        n_, e_, h_, _ = truth
        phi, theta, psi = x[sd.X_PHI], x[sd.X_THETA], x[sd.X_PSI]
        vb = x[sd.X_U:sd.X_W + 1]
        c = sd.dcm_body_from_ned(phi, theta, psi)
        va = vb - c @ np.array([w.w_n, w.w_e, -w.w_up])
        lists = self._hist_lists
        if lists is None:  # HISTORY_FIELDS' lists, in the order of the values below
            lists = self._hist_lists = tuple(hist[name] for name in HISTORY_FIELDS)
        for lst, val in zip(lists, (
                s.t, n_, e_, h_, phi, theta, psi, float(np.sqrt(va @ va)), s.brakes[0],
                s.brakes[1], da, w.w_n, w.w_e, w.w_up, west[0], west[1], s.d_err,
                # the first sample of the horizon the MPC has just read, when it read one
                s.active.yaw_at(s.t) if s.active is not None else self.hold.yaw,
                s.phase)):
            lst.append(float(val))

    def advance(self, truth: tuple) -> None:
        """Stage 7: one RK4 step of the 6DOF plant; a non-finite state ends the flight."""
        s = self.s
        s.x_prev = s.x
        s.ground_prev = truth[3]
        s.x = sd.step(s.x, s.u, self.dt, self.p_arr)
        s.t += self.dt
        s.k += self.step_base
        self.dt_prev = self.dt
        if not math.isfinite(s.x[0]):
            self._finish(EventKind.ERROR, s.t, "plant state became non-finite")

    def _finish(self, end: str, t_end: float, detail: str) -> None:
        """The flight ends at ``t_end`` (s) for the reason ``end``: its terminal event, and
        a plan made to take over after ``t_end`` (the replanning lead) was never flown:
        its record's ``active_from_s`` becomes NaN."""
        self.s.end = end
        self._event(t_end, end, detail)
        self.records = [dataclasses.replace(r, active_from_s=math.nan)
                        if r.active_from_s > t_end + 1e-9 else r for r in self.records]

    # ----------------------------------------------------------------- driving
    @property
    def done(self) -> bool:
        return self.s.end is not None

    def step(self) -> bool:
        """Advance one step Δt; False once the flight has ended (ground contact, the time
        limit, or a non-finite plant state)."""
        s = self.s
        if s.end is not None:
            return False
        if s.active is not None and self.step_base != 1:
            self._step_size(1)  # terminal guidance steps at dt_s
        if s.k >= self.n_max:
            self._finish(EventKind.TIME_LIMIT, s.t, f"no ground contact within "
                         f"{self.fs.max_time_s:.0f} s; no impact point and no miss")
            return False
        truth = self.contact()
        if truth is None:
            return False
        nav = self.sense(truth)
        if s.active is None and self.release_stage(nav):
            # the release phases (sim.release): no terminal plan yet
            da = self.release_control(nav)
            self.record(truth, nav, da)
            self.advance(truth)
            return s.end is None
        self.replan(nav)
        if (self.polar is not None and self.g.glide.homing_wind_ratio > 0.0
                and self.g.method == "bezier" and not s.homing):
            self._homing_check(nav)
        self.reference(nav)
        da = self.control(nav)
        self.record(truth, nav, da)
        self.advance(truth)
        return s.end is None

    def run(self) -> SimulationResult:
        """Step to the end; the result."""
        while self.step():
            pass
        return self.result()

    def updates(self, every_steps: int = 50) -> Iterator[FlightUpdate]:
        """Step the flight, yielding what is new every ``every_steps`` steps and at the
        end.  Stop iterating to stop the flight between two steps."""
        i_plan = i_event = i_hist = 0
        while True:
            for _ in range(every_steps):
                if not self.step():
                    break
            if self.done:
                self.result()  # the result (and its wall time) as the flight ends
            n_hist = len(self.hist["t_s"])
            yield FlightUpdate(
                t_s=self.s.t, plans=tuple(self.records[i_plan:]),
                events=tuple(self.events[i_event:]),
                history={k: np.asarray(v[i_hist:]) for k, v in self.hist.items()},
                done=self.done)
            i_plan, i_event, i_hist = len(self.records), len(self.events), n_hist
            if self.done:
                return

    def result(self) -> SimulationResult:
        """The :class:`SimulationResult` of the ended flight (once per flight; later calls
        return the same object)."""
        if getattr(self, "_result", None) is not None:
            return self._result
        s, fs, g = self.s, self.fs, self.g
        if s.end is None:
            raise RuntimeError("the flight has not ended: step() it to the end first")
        target = self.target
        timed_out = s.end == EventKind.TIME_LIMIT
        if s.impact is None:
            # no ground contact: no impact point, no miss, no landing heading
            t_imp, n_i, e_i, g_imp = s.t, math.nan, math.nan, math.nan
            miss = rel = math.nan
            w_land = (math.nan, math.nan)
            v_td = (math.nan, math.nan, math.nan)
        else:
            t_imp, xi, g_imp = s.impact
            n_i, e_i = float(xi[sd.X_N]), float(xi[sd.X_E])
            miss = math.hypot(n_i - target[0], e_i - target[1])
            # judged against the wind met near the ground: the mean true wind over the last
            # seconds of the flight (a power-law profile is calm only at 0 m)
            hist = self.hist
            w_land = landing_wind(hist["t_s"], hist["wind_true_north_mps"],
                                  hist["wind_true_east_mps"], t_imp,
                                  (self.w_first.w_n, self.w_first.w_e))
            rel = landing_heading_rel_wind_deg(float(xi[sd.X_PSI]), w_land)
            v_td = tuple(float(v) for v in sd.ned_velocity(xi))
        self._result = SimulationResult(
            scenario_name=fs.name, seed=fs.seed, guidance=g.method, profile=g.profile,
            impact_north_m=n_i, impact_east_m=e_i, miss_distance_m=miss,
            landing_heading_rel_wind_deg=rel,
            landed_into_wind=bool(abs(rel) <= INTO_WIND_TOLERANCE_DEG),
            terrain_strike=bool(g_imp > TERRAIN_STRIKE_HEIGHT_M), flight_time_s=t_imp,
            plans=tuple(self.records), events=tuple(self.events),
            histories={k_: np.asarray(v) for k_, v in self.hist.items()},
            planner_solve_times_s=tuple(self.solve_times),
            wall_time_s=time.perf_counter() - self.wall0,
            timed_out=timed_out, planner_timed_out=s.planner_timed_out,
            landing_wind_ne=w_land, target_ne=(float(target[0]), float(target[1])),
            target_ground_elevation_m=float(fs.target_ground_elevation_m),
            height_datum=fs.height_datum, max_time_s=float(fs.max_time_s),
            touchdown_vertical_speed_mps=v_td[2],
            touchdown_horizontal_speed_mps=math.hypot(v_td[0], v_td[1]),
            flare_start_s=math.nan if s.t_flare is None else s.t_flare,
            phases=tuple(self.phases), vehicle=fs.vehicle_record,
            deployment=None if self.deploy is None else {
                k_: round(float(v), 3) + 0.0 for k_, v in dataclasses.asdict(self.deploy).items()})
        return self._result


def simulate(setup) -> SimulationResult:
    """Fly one closed-loop drop to the end.

    Parameters
    ----------
    setup : FlightSetup
        Or any object with a ``flight`` attribute holding one (``scenario.ScenarioSetup``).

    Returns
    -------
    SimulationResult
    """
    return Flight(setup).run()


def initial_plan(setup) -> Plan:
    """The plan a flight of ``setup`` starts on: the one answer of ``foilpath plan``,
    ``POST /v1/plan`` and the viewer's Plan (issue 28: the plan you see is the plan you fly).

    It is the plan :class:`Flight` makes at hand-off, made by constructing that flight:
    the planning wind is the estimator's after its warm-up window (the gusts and noise of
    ``FlightSetup.seed``), low-passed as the flight does; the approach wind is the
    filtered one; the energy reserve of the glide control (``GlideSettings``) is applied.
    So it depends on the scenario's seed, as the flight does.  The planner's answer in
    the scenario's nominal wind without the reserve (what the paper's planner alone would
    draw) is :func:`foilpath.guidance.planner.plan` on ``setup.wind_ne``.

    ``setup`` is what :func:`simulate` takes; the returned :class:`Plan` is bit for bit
    the first record of ``simulate(setup).plans``.
    """
    f = Flight(setup)
    while not f.records and f.step():
        pass  # a flight from a release point: its first plan is made at the hand-off
    if not f.records:
        raise ValueError("the flight ended before terminal guidance took over: no plan")
    return f.records[0].plan
