"""The drop an operator sets in the viewer, as the scenario / campaign files it sends.

:class:`DropSettings` holds what the GUI edits (terrain, target, where the flight starts:
the hand-off to terminal guidance or the release point of a whole drop (docs/release.md),
wind, gusts, estimator, seed, the vehicle flown) and keeps every other section of a
loaded scenario file untouched (planner, guidance, wind profile, simulation limits), so
loading a file and
saving it again gives the same file back.  Validation is the service's: these helpers
only build the documents (docs/contracts.md, docs/campaigns.md).  The words the fields
take (gust models, estimator kinds) and the campaign's default dispersions come from the
service (``vocabulary``), never from a copy kept here.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace

from .units import ft_from_m, kt_from_mps
from .vehicles import is_figures

STARTS = ("hand-off", "release")
"""Where a drop's flight starts: the hand-off to terminal guidance (scenario ``handoff``)
or the release point (scenario ``release``: deployment, homing, energy management,
terminal guidance, flare)."""
DEFAULT_AIRCRAFT_SPEED_MPS = 65.0
"""``release.aircraft_speed_mps`` default (docs/release.md)."""
DEFAULT_OPENING_TIME_S = 4.0
"""``release.opening_time_s`` default."""
DEFAULT_RELEASE_ALTITUDE_M = 1500.0
"""A release's altitude above the target's ground when the drop had none (the
``waimea-canyon-release`` sample's)."""
SENSING_SECTIONS = ("estimator", "sensors")
"""Scenario sections that say how the guidance senses the flight (docs/sensing.md): a new
terrain's drop keeps them from the drop before it, as it keeps the wind (the embedded
samples fly simulated sensors and the ``gnss-heading`` estimator, issue 32 §2)."""


@dataclass(frozen=True)
class DropSettings:
    """One drop: positions in the local frame (m), altitude above the target's ground (m),
    headings and wind directions in degrees clockwise from north (wind: where it blows
    **from**)."""

    name: str = "viewer-drop"
    terrain: dict = field(default_factory=lambda: {"builtin": "flat"})
    target_north_m: float = 0.0
    target_east_m: float = 0.0
    handoff_north_m: float = 30.48
    handoff_east_m: float = 106.68
    altitude_m: float = 152.4
    heading_deg: float = 0.0
    wind_speed_mps: float = 3.048
    wind_from_deg: float = 180.0
    gust_model: str = "none"
    gust_intensity: str = "light"
    estimator: str = "true"
    seed: int = 1
    start: str = "hand-off"
    """One of :data:`STARTS`: which of the two start points the scenario file gives."""
    release_north_m: float = 0.0
    release_east_m: float = -3000.0
    release_altitude_m: float = DEFAULT_RELEASE_ALTITUDE_M
    release_heading_deg: float = 90.0
    aircraft_speed_mps: float = DEFAULT_AIRCRAFT_SPEED_MPS
    opening_time_s: float = DEFAULT_OPENING_TIME_S
    description: str = ""
    vehicle: str | dict | None = None
    """The scenario's ``vehicle``: a preset name or its figures (``GET /v1/vehicles``);
    None: the file names none (the reference vehicle)."""
    extra: dict = field(default_factory=dict)
    """The loaded file's other members, kept as they were."""

    def with_changes(self, **kw) -> DropSettings:
        return replace(self, **kw)

    @property
    def from_release(self) -> bool:
        """The flight starts at the release point (a whole drop)."""
        return self.start == "release"

    @property
    def start_north_m(self) -> float:
        return self.release_north_m if self.from_release else self.handoff_north_m

    @property
    def start_east_m(self) -> float:
        return self.release_east_m if self.from_release else self.handoff_east_m

    @property
    def start_altitude_m(self) -> float:
        """The start point's altitude above the target's ground, m."""
        return self.release_altitude_m if self.from_release else self.altitude_m

    @property
    def sensors_on(self) -> bool:
        """The file's ``sensors.enabled``: the guidance reads simulated GNSS, barometer and
        heading sensors (docs/sensing.md); False: the true state."""
        return bool((self.extra.get("sensors") or {}).get("enabled", False))

    @property
    def sensing_label(self) -> str:
        """What the guidance reads, for a person: the estimator and the sensors."""
        return (f"{self.estimator} wind estimator, "
                + ("simulated sensors (GNSS, barometer, heading)" if self.sensors_on else
                   "the true state (no simulated sensors)"))

    def sensing_extra(self) -> dict:
        """The sections of :data:`SENSING_SECTIONS` this drop's file gives (a copy):
        what a drop built afresh (a new terrain's) keeps of this one."""
        return {k: copy.deepcopy(self.extra[k]) for k in SENSING_SECTIONS if k in self.extra}

    @property
    def terrain_label(self) -> str:
        t = self.terrain
        return str(t.get("builtin") or t.get("uploaded") or t.get("file") or "terrain")

    def retitled(self, origin: str) -> DropSettings:
        """This drop with a name and a description that say what it is (after an edit:
        a loaded sample's "wind 3 m/s" text must not travel with a 6 m/s drop).
        ``origin`` names the file it was edited from."""
        name = (f"{self.terrain_label}-{'release-' if self.from_release else ''}"
                f"{self.start_altitude_m:.0f}m-wind-{self.wind_speed_mps:.1f}"
                f"-from-{self.wind_from_deg % 360:03.0f}")
        gusts = ("no gusts" if self.gust_model == "none" else
                 f"{self.gust_model} gusts" + (f" ({self.gust_intensity})"
                                               if self.gust_model == "dryden" else ""))
        if self.from_release:
            start = (f"release {self.release_north_m:.0f} N {self.release_east_m:.0f} E m, "
                     f"{self.release_altitude_m:.0f} m "
                     f"({ft_from_m(self.release_altitude_m):.0f} ft) above the target's "
                     f"ground, aircraft track {self.release_heading_deg:.0f} deg at "
                     f"{self.aircraft_speed_mps:.0f} m/s, opening {self.opening_time_s:g} s")
        else:
            start = (f"hand-off {self.handoff_north_m:.0f} N {self.handoff_east_m:.0f} E m, "
                     f"{self.altitude_m:.0f} m ({ft_from_m(self.altitude_m):.0f} ft) above "
                     f"the target's ground, heading {self.heading_deg:.0f} deg")
        text = (f"Drop set in the viewer on {self.terrain_label}: target "
                f"{self.target_north_m:.0f} N {self.target_east_m:.0f} E m; {start}; wind "
                f"{self.wind_speed_mps:.1f} m/s ({kt_from_mps(self.wind_speed_mps):.1f} kt) "
                f"from {self.wind_from_deg % 360:03.0f} deg, {gusts}; {self.sensing_label}; "
                f"seed {self.seed}"
                + ("" if self.vehicle is None else f"; vehicle {self.vehicle_label}") + "."
                + (f" Edited from '{origin}'." if origin and origin != name else ""))
        return replace(self, name=name, description=text)

    @property
    def vehicle_label(self) -> str:
        """The vehicle's preset name, its figures' name, or "reference"."""
        if self.vehicle is None:
            return "reference"
        if isinstance(self.vehicle, dict):
            return str(self.vehicle.get("name") or "custom figures")
        return str(self.vehicle)

    def to_scenario(self) -> dict:
        """The scenario file of this drop: schema version 2 when it names its vehicle (the
        vehicle flown, docs/contracts.md), else version 1 (read the same way)."""
        doc = copy.deepcopy(self.extra)
        doc["schema_version"] = 1 if self.vehicle is None else 2
        if self.vehicle is not None:
            old = doc.get("vehicle")
            if isinstance(old, dict):
                # version 1's planner kinematics, kept where version 2 spells them
                doc["planner"] = {**(doc.get("planner") or {}), "kinematics": old}
            doc["vehicle"] = copy.deepcopy(self.vehicle)
        doc["name"] = self.name
        if self.description:
            doc["description"] = self.description
        doc["terrain"] = dict(self.terrain)
        doc["target"] = {"north_m": _num(self.target_north_m), "east_m": _num(self.target_east_m)}
        doc.pop("handoff", None)
        doc.pop("release", None)
        if self.from_release:
            doc["release"] = {"north_m": _num(self.release_north_m),
                              "east_m": _num(self.release_east_m),
                              "altitude_m": _num(self.release_altitude_m),
                              "heading_deg": _num(self.release_heading_deg),
                              "aircraft_speed_mps": _num(self.aircraft_speed_mps),
                              "opening_time_s": _num(self.opening_time_s)}
        else:
            doc["handoff"] = {"north_m": _num(self.handoff_north_m),
                              "east_m": _num(self.handoff_east_m),
                              "altitude_m": _num(self.altitude_m),
                              "heading_deg": _num(self.heading_deg)}
        wind = dict(doc.get("wind") or {})
        wind["speed_mps"] = _num(self.wind_speed_mps)
        wind["from_deg"] = _num(self.wind_from_deg)
        gusts = dict(wind.get("gusts") or {})
        if self.gust_model == "none":
            gusts = {"model": "none"}
        else:
            gusts["model"] = self.gust_model
            if self.gust_model == "dryden":
                gusts["intensity"] = self.gust_intensity
        wind["gusts"] = gusts
        doc["wind"] = wind
        est = dict(doc.get("estimator") or {})
        est["kind"] = self.estimator
        doc["estimator"] = est
        sim = dict(doc.get("simulation") or {})
        sim["seed"] = int(self.seed)
        doc["simulation"] = sim
        return doc

    @classmethod
    def from_scenario(cls, doc: dict) -> DropSettings:
        """The drop of a scenario file (defaults of docs/contracts.md for what it leaves
        out); raises ValueError naming the member when a value has the wrong type."""
        if not isinstance(doc, dict):
            raise ValueError("a scenario file must be a JSON object")
        d = copy.deepcopy(doc)
        try:
            target = d.pop("target", None) or {}
            handoff = d.pop("handoff", None)
            release = d.pop("release", None)
            if (handoff is None) == (release is None):
                raise ValueError("scenario file: " + (
                    "missing 'handoff' or 'release'" if handoff is None else
                    "both 'handoff' and 'release'") + ": give exactly one (north_m, "
                    "east_m, altitude_m, heading_deg)")
            wind = d.get("wind") or {}
            gusts = wind.get("gusts") or {}
            est = d.get("estimator") or {}
            sim = d.get("simulation") or {}
            vehicle = d.get("vehicle")
            if isinstance(vehicle, str) or is_figures(vehicle):
                d.pop("vehicle")  # the vehicle flown (version 1's planner kinematics stay)
            else:
                vehicle = None
            tn = _float(target.get("north_m", 0.0), "target.north_m")
            te = _float(target.get("east_m", 0.0), "target.east_m")
            kw = {}
            if release is not None:
                rn = _float(release["north_m"], "release.north_m")
                re_ = _float(release["east_m"], "release.east_m")
                kw = dict(start="release", release_north_m=rn, release_east_m=re_,
                          release_altitude_m=_float(release["altitude_m"],
                                                    "release.altitude_m"),
                          release_heading_deg=_float(release.get("heading_deg", 0.0),
                                                     "release.heading_deg"),
                          aircraft_speed_mps=_float(release.get(
                              "aircraft_speed_mps", DEFAULT_AIRCRAFT_SPEED_MPS),
                              "release.aircraft_speed_mps"),
                          opening_time_s=_float(release.get(
                              "opening_time_s", DEFAULT_OPENING_TIME_S),
                              "release.opening_time_s"))
                # A hand-off to switch to: 250 m from the target toward the release
                # point, at the release guidance's decision altitude (320 m).
                dn, de = rn - tn, re_ - te
                r = math.hypot(dn, de) or 1.0
                kw.update(handoff_north_m=round(tn + 250.0 * dn / r, 2),
                          handoff_east_m=round(te + 250.0 * de / r, 2), altitude_m=320.0,
                          heading_deg=round(math.degrees(math.atan2(-de, -dn)) % 360.0, 1))
            else:
                hn = _float(handoff["north_m"], "handoff.north_m")
                he = _float(handoff["east_m"], "handoff.east_m")
                hdg = _float(handoff.get("heading_deg", 0.0), "handoff.heading_deg")
                # A release to switch to: 3 km back along the hand-off's heading (the
                # waimea-canyon-release sample's distance), flying it.
                back = heading_back(hdg)
                kw = dict(handoff_north_m=hn, handoff_east_m=he,
                          altitude_m=_float(handoff["altitude_m"], "handoff.altitude_m"),
                          heading_deg=hdg, release_heading_deg=hdg,
                          release_north_m=round(tn + 3000.0 * back[0], 2),
                          release_east_m=round(te + 3000.0 * back[1], 2))
            out = cls(
                name=str(d.pop("name", "viewer-drop")),
                description=str(d.pop("description", "")),
                terrain=dict(d.pop("terrain", None) or {"builtin": "flat"}),
                target_north_m=tn, target_east_m=te,
                wind_speed_mps=_float(wind.get("speed_mps", 0.0), "wind.speed_mps"),
                wind_from_deg=_float(wind.get("from_deg", 0.0), "wind.from_deg"),
                gust_model=str(gusts.get("model", "none")),
                gust_intensity=str(gusts.get("intensity", "light")),
                estimator=str(est.get("kind", "true")),
                seed=int(sim.get("seed", 1)), vehicle=vehicle, **kw,
            )
        except KeyError as exc:
            raise ValueError(f"scenario file: missing {exc.args[0]!r} "
                             "(handoff and release need north_m, east_m, altitude_m)") from exc
        except (TypeError, AttributeError) as exc:
            raise ValueError(f"scenario file: wrong structure ({exc})") from exc
        d.pop("schema_version", None)
        return replace(out, extra=d)


def heading_back(heading_deg: float) -> tuple[float, float]:
    """Unit ``(north, east)`` vector pointing back along a heading (deg), i.e. from
    where a vehicle flying it came."""
    a = math.radians(heading_deg)
    return (-math.cos(a), -math.sin(a))


def _num(v: float) -> float | int:
    v = float(v)
    return int(v) if v.is_integer() and abs(v) < 1e15 else round(v, 6)


def _float(v, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{name}: must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite")
    return v


@dataclass(frozen=True)
class Dispersions:
    """What a viewer campaign scatters about the current drop (docs/campaigns.md).

    Attributes
    ----------
    handoff_radius_m : float
        > 0: hand-off drawn uniformly in a disc of this radius about the **target**
        (the campaign file's only position dispersions are about the target, the
        downwind point or north); 0 keeps the drop's hand-off position.
    altitude_spread_m : float
        Hand-off altitude uniform in ``altitude ± spread`` (m).
    heading_spread_deg : float
        > 0: heading = bearing to the target ± spread (deg); 0 keeps the drop's heading.
    wind_from_spread_deg, wind_speed_spread_mps : float
        Wind direction and speed uniform about the drop's (deg, m/s; speed clipped at 0).
    """

    handoff_radius_m: float = 0.0
    altitude_spread_m: float = 0.0
    heading_spread_deg: float = 0.0
    wind_from_spread_deg: float = 0.0
    wind_speed_spread_mps: float = 0.0

    @classmethod
    def from_service(cls, doc: dict | None) -> Dispersions:
        """The form's starting values from the service's default campaign ``dispersions``
        object (``GET /v1/vocabulary``): a disc radius, the half-widths of the altitude,
        wind-direction and wind-speed ranges, the heading spread; what it leaves out is 0
        (no dispersion)."""
        doc = doc or {}
        h, w = doc.get("handoff") or {}, doc.get("wind") or {}
        region = h.get("region") or {}

        def half(u) -> float:
            return 0.5 * (float(u["max"]) - float(u["min"])) if isinstance(u, dict) else 0.0

        return cls(float(region.get("radius_m", 0.0)) if region.get("shape") == "disc" else 0.0,
                   half(h.get("altitude_m")), float(h.get("heading_spread_deg") or 0.0),
                   half(w.get("from_deg")), half(w.get("speed_mps")))


def campaign_from_drop(drop: DropSettings, runs: int, seed: int,
                       disp: Dispersions | None = None, name: str | None = None) -> dict:
    """A campaign file flying ``runs`` scattered copies of the drop.  A drop from a
    release point scatters the release (``dispersions.release``: the disc about the base
    release point, its altitude, the exit heading) instead of the hand-off."""
    disp = disp or Dispersions()
    handoff: dict = {}
    if disp.handoff_radius_m > 0:
        handoff["region"] = {"shape": "disc", "radius_m": _num(disp.handoff_radius_m)}
        if not drop.from_release:
            handoff["relative_to"] = "target"
    if disp.altitude_spread_m > 0:
        alt = drop.start_altitude_m
        lo = max(1.0, alt - disp.altitude_spread_m)
        handoff["altitude_m"] = {"min": _num(lo), "max": _num(alt + disp.altitude_spread_m)}
    if disp.heading_spread_deg > 0:
        handoff["heading_spread_deg"] = _num(disp.heading_spread_deg)
    wind: dict = {}
    if disp.wind_from_spread_deg > 0:
        wind["from_deg"] = {"min": _num(drop.wind_from_deg - disp.wind_from_spread_deg),
                            "max": _num(drop.wind_from_deg + disp.wind_from_spread_deg)}
    if disp.wind_speed_spread_mps > 0:
        wind["speed_mps"] = {"min": _num(max(0.0, drop.wind_speed_mps
                                              - disp.wind_speed_spread_mps)),
                             "max": _num(drop.wind_speed_mps + disp.wind_speed_spread_mps)}
    dispersions: dict = {}
    if handoff:
        dispersions["release" if drop.from_release else "handoff"] = handoff
    if wind:
        dispersions["wind"] = wind
    return {"schema_version": 1, "name": name or f"{drop.name}-campaign",
            "base": drop.to_scenario(), "runs": int(runs), "seed": int(seed),
            "dispersions": dispersions}
