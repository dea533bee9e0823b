"""A summary of an MCAP recording (``motive info``)."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

log = logging.getLogger("motive.recorder")


@dataclass
class ChannelInfo:
    topic: str
    message_encoding: str
    schema: str
    schema_encoding: str
    count: int
    role: str

    def rate(self, duration: float) -> float:
        return self.count / duration if duration > 0 else 0.0


@dataclass
class RecordingInfo:
    path: str
    size: int
    start_ns: int
    end_ns: int
    messages: int
    chunks: int
    compression: list[str]
    channels: list[ChannelInfo]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False  # no summary (the recorder was killed): figures from a scan

    @property
    def duration(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) / 1e9)


class Scan:
    """The records of an MCAP file read front to back, stopping quietly where it is cut off.

    For recordings without a summary (a recorder killed with SIGKILL): every complete chunk
    before the cut is readable (the recorder flushes its chunk every few seconds).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.error = ""

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        with open(self.path, "rb") as f:
            records = StreamReader(f).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    return
                except (McapError, EOFError, ValueError, OSError) as exc:  # cut off mid-record
                    self.error = f"{type(exc).__name__} {exc}".strip()
                    return
                if isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message) and record.channel_id in self.channels:
                    ch = self.channels[record.channel_id]
                    yield self.schemas.get(ch.schema_id), ch, record


def has_summary(path: str | Path) -> bool:
    try:
        with open(path, "rb") as f:
            return make_reader(f).get_summary() is not None
    except (McapError, EOFError, ValueError):
        return False


def read_info(path: str | Path) -> RecordingInfo:
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if not has_summary(path):
        return _scan_info(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        stats = summary.statistics
        counts = stats.channel_message_counts if stats else {}
        channels = []
        for cid, ch in sorted(summary.channels.items()):
            sch = summary.schemas.get(ch.schema_id)
            channels.append(
                ChannelInfo(
                    topic=ch.topic,
                    message_encoding=ch.message_encoding,
                    schema=sch.name if sch else "",
                    schema_encoding=sch.encoding if sch else "",
                    count=counts.get(cid, 0),
                    role=ch.metadata.get("role", ""),
                )
            )
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        return RecordingInfo(
            path=str(path),
            size=path.stat().st_size,
            start_ns=stats.message_start_time if stats else 0,
            end_ns=stats.message_end_time if stats else 0,
            messages=stats.message_count if stats else 0,
            chunks=len(summary.chunk_indexes),
            compression=sorted({ci.compression or "none" for ci in summary.chunk_indexes}),
            channels=channels,
            metadata=metadata,
        )


def _scan_info(path: Path) -> RecordingInfo:
    scan = Scan(path)
    counts: dict[int, int] = {}
    start = end = 0
    for _s, ch, msg in scan.messages():
        counts[ch.id] = counts.get(ch.id, 0) + 1
        start = msg.log_time if not start else min(start, msg.log_time)
        end = max(end, msg.log_time)
    if not scan.channels and scan.error:
        raise ValueError(f"{path}: not a readable MCAP file ({scan.error})")
    channels = [
        ChannelInfo(
            topic=ch.topic,
            message_encoding=ch.message_encoding,
            schema=scan.schemas[ch.schema_id].name if ch.schema_id in scan.schemas else "",
            schema_encoding=scan.schemas[ch.schema_id].encoding if ch.schema_id in scan.schemas else "",
            count=counts.get(cid, 0),
            role=ch.metadata.get("role", ""),
        )
        for cid, ch in sorted(scan.channels.items())
    ]
    return RecordingInfo(
        path=str(path), size=path.stat().st_size, start_ns=start, end_ns=end,
        messages=sum(counts.values()), chunks=0, compression=[], channels=channels,
        metadata=scan.metadata, truncated=True,
    )


def format_info(info: RecordingInfo) -> str:
    from datetime import UTC, datetime

    def ts(ns: int) -> str:
        return datetime.fromtimestamp(ns / 1e9, UTC).isoformat(timespec="milliseconds") if ns else "-"

    lines = [
        f"file:        {info.path} ({info.size / 1e6:.2f} MB)"
        + ("  TRUNCATED: no summary (recorder killed?); figures from a scan" if info.truncated else ""),
        f"duration:    {info.duration:.3f} s ({ts(info.start_ns)} .. {ts(info.end_ns)})",
        f"messages:    {info.messages} in {len(info.channels)} channels"
        + ("" if info.truncated else
           f", {info.chunks} chunks ({', '.join(info.compression) or 'none'})"),
    ]
    for name, meta in info.metadata.items():
        lines.append(f"{name + ':':<13}" + ", ".join(f"{k}={v}" for k, v in meta.items()))
    width = max([len(c.topic) for c in info.channels] + [5])
    schemas = [f"{c.schema} ({c.schema_encoding})" if c.schema else "-" for c in info.channels]
    sw = max([len(s) for s in schemas] + [6])
    lines.append("")
    lines.append(f"{'topic':<{width}}  {'encoding':<8}  {'schema':<{sw}}  {'count':>7}  {'rate Hz':>8}")
    for c, schema in zip(info.channels, schemas, strict=True):
        lines.append(
            f"{c.topic:<{width}}  {c.message_encoding:<8}  {schema:<{sw}}  {c.count:>7}  "
            f"{c.rate(info.duration):>8.2f}"
        )
    return "\n".join(lines)
