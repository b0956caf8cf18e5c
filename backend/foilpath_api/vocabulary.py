"""``GET /v1/vocabulary``: the words a client builds its forms and legends from.

Every list is read from the core's own declarations (plan kinds, fallback kinds,
profiles, the scenario schema's gust models and estimator kinds, the campaign file's
default dispersions), so a client never keeps a copy that can drift.
"""

from __future__ import annotations

import typing

from fastapi import APIRouter

from foilpath.campaign.spec import Dispersions
from foilpath.guidance.plan import PLAN_KINDS
from foilpath.scenario import EstimatorSpec, GustSpec
from foilpath.sim.results import FALLBACK_KINDS
from foilpath.sim.settings import PROFILES

router = APIRouter()


def _literal_values(model, field: str) -> list[str]:
    """The values of a pydantic ``Literal[...]`` field (``None`` left out)."""
    ann = model.model_fields[field].annotation
    out: list[str] = []
    for arg in typing.get_args(ann) or ():
        out.extend(str(v) for v in (typing.get_args(arg) or (arg,)) if v is not None
                   and not isinstance(v, type))
    return out or [str(v) for v in typing.get_args(ann)]


@router.get("/v1/vocabulary", tags=["service"])
async def vocabulary() -> dict:
    """Plan kinds, fallback kinds, estimator kinds, gust models, guidance profiles and
    the default ``dispersions`` object of a campaign file."""
    return {"plan_kinds": list(PLAN_KINDS), "fallback_kinds": list(FALLBACK_KINDS),
            "estimator_kinds": _literal_values(EstimatorSpec, "kind"),
            "gust_models": _literal_values(GustSpec, "model"),
            "profiles": list(PROFILES),
            "campaign_dispersions": Dispersions().model_dump(mode="json")}
