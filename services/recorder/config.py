"""Config of the recorder service (defaults: services/recorder/config.yaml)."""

from __future__ import annotations

from typing import Literal

import msgspec


class RecorderConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    # MCAP file to write; {time} is replaced by the UTC start time (YYYYmmdd-HHMMSS)
    output: str = "runs/recordings/motive-{time}.mcap"
    # key expressions relative to <ns>/<robot>; empty: everything under <ns>/<robot>/**
    keys: list[str] = []
    # samples queued between Zenoh and the writer before new ones are dropped (and counted)
    queue_size: int = 10000
    # view of rgb8 images for Foxglove (foxglove.CompressedImage), or none
    image_format: Literal["jpeg", "png", "none"] = "jpeg"
    # write the JSON view channels next to the MessagePack ones
    json_views: bool = True
    # seconds between the progress lines in the log (write rate, dropped)
    report_period: float = 10.0
