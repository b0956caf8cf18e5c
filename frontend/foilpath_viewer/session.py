"""One browser tab's working state and GUI.

Every tab that connects gets its own :class:`Session`: its own GUI (``client.gui``),
scene (``client.scene``), camera, drop, plan, flight, campaign and playback.  Tabs share
nothing but the service (whose stored scenarios, simulations and campaigns any tab can
read by id).  That is the viewer's sharing model: deliberate isolation, so two operators
rehearsing different drops on one viewer do not overwrite each other.
"""

from __future__ import annotations

import json
import math
import threading
import time
import traceback
from dataclasses import dataclass

import numpy as np

from . import colormaps, draw, layers, plots
from .client import ApiError, CampaignStatus, FoilpathClient, ReachStatus, TerrainInfo
from .drop import (
    ESTIMATORS,
    GUST_INTENSITIES,
    GUST_MODELS,
    Dispersions,
    DropSettings,
    campaign_from_drop,
    fap_preview,
)
from .frames import ft_from_m, kt_from_mps, world_from_local
from .heights import HeightGrid
from .reach_layer import ReachLayer, reach_layer
from .replay import ReplayContent, replay_html
from .uploads import guard_upload_size

CLICK_MODES = ("target", "hand-off", "off")
SPEEDS = ("0.5x", "1x", "2x", "5x", "10x", "20x")
PLAYBACK_FPS = 20.0
EXPORT_FORMATS = ("kml", "geojson", "csv")


@dataclass(frozen=True)
class ViewerConfig:
    """Settings of a viewer process.

    Attributes
    ----------
    api_url : str
    max_upload_bytes : int
        Largest DEM the upload button accepts (checked on the size the browser
        announces, before any byte is buffered).
    initial_sample : str or None
        Sample scenario loaded in every new tab.
    poll_s : float
        Campaign progress polling period, s.
    """

    api_url: str
    max_upload_bytes: int = 100 * 1024 * 1024
    initial_sample: str | None = "waimea-canyon-drop"
    poll_s: float = 0.5


class Session:
    """The state and GUI of one connected tab (see the module docstring)."""

    def __init__(self, client, config: ViewerConfig):
        self.client = client
        self.config = config
        self.api = FoilpathClient(config.api_url)
        self.lock = threading.RLock()
        self.closed = threading.Event()
        self.ready = threading.Event()
        """Set once the tab's lists and its initial drop are loaded."""
        self.terrain: TerrainInfo | None = None
        self.grid: HeightGrid | None = None
        self.glb: bytes | None = None
        self.drop = DropSettings()
        self.view: draw.View | None = None
        self.plan_doc: dict | None = None
        self.plan: layers.PlanLayer | None = None
        self.result: dict | None = None
        self.flight: layers.FlightLayers | None = None
        self.glyph = None
        self.glyph_scale = 1.0
        self.active_idx: int | None = None
        self.playing = False
        self.campaign: CampaignStatus | None = None
        self.campaign_layers: layers.CampaignLayers | None = None
        self.campaign_view: draw.View | None = None
        self.reach_job: ReachStatus | None = None
        self.reach_doc: dict | None = None
        self.reach_layer: ReachLayer | None = None
        self._updating = False
        self.last_click = None
        self.completed: dict[str, int] = {"plan": 0, "fly": 0, "campaign": 0, "load": 0,
                                          "terrain": 0, "reach": 0}
        """How many plans, flights, campaigns, reach maps, scenario and terrain loads this tab has
        finished drawing (tests wait on these)."""
        """(ray origin, ray direction, hit) of the last click that met the terrain."""
        self._build_gui()
        self.client.scene.on_click()(self._on_scene_click)
        self._player = threading.Thread(target=self._playback_loop, daemon=True,
                                        name=f"playback-{client.client_id}")
        self._player.start()

    # ------------------------------------------------------------------ GUI layout ----
    def _build_gui(self) -> None:
        gui = self.client.gui
        self.status = gui.add_markdown("Connecting to the service…")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Drop"):
            self._build_drop_tab(gui)
        with tabs.add_tab("Plan & Fly"):
            self._build_fly_tab(gui)
        with tabs.add_tab("Campaign"):
            self._build_campaign_tab(gui)
        with tabs.add_tab("Reach"):
            self._build_reach_tab(gui)
        with tabs.add_tab("Share"):
            self._build_share_tab(gui)

    def _build_drop_tab(self, gui) -> None:
        with gui.add_folder("Terrain"):
            self.terrain_dd = gui.add_dropdown("Terrain", ("flat",), initial_value="flat")
            self.terrain_btn = gui.add_button("Load terrain")
            self.upload_btn = gui.add_upload_button(
                "Upload DEM", hint="GeoTIFF, DTED, SRTM .hgt, .zip or .npz; "
                f"at most {self.config.max_upload_bytes / 2**20:.0f} MB")
            self.terrain_md = gui.add_markdown("")
        with gui.add_folder("Sample drops"):
            self.sample_dd = gui.add_dropdown("Sample", ("paper-nominal",))
            self.sample_btn = gui.add_button("Load sample")
        with gui.add_folder("Drop"):
            self.click_mode = gui.add_button_group("Click places", CLICK_MODES)
            self.click_md = gui.add_markdown("Click on the terrain places: **target**")
            self.tn = gui.add_number("Target north (m)", 0.0, step=1.0)
            self.te = gui.add_number("Target east (m)", 0.0, step=1.0)
            self.hn = gui.add_number("Hand-off north (m)", 0.0, step=1.0)
            self.he = gui.add_number("Hand-off east (m)", 0.0, step=1.0)
            self.alt = gui.add_number("Altitude AGL (m)", 150.0, step=1.0,
                                      hint="above the target's ground")
            self.hdg = gui.add_number("Heading (deg)", 0.0, step=1.0, min=-360.0, max=360.0)
            self.ws = gui.add_number("Wind speed (m/s)", 3.0, step=0.1, min=0.0)
            self.wd = gui.add_number("Wind from (deg)", 0.0, step=1.0, min=-360.0, max=360.0)
            self.units_md = gui.add_markdown("")
            self.gust = gui.add_dropdown("Gusts", GUST_MODELS, initial_value="none")
            self.gust_int = gui.add_dropdown("Gust intensity", GUST_INTENSITIES,
                                             initial_value="light")
            self.est = gui.add_dropdown("Wind estimator", ESTIMATORS, initial_value="true")
            self.seed = gui.add_number("Seed", 1, step=1, min=0)
        self.terrain_btn.on_click(lambda _: self._guard(self._load_selected_terrain))
        self.sample_btn.on_click(lambda _: self._guard(self._load_selected_sample))
        self.click_mode.on_click(lambda ev: self._set_click_mode(ev.target.value))
        for h in (self.tn, self.te, self.hn, self.he, self.alt, self.hdg, self.ws, self.wd,
                  self.gust, self.gust_int, self.est, self.seed):
            h.on_update(lambda _: self._inputs_changed())
        guard_upload_size(self.client, self.upload_btn, self.config.max_upload_bytes,
                          self._upload_refused)
        self.upload_btn.on_upload(lambda _: self._guard(self._upload_terrain))
        self.click_target = "target"

    def _build_fly_tab(self, gui) -> None:
        self.plan_btn = gui.add_button("Plan", hint="POST /v1/plan with the drop")
        self.plan_md = gui.add_markdown("No plan yet.")
        self.fly_btn = gui.add_button("Fly", hint="closed-loop 6DOF flight, POST /v1/simulate")
        self.fly_md = gui.add_markdown("No flight yet.")
        with gui.add_folder("Playback"):
            self.time_slider = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.1,
                                              initial_value=0.0, disabled=True)
            self.play_btn = gui.add_button("Play", disabled=True)
            self.pause_btn = gui.add_button("Pause", disabled=True)
            self.speed_dd = gui.add_dropdown("Speed", SPEEDS, initial_value="5x")
            self.time_md = gui.add_markdown("")
        with gui.add_folder("Replanning events", expand_by_default=True):
            self.events_html = gui.add_html("")
        with gui.add_folder("Plots", expand_by_default=True):
            self.plan_plot = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
            self.alt_plot = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
            self.hdg_plot = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
            self.brake_plot = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
            self.wind_plot = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
        self.plan_btn.on_click(lambda _: self._guard(self.do_plan))
        self.fly_btn.on_click(lambda _: self._guard(self.do_fly))
        self.time_slider.on_update(lambda _: self._on_time())
        self.play_btn.on_click(lambda _: self._set_playing(True))
        self.pause_btn.on_click(lambda _: self._set_playing(False))

    def _build_campaign_tab(self, gui) -> None:
        self.camp_src = gui.add_dropdown("Campaign of", ("current drop",),
                                         initial_value="current drop")
        self.camp_runs = gui.add_number("Runs", 20, min=1, step=1)
        self.camp_seed = gui.add_number("Campaign seed", 1, min=0, step=1)
        with gui.add_folder("Dispersions (current drop)"):
            self.d_radius = gui.add_number("Hand-off disc about target (m)", 0.0, min=0.0,
                                           step=10.0, hint="0 keeps the hand-off position")
            self.d_alt = gui.add_number("Altitude ± (m)", 15.0, min=0.0, step=1.0)
            self.d_hdg = gui.add_number("Heading ± (deg, about bearing to target)", 0.0,
                                        min=0.0, max=180.0, step=5.0)
            self.d_wdir = gui.add_number("Wind from ± (deg)", 20.0, min=0.0, max=180.0,
                                         step=1.0)
            self.d_wspd = gui.add_number("Wind speed ± (m/s)", 1.0, min=0.0, step=0.1)
        self.camp_btn = gui.add_button("Run campaign")
        self.camp_cancel = gui.add_button("Cancel campaign", disabled=True, color="red")
        self.camp_progress = gui.add_progress_bar(0.0, animated=False)
        self.camp_md = gui.add_markdown("No campaign yet.")
        self.camp_hist = gui.add_plotly(plots.go.Figure(), aspect=0.62, visible=False)
        self.camp_btn.on_click(lambda _: self._guard(self.do_campaign))
        self.camp_cancel.on_click(lambda _: self._guard(self.cancel_campaign))

    def _build_reach_tab(self, gui) -> None:
        self.reach_grid = gui.add_number("Positions per side", 21, min=2, max=201, step=1,
                                         hint="grid x grid hand-off positions about the "
                                         "target, sized from the glide range in this wind")
        self.reach_hdg = gui.add_number("Headings", 4, min=1, max=72, step=1,
                                        hint="hand-off headings per position, every 360/K°")
        self.reach_alts = gui.add_text("Altitudes (m)", "", hint="comma-separated, above the "
                                       "target's ground; empty: the drop's altitude")
        self.reach_btn = gui.add_button("Run reach map", hint="POST /v1/reach with the drop; "
                                        "21 x 21 x 4 takes seconds, 41 x 41 x 8 minutes")
        self.reach_cancel = gui.add_button("Cancel reach map", disabled=True, color="red")
        self.reach_progress = gui.add_progress_bar(0.0, animated=False)
        self.reach_alt_dd = gui.add_dropdown("Altitude shown", ("-",), visible=False)
        self.reach_md = gui.add_markdown("No reach map yet. With a map drawn, a click on "
                                         "the terrain in **hand-off** mode puts the hand-off "
                                         "on that cell.")
        self.reach_btn.on_click(lambda _: self._guard(self.do_reach))
        self.reach_cancel.on_click(lambda _: self._guard(self.cancel_reach))
        self.reach_alt_dd.on_update(lambda _: self._guard(self._redraw_reach))

    def _build_share_tab(self, gui) -> None:
        self.dl_scn = gui.add_button("Download scenario")
        self.ul_scn = gui.add_upload_button("Load scenario file", mime_type="application/json")
        self.save_scn = gui.add_button("Store scenario in service")
        self.export_dd = gui.add_dropdown("Export format", EXPORT_FORMATS, initial_value="kml")
        self.export_btn = gui.add_button("Export flight", disabled=True)
        self.replay_btn = gui.add_button("Save HTML replay")
        self.share_md = gui.add_markdown("")
        self.dl_scn.on_click(lambda _: self._guard(self.download_scenario))
        guard_upload_size(self.client, self.ul_scn, 2 * 2**20, self._upload_refused)
        self.ul_scn.on_upload(lambda _: self._guard(self._load_scenario_upload))
        self.save_scn.on_click(lambda _: self._guard(self.store_scenario))
        self.export_btn.on_click(lambda _: self._guard(self.export_flight))
        self.replay_btn.on_click(lambda _: self._guard(self.save_replay))

    # --------------------------------------------------------------- plumbing ---------
    def notify(self, title: str, body: str, error: bool = False) -> None:
        self.client.add_notification(title, body, color="red" if error else "blue",
                                     auto_close_seconds=None if error else 6.0,
                                     with_close_button=True)

    def _guard(self, fn, *args) -> None:
        """Run a GUI action; a refusal by the service (or bad input) is a notification
        carrying the reason, never a crash."""
        try:
            with self.lock:
                fn(*args)
        except ApiError as exc:
            what = {422: "Invalid drop", 413: "Too large", 503: "Service busy",
                    504: "Took too long", 404: "Not found", 0: "Service unreachable"}
            self.notify(what.get(exc.status, f"Refused ({exc.status})"), exc.reason, error=True)
            self.set_status(f"**{what.get(exc.status, 'Error')}**: {exc.reason}")
        except ValueError as exc:
            self.notify("Invalid input", str(exc), error=True)
        except Exception as exc:  # noqa: BLE001 - a GUI action must never kill the tab
            traceback.print_exc()
            self.notify("Viewer error", f"{type(exc).__name__}: {exc}", error=True)

    def set_status(self, text: str) -> None:
        self.status.content = text

    def start(self) -> None:
        """Fill the lists from the service and load the initial sample (in the
        background: the connect callback must return)."""
        threading.Thread(target=lambda: self._guard(self._start), daemon=True).start()

    def _start(self) -> None:
        health = self.api.health()
        terrains = self.api.terrains()
        self.terrain_dd.options = tuple(t.id for t in terrains)
        samples = self.api.samples()
        names = tuple(s["name"] for s in samples)
        if names:
            self.sample_dd.options = names
        presets = tuple(p["name"] for p in self.api.campaign_presets())
        self.camp_src.options = ("current drop",) + tuple(f"preset: {p}" for p in presets)
        self.set_status(f"Service {self.config.api_url} (version {health.get('version')}).")
        first = self.config.initial_sample
        if first and first in names:
            self.sample_dd.value = first
            self._load_sample(first)
        elif terrains:
            self._load_terrain(terrains[0].id)
        self.ready.set()

    def close(self) -> None:
        self.closed.set()
        self.api.close()

    # ------------------------------------------------------------------ terrain -------
    def _load_selected_terrain(self) -> None:
        self._load_terrain(self.terrain_dd.value, reset_drop=True)

    def _load_terrain(self, terrain_id: str, reset_drop: bool = False) -> None:
        info = self.api.terrain(terrain_id)
        grid = self.api.terrain_heights(terrain_id)
        glb = self.api.terrain_mesh(terrain_id)
        self.terrain, self.grid, self.glb = info, grid, glb
        if terrain_id not in self.terrain_dd.options:
            self.terrain_dd.options = tuple(self.terrain_dd.options) + (terrain_id,)
        self.terrain_dd.value = terrain_id
        self._clear_results()
        if reset_drop:
            st = info.suggested_target or {}
            tn, te = float(st.get("north_m", 0.0)), float(st.get("east_m", 0.0))
            wind_from = float(st.get("wind_from_deg", self.drop.wind_from_deg))
            self.drop = DropSettings(name=f"{terrain_id}-drop", terrain=info.scenario_terrain,
                                     target_north_m=tn, target_east_m=te,
                                     handoff_north_m=tn - 250.0, handoff_east_m=te,
                                     altitude_m=200.0, heading_deg=0.0,
                                     wind_speed_mps=3.0, wind_from_deg=wind_from)
        else:
            self.drop = self.drop.with_changes(terrain=info.scenario_terrain)
        lo, hi = grid.height_range_m
        self.terrain_md.content = (
            f"**{info.name}** ({info.kind}) {grid.shape[0]}×{grid.shape[1]} nodes, "
            f"{(grid.north_max_m - grid.north0_m) / 1000:.1f} × "
            f"{(grid.east_max_m - grid.east0_m) / 1000:.1f} km, heights {lo:.0f}–{hi:.0f} m "
            f"({info.datum or 'datum not stated'})")
        self._sync_fields_from_drop()
        self._redraw_terrain()
        self.completed["terrain"] += 1

    def _redraw_terrain(self) -> None:
        if self.glb is None or self.grid is None:
            return
        with self.client.atomic():
            draw.draw_terrain(self.client.scene, self.glb, self.grid, self._target_world())
        self._redraw_drop(frame=True)

    def _upload_refused(self, filename: str, size: int, limit: int) -> None:
        self.notify("File too large", f"{filename}: {size / 2**20:.1f} MB is over the "
                    f"{limit / 2**20:.0f} MB limit; nothing was uploaded.", error=True)

    def _upload_terrain(self) -> None:
        f = self.upload_btn.value
        if not f.name:
            return
        self.set_status(f"Uploading {f.name} ({len(f.content) / 2**20:.1f} MB)…")
        info = self.api.upload_terrain(f.name, f.content)
        self.notify("Terrain uploaded", f"{info.name} → {info.id}")
        self._load_terrain(info.id, reset_drop=True)
        self.set_status(f"Terrain **{info.name}** ({info.id}) loaded; place the target and "
                        "the hand-off.")

    # --------------------------------------------------------------------- drop -------
    def _load_selected_sample(self) -> None:
        self._load_sample(self.sample_dd.value)

    def _load_sample(self, name: str) -> None:
        self.apply_scenario(self.api.sample(name))

    def apply_scenario(self, doc: dict) -> None:
        """Make a scenario file the current drop (terrain included)."""
        drop = DropSettings.from_scenario(doc)
        terrain = drop.terrain
        tid = terrain.get("builtin") or terrain.get("uploaded")
        if tid is None:
            raise ValueError("terrain: over the service a scenario names a built-in or an "
                             "uploaded terrain id")
        self.drop = drop
        if self.terrain is None or self.terrain.id != tid:
            self._load_terrain(tid)
        else:
            self._clear_results()
            self._sync_fields_from_drop()
            self._redraw_drop(frame=True)
        self.set_status(f"Drop **{drop.name}** on {tid}.")
        self.completed["load"] += 1

    def _sync_fields_from_drop(self) -> None:
        d = self.drop
        self._updating = True
        try:
            self.tn.value, self.te.value = round(d.target_north_m, 2), round(d.target_east_m, 2)
            self.hn.value, self.he.value = round(d.handoff_north_m, 2), round(d.handoff_east_m, 2)
            self.alt.value, self.hdg.value = round(d.altitude_m, 2), round(d.heading_deg, 2)
            self.ws.value, self.wd.value = round(d.wind_speed_mps, 3), round(d.wind_from_deg, 2)
            if d.gust_model in GUST_MODELS:
                self.gust.value = d.gust_model
            if d.gust_intensity in GUST_INTENSITIES:
                self.gust_int.value = d.gust_intensity
            if d.estimator in ESTIMATORS:
                self.est.value = d.estimator
            self.seed.value = int(d.seed)
        finally:
            self._updating = False
        self._update_units()

    def _inputs_changed(self) -> None:
        if self._updating:
            return
        with self.lock:
            self.drop = self.drop.with_changes(
                target_north_m=float(self.tn.value), target_east_m=float(self.te.value),
                handoff_north_m=float(self.hn.value), handoff_east_m=float(self.he.value),
                altitude_m=float(self.alt.value), heading_deg=float(self.hdg.value),
                wind_speed_mps=float(self.ws.value), wind_from_deg=float(self.wd.value),
                gust_model=str(self.gust.value), gust_intensity=str(self.gust_int.value),
                estimator=str(self.est.value), seed=int(self.seed.value))
            self._update_units()
            self._redraw_drop(frame=False)

    def _update_units(self) -> None:
        d = self.drop
        self.units_md.content = (
            f"altitude {d.altitude_m:.1f} m = **{ft_from_m(d.altitude_m):.0f} ft** · wind "
            f"{d.wind_speed_mps:.2f} m/s = **{kt_from_mps(d.wind_speed_mps):.1f} kt** from "
            f"{d.wind_from_deg % 360:03.0f}°")

    def _ground(self, n: float, e: float) -> float:
        if self.grid is None:
            return 0.0
        h = self.grid.height(n, e)
        return float(h) if math.isfinite(h) else float(self.grid.height_range_m[0])

    def _target_world(self) -> np.ndarray:
        d = self.drop
        return world_from_local(d.target_north_m, d.target_east_m,
                                self._ground(d.target_north_m, d.target_east_m))

    def _redraw_drop(self, frame: bool) -> None:
        d = self.drop
        tw = self._target_world()
        hw = world_from_local(d.handoff_north_m, d.handoff_east_m, tw[2] + d.altitude_m)
        if self.view is None or frame:
            self.view = draw.view_of(tw, [hw])
        scene = self.client.scene
        with self.client.atomic():
            self._draw_drop_markers(self.view)
            if frame:
                draw.draw_scale(scene, self.view, self.grid)
        if frame:
            self._frame_camera()

    def _frame_camera(self) -> None:
        cam = self.client.camera
        # The camera's state arrives with the browser's first camera message.
        deadline = time.monotonic() + 10.0
        while cam.update_timestamp == 0.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        if cam.update_timestamp != 0.0:
            draw.frame_camera(cam, self.view)

    def _draw_drop_markers(self, view: draw.View) -> None:
        d = self.drop
        tw = self._target_world()
        hw = world_from_local(d.handoff_north_m, d.handoff_east_m, tw[2] + d.altitude_m)
        fn, fe = fap_preview(d)
        fap = world_from_local(fn, fe, self._ground(fn, fe))
        draw.draw_drop(self.client.scene, view, tw, hw, d.heading_deg, d.wind_from_deg,
                       layers.wind_label(d.wind_speed_mps, d.wind_from_deg % 360), fap,
                       self._ground(d.handoff_north_m, d.handoff_east_m))

    def _set_click_mode(self, mode: str) -> None:
        self.click_target = mode
        self.click_md.content = ("Clicks on the terrain do nothing." if mode == "off" else
                                 f"Click on the terrain places: **{mode}**")

    def _on_scene_click(self, event) -> None:
        if self.click_target == "off" or self.grid is None:
            return
        hit = self.grid.intersect_world_ray(event.ray_origin, event.ray_direction)
        if hit is None:
            self.notify("Missed the terrain", "That click does not meet the terrain grid.",
                        error=True)
            return
        e, n = float(hit[0]), float(hit[1])
        self.last_click = (np.asarray(event.ray_origin, dtype=float),
                           np.asarray(event.ray_direction, dtype=float), hit)
        if self.click_target == "hand-off" and self.reach_layer is not None:
            cell = self.reach_layer.cell_at(n, e)
            if cell is not None:
                self.place_on_reach_cell(cell.north_m, cell.east_m)
                return
        self.place(self.click_target, n, e)

    def place(self, what: str, north_m: float, east_m: float) -> None:
        """Put the target or the hand-off at a local position (what a click does)."""
        with self.lock:
            self._updating = True
            try:
                if what == "target":
                    self.tn.value, self.te.value = round(north_m, 2), round(east_m, 2)
                else:
                    self.hn.value, self.he.value = round(north_m, 2), round(east_m, 2)
            finally:
                self._updating = False
            self._inputs_changed()
            self.set_status(f"{what} placed at {north_m:.1f} N, {east_m:.1f} E m.")

    # ------------------------------------------------------------------ plan / fly ----
    def _clear_results(self) -> None:
        self.playing = False
        draw.clear(self.client.scene, "/plan", "/flight", "/campaign", "/reach")
        self.reach_layer = self.reach_doc = None
        self.plan = self.plan_doc = self.result = self.flight = None
        self.glyph = None
        self.campaign_layers = None
        self.plan_md.content = "No plan yet."
        self.fly_md.content = "No flight yet."
        self.events_html.content = ""
        for p in (self.plan_plot, self.alt_plot, self.hdg_plot, self.brake_plot,
                  self.wind_plot):
            p.visible = False
        self.time_slider.disabled = True
        self.play_btn.disabled = self.pause_btn.disabled = True
        self.export_btn.disabled = True

    def do_plan(self) -> None:
        self.set_status("Planning…")
        self._redraw_drop(frame=False)
        doc = self.api.plan(self.drop.to_scenario())
        self.plan_doc = doc
        self.plan = layers.plan_layer(doc, self._target_world()[2])
        with self.client.atomic():
            draw.draw_plan(self.client.scene, self.plan, self.view)
        self.plan_md.content = self.plan.summary_markdown()
        self.plan_plot.figure = plots.plan_profile(self.plan)
        self.plan_plot.visible = True
        self.set_status(f"Plan: {self.plan.title}.")
        self.completed["plan"] += 1

    def do_fly(self) -> None:
        self.set_status("Flying (closed loop, 6DOF)…")
        self.fly_btn.disabled = True
        note = self.client.add_notification("Flying", "closed-loop simulation running…",
                                            loading=True, with_close_button=False)
        try:
            res = self.api.simulate(self.drop.to_scenario(), histories=True)
        finally:
            note.remove()
            self.fly_btn.disabled = False
        self.result = res
        lead = (self.drop.extra.get("guidance") or {}).get("replan_lead_s")
        lead = 1.0 if lead is None else float(lead)  # null = the core's default, 1 s
        self.flight = layers.flight_layers(res, self._target_world()[2], lead,
                                           (self.drop.target_north_m, self.drop.target_east_m))
        fl = self.flight
        self.glyph_scale = max(1.0, self.view.size_m / 150.0)
        scene = self.client.scene
        draw.clear(scene, "/flight")
        with self.client.atomic():
            self.glyph = draw.draw_flight(scene, fl, self.view, self.glyph_scale)
        self.active_idx = None
        self.time_slider.max = max(fl.duration_s, 0.1)
        self.time_slider.disabled = False
        self.play_btn.disabled = self.pause_btn.disabled = False
        self.export_btn.disabled = False
        self.time_slider.value = 0.0
        self._on_time()
        n_fb = sum(1 for fp in fl.plans if fp.layer.kind in colormaps.FALLBACK_KINDS)
        self.fly_md.content = (
            f"**{res.get('id', '')}** — {fl.landing_text()}.  \n"
            f"{fl.flight_time_s:.1f} s flight, {len(fl.plans)} plans ({n_fb} fallback), "
            f"wall {res.get('wall_time_s', 0):.2f} s; glyph drawn ×{self.glyph_scale:.1f}.")
        self.events_html.content = _events_table(fl)
        self.alt_plot.figure = plots.flight_altitude(fl)
        self.hdg_plot.figure = plots.flight_heading(fl)
        self.brake_plot.figure = plots.flight_brakes(fl)
        self.wind_plot.figure = plots.flight_wind(fl)
        for p in (self.alt_plot, self.hdg_plot, self.brake_plot, self.wind_plot):
            p.visible = True
        self.set_status(f"Flight {res.get('id', '')}: miss {fl.miss_distance_m:.1f} m.")
        self.completed["fly"] += 1

    def _on_time(self) -> None:
        fl, glyph = self.flight, self.glyph
        if fl is None or glyph is None:
            return
        t = float(self.time_slider.value)
        draw.set_pose(glyph, fl, t)
        i = fl.active_plan(t)
        if i != self.active_idx:
            self.active_idx = i
            draw.highlight_plan(self.client.scene, fl, t)
        p, _ = fl.pose_at(t)
        fp = fl.plans[i] if i is not None else None
        self.time_md.content = (f"t = {t:.1f} s, altitude {p[2] - fl.ground_m:.0f} m"
                                + (f"; active plan #{fp.index} {fp.layer.title} "
                                   f"(from {fp.active_t_s:.1f} s)" if fp else ""))

    def _set_playing(self, on: bool) -> None:
        if on and self.flight is not None and self.time_slider.value >= self.time_slider.max:
            self.time_slider.value = 0.0
        self.playing = on and self.flight is not None

    def _playback_loop(self) -> None:
        last = time.monotonic()
        while not self.closed.is_set():
            time.sleep(1.0 / PLAYBACK_FPS)
            now = time.monotonic()
            dt, last = now - last, now
            if not self.playing or self.flight is None:
                continue
            speed = float(str(self.speed_dd.value).rstrip("x"))
            with self.lock:
                t = min(float(self.time_slider.value) + dt * speed, self.time_slider.max)
                self.time_slider.value = round(t, 2)
                if t >= self.time_slider.max:
                    self.playing = False

    # ---------------------------------------------------------------- campaign --------
    def _campaign_doc(self) -> dict:
        src = str(self.camp_src.value)
        runs, seed = int(self.camp_runs.value), int(self.camp_seed.value)
        if src.startswith("preset: "):
            doc = self.api.campaign_preset(src.removeprefix("preset: "))
            doc["runs"], doc["seed"] = runs, seed
            return doc
        disp = Dispersions(float(self.d_radius.value), float(self.d_alt.value),
                           float(self.d_hdg.value), float(self.d_wdir.value),
                           float(self.d_wspd.value))
        return campaign_from_drop(self.drop, runs, seed, disp)

    def do_campaign(self) -> None:
        doc = self._campaign_doc()
        if str(self.camp_src.value).startswith("preset: "):
            base = doc.get("base")
            if isinstance(base, str):
                base = self.api.sample(base)
            self.apply_scenario(base)
        st = self.api.start_campaign(doc)
        self.campaign = st
        self.campaign_layers = None
        draw.clear(self.client.scene, "/campaign")
        self.camp_hist.visible = False
        self.camp_btn.disabled = True
        self.camp_cancel.disabled = False
        self.camp_progress.value = 0.0
        self.camp_progress.animated = True
        self.camp_md.content = f"Campaign **{st.id}** {st.status}…"
        threading.Thread(target=self._poll_campaign, args=(st.id,), daemon=True).start()

    def cancel_campaign(self) -> None:
        if self.campaign is None:
            return
        st = self.api.cancel_campaign(self.campaign.id)
        self.camp_md.content = f"Campaign **{st.id}**: cancel requested ({st.status})."

    def _poll_campaign(self, cid: str) -> None:
        st = None
        while not self.closed.is_set():
            try:
                st = self.api.campaign(cid)
            except ApiError as exc:
                self.notify("Campaign", exc.reason, error=True)
                break
            self.campaign = st
            self.camp_progress.value = 100.0 * st.fraction
            self.camp_md.content = f"Campaign **{cid}** {st.status}: {st.done} / {st.total} runs"
            if st.finished:
                break
            time.sleep(self.config.poll_s)
        self.camp_btn.disabled = False
        self.camp_cancel.disabled = True
        self.camp_progress.animated = False
        if st is not None and st.finished:
            self._guard(self._show_campaign, st)

    def _show_campaign(self, st: CampaignStatus) -> None:
        runs = self.api.campaign_runs(st.id)
        summaries = st.summary or {}
        method = next(iter(summaries), None)
        summary = summaries.get(method) if method else None
        runs_m = [r for r in runs if method is None or r.get("guidance") in (method, None)]
        d = self.drop
        cl = layers.campaign_layers(runs_m, summary, (d.target_north_m, d.target_east_m),
                                    ground_fn=self.grid.height if self.grid else None,
                                    ground_m=self._target_world()[2],
                                    lift_m=0.3 * self.view.marker_m)
        self.campaign_layers = cl
        # The dispersion is metres wide on a km view: frame it on its own scale.
        cview = draw.view_of(cl.target, [cl.impacts], min_size_m=40.0)
        self.campaign_view = cview
        # The single flight's layers belong to another study and hide the cloud at this
        # scale: clear them, and redraw the drop's markers at the cloud's scale.
        self.playing = False
        self.glyph = self.flight = None
        self.time_slider.disabled = True
        self.play_btn.disabled = self.pause_btn.disabled = True
        draw.clear(self.client.scene, "/plan", "/flight")
        with self.client.atomic():
            self._draw_drop_markers(cview)
            draw.draw_campaign(self.client.scene, cl, cview)
        draw.frame_camera(self.client.camera, cview, elevation_deg=60.0)
        rows = "".join(f"| {k} | {v} |\n" for k, v in cl.summary_rows())
        self.camp_md.content = (f"Campaign **{st.id}** {st.status}"
                                + (f" ({st.error})" if st.error else "")
                                + f", {method or ''}:\n\n| | |\n|---|---|\n{rows}")
        if cl.solve_times_s.size:
            self.camp_hist.figure = plots.solve_time_histogram(cl)
            self.camp_hist.visible = True
        self.camp_progress.value = 100.0 * st.fraction
        self.set_status(f"Campaign {st.id} {st.status}: CEP50 {cl.cep50_m:.1f} m, "
                        f"CEP90 {cl.cep90_m:.1f} m over {len(cl.impacts)} impacts.")
        self.completed["campaign"] += 1

    # ------------------------------------------------------------------- reach --------
    def _reach_altitudes(self) -> list[float] | None:
        text = str(self.reach_alts.value).strip()
        if not text:
            return None
        try:
            return [float(a) for a in text.replace(";", ",").split(",") if a.strip()]
        except ValueError:
            raise ValueError(f"Altitudes (m): give numbers separated by commas, got "
                             f"{text[:40]!r}") from None

    def do_reach(self) -> None:
        st = self.api.start_reach(self.drop.to_scenario(), grid=int(self.reach_grid.value),
                                  headings=int(self.reach_hdg.value),
                                  altitudes_m=self._reach_altitudes())
        self.reach_job = st
        self.reach_btn.disabled = True
        self.reach_cancel.disabled = False
        self.reach_progress.value = 0.0
        self.reach_progress.animated = True
        self.reach_md.content = f"Reach map **{st.id}** {st.status}…"
        threading.Thread(target=self._poll_reach, args=(st.id,), daemon=True).start()

    def cancel_reach(self) -> None:
        if self.reach_job is None:
            return
        st = self.api.cancel_reach(self.reach_job.id)
        self.reach_md.content = f"Reach map **{st.id}**: cancel requested ({st.status})."

    def _poll_reach(self, rid: str) -> None:
        st = None
        while not self.closed.is_set():
            try:
                st = self.api.reach(rid)
            except ApiError as exc:
                self.notify("Reach map", exc.reason, error=True)
                break
            self.reach_job = st
            self.reach_progress.value = 100.0 * st.fraction
            self.reach_md.content = f"Reach map **{rid}** {st.status}: {st.done} / {st.total}"
            if st.finished:
                break
            time.sleep(self.config.poll_s)
        self.reach_btn.disabled = False
        self.reach_cancel.disabled = True
        self.reach_progress.animated = False
        if st is not None and st.status in ("done", "cancelled"):
            self._guard(self._show_reach, st)
        elif st is not None and st.finished:
            self.reach_md.content = (f"Reach map **{rid}** {st.status}"
                                     + (f": {st.error}" if st.error else "."))

    def _show_reach(self, st: ReachStatus) -> None:
        doc = self.api.reach_result(st.id)
        self.reach_doc = doc
        alts = [f"{a:g} m" for a in doc["grid"]["altitudes_m"]]
        self.reach_alt_dd.options = tuple(alts)
        self.reach_alt_dd.value = alts[0]
        self.reach_alt_dd.visible = len(alts) > 1
        self._redraw_reach()
        rl = self.reach_layer
        if rl is not None and len(rl.vertices):
            draw.frame_camera(self.client.camera, draw.view_of(self._target_world(),
                                                               [rl.vertices]),
                              elevation_deg=60.0)
        self.reach_progress.value = 100.0 * st.fraction
        c = (st.summary or {}).get("counts", {})
        self.set_status(f"Reach map {st.id} {st.status}: "
                        + ", ".join(f"{v} {k}" for k, v in sorted(c.items())) + " cells.")
        self.completed["reach"] += 1

    def _redraw_reach(self) -> None:
        doc = self.reach_doc
        if doc is None:
            return
        labels = list(self.reach_alt_dd.options)
        a = labels.index(self.reach_alt_dd.value) if self.reach_alt_dd.value in labels else 0
        # above the decimated terrain mesh, which departs from the height grid by metres
        lift = 0.6 * self.view.marker_m if self.view is not None else 2.0
        rl = reach_layer(doc, a, ground_fn=self.grid.height if self.grid else None,
                         target_ground_m=self._target_world()[2], lift_m=lift)
        self.reach_layer = rl
        draw.draw_reach(self.client.scene, rl)
        self.reach_md.content = rl.legend_markdown()

    def place_on_reach_cell(self, north_m: float, east_m: float) -> None:
        """Put the hand-off on a cell of the reach map (what a click on it does)."""
        self.place("hand-off", north_m, east_m)
        cell = self.reach_layer.cell_at(north_m, east_m) if self.reach_layer else None
        if cell is not None:
            self.set_status(f"hand-off on reach cell {cell.describe()}.")

    # ------------------------------------------------------------------- share --------
    def download_scenario(self) -> None:
        data = json.dumps(self.drop.to_scenario(), indent=2).encode()
        self.client.send_file_download(f"{self.drop.name}.json", data, save_immediately=True)
        self.share_md.content = f"Scenario **{self.drop.name}.json** sent ({len(data)} bytes)."

    def _load_scenario_upload(self) -> None:
        f = self.ul_scn.value
        if not f.name:
            return
        try:
            doc = json.loads(f.content.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{f.name}: not a JSON file ({exc})") from exc
        self.apply_scenario(doc)
        self.share_md.content = f"Loaded scenario **{self.drop.name}** from {f.name}."

    def store_scenario(self) -> None:
        meta = self.api.create_scenario(self.drop.to_scenario())
        self.share_md.content = f"Stored in the service as **{meta['id']}**."

    def export_flight(self) -> None:
        if not self.result or "id" not in self.result:
            raise ValueError("fly the drop first (Fly), then export it")
        fmt = str(self.export_dd.value)
        params = {}
        if self.terrain is not None and not self.terrain.georef:
            # Flat ground has no georeference: the service needs a reference point for
            # KML/GeoJSON; the CSV does without.
            if fmt != "csv":
                raise ValueError("this terrain has no georeference: export CSV, or load a "
                                 "georeferenced terrain for KML/GeoJSON")
        dl = self.api.export(self.result["id"], fmt, **params)
        self.client.send_file_download(dl.filename, dl.content, save_immediately=True)
        self.share_md.content = f"Exported **{dl.filename}** ({len(dl.content)} bytes)."

    def replay_content(self) -> ReplayContent:
        return ReplayContent(glb=self.glb, grid=self.grid, view=self.view, drop=self.drop,
                             target=self._target_world(), plan=self.plan, flight=self.flight,
                             campaign=self.campaign_layers, campaign_view=self.campaign_view,
                             glyph_scale=self.glyph_scale)

    def save_replay(self) -> None:
        if self.glb is None:
            raise ValueError("load a terrain first")
        self.set_status("Rendering the HTML replay…")
        html = replay_html(self.replay_content())
        name = f"{self.drop.name}-replay.html"
        self.client.send_file_download(name, html.encode("utf-8"), save_immediately=True)
        self.share_md.content = (f"Replay **{name}** ({len(html) / 2**20:.1f} MB): opens from "
                                 "a file, no server needed.")
        self.set_status("Replay saved.")


def _events_table(fl: layers.FlightLayers) -> str:
    head = ("<tr><th>made (s)</th><th>active (s)</th><th>reason</th><th>kind</th>"
            "<th>N_C</th><th>solve (ms)</th><th>d_err (m)</th></tr>")
    rows = []
    for r in fl.replan_rows():
        d = "" if not math.isfinite(r["d_err_m"]) else f"{r['d_err_m']:.1f}"
        rows.append(
            f"<tr><td><span style='color:{r['color']}'>&#9632;</span> {r['t_s']:.1f}</td>"
            f"<td>{r['active_t_s']:.1f}</td><td>{r['reason']}</td><td>{r['kind']}</td>"
            f"<td>{r['n_c']}</td><td>{r['solve_ms']:.1f}</td><td>{d}</td></tr>")
    other = [ev for ev in fl.events if ev.get("kind") != "plan"]
    ev_rows = "".join(f"<tr><td>{float(ev.get('t_s', 0)):.1f}</td><td colspan=6>"
                      f"{ev.get('kind', '')}: {ev.get('detail', '')}</td></tr>" for ev in other)
    style = ("<style>table.fp{font-size:11px;border-collapse:collapse;width:100%}"
             "table.fp td,table.fp th{padding:1px 4px;border-bottom:1px solid #ddd;"
             "text-align:left}</style>")
    return (f"{style}<div style='max-height:260px;overflow-y:auto'><table class='fp'>{head}"
            f"{''.join(rows)}</table><p style='font-size:11px;margin:4px 0'>Other events</p>"
            f"<table class='fp'>{ev_rows}</table></div>")
