"""Editing scenario and campaign documents in tests."""

from __future__ import annotations

import json


def with_(doc: dict, path: str, value, sep: str = ".") -> dict:
    """Copy of ``doc`` with the ``sep``-separated ``path`` set to ``value`` (missing
    objects on the way are made)."""
    out = json.loads(json.dumps(doc))
    d = out
    keys = path.split(sep)
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value
    return out
