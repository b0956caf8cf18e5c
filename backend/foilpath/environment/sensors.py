"""Navigation sensor models: what the guidance and the MPC read when sensors are on.

Three sensors, each with its own explicitly passed generator (the simulator spawns them
from the scenario's seed, docs/sensing.md):

* :class:`GnssConfig` — horizontal position and ground velocity: white noise, a bias
  that starts from N(0, σ₀²) and then walks (random walk, σ per √s), a fix rate and a
  latency (a fix of the state at t_k is delivered at t_k + latency).
* :class:`BaroConfig` — barometric altitude above the target's ground: white noise, a
  constant bias (the reference-pressure error, drawn once per flight) and a drift (a rate
  drawn once per flight; temperature drift of the sensor over the descent).
* :class:`HeadingConfig` — heading from a magnetometer (white noise plus a constant bias:
  residual calibration / declination error) or from the GNSS course over ground
  (``atan2(v_e, v_n)`` of the sensed ground velocity: in wind it is the course, not the
  heading, and that difference is real).

Defaults are typical of small-UAV hardware (docs/sensing.md cites where each figure
comes from; they were not checked against the data sheets offline).  Between GNSS fixes
the sensed position is the latest delivered fix dead-reckoned with that fix's velocity
over its age (latency included), the usual navigation-filter output at the step rate.
The yaw rate used by the MPC is the gyro's, modelled as exact (rate gyros are far better
than the heading sources here).

Draw order (fixed, so a run is bit-identical for a seed): at construction the GNSS
position bias (2), velocity bias (2), the barometer bias and drift rate (2), the heading
bias (1); per GNSS fix four white-noise draws (position n, e; velocity n, e) then four
random-walk increments (position n, e; velocity n, e); per barometer sample one draw;
per magnetometer sample one draw.  Each sensor has its own generator, so changing one
sensor's rate or noise never changes another's draws.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..declare import setting
from .normals import NormalStream

HEADING_SOURCES = ("magnetometer", "gnss-course")
"""``HeadingConfig.source`` values."""


@dataclass(frozen=True)
class GnssConfig:
    """GNSS receiver model (per horizontal axis).

    Attributes
    ----------
    position_noise_m : float
        White noise on each position fix, σ per axis, m.
    position_bias_m : float
        σ of the initial position bias per axis, m.
    position_bias_walk_m_per_sqrt_s : float
        Random-walk intensity of the position bias, m/√s.
    velocity_noise_mps : float
        White noise on each velocity fix, σ per axis, m/s.
    velocity_bias_walk_mps_per_sqrt_s : float
        Random-walk intensity of a velocity bias (starts at 0), m/s/√s.
    rate_hz : float
        Fix rate, Hz.
    latency_s : float
        A fix of the state at t_k is delivered at t_k + latency, s.
    """

    position_noise_m: float = setting(0.5, unit="m", ge=0.0, le=100.0, disperse=True)
    position_bias_m: float = setting(2.0, unit="m", ge=0.0, le=1000.0, disperse=True)
    position_bias_walk_m_per_sqrt_s: float = setting(0.05, unit="m/√s", ge=0.0, le=10.0,
                                                     disperse=True)
    velocity_noise_mps: float = setting(0.05, unit="m/s", ge=0.0, le=10.0, disperse=True)
    velocity_bias_walk_mps_per_sqrt_s: float = setting(0.002, unit="m/s/√s", ge=0.0, le=1.0,
                                                       disperse=True)
    rate_hz: float = setting(5.0, unit="Hz", gt=0.0, le=100.0, disperse=True)
    latency_s: float = setting(0.1, unit="s", ge=0.0, le=5.0, disperse=True)


@dataclass(frozen=True)
class BaroConfig:
    """Barometric altimeter model.

    Attributes
    ----------
    noise_m : float
        White noise per sample, σ, m.
    bias_m : float
        σ of the constant bias (reference-pressure error at the target), m.
    drift_mps : float
        σ of a constant drift rate drawn once per flight, m/s.
    rate_hz : float
        Sample rate, Hz.
    """

    noise_m: float = setting(0.3, unit="m", ge=0.0, le=100.0, disperse=True)
    bias_m: float = setting(1.0, unit="m", ge=0.0, le=1000.0, disperse=True)
    drift_mps: float = setting(0.005, unit="m/s", ge=0.0, le=1.0, disperse=True)
    rate_hz: float = setting(25.0, unit="Hz", gt=0.0, le=200.0, disperse=True)


@dataclass(frozen=True)
class HeadingConfig:
    """Heading source.

    Attributes
    ----------
    source : {"magnetometer", "gnss-course"}
        Magnetometer heading, or the course over ground of the sensed GNSS velocity
        (updated at the GNSS fixes).
    noise_deg : float
        White noise per sample, σ, deg.
    bias_deg : float
        σ of the constant bias drawn once per flight, deg (magnetometer only).
    rate_hz : float
        Magnetometer sample rate, Hz.
    """

    source: str = setting("magnetometer", choices=HEADING_SOURCES)
    noise_deg: float = setting(1.0, unit="deg", ge=0.0, le=90.0, disperse=True)
    bias_deg: float = setting(2.0, unit="deg", ge=0.0, le=90.0, disperse=True)
    rate_hz: float = setting(10.0, unit="Hz", gt=0.0, le=200.0, disperse=True)


@dataclass(frozen=True)
class SensorConfig:
    """All navigation sensors.  ``enabled`` False: the guidance reads the true state."""

    enabled: bool = setting(False, doc="navigation sensors on; false: the guidance reads "
                            "the true state")
    gnss: GnssConfig = field(default_factory=GnssConfig)
    baro: BaroConfig = field(default_factory=BaroConfig)
    heading: HeadingConfig = field(default_factory=HeadingConfig)

    def __post_init__(self) -> None:
        g, b, h = self.gnss, self.baro, self.heading
        for name, v in (("gnss.position_noise_m", g.position_noise_m),
                        ("gnss.position_bias_m", g.position_bias_m),
                        ("gnss.position_bias_walk_m_per_sqrt_s",
                         g.position_bias_walk_m_per_sqrt_s),
                        ("gnss.velocity_noise_mps", g.velocity_noise_mps),
                        ("gnss.velocity_bias_walk_mps_per_sqrt_s",
                         g.velocity_bias_walk_mps_per_sqrt_s),
                        ("gnss.latency_s", g.latency_s), ("baro.noise_m", b.noise_m),
                        ("baro.bias_m", b.bias_m), ("baro.drift_mps", b.drift_mps),
                        ("heading.noise_deg", h.noise_deg), ("heading.bias_deg", h.bias_deg)):
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        for name, v in (("gnss.rate_hz", g.rate_hz), ("baro.rate_hz", b.rate_hz),
                        ("heading.rate_hz", h.rate_hz)):
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if h.source not in HEADING_SOURCES:
            raise ValueError(f"heading.source must be 'magnetometer' or 'gnss-course', "
                             f"got {h.source!r}")

    @classmethod
    def from_spec(cls, spec: dict | None) -> SensorConfig:
        """Configuration from a plain dict ``{"enabled", "gnss": {...}, "baro": {...},
        "heading": {...}}`` (missing keys take the defaults; None: sensors off)."""
        if spec is None:
            return cls()
        spec = dict(spec)
        extra = set(spec) - {"enabled", "gnss", "baro", "heading"}
        if extra:
            raise ValueError(f"unexpected sensor keys: {sorted(extra)}")
        return cls(enabled=bool(spec.get("enabled", False)),
                   gnss=GnssConfig(**(spec.get("gnss") or {})),
                   baro=BaroConfig(**(spec.get("baro") or {})),
                   heading=HeadingConfig(**(spec.get("heading") or {})))


class NavSolution(NamedTuple):
    """What the guidance reads (local frame, SI).

    ``north_m, east_m`` the position, ``altitude_m`` above the target's ground,
    ``v_north_mps, v_east_mps`` the ground velocity, ``yaw_rad`` the heading,
    ``fix_t_s`` the time of the state the latest delivered GNSS fix measured (NaN before
    the first), ``new_fix`` True on the step a new GNSS fix was delivered.
    """

    north_m: float
    east_m: float
    altitude_m: float
    v_north_mps: float
    v_east_mps: float
    yaw_rad: float
    fix_t_s: float
    new_fix: bool


class NavSensors:
    """The sensor models of one flight, stepped by the simulator.

    Parameters
    ----------
    config : SensorConfig
    rngs : sequence of three numpy.random.Generator
        The GNSS, barometer and heading generators (in that order).
    """

    def __init__(self, config: SensorConfig, rngs) -> None:
        rngs = list(rngs)
        if len(rngs) != 3 or not all(isinstance(r, np.random.Generator) for r in rngs):
            raise TypeError("NavSensors needs three explicit numpy Generators "
                            "(GNSS, barometer, heading)")
        self.config = config
        self._g = NormalStream(rngs[0])
        self._b = NormalStream(rngs[1])
        self._h = NormalStream(rngs[2])
        g, b, h = config.gnss, config.baro, config.heading
        self._pbias = [g.position_bias_m * self._g(), g.position_bias_m * self._g()]
        self._vbias = [0.0 * self._g(), 0.0 * self._g()]  # drawn for a fixed order; start 0
        self._baro_bias = b.bias_m * self._b()
        self._baro_drift = b.drift_mps * self._b()
        self._hdg_bias = math.radians(h.bias_deg) * self._h()
        self._next_fix = 0.0
        self._queue: deque = deque()  # (deliver_t, t_meas, n, e, vn, ve)
        self._fix: tuple | None = None
        self._next_baro = 0.0
        self._baro = math.nan
        self._next_mag = 0.0
        self._mag = math.nan
        self._course = math.nan
        # per-step constants (the same values the expressions below computed each step)
        self._fix_period = 1.0 / g.rate_hz
        sq = math.sqrt(self._fix_period)
        self._pwalk = g.position_bias_walk_m_per_sqrt_s * sq
        self._vwalk = g.velocity_bias_walk_mps_per_sqrt_s * sq
        self._baro_period = 1.0 / b.rate_hz
        self._mag_period = 1.0 / h.rate_hz
        self._hdg_noise = math.radians(h.noise_deg)
        self._magnetometer = h.source == "magnetometer"

    def update(self, t: float, north_m: float, east_m: float, altitude_m: float,
               v_north_mps: float, v_east_mps: float, yaw_rad: float) -> NavSolution:
        """Take the true state at time ``t`` (s) and return what the sensors give.

        Parameters are the true position (m), altitude above the target's ground (m),
        ground velocity (m/s) and yaw (rad).  Before the first fix is delivered the
        sensed position is that first fix's measurement extrapolated (the receiver's
        solution at hand-off is taken as known: the carrier hands it over).
        """
        new_fix = False
        queue = self._queue
        if t >= self._next_fix - 1e-9:
            g, draw = self.config.gnss, self._g
            pb, vb = self._pbias, self._vbias
            n = north_m + pb[0] + g.position_noise_m * draw()
            e = east_m + pb[1] + g.position_noise_m * draw()
            vn = v_north_mps + vb[0] + g.velocity_noise_mps * draw()
            ve = v_east_mps + vb[1] + g.velocity_noise_mps * draw()
            pb[0] += self._pwalk * draw()
            pb[1] += self._pwalk * draw()
            vb[0] += self._vwalk * draw()
            vb[1] += self._vwalk * draw()
            queue.append((t + g.latency_s, t, n, e, vn, ve))
            self._next_fix += self._fix_period
            if self._fix is None:  # hand-off: the first solution is known at once
                self._fix = queue[0]
        while queue and queue[0][0] <= t + 1e-9:
            self._fix = queue.popleft()
            new_fix = True
        _, tm, fn, fe, fvn, fve = self._fix
        age = t - tm
        sn, se = fn + fvn * age, fe + fve * age
        if new_fix or math.isnan(self._course):
            self._course = math.atan2(fve, fvn)
        if t >= self._next_baro - 1e-9:
            self._baro = altitude_m + self._baro_bias + self._baro_drift * t + \
                self.config.baro.noise_m * self._b()
            self._next_baro += self._baro_period
        if self._magnetometer:
            if t >= self._next_mag - 1e-9:
                psi = yaw_rad + self._hdg_bias + self._hdg_noise * self._h()
                self._mag = (psi + math.pi) % (2.0 * math.pi) - math.pi
                self._next_mag += self._mag_period
        elif new_fix or math.isnan(self._mag):
            c = self._course + self._hdg_noise * self._h()
            self._mag = (c + math.pi) % (2.0 * math.pi) - math.pi
        return NavSolution(sn, se, self._baro, fvn, fve, self._mag, tm, new_fix)

