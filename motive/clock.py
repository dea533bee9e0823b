"""Time from the robot side's ``clock`` key, and the lockstep acknowledgement."""

from __future__ import annotations

import threading
import time
from typing import Any, TypeVar

from motive.bus import Bus, Latest, Received
from motive.keys import CLOCK, CLOCK_ACK
from motive.messages import Clock, ClockAck

M = TypeVar("M")

# s of robot time: a sample stamped within this of the tick's end is its last (sensor periods are 0.1 s)
TICK_END_TOLERANCE = 1e-3


def tick_end(clock: Clock) -> float | None:
    """The robot time of ``clock``'s last sensor sample in lockstep (its ``sim_time``), else None.

    In lockstep the robot side publishes every sample of tick k, the last stamped at the
    clock's ``sim_time``, before ``clock`` k; a realtime robot keeps streaming.
    """
    return float(clock.sim_time) if clock.mode == "lockstep" else None


def is_sample_of(msg: Any, tick: int, end: float | None = None) -> bool:
    """Whether ``msg`` is tick ``tick``'s sample: stamped ``tick`` or later and, given the
    tick's ``end`` (:func:`tick_end`), the tick's last sample if it carries a ``stamp``."""
    if msg is None or msg.tick < tick:
        return False
    if end is None or msg.tick > tick:
        return True
    stamp = getattr(msg, "stamp", None)
    return stamp is None or stamp >= end - TICK_END_TOLERANCE


def wait_sample(latest: Latest[M], tick: int, deadline: float, end: float | None = None,
                stop: threading.Event | None = None) -> tuple[M | None, bool]:
    """Wait until ``deadline`` (``time.monotonic``) for tick ``tick``'s sample of ``latest``.

    Returns the newest sample and whether it is the one waited for (:func:`is_sample_of`).
    Subscriptions run in threads of their own, so a stream's first sample of tick k can be
    seen before its last one, or after the clock: taking the first seen made a lockstep run's
    percepts depend on the machine's load.
    """
    while True:
        seq = latest.seq  # before the read, so a sample arriving in between ends the wait at once
        m = latest.get()
        if is_sample_of(m, tick, end):
            return m, True
        left = deadline - time.monotonic()
        if left <= 0 or (stop is not None and stop.is_set()):
            return m, False
        latest.wait(min(left, 0.2), after_seq=seq)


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
