"""High-wind approach: run downwind, turn into the wind, drift onto the target.

When the wind is stronger than the airspeed (|W| > V_ss) no path can advance upwind, and
the paper's rule (Fowler & Rogers 2014, Sec. II.E: plan in 0.95 V_ss and move the FAP
upwind) plans in a wind that is not there: the predicted path overshoots the FAP and
creeps back upwind, which the vehicle cannot do.  This module plans the approach in the
true (estimated) wind instead, in one model from the hand-off to the ground:

* in the air-mass frame (which moves with W) the vehicle flies at V_ss on arcs of radius
  rho = kappa V / omega and straights, so a path is a Dubins word (exact in steady wind);
* it ends on the *final leg*: heading psi_F = into the wind + theta for tau seconds, on
  which the vehicle drifts backwards over the ground (at |W| - V for theta = 0; Eq. 6
  with psi = psi_F) while it sinks at V_z; lateral offsets are taken out by the Dubins
  turns before it;
* the final leg ends at the target at ground contact.

Notation as in :mod:`.fallback` (W the air's velocity, V = V_ss, V_z, k_yr,
omega = psi_dot_max, x_t the target, u_F = (cos psi_F, sin psi_F)).  The air-frame
target at time T is x_t - W T, so the final leg of air length V tau starts at the
air-frame point

    q(tau, T) = x_t - W T - u_F V tau,      psi_F = atan2(-W_e, -W_n) + theta    (H1)

and the flight time T is set by the altitude (Eq. 6 integrated; Theta the heading change
of the Dubins path D from (p_0, psi_0) to (q, psi_F)):

    z_0 - V_z T - k_yr Theta(q) = 0                                              (H2)

The timing condition is that the Dubins path and the final leg fill T exactly:

    r(tau) = L(D) / V + tau - T = 0                                              (H3)

(r < 0: the vehicle would land short, upwind of the target, by about V |r|; r > 0: past
it.)  (H2) is solved for T at each tau by fixed-point iteration (Theta depends weakly on
T), and (H3) by a scan over tau in [0, z_0 / V_z] and Brent's method on each sign change
that is not a jump between Dubins words (CSC words only, see :meth:`_Solver._word`).
theta = 0 is tried first, then the offsets of :data:`OFFSETS_DEG` (a crab drifts faster,
so a vehicle that would land short facing the wind can still reach the target).  Of
several roots the largest tau is kept (the earliest turn into the wind), or, when
replanning, the one nearest the final leg of the plan being flown (:class:`DriftHint`:
its turn direction and offset are kept too).  On the ground the final leg starts at

    FAP = x_t - (W + V u_F) tau                                                  (H4)

upwind of the target.  With no root (the target is out of reach: a hand-off downwind of
the target, or too close or too high to lose the altitude without passing it), the tau
and offset with the smallest timing error are flown, and below :data:`SETTLE_S` to go a
target already behind is not chased (the vehicle turns onto the nearest final heading and
holds it).  The plan is labelled with that reason.

The same equations hold for |W| < V (the final leg then advances upwind), but the
planner uses this model only above V_ss (``PlannerConfig.high_wind_mode = "drift"``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..environment.terrain import Heightfield
from ..geometry.dubins import (
    TURN_SIGN,
    WORDS,
    DubinsPath,
    _mod2pi,
    _normalised_words,
    dubins_words,
    wrap_angle,
)
from ..vehicle.parameters import KinematicParams
from .fallback import (
    DEFAULT_STEP_M,
    DUBINS_RADIUS_FACTOR,
    as_point,
    dubins_track,
    fallback_plan,
    truncate_at_contact,
)
from .plan import GuidanceState, Plan, PlanKind, PlannerConfig

OFFSETS_DEG = (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0)
"""Final-leg heading offsets from into-wind tried in turn, deg: an offset theta turns the
drift into a crab (ground velocity W + V (cos psi_F, sin psi_F)), which covers ground
faster, so a vehicle that would land short of the target with theta = 0 can still reach
it, landing within 30 deg of into-wind."""

SETTLE_S = 8.0
"""Below this time to the ground (s; ≈ 33 m at V_z), a target out of reach beyond the
vehicle is not chased: it turns onto the nearest final heading (within the largest
offset of into-wind) and holds it, so that it lands facing the wind."""

SCAN_POINTS = 48
"""Samples of tau over [0, z_0 / V_z] in the scan for sign changes of r(tau) (H3)."""

_FIXED_POINT_ITERATIONS = 8
_SIGNIFICANT_TURN_RAD = 0.05  # a turn hint is about turns larger than this
_ROOT_TOL_S = 0.05  # |r| at an accepted root, s (a jump between words is not a root)


def _first_turn(word: str, angles) -> int:
    """Sign of the first segment of ``word`` that turns by more than
    :data:`_SIGNIFICANT_TURN_RAD` (``angles``: normalised segment lengths, rad for arcs);
    0 if none does."""
    for ch, a in zip(word, angles):
        if ch != "S" and a > _SIGNIFICANT_TURN_RAD:
            return TURN_SIGN[ch]
    return 0


class _Word(NamedTuple):
    """A Dubins word from the start pose to ``goal`` (north, east) at the final heading:
    its letters, length and the length of its turning segments (m)."""

    word: str
    length_m: float
    turning_m: float
    goal: tuple


class _Solver:
    """(H1)-(H3) for one planning call."""

    def __init__(self, p0, psi0: float, z0: float, target, wind, params: KinematicParams,
                 radius_factor: float, hint: DriftHint | None = None):
        self.hint = hint
        self.turn_hint = int(np.sign(hint.turn)) if hint is not None else 0
        self.p0 = np.asarray(p0, dtype=float)
        self.psi0 = float(psi0)
        self.z0 = float(z0)
        self.target = np.asarray(target, dtype=float)
        self.wind = np.asarray(wind, dtype=float)
        w = float(np.hypot(*self.wind))
        self.w_hat = self.wind / w
        self.psi_wind = math.atan2(-self.wind[1], -self.wind[0])
        self.set_offset(0.0)
        self.v = params.v_ss_mps
        self.vz = params.v_z_mps
        self.kyr = params.k_yr_m_per_rad
        self.rho = radius_factor * self.v / params.yaw_rate_max_rad_s
        self.drift = w - self.v  # ground speed on the final leg, m/s (< 0: upwind)

    def set_offset(self, theta: float) -> None:
        """Final-leg heading psi_F = into the wind + theta (rad)."""
        self.theta = float(theta)
        self.psi_f = self.psi_wind + self.theta
        self.u_f = np.array([math.cos(self.psi_f), math.sin(self.psi_f)])

    def path(self, tau: float):
        """(r(tau) of H3 in s, flight time T of H2 in s, :class:`_Word` to q)."""
        T = self.z0 / self.vz
        word = None
        for _ in range(_FIXED_POINT_ITERATIONS):
            q = self.target - self.wind * T - self.u_f * (self.v * tau)
            word = self._word(q)
            t_new = max((self.z0 - self.kyr * word.turning_m / self.rho) / self.vz, 0.0)
            done = abs(t_new - T) < 1e-5
            T = t_new
            if done:
                break
        return word.length_m / self.v + tau - T, T, word

    def _word(self, q) -> _Word:
        """The shortest Dubins word to (q, psi_F); with a turn hint, the shortest whose
        first turn goes that way (a replan then keeps the turn the vehicle is already
        flying instead of flipping between two nearly equal words each replan, which
        leaves it flying straight; LSL or RSR always exists).  Only the four CSC words:
        a CCC word's first arc is often a sliver the other way, and replans then
        alternated between LRL and RLR (bench-highwind case 29: miss 94 m with them,
        6 m without).

        The closed-form lengths of :func:`geometry.dubins.dubins_words` without its
        propagation check and path objects (the scan calls this thousands of times);
        :meth:`exact` gives the checked path of the word chosen."""
        n0, e0 = self.p0
        dx, dy = float(q[1]) - e0, float(q[0]) - n0
        dist = math.hypot(dx, dy)
        phi = math.atan2(dy, dx) if dist > 0.0 else 0.0
        alpha = _mod2pi((0.5 * math.pi - self.psi0) - phi)
        beta = _mod2pi((0.5 * math.pi - self.psi_f) - phi)
        norm = _normalised_words(alpha, beta, dist / self.rho)
        cands = []
        for name in WORDS:
            if name in norm and name[1] == "S":
                t, p, u = norm[name]
                turning = t + u + (p if name[1] != "S" else 0.0)
                cands.append((self.rho * (t + p + u), name, self.rho * turning, t, (t, p, u)))
        cands.sort(key=lambda c: c[0])  # stable: ties keep WORDS order
        pick = cands[0]
        if self.turn_hint != 0:
            for c in cands:
                first = _first_turn(c[1], c[4])
                if first in (0, self.turn_hint):
                    pick = c
                    break
        return _Word(pick[1], pick[0], pick[2], (float(q[0]), float(q[1])))

    def exact(self, word: _Word) -> DubinsPath:
        """The checked Dubins path (:func:`geometry.dubins.dubins_words`) of ``word``."""
        words = dubins_words(self.p0, self.psi0, word.goal, self.psi_f, self.rho)
        for w in words:
            if w.word == word.word:
                return w
        return words[0]

    def residual(self, tau: float) -> float:
        return self.path(tau)[0]

    def solve(self) -> tuple:
        """(theta, tau, reached, path): the final-leg heading offset from into-wind (rad),
        its duration (s), whether (H3) has a root, and the path when it is not that of
        :meth:`path` (the hold near the ground, :data:`SETTLE_S`).

        theta = 0 first; without a root the offsets of :data:`OFFSETS_DEG` in turn (the
        first with a root wins), else the smallest timing error over all of them (ties:
        the smaller offset, then the longer final leg)."""
        best = None
        order = list(OFFSETS_DEG)
        if self.hint is not None:  # the previous plan's offset first
            prev = min(order, key=lambda d: abs(math.radians(d) - self.hint.offset_rad))
            order.remove(prev)
            order.insert(0, prev)
        for deg in order:
            self.set_offset(math.radians(deg))
            tau, reached, err = self._solve_tau()
            if reached:
                return self.theta, tau, True, None
            # near-ties (0.25 s) go to the previous plan's offset, then the smaller one
            key = (round(abs(err) / 0.25), deg != order[0] or self.hint is None, abs(deg),
                   -tau)
            if best is None or key < best[0]:
                best = (key, self.theta, tau, err)
        if best[3] > 0.0 and self.z0 / self.vz < SETTLE_S:
            # near the ground every path is too long for the time left: the vehicle
            # lands past the target whatever it does; turn onto the nearest final
            # heading now and hold it (a longer path would land it in a turn)
            rel = float(wrap_angle(self.psi0 - self.psi_wind))
            lim = math.radians(max(OFFSETS_DEG))
            theta = min(max(rel, -lim), lim)
            self.set_offset(theta)
            turn = float(wrap_angle(self.psi_f - self.psi0))
            word = "RSR" if turn > 0.0 else "LSL"
            path = DubinsPath(word, (abs(turn) * self.rho, self.v * self.z0 / self.vz, 0.0),
                              self.rho, tuple(self.p0), self.psi0)
            return theta, 0.0, False, path
        self.set_offset(best[1])
        return best[1], best[2], False, None

    def _solve_tau(self) -> tuple:
        """(tau, reached, r at tau) for the current offset."""
        tau_max = self.z0 / self.vz
        taus = np.linspace(0.0, tau_max, SCAN_POINTS)
        res = [self.path(float(t)) for t in taus]
        r = np.array([x[0] for x in res])
        words = [x[2].word for x in res]
        roots = []
        for i in range(len(taus) - 1):
            if r[i] == 0.0:
                roots.append(float(taus[i]))
            elif r[i] * r[i + 1] < 0.0:
                if words[i] != words[i + 1]:
                    # a word change can jump: refine, then keep only a true zero
                    tau = _bisect_sign(self.residual, taus[i], taus[i + 1], r[i])
                else:
                    tau = float(brentq(self.residual, taus[i], taus[i + 1], xtol=1e-6))
                if abs(self.residual(tau)) < _ROOT_TOL_S:
                    roots.append(tau)
        if r[-1] == 0.0:
            roots.append(float(taus[-1]))
        if roots:
            if self.hint is not None:  # the root that continues the previous plan
                return min(roots, key=lambda x: abs(x - self.hint.final_leg_s)), True, 0.0
            return max(roots), True, 0.0
        # out of reach: the smallest timing error (ties: the longest final leg)
        i = max(range(len(taus)), key=lambda k: (-round(abs(r[k]), 6), taus[k]))
        lo = taus[max(i - 1, 0)]
        hi = taus[min(i + 1, len(taus) - 1)]
        if hi > lo:
            opt = minimize_scalar(lambda t: abs(self.residual(t)), bounds=(lo, hi),
                                  method="bounded", options={"xatol": 1e-3})
            e_opt = self.residual(float(opt.x))
            if abs(e_opt) < abs(r[i]):
                return float(opt.x), False, e_opt
        return float(taus[i]), False, float(r[i])


def _bisect_sign(f, lo: float, hi: float, f_lo: float) -> float:
    """Bisect to the sign change of ``f`` in [lo, hi] (a root or a jump), to 1e-6 s."""
    for _ in range(60):
        if hi - lo < 1e-6:
            break
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm < 0.0) == (f_lo < 0.0):
            lo, f_lo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def drift_plan(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
               config: PlannerConfig, terrain: Heightfield | None = None, *,
               step_m: float = DEFAULT_STEP_M,
               radius_factor: float = DUBINS_RADIUS_FACTOR,
               hint: DriftHint | None = None) -> Plan:
    """Plan the high-wind approach of Eqs. (H1)-(H4) in the wind ``wind_ne``.

    Parameters
    ----------
    state : GuidanceState
        Position (m), altitude above the target's ground (m), heading (rad).
    target_ne : array_like (2,)
        Target (north, east), m.
    wind_ne : array_like (2,)
        Wind (w_n, w_e), m/s, the air's velocity, used as it is (no clamp); must be
        non-zero.
    params : KinematicParams
        V_ss, V_z (m/s), k_yr (m/rad), psi_dot_max (rad/s) of Eq. 6.
    config : PlannerConfig
        Not read beyond what the sampled plan needs (kept for the planner's signature).
    terrain : Heightfield, optional
        The sampled path is cut at its first contact with it (flat ground at the target's
        level is assumed by the timing solve).
    step_m : float
        Air-path arc-length spacing of the samples, m.
    radius_factor : float
        kappa >= 1: arcs at yaw rate omega / kappa.
    hint : DriftHint, optional
        How the plan being flown goes on from here (:func:`continuation_hint`): the new
        plan keeps its turn direction, its final-heading offset and, of several roots of
        (H3), the final leg nearest to its own, so that replanning every second does not
        flip between two nearly equal approaches (which leaves the vehicle flying
        straight between them).

    Returns
    -------
    Plan
        ``kind="drift"``, ``n_curves=0``, ``final_approach_point`` = FAP of (H4),
        ``high_wind=True``, ``predicted_miss_m`` the horizontal distance from the
        predicted ground contact to the target (m).  ``extras``: ``final_leg_s`` (tau),
        ``time_to_go_s`` (T), ``final_heading_offset_rad`` (theta),
        ``drift_speed_mps`` (|W| - V), ``reaches_target``, the Dubins ``word``,
        ``segment_lengths_m``, ``rho_m`` and ``ground_contact``.

    Raises
    ------
    ValueError
        On a non-finite input or a zero wind.
    """
    t_start = time.perf_counter()
    del config  # the signature matches the other planners'
    if not radius_factor >= 1.0:
        raise ValueError(f"radius_factor must be >= 1, got {radius_factor!r}")
    target = as_point(target_ne, "target_ne")
    wind = as_point(wind_ne, "wind_ne")
    if not math.hypot(*wind) > 1e-6:
        raise ValueError("wind_ne must be non-zero for the high-wind approach")
    p0 = state.position
    if not all(math.isfinite(v) for v in (*p0, state.altitude_m, state.heading_rad)):
        raise ValueError("state must be finite")
    sol = _Solver(p0, state.heading_rad, max(state.altitude_m, 0.0), target, wind, params,
                  radius_factor, hint)
    theta, tau, reached, held = sol.solve()
    _, T, word = sol.path(tau)
    path = sol.exact(word)
    if held is not None:
        path, T = held, sol.z0 / sol.vz
    t, n, e, z, psi = dubins_track(path, sol.z0, wind, params, step_m, terrain)
    t, n, e, z, psi, contact = truncate_at_contact(t, n, e, z, psi, terrain)
    miss = math.hypot(n[-1] - target[0], e[-1] - target[1])
    fap = target - (wind + sol.v * sol.u_f) * tau
    w = math.hypot(*wind)
    if reached:
        reason = (f"high wind {w:.2f} m/s > V_ss: run, turn into the wind and drift "
                  f"{tau:.1f} s onto the target ({path.word}"
                  f"{f', {math.degrees(theta):+.0f} deg crab' if theta else ''})")
    else:
        reason = (f"high wind {w:.2f} m/s > V_ss: target out of reach of a drift approach; "
                  f"landing as near as possible ({path.word}, final leg {tau:.1f} s)")
    plan = fallback_plan(
        PlanKind.DRIFT, target, (t, n, e, z, psi), miss, terrain, math.nan, wind, True, reason,
        t_start,
        extras={"final_leg_s": float(tau), "time_to_go_s": float(T),
                "final_heading_offset_rad": float(theta),
                "drift_speed_mps": float(sol.drift), "reaches_target": bool(reached),
                "word": path.word, "segment_lengths_m": list(path.segment_lengths_m),
                "rho_m": sol.rho, "ground_contact": bool(contact)})
    return dataclasses.replace(plan, final_approach_point=fap)


class DriftHint(NamedTuple):
    """How a drift plan goes on from a point of it (:func:`continuation_hint`).

    Attributes
    ----------
    turn : int
        Sign of its next turn of more than 0.05 rad (+1 right, -1 left, 0 none).
    final_leg_s : float
        Its final leg still to fly from there, s.
    offset_rad : float
        Its final-heading offset from into-wind, rad.
    """

    turn: int
    final_leg_s: float
    offset_rad: float


def continuation_hint(previous: Plan | None, state: GuidanceState) -> DriftHint | None:
    """:class:`DriftHint` of the drift plan ``previous`` at its sample nearest to
    ``state``; None for any other plan."""
    if previous is None or previous.kind != PlanKind.DRIFT:
        return None
    p = previous.path
    n, e = np.asarray(p.north_m), np.asarray(p.east_m)
    if n.size < 2:
        return None
    k = int(np.argmin((n - state.north_m) ** 2 + (e - state.east_m) ** 2))
    psi = np.asarray(p.heading_rad)
    total = np.cumsum(wrap_angle(np.diff(psi[k:])))
    big = np.flatnonzero(np.abs(total) > _SIGNIFICANT_TURN_RAD)
    turn = int(np.sign(total[big[0]])) if big.size else 0
    t = np.asarray(p.t_s)
    left = float(t[-1] - t[k])
    tau = min(float(previous.extras.get("final_leg_s", 0.0)), left)
    return DriftHint(turn, tau, float(previous.extras.get("final_heading_offset_rad", 0.0)))
