"""Heading-aided GNSS wind estimator (``gnss-heading``, issue 32 §1).

Independent answers: the wind triangle v_g = w + V_a (cos ψ, sin ψ) (Beard & McLain,
"Small Unmanned Aircraft", Princeton 2012, Sec. 2.3, Eq. 2.10) builds the synthetic
GNSS velocities from a known wind; the truth is a Dryden gust field
(``environment.dryden``), a ramp, or a constant wind; the ramp's lag is the closed form
of a scalar random-walk Kalman filter's steady state (a first-order filter with gain K,
lag = slope · Δt · (1 − K) / K).  The estimator never sees the wind.  All randomness
comes from seeded generators passed in.
"""

import math

import numpy as np
import pytest

from foilpath.environment.dryden import DrydenConfig, DrydenTurbulence
from foilpath.environment.estimator import (
    GnssHeadingParams,
    MovingAverageEstimator,
    make_estimator,
)
from foilpath.environment.heading_estimator import HeadingWindEstimator
from foilpath.environment.sensors import SensorConfig

V_A = 7.56  # horizontal airspeed of the reference vehicle, m/s
DT = 0.2  # GNSS rate 5 Hz, s


def heading_profile(t):
    """30 s straight legs joined by 20 deg/s turns of 180 deg (a racetrack), rad."""
    period = 30.0 + 9.0
    n, r = divmod(t, period)
    base = math.pi * n
    return base + (0.0 if r < 30.0 else math.radians(20.0) * (r - 30.0))


def fly(est, wind_of_t, t_end, rng, sv=0.05, spsi_deg=1.0, bias_deg=0.0, dropout=None,
        ma=None):
    """Feed ``est`` (and a moving average ``ma`` of the true wind) along the racetrack;
    returns times, true winds, estimates (and the moving average's)."""
    ts, wt, we, wm = [], [], [], []
    for k in range(int(round(t_end / DT)) + 1):
        t = k * DT
        psi = heading_profile(t)
        w = wind_of_t(t)
        vn = w[0] + V_A * math.cos(psi) + sv * rng.standard_normal()
        ve = w[1] + V_A * math.sin(psi) + sv * rng.standard_normal()
        if dropout is not None and dropout[0] <= t < dropout[1]:
            vn = ve = math.nan
        psi_s = psi + math.radians(bias_deg) + math.radians(spsi_deg) * rng.standard_normal()
        est.observe(t, (vn, ve), psi_s, V_A)
        e = est.estimate()
        ts.append(t)
        wt.append(w)
        we.append((e.w_n, e.w_e))
        if ma is not None:
            ma.update(t, w, DT)
            m = ma.estimate()
            wm.append((m.w_n, m.w_e))
    return np.array(ts), np.array(wt), np.array(we), np.array(wm)


def dryden_wind(seed, mean=(3.0, -1.5), intensity="moderate", height_m=60.0):
    """A Dryden (MIL-F-8785C) horizontal wind at a fixed height, tabulated at DT."""
    turb = DrydenTurbulence(DrydenConfig(intensity=intensity, vertical=False),
                            np.random.default_rng(seed))
    table = [turb.step(mean[0], mean[1], height_m, V_A, DT)[:2] for _ in range(2000)]
    return lambda t: (mean[0] + table[int(round(t / DT))][0],
                      mean[1] + table[int(round(t / DT))][1])


def lag_s(truth, est):
    """Delay (s) maximising the cross-correlation of est against truth (one axis)."""
    a = truth - truth.mean()
    b = est - est.mean()
    lags = range(0, 40)
    c = [np.dot(a[: a.size - k], b[k:]) for k in lags]
    return DT * int(np.argmax(c))


def test_against_dryden_truth_rms_and_lag_vs_the_idealised_estimator():
    # stated: in moderate Dryden turbulence (sigma_u ~ 2.1 m/s at 60 m), with u-blox
    # class velocity noise and a 1 deg heading noise, the heading-aided estimate has a
    # wind RMS error no more than 0.8 x the paper's 4 s moving average of the TRUE wind
    # (+10 % noise), and a lag under 0.6 s against the average's ~2 s
    est = make_estimator({"kind": "gnss-heading"}, airspeed_mps=V_A,
                         sensors=SensorConfig(enabled=True))
    ma = MovingAverageEstimator(np.random.default_rng(2), 4.0, 0.1)
    ts, wt, we, wm = fly(est, dryden_wind(11), 300.0, np.random.default_rng(1), ma=ma)
    s = ts > 10.0
    rms = math.sqrt(np.mean(np.sum((we[s] - wt[s]) ** 2, axis=1)))
    rms_ma = math.sqrt(np.mean(np.sum((wm[s] - wt[s]) ** 2, axis=1)))
    assert rms < 0.8 * rms_ma, (rms, rms_ma)
    lag, lag_ma = lag_s(wt[s, 0], we[s, 0]), lag_s(wt[s, 0], wm[s, 0])
    assert lag_ma >= 1.4  # the moving average's half-window, as the independent check
    assert lag <= 0.6, (lag, lag_ma)
    assert not est.using_fallback and not est.heading_biased


def test_heading_bias_is_detected_and_the_fit_takes_over():
    # a 40 deg compass bias (a magnetometer badly calibrated, beyond the 30 deg gate);
    # constant wind and airspeed: the fit holds, the bias is found and the fit's wind
    # returned
    w = (2.0, 3.0)
    rng = np.random.default_rng(5)
    est = HeadingWindEstimator(V_A, velocity_noise_mps=0.05, heading_sigma_deg=2.0)
    ts, wt, we, _ = fly(est, lambda t: w, 120.0, rng, bias_deg=40.0)
    assert est.heading_biased and est.using_fallback
    # the detector's estimate is pulled toward its prior (EKF, 120 s of data)
    assert est.detected_bias_deg == pytest.approx(40.0, abs=5.0)
    err = np.hypot(*(we[ts > 100.0] - wt[ts > 100.0]).T)
    # bounded: the fit's wind where its window spans a turn, the triangle with the
    # heading less the detected bias on straight legs (V_a sin(residual bias))
    resid = math.radians(abs(40.0 - est.detected_bias_deg))
    assert err.max() < V_A * math.sin(resid) + 0.3
    assert err.max() < 1.0
    # the same flight without the gate: the biased triangle is off by ~V_a sin 40 deg
    ungated = HeadingWindEstimator(V_A, velocity_noise_mps=0.05, heading_sigma_deg=2.0,
                                   bias_gate_deg=0.0)
    ts, wt, we, _ = fly(ungated, lambda t: w, 120.0, np.random.default_rng(5), bias_deg=40.0)
    assert np.hypot(*(we[ts > 100.0] - wt[ts > 100.0]).T).mean() > 2.0
    # and a 2 deg bias (the sensors' default sigma) is not declared
    small = HeadingWindEstimator(V_A, velocity_noise_mps=0.05, heading_sigma_deg=2.0)
    fly(small, lambda t: w, 120.0, np.random.default_rng(6), bias_deg=2.0)
    assert not small.heading_biased and abs(small.detected_bias_deg - 2.0) < 1.5
    assert abs(small.heading_bias_deg - 2.0) < 1.5  # the filter flown corrects it


def test_gnss_dropout_holds_the_estimate_and_recovers():
    rng = np.random.default_rng(9)
    est = make_estimator({"kind": "gnss-heading"}, airspeed_mps=V_A,
                         sensors=SensorConfig(enabled=True))
    wind = dryden_wind(4, intensity="light")
    ts, wt, we, _ = fly(est, wind, 100.0, rng, dropout=(40.0, 48.0))
    assert np.all(np.isfinite(we))
    gap = (ts >= 40.0) & (ts < 48.0)
    held = we[gap]
    assert np.all(held == held[0])  # nothing new: the estimate holds
    before = np.argmax(ts >= 40.0) - 1
    assert np.array_equal(held[0], we[before])
    # recovered: within 2 s of the fixes' return the error is back to its usual size
    ok = np.hypot(*(we - wt).T)
    usual = np.sqrt(np.mean(ok[(ts > 10.0) & (ts < 40.0)] ** 2))
    assert ok[(ts >= 50.0)].max() < 4.0 * usual + 0.2
    assert usual < 0.6


def test_wind_ramp_lag_is_the_first_order_filters():
    # straight north at constant heading, noise-free data, wind ramping along the track
    slope = 0.05  # m/s^2
    est = HeadingWindEstimator(V_A, velocity_noise_mps=0.05, heading_sigma_deg=1.0,
                               innovation_gate=0.0)
    for k in range(601):
        t = k * DT
        est.observe(t, (slope * t + V_A, 1.0), 0.0, V_A)
    e = est.estimate()
    lag = slope * 600 * DT - e.w_n
    # closed form: scalar random walk q = 2 sigma^2 V / L per s, over DT; along-track
    # measurement variance sigma_v^2 + sigma_Va^2; steady P- = (q + sqrt(q^2 + 4 q r)) / 2
    p = GnssHeadingParams()
    q = 2.0 * p.gust_sigma_mps ** 2 * V_A / p.gust_length_m * DT
    r = 0.05 ** 2 + p.airspeed_sigma_mps ** 2
    pm = 0.5 * (q + math.sqrt(q * q + 4.0 * q * r))
    gain = pm / (pm + r)
    expected = slope * DT * (1.0 - gain) / gain
    assert lag == pytest.approx(expected, rel=0.02)
    assert e.w_e == pytest.approx(1.0, abs=1e-6)


def test_gnss_course_heading_is_not_used():
    est = make_estimator({"kind": "gnss-heading"}, airspeed_mps=V_A,
                         sensors=SensorConfig.from_spec({"enabled": True, "heading": {
                             "source": "gnss-course"}}))
    assert not est.heading_usable
    fly(est, lambda t: (1.0, 1.0), 20.0, np.random.default_rng(0))
    assert est.using_fallback


def test_spec_round_trip_and_errors():
    est = make_estimator({"kind": "gnss-heading", "gust_sigma_mps": 2.0}, airspeed_mps=V_A)
    assert est.gust_sigma_mps == 2.0 and est.uses_navigation and est.uses_airspeed
    again = make_estimator(est.to_json(), airspeed_mps=V_A)
    assert again.to_json() == est.to_json()
    with pytest.raises(ValueError, match="needs an airspeed"):
        make_estimator({"kind": "gnss-heading"})
    with pytest.raises(ValueError, match="gust_length_m must be positive"):
        HeadingWindEstimator(V_A, gust_length_m=0.0)
    with pytest.raises(ValueError, match="unexpected keys for estimator 'gnss-heading'"):
        make_estimator({"kind": "gnss-heading", "window_s": 4}, airspeed_mps=V_A)


def test_closed_loop_sensed_flight_reads_the_heading_estimate_not_the_truth():
    # paper-flat draw 3 with simulated sensors: the estimator never uses the true wind
    # (offered a wildly wrong one, it is as good), the guidance's wind is its estimate,
    # and its wind error is below the least-squares estimator's on the same draw
    # (measured 1.65 vs 2.08 m/s RMS)
    from foilpath.campaign.dispersions import make_run_scenario
    from foilpath.campaign.spec import load_campaign
    from foilpath.scenario import build, parse_scenario
    from foilpath.sim.closed_loop import Flight

    rms = {}
    for kind in ("gnss-heading", "gnss-ls"):
        doc = make_run_scenario(load_campaign("paper-flat"), 3).to_json()
        doc["estimator"] = {"kind": kind}
        doc["sensors"] = {"enabled": True}
        f = Flight(build(parse_scenario(doc, "draw3")))
        if kind == "gnss-heading":
            assert isinstance(f.est, HeadingWindEstimator) and f.sideslip is not None
            orig = f.est.update  # the loop offers every estimator the true wind: garbage
            f.est.update = lambda t, w, dt, orig=orig: orig(t, (99.0, -99.0), dt)
        while f.step():
            pass
        h = f.result().histories
        err = np.hypot(h["wind_est_north_mps"] - h["wind_true_north_mps"],
                       h["wind_est_east_mps"] - h["wind_true_east_mps"])
        rms[kind] = math.sqrt(np.mean(err ** 2))
    assert rms["gnss-heading"] < 1.9 and rms["gnss-heading"] < 0.9 * rms["gnss-ls"], rms


class _StraightNumpyFilter(HeadingWindEstimator):
    """The filter written as straightforward numpy (the form before issue 30's per-step
    cost work): the reference the shipped filter must match bit for bit."""

    def _predict_to(self, t, va):
        if self._x is not None and t > self._t_kf:
            d = t - self._t_kf
            q = self.process_intensity(va) * d
            qk = self.airspeed_scale_walk ** 2 * d if self.airspeed_scale_sigma > 0.0 else 0.0
            self._p = self._p + np.diag([q, q, 0.0, qk])
            self._t_kf = t

    def observe(self, t, v_ground_ne, yaw_rad, airspeed_mps=None, sideslip_rad=0.0):
        if t < self._t_last + self.sample_period_s - 1e-9:
            return
        self._t_last = t
        self._est = None
        va = self.airspeed_mps if airspeed_mps is None else float(airspeed_mps)
        vn, ve = float(v_ground_ne[0]), float(v_ground_ne[1])
        psi = float(yaw_rad) + float(sideslip_rad)
        self._predict_to(t, va)
        z = np.array([vn, ve])
        if self._x is None:
            r = self.measurement_covariance(va, psi)
            self._x = np.array([vn - va * math.cos(psi), ve - va * math.sin(psi), 0.0, 1.0])
            self._p = np.diag([0.0, 0.0, math.radians(self.heading_bias_sigma_deg) ** 2,
                               self.airspeed_scale_sigma ** 2])
            self._p[:2, :2] = r + self.gust_sigma_mps ** 2 * np.eye(2)
            self._t_kf = t
            return
        x = self._x
        a = psi - x[2]
        c, s_ = math.cos(a), math.sin(a)
        kva = x[3] * va
        hx = np.array([x[0] + kva * c, x[1] + kva * s_])
        hm = np.array([[1.0, 0.0, kva * s_, va * c], [0.0, 1.0, -kva * c, va * s_]])
        r = self.measurement_covariance(kva, a)
        nu = z - hx
        pm = self._p
        s = hm @ pm @ hm.T + r
        d2 = float(nu @ np.linalg.solve(s, nu))
        if self.innovation_gate > 0.0 and d2 > self.innovation_gate ** 2:
            self._n_rej += 1
            self.rejected += 1
            if self._n_rej < self.max_rejected:
                return
            pm = pm.copy()
            pm[:2, :2] += np.outer(nu, nu)
            s = hm @ pm @ hm.T + r
        self._n_rej = 0
        k = np.linalg.solve(s, hm @ pm).T
        self._x = x + k @ nu
        ik = np.eye(4) - k @ hm
        self._p = ik @ pm @ ik.T + k @ r @ k.T


@pytest.mark.parametrize("scale_sigma", [0.0, 0.05])
def test_filter_is_bit_identical_to_the_straightforward_numpy_form(scale_sigma):
    """Issue 30: the per-sample arithmetic on floats (and the bare LAPACK solve) gives
    the same state and covariance, bit for bit, as the numpy form over 1500 samples of a
    gusty racetrack with turns, outliers (the gate and its forced takes) and a varying
    airspeed and sideslip; the estimate is cached until the next sample."""
    kw = dict(velocity_noise_mps=0.05, heading_sigma_deg=1.0, bias_gate_deg=0.0,
              airspeed_scale_sigma=scale_sigma, max_rejected=3)
    fast, ref = HeadingWindEstimator(V_A, **kw), _StraightNumpyFilter(V_A, **kw)
    rng = np.random.default_rng(30)
    w = np.array([3.0, -2.0])
    n_taken = 0
    for i in range(15000):  # 50 Hz calls, 5 Hz samples
        t = 0.02 * i
        w = w + 0.05 * rng.standard_normal(2)
        psi = heading_profile(t) + math.radians(4.0) * rng.standard_normal()
        va = V_A * (1.0 + 0.05 * rng.standard_normal())
        vg = w + va * np.array([math.cos(psi), math.sin(psi)]) + 0.05 * rng.standard_normal(2)
        if rng.random() < 0.01:
            vg = vg + 8.0 * rng.standard_normal(2)  # an outlier
        beta = 0.05 * rng.standard_normal()
        assert fast.accepts_sample(t) == ref.accepts_sample(t)
        n_taken += fast.accepts_sample(t)
        for e in (fast, ref):
            e.observe(t, (vg[0], vg[1]), psi - beta, va, beta)
        assert np.array_equal(fast._x, ref._x) and np.array_equal(fast._p, ref._p)
        e1, e2 = fast.estimate(), fast.estimate()
        assert e1 is e2 and e1 == ref.estimate()
    assert n_taken == 1500 and fast.rejected == ref.rejected > 0


def test_accepts_sample_is_the_decimation_gate():
    est = HeadingWindEstimator(V_A)
    assert est.accepts_sample(0.0)
    est.observe(0.0, (8.0, 1.0), 0.1)
    assert not est.accepts_sample(0.1) and not est.fallback.accepts_sample(0.1)
    assert est.accepts_sample(0.2 - 5e-10) and est.fallback.accepts_sample(0.2)
    assert MovingAverageEstimator(None, noise_fraction=0.0).accepts_sample(0.0)
