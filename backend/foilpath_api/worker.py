"""Worker processes: plans, simulations and DEM parsing off the server's event loop.

A worker reads one request at a time from its pipe and writes one reply.  Both are bytes
(JSON), never pickles: the request is ``{"task": ..., ...}``; the reply starts with one
byte, ``R`` (the result JSON follows), ``E`` (a validation problem:
``{"errors": [[loc, msg], ...], "type": ...}``) or ``X`` (an unexpected failure, text).
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import traceback
from collections import OrderedDict

READY = b"ready"
_TERRAINS: OrderedDict = OrderedDict()
_TERRAIN_CACHE = 4


def finite_json(doc) -> bytes:
    """JSON bytes of ``doc`` with NaN/inf written as ``null`` (RFC 8259 has no NaN)."""
    try:
        return json.dumps(doc, allow_nan=False, separators=(",", ":")).encode()
    except ValueError:
        return json.dumps(_finite(doc), allow_nan=False, separators=(",", ":")).encode()


def _finite(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def _terrain(spec: dict):
    """Heightfield of a core terrain spec, cached (uploads are parsed NPZ files)."""
    from foilpath.io.dem import load_npz
    from foilpath.io.terrains import load_builtin

    if "builtin" in spec:
        return load_builtin(spec["builtin"])
    path = spec["file"]
    hf = _TERRAINS.get(path)
    if hf is None:
        hf = load_npz(path)
        _TERRAINS[path] = hf
        while len(_TERRAINS) > _TERRAIN_CACHE:
            _TERRAINS.popitem(last=False)
    else:
        _TERRAINS.move_to_end(path)
    return hf


def _setup(doc: dict):
    from foilpath.scenario import build, parse_scenario

    sc = parse_scenario(doc["scenario"])
    hf = _terrain(doc["scenario"]["terrain"])
    return build(sc, terrain=hf), hf


def _datum(hf) -> str:
    return hf.datum


def task_plan(doc: dict) -> dict:
    """The plan the flight starts on (``foilpath.sim.closed_loop.initial_plan``); with
    ``doc["raw"]`` also the planner's answer alone as ``raw_plan``."""
    from foilpath.guidance.planner import plan
    from foilpath.sim.closed_loop import initial_plan

    setup, hf = _setup(doc)
    out = initial_plan(setup).to_json()
    if doc.get("raw"):
        out["raw_plan"] = plan(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics,
                               setup.planner, setup.terrain).to_json()
    out["target_ground_elevation_m"] = setup.target_ground_elevation_m
    out["height_datum"] = _datum(hf)
    return out


def task_simulate(doc: dict) -> dict | bytes:
    """The simulation result with the service's fields (docs/api.md, "Simulate").  With
    ``doc["stored"]`` (``{"id", "terrain"}``) the reply is framed: one line of JSON facts
    the server stores beside the document (``created``, ``miss_distance_m``), a newline,
    then the stored document: ``id``, ``created``, ``terrain``, the core's result, then
    ``target``, ``target_ground_elevation_m``, ``height_datum``."""
    from foilpath.sim.closed_loop import simulate

    setup, hf = _setup(doc)
    r = simulate(setup)
    result = r.to_json(with_histories=bool(doc.get("histories", True)))
    stored = doc.get("stored")
    out = {} if stored is None else {"id": stored["id"], "created": _now(),
                                     "terrain": stored["terrain"]}
    out.update(result)
    out["target"] = {"north_m": float(setup.target_ne[0]), "east_m": float(setup.target_ne[1])}
    out["target_ground_elevation_m"] = setup.target_ground_elevation_m
    out["height_datum"] = _datum(hf)
    if stored is None:
        return out
    miss = out.get("miss_distance_m")
    facts = {"created": out["created"],
             "miss_distance_m": miss if isinstance(miss, float) and math.isfinite(miss)
             else None}
    return finite_json(facts) + b"\n" + finite_json(out)


def task_build(doc: dict) -> dict:
    """Build the scenario as a job will (terrain loaded, terrain-aware checks); ``{}``."""
    _setup(doc)
    return {}


def _now() -> str:
    from .store import now

    return now()


def task_terrain(doc: dict) -> dict:
    """Parse an uploaded DEM (``load_dem`` with its size limits) and save the grid NPZ."""
    from foilpath.io.dem import load_dem, save_npz
    from foilpath.io.files import atomic_path

    hf = load_dem(doc["path"], **doc.get("options", {}))
    with atomic_path(doc["out"]) as tmp:
        save_npz(hf, tmp)
    return terrain_summary(hf)


def terrain_summary(hf) -> dict:
    """Grid facts of a heightfield (the metadata of docs/api.md, "Terrains"), with its
    voids, water and the warnings about them (:func:`surface_facts`)."""
    import numpy as np

    b = hf.bounds
    h = hf.heights_m
    return {"name": hf.name, "datum": hf.datum, "shape": [int(hf.shape[0]), int(hf.shape[1])],
            "spacing_m": {"north_m": float(hf.dn_m), "east_m": float(hf.de_m)},
            "origin_m": {"north_m": float(hf.north0_m), "east_m": float(hf.east0_m)},
            "bounds_m": {"north_min_m": b.north_min_m, "north_max_m": b.north_max_m,
                         "east_min_m": b.east_min_m, "east_max_m": b.east_max_m},
            "height_range_m": {"min": float(np.min(h)), "max": float(np.max(h))},
            "georef": _finite(json.loads(json.dumps(hf.georef, default=str))),
            **surface_facts(hf)}


SEA_LEVEL_M = 0.0
"""Heights at or below this (m, in the terrain's datum) count as water: the sea of an
SRTM/DTED tile is 0 m (the viewer's ``land_check`` uses the same rule)."""

RELATIVE_DATUM = "target ground"
"""The datum of heights that are not about sea level (the ``flat`` built-in): no water."""


def surface_facts(hf) -> dict:
    """Voids filled at load and water of a heightfield, and warnings naming them.

    Returns
    -------
    dict
        ``voids``: ``{"samples", "source_samples", "fraction", "fill"}`` from the
        ``georef`` that :func:`foilpath.io.dem.load_dem` records (source samples that were
        no-data, e.g. SRTM's -32768, filled by Laplace interpolation), or None when the
        grid does not say (an NPZ made otherwise); ``water``: ``{"nodes", "fraction",
        "sea_level_m"}``, the grid nodes at or below :data:`SEA_LEVEL_M` in the terrain's
        datum, or None for heights not about sea level (:data:`RELATIVE_DATUM`);
        ``warnings``: one sentence for each of them that is not zero.
    """
    import numpy as np

    g = hf.georef or {}
    warnings = []
    voids = None
    n_void = g.get("void_samples")
    win = g.get("source_window") or {}
    if isinstance(n_void, int) and win.get("rows") and win.get("cols"):
        total = int(win["rows"]) * int(win["cols"])
        voids = {"samples": n_void, "source_samples": total,
                 "fraction": n_void / total, "fill": g.get("void_fill", "none")}
        if n_void:
            warnings.append(f"voids: {n_void} of the {total} source samples "
                            f"({100 * n_void / total:.3g} %) had no data (e.g. SRTM's "
                            "-32768) and were filled by interpolation from the valid "
                            "samples around them; heights there are estimates")
    water = None
    if hf.datum != RELATIVE_DATUM:
        h = hf.heights_m
        n = int(np.count_nonzero(h <= SEA_LEVEL_M))
        water = {"nodes": n, "fraction": n / h.size, "sea_level_m": SEA_LEVEL_M}
        if n:
            warnings.append(f"water: {n} of the {h.size} grid nodes ({100 * n / h.size:.3g} "
                            f"%) are at or below sea level ({SEA_LEVEL_M:g} m in {hf.datum}), "
                            "likely sea or lake: keep the target and the landing on land")
    return {"voids": voids, "water": water, "warnings": warnings}


TASKS = {"plan": task_plan, "simulate": task_simulate, "terrain": task_terrain,
         "build": task_build}


def handle(msg: bytes) -> bytes:
    """One request → one reply (module docstring)."""
    from foilpath.scenario import ScenarioError

    doc: dict = {}
    try:
        doc = json.loads(msg)
        out = TASKS[doc["task"]](doc)
        return b"R" + (out if isinstance(out, bytes) else finite_json(out))
    except ScenarioError as exc:
        return b"E" + json.dumps({"errors": exc.errors, "type": "scenario"}).encode()
    except (ValueError, OSError, ArithmeticError) as exc:
        if doc.get("task") == "terrain" and not isinstance(exc, ArithmeticError):
            msg = _without_paths(str(exc), doc)
            return b"E" + json.dumps({"errors": [["file", msg]], "type": "dem"}).encode()
        if isinstance(exc, ValueError | ArithmeticError):
            # the core refused a combination its scenario validation let through (e.g.
            # guidance.mpc_horizon_s shorter than one simulation step), or failed on one
            # (a division by zero from a subnormal estimator.window_s): bad input, a 422;
            # the traceback is logged, as the core should refuse such input itself
            task = doc.get("task")
            sys.stderr.write(f"foilpath worker: {task} refused by the core: {exc!r}\n"
                             + ("" if isinstance(exc, ValueError) else traceback.format_exc()))
            who = "core" if task == "build" else task
            return b"E" + json.dumps({"errors": [["(root)", f"the {who} refused "
                                                  f"this scenario: {exc}"]],
                                      "type": "core_value_error"}).encode()
        return b"X" + traceback.format_exc().encode()
    except Exception as exc:
        if doc.get("task") == "terrain":
            # the client's file made a reader fail in a way it does not report as a
            # ValueError (zipfile.BadZipFile, zlib.error of a corrupt NPZ member, ...):
            # a file that cannot be read as a DEM, not a bug of the service (logged)
            sys.stderr.write("foilpath worker: an upload could not be read: "
                             + traceback.format_exc())
            msg = _without_paths(f"cannot read the file as a DEM: {type(exc).__name__}: "
                                 f"{exc}", doc)
            return b"E" + json.dumps({"errors": [["file", msg]], "type": "dem"}).encode()
        return b"X" + traceback.format_exc().encode()


def _without_paths(msg: str, doc: dict) -> str:
    """A DEM reader's message without the service's own file paths (the client named the
    file; the data directory is none of its business)."""
    from pathlib import Path

    p = Path(doc["path"])
    for s in (f"/vsizip/{p.resolve()}", str(p.resolve()), str(p), str(p.parent)):
        msg = msg.replace(s, "the upload")
    return msg


def _warm_flight() -> None:
    """Compile (or load from numba's cache) the closed loop's kernels outside any time
    budget: the plan a flight starts on (``initial_plan``) steps the plant, the simulated
    sensors and the wind estimator through its warm-up window, and a cold numba cache
    compiles them on first use (tens of seconds on a busy machine, past
    ``FOILPATH_PLAN_TIMEOUT_S``).  The embedded ``paper-nominal`` sample flies the default
    sensors and ``gnss-heading``.  A failure here only costs the first request its
    compile time."""
    try:
        from foilpath.scenario import build, load_scenario
        from foilpath.sim.closed_loop import initial_plan

        initial_plan(build(load_scenario("paper-nominal")))
    except Exception as exc:  # pragma: no cover - the sample is tested elsewhere
        print(f"foilpath worker: the flight warm-up failed ({exc!r})", file=sys.stderr)


def worker_main(conn, warm: bool = True) -> None:
    """Body of a worker process: warm the kernels, say ready, then serve the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server stops its workers itself
    os.environ.setdefault("MPLBACKEND", "Agg")
    if warm:
        from foilpath.guidance.planner import warmup
        warmup()
        _warm_flight()
    conn.send_bytes(READY)
    while True:
        try:
            msg = conn.recv_bytes()
        except (EOFError, OSError):
            return
        conn.send_bytes(handle(msg))
