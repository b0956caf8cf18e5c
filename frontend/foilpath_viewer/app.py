"""The viewer process: a viser server with one :class:`~.session.Session` per tab.

``foilpath viewer [--host 127.0.0.1] [--port 8080] [--api http://127.0.0.1:8000]``.
viser's defaults are changed where they hurt: it binds ``127.0.0.1`` unless told, and a
busy port is an error (viser itself moves silently to the next free port: the port is
checked before starting and ``server.get_port()`` after).  The viewer never asks viser
for a share URL (that opens a tunnel to an outside server).
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time

import viser

from .replay import ReplayRenderer
from .session import Session, ViewerConfig

MAX_UPLOAD_ENV = "FOILPATH_VIEWER_MAX_UPLOAD_MB"
SAMPLE_ENV = "FOILPATH_VIEWER_SAMPLE"


class PortBusyError(RuntimeError):
    """The requested port is taken."""


def port_is_free(host: str, port: int) -> bool:
    """True if ``host:port`` can be bound now by a listening TCP socket (with
    ``SO_REUSEADDR``, as asyncio's servers set it, so connections left in TIME_WAIT by
    a previous run do not count as busy)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


class ViewerApp:
    """A running viewer.

    Parameters
    ----------
    host, port : str, int
        Where the page is served (``port`` 0: any free port).
    config : ViewerConfig

    Raises
    ------
    PortBusyError
        The port is taken.
    """

    def __init__(self, host: str, port: int, config: ViewerConfig):
        if port and not port_is_free(host, port):
            raise PortBusyError(f"cannot listen on {host}:{port}: the port is in use")
        self.config = config
        self.server = viser.ViserServer(host=host, port=port, label="Foilpath",
                                        verbose=False)
        if port and self.server.get_port() != port:
            got = self.server.get_port()
            self.server.stop()
            raise PortBusyError(f"cannot listen on {host}:{port}: the port is in use "
                                f"(viser moved to {got})")
        self.host, self.port = host, self.server.get_port()
        self.sessions: dict[int, Session] = {}
        self.renderer = ReplayRenderer()
        """One private viser server for every tab's HTML replays (started on first use)."""
        self._lock = threading.Lock()
        self.server.gui.configure_theme(control_layout="floating", control_width="large",
                                        dark_mode=False, show_share_button=False,
                                        brand_color=(230, 110, 20))
        self.server.scene.set_up_direction("+z")
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}/"

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(client, self.config, self.renderer)
        with self._lock:
            self.sessions[client.client_id] = session
        session.start()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()
        self.renderer.close()
        self.server.stop()


def config_from_env(api_url: str) -> ViewerConfig:
    mb = float(os.environ.get(MAX_UPLOAD_ENV, "100"))
    sample = os.environ.get(SAMPLE_ENV, "waimea-canyon-drop") or None
    return ViewerConfig(api_url=api_url, max_upload_bytes=int(mb * 2**20),
                        initial_sample=sample)


def viewer_main(args) -> int:
    """Entry point of ``foilpath viewer`` (``args.host``, ``args.port``, ``args.api``);
    runs until interrupted.  Returns the exit status."""
    try:
        app = ViewerApp(args.host, int(args.port), config_from_env(args.api))
    except PortBusyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"Foilpath viewer at {app.url} (service {args.api}); Ctrl-C stops it.", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0
