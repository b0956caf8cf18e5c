"""Service settings from ``FOILPATH_*`` environment variables (docs/api.md, "Settings")."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, create_model
from pydantic_settings import BaseSettings, SettingsConfigDict

from .limits import LIMITS, limits_doc


def _cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


class _Settings(BaseSettings):
    """Everything the service can be told but its limits (:data:`~foilpath_api.limits.LIMITS`
    adds those); each field is ``FOILPATH_<NAME>``.  Times are s, sizes MB, as in
    docs/api.md."""

    model_config = SettingsConfigDict(env_prefix="FOILPATH_", extra="ignore")

    data_dir: Path = Path("./.foilpath-data")
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    workers: int = Field(default_factory=_cpus, ge=1, le=256)
    queue_limit: int = Field(16, ge=0, le=100_000)
    queue_timeout_s: float = Field(10.0, gt=0.0)
    retry_after_s: int = Field(1, ge=1, le=3600)
    plan_timeout_s: float = Field(10.0, gt=0.0)
    simulate_timeout_s: float = Field(300.0, gt=0.0)
    terrain_timeout_s: float = Field(120.0, gt=0.0)
    api_token: str | None = None
    cors_origins: str = "http://127.0.0.1:8080,http://localhost:8080"
    max_upload_mb: float = Field(100.0, gt=0.0)
    max_body_mb: float = Field(2.0, gt=0.0)
    campaign_executor: Literal["local", "dask", "serial"] = "local"
    campaign_workers: int = Field(default_factory=_cpus, ge=1, le=256)
    dask_scheduler: str | None = None
    max_concurrent_campaigns: int = Field(1, ge=1, le=64)
    access_log: bool = False
    warm_workers: bool = True

    @property
    def cors_origin_list(self) -> list[str]:
        return [o.strip() for o in self.cors_origins.split(",") if o.strip()]

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1024 * 1024)

    @property
    def max_body_bytes(self) -> int:
        return int(self.max_body_mb * 1024 * 1024)

    def limits(self) -> dict:
        """The limits a client may want to know (``GET /v1/limits``)."""
        return {**limits_doc(self), "max_upload_bytes": self.max_upload_bytes,
                "max_body_bytes": self.max_body_bytes, "plan_timeout_s": self.plan_timeout_s,
                "simulate_timeout_s": self.simulate_timeout_s, "workers": self.workers,
                "queue_limit": self.queue_limit}


Settings = create_model(
    "Settings", __base__=_Settings, __module__=__name__,
    __doc__="The service's settings: :class:`_Settings` plus one field per service limit "
    "(``FOILPATH_MAX_DT_S``, ...; :data:`foilpath_api.limits.LIMITS`).",
    **{lim.name: (lim.type, lim.settings_field()) for lim in LIMITS})
