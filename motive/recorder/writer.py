"""The MCAP recorder: every sample on a set of key expressions, with its key, schema and times.

Samples are taken in Zenoh's callback threads and only queued there (a bounded queue: when it
is full the sample is *dropped and counted*, never blocking Zenoh). One writer thread decodes
each sample against its key's schema (a payload that does not fit is counted as rejected and
logged, and still written to the wire channel, since that is what was on the bus), writes the
wire channel (MessagePack, exact bytes) and the JSON view channel (see
:mod:`motive.recorder.schemas`), chunked, zstd-compressed, indexed, with CRCs.

Times: ``log_time`` = the local receive time (UNIX ns); ``publish_time`` = the Zenoh timestamp
of the sample (set by the router) if there is one, else the receive time.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import zenoh
from mcap.writer import CompressionType, IndexType, Writer

from motive.bus import Bus
from motive.keys import KeyDef, KeySpace
from motive.messages import DecodeError, Image, decode
from motive.recorder import schemas as S

log = logging.getLogger("motive.recorder")

LIBRARY = "motive-recorder"


@dataclass
class KeyStats:
    written: int = 0
    dropped: int = 0
    rejected: int = 0
    bytes: int = 0
    schema: str = ""


@dataclass
class RecorderStats:
    """What the recorder saw; ``received = written + dropped + queued``."""

    received: int = 0
    written: int = 0
    dropped: int = 0  # queue overflow: taken from Zenoh but never written
    rejected: int = 0  # payloads that do not fit their key's schema (written raw, no JSON view)
    unknown: int = 0  # samples on keys that are not in the contract (written raw)
    errors: int = 0  # failures of the writer itself (logged)
    bytes_written: int = 0  # wire payload bytes
    started: float = 0.0  # monotonic
    stopped: float = 0.0
    per_key: dict[str, KeyStats] = field(default_factory=dict)

    @property
    def elapsed(self) -> float:
        end = self.stopped or time.monotonic()
        return max(1e-9, end - self.started) if self.started else 0.0

    def rate(self) -> float:
        """Messages written per second since the start."""
        return self.written / self.elapsed if self.started else 0.0

    def summary(self) -> str:
        return (
            f"received {self.received}, written {self.written}, dropped {self.dropped}, "
            f"rejected {self.rejected}, unknown {self.unknown}, errors {self.errors}; "
            f"{self.rate():.1f} msg/s, {self.bytes_written / self.elapsed / 1e6:.2f} MB/s "
            f"over {self.elapsed:.1f} s"
        )


@dataclass
class _Channels:
    wire: int
    view: int = 0  # 0: no JSON view
    depth: int = 0
    kd: KeyDef | None = None
    seq: int = 0


class Recorder:
    """Record ``exprs`` (absolute key expressions) from ``bus`` to the MCAP file ``output``.

    Use as a context manager or call :meth:`start` and :meth:`close`.
    """

    def __init__(
        self,
        bus: Bus,
        output: str | Path,
        exprs: list[str] | None = None,
        queue_size: int = 10000,
        image_format: str = "jpeg",  # jpeg, png, or none (no foxglove image view)
        json_views: bool = True,
        chunk_size: int = 1 << 20,
        flush_period: float = 2.0,  # s: close the open chunk and flush the file at least this often
    ) -> None:
        self.bus = bus
        self.output = Path(output)
        self.exprs = list(exprs) if exprs else [bus.keys.all()]
        self.image_format = image_format
        self.json_views = json_views
        self.chunk_size = chunk_size
        self.flush_period = flush_period
        self.stats = RecorderStats()
        self._q: queue.Queue[tuple[str, bytes, int, int] | None] = queue.Queue(queue_size)
        self._lock = threading.Lock()
        self._subs: list[Any] = []
        self._thread: threading.Thread | None = None
        self._accepting = False
        self._fh: BinaryIO | None = None
        self._writer: Writer | None = None
        self._channels: dict[str, _Channels] = {}
        self._schema_ids: dict[str, int] = {}
        self._keyspaces: dict[str, KeySpace | None] = {}

    # --- lifecycle ------------------------------------------------------------
    def __enter__(self) -> Recorder:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        self.output.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.output, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(
            self._fh,
            chunk_size=self.chunk_size,
            compression=CompressionType.ZSTD,
            index_types=IndexType.ALL,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
            enable_crcs=True,
            enable_data_crcs=True,
        )
        self._writer.start(profile="", library=LIBRARY)
        self._writer.add_metadata(
            "motive.recording",
            {
                "ns": self.bus.config.ns,
                "robot": self.bus.config.robot,
                "keys": ",".join(self.exprs),
                "started_unix": f"{time.time():.6f}",
            },
        )
        self._fh.flush()  # header and metadata on disk at once: a killed recorder leaves a scan-able file
        self.stats.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()
        self._accepting = True
        for expr in self.exprs:
            self._subs.append(self.bus.session.declare_subscriber(expr, self._on_sample))
        log.info("recording %s to %s", ", ".join(self.exprs), self.output)

    def close(self) -> RecorderStats:
        """Stop receiving, write what is queued, finish the file (summary, indexes, CRCs)."""
        if self._writer is None:
            return self.stats
        self._accepting = False
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:  # noqa: BLE001 - the session may be closing
                pass
        self._subs.clear()
        self._q.put(None)
        if self._thread is not None:
            self._thread.join()
        self.stats.stopped = time.monotonic()
        s = self.stats
        self._writer.add_metadata(
            "motive.recorder_stats",
            {
                "received": str(s.received),
                "written": str(s.written),
                "dropped": str(s.dropped),
                "rejected": str(s.rejected),
                "unknown": str(s.unknown),
                "errors": str(s.errors),
                "elapsed_s": f"{s.elapsed:.3f}",
                "write_rate_msg_s": f"{s.rate():.1f}",
            },
        )
        self._writer.finish()
        assert self._fh is not None
        self._fh.close()
        self._writer = None
        log.info("recording finished: %s", s.summary())
        return s

    def queued(self) -> int:
        return self._q.qsize()

    # --- zenoh side (callback threads): queue only ---------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        if not self._accepting or sample.kind != zenoh.SampleKind.PUT:
            return
        recv = time.time_ns()
        ts = sample.timestamp
        pub = ts.get_time_as_ntp64().as_nanos() if ts is not None else recv
        key = str(sample.key_expr)
        item = (key, sample.payload.to_bytes(), recv, pub)
        with self._lock:
            self.stats.received += 1
            try:
                self._q.put_nowait(item)
            except queue.Full:
                self.stats.dropped += 1
                ks = self.stats.per_key.setdefault(key, KeyStats())
                ks.dropped += 1
                if ks.dropped == 1 or ks.dropped % 1000 == 0:
                    log.warning("queue full: dropped %d sample(s) on '%s'", ks.dropped, key)

    # --- writer thread --------------------------------------------------------
    def _run(self) -> None:
        # A slow stream may take minutes to fill a chunk: flushing every ``flush_period`` bounds
        # what a crash (SIGKILL, power loss) can cost; the readable part stays playable.
        last_flush = time.monotonic()
        dirty = False
        while True:
            try:
                item = self._q.get(timeout=min(0.5, self.flush_period))
            except queue.Empty:
                item = False
            if item is None:
                return
            if item:
                try:
                    self._write(*item)
                    dirty = True
                except Exception:  # noqa: BLE001 - the writer thread must survive anything
                    self.stats.errors += 1
                    log.exception("could not write a sample on '%s'", item[0])
            if dirty and time.monotonic() - last_flush >= self.flush_period:
                self._flush()
                last_flush, dirty = time.monotonic(), False

    def _flush(self) -> None:
        flush = getattr(self._writer, "flush", None)  # mcap >= 1.2: ends the chunk in progress
        try:
            if flush is not None:
                flush()
            elif self._fh is not None:
                self._fh.flush()
        except Exception:  # noqa: BLE001
            self.stats.errors += 1
            log.exception("could not flush %s", self.output)

    def _keyspace(self, key: str) -> KeySpace | None:
        prefix = "/".join(key.split("/", 2)[:2])
        if prefix not in self._keyspaces:
            parts = prefix.split("/")
            try:
                self._keyspaces[prefix] = KeySpace(parts[0], parts[1]) if len(parts) == 2 else None
            except ValueError:
                self._keyspaces[prefix] = None
        return self._keyspaces[prefix]

    def _schema_id(self, name: str, data: bytes) -> int:
        sid = self._schema_ids.get(name)
        if sid is None:
            assert self._writer is not None
            sid = self._writer.register_schema(name, S.SCHEMA_ENCODING, data)
            self._schema_ids[name] = sid
        return sid

    def _channels_for(self, key: str) -> _Channels:
        ch = self._channels.get(key)
        if ch is not None:
            return ch
        assert self._writer is not None
        ks = self._keyspace(key)
        kd = ks.match(key) if ks else None
        meta = {"key": key}
        if kd is None or kd.schema is None:
            ch = _Channels(self._writer.register_channel(key, S.WIRE_ENCODING, 0, {**meta, "role": "wire"}))
        else:
            sid = self._schema_id(kd.schema.SCHEMA, S.json_schema_bytes(kd.schema))
            wire = self._writer.register_channel(
                key, S.WIRE_ENCODING, sid, {**meta, "role": "wire", "qos": kd.qos.value}
            )
            ch = _Channels(wire, kd=kd)
            if self.json_views:
                if kd.schema is Image:
                    if self.image_format != "none":
                        isid = self._schema_id(
                            "foxglove.CompressedImage", S.json_bytes(S.COMPRESSED_IMAGE_SCHEMA)
                        )
                        ch.view = self._writer.register_channel(
                            S.view_topic(key), S.VIEW_ENCODING, isid, {**meta, "role": "view"}
                        )
                else:
                    ch.view = self._writer.register_channel(
                        S.view_topic(key), S.VIEW_ENCODING, sid, {**meta, "role": "view"}
                    )
        self._channels[key] = ch
        self.stats.per_key.setdefault(key, KeyStats()).schema = (
            kd.schema.SCHEMA if kd is not None and kd.schema is not None else ""
        )
        return ch

    def _write(self, key: str, payload: bytes, recv: int, pub: int) -> None:
        w = self._writer
        assert w is not None
        ch = self._channels_for(key)
        ch.seq += 1
        w.add_message(ch.wire, log_time=recv, data=payload, publish_time=pub, sequence=ch.seq)
        st = self.stats
        ks = st.per_key[key]
        st.written += 1
        st.bytes_written += len(payload)
        ks.written += 1
        ks.bytes += len(payload)
        if ch.kd is None:
            st.unknown += 1
            return
        assert ch.kd.schema is not None
        try:
            msg = decode(payload, ch.kd.schema, key)
        except DecodeError as exc:
            st.rejected += 1
            ks.rejected += 1
            if ks.rejected <= 10 or ks.rejected % 1000 == 0:
                log.warning("rejected (%d on this key): %s", ks.rejected, exc)
            return
        if not ch.view:
            return
        if isinstance(msg, Image):
            view = S.compressed_image_json(msg, self.image_format)
            if view is not None:
                w.add_message(ch.view, log_time=recv, data=view, publish_time=pub, sequence=ch.seq)
            depth = S.depth_image_json(msg)
            if depth is not None:
                if not ch.depth:
                    rsid = self._schema_id("foxglove.RawImage", S.json_bytes(S.RAW_IMAGE_SCHEMA))
                    ch.depth = w.register_channel(
                        S.view_topic(key) + "/depth", S.VIEW_ENCODING, rsid,
                        {"key": key, "role": "view"},
                    )
                w.add_message(ch.depth, log_time=recv, data=depth, publish_time=pub, sequence=ch.seq)
        else:
            w.add_message(ch.view, log_time=recv, data=S.message_json(msg), publish_time=pub, sequence=ch.seq)
