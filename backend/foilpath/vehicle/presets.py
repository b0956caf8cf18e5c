"""Named vehicles: the scenario's ``"vehicle": "<name>"`` (docs/vehicle.md §6.3).

Each preset is a :class:`~foilpath.vehicle.synthesis.VehicleFigures`; the plant is
synthesised from it and the planner's and MPC's parameters identified from that plant
(:mod:`foilpath.vehicle.catalog`).  ``"reference"`` is the shipped reference vehicle
itself (``REFERENCE_VEHICLE`` / ``REFERENCE_FIT``, not re-synthesised), so scenarios
that name it, or no vehicle, fly exactly as before.

Sources (:data:`SOURCES`; docs/vehicle.md §6.3 has the table, how every figure was
obtained and its status):

* ``reference`` — Fowler & Rogers (2014) Sec. II.B and Table 1 (its polar), §3.
* ``uav-2.2kg`` (small, UAV-class) — the small-parafoil model of
  yuliangzhong/6dof_parafoil_simulation (``ParamSetup.m``, commit e9a9a30): mass, area,
  span, rigging points and the figures that file states for its model (``vel_info_mpcc``,
  ``psi_dot_m``).  Flying that parameter set on this project's plant gives them back
  within 0.4 % (``benchmarks/vehicle_sources.py``).
* ``heavy-1555kg`` (cargo) — the heavy-parafoil model of "Dynamic-model-based
  closed-loop guidance and control for heavy parafoil system precision landing",
  *Aerospace Science and Technology* (2024), parameters in its authors' code
  (Ceaser626/Parafoil_sim, ``src/six_dof_parafoil.cpp``, commit 7757502): mass, area,
  span, canopy height; its glide and its turn with one flap fully down are what its
  equations fly (``benchmarks/vehicle_sources.py``: L/D 1.47, the model's, not the ≈ 3
  of fielded guided cargo foils).
Every preset's figures come from a cited public source; every sourced figure is a
published *model's*, not a flight-tested canopy's.

:data:`RETIRED` holds two names that were presets with *estimated* figures (no source
gave them), ``uav-10kg`` and ``cargo-900kg``.  They are presets no longer; a scenario
that names one is read as that name's figures object, with a deprecation note
(:func:`foilpath.scenario.contract.migrate_scenario_document`), so its flights are the
same bit for bit.
"""

from __future__ import annotations

import json

from .synthesis import REFERENCE_FIGURES, PolarFigures, VehicleFigures

__all__ = ["CLASSES", "PRESETS", "RETIRED", "SOURCES", "preset", "preset_names",
           "record_text"]

PRESETS: dict[str, VehicleFigures] = {
    "reference": REFERENCE_FIGURES,
    # yuliangzhong/6dof_parafoil_simulation ParamSetup.m @ e9a9a30: system_mass 2.2 kg,
    # parafoil_ref_area 1.5 m², parafoil_ref_span 1.88 m, canopy 1.2 m above the CG and
    # payload 0.1 m below (B_r_BP, B_r_BW) = 1.3 m; vel_info_mpcc [V_h0, V_h1, V_z0, V_z1]
    # = [4.82, 3.35, 1.515, 1.653] m/s (δ_s = 0 and 1, no wind); psi_dot_m 0.1906 rad/s.
    "uav-2.2kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=4.82, sink_rate_mps=1.515, max_yaw_rate_rad_s=0.1906,
                           full_brake_airspeed_mps=3.35, full_brake_sink_rate_mps=1.653),
        mass_kg=2.2, canopy_area_m2=1.5, span_m=1.88, line_length_m=1.3,
        name="uav-2.2kg (yuliangzhong/6dof_parafoil_simulation model, synthesised)"),
    # AST 2024 heavy parafoil, Ceaser626/Parafoil_sim src/six_dof_parafoil.cpp @ 7757502:
    # m 1555 kg, S_p 100 m², b 14.3 m, canopy 12 m above the mass centre (r_B2M); glide
    # and one-flap-down turn flown from its equations (benchmarks/vehicle_sources.py:
    # 16.338 / 11.078 m/s, 0.11853 rad/s at flap 1). Its both-flaps-down glide
    # (15.03 / 8.31 m/s, braking *lowers* its sink) is not matched, docs/vehicle.md §6.3.
    "heavy-1555kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=16.34, sink_rate_mps=11.08, max_yaw_rate_rad_s=0.1185),
        mass_kg=1555.0, canopy_area_m2=100.0, span_m=14.3, line_length_m=12.0,
        name="heavy-1555kg (AST 2024 heavy-parafoil model, synthesised)"),
}
"""Preset figures by name."""

RETIRED: dict[str, VehicleFigures] = {
    # ~10 kg UAV-class foil: every figure ESTIMATED (no 10 kg system's figures found),
    # docs/vehicle.md §6.3.
    "uav-10kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=9.0, sink_rate_mps=3.2, max_yaw_rate_rad_s=0.6),
        mass_kg=10.0, canopy_area_m2=3.0, span_m=2.6, line_length_m=1.8,
        name="uav-10kg figures (a ~10 kg UAV-class foil, every figure estimated; synthesised)"),
    # JPADS 2K-class cargo system (2,000 lb class): all-up mass nominal for the class;
    # canopy area, span, lines, speeds and turn ESTIMATED (no data sheet found), §6.3.
    "cargo-900kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=16.0, sink_rate_mps=4.6, max_yaw_rate_rad_s=0.3),
        mass_kg=900.0, canopy_area_m2=84.0, span_m=15.0, line_length_m=9.0,
        name="cargo-900kg figures (JPADS 2K class: mass nominal, the rest estimated; "
             "synthesised)"),
}
"""Former preset names whose figures were estimated (no public source): read as these
figures with a deprecation note, never listed as presets (docs/vehicle.md §6.3)."""

SOURCES: dict[str, str] = {
    "reference": "Fowler & Rogers (2014), Sec. II.B and Table 1 (polar); geometry and "
                 "mass synthesised, docs/vehicle.md §3",
    "uav-2.2kg": "yuliangzhong/6dof_parafoil_simulation, ParamSetup.m (commit e9a9a30): "
                 "its model's stated figures (vel_info_mpcc, psi_dot_m), mass, area, "
                 "span, rigging points",
    "heavy-1555kg": "Aerospace Science and Technology (2024) S127096382400097X heavy-"
                    "parafoil model; Ceaser626/Parafoil_sim src/six_dof_parafoil.cpp "
                    "(commit 7757502): mass, area, span, canopy height; glide and "
                    "one-flap-down turn flown from its equations",
}
"""Where each preset's figures come from (one line; docs/vehicle.md §6.3 has the table)."""


CLASSES: dict[str, str] = {
    "reference": "small",
    "uav-2.2kg": "uav",
    "heavy-1555kg": "cargo",
}
"""Each preset's class (issue 31): ``"small"`` the reference parafoil (2.4 kg),
``"uav"`` UAV-class foils (kilograms to about 10 kg), ``"cargo"`` cargo systems (hundreds
of kg to tonnes)."""


def preset_names() -> tuple[str, ...]:
    return tuple(PRESETS)


def record_text(record) -> str | None:
    """One line naming a recorded vehicle (a result's ``"vehicle"``: a preset name or the
    scenario's figures object) for an export's header; None when none is recorded."""
    if record is None:
        return None
    if isinstance(record, str):
        return record
    text = json.dumps(record, sort_keys=True, separators=(",", ":"))
    name = record.get("name") if isinstance(record, dict) else None
    return f"{name} (figures {text})" if name else f"figures {text}"


def preset(name: str) -> VehicleFigures:
    """The figures of preset ``name``.

    Raises
    ------
    KeyError
        Unknown name (the message lists the presets).
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"no vehicle preset {name!r}; presets: {', '.join(PRESETS)}") from None
