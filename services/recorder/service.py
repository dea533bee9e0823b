"""The recorder as a stack service: ``python -m services.recorder --set output=run.mcap``."""

from __future__ import annotations

import threading
import time
from typing import ClassVar

from motive.recorder import Recorder
from motive.service import Service
from services.recorder.config import RecorderConfig


def resolve_output(template: str) -> str:
    return template.replace("{time}", time.strftime("%Y%m%d-%H%M%S", time.gmtime()))


class RecorderService(Service[RecorderConfig]):
    """Record keys of the bus to an MCAP file until stopped."""

    name: ClassVar[str] = "recorder"
    Config: ClassVar[type[RecorderConfig]] = RecorderConfig

    def run(self, stop: threading.Event) -> None:
        cfg = self.config
        exprs = [self._expr(k) for k in cfg.keys] or [self.bus.keys.all()]
        rec = Recorder(
            self.bus,
            resolve_output(cfg.output),
            exprs,
            queue_size=cfg.queue_size,
            image_format=cfg.image_format,
            json_views=cfg.json_views,
        )
        with rec:
            while not stop.wait(cfg.report_period):
                self.log.info("%s, queued %d", rec.stats.summary(), rec.queued())

    def _expr(self, key: str) -> str:
        prefix = self.bus.keys.prefix
        if key.startswith("/"):
            return key.lstrip("/")
        return key if key.startswith(prefix + "/") else f"{prefix}/{key}"
