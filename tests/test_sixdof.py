"""6DOF parafoil–payload plant (foilpath.vehicle.sixdof) and the reference vehicle.

Sources: Fowler & Rogers 2014 (Sec. II.B polar 24.8 ft/s forward, 13.5 ft/s down; Table 1
ψ̇_max = 0.76 rad/s; Eq. 6 kinematic model; Sec. III plant); docs/vehicle.md; the
rigid-body and Kirchhoff apparent-mass equations written in sixdof's module docstring.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foilpath.vehicle import sixdof as sd
from foilpath.vehicle.apparent_mass import ApparentMass, lissaman_brown
from foilpath.vehicle.reference import (
    REFERENCE_FIT,
    REFERENCE_VEHICLE,
    TUNED_FIELDS,
    initial_state,
    mass_matrix,
    params_array,
    steady_turn,
    trim,
    tune_reference,
)

P = REFERENCE_VEHICLE
PA = params_array(P)
TRIM = trim(P)
DT = 0.02
NO_AIR = ApparentMass(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _fly(x0, commands, wind, dt=DT, p=PA, rate=sd.ACTUATOR_RATE_MAX):
    n = len(commands)
    wind = np.broadcast_to(np.asarray(wind, dtype=float), (n, 3)).copy()
    return sd.simulate_brakes(np.asarray(x0, dtype=float), np.zeros(2),
                              np.asarray(commands, dtype=float), wind, dt, p, rate)


def _manoeuvre(n):
    """Right turn, reversal, partial symmetric brake: exercises every channel."""
    cmd = np.zeros((n, 2))
    k = n // 5
    cmd[k:2 * k, 1] = 1.0
    cmd[2 * k:3 * k, 0] = 0.7
    cmd[3 * k:4 * k] = 0.4
    return cmd


# --- layout ----------------------------------------------------------------------------
def test_state_input_and_parameter_layout():
    xs = [sd.X_N, sd.X_E, sd.X_D, sd.X_PHI, sd.X_THETA, sd.X_PSI,
          sd.X_U, sd.X_V, sd.X_W, sd.X_P, sd.X_Q, sd.X_R]
    assert xs == list(range(sd.N_STATES)) and len(sd.STATE_NAMES) == sd.N_STATES
    assert [sd.U_DS, sd.U_DA, sd.U_WN, sd.U_WE, sd.U_WD] == list(range(sd.N_INPUTS))
    assert PA.shape == (sd.N_PARAMS,) and np.all(np.isfinite(PA))
    assert sd.P_MINV + 36 <= sd.N_PARAMS and sd.P_CMDS < sd.N_PARAMS


def test_mass_matrix_symmetric_positive_definite_and_inverted():
    mm = mass_matrix(P)
    assert np.allclose(mm, mm.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(mm) > 0.0)
    minv = PA[sd.P_MINV:sd.P_MINV + 36].reshape(6, 6)
    assert np.allclose(minv @ mm, np.eye(6), atol=1e-12)


def test_reference_apparent_mass_is_lissaman_brown_of_its_geometry():
    assert P.apparent_mass == lissaman_brown(P.geometry, P.rho_kgm3)
    assert P.apparent_mass.c_kg == pytest.approx(0.47, abs=0.005)  # vehicle-and-wind.md


# --- trim and turn targets (Fowler & Rogers Sec. II.B, Table 1) -----------------------
def test_trim_matches_fowler_rogers_polar():
    """Zero brake, sea level: V_h = 7.56 m/s, V_z = 4.11 m/s within ±3 %, L/D ≈ 1.84."""
    assert TRIM.residual < 1e-9
    assert TRIM.horizontal_speed_mps == pytest.approx(7.56, rel=0.03)
    assert TRIM.sink_rate_mps == pytest.approx(4.11, rel=0.03)
    assert TRIM.glide_ratio == pytest.approx(1.84, rel=0.03)
    xd = sd.rhs(0.0, TRIM.state, np.zeros(sd.N_INPUTS), PA)
    assert np.max(np.abs(xd[sd.X_PHI:])) < 1e-9          # really steady
    assert xd[sd.X_D] == pytest.approx(TRIM.sink_rate_mps)


def test_full_asymmetric_brake_gives_paper_yaw_rate_both_ways():
    """One brake fully down (δ_a = ±1): steady |ψ̇| = 0.76 rad/s ± 5 % (Table 1);
    δ_a > 0 turns right (ψ̇ > 0) and banks right (φ > 0); left is the mirror image."""
    right = steady_turn(P, 1.0, trimmed=TRIM)
    left = steady_turn(P, -1.0, trimmed=TRIM)
    assert right.yaw_rate_rad_s == pytest.approx(0.76, rel=0.05)
    assert right.bank_rad > 0.0
    assert left.yaw_rate_rad_s == pytest.approx(-right.yaw_rate_rad_s, rel=1e-9)
    assert left.sink_rate_mps == pytest.approx(right.sink_rate_mps, rel=1e-9)


def test_turns_sink_faster_than_straight_flight():
    """The premise of Eq. 7: sink grows with |ψ̇| (monotonically over the brake range)."""
    sinks = [steady_turn(P, d, trimmed=TRIM).sink_rate_mps for d in (0.25, 0.5, 0.75, 1.0)]
    assert TRIM.sink_rate_mps < sinks[0] < sinks[1] < sinks[2] < sinks[3]


def test_tuning_procedure_reproduces_shipped_values():
    """docs/vehicle.md: the four tuned values come from tune_reference (rounded to 4
    significant digits), restarted here from a different point."""
    base = replace(P, rigging_rad=0.35, c_drag_0=0.13, c_yaw_da=0.02, c_pitch_ds=-0.2)
    tuned = tune_reference(base)
    for f in TUNED_FIELDS:
        assert getattr(tuned, f) == pytest.approx(getattr(P, f), rel=2e-3), f


# --- exact solutions and invariants --------------------------------------------------
def _vacuum():
    return replace(P, area_m2=0.0, payload_area_m2=0.0, apparent_mass=NO_AIR)


def test_no_aerodynamics_falls_ballistically():
    """Zero canopy area, zero payload drag, no apparent mass: the CG follows
    n = n0 + v_n t, e = e0 + v_e t, d = d0 + v_d t + ½ g t² (RK4 is exact for it)."""
    pv = params_array(_vacuum())
    x0 = np.zeros(sd.N_STATES)
    x0[sd.X_D] = -300.0
    x0[sd.X_THETA], x0[sd.X_PSI] = 0.2, 0.7
    x0[sd.X_U], x0[sd.X_V], x0[sd.X_W] = 5.0, -1.0, 0.5
    v0 = sd.ned_velocity(x0)
    n = 250
    xs = sd.integrate(x0, np.zeros((n, sd.N_INPUTS)), DT, pv)
    t = np.arange(n + 1) * DT
    g = P.gravity_mps2
    expect = np.stack([v0[0] * t, v0[1] * t, -300.0 + v0[2] * t + 0.5 * g * t**2], axis=1)
    assert np.max(np.abs(xs[:, :3] - expect)) < 1e-9
    assert xs[-1, sd.X_D] - x0[sd.X_D] == pytest.approx(v0[2] * 5.0 + 0.5 * g * 25.0, rel=1e-12)


def test_torque_free_tumbling_conserves_momentum_and_stays_ballistic():
    """Same vacuum body spinning about all axes (J13 ≠ 0): the CG is still ballistic, and
    |H| and ½ωᵀJω are conserved (Euler's equations, checks the ω×Jω sign)."""
    pv = params_array(_vacuum())
    x0 = np.zeros(sd.N_STATES)
    x0[sd.X_U] = 3.0
    x0[sd.X_P], x0[sd.X_Q], x0[sd.X_R] = 0.4, -0.3, 0.5
    n = 250
    xs = sd.integrate(x0, np.zeros((n, sd.N_INPUTS)), 0.005, pv)
    t = n * 0.005
    assert xs[-1, sd.X_N] == pytest.approx(3.0 * t, rel=1e-7)
    assert xs[-1, sd.X_D] == pytest.approx(0.5 * P.gravity_mps2 * t**2, rel=1e-7)
    j11, j22, j33, j13 = P.inertia_kgm2
    jm = np.array([[j11, 0, j13], [0, j22, 0], [j13, 0, j33]])
    w0, w1 = xs[0, sd.X_P:], xs[-1, sd.X_P:]
    c1 = sd.dcm_body_from_ned(*xs[-1, sd.X_PHI:sd.X_PSI + 1])
    h0, h1 = jm @ w0, c1.T @ (jm @ w1)                   # inertial angular momentum
    assert np.allclose(h0, h1, rtol=0, atol=1e-7)
    assert 0.5 * w1 @ jm @ w1 == pytest.approx(0.5 * w0 @ jm @ w0, rel=1e-8)
    assert np.max(np.abs(w1 - w0)) > 1e-2                 # it did precess


def test_steady_glide_matches_kinematic_model_eq6():
    """30 s of straight flight in wind from the trim: the ground track and altitude follow
    Eq. 6 (ẋ = W_x + V_ss cos ψ, ẏ = W_y + V_ss sin ψ, ż = −V_z) with the shipped fit."""
    k = REFERENCE_FIT.kinematic
    w = (3.0, -2.0, 0.0)
    psi = 1.0
    x0 = initial_state(P, north_m=10.0, east_m=-5.0, altitude_m=400.0, heading_rad=psi,
                       wind_ned_mps=w, trimmed=TRIM)
    n = int(30.0 / DT)
    xs, _ = _fly(x0, np.zeros((n, 2)), w)
    t = n * DT
    n_pred = 10.0 + (w[0] + k.v_ss_mps * np.cos(psi)) * t
    e_pred = -5.0 + (w[1] + k.v_ss_mps * np.sin(psi)) * t
    h_pred = 400.0 - k.v_z_mps * t
    travelled = np.hypot(n_pred - 10.0, e_pred + 5.0)
    assert np.hypot(xs[-1, sd.X_N] - n_pred, xs[-1, sd.X_E] - e_pred) < 0.01 * travelled
    assert -xs[-1, sd.X_D] == pytest.approx(h_pred, abs=0.01 * k.v_z_mps * t)


def test_off_trim_start_settles_to_the_kinematic_glide():
    """Released level at 10 m/s, pitched up, rolling: after 10 s the plant flies the
    kinematic model's steady glide (V_h, V_z within 3 % over the next 20 s)."""
    x0 = np.zeros(sd.N_STATES)
    x0[sd.X_D] = -500.0
    x0[sd.X_THETA], x0[sd.X_U], x0[sd.X_P], x0[sd.X_Q] = 0.3, 10.0, 0.5, 0.3
    n = int(30.0 / DT)
    xs, _ = _fly(x0, np.zeros((n, 2)), (0.0, 0.0, 0.0))
    a, b = xs[int(10.0 / DT)], xs[-1]
    dist = np.hypot(b[sd.X_N] - a[sd.X_N], b[sd.X_E] - a[sd.X_E])
    k = REFERENCE_FIT.kinematic
    assert dist / 20.0 == pytest.approx(k.v_ss_mps, rel=0.03)
    assert (b[sd.X_D] - a[sd.X_D]) / 20.0 == pytest.approx(k.v_z_mps, rel=0.03)


def test_constant_wind_only_translates_the_trajectory():
    """Galilean invariance: same air-relative start, same brake history, wind W (with a
    vertical part): ground track = still-air track + W t, attitudes and rates identical.
    This exercises the A_m (ω × w_b) apparent-mass term, which turns make non-zero (left
    out, it is a force of order A_m |ω| |W| ≈ 2 N here: metres of error).  The two runs
    integrate different body-axis velocities, so they differ by the RK4 truncation error,
    which must shrink at fourth order."""
    w = np.array([4.0, -3.0, 0.5])
    errs = []
    for dt in (0.02, 0.01):
        n = int(round(20.0 / dt))
        cmd = _manoeuvre(n)
        x_still = initial_state(P, altitude_m=300.0, heading_rad=0.4, trimmed=TRIM)
        x_wind = initial_state(P, altitude_m=300.0, heading_rad=0.4, wind_ned_mps=tuple(w),
                               trimmed=TRIM)
        xs0, _ = _fly(x_still, cmd, (0.0, 0.0, 0.0), dt=dt)
        xs1, _ = _fly(x_wind, cmd, w, dt=dt)
        t = np.arange(n + 1)[:, None] * dt
        errs.append(np.max(np.abs(xs1[:, :3] - (xs0[:, :3] + w * t))))
        assert np.max(np.abs(xs1[:, sd.X_PHI:sd.X_PSI + 1]
                             - xs0[:, sd.X_PHI:sd.X_PSI + 1])) < 1e-7
        assert np.max(np.abs(xs1[:, sd.X_P:] - xs0[:, sd.X_P:])) < 1e-6
        assert np.ptp(xs0[:, sd.X_PSI]) > 2.0              # it really turned
    assert errs[0] < 1e-5                                  # metres, after 20 s
    assert errs[0] / errs[1] > 10.0


@pytest.mark.parametrize("wind", [(0.0, 0.0, 0.0), (5.0, 2.0, 0.0)])
def test_energy_loss_equals_aerodynamic_power(wind):
    """In the air-mass frame, d/dt (kinetic + fluid kinetic + potential energy) equals the
    power of the canopy and payload loads (Kirchhoff's apparent-mass loads do no net work).
    Checked as E(T) − E(0) = ∫ P dt (trapezoid, dt = 2 ms) over a manoeuvre from an
    off-trim start; leaving the fluid's kinetic energy out breaks the balance."""
    dt = 0.002
    n = int(8.0 / dt)
    x0 = initial_state(P, altitude_m=300.0, wind_ned_mps=wind, trimmed=TRIM)
    x0[sd.X_Q] += 0.5
    x0[sd.X_P] -= 0.4
    cmd = _manoeuvre(n)
    xs, br = _fly(x0, cmd, wind, dt=dt)
    u = np.zeros(sd.N_INPUTS)
    u[sd.U_WN:] = wind
    energy = np.empty(n + 1)
    fluid = np.empty(n + 1)
    step_work = np.empty(n)
    am = PA[sd.P_AM:sd.P_AM + 9].reshape(3, 3)
    ai = PA[sd.P_AI:sd.P_AI + 9].reshape(3, 3)
    for k in range(n + 1):
        energy[k] = sd.air_frame_energy(xs[k], u, PA)
        vm = sd.loads(xs[k], u, PA)["canopy_air_velocity_mps"]
        om = xs[k, sd.X_P:]
        fluid[k] = 0.5 * vm @ am @ vm + 0.5 * om @ ai @ om
        if k < n:
            # the brakes held over step k are br[k + 1]: use them at both ends of the step
            u[sd.U_DS], u[sd.U_DA] = sd.brake_mix(*br[k + 1])
            step_work[k] = 0.5 * dt * (sd.dissipated_power(xs[k], u, PA)
                                       + sd.dissipated_power(xs[k + 1], u, PA))
    # E(t_k) − E(0) against the trapezoid integral of P up to t_k, at every sample
    work = np.concatenate([[0.0], np.cumsum(step_work)])
    loss = energy - energy[0]
    assert loss[-1] < -100.0                               # a real amount was dissipated
    err = np.max(np.abs(loss - work))
    assert err < 1e-6 * abs(loss[-1])
    err_without_fluid = np.max(np.abs((energy - fluid) - (energy[0] - fluid[0]) - work))
    assert err_without_fluid > 100 * err


def test_rk4_converges_at_fourth_order():
    """Error of the final state halves by ≈ 2⁴ when the step halves (classical RK4)."""
    x0 = initial_state(P, altitude_m=300.0, trimmed=TRIM)
    x0[sd.X_P] = 0.6
    u = np.zeros(sd.N_INPUTS)
    u[sd.U_DS], u[sd.U_DA] = 0.3, 0.6

    def final(dt):
        return sd.integrate(x0, np.tile(u, (int(round(2.0 / dt)), 1)), dt, PA)[-1]

    ref = final(0.00125)
    e1 = np.linalg.norm(final(0.04) - ref)
    e2 = np.linalg.norm(final(0.02) - ref)
    assert 11.0 < e1 / e2 < 20.0


def test_positive_asymmetric_brake_yaws_right_at_once():
    """conventions.md: δ_a > 0 gives a positive yaw acceleration from straight trim."""
    u = np.zeros(sd.N_INPUTS)
    u[sd.U_DA] = 0.5
    assert sd.rhs(0.0, TRIM.state, u, PA)[sd.X_R] > 0.0
    u[sd.U_DA] = -0.5
    assert sd.rhs(0.0, TRIM.state, u, PA)[sd.X_R] < 0.0


def test_rhs_and_step_are_compiled_with_cache():
    for f in (sd.rhs, sd.step, sd.integrate, sd.simulate_brakes, sd.actuator_step):
        assert type(f._cache).__name__ == "FunctionCache"   # njit(cache=True), not NullCache
    x1 = sd.step(TRIM.state, np.zeros(sd.N_INPUTS), DT, PA)
    assert x1[sd.X_N] == pytest.approx(TRIM.horizontal_speed_mps * DT, rel=1e-9)


# --- actuators ---------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-2.0, 3.0), st.floats(-2.0, 3.0)), min_size=1,
                max_size=60),
       st.floats(0.2, 5.0), st.sampled_from([0.005, 0.02, 0.1]))
def test_actuator_respects_range_and_rate(commands, rate, dt):
    """Brakes stay in [0, 1], move at most rate·dt per step, and reach a reachable
    command; the mix gives δ_s ∈ [0, 1], δ_a ∈ [−1, 1]."""
    b = np.array([0.3, 0.6])
    for c in commands:
        c = np.array(c)
        nb = sd.actuator_step(b, c, dt, rate)
        assert np.all(nb >= 0.0) and np.all(nb <= 1.0)
        assert np.all(np.abs(nb - b) <= rate * dt + 1e-12)
        target = np.clip(c, 0.0, 1.0)
        close = np.abs(target - b) <= rate * dt
        assert np.allclose(nb[close], target[close])
        assert np.all(np.abs(nb - target) <= np.abs(b - target) + 1e-12)   # moves toward it
        ds, da = sd.brake_mix(nb[0], nb[1])
        assert 0.0 <= ds <= 1.0 and -1.0 <= da <= 1.0
        b = nb


def test_actuator_full_travel_takes_one_over_rate():
    n = 60
    _, br = _fly(TRIM.state, np.tile([0.0, 1.0], (n, 1)), (0.0, 0.0, 0.0))
    t_full = np.argmax(br[:, 1] >= 1.0 - 1e-12) * DT
    assert t_full == pytest.approx(1.0 / sd.ACTUATOR_RATE_MAX, abs=DT)
    assert np.all(np.diff(br[:, 1]) <= sd.ACTUATOR_RATE_MAX * DT + 1e-12)
    assert np.all(br[:, 0] == 0.0)
    assert sd.brake_mix(0.0, 1.0) == (0.5, 1.0)
    assert sd.brake_mix(0.8, 0.2) == pytest.approx((0.5, -0.6))


def test_ned_velocity_tuple_is_ned_velocity():
    """The closed loop's per-step float form gives ned_velocity's values: the same
    operations in the same order, with ``math.cos``/``math.sin`` for numpy's.  Where the
    two agree (this project's AVX2 machine: bit for bit) the velocities are identical;
    where numpy dispatches its own SIMD sine and cosine (e.g. AVX-512 builds) they may
    differ in the last bits, so across CPUs the test allows 1e-13 relative (the
    determinism rule of docs/conventions.md: same machine, same bits)."""
    rng = np.random.default_rng(7)
    xs = rng.normal(size=(5000, 12)) * np.array([100, 100, 100, 1, 0.5, 7, 10, 3, 3,
                                                 1, 1, 1])
    for x in xs:
        got = sd.ned_velocity_tuple(x)
        want = sd.ned_velocity(x)
        trig = np.array([x[sd.X_PHI], x[sd.X_THETA], x[sd.X_PSI]])
        same_trig = (np.cos(trig).tolist() == [math.cos(a) for a in trig.tolist()]
                     and np.sin(trig).tolist() == [math.sin(a) for a in trig.tolist()])
        if same_trig:
            assert got == tuple(want.tolist())
        else:
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12)
