"""Identification of the planner (Fowler & Rogers Eqs. 6-7) and MPC (Eq. 16) parameters
from the 6DOF reference vehicle; the shipped REFERENCE_FIT must still match the plant
(vehicle-and-wind.md, "Turn model for the MPC": identify from the project's own 6DOF
model "so planner, MPC and plant agree")."""

import json
import math

import numpy as np
import pytest

from foilpath.cli import main as cli_main
from foilpath.vehicle import sixdof as sd
from foilpath.vehicle.identify import (
    REFERENCE_FIT,
    IdentificationResult,
    identify,
    third_order_response,
    turn_model_response,
)
from foilpath.vehicle.parameters import KinematicParams, TurnDynamics
from foilpath.vehicle.reference import (
    REFERENCE_TURN_DYNAMICS,
    REFERENCE_VEHICLE,
    initial_state,
    params_array,
    steady_turn,
)


@pytest.fixture(scope="module")
def result() -> IdentificationResult:
    return identify(REFERENCE_VEHICLE, dt=0.02)


def test_shipped_fit_matches_the_plant(result):
    """Re-run the identification: every shipped value within 2 % of the fresh fit."""
    k, fresh = REFERENCE_FIT.kinematic, result.fit.kinematic
    assert fresh.v_ss_mps == pytest.approx(k.v_ss_mps, rel=0.02)
    assert fresh.v_z_mps == pytest.approx(k.v_z_mps, rel=0.02)
    assert fresh.yaw_rate_max_rad_s == pytest.approx(k.yaw_rate_max_rad_s, rel=0.02)
    assert fresh.k_yr_m_per_rad == pytest.approx(k.k_yr_m_per_rad, rel=0.02)
    assert result.tau_t_s == pytest.approx(REFERENCE_FIT.tau_t_s, rel=0.02)
    assert result.turn_gain_rad_s == pytest.approx(REFERENCE_FIT.turn_gain_rad_s, rel=0.02)


def test_fit_agrees_with_the_paper_polar(result):
    """Sec. II.B and Table 1: 7.56 m/s, 4.11 m/s, 0.76 rad/s (the tuning targets, ±3 %)."""
    assert result.v_ss_mps == pytest.approx(7.56, rel=0.03)
    assert result.v_z_mps == pytest.approx(4.11, rel=0.03)
    assert result.yaw_rate_max_rad_s == pytest.approx(0.76, rel=0.03)
    assert isinstance(result.kinematic, KinematicParams)


def test_k_yr_is_a_good_linear_fit_of_the_steady_turns(result):
    """Eq. 7: extra sink ≈ k_yr |ψ̇|: positive slope, residual small against the extra sink
    at full brake, turns mirror-symmetric left/right."""
    assert result.k_yr_m_per_rad > 0.0
    full = max(abs(t.yaw_rate_rad_s) for t in result.turns)
    assert result.k_yr_rms_mps < 0.05 * result.k_yr_m_per_rad * full
    rights = [t for t in result.turns if t.delta_a > 0]
    lefts = [t for t in result.turns if t.delta_a < 0]
    assert len(rights) == len(lefts) == 5
    for r, l in zip(rights, lefts):
        assert l.yaw_rate_rad_s == pytest.approx(-r.yaw_rate_rad_s, rel=1e-9)
        assert r.yaw_rate_rad_s > 0.0


def test_k_yr_predicts_altitude_lost_in_a_steady_turn(result):
    """Independent check of Eq. 7 with the sink-rate slope k_yr: fly 20 s at half brake
    (after settling) and compare the altitude lost with (V_z + k_yr |ψ̇|) t, within 3 %."""
    pa = params_array(REFERENCE_VEHICLE)
    dt = 0.02
    n = int(40.0 / dt)
    cmd = np.tile([0.0, 0.5], (n, 1))
    x0 = initial_state(REFERENCE_VEHICLE, altitude_m=500.0)
    xs, _ = sd.simulate_brakes(x0, np.zeros(2), cmd, np.zeros((n, 3)), dt, pa, 1.5)
    a, b = xs[int(20.0 / dt)], xs[-1]
    psi_dot = (b[sd.X_PSI] - a[sd.X_PSI]) / 20.0
    k = REFERENCE_FIT.kinematic
    predicted = (k.v_z_mps + result.k_yr_m_per_rad * abs(psi_dot)) * 20.0
    assert b[sd.X_D] - a[sd.X_D] == pytest.approx(predicted, rel=0.03)


@pytest.mark.parametrize("brake", [0.3, 0.7])
def test_shipped_k_yr_predicts_altitude_lost_along_the_flown_track(brake):
    """The planner's use of Eq. 6-7: given a ground track, predict the altitude lost along
    it with constant V_ss.  Fly a steady turn, measure its track (radius R = V_h/|ψ̇|,
    angle Δψ) and compare V_z R Δψ / V_ss + k_yr Δψ (shipped k_yr, the path-following
    fit) with the altitude the 6DOF actually lost, within 3 %."""
    pa = params_array(REFERENCE_VEHICLE)
    dt = 0.02
    n = int(40.0 / dt)
    cmd = np.tile([0.0, brake], (n, 1))
    x0 = initial_state(REFERENCE_VEHICLE, altitude_m=500.0)
    xs, _ = sd.simulate_brakes(x0, np.zeros(2), cmd, np.zeros((n, 3)), dt, pa, 1.5)
    i0 = int(20.0 / dt)
    seg = xs[i0:]
    dpsi = abs(seg[-1, sd.X_PSI] - seg[0, sd.X_PSI])
    track = float(np.sum(np.hypot(np.diff(seg[:, sd.X_N]), np.diff(seg[:, sd.X_E]))))
    k = REFERENCE_FIT.kinematic
    predicted = k.v_z_mps * track / k.v_ss_mps + k.k_yr_m_per_rad * dpsi
    assert seg[-1, sd.X_D] - seg[0, sd.X_D] == pytest.approx(predicted, rel=0.03)


def test_turn_model_reproduces_the_brake_steps(result):
    """Eq. 16 with the fitted τ_T, B reproduces every step response to a small RMS
    (against the 0.76 rad/s scale) and its final yaw rate within 15 % (the plant's steady
    yaw rate per unit δ_a falls from ≈ 0.87 rad/s at |δ_a| = 0.2 to 0.76 at 1: a linear
    model cannot match all levels; docs/vehicle.md)."""
    assert len(result.steps) == 8
    assert result.step_rms_rad_s < 0.1 * result.yaw_rate_max_rad_s
    for s in result.steps:
        assert s.rms_error_rad_s < 0.15 * abs(s.yaw_rate_rad_s[-1])
        assert s.model_yaw_rate_rad_s[-1] == pytest.approx(s.yaw_rate_rad_s[-1], rel=0.15)
        assert np.max(np.abs(s.delta_a_applied)) == pytest.approx(abs(s.delta_a))
        rate = np.abs(np.diff(s.delta_a_applied)) / result.dt_s
        assert np.all(rate <= result.rate_max_per_s + 1e-9)   # the actuator limited it


def test_turn_model_is_step_independent():
    """The continuous τ_T, B do not depend on the integration step (exact sampling)."""
    r1 = identify(dt=0.01)
    r2 = identify(dt=0.04)
    assert r1.tau_t_s == pytest.approx(r2.tau_t_s, rel=0.02)
    assert r1.turn_gain_rad_s == pytest.approx(r2.turn_gain_rad_s, rel=0.01)
    assert r1.k_yr_m_per_rad == pytest.approx(r2.k_yr_m_per_rad, rel=1e-4)


def test_turn_model_response_closed_form():
    """Zero-order-hold sampling of ṙ = (Bδ − r)/τ is exact for a step: r(t) = B(1 − e^{−t/τ});
    Eq. 16's Euler form agrees for Δ ≪ τ and oscillates/diverges for Δ > τ / Δ > 2τ."""
    tau, gain, dt = 0.3, 0.8, 0.05
    d = np.ones(40)
    r = turn_model_response(d, dt, tau, gain)
    t = np.arange(41) * dt
    assert np.allclose(r, gain * (1.0 - np.exp(-t / tau)), atol=1e-14)
    fine = turn_model_response(np.ones(2000), 0.001, tau, gain, discretisation="euler")
    assert fine[-1] == pytest.approx(gain * (1.0 - math.exp(-2.0 / tau)), rel=1e-3)
    coarse = turn_model_response(np.ones(50), 0.7, tau, gain, discretisation="euler")
    assert np.max(np.abs(coarse)) > 100.0 * gain
    with pytest.raises(ValueError):
        turn_model_response(d, dt, tau, gain, discretisation="tustin")


def test_result_serialises_and_summarises(result):
    d = result.to_json()
    text = json.dumps(d)
    back = json.loads(text)
    for key in ("v_ss_mps", "v_z_mps", "k_yr_m_per_rad", "yaw_rate_max_rad_s", "tau_t_s",
                "turn_gain_rad_s"):
        assert back[key] == pytest.approx(getattr(result, key))
    assert len(back["turns"]) == 10 and len(back["steps"]) == 8
    s = result.summary()
    assert f"{result.k_yr_m_per_rad:.4f}" in s and f"{result.tau_t_s:.4f}" in s
    assert REFERENCE_FIT.to_json()["tau_t_s"] == REFERENCE_FIT.tau_t_s


def test_shipped_turn_polar_and_third_order_model_match_the_plant(result):
    """The shipped turn polar (REFERENCE_FIT.kinematic.turn_polar) and third-order turn
    model (REFERENCE_TURN_DYNAMICS) are the fresh fit's, within 1 % (they are rounded to
    4 significant digits)."""
    fresh = result.turn_polar
    for shipped, new in zip(REFERENCE_FIT.kinematic.turn_polar, fresh, strict=True):
        assert new == pytest.approx(shipped, rel=0.01)
    d = result.turn_dynamics
    for name in ("gain_rad_s", "b1_s", "b2_s2", "tau_s", "zeta", "omega_rad_s"):
        assert getattr(d, name) == pytest.approx(getattr(REFERENCE_TURN_DYNAMICS, name),
                                                 rel=0.01), name
    assert d.rate_max_per_s == REFERENCE_TURN_DYNAMICS.rate_max_per_s == result.rate_max_per_s


def test_turn_polar_fits_the_steady_turns(result):
    """Quadratics through the straight glide: V_h within 2 cm/s, V_z within 5 cm/s of
    every steady turn; airspeed falls and sink grows with |ψ̇| (one brake down)."""
    k = result.kinematic
    for t in result.turns:
        assert k.turn_horizontal_speed(t.yaw_rate_rad_s) == pytest.approx(
            t.horizontal_speed_mps, abs=0.02)
        assert k.turn_sink_rate(t.yaw_rate_rad_s) == pytest.approx(t.sink_rate_mps, abs=0.05)
    assert result.turn_polar_vh_rms_mps < 0.02 and result.turn_polar_vz_rms_mps < 0.05
    assert k.turn_horizontal_speed(0.0) == k.v_ss_mps and k.turn_sink_rate(0.0) == k.v_z_mps
    assert k.turn_horizontal_speed(0.7) < k.turn_horizontal_speed(0.3) < k.v_ss_mps
    assert k.turn_sink_rate(0.7) > k.turn_sink_rate(0.3) > k.v_z_mps


def test_turn_polar_predicts_a_turn_it_was_not_fitted_on():
    """Independent check: a steady turn at |δ_a| = 0.5 (the fit uses 0.2, 0.4, …, 1.0),
    flown on the 6DOF; the shipped polar at its measured ψ̇ gives V_h and V_z within 1 %."""
    t = steady_turn(REFERENCE_VEHICLE, 0.5)
    k = REFERENCE_FIT.kinematic
    assert k.turn_horizontal_speed(t.yaw_rate_rad_s) == pytest.approx(t.horizontal_speed_mps,
                                                                      rel=0.01)
    assert k.turn_sink_rate(t.yaw_rate_rad_s) == pytest.approx(t.sink_rate_mps, rel=0.01)


def test_third_order_model_beats_eq16_on_the_brake_steps(result):
    """The third-order model halves (at least) Eq. 16's RMS error over the brake steps (and
    is better at every level; least at |δ_a| = 0.25, where the nonlinear gain dominates),
    keeps its steady gain within 10 % of the full-brake rate per unit δ_a, and has the
    plant's lateral modes: a complex pair with ζ ≈ 0.5 and a slow real pole."""
    assert result.turn_dynamics_rms_rad_s < 0.5 * result.step_rms_rad_s
    d = result.turn_dynamics
    assert d.gain_rad_s == pytest.approx(result.yaw_rate_max_rad_s, rel=0.10)
    assert 0.3 < d.zeta < 0.7 and 2.0 < d.omega_rad_s < 8.0 and 0.2 < d.tau_s < 3.0
    for s in result.steps:
        model = third_order_response(s.delta_a_applied[1:], result.dt_s, d)
        assert np.sqrt(np.mean((model - s.yaw_rate_rad_s) ** 2)) < s.rms_error_rad_s


def test_third_order_response_steady_gain_and_validation():
    """A held δ_a settles at B δ_a; bad parameters are refused by name."""
    d = TurnDynamics(0.8, 0.3, 0.2, 0.5, 0.5, 4.0)
    r = third_order_response(np.full(2000, 0.5), 0.01, d)
    assert r[0] == 0.0 and r[-1] == pytest.approx(0.4, rel=1e-6)
    with pytest.raises(ValueError, match="zeta"):
        TurnDynamics(0.8, 0.3, 0.2, 0.5, -0.5, 4.0)
    with pytest.raises(ValueError, match="turn_polar"):
        KinematicParams(turn_polar=(0.0, -20.0, 0.0, 0.0))


def test_identify_cli_prints_and_writes_the_new_models(tmp_path, capsys):
    """``foilpath identify --out f.json``: the summary names the turn polar and the
    third-order model with units; the JSON (atomic write) carries their values."""
    out = tmp_path / "fit.json"
    assert cli_main(["identify", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "turn polar:" in text and "3rd-order turn:" in text and "rad/s" in text
    d = json.loads(out.read_text())
    assert d["turn_polar"]["a1_m_per_rad"] == pytest.approx(REFERENCE_FIT.kinematic.turn_polar[0],
                                                            rel=0.01)
    assert d["turn_dynamics"]["omega_rad_s"] == pytest.approx(REFERENCE_TURN_DYNAMICS.omega_rad_s,
                                                              rel=0.01)
