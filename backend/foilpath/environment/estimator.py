"""Wind estimators: what the planner is told the wind is.

* :class:`TrueWindEstimator` — perfect knowledge of the current horizontal wind (the
  paper's nominal case, Fowler & Rogers Sec. IV).
* :class:`MovingAverageEstimator` — Fowler & Rogers Sec. IV: a 4 s moving average of the
  true wind plus Gaussian noise with σ = 10 % of the true wind magnitude, on each
  component (the damaged copy prints "1%"; notes §12 read it as 10 %).
* :class:`GnssWindEstimator` — the wind from the (sensed) GNSS ground velocity as the
  vehicle turns: least squares over a window, after Cho, Kim, Lee & Kee (2011), "Wind
  estimation and airspeed calibration using a UAV with a single-antenna GPS receiver and
  pitot tube", IEEE Trans. Aerospace and Electronic Systems 47(1), 109-117.  It never
  sees the true wind.
* :class:`.heading_estimator.HeadingWindEstimator` — the wind triangle from GNSS velocity,
  the sensed heading and the identified airspeed, w = v_g − V_a (cos ψ, sin ψ), filtered
  by a two-state linear Kalman filter whose process noise is the Dryden gust model's;
  it falls back to the least-squares fit when the heading is absent or found biased
  (docs/sensing.md, "The heading-aided wind estimator").  It never sees the true wind.

The first two are updated by the simulator once per step with the true horizontal wind at
the vehicle; the GNSS one is fed the navigation solution through
:meth:`~WindEstimator.observe`.  All are read by the planner whenever it (re)plans.

Noise timing (MovingAverageEstimator): one independent pair of N(0, 1) deviates is drawn
at **every** :meth:`~MovingAverageEstimator.update` and held until the next update, scaled
by ``noise_fraction × |true wind at that update|``.  :meth:`~WindEstimator.estimate` is a
pure read: reading it twice returns the same value, and how often (or whether) it is read
never changes later draws, so logging or extra reads cannot change a run.  Reads more
than one update apart see independent noise, as with a fresh draw per read.
"""

from __future__ import annotations

import abc
import math
from collections import deque
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from ..declare import setting
from .normals import NormalStream


class WindEstimate(NamedTuple):
    """Estimated horizontal wind, m/s (direction the air moves to)."""

    w_n: float
    w_e: float


class WindEstimator(abc.ABC):
    """Interface: fed the true wind once per step, read by the planner."""

    @abc.abstractmethod
    def update(self, t: float, true_wind_ne: tuple[float, float], dt: float) -> None:
        """Take the true horizontal wind at time ``t``.

        Parameters
        ----------
        t : float
            Time from hand-off, s (increasing between calls).
        true_wind_ne : (float, float)
            True (w_n, w_e) at the vehicle, m/s (a ``WindSample`` is accepted; its w_up
            is ignored).
        dt : float
            Length of the step this sample stands for, s: it covers (t − dt, t].
        """

    def observe(self, t: float, v_ground_ne: tuple[float, float], yaw_rad: float,
                airspeed_mps: float | None = None, sideslip_rad: float = 0.0) -> None:
        """Take a navigation sample (sensed ground velocity, m/s, and heading, rad) at
        time ``t``, s, with the identified horizontal airspeed then (m/s; None: the
        estimator's own) and the identified sideslip (air-velocity direction − heading,
        rad).  Estimators of the true wind ignore it."""
        return None

    def accepts_sample(self, t: float) -> bool:
        """False when :meth:`observe` at time ``t`` (s) would ignore the sample for its
        time alone (decimation): the caller may then skip the call and the work of its
        arguments.  True here (every sample is looked at)."""
        return True

    @property
    def uses_navigation(self) -> bool:
        """True when the estimate comes from :meth:`observe`, not from the true wind."""
        return False

    @property
    def uses_airspeed(self) -> bool:
        """True when :meth:`observe` should be given the identified airspeed and
        sideslip."""
        return False

    @abc.abstractmethod
    def estimate(self) -> WindEstimate:
        """Current estimate (w_n, w_e), m/s.  Raises RuntimeError before any update."""

    def to_json(self) -> dict:
        """The estimator's specification (the dict :func:`make_estimator` accepts)."""
        return {"kind": "unknown"}


class TrueWindEstimator(WindEstimator):
    """Perfect knowledge: the estimate is the last true wind given to :meth:`update`."""

    __slots__ = ("_w",)

    def __init__(self) -> None:
        self._w: WindEstimate | None = None

    def update(self, t: float, true_wind_ne: tuple[float, float], dt: float) -> None:
        self._w = WindEstimate(float(true_wind_ne[0]), float(true_wind_ne[1]))

    def estimate(self) -> WindEstimate:
        if self._w is None:
            raise RuntimeError("estimate() called before any update()")
        return self._w

    def to_json(self) -> dict:
        return {"kind": "true"}


class MovingAverageEstimator(WindEstimator):
    """Time-weighted moving average of the true wind plus proportional Gaussian noise.

    Parameters
    ----------
    rng : numpy.random.Generator or None
        The estimator's own generator (deviates are drawn in blocks of 4096); may be
        None only when ``noise_fraction`` is 0.
    window_s : float
        Averaging window W, s (paper: 4 s).
    noise_fraction : float
        σ of the noise on each component as a fraction of the true wind magnitude at the
        latest update (paper: 0.1).

    Notes
    -----
    Each sample ``update(t, w, dt)`` stands for the interval (t − dt, t].  The average at
    the latest time t is the time-weighted mean of the samples over the window
    (t − W, t]; the oldest sample counts only for its part inside the window.  Before a
    full window has elapsed the average is over the time seen so far.  With a constant
    step the average is the mean of the last W / dt samples, so a step in the true wind
    is followed linearly over one window.  Noise is drawn per update (module docstring).
    """

    def __init__(self, rng: np.random.Generator | None, window_s: float = 4.0,
                 noise_fraction: float = 0.1) -> None:
        if not (window_s > 0.0 and math.isfinite(window_s)):
            raise ValueError(f"window_s must be positive, got {window_s!r}")
        if not (0.0 <= noise_fraction < 10.0):
            raise ValueError(f"noise_fraction must be in [0, 10), got {noise_fraction!r}")
        if noise_fraction > 0.0 and not isinstance(rng, np.random.Generator):
            raise TypeError("a noisy estimator needs an explicit numpy Generator")
        self.window_s = float(window_s)
        self.noise_fraction = float(noise_fraction)
        self._rng = rng
        self._draws = NormalStream(self._rng)
        self._q: deque = deque()  # (t_end, dt, w_n, w_e)
        self._sn = self._se = self._sw = 0.0
        self._t: float | None = None
        self._noise = (0.0, 0.0)
        self._n_updates = 0
        self._est: WindEstimate | None = None  # estimate() until the next update

    def _normal(self) -> float:
        return self._draws()

    def update(self, t: float, true_wind_ne: tuple[float, float], dt: float) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        t_prev = self._t
        if t_prev is not None and t <= t_prev:
            raise ValueError(f"update times must increase: {t} after {t_prev}")
        w_n, w_e = float(true_wind_ne[0]), float(true_wind_ne[1])
        self._t = t
        self._est = None
        q = self._q
        q.append((t, dt, w_n, w_e))
        # the running sums in locals, in the same order of operations
        sn = self._sn + w_n * dt
        se = self._se + w_e * dt
        sw = self._sw + dt
        start = t - self.window_s
        while q[0][0] <= start:
            _, d, a, b = q.popleft()
            sn -= a * d
            se -= b * d
            sw -= d
        self._n_updates = n_up = self._n_updates + 1
        if n_up % 65536 == 0:  # re-sum now and then: no drift in long runs
            sn = sum(s[2] * s[1] for s in q)
            se = sum(s[3] * s[1] for s in q)
            sw = sum(s[1] for s in q)
        self._sn, self._se, self._sw = sn, se, sw
        if self.noise_fraction > 0.0:
            s = self.noise_fraction * math.hypot(w_n, w_e)
            n1, n2 = self._draws.take(2)
            self._noise = (s * n1, s * n2)

    def average(self) -> WindEstimate:
        """Noise-free moving average over the window, m/s."""
        return WindEstimate(*self._mean())

    def _mean(self) -> tuple[float, float]:
        """:meth:`average` as a plain tuple, m/s."""
        q = self._q
        if not q:
            raise RuntimeError("estimate() called before any update()")
        t0, d0, a0, b0 = q[0]
        cut = d0 - (t0 - max(t0 - d0, self._t - self.window_s))  # part outside the window
        w = self._sw - cut
        return (self._sn - cut * a0) / w, (self._se - cut * b0) / w

    def estimate(self) -> WindEstimate:
        e = self._est
        if e is None:  # computed once per update (a pure function of the state)
            m_n, m_e = self._mean()
            e = self._est = WindEstimate(m_n + self._noise[0], m_e + self._noise[1])
        return e

    def to_json(self) -> dict:
        return {"kind": "moving-average", "window_s": self.window_s,
                "noise_fraction": self.noise_fraction}


MAX_REJECTION_ROUNDS = 5
"""Most re-fits of :class:`GnssWindEstimator` after dropping outliers."""


class GnssWindEstimator(WindEstimator):
    """Horizontal wind from GNSS ground velocity over a window of headings (least squares).

    Cho, Kim, Lee & Kee (2011), IEEE Trans. Aerospace and Electronic Systems 47(1):
    with a constant wind w and a constant horizontal airspeed V_a over the window, every
    ground-velocity sample v_g satisfies |v_g − w|² = V_a², i.e.

        v_n² + v_e² = 2 w_n v_n + 2 w_e v_e + (V_a² − |w|²),

    linear in θ = (w_n, w_e, V_a² − |w|²).  The window's samples are solved for θ by
    least squares; the airspeed is not needed (it comes out as
    V_a = √(θ₃ + |w|²), :attr:`airspeed_estimate`).  The fit is only determined once the
    ground velocity has turned: it is used when the ground-velocity directions in the
    window span at least ``min_heading_spread_deg``.  Until then (and whenever the spread
    is too small) the estimate is the direct wind triangle with the known airspeed,
    w = v_g − V_a (cos ψ, sin ψ) (ψ the sensed heading), taken as the median over the last
    ``triangle_window_s`` of samples; with no known airspeed the last fitted value is held
    (zero before any fit).

    Outliers: after the first fit, samples whose residual exceeds ``outlier_sigma`` times
    a robust scale (1.4826 × the median absolute residual of the samples kept) are dropped
    and the fit is made again, until the kept set stops changing (at most
    :data:`MAX_REJECTION_ROUNDS` re-fits); the triangle fallback is a median, robust by
    itself.

    Parameters
    ----------
    window_s : float
        Length of the sample window, s.
    sample_period_s : float
        Samples closer than this to the previous one are ignored (decimation of a
        step-rate feed), s.
    min_heading_spread_deg : float
        Smallest spread of ground-velocity directions in the window for the fit, deg.
    outlier_sigma : float
        Residual gate in robust σ; 0 switches the rejection off.
    airspeed_mps : float or None
        The known horizontal airspeed for the triangle fallback, m/s (the planner's
        V_ss by default in the simulator).
    triangle_window_s : float
        Window of the triangle fallback's median, s (at most ``window_s``).
    """

    def __init__(self, window_s: float = 30.0, sample_period_s: float = 0.2,
                 min_heading_spread_deg: float = 120.0, outlier_sigma: float = 3.0,
                 airspeed_mps: float | None = None, triangle_window_s: float = 10.0) -> None:
        for name, v, lo in (("window_s", window_s, 0.0), ("sample_period_s",
                                                          sample_period_s, -1.0),
                            ("triangle_window_s", triangle_window_s, 0.0)):
            if not (v > lo and math.isfinite(v)):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if not (0.0 < min_heading_spread_deg <= 360.0):
            raise ValueError("min_heading_spread_deg must be in (0, 360], got "
                             f"{min_heading_spread_deg!r}")
        if not (outlier_sigma >= 0.0 and math.isfinite(outlier_sigma)):
            raise ValueError(f"outlier_sigma must be >= 0, got {outlier_sigma!r}")
        if airspeed_mps is not None and not (airspeed_mps > 0.0 and math.isfinite(airspeed_mps)):
            raise ValueError(f"airspeed_mps must be positive, got {airspeed_mps!r}")
        self.window_s = float(window_s)
        self.sample_period_s = float(sample_period_s)
        self.min_heading_spread_deg = float(min_heading_spread_deg)
        self.outlier_sigma = float(outlier_sigma)
        self.airspeed_mps = None if airspeed_mps is None else float(airspeed_mps)
        self.triangle_window_s = float(triangle_window_s)
        self._q: deque = deque()  # (t, v_n, v_e, yaw)
        self._t_last = -math.inf
        self._cache: WindEstimate | None = None
        self._held = WindEstimate(0.0, 0.0)
        self.airspeed_estimate = math.nan
        self.fitted = False
        self.rejected = 0

    @property
    def uses_navigation(self) -> bool:
        return True

    def update(self, t: float, true_wind_ne: tuple[float, float], dt: float) -> None:
        """Ignored: this estimator never sees the true wind."""

    def accepts_sample(self, t: float) -> bool:
        """False when ``t`` is within ``sample_period_s`` of the previous sample kept."""
        return t >= self._t_last + self.sample_period_s - 1e-9

    def observe(self, t: float, v_ground_ne: tuple[float, float], yaw_rad: float,
                airspeed_mps: float | None = None, sideslip_rad: float = 0.0) -> None:
        """Keep a sample (``airspeed_mps`` and ``sideslip_rad`` are not used: the fit
        finds the airspeed, and the heading only serves the triangle fallback)."""
        if t < self._t_last + self.sample_period_s - 1e-9:
            return
        vn, ve = float(v_ground_ne[0]), float(v_ground_ne[1])
        if not (math.isfinite(vn) and math.isfinite(ve)):
            return
        self._t_last = t
        q = self._q
        q.append((t, vn, ve, float(yaw_rad)))
        while q[0][0] < t - self.window_s - 1e-9:
            q.popleft()
        self._cache = None

    @staticmethod
    def heading_spread_rad(angles: np.ndarray) -> float:
        """Smallest arc (rad) holding every direction in ``angles`` (rad)."""
        if angles.size < 2:
            return 0.0
        a = np.sort(np.mod(angles, 2.0 * math.pi))
        gaps = np.diff(np.concatenate([a, a[:1] + 2.0 * math.pi]))
        return float(2.0 * math.pi - gaps.max())

    def _fit(self, vn: np.ndarray, ve: np.ndarray) -> np.ndarray | None:
        a = np.column_stack([2.0 * vn, 2.0 * ve, np.ones_like(vn)])
        y = vn * vn + ve * ve
        keep = np.ones(y.size, dtype=bool)
        theta = None
        self.rejected = 0
        for _ in range(MAX_REJECTION_ROUNDS + 1):
            if keep.sum() < 4:
                return None
            theta, *_ = np.linalg.lstsq(a[keep], y[keep], rcond=None)
            if self.outlier_sigma <= 0.0:
                break
            r = np.abs(y - a @ theta)
            scale = max(1.4826 * float(np.median(r[keep])), 1e-3 * float(np.mean(y)), 1e-9)
            new = r <= self.outlier_sigma * scale
            if np.array_equal(new, keep):
                break
            keep = new
            self.rejected = int(y.size - keep.sum())
        return theta

    def estimate(self) -> WindEstimate:
        if self._cache is not None:
            return self._cache
        q = self._q
        if not q:
            raise RuntimeError("estimate() called before any observe()")
        arr = np.asarray(q, dtype=float)
        vn, ve, yaw = arr[:, 1], arr[:, 2], arr[:, 3]
        spread = self.heading_spread_rad(np.arctan2(ve, vn))
        w = None
        self.fitted = False
        if spread >= math.radians(self.min_heading_spread_deg) - 1e-12:
            theta = self._fit(vn, ve)
            if theta is not None and np.all(np.isfinite(theta)):
                w = WindEstimate(float(theta[0]), float(theta[1]))
                self.airspeed_estimate = math.sqrt(max(theta[2] + w.w_n ** 2 + w.w_e ** 2, 0.0))
                self.fitted = True
        if w is None and self.airspeed_mps is not None:
            v = self.airspeed_mps
            sel = arr[:, 0] >= arr[-1, 0] - self.triangle_window_s - 1e-9
            w = WindEstimate(float(np.median(vn[sel] - v * np.cos(yaw[sel]))),
                             float(np.median(ve[sel] - v * np.sin(yaw[sel]))))
        if w is None:
            w = self._held
        self._held = w
        self._cache = w
        return w

    def to_json(self) -> dict:
        doc = {"kind": "gnss-ls", "fit_window_s": self.window_s,
               "sample_period_s": self.sample_period_s,
               "min_heading_spread_deg": self.min_heading_spread_deg,
               "outlier_sigma": self.outlier_sigma,
               "triangle_window_s": self.triangle_window_s}
        if self.airspeed_mps is not None:
            doc["airspeed_mps"] = self.airspeed_mps
        return doc


@dataclass(frozen=True)
class MovingAverageParams:
    """Settings of the ``moving-average`` estimator (:class:`MovingAverageEstimator`).

    Attributes
    ----------
    window_s : float
        Averaging window W, s (Fowler & Rogers Sec. IV: 4 s); at least 0.01 s (shorter is
        below a simulation step, and a subnormal one divided by zero: schemathesis).
    noise_fraction : float
        σ of the noise on each component as a fraction of the true wind magnitude
        (Sec. IV: 0.1).
    """

    window_s: float = setting(4.0, unit="s", ge=0.01, le=600.0)
    noise_fraction: float = setting(0.1, ge=0.0, le=2.0, disperse=True)


@dataclass(frozen=True)
class GnssLsParams:
    """Settings of the ``gnss-ls`` estimator (:class:`GnssWindEstimator`, docs/sensing.md).

    Attributes
    ----------
    fit_window_s : float
        Length of the least-squares window of GNSS velocities, s.
    sample_period_s : float
        One sample kept every this many seconds, s.
    min_heading_spread_deg : float
        Smallest spread of ground-velocity directions for the fit, deg.
    outlier_sigma : float
        Residual gate in robust σ; 0 switches the rejection off.
    airspeed_mps : float or None
        Known airspeed of the wind-triangle fallback, m/s; null: the planner's V_ss.
    triangle_window_s : float
        Window of the wind-triangle fallback's median, s.
    """

    fit_window_s: float = setting(30.0, unit="s", gt=0.0, le=600.0)
    sample_period_s: float = setting(0.2, unit="s", gt=0.0, le=10.0)
    min_heading_spread_deg: float = setting(120.0, unit="deg", gt=0.0, le=360.0)
    outlier_sigma: float = setting(3.0, ge=0.0, le=100.0)
    airspeed_mps: float | None = setting(None, unit="m/s", gt=0.5, le=100.0)
    triangle_window_s: float = setting(10.0, unit="s", gt=0.0, le=600.0)


@dataclass(frozen=True)
class GnssHeadingParams(GnssLsParams):
    """Settings of the ``gnss-heading`` estimator (:class:`HeadingWindEstimator`,
    docs/sensing.md); the ``gnss-ls`` keys set its least-squares fallback.

    The measurement noise is not a setting here: it comes from the scenario's
    ``sensors`` (the GNSS velocity noise; the heading sensor's white noise, its bias being
    a state of the filter), zero with sensors off.

    Attributes
    ----------
    fit_window_s : float
        Length of the least-squares window of GNSS velocities, s.
    sample_period_s : float
        One sample kept every this many seconds, s.
    min_heading_spread_deg : float
        Smallest spread of ground-velocity directions for the fit, deg.
    outlier_sigma : float
        Residual gate in robust σ; 0 switches the rejection off.
    airspeed_mps : float or None
        Known airspeed of the wind-triangle fallback, m/s; null: the planner's V_ss.
    triangle_window_s : float
        Window of the wind-triangle fallback's median, s.
    gust_sigma_mps : float
        σ per axis of the gusts the Kalman filter's process noise is sized for, m/s
        (q = 2 σ² V_a / L; default: about the paper's gusts, 4 ft/s on the magnitude and
        30° on the direction at its mean wind).
    gust_length_m : float
        Gust length scale L of the process noise, m (default: τ = L / V_ss ≈ 8 s, the
        paper gusts' correlation time, on the reference vehicle).
    airspeed_sigma_mps : float
        σ of the identified airspeed's error along the heading, m/s.
    innovation_gate : float
        Kalman innovation gate in σ (2-D Mahalanobis); 0 switches it off.
    bias_gate_deg : float
        Accumulated heading bias beyond which the heading is declared biased and the
        least-squares fit is used, deg; 0: never.
    heading_bias_sigma_deg : float
        Prior σ of the filter's heading-bias state, deg; 0: no bias state (nor bias
        check).
    sideslip_sigma_deg : float
        σ of the air-velocity direction's departure from the heading plus the identified
        steady-turn sideslip (the dynamic sideslip), deg.
    airspeed_scale_sigma : float
        Prior σ of the filter's airspeed scale state k (true / identified airspeed);
        0: k fixed at 1.
    """

    gust_sigma_mps: float = setting(1.5, unit="m/s", gt=0.0, le=20.0)
    gust_length_m: float = setting(60.0, unit="m", gt=0.0, le=5000.0)
    airspeed_sigma_mps: float = setting(0.3, unit="m/s", ge=0.0, le=10.0)
    innovation_gate: float = setting(4.0, ge=0.0, le=100.0)
    bias_gate_deg: float = setting(30.0, unit="deg", ge=0.0, le=90.0)
    heading_bias_sigma_deg: float = setting(3.0, unit="deg", ge=0.0, le=90.0)
    sideslip_sigma_deg: float = setting(8.0, unit="deg", ge=0.0, le=90.0)
    airspeed_scale_sigma: float = setting(0.0, ge=0.0, le=1.0)


ESTIMATOR_KINDS = {"true": None, "moving-average": MovingAverageParams,
                   "gnss-ls": GnssLsParams, "gnss-heading": GnssHeadingParams}
"""Every estimator kind and the dataclass declaring its settings (None: it has none).
A new estimator is one entry here and its parameter dataclass: the scenario's
``estimator`` block and the campaign's ``dispersions.estimator`` follow."""

GNSS_KEYS = tuple(f.name for f in fields(GnssLsParams))
"""Keys of a ``gnss-ls`` estimator specification."""


def make_estimator(spec: dict | None, rng: np.random.Generator | None = None,
                   airspeed_mps: float | None = None, sensors=None) -> WindEstimator:
    """Estimator from a small dict specification.

    Parameters
    ----------
    spec : dict or None
        ``{"kind": "true"}`` (also for None),
        ``{"kind": "moving-average", "window_s": 4, "noise_fraction": 0.1}``
        (missing keys take the defaults of :class:`MovingAverageParams`, Fowler & Rogers
        Sec. IV) or
        ``{"kind": "gnss-ls", "fit_window_s": 30, "sample_period_s": 0.2,
        "min_heading_spread_deg": 120, "outlier_sigma": 3, "airspeed_mps": null,
        "triangle_window_s": 10}``
        (:class:`GnssWindEstimator`; defaults: :class:`GnssLsParams`) or
        ``{"kind": "gnss-heading", ...}`` (:class:`HeadingWindEstimator`: the ``gnss-ls``
        keys for its fallback and those of :class:`GnssHeadingParams`).
    rng : numpy.random.Generator or None
        The estimator's generator; needed when the noise fraction is positive.
    airspeed_mps : float or None
        Known airspeed for a ``gnss-ls`` or ``gnss-heading`` estimator whose spec gives
        none, m/s (required by ``gnss-heading`` then).
    sensors : foilpath.environment.sensors.SensorConfig or None
        The flight's sensors: a ``gnss-heading`` estimator takes its measurement noise
        from them when they are enabled (GNSS velocity noise, the heading's white noise)
        and treats a ``gnss-course`` heading as unusable; None or
        disabled: noise-free sensing.

    Returns
    -------
    WindEstimator
    """
    spec = {"kind": "true"} if spec is None else dict(spec)
    kind = spec.pop("kind", None)
    if kind == "true":
        if spec:
            raise ValueError(f"unexpected keys for estimator 'true': {sorted(spec)}")
        return TrueWindEstimator()
    if isinstance(kind, str) and kind in ESTIMATOR_KINDS:
        params = ESTIMATOR_KINDS[kind]
        extra = set(spec) - {f.name for f in fields(params)}
        if extra:
            raise ValueError(f"unexpected keys for estimator {kind!r}: {sorted(extra)}")
        p = {}
        for f in fields(params):  # missing keys: the declared defaults
            v = spec.get(f.name, f.default)
            p[f.name] = None if v is None and f.default is None else float(v)
    if kind == "moving-average":
        return MovingAverageEstimator(rng, p["window_s"], p["noise_fraction"])
    if kind == "gnss-ls":
        a = p["airspeed_mps"]
        return GnssWindEstimator(
            p["fit_window_s"], p["sample_period_s"], p["min_heading_spread_deg"],
            p["outlier_sigma"], airspeed_mps if a is None else a, p["triangle_window_s"])
    if kind == "gnss-heading":
        a = p["airspeed_mps"]
        va = airspeed_mps if a is None else a
        if va is None:
            raise ValueError("estimator 'gnss-heading' needs an airspeed: give airspeed_mps")
        fb = GnssWindEstimator(
            p["fit_window_s"], p["sample_period_s"], p["min_heading_spread_deg"],
            p["outlier_sigma"], va, p["triangle_window_s"])
        sv = sh = 0.0
        usable = True
        if sensors is not None and sensors.enabled:
            sv = sensors.gnss.velocity_noise_mps
            sh = sensors.heading.noise_deg  # the bias is the filter's own state
            usable = sensors.heading.source == "magnetometer"
        from .heading_estimator import HeadingWindEstimator  # it builds on the classes here

        return HeadingWindEstimator(
            va, p["gust_sigma_mps"], p["gust_length_m"], p["airspeed_sigma_mps"], sv, sh,
            p["innovation_gate"], bias_gate_deg=p["bias_gate_deg"], heading_usable=usable,
            fallback=fb, sample_period_s=p["sample_period_s"],
            heading_bias_sigma_deg=p["heading_bias_sigma_deg"],
            airspeed_scale_sigma=p["airspeed_scale_sigma"],
            sideslip_sigma_deg=p["sideslip_sigma_deg"])
    raise ValueError("estimator kind must be one of "
                     f"{', '.join(repr(k) for k in ESTIMATOR_KINDS)}, got {kind!r}")
