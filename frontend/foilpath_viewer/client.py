"""The viewer's HTTP client of the Foilpath REST service (docs/api.md).

It is the public :mod:`foilpath_client` (httpx only: every request the viewer makes goes
through it, and errors come back as :class:`ApiError` with the service's reason in
readable form, e.g. ``handoff.altitude_m: Input should be greater than 0``), with one
difference: the terrain's height grid comes back as the viewer's
:class:`~foilpath_viewer.heights.HeightGrid` (ray picking) instead of its JSON.
"""

from __future__ import annotations

from foilpath_client import (
    ApiError,
    CampaignStatus,
    Download,
    ReachStatus,
    TerrainInfo,
    format_detail,
)
from foilpath_client import FoilpathClient as _PublicClient

from .heights import HeightGrid

__all__ = ["ApiError", "CampaignStatus", "Download", "FoilpathClient", "ReachStatus",
           "TerrainInfo", "format_detail"]


class FoilpathClient(_PublicClient):
    """:class:`foilpath_client.FoilpathClient` with the heights as a :class:`HeightGrid`."""

    def terrain_heights(self, terrain_id: str, max_nodes: int = 1_000_000) -> HeightGrid:
        return HeightGrid.from_json(super().terrain_heights(terrain_id, max_nodes))
