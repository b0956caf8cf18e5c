"""Kinematic model (Fowler & Rogers 2014, Eq. 6) and the wind triangle (Fig. 4) against
closed forms and hand calculations."""

import math

import numpy as np
import pytest

from foilpath.geometry.angles import wrap_angle
from foilpath.guidance import cost as K
from foilpath.guidance import kinematics as kin
from foilpath.vehicle.parameters import KinematicParams

P = KinematicParams(v_ss_mps=7.56, v_z_mps=4.11, k_yr_m_per_rad=2.0, yaw_rate_max_rad_s=0.76)


def _rk4(x, u, dt, n):
    for _ in range(n):
        k1 = kin.rhs(0, x, u, P)
        k2 = kin.rhs(0, x + dt / 2 * k1, u, P)
        k3 = kin.rhs(0, x + dt / 2 * k2, u, P)
        k4 = kin.rhs(0, x + dt * k3, u, P)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_straight_glide_closed_form():
    """No turn, wind (2, −1) m/s: position = (V cos ψ + W) t, altitude = h0 − V_z t."""
    x0 = np.array([0.0, 0.0, 100.0, math.radians(30)])
    u = (0.0, 2.0, -1.0, 0.0)
    x = kin.step_exact(x0, u, 10.0, P)
    assert x[0] == pytest.approx(10 * (7.56 * math.cos(math.radians(30)) + 2.0))
    assert x[1] == pytest.approx(10 * (7.56 * math.sin(math.radians(30)) - 1.0))
    assert x[2] == pytest.approx(100 - 41.1)
    np.testing.assert_allclose(_rk4(x0, u, 0.01, 1000), x, atol=1e-8)


def test_constant_rate_turn_is_a_circle_of_radius_v_over_r():
    """Still air, ψ̇ = 0.5 rad/s: circle of radius V/ψ̇ = 15.12 m; sink V_z + k_yr ψ̇."""
    r = 0.5
    x0 = np.array([0.0, 0.0, 200.0, 0.0])
    T = 2 * math.pi / r
    xs = [kin.step_exact(x0, (r, 0, 0, 0), t, P) for t in np.linspace(0, T, 50)]
    ctr = np.array([0.0, 7.56 / r])  # right turn from heading north: centre to the east
    rad = [math.hypot(x[0] - ctr[0], x[1] - ctr[1]) for x in xs]
    np.testing.assert_allclose(rad, 7.56 / r, rtol=1e-12)
    np.testing.assert_allclose(xs[-1][:2], [0, 0], atol=1e-9)
    assert xs[-1][2] == pytest.approx(200 - (4.11 + 2.0 * r) * T)
    np.testing.assert_allclose(_rk4(x0, (r, 0, 0, 0), T / 2000, 2000), xs[-1], atol=1e-6)


def test_wind_triangle_hand_calculation():
    """Course due north, wind 3 m/s from the west (w_e = +3), V = 5 m/s:
    crab angle asin(3/5) = 36.87° to the west, ground speed 4 m/s (3-4-5 triangle)."""
    psi, vg, ok = K.wind_triangle(1.0, 0.0, 0.0, 3.0, 5.0)
    assert ok
    assert vg == pytest.approx(4.0)
    assert math.degrees(psi) == pytest.approx(-36.8699, abs=1e-3)
    # tailwind adds, headwind subtracts
    assert K.wind_triangle(1.0, 0.0, 2.0, 0.0, 5.0)[1] == pytest.approx(7.0)
    assert K.wind_triangle(1.0, 0.0, -2.0, 0.0, 5.0)[1] == pytest.approx(3.0)
    # cannot hold a course against a crosswind stronger than the airspeed, nor into a wind
    # faster than the airspeed
    assert not K.wind_triangle(1.0, 0.0, 0.0, 6.0, 5.0)[2]
    assert not K.wind_triangle(1.0, 0.0, -6.0, 0.0, 5.0)[2]


def test_ground_course_matches_wind_triangle():
    for hdg in np.linspace(-3, 3, 13):
        course, gs = kin.ground_course(hdg, (1.5, -2.0), P)
        psi, vg, ok = K.wind_triangle(math.cos(course), math.sin(course), 1.5, -2.0, P.v_ss_mps)
        assert ok and vg == pytest.approx(gs)
        assert wrap_angle(psi - hdg) == pytest.approx(0, abs=1e-9)


def test_kernel_straight_path_altitude_closed_form():
    """A straight single curve into a steady headwind loses V_z · L / (V − W) of altitude."""
    from foilpath.environment.terrain import Heightfield
    hf = Heightfield.flat()
    start = np.array([-300.0, 0.0])
    fap = np.array([-20.0, 0.0])
    target = np.array([0.0, 0.0])
    wind = np.array([-2.0, 0.0])  # from the north: fly north into it
    down = np.array([-1.0, 0.0])
    x = np.array([90.0, 90.0])
    path = np.zeros((K.path_rows(1, 50, 10), 5))
    out = np.zeros(K.OUT_SIZE)
    z0 = 100.0
    K.evaluate_chain(x, 1, 50, start, np.array([1.0, 0.0]), fap, down, target, wind,
                     P.v_ss_mps, P.v_z_mps, P.k_yr_m_per_rad, z0, 0.0, P.v_ss_mps - 2.0, 0.0, 10,
                     *hf.kernel_args, 5.0, 0.6, 0.0, 0.0, path, out)
    expected = z0 - P.v_z_mps * 300.0 / (P.v_ss_mps - 2.0)
    assert out[K.OUT_Z_FINAL] == pytest.approx(expected, abs=1e-6)
    assert out[K.OUT_MAX_RATE] == pytest.approx(0.0, abs=1e-9)
    assert path[-1, K.COL_T] == pytest.approx(300.0 / 5.56, rel=1e-9)


def test_kernel_scratch_reuse_is_bit_identical():
    """The kernel's ``work`` scratch keeps the fine grid's Bernstein weights between calls:
    the outputs with a reused scratch (also one last used at another N, whose table must
    be rebuilt) are the same bits as with a fresh one, and a short scratch is refused."""
    from foilpath.environment.terrain import Heightfield
    rng = np.random.default_rng(11)
    heights, hn0, he0, hdn, hde = Heightfield.flat().kernel_args
    geo = np.array([[-400.0, 30.0], [1.0, 0.0], [-25.0, 0.0], [-1.0, 0.0], [0.0, 0.0],
                    [-2.0, 1.0]])
    scal = np.zeros(K.N_SCAL)
    scal[K.S_V], scal[K.S_VZ], scal[K.S_KYR] = P.v_ss_mps, P.v_z_mps, P.k_yr_m_per_rad
    scal[K.S_Z0], scal[K.S_FA_SPEED] = 150.0, P.v_ss_mps - 2.0
    scal[K.S_BUFFER], scal[K.S_ZR], scal[K.S_KM], scal[K.S_KCP] = 5.0, 0.6, 1e-3, 1e-3
    scal[K.S_HN0], scal[K.S_HE0], scal[K.S_HDN], scal[K.S_HDE] = hn0, he0, hdn, hde
    nc, n_fa = 2, 10
    for n_per in (50, 23):
        work = np.zeros(K.work_size(nc, 37, n_fa) + K.work_size(nc, n_per, n_fa))
        K.evaluate_packed(np.array([60.0, 60.0, 60.0, 60.0, -200.0, 100.0, 2.0]), nc, 37, n_fa,
                          geo, scal, heights, np.zeros((K.path_rows(nc, 37, n_fa), 5)),
                          np.zeros(K.OUT_SIZE + nc * K.RATE_GROUPS), work)
        assert work[0] == 2 * 37
        for _ in range(20):
            x = np.concatenate([rng.uniform(5.0, 200.0, 2 * nc),
                                rng.uniform(-300.0, 300.0, 2), rng.uniform(-3.0, 3.0, 1)])
            res = []
            for w in (None, work):
                path = np.zeros((K.path_rows(nc, n_per, n_fa), 5))
                out = np.zeros(K.OUT_SIZE + nc * K.RATE_GROUPS)
                c = K.evaluate_packed(x, nc, n_per, n_fa, geo, scal, heights, path, out, w)
                res.append((np.float64(c).tobytes(), path.tobytes(), out.tobytes()))
            assert res[0] == res[1]
        assert work[0] == 2 * n_per
    with pytest.raises(ValueError, match="work is shorter"):
        K.evaluate_packed(x, nc, n_per, n_fa, geo, scal, heights, path, out,
                          np.zeros(K.work_size(nc, n_per, n_fa) - 1))
