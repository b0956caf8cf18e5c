"""The terrain's height grid as the viewer holds it, and ray picking on it.

The service sends the grid of ``GET /v1/terrains/{id}/heights``; :class:`HeightGrid`
stores it with the surface the core uses between nodes (bilinear in each cell), so a
click picks the same ground the planner and the simulator see.  Coordinates are the
local ``(north, east)`` (m) about the terrain's reference point; heights are in the
terrain's datum (m).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass

import numpy as np

from .frames import local_from_world, world_from_local


@dataclass(frozen=True)
class HeightGrid:
    """A regular height grid.

    Attributes
    ----------
    north0_m, east0_m : float
        Local position of node ``[0, 0]``, m.
    dn_m, de_m : float
        Node spacing along north (rows) and east (columns), m (> 0).
    heights_m : ndarray (ni, nj) float32
        Node heights, m (the terrain's datum).
    datum : str
        Height datum as the service states it (e.g. ``EGM96 geoid``).
    name : str
    """

    north0_m: float
    east0_m: float
    dn_m: float
    de_m: float
    heights_m: np.ndarray
    datum: str = ""
    name: str = ""

    def __post_init__(self):
        h = np.asarray(self.heights_m, dtype=np.float32)
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise ValueError(f"heights must be a 2-D grid of at least 2 x 2 nodes, got shape "
                             f"{h.shape}")
        if not (self.dn_m > 0 and self.de_m > 0 and math.isfinite(self.dn_m)
                and math.isfinite(self.de_m)):
            raise ValueError(f"spacing must be positive, got ({self.dn_m}, {self.de_m}) m")
        if not np.all(np.isfinite(h)):
            raise ValueError("heights must be finite")
        object.__setattr__(self, "heights_m", h)

    @classmethod
    def from_json(cls, doc: dict) -> HeightGrid:
        """Parse the service's compact grid (``GET /v1/terrains/{id}/heights``).

        Accepted fields: ``shape`` ``[ni, nj]``; ``spacing_m`` ``[dn, de]`` (or
        ``spacing``), each ``{"north_m", "east_m"}`` or a pair; ``origin_m`` likewise;
        ``values_b64``: base64 of ``ni*nj`` little-endian float32 in row-major order (row
        ``i`` at ``north = origin.north_m + i*spacing.north_m``), or ``values`` as a list;
        optional ``datum``, ``id`` / ``name``.
        """
        try:
            shape = tuple(int(v) for v in doc["shape"])
            spacing = _pair(doc, "spacing_m", "spacing", ("north_m", "east_m"))
            origin = _pair(doc, "origin_m", "origin", ("north_m", "east_m"))
            values = doc.get("values_b64", doc.get("values"))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"height grid: missing or bad field ({exc})") from exc
        if isinstance(values, str):
            raw = base64.b64decode(values)
            kind = str(doc.get("dtype", "float32")).lower()
            if kind not in ("float32", "float64"):
                raise ValueError(f"height grid: unsupported dtype {kind!r}")
            order = "<" if str(doc.get("byte_order", "little")).lower() == "little" else ">"
            arr = np.frombuffer(raw, dtype=np.dtype(order + ("f4" if kind == "float32" else "f8")))
        else:
            arr = np.asarray(values, dtype=np.float64)
        if arr.size != shape[0] * shape[1]:
            raise ValueError(f"height grid: {arr.size} values for shape {shape}")
        return cls(float(origin[0]), float(origin[1]), float(spacing[0]), float(spacing[1]),
                   arr.reshape(shape).astype(np.float32), str(doc.get("datum", "")),
                   str(doc.get("name", doc.get("id", ""))))

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights_m.shape

    @property
    def north_max_m(self) -> float:
        return self.north0_m + (self.shape[0] - 1) * self.dn_m

    @property
    def east_max_m(self) -> float:
        return self.east0_m + (self.shape[1] - 1) * self.de_m

    @property
    def height_range_m(self) -> tuple[float, float]:
        return float(self.heights_m.min()), float(self.heights_m.max())

    def contains(self, north_m, east_m):
        """True where ``(north, east)`` lies on the grid (edges included)."""
        n = np.asarray(north_m, dtype=float)
        e = np.asarray(east_m, dtype=float)
        return ((n >= self.north0_m) & (n <= self.north_max_m)
                & (e >= self.east0_m) & (e <= self.east_max_m))

    def height(self, north_m, east_m):
        """Bilinear height (m) at local points; NaN off the grid."""
        n = np.asarray(north_m, dtype=float)
        e = np.asarray(east_m, dtype=float)
        ni, nj = self.shape
        u = (n - self.north0_m) / self.dn_m
        v = (e - self.east0_m) / self.de_m
        i = np.clip(np.floor(u), 0, ni - 2).astype(int)
        j = np.clip(np.floor(v), 0, nj - 2).astype(int)
        fu = u - i
        fv = v - j
        h = self.heights_m.astype(np.float64)
        out = (h[i, j] * (1 - fu) * (1 - fv) + h[i + 1, j] * fu * (1 - fv)
               + h[i, j + 1] * (1 - fu) * fv + h[i + 1, j + 1] * fu * fv)
        out = np.where(self.contains(n, e), out, np.nan)
        return float(out) if out.ndim == 0 else out

    def intersect_world_ray(self, origin_xyz, direction_xyz) -> np.ndarray | None:
        """:meth:`intersect_ray` for a ray in the viewer's world frame (viser's click ray);
        returns the hit as a world point ``(east, north, up)`` or None."""
        o = local_from_world(np.asarray(origin_xyz, dtype=float))
        d = local_from_world(np.asarray(direction_xyz, dtype=float))
        hit = self.intersect_ray(o, d)
        if hit is None:
            return None
        return world_from_local(hit[0], hit[1], hit[2])

    def intersect_ray(self, origin_neu, direction_neu) -> np.ndarray | None:
        """First point where a ray meets the bilinear surface.

        The ray is clipped to the grid rectangle and to the height range, cut at every
        grid line it crosses; inside one cell the surface height along the ray is a
        quadratic in the ray parameter, so the first root is found in closed form per
        cell (no marching step that could jump over a ridge).

        Parameters
        ----------
        origin_neu, direction_neu : array_like (3,)
            Ray origin and direction ``(north, east, up)`` (m; direction any non-zero
            length).

        Returns
        -------
        ndarray (3,) or None
            ``(north, east, up)`` of the hit, or None when the ray misses the grid's
            surface.  Where the ray enters the grid already at or below the surface, the
            entry point is the hit.
        """
        o = np.asarray(origin_neu, dtype=float).reshape(3)
        d = np.asarray(direction_neu, dtype=float).reshape(3)
        norm = float(np.linalg.norm(d))
        if not (norm > 0 and math.isfinite(norm)) or not np.all(np.isfinite(o)):
            raise ValueError("ray origin must be finite and its direction non-zero")
        d = d / norm
        t0, t1 = 0.0, math.inf
        for k, lo, hi in ((0, self.north0_m, self.north_max_m),
                          (1, self.east0_m, self.east_max_m)):
            if abs(d[k]) < 1e-12:
                if o[k] < lo or o[k] > hi:
                    return None
                continue
            ta, tb = (lo - o[k]) / d[k], (hi - o[k]) / d[k]
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        hmin, hmax = self.height_range_m
        # Above hmax the ray cannot touch the surface; below hmin it is under it.
        if o[2] > hmax:
            if d[2] >= 0.0:
                return None
            t0 = max(t0, (hmax - o[2]) / d[2])
        if d[2] > 0.0:
            t1 = min(t1, (hmax - o[2]) / d[2])
        if not t1 >= t0:
            return None
        if d[2] < 0.0:
            t1 = max(t0, min(t1, (hmin - o[2]) / d[2]))
        if not (t1 >= t0 and math.isfinite(t1)):
            return None
        return self._first_root(o, d, t0, t1)

    def _first_root(self, o, d, t0, t1):
        cuts = [np.array([t0, t1])]
        for k, start, step, count in ((0, self.north0_m, self.dn_m, self.shape[0]),
                                      (1, self.east0_m, self.de_m, self.shape[1])):
            if abs(d[k]) < 1e-12:
                continue
            lines = start + step * np.arange(count)
            t = (lines - o[k]) / d[k]
            cuts.append(t[(t > t0) & (t < t1)])
        ts = np.unique(np.concatenate(cuts))
        ta, tb = ts[:-1], ts[1:]
        keep = tb > ta
        ta, tb = ta[keep], tb[keep]
        if ta.size == 0:
            ta = tb = np.array([t0])
        tm = 0.5 * (ta + tb)
        ni, nj = self.shape
        un = (o[0] + d[0] * tm - self.north0_m) / self.dn_m
        ve = (o[1] + d[1] * tm - self.east0_m) / self.de_m
        i = np.clip(np.floor(un), 0, ni - 2).astype(int)
        j = np.clip(np.floor(ve), 0, nj - 2).astype(int)
        h = self.heights_m.astype(np.float64)
        h00, h10, h01, h11 = h[i, j], h[i + 1, j], h[i, j + 1], h[i + 1, j + 1]
        # Cell-fraction coordinates along the ray: u = u0 + u1 t, v = v0 + v1 t.
        u0 = (o[0] - (self.north0_m + i * self.dn_m)) / self.dn_m
        u1 = d[0] / self.dn_m
        v0 = (o[1] - (self.east0_m + j * self.de_m)) / self.de_m
        v1 = d[1] / self.de_m
        bu, bv, kk = h10 - h00, h01 - h00, h11 - h10 - h01 + h00
        c0 = h00 + bu * u0 + bv * v0 + kk * u0 * v0
        c1 = bu * u1 + bv * v1 + kk * (u0 * v1 + u1 * v0)
        c2 = kk * u1 * v1
        # f(t) = up(t) - h(t) = a t^2 + b t + c
        a, b, c = -c2, d[2] - c1, o[2] - c0
        f_a = a * ta * ta + b * ta + c
        eps = 1e-9 * max(1.0, float(t1))
        best = math.inf
        for idx in range(ta.size):
            lo, hi = ta[idx], tb[idx]
            if f_a[idx] <= 0.0:
                best = lo
                break
            roots = _quadratic_roots(a[idx], b[idx], c[idx])
            inside = [r for r in roots if lo - eps <= r <= hi + eps]
            if inside:
                best = min(max(r, lo) for r in inside)
                break
        if not math.isfinite(best):
            f_end = a[-1] * tb[-1] ** 2 + b[-1] * tb[-1] + c[-1]
            if f_end > 1e-9:
                return None
            best = float(tb[-1])
        p = o + best * d
        up = self.height(p[0], p[1])
        return np.array([p[0], p[1], up if math.isfinite(up) else p[2]])


def _pair(doc, key, alt, names) -> tuple[float, float]:
    v = doc.get(key, doc.get(alt))
    if isinstance(v, dict):
        return float(v[names[0]]), float(v[names[1]])
    if v is None:
        raise KeyError(key)
    return float(v[0]), float(v[1])


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of ``a t² + b t + c`` (numerically stable form)."""
    scale = max(abs(a), abs(b), abs(c), 1e-300)
    if abs(a) <= 1e-14 * scale:
        return [] if abs(b) <= 1e-300 else [-c / b]
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    roots = [q / a]
    if q != 0:
        roots.append(c / q)
    return sorted(roots)


@dataclass(frozen=True)
class LandCheck:
    """Where a drop can go on a grid: water is heights at or below 0 m in the datum (the
    sea of an SRTM/DTED tile; a grid's heights are finite: the service fills voids).

    Attributes
    ----------
    water_fraction : float
        Share of the grid's nodes.
    land_point : (north, east) or None
        The land node nearest the grid's centre that has no water within
        ``margin_m`` and is at least ``margin_m`` from the grid's edges (None: no such
        node).
    """

    water_fraction: float
    land_point: tuple[float, float] | None


def land_check(grid: HeightGrid, margin_m: float = 400.0, sea_level_m: float = 0.0
               ) -> LandCheck:
    """Water and a land point (see :class:`LandCheck`) of a height grid."""
    h = np.asarray(grid.heights_m, dtype=float)
    water = h <= sea_level_m
    bad = water
    ni, nj = h.shape
    # Dilate the bad mask by the margin (a square of k nodes each way).
    k = max(1, int(math.ceil(margin_m / max(min(grid.dn_m, grid.de_m), 1e-9))))
    k = min(k, max(ni, nj))
    grown = _dilate(bad, k)
    ok = ~grown
    ok[:k, :] = ok[-k:, :] = False
    ok[:, :k] = ok[:, -k:] = False
    point = None
    idx = np.argwhere(ok)
    if idx.size:
        ci, cj = 0.5 * (ni - 1), 0.5 * (nj - 1)
        d2 = ((idx[:, 0] - ci) * grid.dn_m) ** 2 + ((idx[:, 1] - cj) * grid.de_m) ** 2
        i, j = idx[int(np.argmin(d2))]
        point = (float(grid.north0_m + i * grid.dn_m), float(grid.east0_m + j * grid.de_m))
    return LandCheck(float(water.sum()) / max(h.size, 1), point)


def _dilate(mask: np.ndarray, k: int) -> np.ndarray:
    """``mask`` grown by ``k`` nodes along both axes (a square structuring element)."""
    rows = mask.copy()
    for s in range(1, k + 1):
        rows[s:, :] |= mask[:-s, :]
        rows[:-s, :] |= mask[s:, :]
    out = rows.copy()
    for s in range(1, k + 1):
        out[:, s:] |= rows[:, :-s]
        out[:, :-s] |= rows[:, s:]
    return out


@dataclass(frozen=True)
class TriangulatedGrid:
    """The surface a regular-grid triangle mesh draws (the terrain GLB): nodes at
    ``(north0 + i dn, east0 + j de)`` with heights ``heights_m[i, j]``, each cell split
    into two planar triangles along its ``(i, j)–(i+1, j+1)`` diagonal (``main``) or the
    other one.  Between the nodes it departs from the bilinear surface by metres on
    steep ground (18 m in Waimea Canyon): what is draped over the drawn terrain must
    follow this surface, not the bilinear one."""

    north0_m: float
    east0_m: float
    dn_m: float
    de_m: float
    heights_m: np.ndarray
    main: bool = True

    @classmethod
    def from_mesh(cls, vertices, faces) -> TriangulatedGrid | None:
        """The surface of a mesh whose vertices ``(east, north, up)`` form a regular grid
        (None if they do not)."""
        v = np.asarray(vertices, dtype=float)
        xs, ys = np.unique(v[:, 0]), np.unique(v[:, 1])
        ni, nj = len(ys), len(xs)
        if ni < 2 or nj < 2 or ni * nj != len(v) or len(faces) == 0:
            return None
        dx, dy = np.diff(xs), np.diff(ys)
        if not (np.allclose(dx, dx[0], rtol=1e-4) and np.allclose(dy, dy[0], rtol=1e-4)):
            return None
        order = np.lexsort((v[:, 0], v[:, 1]))        # north-major, east fastest
        pos = np.empty(len(v), dtype=int)
        pos[order] = np.arange(len(v))
        ij = np.stack(np.divmod(pos[np.asarray(faces[0])], nj), axis=-1)
        rel = {tuple(x) for x in ij - ij.min(axis=0)}
        return cls(float(ys[0]), float(xs[0]), float(dy[0]), float(dx[0]),
                   v[order, 2].reshape(ni, nj), main={(0, 0), (1, 1)} <= rel)

    def height(self, north_m, east_m):
        """Height (m) of the triangulated surface at local points; NaN off the grid."""
        n = np.asarray(north_m, dtype=float)
        e = np.asarray(east_m, dtype=float)
        h = self.heights_m
        ni, nj = h.shape
        u = (n - self.north0_m) / self.dn_m
        w = (e - self.east0_m) / self.de_m
        inside = (u >= 0) & (u <= ni - 1) & (w >= 0) & (w <= nj - 1)
        i = np.clip(np.floor(u), 0, ni - 2).astype(int)
        j = np.clip(np.floor(w), 0, nj - 2).astype(int)
        fu, fw = u - i, w - j
        h00, h10, h01, h11 = h[i, j], h[i + 1, j], h[i, j + 1], h[i + 1, j + 1]
        if self.main:
            out = np.where(fw >= fu, h00 + fw * (h01 - h00) + fu * (h11 - h01),
                           h00 + fu * (h10 - h00) + fw * (h11 - h10))
        else:
            out = np.where(fu + fw <= 1.0, h00 + fu * (h10 - h00) + fw * (h01 - h00),
                           h11 + (1 - fu) * (h01 - h11) + (1 - fw) * (h10 - h11))
        out = np.where(inside, out, np.nan)
        return float(out) if out.ndim == 0 else out
