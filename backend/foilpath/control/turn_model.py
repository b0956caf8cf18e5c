"""Discrete turn models used by the MPC (Fowler & Rogers Eq. 16, after Ward; and a
third-order model identified from the 6DOF plant).

**First order (Eq. 16).**  Continuous form ψ̇ = r, ṙ = (B δ_a − r) / τ_T, i.e.
ψ(s)/δ_a(s) = (B/τ_T) / (s (s + 1/τ_T)), so a held δ_a gives a steady yaw rate B δ_a.
Eq. 16 is its forward-Euler step Δ (``discretisation="euler"``, the default)::

    ψ_{k+1} = ψ_k + Δ r_k
    r_{k+1} = (1 − Δ/τ_T) r_k + (B Δ / τ_T) δ_a,k
    y_k     = C x_k,  C = [1 0]

(stable for Δ < 2 τ_T; accurate for Δ ≪ τ_T).  The identification
(``foilpath.vehicle.identify``) fits τ_T and B with the exact zero-order-hold (ZOH)
sampling; ``discretisation="zoh"`` makes the MPC use the same sampling::

    a = exp(−Δ/τ_T),  r_{k+1} = a r_k + B (1 − a) δ_a,k
    ψ_{k+1} = ψ_k + B Δ δ_a,k + τ_T (1 − a)(r_k − B δ_a,k)     (exact integral of r)

**Third order** (``dynamics``: a :class:`foilpath.vehicle.parameters.TurnDynamics`).
ψ̇(s)/δ_a(s) = G(s) of order 3 (spiral pole, roll–yaw pair, two zeros), input the δ_a
the actuator achieved.  Sampled with ZOH at Δ (``scipy.signal.cont2discrete``) it is the
difference equation r_{k+1} = −α1 r_k − α2 r_{k−1} − α3 r_{k−2} + β1 u_k + β2 u_{k−1}
+ β3 u_{k−2}.  The MPC uses it in that (non-minimal) form, whose state holds only
measured and known quantities, so no observer is needed::

    x_k = [ψ_k, r_k, r_{k−1}, r_{k−2}, u_{k−1}, u_{k−2}]
    ψ_{k+1} = ψ_k + Δ (r_k + r_{k+1}) / 2                      (trapezoidal heading)

The controller keeps the past measured rates and replays its own past commands through
the brake rate limit to know the past applied u (``MPCController``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from foilpath.vehicle.parameters import TurnDynamics

DISCRETISATIONS = ("euler", "zoh")


@dataclass(frozen=True)
class TurnModel:
    """Yaw response to asymmetric brake for the MPC: Eq. 16, or a third-order model.

    Attributes
    ----------
    tau_t_s : float
        Turn time constant τ_T, s.  Default 0.25 s: middle of the 0.2–0.3 s seen in
        public flight data (vehicle-and-wind.md); replace by the value identified from
        the project's 6DOF vehicle.
    turn_gain_rad_s : float
        Control sensitivity B of Eq. 16: steady yaw rate per unit δ_a, rad/s.  Default
        0.76 rad/s: the reference vehicle is tuned so full asymmetric brake gives
        ψ̇_max = 0.76 rad/s (Table 1).
    discretisation : {"euler", "zoh"}
        Sampling of the first-order model (module docstring); ``"euler"`` is Eq. 16 as
        printed.  Ignored when ``dynamics`` is given (always ZOH).
    dynamics : TurnDynamics or None
        Third-order model; when given the MPC uses it instead of τ_T, B.

    Notes
    -----
    For closed-loop runs build it from the identified vehicle, ``TurnModel.from_fit(fit)``
    with ``fit = foilpath.vehicle.reference.REFERENCE_FIT`` (same field names), so that
    planner, MPC and plant agree.
    """

    tau_t_s: float = 0.25
    turn_gain_rad_s: float = 0.76
    discretisation: str = "euler"
    dynamics: TurnDynamics | None = None

    def __post_init__(self) -> None:
        if not (0.0 < self.tau_t_s < 1e3 and math.isfinite(self.tau_t_s)):
            raise ValueError(f"tau_t_s must be positive, got {self.tau_t_s!r}")
        if not (math.isfinite(self.turn_gain_rad_s) and self.turn_gain_rad_s != 0.0):
            raise ValueError("turn_gain_rad_s must be finite and non-zero, "
                             f"got {self.turn_gain_rad_s!r}")
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"discretisation must be one of {DISCRETISATIONS}, "
                             f"got {self.discretisation!r}")
        if self.dynamics is not None and not isinstance(self.dynamics, TurnDynamics):
            raise ValueError("dynamics must be a TurnDynamics or None")

    @classmethod
    def from_fit(cls, fit) -> TurnModel:
        """From any object with ``tau_t_s`` and ``turn_gain_rad_s`` (e.g. a ``VehicleFit``),
        and optionally ``turn_discretisation`` and ``turn_dynamics`` (absent: Eq. 16 with
        Euler, the paper's model)."""
        return cls(float(fit.tau_t_s), float(fit.turn_gain_rad_s),
                   str(getattr(fit, "turn_discretisation", "euler")),
                   getattr(fit, "turn_dynamics", None))

    @property
    def n_states(self) -> int:
        """Length of the MPC state x (2 for Eq. 16, 6 for the third-order model)."""
        return 2 if self.dynamics is None else 6

    @property
    def needs_euler_step_bound(self) -> bool:
        """True when Δ must stay below 2 τ_T (the Euler form of Eq. 16)."""
        return self.dynamics is None and self.discretisation == "euler"

    def difference_equation(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """ZOH difference equation of the third-order model at step ``dt`` (s).

        Returns
        -------
        alpha : ndarray (3,)
            α1, α2, α3 (dimensionless).
        beta : ndarray (3,)
            β1, β2, β3, rad/s per unit δ_a.
        """
        if self.dynamics is None:
            raise ValueError("difference_equation needs a third-order model (dynamics)")
        num, den = self.dynamics.transfer_function()
        numd, dend, _ = signal.cont2discrete((num, den), dt, method="zoh")
        numd = np.asarray(numd, dtype=float).ravel()
        dend = np.asarray(dend, dtype=float).ravel()
        return dend[1:4] / dend[0], numd[1:4] / dend[0]

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Discrete MPC model (A, Bd, C) for step Δ = ``dt`` (s); state as in the module
        docstring, output the yaw ψ (rad).

        Returns
        -------
        A : ndarray (nx, nx)
            Euler: ``[[1, Δ], [0, 1 − Δ/τ_T]]``; ZOH and third order: module docstring.
        Bd : ndarray (nx, 1)
            Input column, per unit δ_a (Euler: ``[[0], [B Δ / τ_T]]``).
        C : ndarray (1, nx)
            ``[[1, 0, …]]``.
        """
        if not dt > 0.0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        if self.dynamics is not None:
            alpha, beta = self.difference_equation(dt)
            row = np.array([0.0, -alpha[0], -alpha[1], -alpha[2], beta[1], beta[2]])
            A = np.zeros((6, 6))
            A[0] = 0.5 * dt * row
            A[0, 0] = 1.0
            A[0, 1] += 0.5 * dt
            A[1] = row
            A[2, 1] = 1.0
            A[3, 2] = 1.0
            A[5, 4] = 1.0
            Bd = np.array([[0.5 * dt * beta[0]], [beta[0]], [0.0], [0.0], [1.0], [0.0]])
            C = np.zeros((1, 6))
            C[0, 0] = 1.0
            return A, Bd, C
        tau, gain = self.tau_t_s, self.turn_gain_rad_s
        if self.discretisation == "zoh":
            a = math.exp(-dt / tau)
            A = np.array([[1.0, tau * (1.0 - a)], [0.0, a]])
            Bd = np.array([[gain * (dt - tau * (1.0 - a))], [gain * (1.0 - a)]])
        else:
            k = dt / tau
            A = np.array([[1.0, dt], [0.0, 1.0 - k]])
            Bd = np.array([[0.0], [gain * k]])
        C = np.array([[1.0, 0.0]])
        return A, Bd, C

    def derivatives(self, t: float, x, u: float, params=None) -> np.ndarray:
        """Continuous right-hand side of Eq. 16 ``f(t, x, u, params)`` = [r, (B u − r)/τ_T],
        rad/s and rad/s²; ``x = [ψ, r]`` (rad, rad/s), ``u = δ_a``."""
        return np.array([x[1], (self.turn_gain_rad_s * u - x[1]) / self.tau_t_s])

    def step(self, psi: float, r: float, delta_a: float, dt: float) -> tuple[float, float]:
        """One Eq. 16 step (Euler, as printed) from (ψ, r) (rad, rad/s) with δ_a held for
        ``dt`` s."""
        k = dt / self.tau_t_s
        return psi + dt * r, (1.0 - k) * r + self.turn_gain_rad_s * k * delta_a

    def to_json(self) -> dict:
        d = {"tau_t_s": self.tau_t_s, "turn_gain_rad_s": self.turn_gain_rad_s}
        if self.discretisation != "euler":
            d["discretisation"] = self.discretisation
        if self.dynamics is not None:
            d["dynamics"] = self.dynamics.to_json()
        return d
