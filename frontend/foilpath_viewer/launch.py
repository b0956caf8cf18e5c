"""``make run``: the service and the viewer together, with a sample drop loaded.

Starts ``foilpath serve`` as a child process, waits until it answers ``/healthz``, starts
the viewer in this process (every new tab opens the sample drop), waits until the page
answers, prints the URL to open, and stops both on Ctrl-C.  A port already in use is a
clear error before anything starts.

``python -m foilpath_viewer.launch [--host 127.0.0.1] [--port 8080] [--api-port 8000]
[--data-dir .foilpath-data] [--sample waimea-canyon-drop]``; ``make run API_PORT=...
VIEWER_PORT=... HOST=...`` passes them on.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

import httpx

from .app import PortBusyError, ViewerApp, port_is_free
from .session import ViewerConfig

STARTUP_TIMEOUT_S = 180.0


def _wait_http(url: str, proc: subprocess.Popen | None, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"{what} exited with status {proc.returncode} while starting")
        try:
            if httpx.get(url, timeout=2.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    raise RuntimeError(f"{what} did not answer {url} within {timeout_s:.0f} s")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m foilpath_viewer.launch",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1", help="bind address of both (127.0.0.1)")
    ap.add_argument("--port", type=int, default=8080, help="viewer port (8080)")
    ap.add_argument("--api-port", type=int, default=8000, help="service port (8000)")
    ap.add_argument("--data-dir", default=os.environ.get("FOILPATH_DATA_DIR", ".foilpath-data"),
                    help="the service's data directory")
    ap.add_argument("--sample", default="waimea-canyon-drop",
                    help="sample drop every new tab opens")
    args = ap.parse_args(argv)

    for what, port in (("service", args.api_port), ("viewer", args.port)):
        if not port_is_free(args.host, port):
            flag, var = (("--api-port", "API_PORT") if what == "service"
                         else ("--port", "VIEWER_PORT"))
            print(f"error: cannot start the {what}: {args.host}:{port} is already in use "
                  f"(choose another with {flag}, or make run {var}=...)", file=sys.stderr)
            return 1
    api = f"http://{args.host}:{args.api_port}"
    cmd = [sys.executable, "-m", "foilpath.cli", "serve", "--host", args.host,
           "--port", str(args.api_port), "--data-dir", args.data_dir]
    print(f"starting the service: {' '.join(cmd[2:])}", flush=True)
    proc = subprocess.Popen(cmd)
    app = None
    try:
        _wait_http(api + "/healthz", proc, STARTUP_TIMEOUT_S, "the service")
        app = ViewerApp(args.host, args.port, ViewerConfig(api_url=api,
                                                            initial_sample=args.sample))
        _wait_http(app.url, None, 30.0, "the viewer")
        print(f"\nFoilpath is up.  Open {app.url} in a browser "
              f"(service {api}, sample drop '{args.sample}').  Ctrl-C stops both.\n",
              flush=True)
        while proc.poll() is None:
            time.sleep(0.5)
        print(f"error: the service stopped (status {proc.returncode})", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("\nstopping…", flush=True)
        return 0
    except (RuntimeError, PortBusyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        if app is not None:
            app.stop()
        _stop(proc)


if __name__ == "__main__":
    sys.exit(main())
