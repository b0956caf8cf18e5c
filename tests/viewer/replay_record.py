"""Reading an HTML replay back in the tests: the viser recording it embeds (base64 of a
zstd-compressed msgpack, ``window.__VISER_EMBED_DATA__``)."""

from __future__ import annotations

import base64


def replay_record(html: str) -> dict:
    """The decoded recording of an HTML replay: ``durationSeconds``, ``messages``, ..."""
    import msgspec
    import zstandard

    b64 = html.split('window.__VISER_EMBED_DATA__="', 1)[1].split('"', 1)[0]
    raw = base64.b64decode(b64)
    inner = zstandard.ZstdDecompressor().decompress(
        raw[8:], max_output_size=int.from_bytes(raw[:8], "little"))
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])


def node_names(rec: dict) -> set[str]:
    """Scene-node names created in a decoded recording."""
    return {m[1].get("name") for m in rec["messages"] if isinstance(m[1], dict)}
