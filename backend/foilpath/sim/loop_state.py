"""The records of one closed-loop flight: what it needs (:class:`FlightSetup`), what it
reads each step (:class:`Nav`), everything it changes as it flies (:class:`LoopState`),
and what it reports while it runs (:class:`FlightUpdate`); the first-order low-pass of
its wind filters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.mpc import MPCConfig, MPCController
from ..control.turn_model import TurnModel
from ..environment.sensors import SensorConfig
from ..environment.terrain import Heightfield
from ..environment.wind import SteadyWind
from ..guidance.plan import GuidanceState, PlannerConfig
from ..vehicle import sixdof as sd
from ..vehicle.parameters import KinematicParams
from ..vehicle.reference import REFERENCE_FIT, REFERENCE_VEHICLE, SixDofParams, VehicleFit
from .reference import ActivePlan
from .release import PHASE_CODES, ReleasePoint, ReleaseSettings
from .settings import FOILPATH_PLANNER, GuidanceSettings

__all__ = ["FlightSetup", "FlightUpdate", "LoopState", "Nav", "low_pass", "lp_gain",
           "make_controller"]


def lp_gain(dt: float, tau_s: float) -> float:
    """Gain a of the first-order low-pass x += a (w − x) with time constant ``tau_s``
    sampled every ``dt`` (s): 1 − exp(−dt / tau), 1 (no filtering) for tau ≤ 0."""
    return 1.0 - math.exp(-dt / tau_s) if tau_s > 0.0 else 1.0


def low_pass(x: list, w, a: float) -> None:
    """One step of a first-order low-pass of a 2-vector, in place: x += a (w − x), with
    a = 1 − exp(−Δt / T)."""
    x[0] += a * (w[0] - x[0])
    x[1] += a * (w[1] - x[1])



@dataclass(frozen=True)
class FlightSetup:
    """Everything one closed-loop flight needs, as core objects.

    Attributes
    ----------
    name : str
    seed : int
        Master seed; the gust and estimator generators are spawned from it.
    terrain : Heightfield
        Heights relative to the target's ground level, m.
    target_ne : tuple
    state : GuidanceState
        Hand-off state.
    mean_wind : SteadyWind, PowerLawProfile, LayeredProfile
        Mean wind as a function of altitude.
    gusts : DrydenConfig, PaperGustConfig or None
    estimator : dict
        Estimator specification (environment.estimator.make_estimator).
    kinematics : KinematicParams
        The planner's model (may differ from the plant on purpose: parameter scatter).
    planner : PlannerConfig
        Default: the ``foilpath`` profile's (``sim.settings.FOILPATH_PLANNER`` over the
        paper's Table 1 values of ``PlannerConfig()``).
    guidance : GuidanceSettings
        Default: the ``foilpath`` profile's (the dataclass defaults).
    vehicle : SixDofParams
        The plant.
    fit : VehicleFit
        Turn model (τ_T, B) for the MPC.
    dt_s, max_time_s : float
    history_every : int
        Record histories every this many steps.
    target_ground_elevation_m : float
        The target's ground in the DEM's height datum, m (altitudes here are above it).
    height_datum : str
        That datum ("EGM96 geoid" for SRTM/DTED; "target ground" for flat terrain).
    sensors : SensorConfig
        Navigation sensors (environment.sensors); disabled by default: the guidance and
        the MPC read the true state.
    release : ReleasePoint or None
        A flight from a release point (``state`` is then ignored): deployment, homing,
        energy management, then terminal guidance (``sim.release``).
    release_settings : ReleaseSettings
    forecast_wind : mean wind or None
        What the release guidance believes (None: ``mean_wind``, the truth's mean).
    estimator_warm_start : bool
        A moving-average estimator has already averaged the wind at the hand-off altitude
        over its window when terminal guidance takes over (the vehicle was flying before
        the hand-off): the wind field is run from −``window_s``.  False: the estimator
        starts at the hand-off with one sample (the initial plan then sees a single noisy
        sample of a gusty wind).
    vehicle_record : str, dict or None
        The scenario's ``vehicle`` as its file gives it (a preset name, or its figures
        object), recorded in the result (``SimulationResult.vehicle``); None: the flight
        was not set up from a scenario.
    """

    name: str
    seed: int
    terrain: Heightfield
    target_ne: tuple
    state: GuidanceState
    mean_wind: object = field(default_factory=lambda: SteadyWind(0.0, 0.0))
    gusts: object = None
    estimator: dict = field(default_factory=lambda: {"kind": "true"})
    kinematics: KinematicParams = REFERENCE_FIT.kinematic
    planner: PlannerConfig = field(default_factory=lambda: PlannerConfig(**FOILPATH_PLANNER))
    guidance: GuidanceSettings = field(default_factory=GuidanceSettings)
    vehicle: SixDofParams = REFERENCE_VEHICLE
    fit: VehicleFit = REFERENCE_FIT
    dt_s: float = 0.02
    max_time_s: float = 600.0
    history_every: int = 5
    target_ground_elevation_m: float = 0.0
    height_datum: str = "target ground"
    sensors: SensorConfig = field(default_factory=SensorConfig)
    estimator_warm_start: bool = True
    release: ReleasePoint | None = None
    release_settings: ReleaseSettings = field(default_factory=ReleaseSettings)
    forecast_wind: object = None
    vehicle_record: str | dict | None = None



@dataclass(slots=True)
class Nav:
    """What the guidance and the MPC read this step (sensed, or the truth with the
    sensors off): position (m), height above target ground (m), yaw (rad, unwrapped),
    yaw rate (rad/s), the ground height under the position (m), ground velocity (m/s)."""

    north_m: float
    east_m: float
    altitude_m: float
    yaw_rad: float
    yaw_rate_rad_s: float
    ground_m: float
    v_ne: tuple | None = None
    true_v_ne: tuple | None = None

    @property
    def height_m(self) -> float:
        """Height above the ground under the vehicle, m."""
        return self.altitude_m - self.ground_m


@dataclass
class LoopState:
    """The mutable state of one flight, advanced by :meth:`Flight.step`.

    Attributes
    ----------
    t, k : float, int
        Time from hand-off (s) and step count.
    x, x_prev : ndarray
        6DOF state now and one step before (``vehicle.sixdof`` layout).
    ground_prev : float
        True terrain height under the previous state, m.
    brakes : ndarray (2,)
        Actuator positions (left, right).
    active, pending : ActivePlan or None, ActivePlan or None
        The plan flown (None only while the initial plan is made), and a plan made that
        takes over at its ``t0``.
    bezier_planning_over : bool
        The Dubins fallback was entered: no Bézier replanning any more (Sec. II.D; with
        ``dubins_refresh`` the Dubins path is still re-solved).
    last_replan, last_plan_made, last_retry, last_kept : float
        Times of the last replan of any kind (periodic attempts that kept the plan
        included), of the last plan made to be flown, of the last circle retry, and of
        the last tracking-error replan whose result was not flown (``keep_bezier``), s.
    planner_timed_out : bool
        A flown planner call stopped on its wall-clock cap.
    wind_mean : list
        The estimate low-passed over ``GlideSettings.homing_mean_filter_s`` (only with
        ``homing_gust_reversion``), m/s.
    wind_lp : list
        Low-passed wind estimate for the crab, m/s.
    ct_lp : float
        Low-passed cross-track correction, rad.
    psi_nav : float
        Sensed yaw, unwrapped, rad.
    d_err : float
        Tracking error of Eq. 13 this step, m.
    t_flare : float or None
        When the flare began, s.
    glide_ds : float
        Symmetric brake of the glide-slope control this step (0 when off).
    t_glide : float or None
        When the glide-slope control of the final approach began, s.
    homing : bool
        The homing approach has taken over (no more plans).
    homing_check, homing_ds, homing_side : float, float, int
        Time of the last hand-over check (s), the homing law's symmetric brake, and the
        side of its zig-zag.
    wind : WindSample or None
        The true wind at the vehicle this step (``environment.wind``).
    wind_plan : list
        The planner's wind: the estimate, low-passed over ``plan_wind_filter_s``, m/s.
    wind_app : list
        The final approach's wind, low-passed over ``approach_wind_filter_s``, m/s.
    u : ndarray
        The plant's inputs this step (``vehicle.sixdof`` layout).
    cmd : ndarray (2,)
        Brake commands (left, right) before the actuators.
    handoff_altitude_m : float
        Altitude of the hand-off to terminal guidance, m: Eq. 14 scales d_max by the
        height over it.
    phase : int
        The flight phase now (``sim.release.PHASE_CODES``: its history channel).
    wind_slow : list
        The release guidance's slow wind estimate (``sim.release.WIND_FILTER_S``), m/s.
    end : str or None
        Why the flight ended: "ground contact", "time limit", "error".
    impact : tuple or None
        (time s, interpolated state, terrain height m) of ground contact.
    """

    t: float
    k: int
    x: np.ndarray
    x_prev: np.ndarray
    active: ActivePlan | None
    brakes: np.ndarray = field(default_factory=lambda: np.zeros(2))
    ground_prev: float = math.nan
    pending: ActivePlan | None = None
    bezier_planning_over: bool = False
    last_replan: float = 0.0
    last_plan_made: float = 0.0
    last_retry: float = 0.0
    last_kept: float = -math.inf
    planner_timed_out: bool = False
    wind_lp: list = field(default_factory=lambda: [0.0, 0.0])
    wind_mean: list = field(default_factory=lambda: [0.0, 0.0])
    ct_lp: float = 0.0
    psi_nav: float = 0.0
    d_err: float = 0.0
    t_flare: float | None = None
    glide_ds: float = 0.0
    t_glide: float | None = None
    homing: bool = False
    homing_check: float = -1.0
    homing_ds: float = 0.0
    homing_side: int = 1
    wind: object = None
    wind_plan: list = field(default_factory=lambda: [0.0, 0.0])
    wind_app: list = field(default_factory=lambda: [0.0, 0.0])
    u: np.ndarray = field(default_factory=lambda: np.zeros(sd.N_INPUTS))
    cmd: np.ndarray = field(default_factory=lambda: np.zeros(2))
    handoff_altitude_m: float = math.nan
    phase: int = PHASE_CODES["terminal"]
    wind_slow: list = field(default_factory=lambda: [0.0, 0.0])
    end: str | None = None
    impact: tuple | None = None


@dataclass(frozen=True)
class FlightUpdate:
    """What a flight produced since the previous update (:meth:`Flight.updates`).

    Attributes
    ----------
    t_s : float
        Simulation time at the update, s.
    plans : tuple of PlanRecord
    events : tuple of Event
    history : dict of str → ndarray
        The history samples recorded since the previous update.
    done : bool
        The flight has ended (:meth:`Flight.result` is available).
    """

    t_s: float
    plans: tuple
    events: tuple
    history: dict
    done: bool



def make_controller(fit: VehicleFit, dt: float, g: GuidanceSettings) -> MPCController:
    """A fresh controller for one run (its own command-hold state); its gains (Eq. 20)
    are computed once per configuration and shared read-only (``control.mpc.mpc_gains``)."""
    return MPCController(MPCConfig(turn_model=TurnModel.from_fit(fit), dt_s=dt,
                                   horizon_s=g.mpc.horizon_s, preturn_s=g.mpc.preturn_s))
