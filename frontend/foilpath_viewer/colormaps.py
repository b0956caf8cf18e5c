"""Colour maps of the viewer (its own: the viewer never imports the core or matplotlib).

Colours are ``uint8`` RGB.  Piecewise-linear maps are given by stops ``(t, (r, g, b))`` on
``t ∈ [0, 1]``; values outside ``[lo, hi]`` clamp to the end colours, NaN maps to
``NAN_RGB``.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

NAN_RGB = (128, 128, 128)

# Hypsometric tints: lowland green, upland tan, brown ridges, pale summits.
ELEVATION_STOPS = (
    (0.00, (38, 115, 77)),
    (0.25, (120, 166, 90)),
    (0.50, (214, 196, 133)),
    (0.75, (158, 112, 72)),
    (1.00, (244, 240, 232)),
)

# Perceptually uniform (viridis, 9 samples of matplotlib's table).
VIRIDIS_STOPS = (
    (0.000, (68, 1, 84)), (0.125, (71, 44, 122)), (0.250, (59, 81, 139)),
    (0.375, (44, 113, 142)), (0.500, (33, 145, 140)), (0.625, (39, 173, 129)),
    (0.750, (92, 200, 99)), (0.875, (170, 220, 50)), (1.000, (253, 231, 37)),
)


def piecewise(values, lo: float, hi: float, stops=VIRIDIS_STOPS) -> np.ndarray:
    """Colours ``(..., 3)`` uint8 of ``values`` on a piecewise-linear map over ``[lo, hi]``.

    Parameters
    ----------
    values : array_like
    lo, hi : float
        Range mapped to ``t = 0`` and ``t = 1``; ``hi <= lo`` maps everything to the
        middle of the map.
    stops : sequence of (t, (r, g, b))
        Increasing ``t`` from 0 to 1.
    """
    v = np.asarray(values, dtype=float)
    if hi > lo:
        t = np.clip((v - lo) / (hi - lo), 0.0, 1.0)
    else:
        t = np.full(v.shape, 0.5)
    ts = np.array([s[0] for s in stops])
    rgb = np.array([s[1] for s in stops], dtype=float)
    out = np.stack([np.interp(t, ts, rgb[:, k]) for k in range(3)], axis=-1)
    out = np.rint(out)
    out[np.isnan(v)] = NAN_RGB
    return out.astype(np.uint8)


def elevation_rgb(heights_m, lo_m: float, hi_m: float) -> np.ndarray:
    """Hypsometric colours of terrain heights (m) over ``[lo_m, hi_m]``."""
    return piecewise(heights_m, lo_m, hi_m, ELEVATION_STOPS)


def css_gradient(stops=ELEVATION_STOPS) -> str:
    """A CSS ``linear-gradient`` of a map (for legends in the GUI)."""
    parts = ", ".join(f"rgb{tuple(c)} {100 * t:.0f}%" for t, c in stops)
    return f"linear-gradient(to right, {parts})"


def distinct_colors(n: int, saturation: float = 0.75, value: float = 0.95) -> np.ndarray:
    """``n`` distinguishable colours ``(n, 3)`` uint8: hues a golden angle apart (so the
    first few differ most and neighbours never share a hue), skipping the red/orange and
    magenta hues reserved for fallback kinds."""
    hues = []
    h = 0.58  # start at blue
    while len(hues) < n:
        if not (h < 0.12 or h > 0.80):
            hues.append(h)
        h = (h + 0.6180339887498949) % 1.0
    return np.array([[round(255 * c) for c in colorsys.hsv_to_rgb(hh, saturation, value)]
                     for hh in hues], dtype=np.uint8).reshape(n, 3)


@dataclass(frozen=True)
class KindStyle:
    """How a plan of one kind is drawn.

    Attributes
    ----------
    color : tuple of int or None
        Fixed RGB, or None to use the plan's own palette colour.
    dashed : bool
        Drawn as dashes (fallback kinds), solid otherwise.
    label : str
        Legend text.
    """

    color: tuple[int, int, int] | None
    dashed: bool
    label: str


KIND_STYLES = {
    "bezier": KindStyle(None, False, "Bézier (solid, own colour)"),
    "circle": KindStyle((255, 90, 40), True, "circle fallback (orange, dashed)"),
    "dubins": KindStyle((230, 40, 200), True, "Dubins fallback (magenta, dashed)"),
    "spiral": KindStyle((255, 200, 0), True, "spiral (yellow, dashed)"),
    "drift": KindStyle((0, 185, 160), True, "high-wind drift approach (teal, dashed)"),
    "homing": KindStyle((120, 200, 255), True, "homing approach (sky blue, dashed)"),
}
UNKNOWN_KIND = KindStyle((200, 200, 200), True, "other (grey, dashed)")

KIND_TITLES = {"drift": "high-wind drift approach", "homing": "homing approach",
               "spiral": "baseline spiral"}
"""How a plan of a kind that is neither Bézier nor a fallback is named."""


def kind_title(kind: str, n_curves: int = 0, fallback: bool = False) -> str:
    """``bezier N_C=2``, ``dubins (fallback)``, ``homing approach``; ``fallback``: the
    kind is one of the service's fallback kinds (``GET /v1/vocabulary``)."""
    if kind == "bezier":
        return f"bezier N_C={n_curves}"
    if fallback:
        return f"{kind} (fallback)"
    return KIND_TITLES.get(kind, kind)


def kind_style(kind: str) -> KindStyle:
    """The style of a plan kind (``bezier``, ``circle``, ``dubins``, ``spiral``)."""
    return KIND_STYLES.get(kind, UNKNOWN_KIND)


def plan_colors(kinds) -> np.ndarray:
    """One colour per plan ``(n, 3)`` uint8, all different: Bézier plans take the
    :func:`distinct_colors` sequence (blue to yellow-green hues); fallback plans take
    their kind's hue (orange, magenta, yellow) at lightness varying with their index
    among the plans of that kind, so a fallback is recognisable by hue and dashes and
    still its own colour."""
    kinds = list(kinds)
    n_bez = sum(1 for k in kinds if kind_style(k).color is None)
    palette = distinct_colors(n_bez)
    out = np.zeros((len(kinds), 3), dtype=np.uint8)
    seen: dict[str, int] = {}
    ib = 0
    for i, k in enumerate(kinds):
        style = kind_style(k)
        if style.color is None:
            out[i] = palette[ib]
            ib += 1
            continue
        j = seen.get(k, 0)
        seen[k] = j + 1
        # Alternate darker / lighter shades of the kind's colour.
        f = 1.0 - 0.45 * ((j * 0.618034) % 1.0)
        out[i] = np.clip(np.rint(np.asarray(style.color, dtype=float) * f), 0, 255)
    return out
