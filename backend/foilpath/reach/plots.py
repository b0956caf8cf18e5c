"""PNGs of a reach map (matplotlib, Agg): the Bézier share per position, the decision
altitude, the closed-loop landing probability.  Edge code: degrees, metres beside feet.

Every map is drawn in the local frame (east to the right, north up) with the terrain's
contours (heights above the target's ground), the target, the final approach point and
the mean-wind arrow, which points where the air blows *to* (the label says so and gives
the meteorological "from" direction too).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..io.files import atomic_path
from ..units import FT, wrap_deg
from .core import OFF_GRID, UNDER_GROUND, ReachResult
from .grid import glide_disc


def _circle():
    from matplotlib.patches import Circle
    return Circle


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around node coordinates (for pcolormesh)."""
    d = v[1] - v[0] if v.size > 1 else 1.0
    return np.concatenate([v - d / 2, [v[-1] + d / 2]])


def _decorate(ax, res: ReachResult, a: int) -> None:
    """Terrain contours, marked cells, target, FAP and wind arrow on one map."""
    g = res.grid
    north, east = g.north_m, g.east_m
    lo_n, hi_n = north[0] - g.spacing_m, north[-1] + g.spacing_m
    lo_e, hi_e = east[0] - g.spacing_m, east[-1] + g.spacing_m
    hf = res.terrain
    if not res.flat:
        nn, ee = hf.north_nodes_m, hf.east_nodes_m
        i0, i1 = np.searchsorted(nn, [lo_n, hi_n])
        j0, j1 = np.searchsorted(ee, [lo_e, hi_e])
        i0, j0 = max(i0 - 1, 0), max(j0 - 1, 0)
        i1, j1 = min(i1 + 1, nn.size), min(j1 + 1, ee.size)
        if i1 - i0 >= 2 and j1 - j0 >= 2:
            cs = ax.contour(ee[j0:j1], nn[i0:i1], hf.heights_m[i0:i1, j0:j1], levels=10,
                            colors="0.25", linewidths=0.6, alpha=0.8)
            ax.clabel(cs, fontsize=6, fmt="%.0f m")
    kinds = res.kinds()[a, :, :, 0]
    marked = np.where(kinds == UNDER_GROUND, 1.0, np.where(kinds == OFF_GRID, 2.0, np.nan))
    if np.isfinite(marked).any():
        from matplotlib.colors import ListedColormap

        ax.pcolormesh(_edges(east), _edges(north), marked, shading="flat", vmin=0.5,
                      vmax=2.5, cmap=ListedColormap(["0.55", "0.85"]), zorder=1)
        for value, colour, label in ((1.0, "0.55", "under the ground"),
                                     (2.0, "0.85", "off the terrain grid")):
            if (marked == value).any():
                ax.fill([], [], fc=colour, ec="none", label=f"{label} (not planned)")
    tn, te = res.target_ne
    ax.plot(te, tn, "r*", ms=15, mec="k", label="target", zorder=5)
    fap = res.fap_ne[a]
    if fap is not None:
        ax.plot(fap[1], fap[0], "D", ms=7, mfc="orange", mec="k", label="FAP", zorder=5)
    wn, we = res.wind_ne[a]
    speed = math.hypot(wn, we)
    span = hi_e - lo_e
    cx, cy = lo_e + 0.12 * span, hi_n - 0.12 * (hi_n - lo_n)  # arrow centre, upper left
    if speed > 0.05:
        half = 0.07 * span / speed
        ax.annotate("", xy=(cx + we * half, cy + wn * half),
                    xytext=(cx - we * half, cy - wn * half),
                    arrowprops=dict(arrowstyle="-|>", lw=2.2, color="tab:blue"), zorder=6)
        to_deg = wrap_deg(math.degrees(math.atan2(we, wn)))
        ax.text(lo_e + 0.02 * span, cy - 0.09 * (hi_n - lo_n),
                f"wind {speed:.1f} m/s blowing to {to_deg:.0f}°\n"
                f"(from {wrap_deg(to_deg + 180.0):.0f}°)", color="tab:blue", fontsize=7,
                ha="left", va="top", zorder=6,
                bbox=dict(boxstyle="round", fc="white", ec="none", alpha=0.7))
    else:
        ax.text(cx, cy, "no wind", color="tab:blue", fontsize=7, ha="center")
    z = res.grid.altitudes_m[a]
    kin = res.kinematics
    if kin is not None:  # Eq. 12 without the turn: what a glide-ratio tool would draw
        centre, radius = glide_disc(res.target_ne, res.wind_ne[a], z, kin.v_ss_mps,
                                    kin.v_z_mps)
        ax.add_patch(_circle()((centre[1], centre[0]), radius, fill=False, ls="--", lw=1.0,
                            ec="white", alpha=0.9, label="glide range (no turn, no FAP)"))
    ax.set_xlim(lo_e, hi_e)
    ax.set_ylim(lo_n, hi_n)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")


def _save(fig, path) -> Path:
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight", pad_inches=0.15)
    _plt().close(fig)
    return out


def _panels(n: int):
    plt = _plt()
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axs = plt.subplots(rows, cols, figsize=(5.6 * cols + 0.8, 5.2 * rows),
                            constrained_layout=True, squeeze=False)
    for ax in axs.ravel()[n:]:
        ax.set_visible(False)
    return fig, axs.ravel()[:n]


def plot_reach(res: ReachResult, path: str | Path) -> Path:
    """Per position, the share of hand-off headings with a Bézier plan (one panel per
    altitude, at most 9: the lowest, highest and evenly spaced between).

    Parameters
    ----------
    res : ReachResult
    path : str or Path
        PNG to write (atomically).

    Returns
    -------
    Path
    """
    g = res.grid
    na = len(g.altitudes_m)
    picks = sorted(set(np.linspace(0, na - 1, min(na, 9)).round().astype(int).tolist()))
    share = res.bezier_share()
    fig, axs = _panels(len(picks))
    mesh = None
    for ax, a in zip(axs, picks):
        mesh = ax.pcolormesh(_edges(g.east_m), _edges(g.north_m), share[a], cmap="viridis",
                             vmin=0.0, vmax=1.0, shading="flat")
        _decorate(ax, res, a)
        z = g.altitudes_m[a]
        ax.set_title(f"{res.scenario_name}: hand-off at {z:.0f} m ({z / FT:.0f} ft)",
                     fontsize=9)
    axs[0].legend(fontsize=7, loc="lower right", framealpha=0.8)
    cb = fig.colorbar(mesh, ax=list(axs), shrink=0.85)
    cb.set_label(f"share of the {len(g.headings_deg)} hand-off headings with a Bézier plan")
    if res.cancelled:
        fig.suptitle("CANCELLED: partial map (cells not planned count as no plan)",
                     color="red")
    return _save(fig, path)


def plot_decision(res: ReachResult, path: str | Path) -> Path:
    """Decision-altitude maps: per position, the lowest hand-off altitude of the grid with
    a Bézier plan for every heading (left) and for some heading (right)."""
    plt = _plt()
    g = res.grid
    dec = res.decision_altitudes()
    fig, axs = plt.subplots(1, 2, figsize=(12.4, 5.4), constrained_layout=True)
    lo, hi = g.altitudes_m[0], g.altitudes_m[-1]
    mesh = None
    for ax, key, title in ((axs[0], "all_headings_m", "every heading"),
                           (axs[1], "any_heading_m", "some heading")):
        mesh = ax.pcolormesh(_edges(g.east_m), _edges(g.north_m), dec[key], cmap="plasma_r",
                             vmin=lo, vmax=hi if hi > lo else lo + 1.0, shading="flat")
        _decorate(ax, res, len(g.altitudes_m) - 1)
        ax.set_title(f"{res.scenario_name}: decision altitude, {title}\n"
                     f"(altitudes {', '.join(f'{z:.0f}' for z in g.altitudes_m)} m; "
                     "blank: none reaches)", fontsize=9)
    axs[0].legend(fontsize=7, loc="lower right", framealpha=0.8)
    cb = fig.colorbar(mesh, ax=list(axs), shrink=0.85)
    cb.set_label("lowest hand-off altitude with a Bézier plan (m above the target)")
    return _save(fig, path)


def plot_landing(res: ReachResult, path: str | Path) -> Path:
    """Closed-loop refinement: per reachable position, the share of its flights that
    landed within the radius (one panel per altitude, at most 9)."""
    if res.fly is None:
        raise ValueError("this reach map has no closed-loop flights (fly=0)")
    g = res.grid
    na = len(g.altitudes_m)
    picks = sorted(set(np.linspace(0, na - 1, min(na, 9)).round().astype(int).tolist()))
    fig, axs = _panels(len(picks))
    mesh = None
    for ax, a in zip(axs, picks):
        mesh = ax.pcolormesh(_edges(g.east_m), _edges(g.north_m), res.fly.probability[a],
                             cmap="RdYlGn", vmin=0.0, vmax=1.0, shading="flat")
        _decorate(ax, res, a)
        ax.set_title(f"{res.scenario_name}: {res.fly.runs_per_position} flights per position "
                     f"at {g.altitudes_m[a]:.0f} m", fontsize=9)
    axs[0].legend(fontsize=7, loc="lower right", framealpha=0.8)
    cb = fig.colorbar(mesh, ax=list(axs), shrink=0.85)
    cb.set_label(f"probability of landing within {res.fly.radius_m:g} m "
                 "(6DOF closed loop; blank: not reachable)")
    return _save(fig, path)
