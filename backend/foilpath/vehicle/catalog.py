"""Vehicles by figures or name, synthesised and identified once (docs/vehicle.md §6.4).

:func:`vehicle_of` gives the plant (``SixDofParams``) and :func:`fit_of` the planner's and
MPC's parameters (``VehicleFit``) of a vehicle named by a preset or given by its figures.
Both are cached, keyed by a SHA-256 hash of the vehicle (its figures or its parameter
set, its name left out) and of the source of the modules that compute them (so a code
change invalidates the cache): in process (LRU) and on disk, one JSON file per result under
:func:`cache_dir`.  A campaign therefore synthesises and identifies its vehicle once,
and its worker processes read the result from disk.

``"reference"`` (and ``REFERENCE_VEHICLE``) maps to the shipped ``REFERENCE_VEHICLE`` and
``REFERENCE_FIT`` without any computation: scenarios without a vehicle fly exactly as
before.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import time
from dataclasses import fields, replace
from pathlib import Path

from .apparent_mass import ApparentMass
from .parameters import KinematicParams, TurnDynamics
from .presets import preset
from .reference import REFERENCE_FIT, REFERENCE_VEHICLE, SixDofParams, VehicleFit
from .synthesis import REFERENCE_FIGURES, VehicleFigures, synthesise, time_scale, with_mass

__all__ = ["cache_dir", "fit_of", "flown_vehicle", "identification_seconds", "is_reference",
           "vehicle_of"]

IDENTIFY_DT_S = 0.02
"""Step of the identification flights, s (as ``REFERENCE_FIT``)."""

_SOURCES = ("sixdof.py", "reference.py", "synthesis.py", "identify.py", "apparent_mass.py",
            "parameters.py", "catalog.py")


@functools.cache
def _code_hash() -> str:
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path | None:
    """Where results are kept: ``$FOILPATH_CACHE_DIR``, else ``$NUMBA_CACHE_DIR/foilpath``,
    else ``~/.cache/foilpath``; None (no disk cache) if ``FOILPATH_CACHE_DIR`` is set
    empty."""
    env = os.environ.get("FOILPATH_CACHE_DIR")
    if env is not None:
        return Path(env) if env else None
    numba = os.environ.get("NUMBA_CACHE_DIR")
    if numba:
        return Path(numba) / "foilpath"
    return Path.home() / ".cache" / "foilpath"


def _key(kind: str, payload: dict) -> str:
    text = json.dumps({"kind": kind, "code": _code_hash(), **payload}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _disk_get(kind: str, key: str) -> dict | None:
    d = cache_dir()
    if d is None:
        return None
    try:
        return json.loads((d / f"{kind}-{key}.json").read_text())
    except (OSError, ValueError):
        return None


def _disk_put(kind: str, key: str, doc: dict) -> None:
    d = cache_dir()
    if d is None:
        return
    try:
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / f".{kind}-{key}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(doc, sort_keys=True))
        os.replace(tmp, d / f"{kind}-{key}.json")
    except OSError:
        pass  # a read-only cache is no error: the result is recomputed next time


# --- (de)serialisation, exact (JSON floats round-trip) ------------------------------
def params_to_doc(p: SixDofParams) -> dict:
    out = {}
    for f in fields(p):
        v = getattr(p, f.name)
        if isinstance(v, ApparentMass):
            v = {g.name: getattr(v, g.name) for g in fields(v)}
        elif isinstance(v, tuple):
            v = list(v)
        out[f.name] = v
    return out


def params_from_doc(d: dict) -> SixDofParams:
    d = dict(d)
    d["inertia_kgm2"] = tuple(d["inertia_kgm2"])
    d["apparent_mass"] = ApparentMass(**d["apparent_mass"])
    return SixDofParams(**d)


def fit_to_doc(f: VehicleFit) -> dict:
    k = f.kinematic
    return {"kinematic": {g.name: (list(getattr(k, g.name)) if g.name == "turn_polar"
                                   else getattr(k, g.name)) for g in fields(k)},
            "tau_t_s": f.tau_t_s, "turn_gain_rad_s": f.turn_gain_rad_s,
            "turn_discretisation": f.turn_discretisation,
            "turn_dynamics": (None if f.turn_dynamics is None
                              else {g.name: getattr(f.turn_dynamics, g.name)
                                    for g in fields(f.turn_dynamics)})}


def fit_from_doc(d: dict) -> VehicleFit:
    kin = dict(d["kinematic"])
    kin["turn_polar"] = tuple(kin["turn_polar"])
    td = d.get("turn_dynamics")
    return VehicleFit(kinematic=KinematicParams(**kin), tau_t_s=d["tau_t_s"],
                      turn_gain_rad_s=d["turn_gain_rad_s"],
                      turn_discretisation=d.get("turn_discretisation", "euler"),
                      turn_dynamics=None if td is None else TurnDynamics(**td))


# --- the plant ------------------------------------------------------------------------
def figures_of(spec: str | VehicleFigures) -> VehicleFigures:
    return preset(spec) if isinstance(spec, str) else spec


@functools.lru_cache(maxsize=64)
def _synthesised(fig: VehicleFigures) -> SixDofParams:
    key = _key("synthesis", {"figures": fig.to_json()})  # the name is no part of the key
    doc = _disk_get("synthesis", key)
    name = fig.name or "synthesised"
    if doc is not None:
        return replace(params_from_doc(doc), name=name)
    p = synthesise(fig)
    _disk_put("synthesis", key, params_to_doc(p))
    return replace(p, name=name)


def vehicle_of(spec: str | VehicleFigures) -> SixDofParams:
    """The plant of a preset name or of figures (synthesised once, cached).

    ``"reference"`` is ``REFERENCE_VEHICLE`` itself.
    """
    if is_reference(spec):
        return REFERENCE_VEHICLE
    return _synthesised(figures_of(spec))


def is_reference(spec: str | VehicleFigures) -> bool:
    """``"reference"``, or the reference's own figures (whatever their name)."""
    if isinstance(spec, str):
        return spec == "reference"
    return replace(spec, name=REFERENCE_FIGURES.name) == REFERENCE_FIGURES


def flown_vehicle(spec: str | VehicleFigures, mass_kg: float | None = None,
                  polar: dict | None = None) -> SixDofParams:
    """The plant actually flown when it differs from its figures (a campaign's
    ``dispersions.plant``): the polar overrides re-synthesise the canopy (cached), then
    ``mass_kg`` changes the payload weight without re-tuning
    (:func:`~foilpath.vehicle.synthesis.with_mass`)."""
    fig = figures_of(spec)
    if polar:
        p = _synthesised(replace(fig, polar=replace(fig.polar, **polar)))
    else:
        p = vehicle_of(spec)
    return p if mass_kg is None else with_mass(p, float(mass_kg))


# --- its identified parameters ------------------------------------------------------
_SECONDS: dict = {}


@functools.lru_cache(maxsize=64)
def fit_of(p: SixDofParams) -> VehicleFit:
    """Planner + MPC parameters identified from the plant ``p`` (``identify.identify`` at
    dt = 0.02 s, flights × ``time_scale(p)``), in the form of ``REFERENCE_FIT`` (Eq. 16,
    Euler step; the third-order model is in the cached summary only), cached.

    ``REFERENCE_VEHICLE`` gives ``REFERENCE_FIT`` itself.
    """
    if p == REFERENCE_VEHICLE:
        return REFERENCE_FIT
    key = _key("fit", {"vehicle": {**params_to_doc(p), "name": ""}, "dt_s": IDENTIFY_DT_S})
    doc = _disk_get("fit", key)
    if doc is not None:
        _SECONDS[p] = doc.get("seconds", math.nan)
        return fit_from_doc(doc["fit"])
    from .identify import identify  # imports reference.REFERENCE_FIT: keep it lazy

    t0 = time.perf_counter()
    res = identify(p, dt=IDENTIFY_DT_S, time_scale=time_scale(p))
    fit = res.fit  # Eq. 16 with the Euler step, as REFERENCE_FIT
    seconds = time.perf_counter() - t0
    _SECONDS[p] = seconds
    _disk_put("fit", key, {"fit": fit_to_doc(fit), "seconds": seconds,
                           "summary": res.summary()})
    return fit


def identification_seconds(p: SixDofParams) -> float:
    """Wall time the identification of ``p`` took when it was computed (NaN if it came
    from a cache written without it, 0 for the reference)."""
    if p == REFERENCE_VEHICLE:
        return 0.0
    fit_of(p)
    return _SECONDS.get(p, math.nan)
