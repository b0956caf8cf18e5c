"""The viewer's one place for frames and units (docs/conventions.md, "Frames").

The core works in a local horizontal frame ``(north, east)`` (m) with altitude ``up``
above the target's ground, and its 6DOF plant in NED with 3-2-1 Euler angles
(roll φ, pitch θ, yaw ψ; body axes x forward, y right, z down).  viser's world is Z-up;
the viewer draws ``(x, y, z) = (east, north, up)`` with ``up`` in the **terrain's datum**
(the DEM's metres above the geoid), so a path at altitude ``h`` above the target's
ground is drawn at ``z = h + target_ground_m`` and sits on the terrain mesh as served.

The frame conversions here are the only ones in the viewer (display units: ``units``);
the viewer never imports the numerical core (an import-linter contract checks it).
"""

from __future__ import annotations

import math

import numpy as np
import viser.transforms as vtf

# Rotation taking NED coordinates to the viewer's (east, north, up) world:
# x_world = east, y_world = north, z_world = -down.  A proper rotation (det = +1).
WORLD_FROM_NED = np.array([[0.0, 1.0, 0.0],
                           [1.0, 0.0, 0.0],
                           [0.0, 0.0, -1.0]])


def world_from_local(north_m, east_m, up_m) -> np.ndarray:
    """Viewer world points from local coordinates.

    Parameters
    ----------
    north_m, east_m, up_m : array_like
        Local north, east (m) and height (m, already in the terrain datum), broadcastable.

    Returns
    -------
    ndarray (..., 3)
        ``(east, north, up)``, m.
    """
    n, e, u = np.broadcast_arrays(np.asarray(north_m, dtype=float),
                                  np.asarray(east_m, dtype=float),
                                  np.asarray(up_m, dtype=float))
    return np.stack([e, n, u], axis=-1)


def local_from_world(xyz) -> np.ndarray:
    """``(north, east, up)`` (m) from viewer world points ``(..., 3)``."""
    p = np.asarray(xyz, dtype=float)
    return np.stack([p[..., 1], p[..., 0], p[..., 2]], axis=-1)


def world_from_ned(ned) -> np.ndarray:
    """Viewer world points from NED points ``(..., 3)`` (m): ``(e, n, -d)``."""
    p = np.asarray(ned, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def ned_from_world(xyz) -> np.ndarray:
    """NED points from viewer world points ``(..., 3)`` (m): ``(y, x, -z)``."""
    p = np.asarray(xyz, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def dcm_ned_from_body(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """Direction-cosine matrices ``(..., 3, 3)`` from body (FRD) to NED, 3-2-1 Euler angles
    (``R = Rz(ψ) Ry(θ) Rx(φ)``)."""
    phi, theta, psi = np.broadcast_arrays(np.asarray(roll_rad, dtype=float),
                                          np.asarray(pitch_rad, dtype=float),
                                          np.asarray(yaw_rad, dtype=float))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    r = np.empty(phi.shape + (3, 3))
    r[..., 0, 0] = ct * cp
    r[..., 0, 1] = sf * st * cp - cf * sp
    r[..., 0, 2] = cf * st * cp + sf * sp
    r[..., 1, 0] = ct * sp
    r[..., 1, 1] = sf * st * sp + cf * cp
    r[..., 1, 2] = cf * st * sp - sf * cp
    r[..., 2, 0] = -st
    r[..., 2, 1] = sf * ct
    r[..., 2, 2] = cf * ct
    return r


def wxyz_world_from_body(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """Quaternions ``(..., 4)`` (w, x, y, z) rotating body-FRD coordinates into the viewer
    world: ``R_world_body = WORLD_FROM_NED @ R_ned_body``.  A glyph modelled in body FRD
    axes (x forward, y right, z down) and given this orientation flies with the vehicle's
    attitude."""
    r = WORLD_FROM_NED @ dcm_ned_from_body(roll_rad, pitch_rad, yaw_rad)
    q = vtf.SO3.from_matrix(r).wxyz
    q = np.asarray(q, dtype=float)
    # One hemisphere (w >= 0) so consecutive samples interpolate the short way.
    return np.where(q[..., :1] < 0.0, -q, q)


def wind_to_vector(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """Wind velocity ``(w_n, w_e)`` (m/s, the direction the air moves **to**) from the
    meteorological speed and from-direction (deg clockwise from north)."""
    a = math.radians(from_deg)
    return (-speed_mps * math.cos(a), -speed_mps * math.sin(a))


def heading_unit(heading_deg: float) -> tuple[float, float]:
    """Unit ``(north, east)`` vector of a heading (deg clockwise from north)."""
    a = math.radians(heading_deg)
    return (math.cos(a), math.sin(a))


def wrap_deg(angle_deg):
    """Angles wrapped to (−180, 180] degrees."""
    a = np.asarray(angle_deg, dtype=float)
    w = -((-a + 180.0) % 360.0 - 180.0)
    return float(w) if w.ndim == 0 else w
