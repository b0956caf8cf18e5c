"""The **Share** tab: the scenario file (download, load, store), flight exports and the
self-contained HTML replay of what the Layers panel shows."""

from __future__ import annotations

import json
from dataclasses import replace

from .uploads import guard_upload_size

EXPORT_FORMATS = ("kml", "geojson", "csv")


class ShareTab:
    """Controller of the Share tab of one session."""

    def __init__(self, session):
        self.s = session
        gui = session.client.gui
        self.dl_scn = gui.add_button("Download scenario")
        self.ul_scn = gui.add_upload_button("Load scenario file", mime_type="application/json")
        self.save_scn = gui.add_button("Store scenario in service")
        self.export_dd = gui.add_dropdown("Export format", EXPORT_FORMATS, initial_value="kml")
        self.export_btn = gui.add_button("Export flight", disabled=True)
        self.replay_btn = gui.add_button("Save HTML replay",
                                         hint="the layers shown now, the flight played back")
        self.share_md = gui.add_markdown("")
        self.last_replay = None
        """The last :class:`~.replay.Replay` (what it showed and left out)."""
        self.dl_scn.on_click(lambda _: self.s.guard(self.download_scenario))
        guard_upload_size(session.client, self.ul_scn, 2 * 2**20,
                          session.drop_tab.upload_refused)
        self.ul_scn.on_upload(lambda _: self.s.guard(self.load_upload))
        self.save_scn.on_click(lambda _: self.s.guard(self.store_scenario))
        self.export_btn.on_click(lambda _: self.s.guard(self.export_flight))
        self.replay_btn.on_click(lambda _: self.s.guard(self.save_replay))

    def download_scenario(self) -> None:
        d = self.s.drop
        data = json.dumps(d.to_scenario(), indent=2).encode()
        self.s.client.send_file_download(f"{d.name}.json", data, save_immediately=True)
        self.share_md.content = f"Scenario **{d.name}.json** sent ({len(data)} bytes)."

    def load_upload(self) -> None:
        f = self.ul_scn.value
        if not f.name:
            return
        try:
            doc = json.loads(f.content.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{f.name}: not a JSON file ({exc})") from exc
        self.s.drop_tab.apply_scenario(doc)
        self.share_md.content = f"Loaded scenario **{self.s.drop.name}** from {f.name}."

    def store_scenario(self) -> None:
        meta = self.s.api.create_scenario(self.s.drop.to_scenario())
        self.share_md.content = f"Stored in the service as **{meta['id']}**."

    def export_flight(self) -> None:
        s = self.s
        if not s.result or "id" not in s.result:
            raise ValueError("fly the drop first (Fly), then export it")
        fmt = str(self.export_dd.value)
        if s.terrain is not None and not s.terrain.georef and fmt != "csv":
            # Flat ground has no georeference: KML/GeoJSON need one; the CSV does without.
            raise ValueError("this terrain has no georeference: export CSV, or load a "
                             "georeferenced terrain for KML/GeoJSON")
        dl = s.api.export(s.result["id"], fmt)
        s.client.send_file_download(dl.filename, dl.content, save_immediately=True)
        self.share_md.content = f"Exported **{dl.filename}** ({len(dl.content)} bytes)."

    def save_replay(self) -> None:
        s = self.s
        if s.glb is None:
            raise ValueError("load a terrain first")
        s.set_status("Rendering the HTML replay…")
        # At the drop zone's scale (the flight is what plays back), whatever the tab frames.
        rp = s.renderer.render(replace(s.content(), marker_view=None), s.layers.visible)
        self.last_replay = rp
        name = f"{s.drop.name}-replay.html"
        s.client.send_file_download(name, rp.html.encode("utf-8"), save_immediately=True)
        self.share_md.content = (f"Replay **{name}** ({len(rp.html) / 2**20:.1f} MB, "
                                 f"{rp.describe()}): opens from a file, no server needed.")
        if rp.left_out:
            s.notify("Replay saved without some layers", rp.describe().split("; ", 1)[-1])
        s.set_status("Replay saved.")
