"""Closed-loop guidance settings, in the groups the loop uses, and the named profiles.

:class:`GuidanceSettings` holds four groups: :class:`ReplanSettings` (when and how a new
plan is made, Fowler & Rogers Eqs. 13-14, Sec. II.D), :class:`TrackingSettings` (the
reference the MPC tracks: cross-track correction and crab compensation), :class:`MPCSettings`
(Table 1's H_p and t_pre) and :class:`FlareSettings`.  The scenario file keeps one flat
``guidance`` block (docs/contracts.md); :meth:`GuidanceSettings.from_flat` and
:meth:`GuidanceSettings.flat` map between the two (:func:`flat_settings`).  Each setting is
declared once, on its field here (:func:`foilpath.declare.setting`: unit, file bounds,
whether a campaign may disperse it; the text is its ``Attributes`` entry): the scenario's
``GuidanceSpec``, the campaign's ``dispersions.guidance`` and docs/settings.md are built
from these declarations (tests/test_settings_catalog.py).

Profiles (:func:`profile_defaults`) are named sets of defaults for these settings and for
:class:`~foilpath.guidance.plan.PlannerConfig`:

``"foilpath"`` (default)
    Foilpath's loop: periodic replanning every second, crab compensation, cross-track
    correction, the Dubins refresh, the drop-zone guesses after the paper's tiers, the
    FAP-aware reach rule and the drift approach in wind above the airspeed.
``"paper"``
    Only what Sec. II-III describe: replanning on Eq. 14 alone, from the state predicted
    1 s ahead (the 1 s planning latency is the only spacing between replans); pure yaw
    tracking of the plan (no crab, no cross-track correction); the paper's tiers
    (Sec. II.F) and Eq. 12's sign to choose the circle (retried every ``circle_retry_s``)
    or the Dubins path, which ends planning; Sec. II.E in high wind.  The optimiser's
    numerics (grouped yaw-rate constraints, the dense yaw-rate check of accepted plans,
    NLopt's COBYLA) are the same in both: they change how the same constraints are
    solved, not the algorithm.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ..declare import setting, settings_of
from ..units import FT

PROFILES = ("foilpath", "paper")
TURBULENT_HIGH_WIND_MODES = ("planner", "drift", "paper")
"""``ReplanSettings.turbulent_high_wind_mode`` values."""
"""The guidance profiles, the default first."""

METHODS = ("bezier", "baseline")


@dataclass(frozen=True)
class ReplanSettings:
    """When a new plan is made (Fowler & Rogers Sec. II.D, Eqs. 13-14).

    Attributes
    ----------
    d_tol_m, d_0_m : float
        Replanning threshold d_max = (z/z0) d_tol + d_0, m (Eq. 14; 150 ft, 50 ft).
    replan_lead_s : float
        Replan from the state predicted this far ahead; the new plan takes over then, s.
    circle_retry_s : float
        Bézier retry period while circling, s.
    min_replan_interval_s : float
        Shortest time between two tracking-error replans, s.
    replan_min_altitude_m : float
        No replanning below this height above the ground under the vehicle, m.
    replan_period_s : float
        Besides the Eq. 14 trigger, replan every this many seconds while a Bézier (or
        drift) plan is flown and its final approach has not begun; such a periodic plan
        replaces the current one only when it is a Bézier plan (Sec. II.D: "a previous
        valid path may be kept").  0 switches periodic replanning off, s.
    full_refresh_after_s : float
        A periodic refresh is quick (warm start and one guess) while the plan being flown
        is younger than this; once it is older (quick refreshes kept failing while the
        wind moved on), the refresh runs every tier, and still replaces the plan only
        with a Bézier plan, s.
    periodic_stop_before_fap_s : float
        No periodic replan whose plan would take over later than this before the final
        approach begins, s.
    drift_switch_ratio : float
        A periodic refresh replaces a flown Bézier plan by the high-wind drift approach
        only when the wind estimate exceeds this multiple of V_ss (a gust that takes the
        estimate just past V_ss keeps the Bézier plan; the Eq. 14 trigger still follows
        the planner's rule).
    plan_wind_filter_s : float
        The planner is given the wind estimate through a first-order low-pass of this
        time constant: a plan is flown for tens of seconds, over which a gust decays
        toward the mean wind, so the newest estimate (a 4 s average) over-weights the
        gust of the moment.  The crab compensation keeps the unfiltered estimate.  0: the
        estimate as is (the paper), s.
    approach_wind_filter_s : float
        The final approach of a Bézier plan is laid into the direction of the wind
        estimate low-passed (as a vector) over this time constant, while the plan's
        kinematics keep the planning wind: the landing is judged against the wind of the
        last seconds, which a gust of the moment predicts worse than the mean does
        (light winds reverse under σ 1.2 m/s gusts); 0: the planning wind's direction
        (the paper), s.
    keep_bezier : bool
        When a tracking-error replan finds no Bézier path, keep flying the Bézier plan
        instead of switching to the fallback (Sec. II.D allows either).
    dubins_refresh : bool
        Once on the Dubins fallback, re-solve it every ``replan_period_s`` from the
        predicted state with the newest wind estimate (the paper stops planning).
    periodic_fallback : bool
        A periodic replan that finds no Bézier path and a negative Eq. 12 altitude
        margin (the planner's Dubins fallback; not a best-effort approach with a margin
        left) switches to that fallback instead of
        keeping the plan being flown: that plan was made in an older wind estimate, and
        with the target out of reach even on the direct turn and glide it carries the
        vehicle on towards an FAP it can no longer reach, often downwind of the target
        where a strong wind then holds it; the Dubins path heads for the target now, and
        with ``dubins_resume`` Bézier planning comes back when the margin does.  False:
        the plan is kept (the rule of ``replan_period_s``).  ``paper-flat``, 4 seeds:
        docs/benchmarks.md.
    dubins_resume : bool
        With ``dubins_refresh``: each refresh first runs the Bézier planner from the
        predicted state, and a Bézier plan found there replaces the Dubins path and
        planning resumes (Sec. II.D ends planning on the Dubins path; a headwind gust
        that made the Eq. 12 margin negative passes, and the mean wind may bring the
        target back within reach).
    turbulent_high_wind_mode : {"planner", "drift", "paper"}
        What the planner does above V_ss when the flight's gust model has an along-wind
        σ (``environment.gusts.along_wind_sigma_mps`` > 0 at the hand-off; a scenario with
        ``gusts``) and the flight starts at a hand-off (a flight from a release point keeps
        the planner's mode: not measured there): ``"paper"`` (default) plans by Sec. II.E
        (``PlannerConfig.high_wind_mode = "paper"``: the Bézier planner in 0.95 V_ss, the
        FAP moved upwind, which keeps the vehicle upwind of the target until the homing
        approach takes over), ``"drift"`` by the drift approach, ``"planner"`` by the planner's own
        ``high_wind_mode`` (the drift approach in both profiles but ``paper``'s).  In
        steady wind the planner's mode is always flown.  Measured (``make bench-highwind``,
        docs/benchmarks.md, issue 32 §3): on 80 drops at 0.9-1.3 V_ss in light and
        moderate Dryden turbulence with sensed wind, Sec. II.E then the homing approach
        lands at median 6.3 m, p90 26.4 m, max 61.3 m, 92 % into the wind, against 6.9 /
        36.6 / 75.2 m, 98 % for the drift approach (in moderate turbulence a drift plan
        runs downwind in a gust the estimate overstates, then lands short of the
        target or is pushed past it); in steady wind the drift approach keeps 40 / 40
        landings into the wind where Sec. II.E gives 39 / 40.
    """

    d_tol_m: float = setting(150 * FT, unit="m", ge=0.0, le=10_000.0, disperse=True)
    d_0_m: float = setting(50 * FT, unit="m", ge=0.0, le=10_000.0, disperse=True)
    replan_lead_s: float = setting(1.0, unit="s", ge=0.0, le=30.0, disperse=True)
    circle_retry_s: float = setting(5.0, unit="s", gt=0.0, le=600.0, disperse=True)
    min_replan_interval_s: float = setting(2.0, unit="s", ge=0.0, le=600.0, disperse=True)
    replan_min_altitude_m: float = setting(10.0, unit="m", ge=0.0, le=10_000.0,
                                           disperse=True)
    replan_period_s: float = setting(1.0, unit="s", ge=0.0, le=600.0, disperse=True)
    full_refresh_after_s: float = setting(3.0, unit="s", ge=0.0, le=600.0, disperse=True)
    periodic_stop_before_fap_s: float = setting(1.0, unit="s", ge=0.0, le=600.0,
                                                disperse=True)
    drift_switch_ratio: float = setting(1.1, ge=1.0, le=10.0, disperse=True)
    plan_wind_filter_s: float = setting(0.0, unit="s", ge=0.0, le=600.0, disperse=True)
    approach_wind_filter_s: float = setting(0.0, unit="s", ge=0.0, le=600.0, disperse=True)
    keep_bezier: bool = setting(False)
    dubins_refresh: bool = setting(True)
    dubins_resume: bool = setting(True)
    periodic_fallback: bool = setting(True)
    turbulent_high_wind_mode: str = setting("paper", choices=TURBULENT_HIGH_WIND_MODES)


@dataclass(frozen=True)
class TrackingSettings:
    """The reference the MPC tracks (docs/guidance-profiles.md; settings: docs/settings.md).

    Attributes
    ----------
    cross_track_lookahead_m : float
        Cross-track correction added to the desired yaw, Δψ = −atan(e_ct / L), with L at
        least this look-ahead distance, m; 0 switches it off (the paper's pure yaw
        tracking, where only replanning corrects position errors).
    cross_track_lookahead_s : float
        The look-ahead also grows with the planned ground speed: L = max(L_min, V_g T),
        T this time, s (a fixed short L at high ground speed closes the position loop at
        about the vehicle's roll-yaw frequency and makes it ring).
    cross_track_filter_s : float
        Time constant of the first-order low-pass on the correction, s.
    cross_track_max_rad : float
        Largest correction, rad.
    crab_compensation : bool
        Track the plan's ground course with the yaw the current wind estimate asks for,
        instead of the plan's yaw (computed with the wind at planning time).
    crab_filter_s : float
        Time constant of the first-order low-pass on the wind estimate the crab uses, s
        (the estimator's noise is white from step to step; the crab should follow the
        wind, not the noise).
    crab_cross_limit : float
        The crab holds a course only while the cross-course wind is below this fraction
        of the airspeed (beyond it the plan's yaw is flown).
    align_height_m : float
        0: off (the ``paper`` profile).  > 0: on a Bézier plan's final approach, below this sensed
        height above the ground, in a wind estimate of at most ``align_max_wind_mps``
        (and above calm, ``results.CALM_WIND_MPS``), the vehicle turns to face straight
        into the current estimate (crab-filtered) instead of holding the final approach's
        ground course: in a light wind a gust can turn the wind by tens of degrees in
        the seconds since the final approach was laid, and a landing into the wind is
        judged against the wind at touchdown, m.  Default 10 m: on ``paper-flat`` (4
        seeds) landings into the wind 86 → 90 / 90 / 94 / 88 %, CEP50 7.0 → 7.2 m (20 m:
        CEP50 8.6 m on seed 2014; docs/benchmarks.md).
    align_max_wind_mps : float
        Strongest wind estimate the alignment acts in, m/s (in a stronger wind the
        final approach, laid into it, already faces it within the crab).
    align_dubins_height_m : float
        On the Dubins fallback, below this sensed height above the ground, the vehicle
        turns to face into the (crab-filtered) wind estimate whatever its strength: the
        fallback's free final heading is the one that reaches farthest, often across
        the wind, and in the last seconds the heading changes the miss far less than it
        changes the landing; 0: off, m.  Default 10 m with a 30° cap (below):
        ``paper-flat`` (4 seeds) landings into the wind 87 → 90.5 %, CEP50 and CEP90
        within 0.3 m (facing the wind exactly cost 0.5 m of CEP50; docs/benchmarks.md).
    align_dubins_max_off_deg : float
        How far off the wind that alignment leaves the vehicle: the tracked yaw is turned
        only as far as needed to be within this of it (a landing within 45° counts as
        into the wind, ``results.INTO_WIND_TOLERANCE_DEG``); 0: face the wind exactly,
        degrees.
    """

    cross_track_lookahead_m: float = setting(5.0, unit="m", ge=0.0, le=10_000.0, disperse=True)
    cross_track_lookahead_s: float = setting(2.0, unit="s", ge=0.0, le=60.0, disperse=True)
    cross_track_filter_s: float = setting(0.5, unit="s", ge=0.0, le=60.0, disperse=True)
    cross_track_max_rad: float = setting(0.5, unit="rad", ge=0.0, le=1.5, disperse=True)
    crab_compensation: bool = setting(True)
    crab_filter_s: float = setting(1.0, unit="s", ge=0.0, le=60.0, disperse=True)
    crab_cross_limit: float = setting(0.95, gt=0.0, le=1.0, disperse=True)
    align_height_m: float = setting(10.0, unit="m", ge=0.0, le=1000.0, disperse=True)
    align_max_wind_mps: float = setting(3.0, unit="m/s", ge=0.0, le=100.0, disperse=True)
    align_dubins_height_m: float = setting(10.0, unit="m", ge=0.0, le=1000.0, disperse=True)
    align_dubins_max_off_deg: float = setting(30.0, unit="deg", ge=0.0, le=90.0, disperse=True)


@dataclass(frozen=True)
class MPCSettings:
    """Inner loop (Sec. III, Table 1).  Flat names ``mpc_horizon_s``, ``mpc_preturn_s``.

    Attributes
    ----------
    horizon_s : float
        Prediction horizon H_p, s (2.5 s).
    preturn_s : float
        Preturn t_pre: the desired yaw is read this far ahead, s (1.4 s).
    """

    horizon_s: float = setting(2.5, unit="s", gt=0.0, le=30.0, explicit=True)
    preturn_s: float = setting(1.4, unit="s", ge=0.0, le=30.0, disperse=True)


@dataclass(frozen=True)
class FlareSettings:
    """Flare (docs/sensing.md).  Flat names ``flare_height_m``, ``flare_brake``.

    Attributes
    ----------
    height_m : float
        From the first step the sensed height above the ground under the sensed position
        is at or below this, both brakes are pulled by ``brake`` on top of the MPC's
        asymmetric command, to the ground (latched), m; 0 switches it off (the paper).
    brake : float
        Symmetric brake deflection added by the flare, in (0, 1].
    """

    height_m: float = setting(0.0, unit="m", ge=0.0, le=100.0, disperse=True, doc=(
        "flare (both brakes) at this sensed height above the ground, m; 0 (the default):"
        " no flare (the paper)"))
    brake: float = setting(1.0, gt=0.0, le=1.0, disperse=True)


@dataclass(frozen=True)
class GlideSettings:
    """Glide-slope control on the final approach (Foilpath; not in the paper).  Flat
    names ``glide_control``, ``glide_max_brake``.

    From the start of a Bézier plan's final approach (the FAP) to the ground, both brakes
    are pulled by the symmetric deflection δ_s whose steady glide over the ground (the
    plant's trimmed polar V_h(δ_s), V_z(δ_s) in the wind estimate along the approach)
    brings the vehicle from its height to the target: a vehicle that arrives high at the
    FAP steepens its glide instead of landing long.  ``sim.closed_loop`` (stage
    "control"), measured in docs/benchmarks.md.

    Attributes
    ----------
    control : bool
        Switch.
    max_brake : float
        Largest symmetric deflection it commands, in [0, 1].
    reserve_m : float
        With ``control`` on, Bézier plans are made from the state this much *lower* than
        it is, so they reach the target this much high: an energy reserve that the brakes
        spend on the final approach, and that a vehicle arriving low can give up (the
        plan's altitudes are shifted back, so d_err compares true heights), m.
    reserve_along_m : float
        The reserve is at least this *distance* along the final approach, converted to
        height by the straight glide over the ground in the planning wind,
        V_z · d / max(V_ss − |W|, 0.25 V_ss) (the same height buys less distance into a
        strong wind; the floor keeps it finite), and at most ``reserve_max_m``; 0
        switches the distance form off (the reserve is then ``reserve_m``).  14 m: 7.6 m
        of height in calm air, 15 m at half the airspeed, 30.4 m from 0.75 V_ss on (the
        floor's bound, V_z · 14 m / (0.25 V_ss), is below the 40 m cap for the
        reference vehicle; docs/benchmarks.md, bench-campaign), m.
    reserve_max_m : float
        Cap of the distance form's height, m (40, above the 30.4 m the speed floor
        allows the reference vehicle, so it does not bind there; with the 4 s final
        approach of the ``foilpath`` planner a strong wind's FAP lies a few metres from
        the target, and the glide-slope brake spends the reserve there, backing onto the
        target in a headwind above the braked airspeed; a 20 m cap with a 10 s final
        approach gave CEP90 31.0 m against 29.4 m, docs/benchmarks.md).
    steering_priority : bool
        The symmetric deflection is at most 1 − |δ_a|, so the MPC's turn command is
        never clipped away by the brakes (with both brakes at full the vehicle cannot
        turn onto, or hold, its final approach).
    energy_gain_per_m : float
        Before the FAP of a Bézier plan, both brakes are pulled by this much per metre
        the vehicle flies above the plan at the plan's point nearest to it (less
        ``energy_deadband_m``, at most ``energy_max_brake``): a vehicle that cut a turn
        and is ahead of the plan's timeline, so high for where it is, slows and steepens
        its glide before the final approach instead of arriving there too high for the
        glide-slope brake; 0: off, 1/m.
    energy_deadband_m, energy_max_brake : float
        The dead band (m) and the largest deflection (in [0, 1]) of that brake.
    homing_wind_ratio : float
        In a wind estimate of at least this many V_ss the loop hands over from its plan to
        the homing approach (:mod:`foilpath.guidance.homing`) once that reaches the target
        (checked every second): from then on both brakes and the yaw come from the law
        whose steady glide lands on the target, re-solved every step in the newest
        estimate, and no more plans are made.  In a strong wind the brakes move the
        vehicle's ground speed into the wind from V_ss − W to V_h(1) − W (7.56 → 4.48 m/s
        of airspeed), so it can advance, hold or back while facing the wind, where a
        Bézier plan burns height in loops that drift downwind.  Measured on the
        ``paper-flat`` study (docs/benchmarks.md, bench-campaign).  0: off.
    homing_margin : float
        The hand-over needs the target in reach without brake with the offset scaled by
        1 / (1 − this): a margin against a gust that strengthens the wind.
    homing_back : float
        The hand-over needs f(δ_max) ≥ −this · V_z(δ_max) (Eq. K2 of
        :mod:`foilpath.guidance.homing`): a vehicle far upwind with height to spend keeps
        its plan, whose loops spend it, until little zig-zag is left to fly.
    homing_gust_reserve : float
        In a wind estimate of at least ``homing_gust_wind_ratio`` V_ss (where the vehicle
        facing the wind cannot, or hardly, advance), the homing law and its hand-over test
        fly in the estimate strengthened along its direction by this many σ_u, the
        along-wind gust σ of the scenario's gust model at the vehicle's height
        (``environment.gusts.along_wind_sigma_mps``; 0 without gusts) combined with the
        estimate's own along-wind σ when the estimator has a covariance (``gnss-heading``).
        By Eq. K1 that is the law aiming at a point upwind of the target by
        k σ_u t_go (t_go = h / V_z(δ)), released linearly to the target at touchdown: a
        gust that strengthens the wind by k σ_u for the rest of the descent still lands
        on the target instead of downwind of it.  0: off.
    homing_gust_wind_ratio : float
        The wind estimate, in V_ss, from which ``homing_gust_reserve`` and
        ``homing_gust_reversion`` apply (1.0: where the vehicle facing the wind can no
        longer advance; 0.9 was measured too, docs/benchmarks.md).
    homing_gust_release_m : float
        The reserve is scaled by (1 − this / h)⁺, h the height above the ground (m): it
        is released as the vehicle comes down to this height, where Eq. K3 starts to hold
        the heading near into-the-wind and a vehicle left upwind could no longer run
        downwind to the target (35 m: the top of K3's band), m.
    homing_gust_reversion : bool
        On: in a wind estimate of at least ``homing_gust_wind_ratio`` V_ss and with gusts
        declared, the homing law and its hand-over test fly in the wind expected over the
        rest of the descent instead of the wind now: a gust of correlation time τ (the gust
        model's along-wind τ at the vehicle's height, ``environment.gusts.
        along_wind_time_s``) decays towards the mean as e^(−s/τ), so over the remaining
        t_go = h / V_z it averages w̄ + (w − w̄) (1 − e^(−x)) / x with x = t_go / τ
        (the mean of a first-order Gauss-Markov process's conditional expectation,
        e.g. Gelb 1974, Table 3.8-1); w̄ is the estimate low-passed over
        ``homing_mean_filter_s``.  Off: the wind now.  On by default: on the issue-32
        high-wind set (with the Dubins seeds and the adaptive final approach) it takes
        the pooled p90 from 30.9 to 24.1 m and the max from 73.4 to 57.1 m, and over 800
        paired ``paper-flat`` draws it costs +0.04 m of CEP50 and +0.09 m of CEP90, within
        the bootstrap intervals (docs/benchmarks.md, "bench-highwind").
    homing_mean_filter_s : float
        Time constant of the mean wind w̄ of ``homing_gust_reversion``, s.
    homing_max_height_m : float
        > 0: the hand-over only below this height above the ground, m (the Bézier plans
        fly the descent above it).  0 (default): no limit; 80 m was measured worse on
        ``paper-flat`` (by 80 m the plans have carried many flights out of reach,
        docs/benchmarks.md).
    """

    control: bool = setting(True, doc=(
        "glide-slope control with both brakes on the final approach (sim.settings."
        "GlideSettings)"))
    max_brake: float = setting(1.0, ge=0.0, le=1.0, disperse=True)
    reserve_m: float = setting(6.0, unit="m", ge=0.0, le=100.0, disperse=True)
    reserve_along_m: float = setting(14.0, unit="m", ge=0.0, le=500.0, disperse=True)
    reserve_max_m: float = setting(40.0, unit="m", ge=0.0, le=100.0, disperse=True)
    steering_priority: bool = setting(True)
    energy_gain_per_m: float = setting(0.1, unit="1/m", ge=0.0, le=10.0, disperse=True)
    energy_deadband_m: float = setting(1.0, unit="m", ge=0.0, le=100.0, disperse=True)
    energy_max_brake: float = setting(0.5, ge=0.0, le=1.0, disperse=True)
    homing_wind_ratio: float = setting(0.35, ge=0.0, le=5.0, disperse=True)
    homing_margin: float = setting(0.25, ge=0.0, le=0.9, disperse=True)
    homing_back: float = setting(0.1, ge=0.0, le=10.0, disperse=True)
    homing_max_height_m: float = setting(0.0, unit="m", ge=0.0, le=10_000.0, disperse=True)
    homing_gust_reserve: float = setting(0.0, ge=0.0, le=5.0, disperse=True)
    homing_gust_wind_ratio: float = setting(1.0, ge=0.0, le=5.0, disperse=True)
    homing_gust_release_m: float = setting(35.0, unit="m", ge=0.0, le=1000.0, disperse=True)
    homing_gust_reversion: bool = setting(True)
    homing_mean_filter_s: float = setting(120.0, unit="s", gt=0.0, le=600.0, disperse=True)

    def reserve_height_m(self, v_ss_mps: float, v_z_mps: float, wind_mps: float) -> float:
        """The energy reserve planned into a Bézier plan in a wind of ``wind_mps``, m."""
        if self.reserve_along_m <= 0.0:
            return self.reserve_m
        v_g = max(v_ss_mps - wind_mps, 0.25 * v_ss_mps)
        return max(self.reserve_m, min(self.reserve_max_m,
                                       self.reserve_along_m * v_z_mps / v_g))


_GROUPS = (("replanning", "", ReplanSettings), ("tracking", "", TrackingSettings),
           ("mpc", "mpc_", MPCSettings), ("flare", "flare_", FlareSettings),
           ("glide", "glide_", GlideSettings))
"""(attribute, flat-name prefix, dataclass) of every group."""


@dataclass(frozen=True)
class GuidanceSettings:
    """Closed-loop guidance settings (Fowler & Rogers Eqs. 13-14, Table 1), by group.

    Attributes
    ----------
    method : {"bezier", "baseline"}
        Guidance law: the Bézier planner, or the baseline spiral for comparison.
    profile : {"foilpath", "paper"}
        The profile these settings were built from (:func:`profile_defaults`); recorded
        in the result.
    baseline_period_s : float
        Re-plan period of the baseline guidance, s.
    replanning : ReplanSettings
    tracking : TrackingSettings
    mpc : MPCSettings
    flare : FlareSettings
    glide : GlideSettings
    """

    method: str = setting("bezier", choices=METHODS, explicit=True)
    profile: str = setting("foilpath", choices=PROFILES, explicit=True, doc=(
        "named defaults of these settings and of the planner's: 'foilpath' (the default "
        "loop) or 'paper' (only what Fowler & Rogers Sec. II-III describe); explicit "
        "fields override them (docs/guidance-profiles.md)"))
    baseline_period_s: float = setting(5.0, unit="s", gt=0.0, le=600.0, disperse=True)
    replanning: ReplanSettings = field(default_factory=ReplanSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    mpc: MPCSettings = field(default_factory=MPCSettings)
    flare: FlareSettings = field(default_factory=FlareSettings)
    glide: GlideSettings = field(default_factory=GlideSettings)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {self.profile!r}")
        m = self.replanning.turbulent_high_wind_mode
        if m not in TURBULENT_HIGH_WIND_MODES:
            raise ValueError(f"turbulent_high_wind_mode must be one of "
                             f"{TURBULENT_HIGH_WIND_MODES}, got {m!r}")

    @classmethod
    def flat_names(cls) -> tuple:
        """Every flat setting name (the scenario's ``guidance`` block)."""
        return tuple(name for name, _ in flat_settings())

    @classmethod
    def from_flat(cls, **kw) -> GuidanceSettings:
        """Settings from flat names (``d_tol_m=…, mpc_preturn_s=…``); unknown names raise
        ``TypeError`` naming them; names left out take the defaults."""
        unknown = set(kw) - set(cls.flat_names())
        if unknown:
            raise TypeError(f"unknown guidance settings: {sorted(unknown)}")
        groups = {}
        for attr, prefix, dc in _GROUPS:
            sub = {f.name: kw[prefix + f.name] for f in dataclasses.fields(dc)
                   if prefix + f.name in kw}
            groups[attr] = dc(**sub)
        top = {k: kw[k] for k in ("method", "profile", "baseline_period_s") if k in kw}
        return cls(**top, **groups)

    def flat(self) -> dict:
        """Flat-name dict of every setting (inverse of :meth:`from_flat`)."""
        out = {"method": self.method, "profile": self.profile,
               "baseline_period_s": self.baseline_period_s}
        for attr, prefix, _ in _GROUPS:
            for k, v in dataclasses.asdict(getattr(self, attr)).items():
                out[prefix + k] = v
        return out

    def replace(self, **kw) -> GuidanceSettings:
        """A copy with flat-named settings changed (``g.replace(replan_period_s=0)``)."""
        return GuidanceSettings.from_flat(**{**self.flat(), **kw})


def flat_settings() -> tuple:
    """``(flat name, declaration)`` of every guidance setting in the scenario's flat
    ``guidance`` block: the top-level fields of :class:`GuidanceSettings`, then each
    group's with its prefix (``mpc_horizon_s`` is ``MPCSettings.horizon_s``), in
    declaration order (:mod:`foilpath.declare`)."""
    top = tuple((st.name, st) for st in settings_of(GuidanceSettings))
    return top + tuple((prefix + st.name, st) for _, prefix, dc in _GROUPS
                       for st in settings_of(dc))


SHARED_PLANNER = {"turn_dependent_speed": True}
"""Planner model settings of both profiles: the identified turn polar V_h(ψ̇), V_z(ψ̇)
(docs/vehicle.md) times and sinks the curves (a model of the vehicle, not a guidance
rule).  Measured: docs/benchmarks.md ("bench-campaign")."""

FOILPATH_GUIDANCE = {"profile": "foilpath"}
"""What the ``foilpath`` profile sets beyond the dataclass defaults (which are its own:
among them the glide-slope brake on the final approach with an energy reserve planned
into every Bézier plan: 14 m of final approach, 6-40 m of height; the energy brake
before the FAP, 0.1 per metre above the plan; steering priority over both brakes; the
homing approach in a wind estimate from 0.35 V_ss on)."""

FOILPATH_PLANNER = {"fap_distance_m": 30.0, "fap_time_s": 4.0, "downwind_excursion_gain": 4.0,
                    "downwind_excursion_min_m": 4.0, "fap_adapt": True, **SHARED_PLANNER}
"""The ``foilpath`` profile's planner: a final approach of 4 s into the planning wind,
at most 30 m (the paper's 60 ft = 18.3 m leaves the glide-slope brake too short a leg to
spend the reserve on in light wind; a fixed 30 m takes 40 s in a 0.9 V_ss wind, more
than a 500 ft hand-off lasts; in a strong wind the FAP is then a few metres from the
target and the reserve, up to 30.4 m, is spent there by the glide-slope brake, backing
onto the target in a headwind above the braked airspeed); the curves run at most
max(4 m, 4 (V_ss − W)²) downwind of the FAP (54 m at 0.5 V_ss, 9 m at 0.8 V_ss): a plan
that burns its height downwind of the target in a strong wind is the one a strengthening
gust leaves short of it); when no tier finds a path with that final approach, the paper's
60 ft or one between is tried (``fap_adapt``, with the planner's ``dubins_seeds``)."""


def profile_defaults(profile: str) -> tuple[dict, dict]:
    """Defaults of a guidance profile (module docstring).

    Parameters
    ----------
    profile : {"foilpath", "paper"}

    Returns
    -------
    guidance : dict
        Flat :class:`GuidanceSettings` names that differ from the dataclass defaults.
    planner : dict
        :class:`~foilpath.guidance.plan.PlannerConfig` fields that differ from its defaults.
    """
    if profile == "foilpath":
        return (dict(FOILPATH_GUIDANCE), dict(FOILPATH_PLANNER))
    if profile == "paper":
        return ({"profile": "paper", "replan_period_s": 0.0, "min_replan_interval_s": 1.0,
                 "keep_bezier": False, "dubins_refresh": False, "dubins_resume": False,
                 "cross_track_lookahead_m": 0.0, "crab_compensation": False,
                 "flare_height_m": 0.0, "glide_control": False, "glide_reserve_m": 0.0,
                 "glide_reserve_along_m": 0.0, "align_height_m": 0.0,
                 "align_dubins_height_m": 0.0, "periodic_fallback": False,
                 "glide_homing_wind_ratio": 0.0},
                {"drop_zone_guesses": False, "reach_rule": "eq12", "high_wind_mode": "paper",
                 "fap_aware_fallback": False, "terrain_best_effort": False,
                 "dubins_seeds": False, **SHARED_PLANNER})
    raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
