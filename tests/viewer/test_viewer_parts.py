"""The viewer's process-level parts: the typed client's error handling (against a mock
transport), viser's busy-port default, the terrain GLB's matte material, the hill-shade
tint and the HTML replay built from a stored result."""

from __future__ import annotations

import json
import socket
import struct
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest
import trimesh
from foilpath_viewer import draw, layers
from foilpath_viewer.app import PortBusyError, ViewerApp, port_is_free, viewer_main
from foilpath_viewer.client import ApiError, FoilpathClient, format_detail
from foilpath_viewer.drop import DropSettings
from foilpath_viewer.heights import HeightGrid
from foilpath_viewer.replay import ReplayRenderer
from foilpath_viewer.scene_layers import LAYER_NAMES, SceneContent
from foilpath_viewer.session import ViewerConfig

DATA = Path(__file__).parent / "data"


def test_422_reason_names_the_field_and_503_says_when_to_retry():
    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path == "/v1/plan":
            return httpx.Response(422, json={"detail": [
                {"loc": ["body", "handoff", "altitude_m"], "msg": "Input should be greater "
                 "than 0", "type": "greater_than"},
                {"loc": ["body", "wind", "speed_mps"], "msg": "bad", "type": "x"}]})
        if request.url.path == "/v1/simulate":
            return httpx.Response(503, json={"detail": "server busy"},
                                  headers={"Retry-After": "2"})
        if request.url.path == "/v1/terrains/x":
            assert request.headers["authorization"] == "Bearer s3cret"
            return httpx.Response(404, json={"detail": "unknown terrain id 'x'"})
        return httpx.Response(500, text="boom")

    c = FoilpathClient("http://svc", token="s3cret", transport=httpx.MockTransport(handler))
    with pytest.raises(ApiError) as e:
        c.plan({})
    assert e.value.status == 422
    assert e.value.reason == ("handoff.altitude_m: Input should be greater than 0; "
                              "wind.speed_mps: bad")
    with pytest.raises(ApiError, match="retry after 2 s") as e:
        c.simulate({})
    assert e.value.status == 503
    with pytest.raises(ApiError, match="unknown terrain id") as e:
        c.terrain("x")
    assert e.value.status == 404
    assert format_detail("plain") == "plain"


def test_unreachable_service_is_an_api_error_not_a_crash():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    c = FoilpathClient(f"http://127.0.0.1:{port}", token="")
    with pytest.raises(ApiError, match="cannot reach") as e:
        c.health()
    assert e.value.status == 0


def test_a_busy_port_is_an_error_not_a_silent_move(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert not port_is_free("127.0.0.1", port)
        with pytest.raises(PortBusyError, match=f"127.0.0.1:{port}"):
            ViewerApp("127.0.0.1", port, ViewerConfig(api_url="http://127.0.0.1:9"))
        rc = viewer_main(SimpleNamespace(host="127.0.0.1", port=port, api="http://127.0.0.1:9"))
        assert rc == 1
        assert "port is in use" in capsys.readouterr().err


def test_viewer_binds_loopback_and_reports_its_port():
    app = ViewerApp("127.0.0.1", 0, ViewerConfig(api_url="http://127.0.0.1:9"))
    try:
        assert app.server.get_host() == "127.0.0.1"
        assert app.port > 0 and app.url == f"http://127.0.0.1:{app.port}/"
        assert httpx.get(app.url, timeout=5).status_code == 200
    finally:
        app.stop()


def _terrain_glb() -> bytes:
    n, e = np.meshgrid(np.arange(5.0) * 10, np.arange(4.0) * 10, indexing="ij")
    h = 100 + 0.5 * n
    v = np.column_stack([e.ravel(), n.ravel(), h.ravel()])
    vid = np.arange(20).reshape(5, 4)
    a, b, c, d = (vid[:-1, :-1].ravel(), vid[:-1, 1:].ravel(), vid[1:, 1:].ravel(),
                  vid[1:, :-1].ravel())
    f = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    m = trimesh.Trimesh(v, f, process=False)
    buf = m.export(file_type="glb")
    return buf


def _glb_json(glb: bytes) -> dict:
    n = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20:20 + n])


def test_terrain_glb_gets_a_matte_material_and_keeps_its_geometry():
    glb = _terrain_glb()
    assert "materials" not in _glb_json(glb)
    out = draw.matte_glb(glb)
    doc = _glb_json(out)
    mat = doc["materials"][-1]["pbrMetallicRoughness"]
    assert mat["metallicFactor"] == 0.0 and mat["roughnessFactor"] == 1.0
    assert all(p["material"] == len(doc["materials"]) - 1
               for m in doc["meshes"] for p in m["primitives"])
    assert struct.unpack_from("<I", out, 8)[0] == len(out)
    back = trimesh.load(trimesh.util.wrap_as_stream(out), file_type="glb", process=False)
    mesh = back.to_mesh() if isinstance(back, trimesh.Scene) else back
    assert np.allclose(np.sort(mesh.vertices[:, 2]), np.sort(100 + 0.5 * np.repeat(
        np.arange(5.0) * 10, 4)))
    with pytest.raises(ValueError):
        draw.matte_glb(b"not a glb at all")


def test_hillshade_lights_slopes_facing_the_sun():
    # Sun from the north-west: a slope facing north-west is brighter than one facing
    # south-east at the same height.
    nw = np.array([-1.0, 1.0, 1.5])
    se = np.array([1.0, -1.0, 1.5])
    normals = np.stack([nw / np.linalg.norm(nw), se / np.linalg.norm(se)])
    c = draw.shaded_colors(np.array([500.0, 500.0]), normals).astype(int)
    assert c.shape == (2, 4) and np.all(c[:, 3] == 255)
    assert c[0, :3].sum() > c[1, :3].sum()


def test_html_replay_from_a_stored_flight_is_self_contained():
    res = json.loads((DATA / "crosswind.result.json").read_text())
    fl = layers.flight_layers(res)
    grid = HeightGrid(-2000.0, -2000.0, 4000.0, 4000.0, np.zeros((2, 2)))
    view = draw.view_of(fl.target, [fl.track])
    content = SceneContent(glb=_terrain_glb(), grid=grid, view=view, drop=DropSettings(),
                           target=fl.target, handoff=fl.track[0], flight=fl, glyph_scale=2.0)
    renderer = ReplayRenderer()
    try:
        rp = renderer.render(content, LAYER_NAMES)
        # What the Layers panel hides is left out, and said so.
        hidden = renderer.render(content, set(LAYER_NAMES) - {"flight"})
    finally:
        renderer.close()
    html = rp.html
    assert rp.left_out == () and {"terrain", "drop", "flight", "replans"} <= set(rp.shown)
    assert hidden.left_out == ("flight",) and "left out" in hidden.describe()
    assert html.lstrip().lower().startswith("<!doctype html>")
    assert "window.__VISER_EMBED_DATA__=" in html
    # The recording is embedded (base64 of viser's zstd-compressed msgpack) and plays the
    # flight: its duration is the flight's at the replay's speed.
    from foilpath_viewer.replay import REPLAY_SPEED
    from replay_record import node_names, replay_record

    rec = replay_record(html)
    assert rec["durationSeconds"] == pytest.approx(fl.duration_s / REPLAY_SPEED, rel=0.05)
    names = node_names(rec)
    assert {"/terrain/mesh", "/flight/track", "/flight/glyph", "/replans/active/path"} <= names
    # The plan active along the flight is recorded as it changes.
    active = [m for m in rec["messages"] if isinstance(m[1], dict)
              and m[1].get("name") == "/replans/active/path"]
    assert len(active) >= min(len({fp.active_t_s for fp in fl.plans}), 2)


def test_make_run_refuses_a_taken_port_before_starting_anything(capsys):
    from foilpath_viewer import launch

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert launch.main(["--api-port", str(port), "--port", "0"]) == 1
    err = capsys.readouterr().err
    assert f"127.0.0.1:{port} is already in use" in err and "--api-port" in err
    assert "make run API_PORT=" in err
