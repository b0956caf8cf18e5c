"""The **Drop** tab: terrain, sample drops, the drop's fields (checked while typing) and
what a click on the terrain places (the target, the hand-off or the release point)."""

from __future__ import annotations

import math

import numpy as np

from . import draw
from .drop import STARTS, DropSettings
from .heights import land_check
from .units import ft_from_m, kt_from_mps
from .uploads import guard_upload_size
from .validation import check_drop
from .vehicles import VehicleChoice

CLICK_MODES = ("target", "hand-off", "release", "off")
"""What a click on the terrain places; placing the hand-off or the release point also
makes it where the flight starts."""
DEFAULT_HANDOFF_BACK_M = 250.0
"""A new terrain's default hand-off: this far south of the target."""
DEFAULT_ALTITUDE_M = 200.0
"""A new terrain's default hand-off altitude above the target's ground (raised to clear
the ground under the hand-off by this much too)."""
DEFAULT_RELEASE_BACK_M = 3000.0
"""A new terrain's default release point (if the operator switches to one): this far
south of the target, flying north."""


class DropTab:
    """Controller of the Drop tab of one session."""

    def __init__(self, session):
        self.s = session
        self.click_target = "target"
        self.last_click = None
        """(ray origin, ray direction, hit) of the last click that met the terrain."""
        self.problems: list = []
        """What the service would refuse in the drop now (validation while typing)."""
        self.terrain_ids: dict[str, str] = {}
        """Terrain dropdown label (the terrain's name) -> id."""
        self.vehicles = VehicleChoice()
        """The presets of ``GET /v1/vehicles`` and the loaded file's figures."""
        self._updating = False
        gui = session.client.gui
        cfg = session.config
        with gui.add_folder("Terrain"):
            self.terrain_dd = gui.add_dropdown("Terrain", ("flat",), initial_value="flat")
            self.terrain_btn = gui.add_button("Load terrain")
            self.upload_btn = gui.add_upload_button(
                "Upload DEM", hint="GeoTIFF, DTED, SRTM .hgt, .zip or .npz; "
                f"at most {cfg.max_upload_bytes / 2**20:.0f} MB")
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
            self.hdg = gui.add_number("Heading (deg)", 0.0, step=1.0)
            self.start_dd = gui.add_dropdown(
                "Flight starts at", STARTS, initial_value=STARTS[0],
                hint="hand-off: terminal guidance from there; release: the whole drop "
                "(deployment, homing, energy management, terminal, flare)")
            self.rn = gui.add_number("Release north (m)", 0.0, step=1.0, visible=False)
            self.re = gui.add_number("Release east (m)", 0.0, step=1.0, visible=False)
            self.ralt = gui.add_number("Release altitude AGL (m)", 1500.0, step=10.0,
                                       hint="above the target's ground", visible=False)
            self.rhdg = gui.add_number("Aircraft track (deg)", 0.0, step=1.0, visible=False)
            self.rspd = gui.add_number("Aircraft speed (m/s)", 65.0, step=1.0, visible=False)
            self.ropen = gui.add_number("Opening time (s)", 4.0, step=0.5, visible=False)
            self.ws = gui.add_number("Wind speed (m/s)", 3.0, step=0.1)
            self.wd = gui.add_number("Wind from (deg)", 0.0, step=1.0)
            self.units_md = gui.add_markdown("")
            self.check_md = gui.add_markdown("")
            self.gust = gui.add_dropdown("Gusts", ("none",), initial_value="none")
            self.gust_int = gui.add_dropdown("Gust intensity", ("light",),
                                             initial_value="light")
            self.est = gui.add_dropdown("Wind estimator", ("true",), initial_value="true")
            self.sensing_md = gui.add_markdown("")
            self.seed = gui.add_number("Seed", 1, step=1)
        with gui.add_folder("Vehicle"):
            self.vehicle_dd = gui.add_dropdown(
                "Vehicle", self.vehicles.options, initial_value=self.vehicles.default,
                hint="the vehicle flown: a preset (GET /v1/vehicles) or the loaded file's "
                "figures")
            self.vehicle_md = gui.add_markdown("")
        self.terrain_btn.on_click(lambda _: self.s.guard(self.load_selected_terrain))
        self.sample_btn.on_click(lambda _: self.s.guard(self.load_selected_sample))
        self.click_mode.on_click(lambda ev: self.set_click_mode(ev.target.value))
        for h in self.fields:
            h.on_update(lambda _: self.fields_changed())
        guard_upload_size(session.client, self.upload_btn, cfg.max_upload_bytes,
                          self.upload_refused)
        self.upload_btn.on_upload(lambda _: self.s.guard(self.upload_terrain))

    @property
    def fields(self) -> tuple:
        return (self.tn, self.te, self.hn, self.he, self.alt, self.hdg, self.start_dd,
                self.rn, self.re, self.ralt, self.rhdg, self.rspd, self.ropen, self.ws,
                self.wd, self.gust, self.gust_int, self.est, self.seed, self.vehicle_dd)

    def show_start_fields(self, start: str) -> None:
        """Only the fields of where the flight starts are shown (the other start point is
        not in the file)."""
        rel = start == "release"
        for h in (self.hn, self.he, self.alt, self.hdg):
            h.visible = not rel
        for h in (self.rn, self.re, self.ralt, self.rhdg, self.rspd, self.ropen):
            h.visible = rel

    def fill_vocabulary(self) -> None:
        """The dropdowns' words from the service (``GET /v1/vocabulary``)."""
        v = self.s.vocab
        self._updating = True
        try:
            if v.gust_models:
                self.gust.options = v.gust_models
            if v.gust_intensities:
                self.gust_int.options = tuple(i for i in v.gust_intensities)
            if v.estimator_kinds:
                self.est.options = v.estimator_kinds
        finally:
            self._updating = False

    def fill_vehicles(self, listing: dict) -> None:
        """The vehicle dropdown from ``GET /v1/vehicles`` (and the drop's own figures)."""
        self.vehicles = VehicleChoice.from_json(listing).with_file(
            self.vehicles.file_figures)
        self.sync_vehicle()

    def sync_vehicle(self) -> None:
        """The dropdown's entries and value, and the figures text, from the drop."""
        v = self.s.drop.vehicle
        self._updating = True
        try:
            self.vehicle_dd.options = self.vehicles.options
            label = self.vehicles.label_of(v)
            if label in self.vehicle_dd.options:
                self.vehicle_dd.value = label
        finally:
            self._updating = False
        self.vehicle_md.content = self.vehicles.describe(v)

    # ------------------------------------------------------------------ terrain -------
    def set_terrain_list(self, terrains) -> None:
        """The terrain dropdown, by name (an id only where two names are the same)."""
        names = [t.name for t in terrains]
        self.terrain_ids = {}
        for t in terrains:
            label = t.name if names.count(t.name) == 1 else f"{t.name} ({t.id})"
            self.terrain_ids[label] = t.id
        if self.terrain_ids:
            self.terrain_dd.options = tuple(self.terrain_ids)

    def _label_of(self, info) -> str:
        for label, tid in self.terrain_ids.items():
            if tid == info.id:
                return label
        label = info.name if info.name not in self.terrain_ids else f"{info.name} ({info.id})"
        self.terrain_ids[label] = info.id
        self.terrain_dd.options = tuple(self.terrain_ids)
        return label

    def load_selected_terrain(self) -> None:
        tid = self.terrain_ids.get(str(self.terrain_dd.value), str(self.terrain_dd.value))
        self.load_terrain(tid, reset_drop=True)

    def load_terrain(self, terrain_id: str, reset_drop: bool = False,
                     overview: bool = False) -> None:
        s = self.s
        info = s.api.terrain(terrain_id)
        grid = s.api.terrain_heights(terrain_id)
        glb = s.api.terrain_mesh(terrain_id)
        s.terrain, s.grid, s.glb = info, grid, glb
        s.mesh_surface = draw.terrain_surface(glb)
        self.terrain_dd.value = self._label_of(info)
        s.clear_results()
        if reset_drop:
            s.drop = self._default_drop(info, grid)
            s.drop_origin, s.drop_edited = "", False
        else:
            s.drop = s.drop.with_changes(terrain=info.scenario_terrain)
        lo, hi = grid.height_range_m
        self.terrain_md.content = (
            f"**{info.name}** ({info.kind}) {grid.shape[0]}×{grid.shape[1]} nodes, "
            f"{(grid.north_max_m - grid.north0_m) / 1000:.1f} × "
            f"{(grid.east_max_m - grid.east0_m) / 1000:.1f} km, heights {lo:.0f}–{hi:.0f} m "
            f"({info.datum or 'datum not stated'})")
        self.sync_fields_from_drop()
        s.view = None
        s.layers.fit_view()
        s.layers.redraw("terrain")
        if overview:
            s.layers.frame_overview()
        else:
            s.layers.frame(s.view, "load", force=True)
        self.validate()
        s.update_winds()
        s.completed["terrain"] += 1

    def _default_drop(self, info, grid) -> DropSettings:
        """A new terrain's drop: at its suggested target, or on land nearest the grid's
        centre (an SRTM tile's centre may be sea), with a warning about water.  The wind
        (speed and direction) and the sensing (estimator, sensors) stay the operator's."""
        s = self.s
        st = info.suggested_target or {}
        d = s.drop
        wind_from = float(st.get("wind_from_deg", d.wind_from_deg))
        if st:
            tn, te = float(st.get("north_m", 0.0)), float(st.get("east_m", 0.0))
        else:
            lc = land_check(grid)
            cn, ce = 0.5 * (grid.north0_m + grid.north_max_m), 0.5 * (grid.east0_m
                                                                       + grid.east_max_m)
            tn, te = lc.land_point or (cn, ce)
            if lc.water_fraction > 0.001 or lc.land_point is None:
                where = (f"the drop is on land at {tn:.0f} N, {te:.0f} E m"
                         if lc.land_point else "no land far enough from water and the "
                         "edges was found: the drop is at the centre")
                s.notify("Water on this terrain",
                         f"{100 * lc.water_fraction:.0f} % of {info.name} is at or below sea "
                         f"level (0 m in {info.datum or 'its datum'}): {where}.  The service "
                         "fills voids (no-data samples) by interpolation.", error=False,
                         auto_close_s=30.0)
        tg = float(grid.height(tn, te))
        hn = tn - DEFAULT_HANDOFF_BACK_M
        hg = float(grid.height(hn, te)) if grid.contains(hn, te) else tg
        alt = max(DEFAULT_ALTITUDE_M, (hg - tg) + DEFAULT_ALTITUDE_M)
        drop = DropSettings(name=f"{info.name}-drop", terrain=info.scenario_terrain,
                            target_north_m=round(tn, 2), target_east_m=round(te, 2),
                            handoff_north_m=round(hn, 2), handoff_east_m=round(te, 2),
                            release_north_m=round(tn - DEFAULT_RELEASE_BACK_M, 2),
                            release_east_m=round(te, 2), release_heading_deg=0.0,
                            altitude_m=round(alt, 1), heading_deg=0.0,
                            wind_speed_mps=d.wind_speed_mps, wind_from_deg=wind_from,
                            gust_model=d.gust_model, gust_intensity=d.gust_intensity,
                            estimator=d.estimator, seed=d.seed, vehicle=d.vehicle,
                            extra=d.sensing_extra())
        return drop.retitled("")

    def upload_refused(self, filename: str, size: int, limit: int) -> None:
        self.s.notify("File too large", f"{filename}: {size / 2**20:.1f} MB is over the "
                      f"{limit / 2**20:.0f} MB limit; nothing was uploaded.", error=True)

    def upload_terrain(self) -> None:
        f = self.upload_btn.value
        if not f.name:
            return
        s = self.s
        s.set_status(f"Uploading {f.name} ({len(f.content) / 2**20:.1f} MB)…")
        info = s.api.upload_terrain(f.name, f.content)
        warn = list(getattr(info, "warnings", None) or [])
        again = " (already stored: the same file, one terrain)" if getattr(
            info, "already_stored", False) else ""
        s.notify("Terrain uploaded", f"{f.name} is terrain {info.name}{again}"
                 + "".join(f"\n⚠ {w}" for w in warn), auto_close_s=30.0 if warn else 6.0)
        self.load_terrain(info.id, reset_drop=True, overview=True)
        s.set_status(f"Terrain **{info.name}** loaded (seen whole); the drop is at "
                     f"{s.drop.target_north_m:.0f} N, {s.drop.target_east_m:.0f} E m: "
                     "**Frame the drop** to go there, or place the target and the hand-off.")

    # --------------------------------------------------------------------- drop -------
    def load_selected_sample(self) -> None:
        self.load_sample(self.sample_dd.value)

    def load_sample(self, name: str) -> None:
        self.apply_scenario(self.s.api.sample(name))

    def apply_scenario(self, doc: dict) -> None:
        """Make a scenario file the current drop (terrain included)."""
        s = self.s
        drop = DropSettings.from_scenario(doc)
        terrain = drop.terrain
        tid = terrain.get("builtin") or terrain.get("uploaded")
        if tid is None:
            raise ValueError("terrain: over the service a scenario names a built-in or an "
                             "uploaded terrain id")
        s.drop = drop
        s.drop_origin, s.drop_edited = drop.name, False
        self.vehicles = self.vehicles.with_file(drop.vehicle)
        if s.terrain is None or s.terrain.id != tid:
            self.load_terrain(tid)
        else:
            s.clear_results()
            self.sync_fields_from_drop()
            s.layers.frame_drop("load", force=True)
            self.validate()
        s.update_winds()
        s.set_status(f"Drop **{drop.name}** on {s.terrain.name if s.terrain else tid}"
                     + (" from its release point" if drop.from_release else "") + ".")
        s.completed["load"] += 1

    def sync_fields_from_drop(self) -> None:
        d = self.s.drop
        self._updating = True
        try:
            self.tn.value, self.te.value = round(d.target_north_m, 2), round(d.target_east_m, 2)
            self.hn.value, self.he.value = round(d.handoff_north_m, 2), round(d.handoff_east_m, 2)
            self.alt.value, self.hdg.value = round(d.altitude_m, 2), round(d.heading_deg, 2)
            self.start_dd.value = d.start
            self.rn.value, self.re.value = round(d.release_north_m, 2), round(d.release_east_m, 2)
            self.ralt.value = round(d.release_altitude_m, 2)
            self.rhdg.value = round(d.release_heading_deg, 2)
            self.rspd.value, self.ropen.value = (round(d.aircraft_speed_mps, 3),
                                                 round(d.opening_time_s, 3))
            self.show_start_fields(d.start)
            self.ws.value, self.wd.value = round(d.wind_speed_mps, 3), round(d.wind_from_deg, 2)
            for handle, value in ((self.gust, d.gust_model), (self.gust_int, d.gust_intensity),
                                  (self.est, d.estimator)):
                if value in handle.options:
                    handle.value = value
            self.seed.value = int(d.seed)
        finally:
            self._updating = False
        self.sync_vehicle()
        self.update_units()

    def fields_changed(self) -> None:
        if self._updating:
            return
        s = self.s
        with s.lock:
            # Angles: the file takes [0, 360); -10 means 350.
            for h in (self.hdg, self.wd, self.rhdg):
                v = float(h.value)
                if math.isfinite(v) and not 0.0 <= v < 360.0:
                    self._updating = True
                    try:
                        h.value = round(v % 360.0, 6)
                    finally:
                        self._updating = False
            new = s.drop.with_changes(
                target_north_m=float(self.tn.value), target_east_m=float(self.te.value),
                handoff_north_m=float(self.hn.value), handoff_east_m=float(self.he.value),
                altitude_m=float(self.alt.value), heading_deg=float(self.hdg.value),
                start=str(self.start_dd.value),
                release_north_m=float(self.rn.value), release_east_m=float(self.re.value),
                release_altitude_m=float(self.ralt.value),
                release_heading_deg=float(self.rhdg.value),
                aircraft_speed_mps=float(self.rspd.value),
                opening_time_s=float(self.ropen.value),
                wind_speed_mps=float(self.ws.value), wind_from_deg=float(self.wd.value),
                gust_model=str(self.gust.value), gust_intensity=str(self.gust_int.value),
                estimator=str(self.est.value), seed=int(self.seed.value),
                vehicle=self.vehicles.vehicle_of(str(self.vehicle_dd.value), s.drop.vehicle))
            if new == s.drop:
                return
            if new.start != s.drop.start:
                self.show_start_fields(new.start)
            old_vehicle = s.drop.vehicle
            s.drop = new.retitled(s.drop_origin)
            s.drop_edited = True
            if new.vehicle != old_vehicle:
                self.vehicle_md.content = self.vehicles.describe(new.vehicle)
            self.update_units()
            self.validate()
            s.layers.redraw("drop")
            s.inputs_changed()
            s.update_winds()

    def validate(self) -> None:
        """Check the drop as the service would (schema bounds, grid, ground) and say what
        is wrong next to the fields and on the Plan & Fly tab."""
        s = self.s
        self.problems = check_drop(s.drop, s.bounds, s.grid)
        self.check_md.content = ("" if not self.problems else
                                 "**Not valid** (the service would refuse it):  \n"
                                 + "  \n".join(f"⚠ {p}" for p in self.problems))
        s.fly.set_problems(self.problems)

    def update_units(self) -> None:
        d = self.s.drop
        what = "release" if d.from_release else "hand-off"
        self.units_md.content = (
            f"{what} altitude {d.start_altitude_m:.1f} m = "
            f"**{ft_from_m(d.start_altitude_m):.0f} ft** · wind "
            f"{d.wind_speed_mps:.2f} m/s = **{kt_from_mps(d.wind_speed_mps):.1f} kt** from "
            f"{d.wind_from_deg % 360:03.0f}°")
        self.sensing_md.content = f"Guidance reads: {d.sensing_label}"

    # ------------------------------------------------------------------- clicks -------
    def set_click_mode(self, mode: str) -> None:
        self.click_target = mode
        self.click_md.content = ("Clicks on the terrain do nothing." if mode == "off" else
                                 f"Click on the terrain places: **{mode}**")

    def on_scene_click(self, event) -> None:
        s = self.s
        if self.click_target == "off" or s.grid is None:
            return
        hit = s.grid.intersect_world_ray(event.ray_origin, event.ray_direction)
        if hit is None:
            s.notify("Missed the terrain", "That click does not meet the terrain grid.",
                     error=True)
            return
        e, n = float(hit[0]), float(hit[1])
        cell = (s.reach_layer.cell_at(n, e) if self.click_target == "hand-off"
                and s.reach_layer is not None else None)
        if cell is not None:
            s.reach_tab.place_on_cell(cell.north_m, cell.east_m)
        else:
            self.place(self.click_target, n, e)
        # Recorded once the click has taken effect (tests wait on it).
        self.last_click = (np.asarray(event.ray_origin, dtype=float),
                           np.asarray(event.ray_direction, dtype=float), hit)

    def place(self, what: str, north_m: float, east_m: float) -> None:
        """Put the target, the hand-off or the release point at a local position (what a
        click does); the hand-off or the release point placed is where the flight starts
        (the release's altitude, track, speed and opening time are its fields')."""
        with self.s.lock:
            self._updating = True
            try:
                if what == "target":
                    self.tn.value, self.te.value = round(north_m, 2), round(east_m, 2)
                elif what == "release":
                    self.rn.value, self.re.value = round(north_m, 2), round(east_m, 2)
                    self.start_dd.value = "release"
                else:
                    self.hn.value, self.he.value = round(north_m, 2), round(east_m, 2)
                    self.start_dd.value = "hand-off"
            finally:
                self._updating = False
            self.fields_changed()
            extra = ""
            if what == "release":
                d = self.s.drop
                extra = (f" (the flight starts there: {d.release_altitude_m:.0f} m, track "
                         f"{d.release_heading_deg:.0f}°, {d.aircraft_speed_mps:.0f} m/s)")
            self.s.set_status(f"{what} placed at {north_m:.1f} N, {east_m:.1f} E m{extra}.")
