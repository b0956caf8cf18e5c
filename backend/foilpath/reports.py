"""PNG reports of plans and flights (matplotlib, Agg).  Edge code: feet shown beside
metres, degrees instead of radians.  The ground track's legend sits beside the map (never
over the track); the wind arrow points where the wind blows to and says it is the
flight's mean (of a turbulent wind, when it varied)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .io.files import atomic_path
from .units import FT

TURBULENT_STD_MPS = 0.05
"""A wind whose samples vary more than this (std of either component, m/s) over the
flight is called turbulent on the plot."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_flight(result, path: str | Path, terrain=None, target_ne=(0.0, 0.0)) -> Path:
    """Ground track with every plan, and time histories (altitude, yaw, brakes, wind).

    Parameters
    ----------
    result : foilpath.sim.results.SimulationResult
    path : str or Path
        PNG to write (atomically).
    terrain : Heightfield, optional
        Drawn as contours under the ground track (heights relative to the target).
    """
    plt = _plt()
    fig = flight_figure(result, terrain, target_ne)
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out


def plot_wind_profile(profile, path: str | Path, title: str = "") -> Path:
    """Speed (m/s) and from-direction (deg) of a LayeredProfile against height above the
    target's ground (m): its levels as dots, the linear interpolation between them."""
    from .units import wind_from

    plt = _plt()
    hs = np.asarray(profile.altitudes_m, dtype=float)
    fine = np.linspace(hs.min(), hs.max(), 200)
    sp, fr = zip(*(wind_from(*profile.at(float(h))) for h in fine))
    sp0, fr0 = zip(*(wind_from(*profile.at(float(h))) for h in hs))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 6), sharey=True, constrained_layout=True)
    a1.plot(sp, fine, "-", color="C0")
    a1.plot(sp0, hs, "o", color="C0")
    a1.set_xlabel("speed, m/s")
    a1.set_ylabel("height above the target's ground, m")
    a2.plot(fr, fine, ".", ms=2, color="C1")
    a2.plot(fr0, hs, "o", color="C1")
    a2.set_xlabel("direction the wind blows from, deg")
    a2.set_xlim(0, 360)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.suptitle(title or "winds aloft")
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out


def wind_arrow_label(wind_n, wind_e) -> str:
    """Label of the wind arrow from the flight's true-wind samples (m/s)."""
    wn, we = float(np.mean(wind_n)), float(np.mean(wind_e))
    turbulent = max(float(np.std(wind_n)), float(np.std(wind_e))) > TURBULENT_STD_MPS
    what = "flight mean of a turbulent wind" if turbulent else "flight-mean wind"
    return f"{what} {math.hypot(wn, we):.1f} m/s, arrow: blowing to"


def flight_figure(result, terrain=None, target_ne=(0.0, 0.0)):
    """The figure :func:`plot_flight` writes (pyplot figure; close it when done)."""
    plt = _plt()
    h = result.histories
    fig = plt.figure(figsize=(15, 7.5), constrained_layout=True)
    gs = fig.add_gridspec(4, 2, width_ratios=[1.15, 1])
    ax = fig.add_subplot(gs[:, 0])
    # frame: the flight, the plans and the target, with a margin
    ns = np.concatenate([h["north_m"], [target_ne[0]]] +
                        [np.asarray(r.plan.path.north_m) for r in result.plans])
    es = np.concatenate([h["east_m"], [target_ne[1]]] +
                        [np.asarray(r.plan.path.east_m) for r in result.plans])
    pad = 0.15 * max(np.ptp(ns), np.ptp(es), 60.0)
    n_lo, n_hi, e_lo, e_hi = ns.min() - pad, ns.max() + pad, es.min() - pad, es.max() + pad
    if terrain is not None:
        n0, e0 = terrain.north0_m, terrain.east0_m
        ni, nj = terrain.heights_m.shape
        nn = n0 + terrain.dn_m * np.arange(ni)
        ee = e0 + terrain.de_m * np.arange(nj)
        i0, i1 = np.searchsorted(nn, [n_lo, n_hi])
        j0, j1 = np.searchsorted(ee, [e_lo, e_hi])
        i0, j0 = max(i0 - 1, 0), max(j0 - 1, 0)
        i1, j1 = min(i1 + 1, ni), min(j1 + 1, nj)
        if i1 - i0 >= 2 and j1 - j0 >= 2:
            cs = ax.contour(ee[j0:j1], nn[i0:i1], terrain.heights_m[i0:i1, j0:j1], levels=12,
                            cmap="terrain", linewidths=0.7)
            ax.clabel(cs, fontsize=6, fmt="%.0f m")
    cmap = plt.get_cmap("viridis")
    n_plans = len(result.plans)
    for k, rec in enumerate(result.plans):
        p = rec.plan.path
        shown = k < 7 or k == n_plans - 1
        ax.plot(p.east_m, p.north_m, "--", lw=1.0, color=cmap(k / max(1, n_plans - 1)),
                label=f"plan {k + 1} @ {rec.t_s:.0f} s: {rec.plan.kind}"
                      f"{rec.plan.n_curves or ''} ({rec.reason})" if shown else None)
    if n_plans > 8:
        ax.plot([], [], "--", color="0.5", label=f"({n_plans - 8} more plans not listed)")
    ax.plot(h["east_m"], h["north_m"], "k-", lw=1.8, label="flown (6DOF)")
    release = getattr(result, "deployment", None) is not None
    ax.plot(h["east_m"][0], h["north_m"][0], "go",
            label="canopy open (after release)" if release else "hand-off")
    if release:
        hand = next((p for p in result.phases if p.phase == "terminal"), None)
        if hand is not None:
            ax.plot(hand.east_m, hand.north_m, "bs", label="hand-off to terminal guidance")
    ax.plot(target_ne[1], target_ne[0], "r*", ms=14, label="target")
    if math.isfinite(result.miss_distance_m):
        ax.plot(result.impact_east_m, result.impact_north_m, "kx", ms=10,
                label=f"impact: horizontal miss {result.miss_distance_m:.1f} m "
                      f"({result.miss_distance_m / FT:.0f} ft)")
    else:
        ax.plot(h["east_m"][-1], h["north_m"][-1], "ko", mfc="none", ms=9,
                label="time limit: no ground contact")
    wn = float(np.mean(h["wind_true_north_mps"]))
    we = float(np.mean(h["wind_true_east_mps"]))
    span = max(np.ptp(h["north_m"]), np.ptp(h["east_m"]), 50.0)
    if np.hypot(wn, we) > 0.05:
        sc = 0.12 * span / np.hypot(wn, we)
        x0 = np.min(h["east_m"])
        y0 = np.max(h["north_m"])
        ax.annotate("", xy=(x0 + we * sc, y0 + wn * sc), xytext=(x0, y0),
                    arrowprops=dict(arrowstyle="->", lw=2, color="tab:blue"))
        ax.text(x0, y0, " " + wind_arrow_label(h["wind_true_north_mps"],
                                               h["wind_true_east_mps"]),
                color="tab:blue", va="bottom", fontsize=8)
    ax.set_xlim(e_lo, e_hi)
    ax.set_ylim(n_lo, n_hi)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{result.scenario_name}: ground track")
    # beside the map, never over the track or the markers
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2)
    ax.grid(alpha=0.3)
    t = h["t_s"]
    a1 = fig.add_subplot(gs[0, 1])
    a1.plot(t, h["altitude_m"], "k-", label="flown")
    for rec in result.plans:
        p = rec.plan.path
        if math.isfinite(rec.active_from_s):  # planned from the state at take-over
            a1.plot(np.asarray(p.t_s) + rec.active_from_s, p.altitude_m, "--", lw=0.8)
    a1.set_ylabel("altitude (m)")
    a1.grid(alpha=0.3)
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    a2.plot(t, np.degrees(np.unwrap(h["yaw_rad"])), "k-", label="yaw")
    if "desired_yaw_rad" in h:
        a2.plot(t, np.degrees(np.unwrap(h["desired_yaw_rad"])), "--", color="tab:orange",
                lw=0.9, label="desired (MPC)")
        a2.legend(fontsize=7)
    a2.set_ylabel("yaw (deg)")
    a2.grid(alpha=0.3)
    a3 = fig.add_subplot(gs[2, 1], sharex=a1)
    a3.plot(t, h["brake_left"], label="left brake")
    a3.plot(t, h["brake_right"], label="right brake")
    a3.plot(t, h["d_err_m"] / max(1.0, np.max(h["d_err_m"])), ":", label="d_err (scaled)")
    a3.set_ylabel("brake (0-1)")
    a3.legend(fontsize=7)
    a3.grid(alpha=0.3)
    a4 = fig.add_subplot(gs[3, 1], sharex=a1)
    a4.plot(t, np.hypot(h["wind_true_north_mps"], h["wind_true_east_mps"]), label="true")
    a4.plot(t, np.hypot(h["wind_est_north_mps"], h["wind_est_east_mps"]), label="estimated")
    a4.set_ylabel("wind (m/s)")
    a4.set_xlabel("time from release (s)" if release else "time from hand-off (s)")
    a4.legend(fontsize=7)
    a4.grid(alpha=0.3)
    for rec in result.plans[1:]:
        for a in (a1, a2, a3, a4):
            a.axvline(rec.t_s, color="0.7", lw=0.6)
    return fig
