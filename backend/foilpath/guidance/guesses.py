"""The planner's initial guesses (Fowler & Rogers 2014, Sec. II.F, Fig. 8): the tiered
guesses, the drop-zone (energy) guesses and the warm start from the plan being flown
(Eq. 15); :func:`foilpath.guidance.planner.plan` tries them in order.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import bezier
from ..geometry.dubins import dubins_shortest
from .plan import (
    Plan,
)
from .problem import PlanningProblem


def initial_guesses(prob: PlanningProblem) -> list[tuple[str, int, np.ndarray]]:
    """The tiered initial guesses of Sec. II.F (after the warm start).

    N_C = 1 with d1 = d2 = 0.4 r, then 3 r (the two basins of Fig. 10); N_C = 2 with the
    junction halfway to the target pointing at it, then shifted closer to and farther
    from the target; N_C = 3 with both junctions and the inner control points on the
    line parafoil → target, equally spaced.
    """
    r = prob.distance_m
    s, t = prob.start, prob.target
    los = t - s
    dist = float(np.hypot(*los))
    bearing = math.atan2(los[1], los[0]) if dist > 1e-6 else math.atan2(*prob.course_unit[::-1])
    out = [("bezier1-near", 1, np.array([0.4 * r, 0.4 * r])),
           ("bezier1-far", 1, np.array([3.0 * r, 3.0 * r]))]
    cfg = prob.config
    if cfg.max_curves >= 2:
        for name, f in (("bezier2-mid", 0.5), ("bezier2-closer", 0.75), ("bezier2-farther", 0.25)):
            p = s + f * los
            d = 0.25 * r
            out.append((name, 2, np.array([d, d, d, d, p[0], p[1], bearing])))
    if cfg.max_curves >= 3:
        p1, p2 = s + los / 3.0, s + 2.0 * los / 3.0
        d = max(dist / 6.0, 0.1 * r)
        out.append(("bezier3-line", 3, np.array([d] * 6 + [p1[0], p1[1], bearing,
                                                          p2[0], p2[1], bearing])))
    return out


def excess_leg_m(prob: PlanningProblem, margin_m: float) -> float:
    """Length D of a downwind-and-back leg that burns the altitude margin, m.

    The extra flight time is T = z_mar / V_z; out and back along the wind takes
    D / (V + W) + D / (V − W), so D = T / (1/(V + W) + 1/(V − W)) — in still air ΔL / 2
    with ΔL = T V, and much shorter in a strong wind, where the way back is slow.
    """
    p = prob.params
    v = p.v_ss_mps
    w = min(float(np.hypot(*prob.wind)), 0.98 * v)
    t_extra = max(margin_m, 0.0) / p.v_z_mps
    return t_extra / (1.0 / (v + w) + 1.0 / (v - w))


def energy_guesses(prob: PlanningProblem, margin_m: float) -> list[tuple[str, int, np.ndarray]]:
    """Drop-zone pattern guesses for a parafoil with altitude to burn (not in the paper).

    A pilot with height in hand flies a downwind leg past the FAP and turns back onto
    final.  These guesses lay that out: N_C = 2 with the junction downwind of the FAP
    heading downwind (offset to the parafoil's side) or crosswind (a base leg), and an
    N_C = 3 racetrack.  The leg length is D (:func:`excess_leg_m`) and 0.6 D.
    """
    p = prob.params
    if margin_m <= 0.0:
        return []
    dl = 2.0 * excess_leg_m(prob, margin_m)
    down = prob.downwind_unit
    side = np.array([-down[1], down[0]])
    if np.dot(prob.start - prob.target, side) < 0:
        side = -side  # the side of the final-approach line the parafoil is on
    rho = p.min_turn_radius_m
    c = 3.0 * rho
    th_down = math.atan2(down[1], down[0])
    th_cross = math.atan2(-side[1], -side[0])
    out = []
    if prob.config.max_curves >= 2:
        for f in (0.5, 0.3):
            dd = max(f * dl, 4.0 * rho)
            arm = max(0.3 * dd, 2.0 * rho)
            j = prob.fap + down * dd + side * c
            out.append((f"bezier2-downwind-{f:.1f}", 2,
                        np.array([arm, arm, 2.0 * c, arm, j[0], j[1], th_down])))
            j = prob.fap + down * dd
            out.append((f"bezier2-base-{f:.1f}", 2,
                        np.array([arm, arm, arm, arm, j[0], j[1], th_cross])))
    if prob.config.max_curves >= 3:
        dd = max(0.35 * dl, 4.0 * rho)
        j1 = prob.fap + down * dd + side * c
        j2 = prob.fap + down * dd - side * c
        arm = max(0.25 * dd, 2.0 * rho)
        out.append(("bezier3-racetrack", 3,
                    np.array([arm, arm, 1.5 * c, 1.5 * c, arm, arm, j1[0], j1[1], th_down,
                              j2[0], j2[1], th_down + math.pi])))
    return out


DUBINS_SEED_ATTEMPT_EVALS = 400
"""Evaluation cap of one attempt from a Dubins seed (:func:`dubins_seeds`; on the wide
corpus the accepted ones took 68-289)."""

DUBINS_SEED_RADII = (1.05, 1.15)
"""Turn radii of the Dubins paths the seeds are laid on, in V_ss / ψ̇_max: a cubic
through a circular arc has a curvature that varies about the arc's, so a path at the
vehicle's own radius gives curves slightly beyond ψ̇_max."""


def dubins_seeds(prob: PlanningProblem, arrival_time_s: float) -> list[tuple[str, int, np.ndarray]]:
    """Chains laid on the shortest Dubins path to the FAP (not in the paper).

    In the air frame the FAP drifts at −W; :func:`foilpath.guidance.fap_reach.fap_reach`
    finds the earliest arrival time t at which the shortest Dubins path (radius
    V_ss / ψ̇_max) to the drifted FAP, on the final-approach heading, can be flown.  For
    each radius of :data:`DUBINS_SEED_RADII` the path to the FAP drifted for t (later, in
    0.5 s steps, until the wider path fits) is mapped back to the ground frame (each point
    moved by W s / V_ss at arc length s; the heading becomes the ground course), and two
    decision vectors are read off it:

    * N_C = 3, one curve per Dubins segment: junctions at the segment ends, arms of a
      straight segment a third of its length, of an arc of angle θ the cubic
      approximation (4/3) tan(θ/4) ρ (θ capped at 3 rad);
    * N_C = 2, the junction halfway along the middle segment.

    The Dubins path is the shortest there is; COBYLA lengthens the seeded chain to spend
    the height left over.

    Parameters
    ----------
    prob : PlanningProblem
    arrival_time_s : float
        t of ``fap_reach`` (s): its earliest arrival at the FAP.

    Returns
    -------
    list of (tier, N_C, x0)
        N_C = 3 and 2 for the first radius, then for the second; those with more curves
        than ``config.max_curves`` are left out.
    """
    p = prob.params
    v, om = p.v_ss_mps, p.yaw_rate_max_rad_s
    w = np.asarray(prob.wind, dtype=float)
    start = (float(prob.start[0]), float(prob.start[1]))
    out = []
    for scale in DUBINS_SEED_RADII:
        rho = scale * v / om
        t = float(arrival_time_s)
        for _ in range(40):
            goal = prob.fap - w * t
            path = dubins_shortest(start, prob.heading_rad, (float(goal[0]), float(goal[1])),
                                   prob.final_heading_rad, rho)
            if path.length_m <= v * t:
                break
            t += 0.5

        def ground(s: float, path=path) -> tuple:
            ne, psi = path.pose_at(s)
            g = ne + w * s / v
            return g, math.atan2(v * math.sin(psi) + w[1], v * math.cos(psi) + w[0])

        def arm(length: float, letter: str, rho=rho) -> float:
            if letter == "S":
                return max(length / 3.0, 1.0)
            return max(4.0 / 3.0 * math.tan(min(length / rho, 3.0) / 4.0) * rho, 1.0)

        seg = path.segment_lengths_m
        a = [arm(seg[i], path.word[i]) for i in range(3)]
        (j1, c1), (j2, c2) = ground(seg[0]), ground(seg[0] + seg[1])
        if prob.config.max_curves >= 3:
            out.append((f"dubins3-{scale:.2f}", 3,
                        np.array([a[0], a[0], a[1], a[1], a[2], a[2],
                                  j1[0], j1[1], c1, j2[0], j2[1], c2])))
        if prob.config.max_curves >= 2:
            jm, cm = ground(seg[0] + 0.5 * seg[1])
            out.append((f"dubins2-{scale:.2f}", 2,
                        np.array([a[0] + seg[1] / 6.0, 0.5 * a[1] + 1.0, 0.5 * a[1] + 1.0,
                                  a[2] + seg[1] / 6.0, jm[0], jm[1], cm])))
    return out


def warm_start_guess(previous: Plan, prob: PlanningProblem) -> tuple[int, np.ndarray] | None:
    """Decision vector continuing ``previous`` from the current position (Eq. 15).

    The curve being flown is split by De Casteljau at the parameter τ_c of the point
    nearest the current position; the remaining segment and the curves after it become
    the initial guess.
    """
    if previous is None or previous.kind != "bezier" or previous.n_curves < 1:
        return None
    cps = np.asarray(previous.control_points, dtype=float).reshape(-1, 4, 2)
    best = (math.inf, 0, 0.0)
    for i, cp in enumerate(cps):
        tau, dist = bezier.nearest_parameter(cp, prob.start)
        if dist < best[0]:
            best = (dist, i, tau)
    _, i, tau = best
    if tau >= 0.999 and i == len(cps) - 1:
        return None
    _, right = bezier.de_casteljau_split(cps[i], tau)
    rest = [right, *cps[i + 1:]]
    nc = len(rest)
    d = []
    mids = []
    for j, cp in enumerate(rest):
        d.append(float(np.hypot(*(cp[1] - cp[0]))))
        d.append(float(np.hypot(*(cp[3] - cp[2]))))
        if j < nc - 1:
            nxt = rest[j + 1]
            tang = nxt[1] - nxt[0]
            mids += [cp[3][0], cp[3][1], math.atan2(tang[1], tang[0])]
    return nc, np.array(d + mids)
