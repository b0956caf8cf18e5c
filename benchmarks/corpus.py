"""Seeded hand-off corpus shared by the planner benchmarks.

Drawn like Fowler & Rogers' flat Monte Carlo (Sec. IV.B): start in an 800 × 800 ft square
around the target with positive altitude margin (Eq. 12), 500 ft up, heading at the target
±90° (uniform), wind from any direction at 0–90 % of airspeed; plus hard cases.
"""

from __future__ import annotations

import math

import numpy as np

from foilpath.guidance.fallback import altitude_margin
from foilpath.guidance.plan import GuidanceState
from foilpath.units import FT
from foilpath.vehicle.parameters import KinematicParams


def paper_like(n: int, params: KinematicParams, seed: int = 20140501):
    """``n`` (label, state, wind) cases with positive altitude margin."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        pn, pe = rng.uniform(-400 * FT, 400 * FT, size=2)
        bearing = math.atan2(-pe, -pn)
        hdg = bearing + rng.uniform(-math.pi / 2, math.pi / 2)
        wdir = rng.uniform(0, 2 * math.pi)
        wspd = rng.uniform(0, 0.9 * params.v_ss_mps)
        st = GuidanceState(pn, pe, 500 * FT, hdg)
        w = (wspd * math.cos(wdir), wspd * math.sin(wdir))
        if altitude_margin(st, (0.0, 0.0), w, params) > 0:
            out.append(("paper-mc", st, w))
    return out


def hard_cases(params: KinematicParams, seed: int = 7):
    """Heading away, crosswind, too high, too low, wind above airspeed (12 each)."""
    rng = np.random.default_rng(seed)
    v = params.v_ss_mps
    out = []
    for _ in range(12):
        pn, pe = rng.uniform(-150, 150, size=2)
        away = math.atan2(pe, pn)
        wd = rng.uniform(0, 2 * math.pi)
        out.append(("heading-away", GuidanceState(pn, pe, 150.0, away),
                    (0.5 * v * math.cos(wd), 0.5 * v * math.sin(wd))))
        wdir = rng.uniform(0, 2 * math.pi)
        side = wdir + math.pi / 2
        out.append(("crosswind", GuidanceState(-120 * math.cos(side), -120 * math.sin(side), 150.0,
                                               side),
                    (0.7 * v * math.cos(wdir), 0.7 * v * math.sin(wdir))))
        out.append(("too-high", GuidanceState(*rng.uniform(-60, 60, 2), rng.uniform(400, 800),
                                              rng.uniform(-math.pi, math.pi)),
                    tuple(rng.uniform(-3, 3, 2))))
        far = rng.uniform(600, 900)
        b = rng.uniform(-math.pi, math.pi)
        out.append(("too-low", GuidanceState(far * math.cos(b), far * math.sin(b),
                                             rng.uniform(20, 60), b + math.pi),
                    tuple(rng.uniform(-3, 3, 2))))
        ws = rng.uniform(1.02, 1.3) * v
        wd = rng.uniform(0, 2 * math.pi)
        out.append(("high-wind", GuidanceState(-150 * math.cos(wd), -150 * math.sin(wd), 150.0,
                                               wd + rng.uniform(-1, 1)),
                    (ws * math.cos(wd), ws * math.sin(wd))))
    return out


def wide(n: int, params: KinematicParams, seed: int = 13):
    """``n`` (label, state, wind) cases beyond the paper's square (issue 13 §3).

    Hand-off 60-260 m from the target (uniform distance and bearing), 110-200 m up,
    heading up to 150° either side of the target's bearing, wind from any direction at
    0-0.8 V_ss; no filter on the Eq. 12 margin.
    """
    rng = np.random.default_rng(seed)
    v = params.v_ss_mps
    out = []
    for _ in range(n):
        d = rng.uniform(60.0, 260.0)
        b = rng.uniform(-math.pi, math.pi)
        pn, pe = d * math.cos(b), d * math.sin(b)
        hdg = math.atan2(-pe, -pn) + rng.uniform(-150.0, 150.0) * math.pi / 180.0
        z = rng.uniform(110.0, 200.0)
        wdir = rng.uniform(0, 2 * math.pi)
        wspd = rng.uniform(0, 0.8 * v)
        out.append(("wide", GuidanceState(pn, pe, z, hdg),
                    (wspd * math.cos(wdir), wspd * math.sin(wdir))))
    return out


def timed_flights(setups) -> list:
    """``(result, wall s)`` of each flight of ``setups`` (``sim.closed_loop.simulate``),
    flown one after the other in this process."""
    import time

    from foilpath.sim.closed_loop import simulate

    out = []
    for s in setups:
        t0 = time.perf_counter()
        r = simulate(s)
        out.append((r, time.perf_counter() - t0))
    return out
