"""The sourced presets carry their sources' figures (docs/vehicle.md §6.3).

Each check goes back to the source model, independently of the synthesis: the heavy
parafoil's published equations are flown (benchmarks/vehicle_sources.py) and must give
the ``heavy-1555kg`` figures; the small parafoil's parameter set, flown unchanged on this
project's plant, must give back the figures its file states, which are ``uav-2.2kg``'s."""

import sys
from pathlib import Path

import pytest

from foilpath.vehicle.presets import PRESETS, RETIRED, SOURCES

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import vehicle_sources as vs  # noqa: E402


def test_every_preset_names_its_source():
    """Issue 31: each preset takes its figures from a public source; the two class
    presets whose figures were estimated are retired (read as figures, never listed)."""
    assert set(SOURCES) == set(PRESETS)
    for name, source in SOURCES.items():
        assert "estimated" not in source, name
    assert set(RETIRED) == {"uav-10kg", "cargo-900kg"} and not set(RETIRED) & set(PRESETS)
    for fig in RETIRED.values():
        assert "estimated" in fig.name


def test_heavy_preset_is_what_the_published_model_flies():
    """Brakes up and one flap fully down (deflection 1), still air, the source's RK4 step:
    glide and turn rate within 0.05 % of the preset (measured: 16.338 / 11.078 m/s,
    0.11853 rad/s); the airframe figures are the source's parameters."""
    fig = PRESETS["heavy-1555kg"]
    up = vs.fly_heavy(0.0, 0.0, duration_s=200.0, average_s=30.0)
    turn = vs.fly_heavy(0.0, 1.0, duration_s=200.0, average_s=30.0)
    assert up.horizontal_speed_mps == pytest.approx(fig.polar.airspeed_mps, rel=5e-4)
    assert up.sink_rate_mps == pytest.approx(fig.polar.sink_rate_mps, rel=5e-4)
    assert abs(up.yaw_rate_rad_s) < 1e-9
    assert turn.yaw_rate_rad_s == pytest.approx(fig.polar.max_yaw_rate_rad_s, rel=5e-4)
    # the left flap turns the other way at the same rate
    left = vs.fly_heavy(1.0, 0.0, duration_s=200.0, average_s=30.0)
    assert left.yaw_rate_rad_s == pytest.approx(-turn.yaw_rate_rad_s, rel=1e-9)
    h = vs.HEAVY
    assert (fig.mass_kg, fig.canopy_area_m2, fig.span_m) == (h["m"], h["S_p"], h["b"])
    assert fig.line_length_m == -h["r_B2M"][2]


def test_small_preset_is_the_figures_its_source_states():
    """``uav-2.2kg`` is ParamSetup.m's stated figures, and that file's parameter set flown
    on this plant gives them back within 0.5 % (measured: −0.1 % to −0.4 %)."""
    fig = PRESETS["uav-2.2kg"]
    pol = fig.polar
    assert {k: getattr(pol, k) for k in vs.SMALL_STATED} == vs.SMALL_STATED
    src = vs.small_source_plant()
    assert (fig.mass_kg, fig.canopy_area_m2, fig.span_m) == (src.mass_kg, src.area_m2,
                                                             src.span_m)
    assert fig.line_length_m == pytest.approx(src.payload_z_m - src.canopy_z_m)
    got = vs.small_source_check()
    for k, v in vs.SMALL_STATED.items():
        assert got[k] == pytest.approx(v, rel=5e-3), k
