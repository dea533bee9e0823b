"""A summary of an MCAP recording (``motive info``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader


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

    @property
    def duration(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) / 1e9)


def read_info(path: str | Path) -> RecordingInfo:
    path = Path(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError(f"{path}: no summary section (was the recording finished?)")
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


def format_info(info: RecordingInfo) -> str:
    from datetime import UTC, datetime

    def ts(ns: int) -> str:
        return datetime.fromtimestamp(ns / 1e9, UTC).isoformat(timespec="milliseconds") if ns else "-"

    lines = [
        f"file:        {info.path} ({info.size / 1e6:.2f} MB)",
        f"duration:    {info.duration:.3f} s ({ts(info.start_ns)} .. {ts(info.end_ns)})",
        f"messages:    {info.messages} in {len(info.channels)} channels, {info.chunks} chunks "
        f"({', '.join(info.compression) or 'none'})",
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
