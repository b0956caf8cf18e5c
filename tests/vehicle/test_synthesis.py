"""Vehicles from their published figures (issue 31; docs/vehicle.md §6).

The synthesised plant of each preset must trim and turn as its figures say (the tuning's
own targets, within its stated 0.2 %), and pass checks the tuning does not see: the glide
ratio of a long open-loop glide from the trim, the ground-track radius of the steady
turn against ψ̇ = V_h / R, the mirror image of the left turn, and the √(m) law of a
heavier payload.  Figures: vehicle/presets.py (sources in docs/vehicle.md §6.3)."""

import math

import numpy as np
import pytest

from foilpath.vehicle import catalog
from foilpath.vehicle import sixdof as sd
from foilpath.vehicle.presets import PRESETS, RETIRED
from foilpath.vehicle.reference import REFERENCE_FIT, REFERENCE_VEHICLE, params_array, trim
from foilpath.vehicle.synthesis import (
    DEFAULT_SINK_RATIO,
    PolarFigures,
    SynthesisError,
    VehicleFigures,
    measure,
    synthesise,
    time_scale,
    with_mass,
)

FIGURES = {**PRESETS, **RETIRED}  # the retired names' figures fly in two samples
SYNTHESISED = [n for n in FIGURES if n != "reference"]
TOL = 2e-3  # synthesise()'s stated tolerance on every matched figure


@pytest.fixture(scope="module", params=SYNTHESISED)
def preset(request):
    fig = FIGURES[request.param]
    p = synthesise(fig)
    return fig, p, measure(p)


def test_trim_and_turn_match_the_figures(preset):
    """Straight trim V_h, V_z; steady turn with one brake fully down; full-brake sink."""
    fig, p, m = preset
    pol = fig.polar
    assert m.airspeed_mps == pytest.approx(pol.airspeed_mps, rel=TOL)
    assert m.sink_rate_mps == pytest.approx(pol.sink_rate_mps, rel=TOL)
    assert m.max_yaw_rate_rad_s == pytest.approx(pol.max_yaw_rate_rad_s, rel=TOL)
    assert m.full_brake_sink_rate_mps == pytest.approx(DEFAULT_SINK_RATIO * m.sink_rate_mps,
                                                       rel=TOL)
    assert p.mass_kg == fig.mass_kg and p.area_m2 == fig.canopy_area_m2
    assert p.span_m == fig.span_m
    assert -p.canopy_z_m + p.payload_z_m == pytest.approx(fig.line_length_m, rel=1e-12)


def test_glide_ratio_of_a_long_glide(preset):
    """Independent of the trim solver: 60 s of open-loop flight from the trim, brakes
    up; the distance flown over the height lost is V_h / V_z of the figures."""
    fig, p, _ = preset
    tr = trim(p)
    n = int(60.0 * time_scale(p) / 0.02)
    xs = sd.integrate(tr.state, np.zeros((n, sd.N_INPUTS)), 0.02, params_array(p))
    dist = math.hypot(xs[-1, sd.X_N] - xs[0, sd.X_N], xs[-1, sd.X_E] - xs[0, sd.X_E])
    height = xs[-1, sd.X_D] - xs[0, sd.X_D]
    assert dist / height == pytest.approx(fig.polar.glide_ratio, rel=5e-3)
    assert abs(xs[-1, sd.X_THETA] - tr.theta_rad) < 1e-3  # it stayed in the trim


def _circle_radius(n, e):
    """Least-squares circle through points (Kasa fit), m."""
    a = np.column_stack([n, e, np.ones_like(n)])
    c, *_ = np.linalg.lstsq(a, n * n + e * e, rcond=None)
    return math.sqrt(c[2] + (c[0] / 2) ** 2 + (c[1] / 2) ** 2)


def test_steady_turn_obeys_the_turn_rate_relation(preset):
    """The full-brake turn flown on the plant: the ground track's radius R (a circle
    fitted to the positions, still air) gives ψ̇ = V_h / R within 1 % of the figure;
    the left turn is the mirror image."""
    fig, p, m = preset
    tr = trim(p)
    ts = time_scale(p)
    n = int(40.0 * ts / 0.02)
    out = {}
    for side in (1, 0):
        cmd = np.zeros((n, 2))
        cmd[:, side] = 1.0
        xs, _ = sd.simulate_brakes(tr.state, np.zeros(2), cmd, np.zeros((n, 3)), 0.02,
                                   params_array(p), sd.ACTUATOR_RATE_MAX)
        tail = xs[-int(10.0 * ts / 0.02):]
        vel = sd.ned_velocity(tail)
        vh = float(np.mean(np.hypot(vel[:, 0], vel[:, 1])))
        r = _circle_radius(tail[:, sd.X_N], tail[:, sd.X_E])
        out[side] = (vh / r, float(np.mean(sd.heading_rate(tail))))
    rate_geom, rate_right = out[1]
    assert rate_geom == pytest.approx(fig.polar.max_yaw_rate_rad_s, rel=0.01)
    assert rate_right == pytest.approx(m.max_yaw_rate_rad_s, rel=1e-9)
    assert out[0][1] == pytest.approx(-rate_right, rel=1e-6)  # mirror image


def test_identified_kinematics_agree_with_the_figures(preset):
    """What the planner is given (identified from the plant): V_ss, V_z, ψ̇_max within
    0.5 % of the figures, k_yr > 0 (turns cost height), the MPC's τ_T and B positive."""
    fig, p, _ = preset
    fit = catalog.fit_of(p)
    k = fit.kinematic
    assert k.v_ss_mps == pytest.approx(fig.polar.airspeed_mps, rel=5e-3)
    assert k.v_z_mps == pytest.approx(fig.polar.sink_rate_mps, rel=5e-3)
    assert k.yaw_rate_max_rad_s == pytest.approx(fig.polar.max_yaw_rate_rad_s, rel=5e-3)
    assert k.k_yr_m_per_rad > 0.0
    assert fit.tau_t_s > 0.0 and fit.turn_gain_rad_s == pytest.approx(
        fig.polar.max_yaw_rate_rad_s, rel=0.1)


def test_a_heavier_payload_flies_faster_by_the_root_of_the_mass():
    """with_mass: same canopy, 21 % more weight → trim speeds × 1.1, same glide angle
    (the trim α is set by moments that all scale with q and m g)."""
    p = catalog.vehicle_of("uav-2.2kg")
    a, b = trim(p), trim(with_mass(p, 1.21 * p.mass_kg))
    assert b.horizontal_speed_mps == pytest.approx(1.1 * a.horizontal_speed_mps, rel=1e-6)
    assert b.sink_rate_mps == pytest.approx(1.1 * a.sink_rate_mps, rel=1e-6)
    assert with_mass(p, p.mass_kg) is p


def test_the_reference_figures_give_back_the_reference_tuning():
    """Synthesising the reference's own figures re-tunes REFERENCE_VEHICLE's four knobs
    to within their 4-digit rounding."""
    p = synthesise(PRESETS["reference"])
    for name in ("rigging_rad", "c_drag_0", "c_yaw_da", "c_pitch_ds"):
        assert getattr(p, name) == pytest.approx(getattr(REFERENCE_VEHICLE, name), rel=2e-3)


def test_figures_no_canopy_can_meet_are_refused():
    """A glide ratio of 0.89 (4.0 / 4.5 m/s) on 4 m² and 2.4 kg: its trim C_L (0.18) is
    inside the guard, but the tuning cannot meet it, and says so."""
    fig = VehicleFigures(PolarFigures(4.0, 4.5, 0.76), mass_kg=2.4, canopy_area_m2=4.0,
                         name="impossible")
    with pytest.raises(SynthesisError, match="cannot match the figures"):
        synthesise(fig)


@pytest.mark.parametrize("mass_kg, area_m2, airspeed, c_l", [
    (100.0, 2.0, 5.0, 27.3),      # 100 kg on 2 m² at 5 m/s
    (0.2, 4999.0, 1.0, 5.47e-4),  # the schemathesis run's vehicle (docs/api.md)
])
def test_lift_coefficient_guard(mass_kg, area_m2, airspeed, c_l):
    """C_L = 2 m g cos γ / (ρ S V²) at sea level (ISA ρ 1.225 kg/m³, g 9.80665 m/s²),
    computed by hand here; outside 0.1-1.6 the figures are refused at once, naming the
    fields."""
    pol = PolarFigures(airspeed, airspeed / 3.0, 0.5)
    v2 = airspeed ** 2 * (1.0 + 1.0 / 9.0)
    by_hand = 2.0 * mass_kg * 9.80665 * (3.0 / math.sqrt(10.0)) / (1.225 * area_m2 * v2)
    assert by_hand == pytest.approx(c_l, rel=0.02)
    with pytest.raises(ValueError, match="mass_kg, canopy_area_m2, polar.airspeed_mps: a "
                                         "trim lift coefficient"):
        VehicleFigures(pol, mass_kg=mass_kg, canopy_area_m2=area_m2)
    for name, fig in FIGURES.items():  # every preset inside the guard
        assert 0.1 <= fig.lift_coefficient <= 1.6, name


@pytest.mark.parametrize("kw, match", [
    ({"sink_rate_mps": 0.5}, "glide ratio"),
    ({"span_m": 10.0}, "aspect ratio"),
    ({"mass_kg": -1.0}, "mass_kg"),
])
def test_implausible_figures_are_refused(kw, match):
    polar = {"airspeed_mps": 9.0, "sink_rate_mps": 3.2, "max_yaw_rate_rad_s": 0.6}
    base = {"mass_kg": 10.0, "canopy_area_m2": 3.0}
    with pytest.raises(ValueError, match=match):
        pol = PolarFigures(**{**polar, **{k: v for k, v in kw.items() if k in polar}})
        VehicleFigures(pol, **{**base, **{k: v for k, v in kw.items() if k not in polar}})


def test_reference_is_shipped_not_recomputed(monkeypatch):
    """"reference" is REFERENCE_VEHICLE / REFERENCE_FIT themselves: no synthesis, no
    identification (so every existing scenario flies exactly as before)."""
    import foilpath.vehicle.identify as ident

    monkeypatch.setattr(ident, "identify", lambda *a, **k: pytest.fail("identified"))
    assert catalog.vehicle_of("reference") is REFERENCE_VEHICLE
    assert catalog.vehicle_of(PRESETS["reference"]) is REFERENCE_VEHICLE
    assert catalog.fit_of(REFERENCE_VEHICLE) is REFERENCE_FIT


@pytest.mark.parametrize("fb_airspeed, fb_sink", [(5.3, 3.7), (6.0, 3.4), (None, 3.9)])
def test_published_full_brake_figures_are_matched(fb_airspeed, fb_sink):
    """The optional full-brake glide: its sink rate (C_mδs) and, when given, its airspeed
    (C_Dδs, the fifth knob) within 0.2 %, without losing the trim or the turn."""
    fig = VehicleFigures(PolarFigures(9.0, 3.2, 0.6, full_brake_airspeed_mps=fb_airspeed,
                                      full_brake_sink_rate_mps=fb_sink),
                         mass_kg=10.0, canopy_area_m2=3.0, span_m=2.6, line_length_m=1.8)
    p = synthesise(fig)
    m = measure(p)
    assert m.full_brake_sink_rate_mps == pytest.approx(fb_sink, rel=TOL)
    if fb_airspeed is not None:
        assert m.full_brake_airspeed_mps == pytest.approx(fb_airspeed, rel=TOL)
    else:
        assert p.c_drag_ds == REFERENCE_VEHICLE.c_drag_ds  # not a knob then
    assert m.airspeed_mps == pytest.approx(9.0, rel=TOL)
    assert m.sink_rate_mps == pytest.approx(3.2, rel=TOL)
    assert m.max_yaw_rate_rad_s == pytest.approx(0.6, rel=TOL)
