"""The perception service: on every ``clock`` tick k, Percept(k).

For tick k it waits (at most ``wait_timeout`` wall seconds in all) for the camera images,
camera info, joints, primary gripper and range stamped k (in lockstep the robot side
publishes them before the clock, so there is usually no wait), runs the pipeline of
:mod:`services.perception.percept` and publishes ``percept``. A source still missing, or
older than ``stale_ticks`` ticks, is listed in ``Percept.stale``; a camera frame that
cannot be used is counted, logged and skipped. If ticks queue up (realtime, slow machine)
only the newest is processed and the skipped ones are counted.

Reads only robot-side keys: clock, sensors/camera/*, sensors/joints, sensors/gripper/*,
sensors/range/*.
"""

from __future__ import annotations

import threading
import time
from collections import Counter

import cv2

from motive.bus import Latest, Received
from motive.keys import CAMERA_IMAGE, CAMERA_INFO, CLOCK, GRIPPER, JOINTS, PERCEPT, RANGE
from motive.messages import Clock
from motive.service import Service
from services.perception.config import Config
from services.perception.percept import SIDES, Inputs, PerceptionCore


class PerceptionService(Service[Config]):
    """Perception: camera images and proprioception to one Percept per tick."""

    name = "perception"
    Config = Config

    def __init__(self, config: Config, bus) -> None:
        super().__init__(config, bus)
        cfg = config
        cv2.setNumThreads(cfg.cv_threads)
        self.core = PerceptionCore(cfg)
        self.clock = bus.inbox(CLOCK, maxsize=64)
        self.src: dict[str, Latest] = {
            "ceiling": bus.latest(CAMERA_IMAGE, camera=cfg.ceiling),
            "ceiling_info": bus.latest(CAMERA_INFO, camera=cfg.ceiling),
            "head": bus.latest(CAMERA_IMAGE, camera=cfg.head),
            "head_info": bus.latest(CAMERA_INFO, camera=cfg.head),
            "joints": bus.latest(JOINTS),
        }
        for side in SIDES:
            self.src[f"gripper_{side}"] = bus.latest(GRIPPER, side=side)
            self.src[f"range_{side}"] = bus.latest(RANGE, side=side)
        self.pub = bus.publisher(PERCEPT)
        self.skipped_ticks = 0
        self.published = 0
        self.latency: list[float] = []
        self._done: dict[str, int] = {}  # camera -> tick of the last frame processed
        self.stats: Counter[str] = Counter()

    # sources the tick waits for (stamped k); the others are used as they are
    def _wait_for(self) -> list[str]:
        p = self.config.primary
        return ["ceiling", "ceiling_info", "head", "head_info", "joints", f"gripper_{p}", f"range_{p}"]

    def _gather(self, k: int, stop: threading.Event) -> dict[str, object]:
        deadline = time.monotonic() + self.config.wait_timeout
        for name in self._wait_for():
            holder = self.src[name]
            while not stop.is_set():
                msg = holder.get()
                if msg is not None and msg.tick >= k:
                    break
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                holder.wait(min(left, 0.1), after_seq=holder.seq)
        return {name: h.get() for name, h in self.src.items()}

    def process(self, clk: Clock, stop: threading.Event) -> None:
        k = clk.tick
        got = self._gather(k, stop)
        stale: list[str] = []
        limit = self.config.stale_ticks

        def fresh(name: str) -> bool:
            m = got.get(name)
            ok = m is not None and k - m.tick < limit
            if not ok:
                stale.append(name.replace("_info", ""))
            return ok

        inp = Inputs(clock=clk)
        for cam in ("ceiling", "head"):
            has_info = got.get(f"{cam}_info") is not None
            if fresh(cam):
                img = got[cam]
                if self._done.get(cam) != img.tick:  # a new frame
                    self._done[cam] = img.tick
                    setattr(inp, cam, img)
                    setattr(inp, f"{cam}_info", got.get(f"{cam}_info"))
            if not has_info and cam not in stale:
                stale.append(cam)
        js = got.get("joints")
        if fresh("joints") or js is not None:
            inp.joints = js
        for side in SIDES:
            g, r = got.get(f"gripper_{side}"), got.get(f"range_{side}")
            if side == self.config.primary:
                fresh(f"gripper_{side}")
                fresh(f"range_{side}")
            if g is not None:
                inp.grippers[side] = g
            if r is not None:
                inp.ranges[side] = r
        t0 = time.perf_counter()
        percept = self.core.step(inp, sorted(set(stale)))
        self.pub.put(percept)
        self.published += 1
        self.latency.append(time.perf_counter() - t0)
        if self.published % 60 == 0:
            lat = sorted(self.latency[-60:])
            self.log.info(
                "tick %d: %d percepts, processing median %.1f ms, %d ticks skipped, frame errors %s",
                k, self.published, 1000 * lat[len(lat) // 2], self.skipped_ticks,
                dict(self.core.errors),
            )

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            item: Received[Clock] | None = self.clock.get(timeout=0.2)
            if item is None:
                continue
            backlog = self.clock.drain()
            if backlog:
                self.skipped_ticks += len(backlog)
                item = backlog[-1]
            try:
                self.process(item.msg, stop)
            except Exception:  # never die on one tick; the next may be fine
                self.stats["tick_failures"] += 1
                self.log.exception("tick %d failed", item.msg.tick)
