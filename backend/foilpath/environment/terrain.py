"""Terrain heightfields on a regular grid in the local (north, east) frame.

A :class:`Heightfield` stores heights (m) on nodes ``north_m = north0_m + i*dn_m``,
``east_m = east0_m + j*de_m``; ``heights_m[i, j]`` (row index ``i`` grows to the *north*,
column index ``j`` to the east — the opposite row order of a north-up image).

Lookups are bilinear inside each grid cell.  The compiled point kernel
:func:`bilinear_height` is what the planner's cost kernel calls; :func:`heights_at` is its
batched form (used by :meth:`Heightfield.height`) and :func:`height_numpy` an independent
vectorised numpy reference for cross-checking.

Outside the grid
----------------
A point is inside when ``0 <= (n - north0)/dn <= ni - 1`` and ``0 <= (e - east0)/de <=
nj - 1`` (closed rectangle of the nodes, widened by :data:`EDGE_TOL` cell so that the
computed last node line is inside).  Every lookup outside — and every NaN query —
returns NaN; callers decide what that means (the planner treats it as infeasible).

Size limit
----------
Grids larger than :data:`MAX_CELLS` nodes are refused by the constructor (a 25 M-node
float64 grid is 200 MB; DEM loaders check the limit before reading a raster).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np

MAX_CELLS = 25_000_000
"""Largest number of grid nodes (``ni * nj``) a :class:`Heightfield` accepts."""

EDGE_TOL = 1e-9
"""Tolerance, in cells, of the inside test: a point within ``EDGE_TOL`` cell of the grid
edge counts as on it (absorbs the rounding of ``north0 + (ni-1)*dn``)."""


@nb.njit(cache=True, fastmath=False)
def bilinear_height(heights, north0, east0, dn, de, n, e):
    """Bilinear height at one point (m); NaN outside the grid.

    Parameters
    ----------
    heights : ndarray (ni, nj) float64
        Node heights, m; row i at north0 + i*dn, column j at east0 + j*de.
    north0, east0 : float
        Position of node (0, 0), m.
    dn, de : float
        Node spacing, m (> 0).
    n, e : float
        Query point, m.

    Returns
    -------
    float
        Height, m (same datum as ``heights``); NaN outside the grid or for NaN input.
    """
    ni, nj = heights.shape
    fi = (n - north0) / dn
    fj = (e - east0) / de
    if not (fi >= -EDGE_TOL and fj >= -EDGE_TOL and fi <= ni - 1 + EDGE_TOL
            and fj <= nj - 1 + EDGE_TOL):
        return np.nan
    i = min(max(int(fi), 0), ni - 2)
    j = min(max(int(fj), 0), nj - 2)
    u = min(max(fi - i, 0.0), 1.0)
    v = min(max(fj - j, 0.0), 1.0)
    h00 = heights[i, j]
    h01 = heights[i, j + 1]
    h10 = heights[i + 1, j]
    h11 = heights[i + 1, j + 1]
    return (1.0 - u) * ((1.0 - v) * h00 + v * h01) + u * ((1.0 - v) * h10 + v * h11)


@nb.njit(cache=True, fastmath=False)
def heights_at(heights, north0, east0, dn, de, north_arr, east_arr, out):
    """Batched :func:`bilinear_height`: ``out[k] = h(north_arr[k], east_arr[k])``.

    Parameters
    ----------
    heights : ndarray (ni, nj) float64
        Node heights, m (C-contiguous).
    north0, east0 : float
        Position of node (0, 0), m.
    dn, de : float
        Node spacing, m (> 0).
    north_arr, east_arr : ndarray (K,) float64
        Query points, m (1-D, same length).
    out : ndarray (K,) float64
        Receives the heights, m; NaN outside the grid.

    Returns
    -------
    ndarray
        ``out`` (filled in place).  Single-threaded.
    """
    for k in range(north_arr.shape[0]):
        out[k] = bilinear_height(heights, north0, east0, dn, de, north_arr[k], east_arr[k])
    return out


@nb.njit(cache=True, fastmath=False)
def bilinear_gradient(heights, north0, east0, dn, de, n, e):
    """Gradient of the bilinear interpolant at one point.

    Inside a cell the interpolant is smooth and the derivative is analytic; on a cell
    edge the cell is chosen exactly as in :func:`bilinear_height` (the lower-index cell,
    except at the last node line).

    Parameters
    ----------
    heights : ndarray (ni, nj) float64
        Node heights, m.
    north0, east0, dn, de : float
        Grid origin and spacing, m.
    n, e : float
        Query point, m.

    Returns
    -------
    (float, float)
        ``(dh/dnorth, dh/deast)`` in m per m; ``(NaN, NaN)`` outside the grid.
    """
    ni, nj = heights.shape
    fi = (n - north0) / dn
    fj = (e - east0) / de
    if not (fi >= -EDGE_TOL and fj >= -EDGE_TOL and fi <= ni - 1 + EDGE_TOL
            and fj <= nj - 1 + EDGE_TOL):
        return np.nan, np.nan
    i = min(max(int(fi), 0), ni - 2)
    j = min(max(int(fj), 0), nj - 2)
    u = min(max(fi - i, 0.0), 1.0)
    v = min(max(fj - j, 0.0), 1.0)
    h00 = heights[i, j]
    h01 = heights[i, j + 1]
    h10 = heights[i + 1, j]
    h11 = heights[i + 1, j + 1]
    dh_du = (1.0 - v) * (h10 - h00) + v * (h11 - h01)
    dh_dv = (1.0 - u) * (h01 - h00) + u * (h11 - h10)
    return dh_du / dn, dh_dv / de


@nb.njit(cache=True, fastmath=False)
def gradients_at(heights, north0, east0, dn, de, north_arr, east_arr, out):
    """Batched :func:`bilinear_gradient`; ``out[k] = (dh/dn, dh/de)`` in m/m, shape (K, 2)."""
    for k in range(north_arr.shape[0]):
        gn, ge = bilinear_gradient(heights, north0, east0, dn, de, north_arr[k], east_arr[k])
        out[k, 0] = gn
        out[k, 1] = ge
    return out


def height_numpy(heights, north0, east0, dn, de, north, east) -> np.ndarray:
    """Vectorised numpy bilinear lookup — the reference the compiled kernels are checked
    against (same semantics, written independently).

    Parameters
    ----------
    heights : ndarray (ni, nj)
        Node heights, m.
    north0, east0, dn, de : float
        Grid origin and spacing, m.
    north, east : array_like
        Query points, m (broadcast together).

    Returns
    -------
    ndarray
        Heights, m, of the broadcast shape; NaN outside the grid.
    """
    h = np.asarray(heights, dtype=np.float64)
    ni, nj = h.shape
    n, e = np.broadcast_arrays(np.asarray(north, dtype=np.float64),
                               np.asarray(east, dtype=np.float64))
    fi = (n - north0) / dn
    fj = (e - east0) / de
    inside = _inside(fi, fj, ni, nj)
    fi_c = np.where(inside, fi, 0.0)
    fj_c = np.where(inside, fj, 0.0)
    i = np.clip(np.floor(fi_c).astype(np.intp), 0, ni - 2)
    j = np.clip(np.floor(fj_c).astype(np.intp), 0, nj - 2)
    u = np.clip(fi_c - i, 0.0, 1.0)
    v = np.clip(fj_c - j, 0.0, 1.0)
    w00 = (1.0 - u) * (1.0 - v)
    w01 = (1.0 - u) * v
    w10 = u * (1.0 - v)
    w11 = u * v
    val = w00 * h[i, j] + w01 * h[i, j + 1] + w10 * h[i + 1, j] + w11 * h[i + 1, j + 1]
    return np.where(inside, val, np.nan)


def _inside(fi, fj, ni: int, nj: int):
    return ((fi >= -EDGE_TOL) & (fj >= -EDGE_TOL) & (fi <= ni - 1 + EDGE_TOL)
            & (fj <= nj - 1 + EDGE_TOL))


class GridBounds(NamedTuple):
    """Closed rectangle covered by a grid's nodes, m (local frame)."""

    north_min_m: float
    north_max_m: float
    east_min_m: float
    east_max_m: float


@dataclass(frozen=True, eq=False)
class Heightfield:
    """Regular-grid terrain in the local frame.

    Attributes
    ----------
    heights_m : ndarray (ni, nj) float64
        Node heights, m (datum given by ``datum``); ``heights_m[i, j]`` is at
        ``(north0_m + i*dn_m, east0_m + j*de_m)``.
    north0_m, east0_m : float
        Local position of node (0, 0) (the south-west corner), m.
    dn_m, de_m : float
        Grid spacing along north / east, m.
    name : str
        Human-readable name (built-in name or file stem).
    datum : str
        What heights are measured from, e.g. "EGM96 geoid" or "target ground".
    georef : dict
        Optional georeference (reference lat/lon, CRS, source, crop) kept for exports;
        JSON-serialisable.

    Raises
    ------
    ValueError
        Not a 2-D grid of at least 2x2, more than :data:`MAX_CELLS` nodes, non-finite
        heights, or non-positive spacing.
    """

    heights_m: np.ndarray
    north0_m: float
    east0_m: float
    dn_m: float
    de_m: float
    name: str = "unnamed"
    datum: str = "unspecified"
    georef: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        shape = np.shape(self.heights_m)
        if len(shape) != 2 or shape[0] < 2 or shape[1] < 2:
            raise ValueError(f"heights_m must be a 2-D grid of at least 2x2, got shape {shape}")
        cells = int(shape[0]) * int(shape[1])
        if cells > MAX_CELLS:
            raise ValueError(
                f"terrain grid {shape[0]}x{shape[1]} has {cells} nodes, above the limit "
                f"MAX_CELLS={MAX_CELLS}; crop it or use a coarser spacing")
        h = np.ascontiguousarray(self.heights_m, dtype=np.float64)
        if not np.all(np.isfinite(h)):
            raise ValueError("heights_m contains non-finite values (fill voids first)")
        for name in ("north0_m", "east0_m", "dn_m", "de_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if not (self.dn_m > 0 and self.de_m > 0):
            raise ValueError("grid spacing dn_m, de_m must be positive")
        object.__setattr__(self, "heights_m", h)

    @classmethod
    def flat(cls, height_m: float = 0.0, half_extent_m: float = 100_000.0) -> Heightfield:
        """Flat ground at ``height_m`` (m) over a square of half side ``half_extent_m`` (m)."""
        return cls(np.full((2, 2), float(height_m)), -half_extent_m, -half_extent_m,
                   2 * half_extent_m, 2 * half_extent_m, name="flat", datum="target ground")

    @property
    def kernel_args(self) -> tuple:
        """``(heights, north0, east0, dn, de)`` for the compiled kernels."""
        return (self.heights_m, float(self.north0_m), float(self.east0_m),
                float(self.dn_m), float(self.de_m))

    @property
    def shape(self) -> tuple[int, int]:
        """``(ni, nj)``: node counts along north and east."""
        return self.heights_m.shape

    @property
    def north_nodes_m(self) -> np.ndarray:
        """North coordinate of each grid row, m (ascending)."""
        return self.north0_m + self.dn_m * np.arange(self.shape[0])

    @property
    def east_nodes_m(self) -> np.ndarray:
        """East coordinate of each grid column, m (ascending)."""
        return self.east0_m + self.de_m * np.arange(self.shape[1])

    @property
    def bounds(self) -> GridBounds:
        """Closed rectangle of the nodes, m: ``(north_min, north_max, east_min, east_max)``."""
        ni, nj = self.shape
        return GridBounds(float(self.north0_m), float(self.north0_m + (ni - 1) * self.dn_m),
                          float(self.east0_m), float(self.east0_m + (nj - 1) * self.de_m))

    def contains(self, north_m, east_m):
        """True where the point (``north_m``, ``east_m``: floats or arrays, m, broadcast
        together) lies on the grid, where lookups are not NaN: a bool, or an array of them.
        """
        ni, nj = self.shape
        fi = (np.asarray(north_m, dtype=np.float64) - self.north0_m) / self.dn_m
        fj = (np.asarray(east_m, dtype=np.float64) - self.east0_m) / self.de_m
        inside = _inside(fi, fj, ni, nj)
        return inside if np.ndim(inside) else bool(inside)

    def height(self, north_m, east_m):
        """Bilinear height(s) in m at the given point(s); NaN outside the grid.

        Parameters
        ----------
        north_m, east_m : float or array_like
            Points, m (broadcast together).

        Returns
        -------
        float or ndarray
            Heights, m, a float for scalar input.  Compiled (:func:`heights_at`).
        """
        n = np.asarray(north_m, dtype=np.float64)
        e = np.asarray(east_m, dtype=np.float64)
        nb_, eb = np.broadcast_arrays(n, e)
        flat_n = np.ascontiguousarray(nb_).ravel()
        flat_e = np.ascontiguousarray(eb).ravel()
        out = np.empty(flat_n.size)
        heights_at(*self.kernel_args, flat_n, flat_e, out)
        out = out.reshape(nb_.shape)
        return out if out.ndim else float(out)

    def height_numpy(self, north_m, east_m):
        """Same as :meth:`height` through the numpy reference :func:`height_numpy`."""
        out = height_numpy(*self.kernel_args, north_m, east_m)
        return out if out.ndim else float(out)

    def gradient(self, north_m, east_m) -> np.ndarray:
        """Gradient of the bilinear surface, ``(..., 2)`` = (dh/dnorth, dh/deast), m/m.

        NaN outside the grid.  On cell edges the lower-index cell's derivative is used
        (the interpolant is continuous but its derivative jumps there).
        """
        n = np.asarray(north_m, dtype=np.float64)
        e = np.asarray(east_m, dtype=np.float64)
        nb_, eb = np.broadcast_arrays(n, e)
        flat_n = np.ascontiguousarray(nb_).ravel()
        flat_e = np.ascontiguousarray(eb).ravel()
        out = np.empty((flat_n.size, 2))
        gradients_at(*self.kernel_args, flat_n, flat_e, out)
        return out.reshape(nb_.shape + (2,))

    def slope(self, north_m, east_m):
        """Slope angle of the surface, rad in [0, π/2): ``arctan(|∇h|)``; NaN outside.

        ``tan(slope)`` is the slope in m/m (rise over run along the steepest direction).
        """
        g = self.gradient(north_m, east_m)
        s = np.arctan(np.hypot(g[..., 0], g[..., 1]))
        return s if s.ndim else float(s)

    def max_height_in_disc(self, north_m: float, east_m: float, radius_m: float) -> float:
        """Upper bound of the terrain height over a disc, m.

        Returns the largest node height of every grid cell that intersects the disc of
        centre ``(north_m, east_m)`` and radius ``radius_m`` (m).  A bilinear cell never
        exceeds its highest node, so this bounds the interpolated surface over the disc
        from above; it is exact when the highest such node lies inside the disc.  Cells
        outside the grid are ignored; NaN when the disc misses the grid entirely.
        """
        ni, nj = self.shape
        r = float(radius_m)
        if not (r >= 0.0):
            raise ValueError(f"radius_m must be >= 0, got {radius_m!r}")
        fi0 = (north_m - r - self.north0_m) / self.dn_m
        fi1 = (north_m + r - self.north0_m) / self.dn_m
        fj0 = (east_m - r - self.east0_m) / self.de_m
        fj1 = (east_m + r - self.east0_m) / self.de_m
        i0 = max(int(math.floor(fi0)), 0)
        i1 = min(int(math.floor(fi1)), ni - 2)
        j0 = max(int(math.floor(fj0)), 0)
        j1 = min(int(math.floor(fj1)), nj - 2)
        if i0 > i1 or j0 > j1:
            return math.nan
        ci = np.arange(i0, i1 + 1)
        cj = np.arange(j0, j1 + 1)
        # closest point of each cell rectangle to the centre
        cn_lo = self.north0_m + ci * self.dn_m
        ce_lo = self.east0_m + cj * self.de_m
        dn_ = np.maximum(np.maximum(cn_lo - north_m, north_m - (cn_lo + self.dn_m)), 0.0)
        de_ = np.maximum(np.maximum(ce_lo - east_m, east_m - (ce_lo + self.de_m)), 0.0)
        hit = dn_[:, None] ** 2 + de_[None, :] ** 2 <= r * r
        if not hit.any():
            return math.nan
        h = self.heights_m
        sub = h[i0:i1 + 2, j0:j1 + 2]
        cell_max = np.maximum(np.maximum(sub[:-1, :-1], sub[:-1, 1:]),
                              np.maximum(sub[1:, :-1], sub[1:, 1:]))
        return float(cell_max[hit].max())

    def relative_to(self, elevation_m: float) -> Heightfield:
        """Copy with heights measured above ``elevation_m`` (e.g. the target's ground)."""
        return Heightfield(self.heights_m - elevation_m, self.north0_m, self.east0_m,
                           self.dn_m, self.de_m, name=self.name,
                           datum=f"{elevation_m:.2f} m above {self.datum}",
                           georef=dict(self.georef))
