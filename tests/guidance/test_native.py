"""The compiled-callback COBYLA route (foilpath.guidance.native) against NLopt's Python
wrapper: the same kernel values reach the same COBYLA, so both must visit the same
points and return the same plan, bit for bit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foilpath.geometry.angles import wrap_from_minus_pi
from foilpath.guidance import cost as K
from foilpath.guidance import native
from foilpath.guidance import planner as P
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.scenario import build, load_scenario, reference_kinematics

PARAMS = reference_kinematics()
_NO_CLOCK_S = 3600.0
"""Wall-clock caps for tests of results: out of reach, so only evaluation caps end attempts."""


def test_pinned_nlopt_wheel_exports_the_c_api():
    """The pinned ``nlopt`` wheel exports NLopt's C API, so the planner runs the compiled
    route (the wrapper route below is its fallback and its cross-check)."""
    assert native.available()


@pytest.mark.parametrize("nc,state,wind", [
    (1, GuidanceState(-300.0, 100.0, 152.4, 0.0), (3.0, 0.0)),
    (2, GuidanceState(-50.0, 60.0, 152.4, 2.0), (-4.0, 2.0)),
    (3, GuidanceState(120.0, -90.0, 120.0, -1.0), (1.0, 5.0)),
])
def test_native_and_wrapper_attempts_agree(nc, state, wind):
    """Results, not speed: on a cold numba cache the first call of a route compiles its
    kernels (tens of seconds on a busy machine), so both routes are warmed on this very
    problem first and the wall-clock caps are set out of reach (one hour): only the
    evaluation cap (400) can end an attempt here."""
    P.warmup()
    cfg = PlannerConfig(attempt_time_cap_s=_NO_CLOCK_S, total_time_cap_s=_NO_CLOCK_S)
    prob = P.make_problem(state, (0.0, 0.0), wind, PARAMS, cfg, None)
    x0 = next(g[2] for g in P.initial_guesses(prob) if g[1] == nc)
    for use_native in (True, False):  # compile both routes outside the compared attempts
        P._attempt(prob, "warm-up", nc, x0, _NO_CLOCK_S, 3, use_native=use_native)
    a_nat, _, x_nat = P._attempt(prob, "t", nc, x0, _NO_CLOCK_S, 400, use_native=True)
    a_py, _, x_py = P._attempt(prob, "t", nc, x0, _NO_CLOCK_S, 400, use_native=False)
    assert not (a_nat.timed_out or a_py.timed_out)
    assert a_nat.evaluations == a_py.evaluations > 1
    assert (a_nat.converged, a_nat.accepted) == (a_py.converged, a_py.accepted)
    assert (x_nat is None) == (x_py is None)
    if x_nat is not None:
        assert x_nat.tobytes() == x_py.tobytes()
        assert a_nat.z_miss_m == a_py.z_miss_m


def test_native_absolute_stop_reports_stopval():
    """Restarting from an accepted point stops at once on the absolute criterion
    (NLopt's stopval route), with the miss below ``ftol_abs``."""
    setup = build(load_scenario("paper-nominal"))
    prob = P.make_problem(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics,
                          setup.planner, None)
    # (from 0.4 r COBYLA converges to a hook that the dense yaw-rate check rejects)
    x0 = np.array([3.0 * prob.distance_m] * 2)
    att, _, x = P._attempt(prob, "t", 1, x0, 10.0, 400, use_native=True)
    assert att.accepted and x is not None
    att2, _, x2 = P._attempt(prob, "t", 1, x, 10.0, 400, use_native=True)
    assert att2.converged and att2.evaluations == 1
    assert att2.z_miss_m < setup.planner.ftol_abs_m
    assert x2.tobytes() == x.tobytes()


@settings(max_examples=200, deadline=None)
@given(a=st.floats(-math.pi, math.pi), d=st.floats(-math.pi, math.pi),
       v=st.floats(0.5, 20.0))
def test_angle_between_matches_atan2(a, d, v):
    """|Δψ| from the chord (series for small steps) equals |wrap(atan2 difference)|."""
    an, ae = v * math.cos(a), v * math.sin(a)
    bn, be = v * math.cos(a + d), v * math.sin(a + d)
    exact = abs(wrap_from_minus_pi(d))
    assert K._angle_between(an, ae, bn, be, v) == pytest.approx(exact, abs=3e-7)


def test_native_refuses_mismatched_sizes():
    """The callbacks index raw memory: wrong sizes are refused before NLopt starts."""
    prob = P.make_problem(GuidanceState(-300.0, 100.0, 152.4, 0.0), (0.0, 0.0), (3.0, 0.0),
                          PARAMS, PlannerConfig(), None)
    ev = P._Evaluator(prob, 2)
    lb, ub, step = P._bounds(prob, 2)
    kw = dict(nc=2, n_per=ev.n_per, n_fa=P.N_FINAL_APPROACH, geo=ev.geo, scal=ev.scal,
              heights=ev.heights, out=ev.out, rate_limit=0.76, ftol_abs=0.05,
              ftol_rel=1e-6, max_evals=10, max_time_s=1.0)
    x0 = np.array([20.0, 20.0, 20.0, 20.0, -100.0, 50.0, 1.0])
    with pytest.raises(ValueError, match="path"):
        native.cobyla(x0, lb, ub, step, path=np.zeros((5, 5)), **kw)
    with pytest.raises(ValueError, match="x0"):
        native.cobyla(x0[:5], lb[:5], ub[:5], step[:5], path=ev.path, **kw)
    with pytest.raises(ValueError, match="n_groups"):
        native.cobyla(x0, lb, ub, step, path=ev.path, n_groups=5, **kw)
    code, n, _ = native.cobyla(x0, lb, ub, step, path=ev.path, n_groups=6, **kw)
    assert n == 10 and code == 5  # NLOPT_MAXEVAL_REACHED


@settings(max_examples=150, deadline=None)
@given(nc=st.integers(1, 3), seed=st.integers(0, 2**32 - 1))
def test_rate_groups_partition_the_max_rate(nc, seed):
    """The per-group maxima (one constraint each) cover every sample: their largest is
    the kernel's overall max |ψ̇|, so feasible for all groups ⇔ feasible for the max."""
    rng = np.random.default_rng(seed)
    state = GuidanceState(*rng.uniform(-300, 300, 2), rng.uniform(20, 300),
                          rng.uniform(-math.pi, math.pi))
    prob = P.make_problem(state, (0.0, 0.0), tuple(rng.uniform(-6, 6, 2)), PARAMS,
                          PlannerConfig(), None)
    ev = P._Evaluator(prob, nc)
    lb, ub, _ = P._bounds(prob, nc)
    x = rng.uniform(lb, ub)
    x[:2 * nc] = rng.uniform(0.0, 200.0, 2 * nc)
    out = ev.evaluate(x)
    groups = out[K.OUT_SIZE:K.OUT_SIZE + nc * K.RATE_GROUPS]
    assert np.all(groups >= 0.0)
    assert groups.max() == out[K.OUT_MAX_RATE]
