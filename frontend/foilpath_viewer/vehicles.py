"""The vehicle choice of the Drop tab: the service's presets (``GET /v1/vehicles``) and,
when the loaded scenario gives its vehicle by its figures, that vehicle.

The viewer keeps no copy of the presets or their figures: the dropdown's names, the
figures shown and their sources come from the service.  The choice is the scenario's
``vehicle`` (a preset name, or the file's figures object; docs/contracts.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

CUSTOM = "custom (from the file)"
"""The dropdown's entry for a vehicle the loaded scenario gives by its figures."""
DEFAULT = "reference"
"""The vehicle of a scenario that names none (the service's ``default``)."""


def is_figures(vehicle) -> bool:
    """A scenario ``vehicle`` given by its figures (an object with a ``polar``), not a
    preset name.  Version 1's ``vehicle: {v_ss_mps, ...}`` (the planner's kinematics) is
    not a vehicle flown."""
    return isinstance(vehicle, dict) and isinstance(vehicle.get("polar"), dict)


@dataclass(frozen=True)
class VehicleChoice:
    """The presets as ``GET /v1/vehicles`` lists them, and the loaded file's figures.

    Attributes
    ----------
    presets : dict
        Preset name -> its entry of ``GET /v1/vehicles`` (``figures``, ``derived``,
        ``source``, ``figures_status``, ``vehicle_class``, ``label``).
    default : str
        The vehicle of a scenario that names none.
    file_figures : dict or None
        The loaded scenario's ``vehicle`` object, when it gives one.
    """

    presets: dict = field(default_factory=dict)
    default: str = DEFAULT
    file_figures: dict | None = None

    @classmethod
    def from_json(cls, doc: dict) -> VehicleChoice:
        return cls(presets={v["name"]: v for v in doc.get("vehicles") or ()},
                   default=str(doc.get("default") or DEFAULT))

    def with_file(self, vehicle) -> VehicleChoice:
        """The choice after a scenario file is loaded: its figures, if it gives them."""
        return VehicleChoice(self.presets, self.default,
                             dict(vehicle) if is_figures(vehicle) else None)

    @property
    def options(self) -> tuple[str, ...]:
        """The dropdown's entries: the presets, then :data:`CUSTOM` when the file has
        figures."""
        names = tuple(self.presets) or (self.default,)
        return names + ((CUSTOM,) if self.file_figures is not None else ())

    def label_of(self, vehicle) -> str:
        """The dropdown entry of a drop's ``vehicle`` (None: the default)."""
        if vehicle is None:
            return self.default
        if is_figures(vehicle):
            return CUSTOM
        return str(vehicle)

    def vehicle_of(self, label: str, current=None):
        """The drop's ``vehicle`` for the dropdown entry ``label``: the preset's name, or
        the file's figures for :data:`CUSTOM`.  ``current`` (the drop's vehicle) is kept
        when it already means that entry (a file without a vehicle stays without one)."""
        if self.label_of(current) == label:
            return current
        if label == CUSTOM:
            return None if self.file_figures is None else dict(self.file_figures)
        return label

    def describe(self, vehicle) -> str:
        """Markdown of a drop's vehicle's figures: airspeed, sink rate, L/D, max yaw rate,
        mass, area, wing loading and where the figures come from."""
        label = self.label_of(vehicle)
        if is_figures(vehicle):
            fig, source = vehicle, "the loaded scenario file"
            name = str(vehicle.get("name") or "")
            title = f"**custom**{f' ({name})' if name else ''}"
            status = ""
        else:
            entry = self.presets.get(label)
            if entry is None:
                return (f"**{label}**: not a preset the service lists (the service "
                        "reads a retired preset's name as its figures, docs/vehicle.md "
                        "§6.3)")
            fig, source = entry["figures"], entry.get("source", "")
            title = f"**{label}** ({entry.get('vehicle_class', '')})"
            status = f", figures {entry['figures_status']}" if entry.get(
                "figures_status") else ""
        pol = fig["polar"]
        v, vz = float(pol["airspeed_mps"]), float(pol["sink_rate_mps"])
        m, s = float(fig["mass_kg"]), float(fig["canopy_area_m2"])
        return (f"{title}: airspeed {v:.2f} m/s, sink {vz:.2f} m/s, L/D {v / vz:.2f}, "
                f"max yaw rate {float(pol['max_yaw_rate_rad_s']):.3f} rad/s  \n"
                f"mass {m:g} kg, canopy {s:g} m², wing loading {m / s:.2f} kg/m²  \n"
                f"source: {source}{status}")
