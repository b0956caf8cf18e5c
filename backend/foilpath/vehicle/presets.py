"""Named vehicles: the scenario's ``"vehicle": "<name>"`` (docs/vehicle.md §6.3).

Each preset is a :class:`~foilpath.vehicle.synthesis.VehicleFigures`; the plant is
synthesised from it and the planner's and MPC's parameters identified from that plant
(:mod:`foilpath.vehicle.catalog`).  ``"reference"`` is the shipped reference vehicle
itself (``REFERENCE_VEHICLE`` / ``REFERENCE_FIT``, not re-synthesised), so scenarios
that name it, or no vehicle, fly exactly as before.

Sources (docs/vehicle.md §6.3 has the table and says which numbers are nominal and which
estimated): the reference is Fowler & Rogers (2014) Sec. II.B and Table 1; the other two
are *class* presets, representative figures of a small UAV-class guided foil and of a
JPADS 2K-class (2,000 lb) cargo system, chosen inside the ranges of the open literature
(Yakimenko (ed.), *Precision Aerial Delivery Systems*, AIAA 2015; the JPADS
fact sheets; Lingard, "Ram-air parachute design", AIAA ADS seminar 1995), not copied from
one manufacturer's data sheet.
"""

from __future__ import annotations

from .synthesis import REFERENCE_FIGURES, PolarFigures, VehicleFigures

__all__ = ["PRESETS", "preset", "preset_names"]

PRESETS: dict[str, VehicleFigures] = {
    "reference": REFERENCE_FIGURES,
    # ~10 kg UAV-class foil (Snowflake/Pegasus-lineage small guided parafoils): mass and
    # area nominal for the class, span (AR 2.25), line length, speeds and turn estimated.
    "uav-10kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=9.0, sink_rate_mps=3.2, max_yaw_rate_rad_s=0.6),
        mass_kg=10.0, canopy_area_m2=3.0, span_m=2.6, line_length_m=1.8,
        name="uav-10kg (class preset, synthesised)"),
    # JPADS 2K-class cargo system (2,000 lb class, e.g. the FireFly): all-up mass nominal
    # for the class, canopy area, span (AR 2.7), lines, speeds and turn estimated; glide
    # ratio 3.5 inside the 3-4 quoted for the class.
    "cargo-900kg": VehicleFigures(
        polar=PolarFigures(airspeed_mps=16.0, sink_rate_mps=4.6, max_yaw_rate_rad_s=0.3),
        mass_kg=900.0, canopy_area_m2=84.0, span_m=15.0, line_length_m=9.0,
        name="cargo-900kg (JPADS 2K-class preset, synthesised)"),
}
"""Preset figures by name."""


def preset_names() -> tuple[str, ...]:
    return tuple(PRESETS)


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
