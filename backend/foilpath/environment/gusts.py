"""Gusts as stated in Fowler & Rogers' Monte Carlo (Sec. IV): the wind magnitude is
perturbed with σ = 4 ft/s (1.2192 m/s) and its direction with σ = 30° about the nominal
wind.

The paper gives the two standard deviations only.  Here each perturbation is a
first-order Gauss–Markov (Ornstein–Uhlenbeck) process with a correlation time τ,
discretised exactly::

    x_{k+1} = a x_k + σ sqrt(1 − a²) n_k,   a = exp(−Δt / τ),  n_k ~ N(0, 1)

so the stationary σ does not depend on the step Δt.  The initial state is drawn from
the stationary distribution, so the statistics hold from t = 0.

Default correlation time τ = 8 s, for both magnitude and direction (the scenario
schema's ``correlation_time_s`` default), because (i) the descent from the paper's 500 ft
hand-off takes ≈ 37 s (13.5 ft/s), so the Monte Carlo sees about four independent gust
episodes per drop rather than one constant bias; (ii) it is twice the estimator's 4 s
moving-average window (Sec. IV), so the estimate follows the gusts with a lag that
matters but does not average them away; (iii) it is well above the 2.5 s MPC horizon and
the 1 s replanning lead, so a gust is quasi-steady for the inner loop, as the planner
assumes; (iv) it stays below the 18–30 s Dryden longitudinal time scale L_u / V of this
vehicle at 30–100 m, the other gust model offered.  It is a parameter for the Monte
Carlo study to vary.

The perturbed wind is ``(|W̄| + δm) (cos(χ̄ + δχ), sin(χ̄ + δχ))``, χ̄ the direction the
mean wind moves to.  δm is not clipped: when |W̄| + δm < 0 the vector points the other
way (a gust reversing a light wind), which keeps the wind a continuous function of the
state.  With a calm mean wind the reference direction is ``calm_direction_rad``.

``time_scale="dryden"`` reads Sec. IV.B's "Dryden model" for the time scales too: the
correlation times are then the low-altitude Dryden ones, τ_m = L_u(h) / V and
τ_χ = L_v(h) / V (MIL-F-8785C, h the height above the local ground clamped to 10-1000 ft,
V the airspeed; :func:`foilpath.environment.dryden.low_altitude_scales`), recomputed every
step: ≈ 38 s at the paper's 500 ft hand-off, 20 s at 100 ft, 6 s at 20 ft for this
vehicle.  The step is the same exact OU step with a = exp(−Δt/τ(h)), so the stationary σ
still does not depend on Δt or h.  (Dryden's lateral filter is second order; the
direction process keeps the first-order form with the lateral scale.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from foilpath.units import FT

from .dryden import DrydenConfig, low_altitude_scales
from .normals import NormalStream

TIME_SCALES = ("fixed", "dryden")
"""``PaperGustConfig.time_scale`` values."""

MIN_AIRSPEED_MPS = 1.0
"""Airspeed floor of the Dryden time scales τ = L / V, m/s."""


def dryden_time_scales(height_agl_m: float, airspeed_mps: float) -> tuple[float, float]:
    """(τ_m, τ_χ) = (L_u / V, L_v / V) of MIL-F-8785C at ``height_agl_m``, s.

    The lengths do not depend on the intensity; V is floored at ``MIN_AIRSPEED_MPS``.
    """
    sc = low_altitude_scales(height_agl_m, 1.0, "MIL-F-8785C")
    v = max(airspeed_mps, MIN_AIRSPEED_MPS)
    return sc.L_u_m / v, sc.L_v_m / v


def ou_coefficients(dt: float, tau_s: float) -> tuple[float, float]:
    """Exact OU step coefficients (a, sqrt(1 − a²)) for step ``dt`` and time ``tau_s``, s."""
    x = dt / tau_s
    return math.exp(-x), math.sqrt(-math.expm1(-2.0 * x))


@dataclass(frozen=True)
class PaperGustConfig:
    """Magnitude / direction gusts of Fowler & Rogers Sec. IV.

    Attributes
    ----------
    sigma_speed_mps : float
        σ of the wind-magnitude perturbation, m/s (paper: 4 ft/s).
    sigma_direction_rad : float
        σ of the wind-direction perturbation, rad (paper: 30°).
    tau_speed_s : float
        Correlation time of the magnitude perturbation, s (not in the paper; default 8 s,
        reasons in the module docstring).
    tau_direction_s : float
        Correlation time of the direction perturbation, s (default 8 s).
    calm_direction_rad : float
        Reference direction used when the mean wind is exactly zero, rad clockwise from
        north.
    time_scale : {"fixed", "dryden"}
        ``"fixed"``: the correlation times above.  ``"dryden"``: L_u(h) / V and
        L_v(h) / V each step (module docstring); the two ``tau`` fields are then unused.
    """

    sigma_speed_mps: float = 4.0 * FT
    sigma_direction_rad: float = math.radians(30.0)
    tau_speed_s: float = 8.0
    tau_direction_s: float = 8.0
    calm_direction_rad: float = 0.0
    time_scale: str = "fixed"

    def __post_init__(self) -> None:
        if self.time_scale not in TIME_SCALES:
            raise ValueError(f"time_scale must be one of {TIME_SCALES}, got "
                             f"{self.time_scale!r}")
        for name in ("sigma_speed_mps", "sigma_direction_rad"):
            if not (0.0 <= getattr(self, name) < 1e3):
                raise ValueError(f"{name} must be in [0, 1000), got {getattr(self, name)!r}")
        for name in ("tau_speed_s", "tau_direction_s"):
            if not (0.0 < getattr(self, name) < 1e6):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")

    def to_json(self) -> dict:
        return {"kind": "paper", "sigma_speed_mps": self.sigma_speed_mps,
                "sigma_direction_deg": math.degrees(self.sigma_direction_rad),
                "tau_speed_s": self.tau_speed_s, "tau_direction_s": self.tau_direction_s,
                "calm_direction_deg": math.degrees(self.calm_direction_rad),
                "time_scale": self.time_scale}


class PaperGusts:
    """Stateful magnitude/direction gust process, stepped once per simulation step.

    Parameters
    ----------
    config : PaperGustConfig
    rng : numpy.random.Generator
        The process's own generator; deviates are drawn in blocks of 4096, so do not
        share it.  Same seed → bit-identical output.
    """

    __slots__ = ("config", "_rng", "_draws", "dm", "dchi", "_cache")

    def __init__(self, config: PaperGustConfig, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self.config = config
        self._rng = rng
        self._draws = NormalStream(self._rng)
        self._cache = (math.nan, 0.0, 0.0, 0.0, 0.0)
        self.dm = config.sigma_speed_mps * self._normal()  # magnitude perturbation δm, m/s
        self.dchi = config.sigma_direction_rad * self._normal()  # direction perturbation δχ, rad

    def _normal(self) -> float:
        return self._draws()

    def advance(self, dt: float, taus: tuple[float, float] | None = None) -> None:
        """Advance both perturbations by ``dt`` s with the exact OU step; ``taus``
        (τ_m, τ_χ), s, overrides the configured correlation times for this step."""
        c = self.config
        if taus is not None:
            am, bm = ou_coefficients(dt, taus[0])
            ad, bd = ou_coefficients(dt, taus[1])
        else:
            if dt != self._cache[0]:
                self._cache = (dt, *ou_coefficients(dt, c.tau_speed_s),
                               *ou_coefficients(dt, c.tau_direction_s))
            _, am, bm, ad, bd = self._cache
        self.dm = am * self.dm + bm * c.sigma_speed_mps * self._normal()
        self.dchi = ad * self.dchi + bd * c.sigma_direction_rad * self._normal()

    def step(self, w_n: float, w_e: float, altitude_m: float, airspeed_mps: float,
             dt: float) -> tuple[float, float, float]:
        """Gust increment on the mean wind now, then advance the state by ``dt``.

        Parameters
        ----------
        w_n, w_e : float
            Mean wind at this altitude, m/s (direction the air moves to).
        altitude_m, airspeed_mps : float
            Height above the local ground and airspeed, m and m/s: used only by
            ``time_scale="dryden"`` (the common gust-process interface).
        dt : float
            Step, s.

        Returns
        -------
        (d_n, d_e, d_up) : tuple of float
            Perturbed wind minus mean wind, m/s; d_up = 0.
        """
        speed = math.hypot(w_n, w_e)
        chi = math.atan2(w_e, w_n) if speed > 0.0 else self.config.calm_direction_rad
        m = speed + self.dm
        a = chi + self.dchi
        d_n = m * math.cos(a) - w_n
        d_e = m * math.sin(a) - w_e
        if self.config.time_scale == "dryden":
            self.advance(dt, dryden_time_scales(altitude_m, airspeed_mps))
        else:
            self.advance(dt)
        return d_n, d_e, 0.0


def expected_mean_wind(w_now, w_mean, horizon_s: float, tau_s: float) -> tuple:
    """The wind expected on average over the next ``horizon_s`` (s) when its departure
    from ``w_mean`` is a first-order Gauss-Markov process of correlation time ``tau_s``
    (s) and is ``w_now − w_mean`` now (m/s, any number of components).

    The conditional expectation decays as e^(−s/τ) (e.g. Gelb, "Applied Optimal
    Estimation", MIT 1974, Table 3.8-1); its mean over [0, T] is
    w̄ + (w − w̄) (1 − e^(−x)) / x, x = T / τ.  ``w_now`` itself for T ≤ 0 or τ ≤ 0.
    """
    if horizon_s <= 0.0 or tau_s <= 0.0:
        return tuple(float(v) for v in w_now)
    x = horizon_s / tau_s
    f = -math.expm1(-x) / x
    return tuple(float(b + (v - b) * f) for v, b in zip(w_now, w_mean, strict=True))


def _checked_gusts(gusts):
    """``gusts`` itself when it is a gust model the along-wind figures know
    (:class:`DrydenConfig`, :class:`PaperGustConfig`) or None.

    Raises
    ------
    TypeError
        For a gust model of another type.
    """
    if gusts is None or isinstance(gusts, (PaperGustConfig, DrydenConfig)):
        return gusts
    raise TypeError(f"gusts must be DrydenConfig, PaperGustConfig or None, got "
                    f"{type(gusts).__name__}")


def along_wind_time_s(gusts, height_agl_m: float, airspeed_mps: float) -> float:
    """Correlation time of the along-wind gust of a gust model at ``height_agl_m`` (m above
    the ground) for a vehicle flying at ``airspeed_mps``, s: Dryden's τ_u = L_u(h) / V
    (MIL-F-8785C, :func:`dryden_time_scales`), the magnitude's ``tau_speed_s`` of a
    :class:`PaperGustConfig` with fixed time scales (L_u(h) / V with ``"dryden"`` ones),
    0 for None (no gusts).  A gust model of another type raises ``TypeError``.
    """
    if _checked_gusts(gusts) is None:
        return 0.0
    if isinstance(gusts, PaperGustConfig) and gusts.time_scale == "fixed":
        return float(gusts.tau_speed_s)
    return dryden_time_scales(max(float(height_agl_m), 0.0), airspeed_mps)[0]


def along_wind_sigma_mps(gusts, height_agl_m: float) -> float:
    """σ of the along-wind gust of a gust model at ``height_agl_m`` (m above the ground),
    m/s: Dryden's σ_u(h) (MIL-F-8785C / MIL-HDBK-1797, :class:`DrydenConfig`), the
    magnitude σ of :class:`PaperGustConfig`, 0 for None (no gusts).  A gust model of
    another type raises ``TypeError``.
    """
    if _checked_gusts(gusts) is None:
        return 0.0
    if isinstance(gusts, PaperGustConfig):
        return float(gusts.sigma_speed_mps)
    return float(gusts.scales(max(float(height_agl_m), 0.0)).sigma_u_mps)
