"""The ``gnss-heading`` wind estimator (docs/sensing.md): the wind triangle from the sensed
GNSS ground velocity, the sensed heading and the identified airspeed polar, filtered by a
Kalman filter with the gust model as process noise, with a heading-bias detector and the
least-squares circle fit (:class:`~foilpath.environment.estimator.GnssWindEstimator`) as
its fallback.  Built by :func:`foilpath.environment.estimator.make_estimator`.
"""

from __future__ import annotations

import math

import numpy as np

from .estimator import GnssWindEstimator, WindEstimate, WindEstimator

BIAS_DETECTOR_SIGMA_DEG = 20.0
"""Prior σ of the heading bias in :class:`HeadingWindEstimator`'s bias detector, deg."""

BIAS_PERSIST_S = 10.0
"""The bias detector's verdict must hold this long, without a break, to be declared, s
(one paper-flat flight in 20 had a transient past the gate in its first turn)."""


class _NoFit(GnssWindEstimator):
    """A fallback that keeps nothing (the bias detector's)."""

    def observe(self, t, v_ground_ne, yaw_rad, airspeed_mps=None, sideslip_rad=0.0):
        return None


_NO_FIT = _NoFit()

_EYE4 = np.eye(4)
_EYE4.flags.writeable = False
# ``np.linalg.solve``'s LAPACK gufuncs called directly (the same values, without the
# wrapper's checks and error-state context: ≈ 6 µs a call, two per sample and filter).
# A singular S gives a non-finite d² through them: the update then goes through
# ``np.linalg.solve``, which raises its LinAlgError as before.
try:  # numpy's private gufuncs; a numpy that moves them gets the public solve (same LAPACK)
    from numpy.linalg import _umath_linalg

    _SOLVE1 = _umath_linalg.solve1
    _SOLVE = _umath_linalg.solve
except (ImportError, AttributeError):  # pragma: no cover - numpy 2.4 has them
    def _SOLVE1(a, b, signature=None):
        return np.linalg.solve(a, b)

    _SOLVE = _SOLVE1


class HeadingWindEstimator(WindEstimator):
    """Wind from GNSS velocity, the sensed heading and the identified airspeed (Kalman).

    Each navigation sample is the wind triangle (Beard & McLain, "Small Unmanned
    Aircraft", Princeton 2012, Sec. 2.3, Eq. 2.10) with the air velocity from the sensed
    heading ψ, the identified sideslip β and the identified horizontal airspeed V_a (the
    planner's polars: passed to :meth:`observe` by the simulator, else ``airspeed_mps``)::

        v_g = w + k V_a u(ψ + β − b),   u(a) = (cos a, sin a),

    v_g the sensed ground velocity.  An extended Kalman filter estimates the state
    x = (w_n, w_e, b, k): the wind, the heading sensor's bias b and an airspeed scale k.
    The measurement is linear in w; it is relinearised about (b̂, k̂) at every sample
    (H = ∂h/∂x).  b and k are constants (k's random walk ``airspeed_scale_walk``); with
    a prior σ of 0 a state stays at its prior (b = 0, k = 1) and the filter is the linear
    two-state one on w.

    * **process model** of the wind: a random walk whose per-axis white-noise intensity
      is that of the first-order Dryden longitudinal gust filter, q = 2 σ_g² V_a / L
      (m²/s³).  The MIL-F-8785C spectrum Φ_u(Ω) = σ_u² (2 L_u / π) / (1 + (L_u Ω)²) is
      the output of H(s) = σ_u √(2 L_u / (π V)) / (1 + (L_u / V) s) driven by unit white
      noise, i.e. a Gauss-Markov process with τ = L / V and stationary σ², whose driving
      intensity is 2 σ² / τ (e.g. Gelb, "Applied Optimal Estimation", MIT 1974,
      Table 3.8-1).  Between samples P_ww ← P_ww + q Δt I.  A random walk (not the
      mean-reverting process) because the mean wind is unknown.
    * **measurement noise**: R = σ_v² I + V_a² (σ_ψ² + σ_β²) t tᵀ + σ_Va² u uᵀ, with
      u = u(ψ + β − b̂) and t its left normal: the GNSS velocity noise on both axes, the
      heading sensor's white noise and the dynamic sideslip across the air velocity, the
      airspeed polar's error along it.
    * **innovation gate**: a sample whose innovation ν has νᵀ S⁻¹ ν > ``innovation_gate``²
      (S = H P⁻ Hᵀ + R) is not used; after ``max_rejected`` rejections in a row the filter
      takes the sample with P⁻_ww inflated by ν νᵀ (a real wind change, not an outlier).
      A GNSS dropout (a non-finite velocity, or no samples) only grows P: the estimate
      holds and recovers at the next valid sample.

    **Fallback** (the least-squares circle fit, :class:`GnssWindEstimator`, fed the same
    samples throughout): its estimate is returned while the heading is unusable — a
    non-finite heading, the heading flagged unusable (``heading_usable`` False, e.g. a
    GNSS-course "heading"), or a heading bias beyond ``bias_gate_deg`` and beyond 3 σ of
    its uncertainty found by the bias detector for :data:`BIAS_PERSIST_S` without a
    break (:attr:`heading_biased`, latched for the flight: a compass that far off is not
    trusted).  From then the fallback's wind triangle (used while its headings do not
    spread enough for the fit) is fed the heading less the detector's newest bias
    estimate.  The detector is a second copy of the filter whose bias prior is wide
    (:data:`BIAS_DETECTOR_SIGMA_DEG`); the filter flown keeps the narrow
    ``heading_bias_sigma_deg`` (measured on paper-flat draws: a 10° prior lets its wind
    trade with the bias and the dynamic sideslip, 1.6 against 1.4 m/s RMS; a 3° one
    cannot follow a 25° bias).  The gate is wide because the detector wanders: in 20
    nominal paper-flat flights (no bias, or the sensors' 2° σ) its estimate reached up to
    23° (the dynamic sideslip is correlated over seconds, the filter takes it as white),
    so only a gross bias (≳ 35°) is declared; a smaller one
    costs up to V_a sin b of wind error.

    Parameters
    ----------
    airspeed_mps : float
        Identified horizontal airspeed used when :meth:`observe` gives none, m/s.
    gust_sigma_mps : float
        σ of the horizontal gust per axis the process noise is sized for, m/s.
    gust_length_m : float
        Gust length scale L, m (τ = L / V_a).
    airspeed_sigma_mps : float
        σ of the identified airspeed's error (polar, turns, gust response), m/s.
    velocity_noise_mps : float
        σ of the sensed GNSS velocity per axis, m/s (the sensors' setting).
    heading_sigma_deg : float
        σ of the sensed heading's white noise, deg (the sensors' setting).
    innovation_gate : float
        Innovation gate, in σ of the 2-D Mahalanobis distance; 0: off.
    max_rejected : int
        Rejections in a row after which the sample is taken (P inflated).
    bias_gate_deg : float
        Heading bias beyond which the heading is declared biased, deg; 0: never.
    heading_usable : bool
        False: the heading is not a heading (the fallback only).
    fallback : GnssWindEstimator or None
        The least-squares estimator (default: :class:`GnssWindEstimator` with
        ``airspeed_mps``).
    sample_period_s : float
        Samples closer than this to the previous one are ignored, s.
    heading_bias_sigma_deg : float
        Prior σ of the heading-bias state b, deg; 0: no bias state.
    airspeed_scale_sigma : float
        Prior σ of the airspeed-scale state k; 0: k fixed at 1.
    airspeed_scale_walk : float
        Random-walk intensity of k, 1/√s (only with a k state).
    sideslip_sigma_deg : float
        σ of the dynamic sideslip (the air velocity's direction off ψ + β), deg.
    """

    def __init__(self, airspeed_mps: float, gust_sigma_mps: float = 1.5,
                 gust_length_m: float = 60.0, airspeed_sigma_mps: float = 0.3,
                 velocity_noise_mps: float = 0.0, heading_sigma_deg: float = 0.0,
                 innovation_gate: float = 4.0, max_rejected: int = 10,
                 bias_gate_deg: float = 30.0, heading_usable: bool = True,
                 fallback: GnssWindEstimator | None = None, sample_period_s: float = 0.2,
                 heading_bias_sigma_deg: float = 3.0, airspeed_scale_sigma: float = 0.0,
                 airspeed_scale_walk: float = 0.01, sideslip_sigma_deg: float = 8.0) -> None:
        for name, v in (("airspeed_mps", airspeed_mps), ("gust_length_m", gust_length_m)):
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive, got {v!r}")
        for name, v in (("gust_sigma_mps", gust_sigma_mps),
                        ("airspeed_sigma_mps", airspeed_sigma_mps),
                        ("velocity_noise_mps", velocity_noise_mps),
                        ("heading_sigma_deg", heading_sigma_deg),
                        ("innovation_gate", innovation_gate), ("bias_gate_deg", bias_gate_deg),
                        ("sample_period_s", sample_period_s),
                        ("heading_bias_sigma_deg", heading_bias_sigma_deg),
                        ("airspeed_scale_sigma", airspeed_scale_sigma),
                        ("airspeed_scale_walk", airspeed_scale_walk),
                        ("sideslip_sigma_deg", sideslip_sigma_deg)):
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if max_rejected < 1:
            raise ValueError(f"max_rejected must be >= 1, got {max_rejected!r}")
        self.airspeed_mps = float(airspeed_mps)
        self.gust_sigma_mps = float(gust_sigma_mps)
        self.gust_length_m = float(gust_length_m)
        self.airspeed_sigma_mps = float(airspeed_sigma_mps)
        self.velocity_noise_mps = float(velocity_noise_mps)
        self.heading_sigma_deg = float(heading_sigma_deg)
        self.innovation_gate = float(innovation_gate)
        self.max_rejected = int(max_rejected)
        self.bias_gate_deg = float(bias_gate_deg)
        self.heading_usable = bool(heading_usable)
        self.sample_period_s = float(sample_period_s)
        self.heading_bias_sigma_deg = float(heading_bias_sigma_deg)
        self.airspeed_scale_sigma = float(airspeed_scale_sigma)
        self.airspeed_scale_walk = float(airspeed_scale_walk)
        self.sideslip_sigma_deg = float(sideslip_sigma_deg)
        self.fallback = (fallback if fallback is not None
                         else GnssWindEstimator(airspeed_mps=self.airspeed_mps))
        # the bias detector: the same filter with a wide prior on the bias (its wind is
        # not used; a narrow prior in the filter flown keeps its wind from trading with
        # the bias, a wide one in the detector lets a large bias show)
        self._detector = None if bias_gate_deg <= 0.0 else HeadingWindEstimator(
            airspeed_mps, gust_sigma_mps, gust_length_m, airspeed_sigma_mps,
            velocity_noise_mps, heading_sigma_deg, innovation_gate, max_rejected,
            bias_gate_deg=0.0, heading_usable=heading_usable,
            fallback=_NO_FIT, sample_period_s=sample_period_s,
            heading_bias_sigma_deg=max(BIAS_DETECTOR_SIGMA_DEG, heading_bias_sigma_deg),
            airspeed_scale_sigma=airspeed_scale_sigma,
            airspeed_scale_walk=airspeed_scale_walk, sideslip_sigma_deg=sideslip_sigma_deg)
        self._x: np.ndarray | None = None  # (w_n, w_e, b rad, k)
        self._p = np.zeros((4, 4))
        self._dq = np.zeros((4, 4))  # the prediction's diag(q, q, 0, q_k), reused
        self._est: WindEstimate | None = None  # estimate() until the next sample
        # measurement_covariance's constants (the same values, computed once)
        self._sv2 = max(self.velocity_noise_mps ** 2, 1e-8)
        self._s_psi2 = math.radians(self.heading_sigma_deg) ** 2 + \
            math.radians(self.sideslip_sigma_deg) ** 2
        self._sa2 = self.airspeed_sigma_mps ** 2
        self._gate2 = self.innovation_gate ** 2
        self._t_kf = math.nan  # time of the filter's state
        self._t_last = -math.inf
        self._n_rej = 0
        self.rejected = 0
        self.heading_biased = False
        self._over_since = math.nan
        self.using_fallback = not self.heading_usable

    @property
    def uses_navigation(self) -> bool:
        return True

    @property
    def uses_airspeed(self) -> bool:
        return True

    @property
    def heading_bias_deg(self) -> float:
        """The filter's heading-bias estimate b̂ (sensed − true heading), deg; 0 before
        any sample or without a bias state."""
        return 0.0 if self._x is None else math.degrees(float(self._x[2]))

    @property
    def airspeed_scale(self) -> float:
        """The filter's airspeed scale k̂ (true / identified airspeed); 1 before any
        sample or without a k state."""
        return 1.0 if self._x is None else float(self._x[3])

    def process_intensity(self, airspeed_mps: float) -> float:
        """q = 2 σ_g² V_a / L, the per-axis white-noise intensity, m²/s³ (class docstring)."""
        return 2.0 * self.gust_sigma_mps ** 2 * max(airspeed_mps, 0.5) / self.gust_length_m

    def measurement_covariance(self, airspeed_mps: float, course_rad: float) -> np.ndarray:
        """R of one triangle measurement with the air velocity along ``course_rad`` (class
        docstring), m²/s²."""
        c, s = math.cos(course_rad), math.sin(course_rad)
        u = np.array([c, s])
        tv = np.array([-s, c])
        sv2 = max(self.velocity_noise_mps ** 2, 1e-8)
        s_psi2 = math.radians(self.heading_sigma_deg) ** 2 + \
            math.radians(self.sideslip_sigma_deg) ** 2
        return (sv2 * np.eye(2) + airspeed_mps ** 2 * s_psi2 * np.outer(tv, tv)
                + self.airspeed_sigma_mps ** 2 * np.outer(u, u))

    def _r_entries(self, airspeed_mps: float, c: float, s: float) -> tuple:
        """:meth:`measurement_covariance`'s entries (r00, r01, r11) for the course with
        cosine ``c`` and sine ``s``: the same operations in the same order, on floats."""
        sv2, a2, b2 = self._sv2, airspeed_mps ** 2 * self._s_psi2, self._sa2
        return (sv2 * 1.0 + a2 * (-s * -s) + b2 * (c * c),
                sv2 * 0.0 + a2 * (-s * c) + b2 * (c * s),
                sv2 * 1.0 + a2 * (c * c) + b2 * (s * s))

    def covariance(self) -> np.ndarray:
        """The filter's covariance P of (w_n, w_e, b, k) (m²/s², rad², 1); a copy (zeros
        before the first sample)."""
        return self._p.copy()

    def update(self, t: float, true_wind_ne: tuple[float, float], dt: float) -> None:
        """Ignored: this estimator never sees the true wind."""

    def accepts_sample(self, t: float) -> bool:
        """False when ``t`` is within ``sample_period_s`` of the previous sample taken."""
        return t >= self._t_last + self.sample_period_s - 1e-9

    def _predict_to(self, t: float, va: float) -> None:
        if self._x is not None and t > self._t_kf:
            d = t - self._t_kf
            q = self.process_intensity(va) * d
            qk = self.airspeed_scale_walk ** 2 * d if self.airspeed_scale_sigma > 0.0 else 0.0
            dq = self._dq  # P + diag(q, q, 0, q_k), elementwise, in place (P is ours)
            dq[0, 0] = dq[1, 1] = q
            dq[3, 3] = qk
            np.add(self._p, dq, out=self._p)
            self._t_kf = t

    def observe(self, t: float, v_ground_ne: tuple[float, float], yaw_rad: float,
                airspeed_mps: float | None = None, sideslip_rad: float = 0.0) -> None:
        """Take a sample: the filter's prediction to ``t`` and, with a valid GNSS velocity
        and a usable heading, its update (class docstring; β = ``sideslip_rad``); the
        fallback is always fed (with ψ + β, less a declared bias)."""
        if t < self._t_last + self.sample_period_s - 1e-9:
            return
        self._t_last = t
        self._est = None
        va = self.airspeed_mps if airspeed_mps is None or not math.isfinite(airspeed_mps) \
            else float(airspeed_mps)
        vn, ve = float(v_ground_ne[0]), float(v_ground_ne[1])
        psi = float(yaw_rad) + float(sideslip_rad)
        if self._detector is not None:
            self._check_bias(t, v_ground_ne, yaw_rad, airspeed_mps, sideslip_rad)
        # a declared bias: the fallback's triangle takes the heading less the detector's
        # newest bias estimate
        self.fallback.observe(t, (vn, ve), psi - math.radians(self.detected_bias_deg)
                              if self.heading_biased else psi)
        self._predict_to(t, va)
        if not (math.isfinite(vn) and math.isfinite(ve)):
            return  # GNSS dropout: the covariance grows, the estimate holds
        if not (self.heading_usable and math.isfinite(psi)):
            return
        if self._x is None:
            r = self.measurement_covariance(va, psi)
            self._x = np.array([vn - va * math.cos(psi), ve - va * math.sin(psi), 0.0, 1.0])
            self._p = np.diag([0.0, 0.0, math.radians(self.heading_bias_sigma_deg) ** 2,
                               self.airspeed_scale_sigma ** 2])
            self._p[:2, :2] = r + self.gust_sigma_mps ** 2 * np.eye(2)
            self._t_kf = t
            return
        # the update on floats where numpy's values are exact elementwise operations;
        # the matrix products and solves stay numpy's (BLAS/LAPACK have their own
        # summation order): bit-identical to the straightforward numpy form
        x = self._x
        x0, x1, x2, x3 = x.tolist()
        a = psi - x2
        c, s_ = math.cos(a), math.sin(a)
        kva = x3 * va
        hm = np.array([[1.0, 0.0, kva * s_, va * c], [0.0, 1.0, -kva * c, va * s_]])
        r00, r01, r11 = self._r_entries(kva, c, s_)
        r = np.array([[r00, r01], [r01, r11]])
        nu = np.array([vn - (x0 + kva * c), ve - (x1 + kva * s_)])
        pm = self._p
        hp = hm @ pm
        s = hp @ hm.T + r
        d2 = float(nu @ _SOLVE1(s, nu, signature="dd->d"))
        checked = math.isfinite(d2)  # S is regular (or the inputs are not finite)
        if not checked:
            d2 = float(nu @ np.linalg.solve(s, nu))
        if self.innovation_gate > 0.0 and d2 > self._gate2:
            self._n_rej += 1
            self.rejected += 1
            if self._n_rej < self.max_rejected:
                return
            pm = pm.copy()  # a real change: take it, with its uncertainty on the wind
            pm[:2, :2] += np.outer(nu, nu)
            hp = hm @ pm
            s = hp @ hm.T + r
            checked = False  # a new S
        self._n_rej = 0
        # K = P⁻ Hᵀ S⁻¹ (S, P⁻ symmetric)
        k = (_SOLVE(s, hp, signature="dd->d") if checked else np.linalg.solve(s, hp)).T
        self._x = x + k @ nu
        ik = _EYE4 - k @ hm
        self._p = ik @ pm @ ik.T + k @ r @ k.T  # Joseph form

    def _check_bias(self, t, v_ground_ne, yaw_rad, airspeed_mps, sideslip_rad) -> None:
        det = self._detector
        det.observe(t, v_ground_ne, yaw_rad, airspeed_mps, sideslip_rad)
        if det._x is None or self.heading_biased:
            return
        b, sb = float(det._x[2]), math.sqrt(max(det._p[2, 2], 0.0))
        if not (abs(b) > math.radians(self.bias_gate_deg) and abs(b) > 3.0 * sb):
            self._over_since = math.nan
        elif math.isnan(self._over_since):
            self._over_since = t
        elif t - self._over_since >= BIAS_PERSIST_S - 1e-9:
            self.heading_biased = True

    @property
    def detected_bias_deg(self) -> float:
        """The bias detector's estimate, deg (NaN without a detector)."""
        if self._detector is None:
            return math.nan
        return self._detector.heading_bias_deg

    def estimate(self) -> WindEstimate:
        e = self._est
        if e is not None:  # nothing changed since the last sample taken
            return e
        self.using_fallback = (not self.heading_usable or self.heading_biased
                               or self._x is None)
        if self.using_fallback:
            e = self.fallback.estimate()
        else:
            e = WindEstimate(float(self._x[0]), float(self._x[1]))
        self._est = e
        return e

    def to_json(self) -> dict:
        fb = self.fallback.to_json()
        fb.pop("kind")
        fb.pop("airspeed_mps", None)
        return {"kind": "gnss-heading", **fb, "gust_sigma_mps": self.gust_sigma_mps,
                "gust_length_m": self.gust_length_m,
                "airspeed_sigma_mps": self.airspeed_sigma_mps,
                "innovation_gate": self.innovation_gate,
                "bias_gate_deg": self.bias_gate_deg,
                "heading_bias_sigma_deg": self.heading_bias_sigma_deg,
                "sideslip_sigma_deg": self.sideslip_sigma_deg,
                "airspeed_scale_sigma": self.airspeed_scale_sigma}
