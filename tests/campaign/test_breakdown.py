"""Miss breakdown, wind-frame bias and the new record fields, on hand-built records."""

import csv
import io
import json
import math

import numpy as np
import pytest

from foilpath.campaign.dispersions import make_run_scenario
from foilpath.campaign.montecarlo import CampaignResult, RunRecord
from foilpath.campaign.plots import impacts_figure, miss_breakdown_figure
from foilpath.campaign.report import write_report
from foilpath.campaign.spec import parse_campaign
from foilpath.campaign.summary import (
    breakdown_labels,
    format_breakdown,
    format_table,
    miss_breakdown,
    records_csv,
    summarize,
    wind_frame_offsets,
)
from foilpath.guidance.plan import Plan, PlanPath
from foilpath.scenario import kinematics_of
from foilpath.sim.results import PlanRecord, SimulationResult

TARGET = (10.0, -5.0)
CAMPAIGN = parse_campaign({"name": "brk", "runs": 8, "seed": 5, "base": {
    "target": {"north_m": TARGET[0], "east_m": TARGET[1]},
    "handoff": {"north_m": 0.0, "east_m": 0.0, "altitude_m": 150.0, "heading_deg": 0.0}}})
V_SS = kinematics_of(CAMPAIGN.base).v_ss_mps

# (wind fraction, final kind, fallback plans, last replan height, miss, into wind)
ROWS = [
    (0.10, "bezier1", 0, math.nan, 1.0, True),
    (0.20, "bezier2", 0, 120.0, 3.0, True),
    (0.30, "bezier2", 0, 80.0, 2.0, False),
    (0.60, "circle", 1, 60.0, 10.0, True),
    (0.70, "dubins", 2, 30.0, 20.0, False),
    (0.80, "dubins", 1, 10.0, 40.0, False),
    (1.20, "drift", 0, 100.0, 6.0, True),
    (0.49, "bezier3", 0, 19.99, 4.0, True),
]


def _rec(k, frac, kind, fb, height, miss, into, event_height=math.nan, **kw):
    return RunRecord(
        index=k, seed=k, guidance="bezier", wind_speed_mps=frac * V_SS, wind_from_deg=90.0,
        impact_north_m=TARGET[0] + miss, impact_east_m=TARGET[1], miss_m=miss,
        landing_heading_rel_wind_deg=10.0 if into else 120.0, landed_into_wind=into,
        n_plans=2, plan_kinds=("bezier1", kind), fallback_plans=fb, final_plan_kind=kind,
        last_replan_reason="" if math.isnan(height) else "tracking error",
        last_replan_height_m=height, last_event_replan_height_m=event_height,
        planner_v_ss_mps=V_SS, **kw)


def _records():
    recs = [_rec(k, *row, event_height=55.0 if k in (4, 5) else math.nan)
            for k, row in enumerate(ROWS)]
    # neither a timed-out nor a failed run belongs in any group
    recs.append(RunRecord(index=8, seed=8, guidance="bezier", wind_speed_mps=0.1 * V_SS,
                          timed_out=True, final_plan_kind="circle"))
    recs.append(RunRecord.failed(CAMPAIGN, 9, "bezier", "RuntimeError: boom"))
    return recs


def _result(recs=None, guidance="bezier"):
    recs = tuple(recs if recs is not None else _records())
    return CampaignResult(CAMPAIGN, guidance, recs, len(recs), False, 1.0, "serial", 1)


def _groups(b, dim):
    return {g.label: g for g in b.groups(dim)}


def test_labels_of_one_record():
    lab = breakdown_labels(_rec(0, 0.75, "dubins", 1, 50.0, 3.0, True), V_SS)
    assert lab == {"wind_fraction": "0.75-1",
                   "final_plan_kind": "dubins", "fallback": "yes",
                   "last_replan_height": "50-100 m", "last_event_replan_height": "none"}
    lab = breakdown_labels(_rec(0, 1.0, "", 0, math.nan, 3.0, True), V_SS)
    assert lab["wind_fraction"] == ">= 1" and lab["final_plan_kind"] == "none"
    assert lab["last_replan_height"] == "none" and lab["fallback"] == "no"


def test_groups_counts_and_statistics_by_hand():
    b = miss_breakdown(_records(), V_SS)
    assert b.v_ss_mps == V_SS
    w = _groups(b, "wind_fraction")
    assert list(w) == ["0-0.25", "0.25-0.5", "0.5-0.75", "0.75-1", ">= 1"]
    assert [g.runs for g in w.values()] == [2, 2, 2, 1, 1]
    # 0.25-0.5: misses 2 and 4 (into: no, yes)
    g = w["0.25-0.5"]
    assert (g.median_m, g.mean_m, g.into_wind_fraction) == (3.0, 3.0, 0.5)
    assert g.p90_m == pytest.approx(2.0 + 0.9 * 2.0)  # type 7, h = 0.9
    k = _groups(b, "final_plan_kind")
    assert list(k) == ["bezier1", "bezier2", "bezier3", "circle", "dubins", "drift"]
    assert k["dubins"].runs == 2 and k["dubins"].median_m == 30.0
    assert k["dubins"].p90_m == pytest.approx(20.0 + 0.9 * 20.0)
    assert k["dubins"].into_wind_fraction == 0.0 and k["bezier2"].into_wind_fraction == 0.5
    f = _groups(b, "fallback")
    assert list(f) == ["no", "yes"] and (f["no"].runs, f["yes"].runs) == (5, 3)
    assert f["yes"].mean_m == pytest.approx(70.0 / 3.0)
    assert f["no"].median_m == 3.0 and f["no"].into_wind_fraction == pytest.approx(0.8)
    h = _groups(b, "last_replan_height")
    assert list(h) == ["none", ">= 100 m", "50-100 m", "20-50 m", "< 20 m"]
    assert [g.runs for g in h.values()] == [1, 2, 2, 1, 2]  # 100 is ">= 100", 19.99 "< 20"
    assert h["< 20 m"].median_m == 22.0 and h[">= 100 m"].mean_m == 4.5
    e = _groups(b, "last_event_replan_height")
    assert [g.runs for g in e.values()] == [6, 0, 2, 0, 0]
    assert e["50-100 m"].median_m == 30.0


def test_empty_groups_are_listed_with_nan_and_json_has_null():
    recs = [_rec(0, 0.1, "bezier1", 0, math.nan, 2.0, True)]
    b = miss_breakdown(recs, V_SS)
    g = _groups(b, "wind_fraction")[">= 1"]
    assert g.runs == 0 and math.isnan(g.median_m) and math.isnan(g.into_wind_fraction)
    doc = b.to_json()
    assert doc["wind_fraction"][">= 1"] == {"runs": 0, "median_m": None, "mean_m": None,
                                            "p90_m": None, "into_wind_fraction": None}
    assert list(doc["final_plan_kind"]) == ["bezier1"]
    json.dumps(doc, allow_nan=False)
    nothing = miss_breakdown([], V_SS)
    assert all(g.runs == 0 for g in nothing.groups("fallback"))
    assert nothing.groups("final_plan_kind") == ()
    with pytest.raises(ValueError, match="dimension"):
        nothing.groups("colour")


def test_summary_json_and_table_carry_the_breakdown():
    s = summarize(_result())
    j = s.to_json()
    mb = j["miss_breakdown"]
    assert mb["fallback"]["yes"]["runs"] == 3 and mb["final_plan_kind"]["drift"]["runs"] == 1
    assert mb["last_replan_height"]["none"]["median_m"] == 1.0
    json.dumps(j, allow_nan=False)
    text = format_breakdown(s)
    assert "miss breakdown: brk [bezier], 8 landed runs" in text
    line = next(ln for ln in text.splitlines() if "dubins" in ln)
    assert line.split() == ["dubins", "2", "30.0", "30.0", "38.0", "0", "%"]
    assert "wind / V_ss" in format_table([s]) and "last replan height" in format_table([s])
    assert "wind / V_ss" not in format_table([s], breakdown=False)


def test_wind_frame_bias_signs():
    # wind from the north blows to the south: 5 m south is +5 along; heading south, the
    # right hand is west, so 2 m west is +2 cross
    a = RunRecord(index=0, seed=0, guidance="bezier", wind_speed_mps=3.0, wind_from_deg=0.0,
                  impact_north_m=TARGET[0] - 5.0, impact_east_m=TARGET[1] - 2.0,
                  miss_m=math.hypot(5.0, 2.0))
    # wind from the west blows to the east: 3 m east is +3 along; right of east is south,
    # so 1 m north is −1 cross
    b = RunRecord(index=1, seed=1, guidance="bezier", wind_speed_mps=3.0, wind_from_deg=270.0,
                  impact_north_m=TARGET[0] + 1.0, impact_east_m=TARGET[1] + 3.0,
                  miss_m=math.hypot(1.0, 3.0))
    # calm: no direction, left out of the bias but not of the CEP
    c = RunRecord(index=2, seed=2, guidance="bezier", wind_speed_mps=0.0, wind_from_deg=0.0,
                  impact_north_m=TARGET[0] + 50.0, impact_east_m=TARGET[1], miss_m=50.0)
    along, cross = wind_frame_offsets([a, b, c], TARGET)
    assert along == pytest.approx([5.0, 3.0]) and cross == pytest.approx([2.0, -1.0])
    s = summarize(_result([a, b, c]))
    assert s.bias_along_wind_m == pytest.approx(4.0)
    assert s.bias_cross_wind_m == pytest.approx(0.5) and s.bias_runs == 2
    bias = s.to_json()["impact_bias_wind_frame"]
    assert (bias["along_wind_m"], bias["cross_wind_m"], bias["runs"]) == (4.0, 0.5, 2)
    table = format_table([s], breakdown=False)
    assert "bias along wind (+ downwind)" in table and "4.0 m" in table


def test_wind_frame_offsets_preserve_the_miss():
    rng = np.random.default_rng(4)
    recs = []
    for k in range(30):
        dn, de = rng.normal(0.0, 10.0, 2)
        recs.append(RunRecord(index=k, seed=k, guidance="bezier", wind_speed_mps=2.0,
                              wind_from_deg=float(rng.uniform(0, 360)),
                              impact_north_m=TARGET[0] + dn, impact_east_m=TARGET[1] + de,
                              miss_m=math.hypot(dn, de)))
    along, cross = wind_frame_offsets(recs, TARGET)
    assert np.hypot(along, cross) == pytest.approx([r.miss_m for r in recs], rel=1e-12)


def _plan(kind, n_curves, alt0):
    z = np.array([0.0, 1.0])
    return Plan(kind=kind, n_curves=n_curves, control_points=np.zeros((n_curves, 4, 2)),
                final_approach_point=np.zeros(2),
                path=PlanPath(z, z, z, np.array([alt0, alt0 - 5.0]), z), predicted_miss_m=0.0,
                max_yaw_rate_rad_s=0.0, min_terrain_clearance_m=0.0, solve_time_s=1e-3,
                evaluations=1)


def test_record_from_result_takes_the_last_flown_plan():
    sc = make_run_scenario(CAMPAIGN, 0)
    plans = (PlanRecord(0.0, "initial", _plan("bezier", 1, 150.0), active_from_s=0.0),
             PlanRecord(10.0, "tracking error", _plan("bezier", 2, 95.0), 12.0, 11.0),
             PlanRecord(20.0, "periodic", _plan("bezier", 2, 60.0), 1.0, 21.0),
             PlanRecord(30.0, "tracking error", _plan("dubins", 0, 28.5), 20.0, 31.0),
             PlanRecord(35.0, "dubins refresh", _plan("dubins", 0, 18.5), 3.0, 36.0),
             PlanRecord(40.0, "dubins refresh", _plan("dubins", 0, 3.0), 4.0, math.nan),
             )  # the last one was made 1 s before ground contact: it never flew
    res = SimulationResult(scenario_name=sc.name, seed=sc.simulation.seed, guidance="bezier",
                           impact_north_m=1.0, impact_east_m=2.0, miss_distance_m=3.0,
                           landing_heading_rel_wind_deg=5.0, landed_into_wind=True,
                           terrain_strike=False, flight_time_s=40.5, plans=plans)
    r = RunRecord.from_result(0, sc, res, 0.1)
    assert r.final_plan_kind == "dubins" and r.last_replan_reason == "dubins refresh"
    assert r.last_replan_height_m == 18.5
    assert r.last_event_replan_reason == "tracking error"
    assert r.last_event_replan_height_m == 28.5
    assert r.planner_v_ss_mps == kinematics_of(sc).v_ss_mps
    # unchanged: every plan made
    assert r.plan_kinds == ("bezier1", "bezier2", "bezier2", "dubins", "dubins", "dubins")
    only_initial = SimulationResult(**{**res.__dict__, "plans": plans[:1]})
    r0 = RunRecord.from_result(0, sc, only_initial, 0.1)
    assert r0.final_plan_kind == "bezier1" and r0.last_replan_reason == ""
    assert math.isnan(r0.last_replan_height_m) and math.isnan(r0.last_event_replan_height_m)
    refreshed = SimulationResult(**{**res.__dict__, "plans": plans[:1] + plans[2:3]})
    r1 = RunRecord.from_result(0, sc, refreshed, 0.1)
    assert (r1.last_replan_reason, r1.last_replan_height_m) == ("periodic", 60.0)
    assert r1.last_event_replan_reason == "" and math.isnan(r1.last_event_replan_height_m)
    none_flown = SimulationResult(**{**res.__dict__, "plans": plans[5:]})
    assert RunRecord.from_result(0, sc, none_flown, 0.1).final_plan_kind == ""

    j = r.to_json()
    assert j["final_plan_kind"] == "dubins" and j["planner_v_ss_mps"] == r.planner_v_ss_mps
    assert j["last_replan"] == {"reason": "dubins refresh", "height_m": 18.5}
    assert j["last_event_replan"] == {"reason": "tracking error", "height_m": 28.5}
    assert r0.to_json()["last_replan"] == {"reason": None, "height_m": None}
    # the keys the service and viewer read are all still there, with the same meaning
    for key in ("index", "seed", "guidance", "handoff", "wind", "impact", "miss_m",
                "landing_heading_rel_wind_deg", "landed_into_wind", "n_plans", "plan_kinds",
                "fallback_plans", "fallback", "terrain_strike", "flight_time_s", "timed_out",
                "planner_timed_out", "error", "planner_time", "planner_times_s",
                "wall_time_s"):
        assert key in j
    row = next(csv.DictReader(io.StringIO(records_csv([r, r0]))))
    assert row["final_plan_kind"] == "dubins" and row["last_replan_reason"] == "dubins refresh"
    assert float(row["last_replan_height_m"]) == 18.5
    assert row["last_event_replan_reason"] == "tracking error"
    assert float(row["last_event_replan_height_m"]) == 28.5
    assert float(row["planner_v_ss_mps"]) == r.planner_v_ss_mps
    rows = list(csv.DictReader(io.StringIO(records_csv([r, r0]))))
    assert rows[1]["last_replan_height_m"] == "" and rows[1]["last_replan_reason"] == ""


def test_plots_and_report(tmp_path):
    a, b = _result(), _result(guidance="baseline")
    fig = miss_breakdown_figure([a, b])
    assert len(fig.axes) == 6  # five groupings and the notes
    assert [t.get_text() for t in fig.axes[1].get_xticklabels()] == [
        "bezier1", "bezier2", "bezier3", "circle", "dubins", "drift"]
    titles = [ax.get_title() for ax in impacts_figure([a]).axes]
    assert any("wind frame" in t and "bias" in t for t in titles), titles
    doc = write_report([a, b], tmp_path)
    png = (tmp_path / "miss_breakdown.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert doc["methods"]["bezier"]["miss_breakdown"]["fallback"]["yes"]["runs"] == 3
    assert doc["comparison"]["baseline"]["impact_bias_wind_frame"]["along_wind_m"] is not None
