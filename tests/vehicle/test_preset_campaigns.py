"""The paper-style campaign per preset of ``make bench-vehicles --campaign``
(benchmarks/bench_vehicles.py, the README's per-preset CEP table): ``paper-flat`` for the
reference, scaled to the vehicle for the others."""

import math
import sys
from pathlib import Path

from foilpath.campaign.dispersions import make_run_scenario
from foilpath.campaign.spec import load_campaign
from foilpath.vehicle import catalog

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_vehicles as bv  # noqa: E402


def test_the_reference_campaign_is_paper_flat_itself():
    """Same hand-off square, altitude, wind and estimator draws, run for run."""
    flat = load_campaign("paper-flat")
    ref = bv.preset_campaign("reference")
    assert ref.runs == flat.runs == 200 and ref.seed == flat.seed
    assert ref.dispersions.handoff == flat.dispersions.handoff
    assert ref.dispersions.wind == flat.dispersions.wind
    for k in (0, 7, 199):
        a, b = make_run_scenario(ref, k), make_run_scenario(flat, k)
        assert a.handoff == b.handoff and a.wind == b.wind and a.vehicle == "reference"


def test_a_preset_campaign_is_scaled_by_turn_radius_and_glide_range():
    """Altitude × k (k the turn-radius ratio V_h/ψ̇_max), the square × k × (L/D ratio):
    the square is the same fraction of the glide range h·L/D as the paper's."""
    c = bv.preset_campaign("uav-2.2kg", runs=5)
    k = (4.82 / 0.1906) / (7.56 / 0.76)
    g = (4.82 / 1.515) / (7.56 / 4.11)
    h = c.dispersions.handoff
    assert c.runs == 5 and c.base.vehicle == "uav-2.2kg"
    assert math.isclose(c.base.handoff.altitude_m, 152.4 * k, abs_tol=0.01)
    assert math.isclose(h.region.half_side_m, 121.92 * k * g, abs_tol=0.01)
    glide_fraction = h.region.half_side_m / (c.base.handoff.altitude_m * 4.82 / 1.515)
    assert math.isclose(glide_fraction, 121.92 / (152.4 * 7.56 / 4.11), rel_tol=1e-3)
    sc = make_run_scenario(c, 0)
    assert abs(sc.handoff.north_m) <= h.region.half_side_m
    assert abs(sc.handoff.east_m) <= h.region.half_side_m
    v_ss = catalog.fit_of(catalog.vehicle_of("uav-2.2kg")).kinematic.v_ss_mps
    assert sc.wind.speed_mps <= 0.9 * v_ss + 1e-9  # 0.9 of the vehicle's identified V_ss
