"""Time from the robot side's ``clock`` key, and the lockstep acknowledgement."""

from __future__ import annotations

import threading
import time

from motive.bus import Bus, Received
from motive.keys import CLOCK, CLOCK_ACK
from motive.messages import Clock, ClockAck


class ClockFollower:
    """Follows the robot's clock; ``ack`` tells a lockstep robot side this service is done."""

    def __init__(self, bus: Bus, service: str | None = None) -> None:
        self._bus = bus
        self._service = service or bus.service
        self._cond = threading.Condition()
        self.last: Clock | None = None
        self._ack_pub = bus.publisher(CLOCK_ACK, service=self._service)
        bus.subscribe(CLOCK, self._on_clock)

    def _on_clock(self, item: Received[Clock]) -> None:
        with self._cond:
            self.last = item.msg
            self._cond.notify_all()

    @property
    def tick(self) -> int:
        """The newest tick seen, -1 before the first."""
        return self.last.tick if self.last else -1

    @property
    def lockstep(self) -> bool:
        return bool(self.last and self.last.mode == "lockstep")

    def wait_tick(self, after: int, timeout: float) -> Clock | None:
        """Wait for a tick greater than ``after``; None on timeout."""
        with self._cond:
            self._cond.wait_for(lambda: self.last is not None and self.last.tick > after, timeout)
            return self.last if self.last and self.last.tick > after else None

    def ack(self, tick: int) -> None:
        """Acknowledge ``tick`` (lockstep)."""
        self._ack_pub.put(ClockAck(tick=tick, service=self._service))


class AckCollector:
    """Robot side: collects ClockAcks and waits until every required service acked a tick."""

    def __init__(self, bus: Bus, required: list[str]) -> None:
        self.required = set(required)
        self._acked: dict[str, int] = {}
        self._cond = threading.Condition()
        # ordered: handled in arrival order with the robot side's command inboxes (also ordered),
        # so a command published before the ack is queued before the ack is counted
        bus.subscribe(CLOCK_ACK, self._on_ack, ordered=True, service="*")

    def _on_ack(self, item: Received[ClockAck]) -> None:
        with self._cond:
            prev = self._acked.get(item.msg.service, -1)
            self._acked[item.msg.service] = max(prev, item.msg.tick)
            self._cond.notify_all()

    def wait(self, tick: int, timeout: float) -> set[str]:
        """Wait until every required service acked ``tick``; return the ones that did not."""
        deadline = time.monotonic() + timeout

        def missing() -> set[str]:
            return {s for s in self.required if self._acked.get(s, -1) < tick}

        with self._cond:
            while missing():
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            return missing()
