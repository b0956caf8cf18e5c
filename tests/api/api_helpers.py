"""Helpers shared by the REST service tests."""

from __future__ import annotations

import time

import numpy as np

from doc_helpers import with_  # noqa: F401  (the API tests import it from here)
from foilpath_api.live import free_port, start_service, stop_service, wait_up  # noqa: F401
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
