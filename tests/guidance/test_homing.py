"""The homing approach (foilpath.guidance.homing, Eqs. K1-K3): the brake and heading whose
steady glide lands on the target, checked against closed forms of the straight glide in
steady wind and against a second solution of (K2) by root finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from foilpath.guidance import homing
from foilpath.vehicle.parameters import KinematicParams

# the reference vehicle's straight-glide polar against symmetric brake, every 0.1
# (sim.glide_control.brake_polar, docs/vehicle.md): airspeed 7.56 -> 4.48 m/s
DS = np.linspace(0.0, 1.0, 11)
VH = np.array([7.56, 7.08, 6.65, 6.27, 5.92, 5.61, 5.34, 5.09, 4.87, 4.66, 4.48])
VZ = np.array([4.11, 4.32, 4.46, 4.55, 4.60, 4.62, 4.62, 4.60, 4.57, 4.53, 4.48])
POLAR = (DS, VH, VZ)
KIN = KinematicParams()


def _ground_velocity(cmd, wind):
    v = float(np.interp(cmd.brake, DS, VH))
    return (v * math.cos(cmd.heading_rad) + wind[0], v * math.sin(cmd.heading_rad) + wind[1])


def test_reach_case_glides_onto_the_target_and_matches_a_root_finder():
    """(K2): in a 6 m/s wind from the north, 20 m upwind and 8 m across of the target at
    80 m, the commanded brake's ground velocity points at the target with the speed
    d V_z(δ) / h; δ agrees with brentq on the same (interpolated) polar."""
    wind = (-6.0, 0.0)  # air moving south: the wind blows from the north
    d = (-20.0, 8.0)  # the target is south (downwind) and east of the vehicle
    h = 80.0
    cmd = homing.homing_command(d, h, h, wind, POLAR, 1.0)
    assert cmd.case == "reach"

    def f(x):
        vz = np.interp(x, DS, VZ)
        r = np.array(d) * vz / h - np.array(wind)
        return np.hypot(*r) - np.interp(x, DS, VH)

    root = brentq(f, 0.0, 1.0, xtol=1e-10)
    assert cmd.brake == pytest.approx(root, abs=0.01)
    g = _ground_velocity(cmd, wind)
    vz = float(np.interp(cmd.brake, DS, VZ))
    want = np.array(d) * vz / h
    assert np.allclose(g, want, atol=0.05)  # m/s; the polar is interpolated linearly


def test_short_case_is_the_farthest_glide_and_its_miss_the_closed_form():
    """Out of reach (60 m straight downwind of the target, 100 m up, a 6.5 m/s wind): no
    brake, facing into the wind; the prediction lands short by
    D − (V_ss − W) h / V_z, the straight glide's closed form."""
    w = 6.5
    wind = (-w, 0.0)
    d, h = (60.0, 0.0), 100.0
    cmd = homing.homing_command(d, h, h, wind, POLAR, 1.0)
    assert cmd.case == "short" and cmd.brake == 0.0
    assert math.cos(cmd.heading_rad) == pytest.approx(1.0)
    p = homing.homing_plan((0.0, 0.0), h, 0.0, d, wind, POLAR, 1.0, KIN, dt_s=0.1)
    reach = (7.56 - w) * h / 4.11
    assert p.kind == "homing"
    assert p.predicted_miss_m == pytest.approx(60.0 - reach, abs=0.05)
    assert p.path.altitude_m[-1] == pytest.approx(0.0, abs=1e-9)


def test_long_case_zig_zags_at_full_brake_about_the_needed_direction():
    """Too much energy (the target 5 m downwind, 120 m up, in a 3.5 m/s wind: even full
    brake would carry the vehicle past it): full brake, and the heading's component along
    r(1) equals |r(1)|, on either side of it."""
    wind = (-3.5, 0.0)
    d, h = (-5.0, 0.0), 120.0
    cmd = homing.homing_command(d, h, h, wind, POLAR, 1.0)
    assert cmd.case == "long" and cmd.brake == 1.0
    rn, re, rm = homing.needed_air_velocity(d, h, wind, POLAR)
    along = VH[-1] * math.cos(cmd.heading_rad - math.atan2(re[-1], rn[-1]))
    assert along == pytest.approx(rm[-1], abs=1e-9)
    other = homing.homing_command(d, h, h, wind, POLAR, 1.0, side=-cmd.side)
    assert other.side == -cmd.side  # on the line: the leg being flown is kept, either way
    assert math.cos(other.heading_rad - math.atan2(re[-1], rn[-1])) == pytest.approx(
        math.cos(cmd.heading_rad - math.atan2(re[-1], rn[-1])))
    # the target 3 m to the left of the line (beyond SWITCH_M): a right leg turns back
    ang = math.atan2(re[-1], rn[-1])
    left = (d[0] + 3.0 * math.sin(ang), d[1] - 3.0 * math.cos(ang))
    assert homing.homing_command(left, h, h, wind, POLAR, 1.0, side=1).side == -1
    assert homing.homing_command(left, h, h, wind, POLAR, 1.0, side=-1).side == -1


def test_landing_heading_is_held_near_into_the_wind():
    """(K3): below 10 m above the ground the heading stays within 30° of into-the-wind,
    though the law would cross the wind to reach a target off to the side."""
    wind = (-5.0, 0.0)  # into the wind: north, 0 rad
    d = (0.0, 60.0)  # the target 60 m to the east
    high = homing.homing_command(d, 40.0, 40.0, wind, POLAR, 1.0)
    low = homing.homing_command(d, 8.0, 8.0, wind, POLAR, 1.0)
    assert abs(math.degrees(high.heading_rad)) > 30.0
    assert abs(math.degrees(low.heading_rad)) == pytest.approx(30.0, abs=1e-9)


def test_max_brake_cuts_the_polar():
    """With δ_max = 0.5 the law never asks for more, and the long case sets in sooner."""
    wind = (-5.0, 0.0)
    d, h = (-5.0, 0.0), 100.0  # 5 m upwind of the target: |r| ≈ 4.8 m/s at any δ
    full = homing.homing_command(d, h, h, wind, POLAR, 1.0)
    half = homing.homing_command(d, h, h, wind, POLAR, 0.5)
    assert full.case == "reach" and full.brake > 0.5
    assert half.case == "long" and half.brake == 0.5


@pytest.mark.parametrize("downwind_m, want", [
    (0.0, True),  # over the target: the brakes hold it against the wind
    (60.0, False),  # out of reach: the glide at δ = 0 reaches 38.0 m
    (28.0, True),  # in reach with the 25 % margin (28 / 0.75 = 37.3 m ≤ 38.0 m)
    (32.0, False),  # in reach, but not with the margin (42.7 m)
    (-200.0, False),  # 200 m upwind: the height would need a long zig-zag
])
def test_hand_over_test(downwind_m, want):
    """``homing_reachable`` 100 m up in a 6 m/s wind from the north (the air moving
    south), the vehicle ``downwind_m`` south of the target: the straight glide into the
    wind at δ = 0 covers (V_ss − W) h / V_z = (7.56 − 6) 100 / 4.11 = 38.0 m."""
    d = (downwind_m, 0.0)  # target − vehicle: north when the vehicle is downwind
    assert homing.homing_reachable(d, 100.0, (-6.0, 0.0), POLAR, 1.0, 0.25, 0.1) is want


def test_turn_onto_matches_the_arc_closed_form():
    """Eq. (F2): a half turn at ψ̇_max in a 2 m/s wind ends 2 ρ across the start, drifted
    by W t, with t = π / ψ̇_max, and sinks (V_z + k_yr ψ̇_max) t."""
    k = KIN
    end = homing.turn_onto(0.0, 0.0, 100.0, 0.0, math.pi - 1e-9, (0.0, 2.0),
                           k.v_ss_mps, k.v_z_mps, k.k_yr_m_per_rad, k.yaw_rate_max_rad_s)
    t = math.pi / k.yaw_rate_max_rad_s
    rho = k.v_ss_mps / k.yaw_rate_max_rad_s
    assert end.duration_s == pytest.approx(t, rel=1e-6)
    assert end.north_m == pytest.approx(0.0, abs=1e-6)
    assert end.east_m == pytest.approx(2.0 * rho + 2.0 * t, rel=1e-6)
    assert end.altitude_m == pytest.approx(
        100.0 - (k.v_z_mps + k.k_yr_m_per_rad * k.yaw_rate_max_rad_s) * t, rel=1e-9)


def test_a_ridge_under_the_glide_blocks_the_hand_over():
    """``homing_clear``: the law's predicted glide from 60 m upwind, 100 m up, in a 6 m/s
    wind, over a 2 km flat grid is clear; a 90 m ridge 30 m short of the target (across
    the whole grid) is under the glide, which is then not clear (the loop keeps planning:
    the Bézier planner's terrain constraint is what flies round it)."""
    from foilpath.environment.terrain import Heightfield

    x = np.arange(-1000.0, 1001.0, 10.0)
    flat = Heightfield(np.zeros((x.size, x.size)), -1000.0, -1000.0, 10.0, 10.0)
    ridge_h = np.zeros((x.size, x.size))
    ridge_h[np.abs(x + 30.0) <= 10.0, :] = 90.0  # rows are north: a ridge at n = −30 m
    ridge = Heightfield(ridge_h, -1000.0, -1000.0, 10.0, 10.0)
    # the vehicle 60 m south (upwind of a wind blowing north), facing north
    wind = (6.0, 0.0)
    p = homing.homing_plan((-60.0, 0.0), 100.0, 0.0, (0.0, 0.0), wind, POLAR, 1.0, KIN)
    assert p.predicted_miss_m < 1.0
    assert homing.homing_clear(p, flat, 5.0)
    assert not homing.homing_clear(p, ridge, 5.0)
    # over the ridge the prediction ends on it, short of the target
    q = homing.homing_plan((-60.0, 0.0), 100.0, 0.0, (0.0, 0.0), wind, POLAR, 1.0, KIN, ridge)
    assert q.predicted_miss_m > 20.0


def _slope(a_per_m: float, e0_m: float = 0.0):
    """Terrain rising east of ``e0_m`` at ``a_per_m`` (flat 0 west of it), heights above the
    target's ground."""
    from foilpath.environment.terrain import Heightfield
    ax = np.arange(-2000.0, 2001.0, 5.0)
    e = ax[None, :] * np.ones((ax.size, 1))
    return Heightfield(np.maximum(0.0, a_per_m * (e - e0_m)), -2000.0, -2000.0, 5.0, 5.0,
                       name="slope", datum="target ground")


@pytest.mark.parametrize("heading_deg, brake", [(90.0, 0.0), (60.0, 0.5), (120.0, 1.0)])
def test_glide_landing_height_matches_the_closed_form_on_a_plane(heading_deg, brake):
    """Straight glide onto the plane h = a e (the slope covers the whole glide): contact
    when z0 - V_z t = a (e0 + g_e t), t = (z0 - a e0) / (V_z + a g_e); the zone's highest
    ground is a (e_c + 20 m |g_e| / |g|), 20 m along the ground course past the contact."""
    a = 0.4
    hf = _slope(a, e0_m=-1000.0)  # h = 0.4 (e + 1000)
    psi = math.radians(heading_deg)
    wind = (-2.0, 1.0)
    v, vz = float(np.interp(brake, DS, VH)), float(np.interp(brake, DS, VZ))
    gn, ge = v * math.cos(psi) + wind[0], v * math.sin(psi) + wind[1]
    n0, e0, z0 = 0.0, -990.0, 80.0  # 4 m of ground under the start
    t = (z0 - a * (e0 + 1000.0)) / (vz + a * ge)
    e_c = e0 + ge * t
    want = a * (e_c + 1000.0 + 20.0 * ge / math.hypot(gn, ge))
    got = homing.glide_landing_height(hf, n0, e0, z0, psi, brake, wind, POLAR)
    assert got == pytest.approx(want, abs=0.05)  # bilinear on a plane: exact up to sampling


def test_landing_heading_is_relaxed_off_a_slope():
    """(K3) turns the heading into the wind (north) near the ground.  With the ground
    rising northwards east of the vehicle, (K3)'s heading towards a target in the east
    glides onto that slope: the heading is turned back towards the law's until the glide
    lands on low ground.  Towards a target in the west (K3)'s glide lands low: unchanged."""
    from foilpath.environment.terrain import Heightfield
    ax = np.arange(-500.0, 501.0, 1.0)
    nn, ee = np.meshgrid(ax, ax, indexing="ij")
    hf = Heightfield(np.maximum(0.0, 2.0 * (nn - 1.0)) * np.clip((ee + 5.0) / 5.0, 0.0, 1.0),
                     -500.0, -500.0, 1.0, 1.0, name="ramp", datum="target ground")
    wind = (-5.0, 0.0)  # into the wind: north
    n, e, z = 0.0, 0.0, 8.0  # 8 m up: (K3) holds the heading within 30° of north

    def height(psi, brake):
        return homing.glide_landing_height(hf, n, e, z, psi, brake, wind, POLAR)

    for d, sign in (((0.0, 60.0), 1.0), ((0.0, -60.0), -1.0)):
        plain = homing.homing_command(d, z, z, wind, POLAR, 1.0)
        law = math.atan2(d[1] * VZ[0] / z - wind[1], d[0] * VZ[0] / z - wind[0])  # (K1)
        assert plain.case == "short" and abs(math.degrees(law)) > 80.0
        assert plain.heading_rad == pytest.approx(sign * math.radians(30.0), abs=1e-12)
        got = homing.homing_command(d, z, z, wind, POLAR, 1.0, landing_height=height)
        if sign < 0:  # the west: (K3)'s glide lands low, nothing changes
            assert height(plain.heading_rad, 0.0) <= 5.0 and got == plain
        else:  # the east: (K3)'s glide meets the slope; the relaxed one lands low
            assert height(plain.heading_rad, 0.0) > 5.0
            assert height(got.heading_rad, 0.0) <= 5.0
            assert plain.heading_rad < got.heading_rad <= law
            assert (got.brake, got.case) == (plain.brake, plain.case)
    # flat ground: the predicate never binds, the command is bit-identical
    d = (0.0, 60.0)
    flat = homing.homing_command(d, z, z, wind, POLAR, 1.0, landing_height=lambda p, b: 0.0)
    assert flat == homing.homing_command(d, z, z, wind, POLAR, 1.0)
