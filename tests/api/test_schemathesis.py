"""Schemathesis (its pytest integration) against the app's OpenAPI schema, every check on:
no server errors, status codes / content types / headers / bodies as documented, invalid
data refused, valid data accepted.

Kept small (few examples per operation, derandomized) so it runs in seconds.  The app
here has small service limits, which its schema states, so generated scenarios are cheap
to plan and fly.  ``positive_data_acceptance`` also accepts 422: a schema-valid scenario
can still fail a check JSON Schema cannot state (target or hand-off off the terrain
grid, hand-off below the ground, an uploaded terrain id that does not exist).

Real ids (issue 28): a random id only ever gets a 404, so two of every three positive cases
of an operation with an id in its path use the id of a real resource (a stored scenario,
a simulation, an uploaded terrain, a campaign, a reach map), created on first use and
again after a DELETE; each such operation must get at least one answer other than 404.
The OpenAPI links (``foilpath_api.openapi.LINKS``) do the same for schemathesis' stateful
phase in a full ``st run``."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from collections import Counter
from pathlib import Path

import pytest
import schemathesis
from api_helpers import make_settings
from fastapi.testclient import TestClient
from fuzz_hooks import teach
from hypothesis import HealthCheck, settings
from schemathesis.config import SchemathesisConfig
from schemathesis.core.parameters import ParameterLocation

from foilpath_api.app import create_app


def _preimport_hypothesis_internals() -> None:
    """Import Hypothesis's strategy modules now, at a shallow stack.

    Hypothesis imports some of them lazily, from deep inside a draw (about 250 frames for a
    scenario body). pytest assert-rewrites every module of a plugin's distribution on
    import, which runs ``ast.parse``. On CPython 3.11.7, that parse at such a depth can raise
    ``SystemError: AST constructor recursion depth mismatch``: CPython gh-106905, fixed after
    3.11.7. The clean-clone CI saw it once on ``POST /v1/release``, at
    ``hypothesis.strategies._internal.random``."""
    import importlib
    import pkgutil

    import hypothesis.strategies._internal as internal

    for mod in pkgutil.iter_modules(internal.__path__, internal.__name__ + "."):
        importlib.import_module(mod.name)


_preimport_hypothesis_internals()

CONFIG = {
    "seed": 20141013,
    "request-timeout": 60,
    "generation": {"max-examples": 5, "deterministic": True, "no-shrink": True},
    "phases": {"coverage": {"enabled": False}, "stateful": {"enabled": False}},
    "checks": {"enabled": True, "positive_data_acceptance": {
        "expected-statuses": ["2xx", "401", "403", "404", "409", "422"]}},
}


_DATA = tempfile.mkdtemp(prefix="foilpath-schemathesis-")
atexit.register(shutil.rmtree, _DATA, True)
APP = create_app(make_settings(
    _DATA, max_sim_time_s=60.0, min_dt_s=0.02, max_mpc_horizon_s=3.0, max_total_time_cap_s=0.2,
    max_total_evals=500, max_campaign_runs=2, max_reach_plans=16,
    max_reach_fly=0, plan_timeout_s=20.0, simulate_timeout_s=30.0))


class _OwnLifespan:
    """The app without its lifespan: schemathesis runs an ASGI app's lifespan around every
    test (a fresh worker pool each time); the fixture below runs it once instead."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "lifespan":
            return await self.app(scope, receive, send)
        while True:
            msg = await receive()
            if msg["type"] == "lifespan.startup":
                await send({"type": "lifespan.startup.complete"})
            elif msg["type"] == "lifespan.shutdown":
                await send({"type": "lifespan.shutdown.complete"})
                return


CALLS: Counter = Counter()
SMALL = {"name": "fuzz-small", "handoff": {"north_m": 300.0, "east_m": -200.0,
                                           "altitude_m": 150.0, "heading_deg": 90.0},
         "wind": {"speed_mps": 3.0, "from_deg": 270.0}}
_REAL: dict = {}
_POSITIVE: Counter = Counter()


def _create(client, param: str) -> str:
    if param == "sid":
        return client.post("/v1/scenarios", json=SMALL).json()["id"]
    if param == "sim_id":
        return client.post("/v1/simulate?histories=false", json=SMALL).json()["id"]
    if param == "tid":
        from api_helpers import write_geotiff

        tif = Path(_DATA) / "fuzz.tif"
        write_geotiff(tif)
        r = client.post("/v1/terrains", files={"file": ("fuzz.tif", tif.read_bytes())})
        return r.json()["id"]
    if param == "cid":
        return client.post("/v1/campaigns", json={"base": SMALL, "runs": 1}).json()["id"]
    if param == "rid":
        return client.post("/v1/reach", json={"scenario": SMALL, "grid": 2,
                                              "headings": 1}).json()["id"]
    raise KeyError(param)


_COLLECTION = {"sid": "scenarios", "sim_id": "simulations", "tid": "terrains",
               "cid": "campaigns", "rid": "reach"}


def _real_id(param: str) -> str:
    """The id of a real resource for a path parameter (made again once deleted)."""
    client = TestClient(APP)  # no lifespan: the module fixture's pool serves it
    rid = _REAL.get(param)
    if rid is None or client.get(f"/v1/{_COLLECTION[param]}/{rid}").status_code == 404:
        rid = _REAL[param] = _create(client, param)
    return rid


def _use_real_ids(case) -> None:
    params = case.path_parameters or {}
    ids = [p for p in params if p in _COLLECTION]
    if not ids or case.meta is None or case.meta.is_negative_at(ParameterLocation.PATH):
        return
    key = f"{case.method} {case.path}"
    _POSITIVE[key] += 1
    if _POSITIVE[key] % 3:  # two in three
        for p in ids:
            params[p] = _real_id(p)


@pytest.fixture(autouse=True)
def _reached_a_real_resource(request):
    """After an operation's test: one with an id in its path got an answer besides 404."""
    yield
    label = request.node.name.partition("[")[2].rstrip("]")
    if "{" not in label or not any(f"{{{p}}}" in label for p in _COLLECTION):
        return
    got = {st for (op, st), n in CALLS.items() if op == label}
    if got and got <= {404}:
        pytest.fail(f"{label} only ever answered 404: {sorted(got)}")


@pytest.fixture(scope="module", autouse=True)
def _running_app():
    with TestClient(APP):  # the real lifespan: workers started once
        yield
    statuses = Counter()
    for (_, status), n in CALLS.items():
        statuses[status] += n
    ops = {k[0] for k in CALLS}
    real = {op for op, st in CALLS if st != 404}
    print(f"\nschemathesis: {sum(CALLS.values())} calls over {len(ops)} operations "
          f"({len(real)} with an answer other than 404); status codes "
          f"{dict(sorted(statuses.items()))}")


# (schemathesis.pytest.from_fixture trips over pytest 9's node ids: the schema is loaded
# at import)
schema = schemathesis.openapi.from_asgi("/openapi.json", _OwnLifespan(APP),
                                        config=SchemathesisConfig.from_dict(CONFIG))


@schema.parametrize()
@settings(deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
def test_api(case):
    _use_real_ids(case)
    teach(case)  # what JSON Schema cannot say: real DEM files, ... (fuzz_hooks)
    response = case.call_and_validate()
    CALLS[(f"{case.method} {case.path}", response.status_code)] += 1
