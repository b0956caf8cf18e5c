"""Dispersion sampler: per-run streams, bounds, and the hand-off filters."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foilpath.campaign.dispersions import (
    DispersionError,
    make_run_scenario,
    run_generators,
    run_seed_sequence,
    run_terrain,
    sample_region,
    simulation_seed,
)
from foilpath.campaign.spec import (
    DiscRegion,
    RectangleRegion,
    SquareRegion,
    load_campaign,
    parse_campaign,
)
from foilpath.guidance.fallback import altitude_margin
from foilpath.guidance.plan import GuidanceState
from foilpath.scenario import kinematics_of
from foilpath.units import wind_vector

BASE = {"schema_version": 1, "target": {"north_m": 50.0, "east_m": -20.0},
        "handoff": {"north_m": -100.0, "east_m": 20.0, "altitude_m": 150.0, "heading_deg": 10.0}}


def _campaign(dispersions: dict, runs: int = 200, seed: int = 7):
    return parse_campaign({"base": BASE, "runs": runs, "seed": seed, "dispersions": dispersions})


def _ang(a_deg: float, b_deg: float) -> float:
    """|a − b| wrapped to [0, 180], deg."""
    return abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


def test_run_stream_is_the_spawned_child_of_the_master_seed():
    for k in (0, 3, 17):
        child = np.random.SeedSequence(2014).spawn(20)[k]
        mine = run_seed_sequence(2014, k)
        assert np.array_equal(child.generate_state(4), mine.generate_state(4))
    # the quantity streams and the simulation seed hang below it and differ from each other
    g = run_generators(2014, 3)
    first = {name: gen.uniform() for name, gen in g.items()}
    assert len(set(first.values())) == len(first)
    seeds = {simulation_seed(2014, k) for k in range(500)}
    assert len(seeds) == 500 and all(0 <= s < 2**63 for s in seeds)


def test_run_scenario_depends_on_its_index_only():
    c = load_campaign("paper-flat")
    a = [make_run_scenario(c, k).to_json() for k in range(6)]
    b = [make_run_scenario(c, k).to_json() for k in reversed(range(6))][::-1]
    assert a == b
    assert make_run_scenario(c.with_overrides(runs=3), 5).to_json() == a[5]  # beyond runs too
    assert len({json_h["handoff"]["north_m"] for json_h in a}) == 6
    assert a[2]["simulation"]["seed"] == simulation_seed(c.seed, 2)
    assert a[2]["name"] == "paper-flat#2"
    other = make_run_scenario(c.with_overrides(seed=c.seed + 1), 2).to_json()
    assert other["handoff"] != a[2]["handoff"]


def test_guidance_override_keeps_the_draws():
    c = load_campaign("paper-flat")
    bz, bl = make_run_scenario(c, 4), make_run_scenario(c, 4, "baseline")
    assert (bz.guidance.method, bl.guidance.method) == ("bezier", "baseline")
    assert bz.handoff == bl.handoff and bz.wind == bl.wind
    assert bz.simulation.seed == bl.simulation.seed


def test_paper_flat_draws_respect_their_bounds_and_the_margin_filter():
    c = load_campaign("paper-flat")
    kin = kinematics_of(c.base)
    half = c.dispersions.handoff.region.half_side_m
    headings = []
    for k in range(60):
        sc = make_run_scenario(c, k)
        h, w = sc.handoff, sc.wind
        assert abs(h.north_m) <= half and abs(h.east_m) <= half
        assert h.altitude_m == pytest.approx(152.4)
        bearing = math.degrees(math.atan2(-h.east_m, -h.north_m))
        headings.append((h.heading_deg - bearing + 180.0) % 360.0 - 180.0)
        assert 0.0 <= w.from_deg < 360.0 and 0.0 <= w.speed_mps <= 0.9 * kin.v_ss_mps
        assert w.gusts.model == "paper" and sc.estimator.kind == "moving-average"
        st_ = GuidanceState(h.north_m, h.east_m, h.altitude_m, math.radians(h.heading_deg))
        assert altitude_margin(st_, (0.0, 0.0), wind_vector(w.speed_mps, w.from_deg), kin) > 0
    headings = np.array(headings)
    assert np.all(np.abs(headings) <= 90.0 + 1e-9)
    assert headings.min() < -45 and headings.max() > 45  # spread, not collapsed


def test_margin_filter_rejects_what_it_should():
    """Low and far: without the filter some hand-offs have z_mar < 0, with it none."""
    disp = {"handoff": {"region": {"shape": "square", "half_side_m": 300.0},
                        "altitude_m": 60.0, "heading_spread_deg": 180.0},
            "wind": {"from_deg": {"min": 0, "max": 360}, "speed_mps": {"min": 0, "max": 5}}}
    kin = kinematics_of(parse_campaign({"base": BASE}).base)

    def margins(camp):
        out = []
        for k in range(40):
            sc = make_run_scenario(camp, k)
            h, w = sc.handoff, sc.wind
            s = GuidanceState(h.north_m, h.east_m, h.altitude_m, math.radians(h.heading_deg))
            out.append(altitude_margin(s, (50.0, -20.0), wind_vector(w.speed_mps, w.from_deg),
                                       kin))
        return np.array(out)

    free = margins(_campaign(disp))
    disp["handoff"]["positive_margin_only"] = True
    kept = margins(_campaign(disp))
    assert np.any(free < 0) and np.all(kept > 0)


def test_each_quantity_has_its_own_stream():
    """Adding vehicle scatter or estimator noise leaves hand-off and wind unchanged."""
    disp = {"handoff": {"region": {"shape": "disc", "radius_m": 100.0}, "heading_spread_deg": 30},
            "wind": {"from_deg": {"min": 0, "max": 360}, "speed_mps": {"min": 0, "max": 4}}}
    a = make_run_scenario(_campaign(disp), 3)
    disp["vehicle"] = {"v_ss_rel_sigma": 0.05, "v_z_rel_sigma": 0.05}
    disp["estimator"] = {"noise_fraction": {"min": 0.0, "max": 0.2}}
    b = make_run_scenario(_campaign(disp), 3)
    assert a.handoff == b.handoff and a.wind == b.wind
    assert b.planner.kinematics is not None
    assert b.planner.kinematics.v_ss_mps != kinematics_of(a).v_ss_mps


def test_vehicle_scatter_and_estimator_noise_bounds():
    disp = {"vehicle": {"v_ss_rel_sigma": 0.1, "v_z_rel_sigma": 0.05, "truncate_sigma": 2.0},
            "estimator": {"kind": "moving-average", "noise_fraction": {"min": 0.05, "max": 0.2}}}
    c = _campaign(disp)
    nom = kinematics_of(c.base)
    vs, vz, nf = [], [], []
    for k in range(150):
        sc = make_run_scenario(c, k)
        vs.append(sc.planner.kinematics.v_ss_mps / nom.v_ss_mps - 1.0)
        vz.append(sc.planner.kinematics.v_z_mps / nom.v_z_mps - 1.0)
        nf.append(sc.estimator.noise_fraction)
        assert sc.planner.kinematics.yaw_rate_max_rad_s == nom.yaw_rate_max_rad_s
    vs, vz, nf = map(np.array, (vs, vz, nf))
    assert np.all(np.abs(vs) <= 0.2 + 1e-12) and np.all(np.abs(vz) <= 0.1 + 1e-12)
    assert 0.06 < vs.std() < 0.12  # σ 0.1 truncated at 2σ: std ≈ 0.088
    assert np.all((nf >= 0.05) & (nf <= 0.2)) and nf.std() > 0.02


def test_wind_direction_range_across_north_and_fixed_values():
    c = _campaign({"wind": {"from_deg": {"min": -20, "max": 20}, "speed_mps": 3.5},
                   "handoff": {"altitude_m": {"min": 100, "max": 120}}}, runs=100)
    froms = np.array([make_run_scenario(c, k).wind.from_deg for k in range(100)])
    assert np.all((froms <= 20.0) | (froms >= 340.0)) and np.all(froms < 360.0)
    assert np.any(froms > 180) and np.any(froms < 180)
    sc = make_run_scenario(c, 0)
    assert sc.wind.speed_mps == 3.5 and 100 <= sc.handoff.altitude_m <= 120
    assert (sc.handoff.north_m, sc.handoff.heading_deg) == (-100.0, 10.0)  # base kept


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(["square", "rectangle", "disc"]),
       a=st.floats(1.0, 5000.0), b=st.floats(1.0, 5000.0), frac=st.floats(0.0, 0.95),
       orient=st.floats(-360.0, 360.0), seed=st.integers(0, 2**32))
def test_region_samples_stay_inside(kind, a, b, frac, orient, seed):
    rng = np.random.default_rng(seed)
    tn, te = 123.0, -45.0
    if kind == "square":
        reg = SquareRegion(shape="square", half_side_m=a)
    elif kind == "rectangle":
        reg = RectangleRegion(shape="rectangle", half_length_m=a, half_width_m=b,
                              orientation_deg=orient)
    else:
        reg = DiscRegion(shape="disc", radius_m=a, min_radius_m=frac * a)
    for _ in range(20):
        n, e = sample_region(reg, (tn, te), rng)
        dn, de = n - tn, e - te
        tol = 1e-9 * max(a, b)
        if kind == "square":
            assert abs(dn) <= a + tol and abs(de) <= a + tol
        elif kind == "rectangle":
            th = math.radians(orient)
            along = dn * math.cos(th) + de * math.sin(th)
            across = -dn * math.sin(th) + de * math.cos(th)
            assert abs(along) <= a + tol and abs(across) <= b + tol
        else:
            assert frac * a - tol <= math.hypot(dn, de) <= a + tol


def test_disc_is_uniform_in_area():
    rng = np.random.default_rng(5)
    reg = DiscRegion(shape="disc", radius_m=100.0)
    r = np.array([math.hypot(*sample_region(reg, (0.0, 0.0), rng)) for _ in range(4000)])
    # P(r < R/√2) = 1/2 for a uniform disc (vs 0.707 if r were uniform)
    assert abs(np.mean(r < 100.0 / math.sqrt(2.0)) - 0.5) < 0.03


def test_terrain_clearance_filter_on_waimea_canyon():
    c = load_campaign("waimea-canyon")
    hf = run_terrain(c.base)
    assert float(hf.height(c.base.target.north_m, c.base.target.east_m)) == pytest.approx(0.0)
    for k in range(25):
        h = make_run_scenario(c, k).handoff
        assert h.altitude_m - float(hf.height(h.north_m, h.east_m)) >= 60.0 - 1e-9


def test_impossible_filters_raise_with_the_field():
    c = _campaign({"handoff": {"region": {"shape": "square", "half_side_m": 2000.0},
                               "altitude_m": 2.0, "positive_margin_only": True,
                               "max_tries": 5}})
    with pytest.raises(DispersionError, match="dispersions.handoff.*5 draws"):
        make_run_scenario(c, 0)
