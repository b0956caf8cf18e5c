"""The self-contained HTML replay of a rehearsal.

viser's scene serializer records only the **shared** scene (``server.scene``), and the
viewer draws each tab into its own ``client.scene``.  So the replay is drawn again, layer
by layer through the same :func:`~foilpath_viewer.scene_layers.draw_layer` as the tab
(only the layers the tab shows; the others are named as left out), into the scene of one
private ``ViserServer`` that the viewer process keeps for replays (:class:`ReplayRenderer`:
started once, on loopback, silent, no browser ever connects; replays take turns on it).
``initial_camera`` is framed on the drop zone (without it the page opens at viser's
default camera, 3 m from the origin: blank on a km-size scene).  The glyph's flight and
the plan active along it are recorded as timed updates (``insert_sleep``), so the page
plays the flight back with viser's own player.  The page embeds viser's client build and
the recording (base64): it opens from ``file://`` with no server.
"""

from __future__ import annotations

import contextlib
import io
import threading
from dataclasses import dataclass

import numpy as np
import viser

from . import draw
from .scene_layers import LAYER_NAMES, LAYER_TITLES, SceneContent, draw_layer

REPLAY_FPS = 10.0
REPLAY_SPEED = 4.0
"""The replay plays the flight this many times faster than real time."""


@dataclass(frozen=True)
class Replay:
    """A rendered replay: the page and what it leaves out."""

    html: str
    shown: tuple[str, ...]
    left_out: tuple[str, ...]
    """Layers with content that the tab hides (so the replay does too)."""

    def describe(self) -> str:
        out = "with " + ", ".join(LAYER_TITLES[n].split(" (")[0].lower() for n in self.shown)
        if self.left_out:
            out += ("; left out (hidden in Layers): "
                    + ", ".join(LAYER_TITLES[n].split(" (")[0].lower() for n in self.left_out))
        return out


class ReplayRenderer:
    """One private viser server for every replay of a viewer process (see the module
    docstring); :meth:`render` is thread-safe."""

    def __init__(self):
        self._lock = threading.Lock()
        self._server: viser.ViserServer | None = None

    def _get_server(self) -> viser.ViserServer:
        if self._server is None:
            # viser prints on start and stop even when not verbose: keep it off the log.
            with contextlib.redirect_stdout(io.StringIO()):
                self._server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False,
                                                 label="Foilpath replay")
            self._server.scene.set_up_direction("+z")
        return self._server

    def render(self, c: SceneContent, visible) -> Replay:
        """The replay of the layers of ``c`` named in ``visible``."""
        with self._lock:
            server = self._get_server()
            scene = server.scene
            scene.reset()
            draw.configure_lighting(scene)
            shown = tuple(n for n in LAYER_NAMES if n in visible and c.has(n))
            left = tuple(n for n in LAYER_NAMES if n not in visible and c.has(n))
            glyph = None
            c0 = _at(c, 0.0)
            for name in shown:
                g = draw_layer(scene, name, c0)
                glyph = g if g is not None else glyph
            view = c.view or draw.View(np.zeros(3), 1000.0)
            draw.frame_camera(server.initial_camera, view)
            serializer = server.get_scene_serializer()
            fl = c.flight
            if fl is not None and glyph is not None and fl.duration_s > 0:
                step = REPLAY_SPEED / REPLAY_FPS
                active = c0.active_index
                for t in np.arange(0.0, fl.duration_s + step, step):
                    t = float(min(t, fl.duration_s))
                    serializer.insert_sleep(1.0 / REPLAY_FPS)
                    draw.set_pose(glyph, fl, t)
                    i = fl.active_plan(t)
                    if "replans" in shown and i != active:
                        active = i
                        draw.draw_active_replan(scene, fl, c.marker_view or view, i,
                                                c.flight_stale)
            html = serializer.as_html()
            scene.reset()
            return Replay(html, shown, left)

    def close(self) -> None:
        with self._lock:
            if self._server is not None:
                with contextlib.redirect_stdout(io.StringIO()):
                    self._server.stop()
                self._server = None


def _at(c: SceneContent, t: float) -> SceneContent:
    from dataclasses import replace
    return replace(c, t_s=t)
