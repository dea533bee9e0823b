"""A recording's wire messages by key and tick, for offline analysis (reproducibility, timing)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgpack
from mcap.reader import make_reader

from motive.recorder.schemas import WIRE_ENCODING


def wire_messages(path: str | Path) -> Iterator[tuple[str, int, Any]]:
    """(key relative to ``<ns>/<robot>/``, log time in ns, the message as plain data) of each
    wire message of the recording, in the file's order."""
    with open(path, "rb") as f:
        for _, ch, msg in make_reader(f).iter_messages():
            if ch.message_encoding != WIRE_ENCODING or ch.topic.count("/") < 2:
                continue
            yield ch.topic.split("/", 2)[2], msg.log_time, msgpack.unpackb(msg.data)


def by_tick(path: str | Path) -> dict[str, dict[int, list[Any]]]:
    """key -> tick -> its messages (plain data), in the file's order; messages without a
    ``tick`` field under -1."""
    out: dict[str, dict[int, list[Any]]] = defaultdict(lambda: defaultdict(list))
    for key, _, data in wire_messages(path):
        tick = data.get("tick", -1) if isinstance(data, dict) else -1
        out[key][int(tick)].append(data)
    return out
