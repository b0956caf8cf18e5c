"""End to end: the service and the viewer on free ports, the page in headless Debian
chromium (Playwright, never a browser download), an operator's whole rehearsal.

Besides the rehearsal itself it asserts what makes the display trustworthy (issue 33):
the camera refits on load, plan and flight and on **Frame the drop** (not while the
operator moves it); Plan draws the plan the flight starts on (kind, N_C, FAP; issue 28)
and no FAP before it; the replans default to the active one; plots carry a time cursor
that follows the slider; the flight survives a campaign and is in the HTML replay;
inputs are checked while typing and a changed input marks the plan and flight stale;
an uploaded SRTM tile is seen whole and its drop placed on land.

The service runs as a real process (``foilpath serve``); the viewer runs in this process
so the test can read each tab's session (what the scene holds) next to what the browser
shows.  Screenshots go to ``tests/viewer/artifacts/`` (not committed).  Marked ``slow``
(about a minute); it runs in CI like every other test.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest
from foilpath_viewer import draw, plots
from foilpath_viewer.app import ViewerApp
from foilpath_viewer.session import ViewerConfig
from foilpath_viewer.tab_fly import same_plan
from replay_record import node_names, replay_record

from foilpath_api.live import free_port, start_service, stop_service, wait_up

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
ARTIFACTS = Path(__file__).parent / "artifacts"
VIEWPORT = {"width": 1400, "height": 900}
MAX_UPLOAD = 1024 * 1024
DEM = Path(__file__).resolve().parents[2] / "terrain" / "dem" / "N22W160.hgt.zip"

pytestmark = pytest.mark.slow


def wait_for(pred, timeout: float, what: str, interval: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    port = free_port()
    data = tmp_path_factory.mktemp("service-data")
    numba = os.environ.get("NUMBA_CACHE_DIR", str(Path.cwd() / ".cache" / "numba"))
    log = open(data / "serve.log", "w")
    proc = start_service(port, data, extra_env={"NUMBA_CACHE_DIR": numba}, stdout=log,
                         stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_up(url, proc, 90.0, log_path=data / "serve.log")
        yield url
    finally:
        stop_service(proc, timeout_s=10.0, sig=signal.SIGTERM)
        log.close()


@pytest.fixture(scope="module")
def viewer(service):
    app = ViewerApp("127.0.0.1", 0, ViewerConfig(api_url=service, max_upload_bytes=MAX_UPLOAD,
                                                 initial_sample="waimea-canyon-drop",
                                                 poll_s=0.3))
    try:
        yield app
    finally:
        app.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    assert Path(CHROMIUM).exists(), f"{CHROMIUM} missing: apt-get install chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


def by_id(page, handle):
    return page.locator(f"[id='{handle._impl.uuid}']")


def click_tab(page, label: str) -> None:
    page.get_by_role("tab", name=label, exact=True).first.click()


def replay_node_names(html: str) -> set[str]:
    """Scene-node names created in an HTML replay (its embedded viser recording)."""
    return node_names(replay_record(html))


def fill(page, label: str, value) -> None:
    box = page.get_by_label(label, exact=True)
    box.fill(str(value))
    box.press("Tab")


def shot(page, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


def test_rehearsal_in_the_browser(service, viewer, browser, tmp_path):
    t_start = time.monotonic()
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(viewer.url)
    s = wait_for(lambda: next(iter(viewer.sessions.values()), None), 30, "a session")
    assert s.ready.wait(60), "the sample drop did not load"
    assert s.terrain.id == "waimea-canyon"
    scene = s.client.scene
    assert scene.get_handle_by_name("/terrain/mesh") is not None
    assert scene.get_handle_by_name("/drop/wind") is not None
    # Terrains are listed by name; the vocabulary came from the service.
    assert "waimea-canyon" in s.drop_tab.terrain_dd.options
    assert s.vocab.fallback_kinds == {"circle", "dubins"} and "gnss-ls" in s.drop_tab.est.options
    # The sample drop senses like a real one (issue 32 §2): the Drop tab shows its
    # estimator and says the guidance reads simulated sensors; the files sent carry both.
    assert s.drop_tab.est.value == "gnss-heading"
    assert "simulated sensors" in s.drop_tab.sensing_md.content
    sent = s.drop.to_scenario()
    assert sent["estimator"]["kind"] == "gnss-heading" and sent["sensors"]["enabled"] is True
    # Framed on load; no final-approach point before a plan (it is the plan's).
    assert s.layers.frames and s.layers.frames[0] == "load"
    assert scene.get_handle_by_name("/plan/fap") is None
    assert scene.get_handle_by_name("/drop/fap") is None
    page.wait_for_timeout(1500)
    shot(page, "01-loaded")

    # --- place the target and the hand-off by clicking the canvas ---------------------
    dt = s.drop_tab
    canvas = page.locator("canvas").first
    box = canvas.bounding_box()
    cx, cy = box["x"] + 0.40 * box["width"], box["y"] + 0.50 * box["height"]
    old_target = (s.drop.target_north_m, s.drop.target_east_m)
    page.get_by_role("button", name="target", exact=True).click()
    page.mouse.click(cx + 0.05 * box["width"], cy)
    wait_for(lambda: dt.last_click is not None, 15, "the target click to reach the session")
    origin, direction, hit = dt.last_click
    # The hit lies on the click's ray and on the terrain surface.
    v = hit - origin
    cross = np.linalg.norm(np.cross(v, direction / np.linalg.norm(direction)))
    assert cross < 1e-3 * np.linalg.norm(v)
    assert abs(hit[2] - s.grid.height(hit[1], hit[0])) < 1e-6
    wait_for(lambda: (s.drop.target_north_m, s.drop.target_east_m) != old_target, 5,
             "the target to move")
    assert s.drop.target_north_m == pytest.approx(hit[1], abs=0.01)
    first = dt.last_click
    page.get_by_role("button", name="hand-off", exact=True).click()
    page.mouse.click(cx - 0.06 * box["width"], cy + 0.10 * box["height"])
    wait_for(lambda: dt.last_click is not first, 15, "the hand-off click")
    hit2 = dt.last_click[2]
    assert s.drop.handoff_north_m == pytest.approx(hit2[1], abs=0.01)
    assert s.drop.handoff_east_m == pytest.approx(hit2[0], abs=0.01)
    page.get_by_role("button", name="off", exact=True).click()

    # --- validation while typing (the service's schema): no wait for Plan ----------------
    alt0 = s.drop.altitude_m
    fill(page, "Altitude AGL (m)", -5)
    wait_for(lambda: s.drop.altitude_m == -5.0, 10, "the altitude edit")
    page.get_by_text("Altitude AGL (m): must be greater than 0").first.wait_for(timeout=5000)
    assert s.fly.plan_btn.disabled and s.fly.fly_btn.disabled
    fill(page, "Altitude AGL (m)", alt0)
    wait_for(lambda: not dt.problems, 10, "the drop to be valid again")
    assert not s.fly.plan_btn.disabled

    # --- Plan -----------------------------------------------------------------------------
    click_tab(page, "Plan & Fly")
    n_frames = len(s.layers.frames)
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_for(lambda: s.completed["plan"] == 1, 60, "the plan")
    assert scene.get_handle_by_name("/plan/path") is not None
    # The FAP drawn is the service's, from the plan.
    fap = s.plan_doc["final_approach_point"]
    assert s.plan.fap_local == (fap["north_m"], fap["east_m"])
    assert np.allclose(scene.get_handle_by_name("/plan/fap").position[:2],
                       [fap["east_m"], fap["north_m"]], atol=1e-3)
    assert s.layers.frames[n_frames:] == ["plan"], "the camera refits on a new plan"
    # The service plans the same drop to the same plan (the planner is deterministic).
    with httpx.Client(base_url=service, timeout=60) as http:
        again = http.post("/v1/plan", json=s.drop.to_scenario())
        assert again.status_code == 200
        assert again.json()["kind"] == s.plan_doc["kind"]
        assert again.json()["n_curves"] == s.plan_doc["n_curves"]
        assert again.json()["predicted_miss_m"] == pytest.approx(s.plan_doc["predicted_miss_m"])
    page.wait_for_timeout(800)
    shot(page, "02-plan")

    # --- Fly ------------------------------------------------------------------------------
    page.get_by_role("button", name="Fly", exact=True).click()
    wait_for(lambda: s.completed["fly"] == 1, 120, "the flight")
    assert s.layers.frames[-1] == "fly", "the camera refits on a new flight"
    sim_id = s.result["id"]
    with httpx.Client(base_url=service, timeout=30) as http:
        stored = http.get(f"/v1/simulations/{sim_id}")
        assert stored.status_code == 200
        assert stored.json()["miss_distance_m"] == s.result["miss_distance_m"]
    for name in ("/flight/track", "/flight/glyph", "/replans/activations", "/flight/impact",
                 "/replans/active/path"):
        assert scene.get_handle_by_name(name) is not None, name
    fl = s.flight
    assert len(fl.plans) >= 1
    # What Plan showed is what Fly started on (issue 28): kind, N_C, FAP.
    first_plan = s.result["plans"][0]["plan"]
    drawn_plan = dict(s.plan_doc)
    plan_matches = same_plan(drawn_plan, first_plan)
    # By default only the plan active at the playback time is drawn; "all replans" on
    # demand.
    if len(fl.plans) > 1:
        assert scene.get_handle_by_name(fl.plans[1].layer.path.name) is None
    s.layers.replans_dd.value = draw.REPLANS_MODES[1]
    for fp in fl.plans:
        assert scene.get_handle_by_name(fp.layer.path.name) is not None
    s.layers.replans_dd.value = draw.REPLANS_MODES[0]
    assert scene.get_handle_by_name(fl.plans[-1].layer.path.name) is None or len(fl.plans) == 1
    assert s.fly.events_html.content.count("<tr") >= len(fl.plans)
    assert "canopy drawn" in s.fly.fly_md.content and "life size" in s.fly.fly_md.content
    page.wait_for_timeout(800)
    shot(page, "03-flight")

    # --- scrub the time slider: glyph, active plan, table row and plot cursors follow ------
    thumb = page.get_by_role("slider").first
    # A browser drag of the thumb; the plots above it (winds aloft) may still be laying
    # out while the panel scrolls, so the drag is tried again (at most 3 times) if the
    # thumb was not where it was measured.
    for _ in range(3):
        thumb.scroll_into_view_if_needed()
        page.wait_for_timeout(500)
        tb = thumb.bounding_box()
        page.mouse.move(tb["x"] + tb["width"] / 2, tb["y"] + tb["height"] / 2)
        page.mouse.down()
        page.mouse.move(tb["x"] + tb["width"] / 2 + 150, tb["y"] + tb["height"] / 2,
                        steps=8)
        page.mouse.up()
        try:
            wait_for(lambda: s.fly.time_s > 0.2 * fl.duration_s, 8, "the slider to move")
            break
        except AssertionError:
            continue
    wait_for(lambda: s.fly.time_s > 0.2 * fl.duration_s, 20, "the slider to move")
    page.wait_for_timeout(1000)
    t = s.fly.time_s
    p, q = fl.pose_at(t)
    glyph = scene.get_handle_by_name("/flight/glyph")
    assert np.allclose(glyph.position, p, atol=1e-3)
    assert np.allclose(np.abs(np.dot(glyph.wxyz, q)), 1.0, atol=1e-6)
    i = fl.active_plan(t)
    assert s.fly.active_idx == i and "class='active'" in s.fly.events_html.content
    active_path = scene.get_handle_by_name("/replans/active/path")
    assert active_path is not None
    assert len(s.fly.figs) >= 4
    for k in s.fly.figs:
        wait_for(lambda k=k: plots.cursor_of(s.fly.plot_handles[k].figure) == pytest.approx(t),
                 10, f"the {k} plot's cursor")
    assert page.locator(".shapelayer path").count() >= 4, "no cursor drawn in the plots"
    page.wait_for_timeout(500)
    shot(page, "04-scrubbed")
    # One Play / Pause toggle: the button shown says what a click does.  (At 1x from
    # early in the flight, so that a slow browser cannot reach the end before Pause.)
    s.fly.speed_dd.value = "1x"
    s.fly.time_slider.value = t = round(0.1 * fl.duration_s, 1)
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: s.fly.time_s > t + 2.0, 40, "playback to advance")
    assert s.fly.pause_btn.visible and not s.fly.play_btn.visible and s.fly.playing
    page.get_by_role("button", name="Pause", exact=True).click()
    wait_for(lambda: not s.fly.playing, 40, "playback to pause")
    paused_at = s.fly.time_s
    page.wait_for_timeout(600)
    assert s.fly.time_s == paused_at and s.fly.play_btn.visible and not s.fly.pause_btn.visible
    assert np.allclose(glyph.position, fl.pose_at(paused_at)[0], atol=1e-3)
    for k in s.fly.figs:
        wait_for(lambda k=k: plots.cursor_of(s.fly.plot_handles[k].figure)
                 == pytest.approx(paused_at), 10, f"the {k} plot's cursor")

    # --- the camera: not refitted while the operator moves it; Frame the drop refits ---------
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + 0.5 * box["height"])
    page.mouse.down()
    page.mouse.move(box["x"] + 0.65 * box["width"], box["y"] + 0.45 * box["height"], steps=10)
    page.mouse.up()
    wait_for(lambda: s.layers.operator_is_moving_camera(), 20, "the camera to move",
             interval=0.02)
    assert not s.layers.frame_drop("plan"), "refitted while the operator orbits"
    moved = np.asarray(s.client.camera.position)
    page.get_by_role("button", name="Frame the drop", exact=True).click()
    wait_for(lambda: s.layers.frames[-1] == "button", 10, "Frame the drop")
    want, look = draw.camera_pose(s.view)
    wait_for(lambda: np.allclose(s.client.camera.look_at, look, atol=1.0), 10,
             "the camera to look at the drop")
    assert np.linalg.norm(np.asarray(s.client.camera.position) - moved) > 1.0

    # --- export the flight from the service ------------------------------------------------
    click_tab(page, "Share")
    with page.expect_download() as dl:
        page.get_by_role("button", name="Export flight", exact=True).click()
    kml = tmp_path / "flight.kml"
    dl.value.save_as(kml)
    text = kml.read_text()
    assert "<kml" in text and "altitudeMode" in text

    # --- a tiny campaign: the flight survives it ---------------------------------------------
    click_tab(page, "Campaign")
    ct = s.campaign_tab
    fill(page, "Runs", 3)
    wait_for(lambda: int(ct.camp_runs.value) == 3, 10, "the run count")
    fill(page, "Altitude ± (m)", 15)
    wait_for(lambda: float(ct.d_alt.value) == 15.0, 10, "the altitude dispersion")
    page.get_by_role("button", name="Run campaign", exact=True).click()
    wait_for(lambda: ct.campaign is not None, 20, "the campaign to start")
    wait_for(lambda: s.completed["campaign"] == 1, 150, "the campaign to finish",
             interval=0.5)
    assert ct.campaign.status == "done"
    assert len(s.campaign_layers.impacts) == 3
    assert scene.get_handle_by_name("/campaign/impacts") is not None
    assert scene.get_handle_by_name("/campaign/cep90") is not None
    assert ct.camp_progress.value == pytest.approx(100.0)
    page.wait_for_timeout(800)
    shot(page, "05-campaign")
    click_tab(page, "Plan & Fly")
    assert s.flight is fl and scene.get_handle_by_name("/flight/track") is not None
    assert scene.get_handle_by_name("/flight/glyph") is not None
    assert not s.fly.play_btn.disabled and not s.fly.time_slider.disabled

    # --- the HTML replay holds what the layers show (flight and campaign) -------------------
    click_tab(page, "Share")
    with page.expect_download(timeout=120_000) as dl:
        page.get_by_role("button", name="Save HTML replay", exact=True).click()
    replay = ARTIFACTS / "replay.html"
    ARTIFACTS.mkdir(exist_ok=True)
    dl.value.save_as(replay)
    html = replay.read_text()
    assert "__VISER_EMBED_DATA__" in html
    names = replay_node_names(html)
    assert {"/terrain/mesh", "/drop/target", "/plan/path", "/flight/track", "/flight/glyph",
            "/replans/active/path", "/campaign/impacts"} <= names, names
    assert s.share.last_replay.left_out == ()
    rp = ctx.new_page()
    rp.on("pageerror", lambda e: errors.append(f"replay: {e}"))
    rp.goto(replay.resolve().as_uri())
    rp.wait_for_timeout(4000)
    shot(rp, "06-replay")
    assert rp.locator("canvas").count() >= 1
    from PIL import Image

    img = np.asarray(Image.open(ARTIFACTS / "06-replay.png").convert("L"), dtype=float)
    centre = img[200:700, 200:1000]
    # Not blank: the terrain's shading varies across the view.
    assert centre.std() > 10.0, f"replay looks blank (std {centre.std():.1f})"
    rp.close()

    # --- a bigger campaign, cancelled ---------------------------------------------------------
    click_tab(page, "Campaign")
    fill(page, "Runs", 200)
    wait_for(lambda: int(ct.camp_runs.value) == 200, 10, "the run count")
    first_id = ct.campaign.id
    page.get_by_role("button", name="Run campaign", exact=True).click()
    wait_for(lambda: ct.campaign.id != first_id, 20, "the second campaign to start")
    page.get_by_role("button", name="Cancel campaign", exact=True).click()
    wait_for(lambda: s.completed["campaign"] == 2, 60, "the cancelled campaign", interval=0.3)
    assert ct.campaign.status == "cancelled" and ct.campaign.done < 200
    with httpx.Client(base_url=service, timeout=10) as http:
        assert http.get(f"/v1/campaigns/{ct.campaign.id}").json()["status"] == "cancelled"

    # --- a tiny reach map; a click on a cell puts the hand-off there ------------------------
    t_reach = time.monotonic()
    rt = s.reach_tab
    click_tab(page, "Reach")
    for label, value, handle in (("Positions per side", 5, rt.reach_grid),
                                 ("Headings", 2, rt.reach_hdg)):
        fill(page, label, value)
        wait_for(lambda h=handle, v=value: int(h.value) == v, 10, f"the {label} edit")
    page.get_by_role("button", name="Run reach map", exact=True).click()
    wait_for(lambda: s.completed["reach"] == 1, 60, "the reach map", interval=0.3)
    assert rt.reach_job.status == "done" and rt.reach_progress.value == pytest.approx(100.0)
    rl = s.reach_layer
    assert rl is not None and scene.get_handle_by_name("/reach/tiles") is not None
    assert len(rl.positions) == 25
    assert len(rl.tile_positions) == 25 - rl.counts["off-grid"]
    with httpx.Client(base_url=service, timeout=30) as http:
        doc = http.get(f"/v1/reach/{rt.reach_job.id}/result").json()
    assert doc["grid"]["n"] == 5 and len(doc["grid"]["headings_deg"]) == 2
    # The tiles drape over the terrain as drawn (never under the mesh's own heights).
    tiles = rl.vertices
    under = s.mesh_surface.height(tiles[:, 1], tiles[:, 0])
    assert np.all(tiles[:, 2] >= np.nan_to_num(under, nan=-1e9) - 1e-6)
    page.wait_for_timeout(800)
    shot(page, "05b-reach")
    # The viewer's click path (ray picking on the height grid) with a ray straight down
    # onto a cell, off its centre: the hand-off snaps to the cell's position.
    cell = next(p for p in rl.tile_positions if p.status == "planned")
    off = 0.3 * rl.spacing_m
    top = float(s.grid.height_range_m[1]) + 500.0
    click_tab(page, "Drop")
    page.get_by_role("button", name="hand-off", exact=True).click()
    wait_for(lambda: dt.click_target == "hand-off", 5, "hand-off click mode")
    dt.on_scene_click(SimpleNamespace(ray_origin=(cell.east_m + off, cell.north_m - off, top),
                                      ray_direction=(0.0, 0.0, -1.0)))
    assert s.drop.handoff_north_m == pytest.approx(cell.north_m, abs=0.01)
    assert s.drop.handoff_east_m == pytest.approx(cell.east_m, abs=0.01)
    assert "reach cell" in s.status.content
    page.get_by_role("button", name="off", exact=True).click()
    # A bigger map, cancelled from its tab: drawn as far as it got.
    click_tab(page, "Reach")
    fill(page, "Positions per side", 21)
    wait_for(lambda: int(rt.reach_grid.value) == 21, 10, "the grid edit")
    first_reach = rt.reach_job.id
    page.get_by_role("button", name="Run reach map", exact=True).click()
    wait_for(lambda: rt.reach_job.id != first_reach and rt.reach_job.status == "running", 20,
             "the second reach map to run")
    page.get_by_role("button", name="Cancel reach map", exact=True).click()
    wait_for(lambda: s.completed["reach"] == 2, 60, "the cancelled reach map", interval=0.3)
    assert rt.reach_job.status == "cancelled" and rt.reach_job.done < 21 * 21 * 2
    assert s.reach_layer.cancelled and "partial map" in rt.reach_md.content
    print(f"\nviewer e2e: reach part {time.monotonic() - t_reach:.1f} s")

    # --- a changed input marks the plan and the flight stale; the file follows the drop ----
    click_tab(page, "Drop")
    fill(page, "Wind speed (m/s)", 6)
    wait_for(lambda: s.drop.wind_speed_mps == 6.0, 10, "the wind edit")
    assert s.plan_stale and s.flight_stale
    assert "Inputs changed: Plan again" in s.fly.plan_md.content
    assert "Inputs changed: Fly again" in s.fly.fly_md.content
    assert scene.get_handle_by_name("/plan/labels/stale/text") is not None
    page.wait_for_timeout(600)
    shot(page, "08-stale")
    # An off-grid hand-off is flagged while typing, before any Plan.
    hn0 = s.drop.handoff_north_m
    fill(page, "Hand-off north (m)", 999999)
    wait_for(lambda: s.drop.handoff_north_m == 999999.0, 10, "the hand-off edit")
    page.get_by_text("Hand-off: off the terrain grid").first.wait_for(timeout=5000)
    assert s.fly.plan_btn.disabled
    fill(page, "Hand-off north (m)", hn0)
    wait_for(lambda: not dt.problems, 10, "the drop to be valid again")

    # --- save the scenario and load it back ---------------------------------------------
    click_tab(page, "Share")
    with page.expect_download() as dl:
        page.get_by_role("button", name="Download scenario", exact=True).click()
    saved = tmp_path / "saved.json"
    dl.value.save_as(saved)
    doc = json.loads(saved.read_text())
    assert doc == s.drop.to_scenario()
    assert doc["wind"]["speed_mps"] == 6
    assert doc["name"] != "waimea-canyon-drop" and "6.0" in doc["name"]
    assert "6.0 m/s" in doc["description"] and "3 m/s" not in doc["description"]
    alt0 = s.drop.altitude_m
    click_tab(page, "Drop")
    fill(page, "Altitude AGL (m)", alt0 + 55)
    wait_for(lambda: s.drop.altitude_m == pytest.approx(alt0 + 55), 10, "the altitude edit")
    click_tab(page, "Share")
    loads = s.completed["load"]
    page.locator(f"[id='file_upload_{s.share.ul_scn._impl.uuid}']").set_input_files(str(saved))
    wait_for(lambda: s.completed["load"] == loads + 1, 15, "the scenario to load back")
    assert s.drop.altitude_m == pytest.approx(alt0)
    assert s.drop.to_scenario() == doc

    # --- an oversized DEM is refused before upload -----------------------------------------
    click_tab(page, "Drop")
    big = tmp_path / "N22W160.hgt"
    big.write_bytes(b"\0" * (MAX_UPLOAD + 1))
    page.locator(f"[id='file_upload_{dt.upload_btn._impl.uuid}']").set_input_files(str(big))
    page.get_by_text("File too large").first.wait_for(timeout=10_000)

    # --- a second tab has its own state ----------------------------------------------------
    page2 = ctx.new_page()
    page2.goto(viewer.url)
    s2 = wait_for(lambda: next((x for x in viewer.sessions.values() if x is not s), None), 30,
                  "a second session")
    assert s2.ready.wait(60), "tab 2 did not load"
    assert s2.client.client_id != s.client.client_id
    fill(page2, "Target north (m)", 123)
    wait_for(lambda: s2.drop.target_north_m == 123.0, 10, "tab 2's target edit")
    assert s.drop.target_north_m != 123.0
    assert s2.completed["fly"] == 0 and s.completed["fly"] == 1
    # A real DEM (an SRTM tile, 110 km, its centre in the sea) uploaded in tab 2: seen
    # whole first, the drop placed on land, the wind kept (speed and direction).
    wind2 = (s2.drop.wind_speed_mps, s2.drop.wind_from_deg)
    loaded = s2.completed["terrain"]
    page2.locator(f"[id='file_upload_{s2.drop_tab.upload_btn._impl.uuid}']").set_input_files(
        str(DEM))
    wait_for(lambda: s2.completed["terrain"] == loaded + 1, 120, "the uploaded terrain",
             interval=0.5)
    assert s2.terrain.kind == "uploaded" and s2.terrain.id.startswith("tr_")
    assert s2.client.scene.get_handle_by_name("/terrain/mesh") is not None
    assert s2.drop.terrain == {"uploaded": s2.terrain.id}
    assert not any(o.startswith("tr_") for o in s2.drop_tab.terrain_dd.options)
    assert s2.layers.frames[-1] == "overview"
    g = s2.grid
    assert g.north_max_m - g.north0_m > 50_000
    assert float(g.height(0.5 * (g.north0_m + g.north_max_m),
                          0.5 * (g.east0_m + g.east_max_m))) <= 0.0, "the tile's centre is sea"
    d2 = s2.drop
    assert float(g.height(d2.target_north_m, d2.target_east_m)) > 1.0, "target not on land"
    assert float(g.height(d2.handoff_north_m, d2.handoff_east_m)) > 0.0
    assert not s2.drop_tab.problems, s2.drop_tab.problems
    assert (d2.wind_speed_mps, d2.wind_from_deg) == wind2
    page2.get_by_text("Water on this terrain").first.wait_for(timeout=5000)
    assert s.terrain.id == "waimea-canyon"
    page2.wait_for_timeout(800)
    shot(page2, "07-uploaded-terrain")
    page2.close()

    assert not errors, errors
    ctx.close()
    print(f"\nviewer e2e: {time.monotonic() - t_start:.1f} s in the browser")
    # Issue 28: what Plan shows is what Fly starts on (kind, N_C, control points, FAP).
    assert plan_matches, (f"Plan drew {drawn_plan['kind']} N_C={drawn_plan['n_curves']} FAP "
                          f"{drawn_plan['final_approach_point']}; the flight started on "
                          f"{first_plan['kind']} N_C={first_plan['n_curves']} FAP "
                          f"{first_plan['final_approach_point']}")


def test_whole_drop_from_the_release_point(service, viewer, browser, tmp_path):
    """Issue 30 in the browser: a release point placed by a click, ``waimea-canyon-release``
    flown from its release point with the path coloured by phase, the phase changes, the
    pattern and the winds aloft drawn, the winds-aloft panel shown, the camera framing
    the whole drop and the CSV export carrying the phase of every point."""
    from foilpath_viewer import phases

    t_start = time.monotonic()
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    known = set(viewer.sessions)
    page.goto(viewer.url)
    s = wait_for(lambda: next((x for k, x in viewer.sessions.items() if k not in known),
                              None), 30, "a session")
    assert s.ready.wait(60), "the sample drop did not load"
    print(f"\n  [{time.monotonic() - t_start:.1f} s] session ready")
    scene = s.client.scene
    dt = s.drop_tab
    # --- the release sample: the release point drawn, the camera frames kilometres -------
    loads = s.completed["load"]
    dt.sample_dd.value = "waimea-canyon-release"
    page.get_by_role("button", name="Load sample", exact=True).click()
    wait_for(lambda: s.completed["load"] == loads + 1, 60, "the release sample")
    d = s.drop
    assert d.from_release and dt.start_dd.value == "release" and dt.rn.visible
    assert not dt.hn.visible and not dt.problems, dt.problems
    assert scene.get_handle_by_name("/drop/release") is not None
    assert scene.get_handle_by_name("/drop/handoff") is None
    far = math.hypot(d.release_north_m - d.target_north_m, d.release_east_m - d.target_east_m)
    assert s.layers.frames[-1] == "load" and s.view.size_m >= far > 2500.0
    # The winds aloft over the target (the sample's four layers), before any flight.
    assert scene.get_handle_by_name("/winds/truth") is not None
    assert s.wind_panel.truth_from[0] == pytest.approx(336.0)

    print(f"  [{time.monotonic() - t_start:.1f} s]")
    # --- fly the sample from its release point ----------------------------------------------
    click_tab(page, "Plan & Fly")
    t_fly = time.monotonic()
    page.get_by_role("button", name="Fly", exact=True).click()
    wait_for(lambda: s.completed["fly"] == 1, 120, "the release flight")
    print(f"\nviewer e2e: release flight {time.monotonic() - t_fly:.1f} s")
    fl = s.flight
    assert fl.from_release and [p["phase"] for p in fl.phases][:2] == ["deployment", "homing"]
    track = scene.get_handle_by_name("/flight/track")
    cols = {tuple(int(v) for v in c) for c in np.asarray(track.colors)[:, 0]}
    flown = {p["phase"] for p in fl.phases}
    assert {tuple(int(v) for v in draw.vertex_rgb(phases.PHASE_RGB[p]))
            for p in flown} <= cols, (cols, flown)
    assert len(cols) >= 3, "the path is coloured by phase"
    # The deployment's line starts at the release point.
    assert np.allclose(np.asarray(track.points)[0, 0], fl.release, atol=0.01)
    for name in ("/phases/marks", "/phases/labels/1/text", "/winds/truth"):
        assert scene.get_handle_by_name(name) is not None, name
    if "energy-management" in flown:
        assert scene.get_handle_by_name("/pattern/ring") is not None
    # The legend and the phases table; the winds-aloft panel with the flight's winds.
    assert "energy management" in s.fly.legend_html.content
    assert s.fly.phases_html.content.count("<tr>") == 1 + len(fl.phases)
    page.get_by_text("Winds aloft", exact=True).first.wait_for(timeout=5000)
    assert s.fly.winds_plot.visible and len(s.wind_panel.flown_h) > 0
    page.get_by_text("from (deg)", exact=True).first.wait_for(timeout=10_000)
    # Framed on the whole flight: the release point and every flown point.
    assert s.layers.frames[-1] == "fly"
    pts = np.concatenate([fl.track, fl.release[None]])
    look = s.view.look_at
    reach = np.hypot(pts[:, 0] - look[0], pts[:, 1] - look[1]).max()
    assert s.view.size_m >= 2.2 * reach - 1e-6
    # Hiding a layer clears it (the Layers panel holds the release layers too).
    s.layers.boxes["winds"].value = False
    wait_for(lambda: scene.get_handle_by_name("/winds/truth") is None, 5, "winds hidden")
    s.layers.boxes["winds"].value = True
    page.wait_for_timeout(600)
    shot(page, "11-release-flown")

    print(f"  [{time.monotonic() - t_start:.1f} s]")
    # --- the CSV export of the whole drop -----------------------------------------------------
    click_tab(page, "Share")
    s.share.export_dd.value = "csv"
    with page.expect_download() as dl:
        page.get_by_role("button", name="Export flight", exact=True).click()
    path = tmp_path / "release.csv"
    dl.value.save_as(path)
    rows = [ln.split(",") for ln in path.read_text().splitlines() if not ln.startswith("#")]
    head, body = rows[0], rows[1:]
    assert head[-1] == "phase"
    track_rows = [r for r in body if r[0] == "track"]
    assert track_rows[0][2] == "0.0" and track_rows[0][-1] == "deployment"
    assert {r[-1] for r in track_rows} == flown
    assert len(track_rows) == len(fl.t_s) + 1
    print(f"  [{time.monotonic() - t_start:.1f} s]")
    # --- "Click places: release" (the flight on screen goes stale) ------------------------
    click_tab(page, "Drop")
    page.get_by_role("button", name="release", exact=True).click()
    wait_for(lambda: dt.click_target == "release", 5, "release click mode")
    canvas = page.locator("canvas").first
    box = canvas.bounding_box()
    before = dt.last_click
    page.mouse.click(box["x"] + 0.35 * box["width"], box["y"] + 0.55 * box["height"])
    wait_for(lambda: dt.last_click is not before, 15, "the release click")
    hit = dt.last_click[2]
    assert s.drop.release_north_m == pytest.approx(hit[1], abs=0.01)
    assert s.drop.release_east_m == pytest.approx(hit[0], abs=0.01)
    assert s.drop.from_release and s.drop.release_altitude_m == d.release_altitude_m
    assert s.drop.to_scenario()["release"]["north_m"] == pytest.approx(hit[1], abs=0.01)
    assert "handoff" not in s.drop.to_scenario()
    handle = scene.get_handle_by_name("/drop/release")
    assert np.allclose(handle.position[:2], hit[:2], atol=0.02)
    page.get_by_role("button", name="off", exact=True).click()
    # An invalid release field is flagged while typing, as the other fields are.
    fill(page, "Aircraft speed (m/s)", 0)
    page.get_by_text("Aircraft speed (m/s): must be greater than 0").first.wait_for(timeout=5000)
    assert s.fly.fly_btn.disabled and s.flight_stale

    assert not errors, errors
    ctx.close()
    elapsed = time.monotonic() - t_start
    print(f"viewer e2e: whole drop {elapsed:.1f} s in the browser")


def test_release_map_in_the_browser(service, viewer, browser):
    """Issue 34 §4 in the browser: a small screen-only release map of
    ``waimea-canyon-release`` run from the Release tab through the service's job, its LAR
    draped on the terrain and its CARP, unguided CARP and run-in drawn; **Use CARP**
    makes the drop start at the CARP (the Drop tab's release fields change); a click on a
    map cell in **release** mode snaps the release point to it.  The form is set on the
    tab's handles (typing into fields is the other tests'); the browser clicks the
    tab, **Run release map** and **Use CARP**."""
    t0 = time.monotonic()
    ctx = browser.new_context(viewport=VIEWPORT)
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    known = set(viewer.sessions)
    page.goto(viewer.url)
    s = wait_for(lambda: next((x for k, x in viewer.sessions.items() if k not in known),
                              None), 30, "a session")
    assert s.ready.wait(60), "the sample drop did not load"
    loads = s.completed["load"]
    s.drop_tab.sample_dd.value = "waimea-canyon-release"
    page.get_by_role("button", name="Load sample", exact=True).click()
    wait_for(lambda: s.completed["load"] == loads + 1, 60, "the release sample")
    assert s.drop.from_release
    print(f"\n  release map test: sample loaded {time.monotonic() - t0:.1f} s")
    scene = s.client.scene
    dt, rt = s.drop_tab, s.release_tab
    before = (s.drop.release_north_m, s.drop.release_east_m)
    click_tab(page, "Release")
    rt.rel_grid.value = 5
    rt.rel_screen.value = True
    page.get_by_role("button", name="Run release map", exact=True).click()
    wait_for(lambda: rt.completed == 1, 90, "the release map", interval=0.3)
    print(f"  release map test: map drawn {time.monotonic() - t0:.1f} s")
    st = rt.release_job
    assert st.status == "done" and rt.rel_progress.value == pytest.approx(100.0)
    assert st.summary["flights"] == 0 and st.total == 25
    lay = rt.layer
    assert lay is not None and len(lay.lar) > 3 and lay.carp is not None
    for name in ("/release/lar", "/release/cells", "/release/run_in", "/release/carp/point",
                 "/release/carp/label/text", "/release/unguided/point"):
        assert scene.get_handle_by_name(name) is not None, name
    # the LAR follows the ground as drawn (never under the terrain mesh)
    under = s.mesh_surface.height(lay.lar[:, 1], lay.lar[:, 0])
    assert np.all(lay.lar[:, 2] >= np.nan_to_num(under, nan=-1e9) - 1e-6)
    assert s.layers.frames[-1] == "release"
    assert "CARP" in rt.rel_md.content and not rt.use_carp_btn.disabled
    # --- Use CARP: the drop starts there (the Drop tab's release fields) -----------------
    carp = lay.carp
    page.get_by_role("button", name="Use CARP", exact=True).click()
    wait_for(lambda: abs(s.drop.release_north_m - carp["north_m"]) < 0.01, 10,
             "the release point at the CARP")
    assert float(dt.rn.value) == pytest.approx(carp["north_m"], abs=0.01)
    assert float(dt.re.value) == pytest.approx(carp["east_m"], abs=0.01)
    assert (s.drop.release_north_m, s.drop.release_east_m) != before
    assert s.drop.from_release and s.drop.release_altitude_m == carp["altitude_m"]
    assert s.drop.release_heading_deg == pytest.approx(carp["heading_deg"] % 360.0)
    assert s.drop.to_scenario()["release"]["north_m"] == pytest.approx(carp["north_m"],
                                                                       abs=0.01)
    assert "CARP" in s.status.content
    # --- a click on a cell in release mode snaps the release point to it (the viewer's
    # click path, a ray straight down onto a cell, off its centre) ----------------------
    cell = next(c for c in lay.cells if c.kind == "screened" and c.reachable)
    off = 0.3 * lay.spacing_m
    top = float(s.grid.height_range_m[1]) + 2000.0
    dt.set_click_mode("release")
    rt.on_scene_click(SimpleNamespace(ray_origin=(cell.east_m + off, cell.north_m - off, top),
                                      ray_direction=(0.0, 0.0, -1.0)))
    assert s.drop.release_north_m == pytest.approx(cell.north_m, abs=0.01)
    assert s.drop.release_east_m == pytest.approx(cell.east_m, abs=0.01)
    assert "release map cell" in s.status.content
    dt.set_click_mode("off")
    assert not errors, errors
    ctx.close()
    print(f"viewer e2e: release map {time.monotonic() - t0:.1f} s in the browser")
