"""Helpers shared by the REST service tests."""

from __future__ import annotations

import time

import numpy as np

from doc_helpers import with_  # noqa: F401  (the API tests import it from here)
from foilpath_api.settings import Settings

VIEWER = "http://127.0.0.1:8080"


def make_settings(tmp, **over) -> Settings:
    base = dict(data_dir=tmp, workers=1, campaign_executor="serial", campaign_workers=1,
                max_upload_mb=1.0, cors_origins=VIEWER, queue_timeout_s=30.0,
                api_token=None)
    base.update(over)
    return Settings(**base)




def write_geotiff(path, n: int = 40, spacing_deg: float = 0.0005, lat0: float = 36.0,
                  lon0: float = -84.0) -> None:
    """A small WGS84 GeoTIFF: a plane rising to the east (100 m + 1 m per column)."""
    import rasterio
    from rasterio.transform import from_origin

    h = (100.0 + np.arange(n)[None, :] + 0.0 * np.arange(n)[:, None]).astype("float32")
    tr = from_origin(lon0, lat0 + n * spacing_deg, spacing_deg, spacing_deg)
    with rasterio.open(path, "w", driver="GTiff", height=n, width=n, count=1,
                       dtype="float32", crs="EPSG:4326", transform=tr) as ds:
        ds.write(h, 1)


def wait_campaign(client, cid: str, timeout_s: float = 240.0) -> dict:
    t_end = time.monotonic() + timeout_s
    while True:
        st = client.get(f"/v1/campaigns/{cid}").json()
        if st["status"] not in ("queued", "running") or time.monotonic() > t_end:
            return st
        time.sleep(0.1)


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(port: int, data_dir, extra_env: dict | None = None):
    """``foilpath serve`` as a subprocess (one worker, serial campaigns, no token)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "FOILPATH_CAMPAIGN_EXECUTOR": "serial", "MPLBACKEND": "Agg",
           **(extra_env or {})}
    env.pop("FOILPATH_API_TOKEN", None)
    return subprocess.Popen([sys.executable, "-m", "foilpath.cli", "serve", "--port", str(port),
                             "--data-dir", str(data_dir), "--workers", "1"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait_up(base: str, proc, timeout_s: float = 120.0) -> None:
    import httpx

    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {proc.stderr.read().decode()[-2000:]}")
        try:
            if httpx.get(f"{base}/healthz", timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise AssertionError("server did not come up")


def stop_service(proc) -> None:
    import signal

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except Exception:
            proc.kill()
            proc.wait(10)
