"""Turn model (Fowler & Rogers Eq. 16) and MPC (Eqs. 17-20, Table 1: H_p = 2.5 s,
t_pre = 1.4 s)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from foilpath.control.mpc import (
    DesiredYaw,
    MPCConfig,
    MPCController,
    mpc_gain,
    prediction_matrices,
)
from foilpath.control.turn_model import TurnModel


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_turn_model_matrices_are_eq16():
    # Eq. 16: psi+ = psi + D r ; r+ = (1 - D/tau) r + (B D / tau) delta_a ; y = [1 0] x
    A, Bd, C = TurnModel(tau_t_s=0.25, turn_gain_rad_s=0.76).discrete(0.02)
    np.testing.assert_array_equal(A, [[1.0, 0.02], [0.0, 1.0 - 0.08]])
    np.testing.assert_allclose(Bd, [[0.0], [0.76 * 0.08]], rtol=1e-15)
    np.testing.assert_array_equal(C, [[1.0, 0.0]])
    tm = TurnModel()
    # steady yaw rate B delta_a under a held input
    psi, r = 0.0, 0.0
    for _ in range(2000):
        psi, r = tm.step(psi, r, 0.5, 0.02)
    assert r == pytest.approx(0.38, rel=1e-9)
    with pytest.raises(ValueError):
        TurnModel(tau_t_s=0.0)
    fit = SimpleNamespace(tau_t_s=0.07, turn_gain_rad_s=0.75, kinematic=None)
    assert TurnModel.from_fit(fit) == TurnModel(0.07, 0.75)


def test_prediction_matrices_match_forward_simulation():
    # Eqs. 17-18: psi_hat = K_CA x + K_CAB U equals stepping the Eq. 16 model
    tm = TurnModel(0.3, 1.9)
    A, B, C = tm.discrete(0.05)
    n = 30
    K_CA, K_CAB = prediction_matrices(A, B, C, n)
    rng = np.random.default_rng(0)
    x0 = np.array([0.4, -0.2])
    U = rng.uniform(-1, 1, n)
    psi, r = x0
    sim = []
    for u in U:
        psi, r = tm.step(psi, r, u, 0.05)
        sim.append(psi)
    np.testing.assert_allclose(K_CA @ x0 + K_CAB @ U, sim, atol=1e-12)
    assert np.all(np.triu(K_CAB, 1) == 0.0)
    # entry (j, i) = C A^(j-i) B
    j, i = 17, 5
    assert K_CAB[j, i] == pytest.approx((C @ np.linalg.matrix_power(A, j - i) @ B).item())
    np.testing.assert_allclose(K_CA[4], (C @ np.linalg.matrix_power(A, 5)).ravel())


def test_closed_form_equals_least_squares():
    # Eq. 20 = minimiser of Eq. 19: stacked [sqrt(q) K_CAB; sqrt(r) I] U ~ [sqrt(q) e; 0]
    cfg = MPCConfig(q=2.0, r=0.3)
    c = MPCController(cfg)
    rng = np.random.default_rng(1)
    n = cfg.n_horizon
    for i in range(3):
        psi, r = rng.normal(size=2)
        psi_des = psi + np.cumsum(rng.normal(scale=0.05, size=n))
        U = c.solve(psi, r, psi_des)
        e = psi_des - c.K_CA @ np.array([psi, r])
        M = np.vstack([math.sqrt(cfg.q) * c.K_CAB, math.sqrt(cfg.r) * np.eye(n)])
        y = np.concatenate([math.sqrt(cfg.q) * e, np.zeros(n)])
        U_ls = np.linalg.lstsq(M, y, rcond=None)[0]
        np.testing.assert_allclose(U, U_ls, rtol=1e-8, atol=1e-10)
        assert c.command(float(i), psi, r, psi_des) == pytest.approx(
            float(np.clip(U[0], -1, 1)), abs=1e-12)


@pytest.mark.parametrize("tau,gain", [(0.25, 0.76), (0.0707, 0.749)])
@pytest.mark.parametrize("step_rad", [1.0, 3.0])
def test_step_tracking_no_steady_state_error_bounded_command(step_rad, tau, gain):
    # default turn model and one like the identified reference vehicle
    cfg = MPCConfig(turn_model=TurnModel(tau, gain))
    c = MPCController(cfg)
    tm, dt = cfg.turn_model, cfg.dt_s
    des = DesiredYaw(0.0, dt, np.full(10, step_rad))  # constant desired heading
    psi, r = 0.0, 0.0
    us, hist = [], []
    for k in range(int(15.0 / dt)):
        u = c.command(k * dt, _wrap(psi), r, des)
        us.append(u)
        psi, r = tm.step(psi, r, u, dt)
        hist.append(psi)
    us = np.array(us)
    assert abs(psi - step_rad) < 1e-4 and abs(r) < 1e-4
    assert np.all(np.abs(us) <= 1.0)
    if step_rad == 3.0:
        assert us.max() == 1.0  # saturates for a large error
    assert max(hist) <= step_rad * 1.02  # overshoot below 2 %


def test_long_horizon_first_move_equals_discrete_lqr():
    # infinite-horizon LQR of the Eq. 16 model with Q_x = q C^T C and R = r is the limit of
    # Eq. 20's first move for regulation (psi_des = 0): the MPC sums q psi_hat^2 over
    # steps 1..H_p and r u^2 over 0..H_p-1, the LQR sums x^T Q_x x + r u^2 over 0..inf
    # (the k = 0 state term does not depend on U)
    for q, rho in [(1.0, 0.2), (1.0, 2.0), (5.0, 0.1)]:
        cfg = MPCConfig(horizon_s=12.0, q=q, r=rho)
        c = MPCController(cfg)
        P = solve_discrete_are(c.A, c.B, q * c.C.T @ c.C, np.array([[rho]]))
        K = np.linalg.solve(rho + c.B.T @ P @ c.B, c.B.T @ P @ c.A).ravel()
        _, kx = c.first_move_gain
        np.testing.assert_allclose(kx, K, rtol=0.01)
        # regulation command equals -K x
        x = np.array([0.05, -0.02])
        u = c.command(0.0, x[0], x[1], np.zeros(cfg.n_horizon))
        assert u == pytest.approx(-K @ x, rel=0.01)
    # shift invariance: sum of g equals k_psi (psi is an integrator)
    g, kx = MPCController().first_move_gain
    assert g.sum() == pytest.approx(kx[0], rel=1e-10)


def test_desired_yaw_unwraps_and_holds_last():
    t = np.linspace(0.0, 10.0, 201)
    true = 3.0 + 0.2 * t  # crosses +pi near t = 0.7 s and again later
    d = DesiredYaw.from_samples(t, _wrap(true), 0.02)
    assert d.t0_s == 0.0 and d.t_end_s == pytest.approx(10.0)
    assert np.max(np.abs(np.diff(d.heading_rad))) < 0.01
    np.testing.assert_allclose(d.at(np.array([0.0, 3.33, 10.0])), 3.0 + 0.2 * np.array(
        [0.0, 3.33, 10.0]), atol=1e-12)
    assert d.at(25.0) == pytest.approx(5.0)  # beyond the plan: last heading held
    assert d.at(-1.0) == pytest.approx(3.0)


def test_desired_from_plan_path_like_object():
    class Path:
        t_s = np.array([2.0, 2.5, 3.1, 4.0])
        heading_rad = np.array([3.1, -3.1, -3.0, -2.9])

    d = DesiredYaw.from_plan_path(Path, 0.1)
    assert d.t0_s == 2.0 and d.heading_rad.size == 21
    assert d.heading_rad[-1] == pytest.approx(-2.9 + 2 * math.pi)


def test_horizon_read_preturn_ahead():
    cfg = MPCConfig()
    c = MPCController(cfg)
    d = DesiredYaw.from_samples([0.0, 30.0], [0.0, 6.0], 0.02)
    t = 3.0
    times = c.horizon_times(t)
    assert times[0] == pytest.approx(t + 1.4 + 0.02) and times[-1] == pytest.approx(t + 3.9)
    u1 = c.command(t, 0.5, 0.1, d)
    c.reset()
    u2 = c.command(t, 0.5, 0.1, d.at(times))
    assert u1 == pytest.approx(u2, abs=1e-12)


def test_measured_yaw_wrap_gives_no_2pi_jump():
    # desired heading near +pi, measured psi reported as -pi + 0.05 (i.e. 0.1 rad beyond it)
    c = MPCController()
    d = DesiredYaw(0.0, 0.02, np.full(5, math.pi - 0.05))
    u_wrapped = c.command(0.0, -math.pi + 0.05, 0.0, d)
    c.reset()
    u_unwrapped = c.command(0.0, math.pi + 0.05, 0.0, d)
    assert u_wrapped == pytest.approx(u_unwrapped, abs=1e-12)
    assert -0.3 < u_wrapped < 0.0  # small left correction, not a 2 pi swing


def test_closed_loop_constant_rate_turn_across_pi():
    # a plan turning at 0.3 rad/s for 40 s (crosses +-pi twice); psi fed back wrapped
    cfg = MPCConfig(preturn_s=0.0)
    c = MPCController(cfg)
    tm, dt = cfg.turn_model, cfg.dt_s
    t = np.arange(0.0, 40.0 + 1e-9, 0.1)
    d = DesiredYaw.from_samples(t, _wrap(0.3 * t), dt)
    psi, r, errs, us = 0.0, 0.0, [], []
    for k in range(int(35.0 / dt)):
        tk = k * dt
        u = c.command(tk, _wrap(psi), r, d)
        us.append(u)
        psi, r = tm.step(psi, r, u, dt)
        errs.append(d.at(tk + dt) - psi)
    errs, us = np.abs(errs), np.array(us)
    assert errs[int(5.0 / dt):].max() < 0.02
    assert np.all(np.abs(np.diff(us[int(5.0 / dt):])) < 0.01)  # smooth, no wrap jumps


def test_command_hold_between_steps():
    c = MPCController(MPCConfig(dt_s=0.04))
    d = DesiredYaw(0.0, 0.04, np.full(3, 0.5))
    u0 = c.command(0.0, 0.0, 0.0, d)
    assert c.command(0.02, 0.3, 0.0, d) == u0 and c.n_updates == 1
    u2 = c.command(0.04, 0.3, 0.0, d)
    assert c.n_updates == 2 and u2 != u0
    with pytest.raises(ValueError):
        c.command(0.0, 0.0, 0.0, d)  # a new run needs reset()
    c.reset()
    assert c.command(0.0, 0.0, 0.0, d) == u0


def test_gain_helper_and_config_validation():
    A, B, C = TurnModel().discrete(0.1)
    K_CA, K_CAB = prediction_matrices(A, B, C, 5)
    G = mpc_gain(K_CA, K_CAB, 1.0, 0.5)
    H = K_CAB.T @ K_CAB + 0.5 * np.eye(5)
    np.testing.assert_allclose(H @ G, K_CAB.T, atol=1e-12)
    assert MPCConfig().n_horizon == 125  # 2.5 s / 0.02 s (Table 1)
    with pytest.raises(ValueError):
        MPCConfig(dt_s=0.6)  # Euler form of Eq. 16 unstable for dt >= 2 tau_T
    with pytest.raises(ValueError):
        MPCController().command(0.0, 0.0, 0.0, np.zeros(3))


# --- ZOH and third-order turn models (identified from the 6DOF, docs/vehicle.md §4) ----
from scipy.linalg import expm  # noqa: E402

from foilpath.vehicle.identify import third_order_response  # noqa: E402
from foilpath.vehicle.parameters import TurnDynamics  # noqa: E402
from foilpath.vehicle.reference import (  # noqa: E402
    REFERENCE_FIT,
    REFERENCE_FIT_THIRD_ORDER,
    REFERENCE_FIT_ZOH,
    REFERENCE_TURN_DYNAMICS,
)


def test_zoh_matrices_are_the_exact_sampling_of_eq16():
    """ZOH: A, Bd equal expm of the continuous [ψ, r] system with the input held."""
    tm = TurnModel(0.07066, 0.7487, discretisation="zoh")
    dt = 0.05
    A, Bd, C = tm.discrete(dt)
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -1.0 / tm.tau_t_s
    M[1, 2] = tm.turn_gain_rad_s / tm.tau_t_s
    E = expm(M * dt)
    np.testing.assert_allclose(A, E[:2, :2], atol=1e-14)
    np.testing.assert_allclose(Bd.ravel(), E[:2, 2], atol=1e-14)
    # the Euler step bound does not apply to the exact sampling: Δ = 0.2 s > 2 τ_T is fine
    MPCConfig(turn_model=tm, dt_s=0.2)
    with pytest.raises(ValueError, match="tau_T"):
        MPCConfig(turn_model=TurnModel(0.07066, 0.7487), dt_s=0.2)
    with pytest.raises(ValueError, match="discretisation"):
        TurnModel(discretisation="tustin")


def test_from_fit_selects_the_model_and_defaults_to_eq16_euler():
    assert TurnModel.from_fit(REFERENCE_FIT) == TurnModel(0.07066, 0.7487)
    assert TurnModel.from_fit(REFERENCE_FIT_ZOH).discretisation == "zoh"
    tm = TurnModel.from_fit(REFERENCE_FIT_THIRD_ORDER)
    assert tm.dynamics == REFERENCE_TURN_DYNAMICS and tm.n_states == 6
    assert "dynamics" in tm.to_json() and "dynamics" not in TurnModel().to_json()


def test_third_order_state_space_reproduces_the_transfer_function():
    """The MPC's 6-state (ARX) form driven by a brake history gives the same yaw rate as
    the ZOH-sampled transfer function (identify.third_order_response), and its heading is
    the trapezoidal integral of that rate."""
    tm = TurnModel(dynamics=REFERENCE_TURN_DYNAMICS)
    dt = 0.02
    A, Bd, C = tm.discrete(dt)
    u = np.concatenate([np.linspace(0.0, 1.0, 34), np.ones(200), -0.5 * np.ones(150)])
    r_ref = third_order_response(u, dt, REFERENCE_TURN_DYNAMICS)
    x = np.zeros(6)
    rs, psis = [0.0], [0.0]
    for uk in u:
        x = A @ x + Bd[:, 0] * uk
        rs.append(x[1])
        psis.append(x[0])
    np.testing.assert_allclose(rs, r_ref, atol=1e-10)
    trap = np.concatenate([[0.0], np.cumsum(0.5 * dt * (r_ref[1:] + r_ref[:-1]))])
    np.testing.assert_allclose(psis, trap, atol=1e-10)


def _fly_arx_plant(ctrl, dyn, psi_des, n, dt, reset_every=None):
    """Closed loop on the third-order model as the plant (its own brake slew limit)."""
    tm = TurnModel(dynamics=dyn)
    A, Bd, _ = tm.discrete(dt)
    x = np.zeros(6)
    brakes = np.zeros(2)
    s = dyn.rate_max_per_s * dt
    psi_log, u_log = [], []
    for k in range(n):
        t = k * dt
        if reset_every and k % reset_every == 0:
            ctrl.reset()
        u = ctrl.command(t, x[0], x[1], np.full(ctrl.config.n_horizon, psi_des))
        cmd = np.array([max(-u, 0.0), max(u, 0.0)])
        brakes = brakes + np.clip(cmd - brakes, -s, s)
        x = A @ x + Bd[:, 0] * (brakes[1] - brakes[0])
        psi_log.append(x[0])
        u_log.append(u)
    return np.array(psi_log), np.array(u_log)


def test_third_order_mpc_settles_a_heading_step_on_its_own_model():
    """On the third-order model (with the brake slew limit) as the plant, a 0.5 rad step
    settles within 2 % by 8 s, overshoot below 10 %, command within ±1; the history kept
    across reset() (a plan switch every 1 s) gives the same flight as without resets."""
    dt = 0.02
    ctrl = MPCController(MPCConfig(turn_model=TurnModel(dynamics=REFERENCE_TURN_DYNAMICS),
                                   dt_s=dt, preturn_s=0.0))
    psi, u = _fly_arx_plant(ctrl, REFERENCE_TURN_DYNAMICS, 0.5, 500, dt)
    assert np.max(np.abs(u)) <= 1.0
    assert np.max(psi) < 0.55
    assert np.all(np.abs(psi[400:] - 0.5) < 0.01)
    ctrl2 = MPCController(ctrl.config)
    psi2, _ = _fly_arx_plant(ctrl2, REFERENCE_TURN_DYNAMICS, 0.5, 500, dt, reset_every=50)
    np.testing.assert_array_equal(psi, psi2)


def test_third_order_history_restarts_when_time_goes_back():
    """A new run on the same controller (time back to 0 after reset) starts from a fresh
    history: the same commands as a new controller."""
    cfg = MPCConfig(turn_model=TurnModel(dynamics=REFERENCE_TURN_DYNAMICS), dt_s=0.02,
                    preturn_s=0.0)
    a = MPCController(cfg)
    _fly_arx_plant(a, REFERENCE_TURN_DYNAMICS, 0.3, 100, 0.02)
    a.reset()
    psi_a, u_a = _fly_arx_plant(a, REFERENCE_TURN_DYNAMICS, -0.4, 100, 0.02)
    psi_b, u_b = _fly_arx_plant(MPCController(cfg), REFERENCE_TURN_DYNAMICS, -0.4, 100, 0.02)
    np.testing.assert_array_equal(u_a, u_b)
    with pytest.raises(ValueError, match="omega_rad_s"):
        TurnDynamics(0.8, 0.3, 0.2, 0.5, 0.5, 0.0)
