"""Play an MCAP recording back onto the bus with its original timing.

Only the wire channels (``message_encoding`` ``msgpack``) are published, byte for byte, in
``log_time`` order; the gap between two messages is the recorded gap divided by ``speed``.
Each key is published with the QoS of its KeyDef (latest keys best effort, the rest reliable).
``ns`` / ``robot`` remap the first two key chunks, so a run can be replayed into another
namespace.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh
from mcap.reader import make_reader

from motive.bus import Bus
from motive.keys import KeySpace, QoS
from motive.recorder.schemas import WIRE_ENCODING
from motive.recorder.summary import Scan, has_summary

log = logging.getLogger("motive.player")


@dataclass
class PlayStats:
    published: int = 0
    loops: int = 0
    per_key: dict[str, int] = field(default_factory=dict)
    max_lag: float = 0.0  # s, worst lateness of a publish against its scheduled time
    elapsed: float = 0.0


def recording_prefix(path: str | Path) -> tuple[str, str] | None:
    """The (ns, robot) a recording was made under, from its metadata or its first wire key."""
    meta: dict[str, dict[str, str]] = {}
    topics: list[str] = []
    if has_summary(path):
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            summary = reader.get_summary()
            assert summary is not None
            topics = [c.topic for c in summary.channels.values() if c.message_encoding == WIRE_ENCODING]
    else:
        scan = Scan(path)
        for _s, ch, _m in scan.messages():  # the recording's metadata comes before its messages
            if ch.message_encoding == WIRE_ENCODING:
                topics.append(ch.topic)
                break
        meta = scan.metadata
    rec = meta.get("motive.recording", {})
    if rec.get("ns"):
        return rec["ns"], rec.get("robot", "")
    for topic in topics:
        if topic.count("/") >= 2:
            ns, robot, _ = topic.split("/", 2)
            return ns, robot
    return None


def remap_key(key: str, ns: str | None, robot: str | None) -> str:
    if not ns and not robot:
        return key
    parts = key.split("/", 2)
    if len(parts) < 3:
        return key
    return f"{ns or parts[0]}/{robot or parts[1]}/{parts[2]}"


class Player:
    """Publish the wire channels of ``path`` through ``bus`` until done or ``stop`` is set."""

    def __init__(
        self,
        bus: Bus,
        path: str | Path,
        speed: float = 1.0,
        loop: bool = False,
        keys: list[str] | None = None,  # absolute key expressions on the *recorded* keys
        ns: str | None = None,
        robot: str | None = None,
    ) -> None:
        if speed <= 0:
            raise ValueError(f"speed must be > 0, not {speed}")
        self.bus, self.path, self.speed, self.loop = bus, Path(path), speed, loop
        self.filters = [zenoh.KeyExpr(k) for k in keys] if keys else []
        self.ns, self.robot = ns, robot
        self.stats = PlayStats()
        self._pubs: dict[str, Any] = {}

    def _selected(self, key: str) -> bool:
        if not self.filters:
            return True
        ke = zenoh.KeyExpr(key)
        return any(f.intersects(ke) for f in self.filters)

    def _publisher(self, key: str, out_key: str) -> Any:
        pub = self._pubs.get(key)
        if pub is None:
            parts = key.split("/")
            kd = None
            if len(parts) >= 3:
                try:
                    kd = KeySpace(parts[0], parts[1]).match(key)
                except ValueError:
                    kd = None
            if kd is not None and kd.qos is QoS.LATEST:
                pub = self.bus.session.declare_publisher(
                    out_key,
                    congestion_control=zenoh.CongestionControl.DROP,
                    reliability=zenoh.Reliability.BEST_EFFORT,
                    express=True,
                )
            else:
                pub = self.bus.session.declare_publisher(
                    out_key,
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    reliability=zenoh.Reliability.RELIABLE,
                )
            self._pubs[key] = pub
        return pub

    def run(self, stop: threading.Event | None = None) -> PlayStats:
        stop = stop or threading.Event()
        started = time.monotonic()
        try:
            while not stop.is_set():
                self._play_once(stop)
                self.stats.loops += 1
                if not self.loop:
                    break
        finally:
            for pub in self._pubs.values():
                try:
                    pub.undeclare()
                except Exception:  # noqa: BLE001
                    pass
            self._pubs.clear()
            self.stats.elapsed = time.monotonic() - started
        return self.stats

    def _messages(self) -> Iterator[tuple[Any, Any, Any]]:
        """Wire-channel messages in log-time order (file order if the file has no summary)."""
        if not has_summary(self.path):
            log.warning("%s has no summary (recorder killed?): playing what is readable", self.path)
            for item in Scan(self.path).messages():
                if item[1].message_encoding == WIRE_ENCODING and self._selected(item[1].topic):
                    yield item
            return
        with open(self.path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None
            topics = [
                ch.topic
                for ch in summary.channels.values()
                if ch.message_encoding == WIRE_ENCODING and self._selected(ch.topic)
            ]
            if not topics:
                log.warning("%s: no channel matches the key filter", self.path)
                return
            for item in reader.iter_messages(topics=topics, log_time_order=True):
                if item[1].message_encoding == WIRE_ENCODING:
                    yield item

    def _play_once(self, stop: threading.Event) -> None:
        t0_log: int | None = None
        t0 = 0.0
        for _schema, channel, message in self._messages():
            if t0_log is None:
                t0_log, t0 = message.log_time, time.monotonic()
            due = t0 + (message.log_time - t0_log) / 1e9 / self.speed
            wait = due - time.monotonic()
            if wait > 0 and stop.wait(wait):
                return
            if stop.is_set():
                return
            lag = time.monotonic() - due
            if lag > self.stats.max_lag:
                self.stats.max_lag = lag
            key = channel.metadata.get("key", channel.topic)
            self._publisher(key, remap_key(key, self.ns, self.robot)).put(message.data)
            self.stats.published += 1
            self.stats.per_key[key] = self.stats.per_key.get(key, 0) + 1
