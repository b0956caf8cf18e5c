"""Per-run draws of a campaign: :func:`make_run_scenario` (campaign, k) → Scenario.

Random streams
--------------
Run k owns ``SeedSequence(campaign.seed, spawn_key=(k,))`` — the same sequence as
``SeedSequence(campaign.seed).spawn(campaign.runs)[k]`` — so its draws depend on its index
only, never on which runs were flown before it or where.  Its two children are

* ``spawn_key (k, 0)``: the dispersion draws, split once more into one stream per
  quantity (``STREAMS``: key ``(k, 0, j)``), so enabling or changing one dispersion never
  changes the values drawn for another;
* ``spawn_key (k, 1)``: the run scenario's ``simulation.seed`` (first 64-bit word of its
  state, shifted right by one bit to fit the scenario's range), from which the simulator
  spawns the gust and estimator generators.

Order of the draws, per stream: ``wind`` (direction, then speed), ``vehicle`` (three
normals: V_ss, V_z, k_yr), ``altitude``, ``position`` (per try: position, then heading),
``estimator`` (its settings given as ranges, in their declared order: the noise fraction),
``sensing`` (the sensor settings given as ranges, GNSS, barometer then heading fields in
their declared order; then the flare height and brake), ``settings`` (the
``dispersions.guidance`` then ``dispersions.planner`` settings given as ranges, in their
declared order), ``plant`` (the ``dispersions.plant`` settings given as ranges, in their
declared order: mass, then the polar), ``release`` (a base from a release point:
altitude, position, exit heading; then the ``release_guidance`` settings given as
ranges), ``forecast`` (the ``forecast_error`` settings given as ranges, in their declared
order).  A fixed value draws nothing.  Streams are only ever appended (``sensing``, then
``settings``, ``plant``, ``release`` and ``forecast``), so the earlier streams' draws are
the same with or without the later ones.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import fields

import numpy as np

from ..declare import settings_of
from ..environment.sensors import BaroConfig, GnssConfig, HeadingConfig
from ..environment.terrain import Heightfield
from ..guidance.fallback import altitude_margin
from ..guidance.plan import GuidanceState, PlannerConfig
from ..scenario import (
    Scenario,
    estimator_settings,
    kinematics_of,
    mean_wind_of,
    parse_scenario,
    planner_config_of,
)
from ..sim.release import ForecastError, ReleaseSettings
from ..sim.settings import FlareSettings, flat_settings
from ..units import wrap_deg
from ..vehicle.parameters import KinematicParams
from ..vehicle.presets import PRESETS
from ..vehicle.synthesis import PolarFigures, VehicleFigures
from .spec import Campaign, DiscRegion, RectangleRegion, SquareRegion, Uniform

STREAMS = ("wind", "vehicle", "altitude", "position", "estimator", "sensing", "settings",
           "plant", "release", "forecast")
"""Named per-run dispersion streams, in spawn order."""


class DispersionError(ValueError):
    """A run's draws could not satisfy the campaign's filters."""


def run_seed_sequence(master_seed: int, k: int) -> np.random.SeedSequence:
    """Seed sequence of run ``k``: ``SeedSequence(master_seed).spawn(n)[k]`` for any n > k."""
    if k < 0:
        raise ValueError(f"run index must be >= 0, got {k}")
    return np.random.SeedSequence(master_seed, spawn_key=(k,))


def run_generators(master_seed: int, k: int) -> dict[str, np.random.Generator]:
    """One generator per dispersion quantity of run ``k`` (names in ``STREAMS``)."""
    draws = run_seed_sequence(master_seed, k).spawn(2)[0]
    return {name: np.random.default_rng(ss) for name, ss in zip(STREAMS, draws.spawn(len(STREAMS)))}


def simulation_seed(master_seed: int, k: int) -> int:
    """``simulation.seed`` of run ``k`` (0 ≤ seed < 2**63)."""
    sim = run_seed_sequence(master_seed, k).spawn(2)[1]
    return int(sim.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def sample_region(region, target_ne, rng: np.random.Generator) -> tuple[float, float]:
    """One point (north_m, east_m) uniform in ``region`` about ``target_ne``."""
    tn, te = float(target_ne[0]), float(target_ne[1])
    if isinstance(region, SquareRegion):
        h = region.half_side_m
        dn, de = rng.uniform(-h, h, 2)
        return tn + float(dn), te + float(de)
    if isinstance(region, RectangleRegion):
        a = float(rng.uniform(-region.half_length_m, region.half_length_m))
        b = float(rng.uniform(-region.half_width_m, region.half_width_m))
        th = math.radians(region.orientation_deg)
        return (tn + a * math.cos(th) - b * math.sin(th), te + a * math.sin(th) + b * math.cos(th))
    if isinstance(region, DiscRegion):
        r = math.sqrt(float(rng.uniform(region.min_radius_m ** 2, region.radius_m ** 2)))
        phi = float(rng.uniform(0.0, 2.0 * math.pi))
        return tn + r * math.cos(phi), te + r * math.sin(phi)
    raise TypeError(f"unknown region {type(region).__name__}")


@functools.lru_cache(maxsize=8)
def _terrain(spec_json: str, target_n: float, target_e: float) -> Heightfield:
    """Terrain of a scenario relative to the target's ground (cached per process)."""
    spec = json.loads(spec_json)
    if spec.get("builtin") == "flat":
        return Heightfield.flat()
    from ..io.terrains import load_terrain
    hf = load_terrain(spec)
    return hf.relative_to(float(hf.height(target_n, target_e)))


def run_terrain(sc: Scenario) -> Heightfield:
    """Terrain of ``sc`` relative to its target's ground level, m."""
    return _terrain(json.dumps(sc.terrain.model_dump(exclude_none=True), sort_keys=True),
                    sc.target.north_m, sc.target.east_m)


def _vehicle(campaign: Campaign, rng: np.random.Generator) -> KinematicParams | None:
    vd = campaign.dispersions.vehicle
    if vd is None:
        return None
    nominal = kinematics_of(campaign.base)
    z = np.clip(rng.standard_normal(3), -vd.truncate_sigma, vd.truncate_sigma)
    vals = {f.name: getattr(nominal, f.name) for f in fields(nominal)}
    vals["v_ss_mps"] *= 1.0 + vd.v_ss_rel_sigma * float(z[0])
    vals["v_z_mps"] *= 1.0 + vd.v_z_rel_sigma * float(z[1])
    vals["k_yr_m_per_rad"] = max(vals["k_yr_m_per_rad"] * (1.0 + vd.k_yr_rel_sigma * float(z[2])),
                                 0.0)
    return KinematicParams(**vals)


def _values(block, settings, rng: np.random.Generator) -> dict:
    """The values a dispersion block gives, in the settings' declared order: a range is
    drawn (a fixed one draws nothing), a single value kept, an absent one (None) left
    out."""
    out = {}
    for st in settings:
        v = getattr(block, st.name, None)  # a setting the block refuses is no field
        if isinstance(v, Uniform):
            out[st.name] = v.draw(rng)
        elif v is not None:
            out[st.name] = v
    return out


def _reference_heading(relative_to: str, n: float, e: float, target, wind_ne) -> float:
    if relative_to == "target":
        return math.atan2(target[1] - e, target[0] - n)
    if relative_to == "downwind":
        return math.atan2(wind_ne[1], wind_ne[0]) if math.hypot(*wind_ne) > 1e-9 else 0.0
    return 0.0


def make_run_scenario(campaign: Campaign, k: int, guidance: str | None = None) -> Scenario:
    """The scenario of run ``k`` of ``campaign`` (draws as in the module docstring).

    Parameters
    ----------
    campaign : Campaign
    k : int
        Run index, 0 ≤ k (runs beyond ``campaign.runs`` are defined too).
    guidance : {"bezier", "baseline"}, optional
        Overrides the campaign's method; the draws do not depend on it, so both methods
        fly the same hand-offs and winds.

    Returns
    -------
    Scenario
        Named ``"<campaign>#<k>"``, with the drawn hand-off, wind, estimator and planner
        model and its own ``simulation.seed``.

    Raises
    ------
    DispersionError
        The hand-off filters rejected ``max_tries`` draws in a row.
    """
    base = campaign.base
    d = campaign.dispersions
    gens = run_generators(campaign.seed, k)
    doc = base.to_json()
    doc["name"] = f"{campaign.name}#{k}"[:200]
    doc["guidance"]["method"] = guidance or campaign.method
    doc["guidance"]["profile"] = campaign.guidance_profile
    doc["simulation"]["seed"] = simulation_seed(campaign.seed, k)

    # wind: direction, then speed (stream "wind")
    wd, rng = d.wind, gens["wind"]
    if wd.from_deg is not None:
        doc["wind"]["from_deg"] = wrap_deg(wd.from_deg.draw(rng))
    if wd.speed_mps is not None:
        doc["wind"]["speed_mps"] = wd.speed_mps.draw(rng)
    elif wd.speed_fraction_of_airspeed is not None:
        doc["wind"]["speed_mps"] = (wd.speed_fraction_of_airspeed.draw(rng)
                                    * kinematics_of(base).v_ss_mps)
    if wd.gusts is not None:
        doc["wind"]["gusts"] = wd.gusts.model_dump(mode="json")

    # planner model scatter (stream "vehicle")
    kin = _vehicle(campaign, gens["vehicle"])
    if kin is not None:
        doc["planner"]["kinematics"] = {f.name: getattr(kin, f.name) for f in fields(kin)}
    else:
        kin = kinematics_of(base)

    # estimator (stream "estimator"): the block replaces the base's
    if d.estimator is not None:
        doc["estimator"] = {"kind": d.estimator.kind,
                            **_values(d.estimator, estimator_settings(), gens["estimator"])}

    # sensors, then the flare (stream "sensing")
    rng = gens["sensing"]
    if d.sensors is not None:
        sens = doc.setdefault("sensors", {})
        sens["enabled"] = d.sensors.enabled
        for block, dc in (("gnss", GnssConfig), ("baro", BaroConfig),
                          ("heading", HeadingConfig)):
            drawn = _values(getattr(d.sensors, block), settings_of(dc), rng)
            if drawn:
                sens.setdefault(block, {}).update(drawn)
    if d.flare is not None:
        drawn = _values(d.flare, settings_of(FlareSettings), rng)
        doc["guidance"].update({f"flare_{k}": v for k, v in drawn.items()})

    # any other dispersable guidance, then planner setting (stream "settings")
    for block, settings in (("guidance", flat_settings()), ("planner", None)):
        sub = getattr(d, block)
        if sub is not None:
            names = (settings_of(PlannerConfig) if settings is None
                     else [dataclasses.replace(st, name=n) for n, st in settings])
            doc[block].update(_values(sub, names, gens["settings"]))

    # the vehicle flown (stream "plant"): a preset base becomes its figures
    if d.plant is not None:
        drawn = _values(d.plant, (*settings_of(VehicleFigures), *settings_of(PolarFigures)),
                        gens["plant"])
        if drawn:
            v = doc["vehicle"]
            if isinstance(v, str):
                fig = PRESETS[v]
                v = {**fig.to_json(), "name": fig.name}
            doc["vehicle"] = {**v, "flown": {**(v.get("flown") or {}), **drawn}}

    if base.release is not None:
        _release(doc, campaign, gens)
        return parse_scenario(doc, doc["name"])

    # hand-off: altitude (stream "altitude"), then position and heading (stream "position")
    hd = d.handoff
    alt = hd.altitude_m.draw(gens["altitude"]) if hd.altitude_m is not None \
        else base.handoff.altitude_m
    doc["handoff"]["altitude_m"] = alt
    partial = parse_scenario(doc, doc["name"])  # validated wind, for the filters
    n, e, heading_deg = _handoff(campaign, partial, kin, alt, gens["position"])
    doc["handoff"].update(north_m=n, east_m=e, heading_deg=heading_deg)
    return parse_scenario(doc, doc["name"])


def _release(doc: dict, campaign: Campaign, gens: dict) -> None:
    """A base from a release point: the release altitude, position (about the base
    release point) and exit heading, then the release guidance settings (stream
    ``release``); the forecast error (stream ``forecast``)."""
    d, base = campaign.dispersions, campaign.base.release
    rel, rng = doc["release"], gens["release"]
    rd = d.release
    if rd is not None:
        if rd.altitude_m is not None:
            rel["altitude_m"] = rd.altitude_m.draw(rng)
        if rd.region is not None:
            rel["north_m"], rel["east_m"] = sample_region(rd.region, (base.north_m,
                                                                      base.east_m), rng)
        if rd.heading_spread_deg is not None:
            rel["heading_deg"] = wrap_deg(base.heading_deg + float(
                rng.uniform(-rd.heading_spread_deg, rd.heading_spread_deg)))
    if d.release_guidance is not None:
        doc["release_guidance"].update(_values(d.release_guidance,
                                               settings_of(ReleaseSettings), rng))
    if d.forecast_error is not None:
        doc["forecast_error"].update(_values(d.forecast_error, settings_of(ForecastError),
                                             gens["forecast"]))


def _handoff(campaign: Campaign, sc: Scenario, kin: KinematicParams, alt: float,
             rng: np.random.Generator) -> tuple[float, float, float]:
    """Hand-off position (m) and heading (deg), redrawn until the filters pass."""
    hd = campaign.dispersions.handoff
    base = campaign.base.handoff
    target = (sc.target.north_m, sc.target.east_m)
    w_ne = mean_wind_of(sc).at(alt)
    terrain = run_terrain(sc) if hd.min_terrain_clearance_m is not None else None
    hw = planner_config_of(sc).high_wind_factor
    if hd.region is None and hd.heading_spread_deg is None:
        tries = 1  # nothing is drawn: the base hand-off, checked once
    else:
        tries = hd.max_tries
    for _ in range(tries):
        if hd.region is not None:
            n, e = sample_region(hd.region, target, rng)
        else:
            n, e = base.north_m, base.east_m
        if hd.heading_spread_deg is not None:
            ref = _reference_heading(hd.relative_to, n, e, target, w_ne)
            psi = ref + math.radians(hd.heading_offset_deg + float(
                rng.uniform(-hd.heading_spread_deg, hd.heading_spread_deg)))
        else:
            psi = math.radians(base.heading_deg)
        if terrain is not None:
            ground = float(terrain.height(n, e))
            if not (math.isfinite(ground) and alt - ground >= hd.min_terrain_clearance_m):
                continue
        if hd.positive_margin_only:
            st = GuidanceState(n, e, alt, psi)
            if not altitude_margin(st, target, w_ne, kin, high_wind_factor=hw) > 0.0:
                continue
        return n, e, wrap_deg(math.degrees(psi))
    what = []
    if hd.positive_margin_only:
        what.append("positive altitude margin (Eq. 12)")
    if terrain is not None:
        what.append(f"{hd.min_terrain_clearance_m:g} m above the terrain")
    raise DispersionError(f"dispersions.handoff: no hand-off with {' and '.join(what)} in "
                          f"{tries} draws (altitude {alt:.1f} m, wind {math.hypot(*w_ne):.2f} m/s)")
