"""The rosbridge connection (roslibpy): topics by name, publishing only while connected.

roslibpy queues messages sent while disconnected and flushes them on reconnection; for a
robot that would replay stale motor commands, so :meth:`RosLink.publish` drops (and
counts) what it cannot send now.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import roslibpy
from roslibpy.core import RosTimeoutError

log = logging.getLogger("baxter_bridge.ros")


class RosLink:
    """One rosbridge websocket connection with its topics."""

    def __init__(self, url: str, max_retry_delay: float = 5.0) -> None:
        self.url = url
        self._ready = threading.Event()
        self._topics: dict[str, roslibpy.Topic] = {}
        self.dropped = 0  # publishes not sent because the link was down
        self.ros = roslibpy.Ros(host=url)
        # twisted's ReconnectingClientFactory backs off up to an hour by default; a robot link
        # must come back within seconds of rosbridge coming back
        self.ros.factory.maxDelay = max_retry_delay
        self.ros.on("ready", lambda _proto: self._ready.set())
        self.ros.on("close", lambda _proto: self._ready.clear())
        self._started = False

    def start(self, timeout: float) -> bool:
        """Start the event loop and wait up to ``timeout`` s for the connection."""
        if not self._started:
            self._started = True
            try:
                self.ros.run(timeout)
            except RosTimeoutError:
                return False
        return self._ready.wait(timeout)

    @property
    def connected(self) -> bool:
        return self._ready.is_set()

    def subscribe(
        self, name: str, ros_type: str, callback: Callable[[dict[str, Any]], None], throttle_ms: int = 0
    ) -> None:
        """Subscribe to a ROS topic (re-subscribed by roslibpy after a reconnection)."""
        topic = roslibpy.Topic(self.ros, name, ros_type, throttle_rate=throttle_ms, queue_length=1)

        def safe(msg: dict[str, Any]) -> None:
            try:
                callback(msg)
            except Exception:  # never let a bad message kill the reactor thread
                log.exception("handling a message of %s (%s) failed", name, ros_type)

        topic.subscribe(safe)
        self._topics["sub:" + name] = topic

    def advertise(self, name: str, ros_type: str, latch: bool = False) -> None:
        topic = roslibpy.Topic(self.ros, name, ros_type, latch=latch, queue_size=1)
        topic.advertise()
        self._topics["pub:" + name] = topic

    def publish(self, name: str, msg: dict[str, Any]) -> bool:
        """Publish on an advertised topic if connected; False (and counted) otherwise."""
        topic = self._topics.get("pub:" + name)
        if topic is None:
            raise KeyError(f"topic {name!r} was not advertised")
        if not self.connected:
            self.dropped += 1
            return False
        topic.publish(roslibpy.Message(msg))
        return True

    def call(
        self,
        service: str,
        service_type: str,
        request: dict[str, Any],
        callback: Callable[[dict[str, Any]], None],
        errback: Callable[[Any], None],
    ) -> None:
        """Call a ROS service without blocking; the answer comes to ``callback``/``errback``."""
        roslibpy.Service(self.ros, service, service_type).call(
            roslibpy.ServiceRequest(request), callback, errback
        )

    def close(self) -> None:
        try:
            self.ros.terminate()
        except Exception:  # noqa: BLE001 - shutting down anyway
            log.debug("closing rosbridge", exc_info=True)
