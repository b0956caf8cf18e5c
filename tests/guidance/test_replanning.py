"""Closed-loop replanning policy (Fowler & Rogers 2014, Sec. II.D, Eqs. 13-14): the
tracking-error trigger is Eq. 14's altitude-dependent threshold, and each new plan
starts where the vehicle is 1 s later (the planning-latency lead)."""

import math

import numpy as np

from foilpath.campaign.montecarlo import make_run_scenario
from foilpath.campaign.spec import load_campaign, parse_campaign
from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import GuidanceSettings, simulate
from foilpath.sim.settings import profile_defaults


def _flight(gusts: bool, seed: int = 1, **guidance):
    doc = load_scenario("paper-nominal").to_json()
    # the true state (d_err, the height of Eq. 14 and the predicted state are compared with
    # the true histories) and, in steady wind, the true wind; the sample flies simulated
    # sensors and the gnss-heading estimator since issue 32
    doc["sensors"] = {"enabled": False}
    doc["estimator"] = {"kind": "true"}
    if gusts:
        doc["wind"]["gusts"] = {"model": "dryden", "intensity": "moderate"}
        doc["estimator"] = {"kind": "moving-average"}
    doc["simulation"]["seed"] = seed
    doc["guidance"].update(guidance)
    return simulate(build(parse_scenario(doc)))


def test_tracking_error_replans_fire_at_eq_14_threshold():
    """Every "tracking error" replan has d_err > d_max = (z / z0) d_tol + d_0 at its
    height (Eq. 14), and between replans (once the minimum interval has passed) the
    recorded d_err stayed at or below that d_max: the trigger is the shrinking threshold,
    not d_0 and not d_tol + d_0."""
    # the paper's trigger only, with thresholds small enough to fire early
    g = GuidanceSettings.from_flat(d_tol_m=20.0, d_0_m=3.0).replanning

    def d_max(zz, z0):
        return (zz / z0) * g.d_tol_m + g.d_0_m

    n_checked = 0
    used_shrink = False
    for seed in (1, 2, 3):
        r = _flight(gusts=True, seed=seed, replan_period_s=0.0, d_tol_m=g.d_tol_m,
                    d_0_m=g.d_0_m)
        h = r.histories
        t, z, d = h["t_s"], h["altitude_m"], h["d_err_m"]
        for prev, rec in zip(r.plans, r.plans[1:]):
            if rec.reason != "tracking error" or prev.plan.kind != "bezier":
                continue
            z_r = float(np.interp(rec.t_s, t, z))
            assert rec.d_err_m > d_max(z_r, z[0])
            used_shrink |= rec.d_err_m < g.d_tol_m + g.d_0_m
            start = prev.t_s + max(g.min_replan_interval_s, g.replan_lead_s) + 0.05
            window = (t > start) & (t < rec.t_s - 0.05)
            if not np.any(window):  # fired at the first tick the minimum interval allowed
                assert rec.t_s <= start + 0.1
                continue
            assert np.all(d[window] <= d_max(z[window], z[0]) + 1e-9)
            n_checked += 1
    assert n_checked >= 2
    assert used_shrink  # a trigger below the constant d_tol + d_0


def test_replans_start_from_the_state_one_second_ahead():
    """Each periodic replan is made from the state predicted ``replan_lead_s`` ahead;
    in steady wind that is where the flown vehicle is at that time (the plan's first
    sample vs the 6DOF position then; without the lead the gap would be ~V_g · 1 s).
    The homing approach is off: it would take over at hand-off and make no replans."""
    r = _flight(gusts=False, glide_homing_wind_ratio=0.0)
    h = r.histories
    lead = GuidanceSettings().replanning.replan_lead_s
    gaps, unled = [], []
    for rec in r.plans[1:]:
        t1 = rec.t_s + lead
        if t1 > h["t_s"][-1]:
            continue
        n1 = np.interp(t1, h["t_s"], h["north_m"])
        e1 = np.interp(t1, h["t_s"], h["east_m"])
        n0 = np.interp(rec.t_s, h["t_s"], h["north_m"])
        e0 = np.interp(rec.t_s, h["t_s"], h["east_m"])
        p = rec.plan.path
        gaps.append(math.hypot(n1 - p.north_m[0], e1 - p.east_m[0]))
        unled.append(math.hypot(n0 - p.north_m[0], e0 - p.east_m[0]))
    assert len(gaps) >= 10
    # the prediction holds the yaw rate of the planning instant over the lead (an exact arc,
    # sim.reference.predict_state); in the roll-in of the first turn (replans at 1-2 s)
    # the rate still changes within that second, which costs up to ~3 m there
    assert np.median(gaps) < 0.5 and np.max(gaps) < 3.0
    assert np.min(unled) > 4.0  # the plan does not start at the position at planning time


def test_kept_plans_are_spaced_like_replans():
    """``keep_bezier`` (Sec. II.D: "a previous valid path may be kept"): a tracking-error
    replan whose result is not flown still spaces the next one by
    ``min_replan_interval_s``; before, the trigger fired again every step (a 0.02 s
    comb of "kept plan" events) because the interval ran from the last plan flown only.
    Run 5 of paper-flat, seed 2014, paper profile: its replans find no Bézier path."""
    camp = load_campaign("paper-flat").with_overrides(seed=2014, profile="paper")
    doc = camp.to_json()
    doc["base"].setdefault("guidance", {})["keep_bezier"] = True
    sc = make_run_scenario(parse_campaign(doc, "t"), 5, "bezier")
    r = simulate(build(sc))
    interval = profile_defaults("paper")[0]["min_replan_interval_s"]
    kept = [e.t_s for e in r.events if e.kind == "kept plan"]
    tries = sorted(kept + [p.t_s for p in r.plans if p.reason == "tracking error"])
    assert len(kept) >= 2
    assert np.all(np.diff(tries) >= interval - 1e-9)


def _shear_flight(resume: bool):
    """A strong wind aloft that dies below 90 m: at hand-off (150 m up, 120 m downwind of
    the target, heading into a 6.5 m/s wind) the Eq. 12 margin is negative (ground speed
    1.06 m/s), below the shear (1 m/s) the target is well within reach."""
    doc = {"schema_version": 1, "name": "shear", "terrain": {"builtin": "flat"},
           "target": {"north_m": 0.0, "east_m": 0.0},
           "handoff": {"north_m": -120.0, "east_m": 20.0, "altitude_m": 150.0,
                       "heading_deg": 0.0},
           "wind": {"speed_mps": 6.5, "from_deg": 0.0, "profile": {
               "kind": "layers", "layers": [[0.0, 1.0, 0.0], [85.0, 1.0, 0.0],
                                            [95.0, 6.5, 0.0], [1000.0, 6.5, 0.0]]}},
           "guidance": {"dubins_resume": resume}, "simulation": {"seed": 1}}
    return simulate(build(parse_scenario(doc)))


def test_dubins_resume_returns_to_bezier_planning_when_the_target_comes_back_in_reach():
    """``dubins_resume``: the paper ends planning on the Dubins path (Sec. II.D); with the
    option each Dubins refresh first tries the Bézier planner, and once the vehicle is
    below the shear a Bézier plan takes over and is replanned as usual.  Without it the
    Dubins path (re-solved every second) is flown to the ground."""
    off = _shear_flight(False)
    assert off.plans[0].plan.kind == "dubins"
    assert all(p.plan.kind == "dubins" for p in off.plans)
    on = _shear_flight(True)
    assert on.plans[0].plan.kind == "dubins"
    exits = [i for i, p in enumerate(on.plans) if p.reason == "dubins exit"]
    assert len(exits) == 1
    ex = on.plans[exits[0]]
    assert ex.plan.kind == "bezier" and on.plans[exits[0] - 1].plan.kind == "dubins"
    h = on.histories
    assert float(np.interp(ex.t_s, h["t_s"], h["altitude_m"])) < 95.0  # below the shear
    later = on.plans[exits[0] + 1:]
    assert later and all(p.plan.kind == "bezier" and p.reason != "dubins refresh"
                         for p in later)
    assert any(e.kind == "fallback exit" for e in on.events)
    assert on.miss_distance_m < 2.0 < 10.0 < off.miss_distance_m


def test_dubins_resume_does_not_run_the_planner_while_the_target_is_out_of_reach():
    """``dubins_resume`` skips the Bézier attempt while the Eq. 12 margin is below
    −``RESUME_MARGIN_M`` (a path via the FAP is longer than Eq. 12's direct turn and
    glide, so none can be accepted): above the shear the resuming flight calls the planner
    only for its Dubins refreshes, so over the whole flight it makes fewer calls than the
    flight without the option, which re-solves the Dubins path down to the ground (26
    against 33; without the skip 40)."""
    off, on = _shear_flight(False), _shear_flight(True)
    assert any(p.reason == "dubins exit" for p in on.plans)
    assert len(on.planner_solve_times_s) < len(off.planner_solve_times_s)
