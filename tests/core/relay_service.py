"""A tiny service used by the bus tests: relays ClockAcks from ``src`` to ``relay``.

It runs on the real service runner, so the tests exercise config, signals, health
token and clean shutdown too. On exit it prints its bus counters as JSON.
"""

from __future__ import annotations

import json
import threading

import msgspec

from motive import keys as K
from motive.messages import ClockAck
from motive.service import Service, main


class RelayConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    source: str = "src"  # service name of the acks to relay
    delay: float = 0.0  # s to sleep per message (to test backpressure)


class Relay(Service[RelayConfig]):
    """Relay ClockAcks (test service)."""

    name = "relay"
    Config = RelayConfig

    def run(self, stop: threading.Event) -> None:
        inbox = self.bus.inbox(K.CLOCK_ACK, service=self.config.source)
        out = self.bus.publisher(K.CLOCK_ACK, service="relay")
        while not stop.is_set():
            item = inbox.get(timeout=0.1)
            if item is not None:
                out.put(ClockAck(tick=item.msg.tick, service="relay"))
        print("STATS " + json.dumps(self.bus.stats()), flush=True)


if __name__ == "__main__":
    raise SystemExit(main(Relay))
