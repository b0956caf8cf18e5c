"""The viewer's own frame conversion (NED / local ↔ viser's Z-up world) and colour maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from foilpath_viewer import colormaps, frames, units


def test_local_and_ned_round_trip_to_world():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(50, 3)) * 1000.0
    w = frames.world_from_ned(p)
    assert np.allclose(frames.ned_from_world(w), p)
    # x east, y north, z up = -down.
    assert np.allclose(w[:, 0], p[:, 1]) and np.allclose(w[:, 1], p[:, 0])
    assert np.allclose(w[:, 2], -p[:, 2])
    loc = frames.world_from_local(p[:, 0], p[:, 1], p[:, 2])
    assert np.allclose(frames.local_from_world(loc), p)
    assert np.allclose(frames.world_from_ned(p), (frames.WORLD_FROM_NED @ p.T).T)


def test_world_from_ned_is_a_proper_rotation():
    m = frames.WORLD_FROM_NED
    assert np.allclose(m @ m.T, np.eye(3))
    assert np.linalg.det(m) == pytest.approx(1.0)


def _rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("yaw_deg, forward_world", [
    (0.0, (0.0, 1.0, 0.0)),     # heading north -> world +y
    (90.0, (1.0, 0.0, 0.0)),    # heading east -> world +x
    (180.0, (0.0, -1.0, 0.0)),
    (-90.0, (-1.0, 0.0, 0.0)),
])
def test_glyph_nose_follows_the_heading(yaw_deg, forward_world):
    q = frames.wxyz_world_from_body(0.0, 0.0, math.radians(yaw_deg))
    r = _rot(q)
    assert np.allclose(r @ [1.0, 0.0, 0.0], forward_world, atol=1e-12)
    # Body z (down) points to world -z when level.
    assert np.allclose(r @ [0.0, 0.0, 1.0], (0.0, 0.0, -1.0), atol=1e-12)


def test_pitch_up_and_roll_right():
    # Nose up 30 deg while heading north: the forward axis climbs.
    r = _rot(frames.wxyz_world_from_body(0.0, math.radians(30), 0.0))
    fwd = r @ [1.0, 0.0, 0.0]
    assert fwd[2] == pytest.approx(math.sin(math.radians(30)))
    assert fwd[1] == pytest.approx(math.cos(math.radians(30)))
    # Roll right 20 deg: the right wing (body +y) goes down.
    r = _rot(frames.wxyz_world_from_body(math.radians(20), 0.0, 0.0))
    right = r @ [0.0, 1.0, 0.0]
    assert right[2] == pytest.approx(-math.sin(math.radians(20)))
    assert right[0] == pytest.approx(math.cos(math.radians(20)))  # right of north is east


def test_quaternions_match_the_dcm_for_random_attitudes():
    rng = np.random.default_rng(7)
    phi, theta, psi = rng.uniform(-1.4, 1.4, (3, 40))
    q = frames.wxyz_world_from_body(phi, theta, psi)
    assert q.shape == (40, 4)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.all(q[:, 0] >= 0)
    dcm = frames.WORLD_FROM_NED @ frames.dcm_ned_from_body(phi, theta, psi)
    for k in range(40):
        assert np.allclose(_rot(q[k]), dcm[k], atol=1e-9)


def test_units_and_wind():
    assert units.ft_from_m(152.4) == pytest.approx(500.0)
    assert units.kt_from_mps(1852.0 / 3600.0) == pytest.approx(1.0)
    # Wind from the south blows to the north.
    wn, we = frames.wind_to_vector(10.0, 180.0)
    assert (wn, we) == pytest.approx((10.0, 0.0), abs=1e-12)
    wn, we = frames.wind_to_vector(4.0, 270.0)   # from the west -> to the east
    assert (wn, we) == pytest.approx((0.0, 4.0), abs=1e-12)
    assert frames.wrap_deg(190.0) == pytest.approx(-170.0)
    assert frames.wrap_deg(-180.0) == pytest.approx(180.0)
    assert np.allclose(frames.wrap_deg([360.0, 540.0, -10.0]), [0.0, 180.0, -10.0])


def test_piecewise_map_ends_clamp_and_nan():
    c = colormaps.piecewise([-5.0, 0.0, 10.0, 20.0, np.nan], 0.0, 10.0)
    assert c.dtype == np.uint8 and c.shape == (5, 3)
    assert tuple(c[0]) == colormaps.VIRIDIS_STOPS[0][1] == tuple(c[1])
    assert tuple(c[2]) == colormaps.VIRIDIS_STOPS[-1][1] == tuple(c[3])
    assert tuple(c[4]) == colormaps.NAN_RGB
    mid = colormaps.piecewise([5.0], 0.0, 10.0)[0]
    assert tuple(mid) == colormaps.VIRIDIS_STOPS[4][1]
    # Constant range: the middle of the map, not a division by zero.
    assert tuple(colormaps.piecewise([3.0], 3.0, 3.0)[0]) == colormaps.VIRIDIS_STOPS[4][1]


def test_elevation_map_is_monotone_in_lightness_at_the_top():
    h = np.linspace(0, 1000, 11)
    c = colormaps.elevation_rgb(h, 0, 1000).astype(float)
    assert tuple(c[0].astype(int)) == colormaps.ELEVATION_STOPS[0][1]
    assert tuple(c[-1].astype(int)) == colormaps.ELEVATION_STOPS[-1][1]
    lum = c @ [0.299, 0.587, 0.114]
    assert lum[-1] > lum[5] > lum[0]


def test_plan_colours_all_differ_and_fallbacks_keep_their_hue():
    kinds = ["bezier"] * 30 + ["dubins"] * 6 + ["circle"] * 3 + ["bezier"] * 5
    c = colormaps.plan_colors(kinds)
    assert len({tuple(x) for x in c}) == len(kinds)
    import colorsys

    for k, rgb in zip(kinds, c):
        h, s, v = colorsys.rgb_to_hsv(*(rgb / 255.0))
        if k == "bezier":
            assert 0.12 <= h <= 0.80, (k, h)
        elif k == "dubins":
            base = colorsys.rgb_to_hsv(*(np.array(colormaps.KIND_STYLES["dubins"].color) / 255))
            assert h == pytest.approx(base[0], abs=0.02)
    assert colormaps.kind_style("dubins").dashed and not colormaps.kind_style("bezier").dashed
    assert colormaps.kind_style("no-such").dashed
