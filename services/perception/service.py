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
from motive.clock import tick_end, wait_sample
from motive.keys import CAMERA_IMAGE, CAMERA_INFO, CLOCK, GRIPPER, JOINTS, PERCEPT, RANGE
from motive.messages import Clock
from motive.service import Service
from services.perception.config import Config
from services.perception.humans import HumanDetector
from services.perception.percept import SIDES, FrameError, Inputs, PerceptionCore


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
        # the head frame's humans are searched as soon as the frame arrives (the simulator sends
        # it before the ceiling frame), in parallel with the rest of the tick: OpenCV releases
        # the GIL. The tick then uses that result for that frame (PerceptionCore.head_ahead).
        self._ahead = threading.Condition()
        self._ahead_busy: object | None = None  # the head Image being searched
        self._ahead_detector = HumanDetector(cfg.humans)
        self._ahead_stop = threading.Event()
        self._ahead_thread = threading.Thread(target=self._head_ahead, name="head-ahead", daemon=True)

    # sources the tick waits for (stamped k); the others are used as they are
    def _wait_for(self) -> list[str]:
        p = self.config.primary
        return ["ceiling", "ceiling_info", "head", "head_info", "joints", f"gripper_{p}", f"range_{p}"]

    def _gather(self, clk: Clock, stop: threading.Event) -> dict[str, object]:
        deadline = time.monotonic() + self.config.wait_timeout
        end = tick_end(clk)
        for name in self._wait_for():
            wait_sample(self.src[name], clk.tick, deadline, end, stop)
        return {name: h.get() for name, h in self.src.items()}

    def process(self, clk: Clock, stop: threading.Event) -> None:
        k = clk.tick
        got = self._gather(clk, stop)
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
        # the ceiling pipeline runs while the head frame's search ahead may still be going; the
        # step waits for that search only where it takes the humans
        head = inp.head
        t0 = time.perf_counter()
        percept = self.core.step(inp, sorted(set(stale)),
                                 before_head=(lambda: self._await_ahead(head)) if head is not None else None)
        self.pub.put(percept)
        self.published += 1
        self.latency.append(time.perf_counter() - t0)
        if self.published % 60 == 0:
            lat = sorted(self.latency[-60:])
            self.log.info(
                "tick %d: %d percepts, processing median %.1f ms, %d ticks skipped, frame errors %s, "
                "head frames searched ahead %d",
                k, self.published, 1000 * lat[len(lat) // 2], self.skipped_ticks,
                dict(self.core.errors), self.core.counts["head_searched_ahead"],
            )

    def _head_ahead(self) -> None:
        head, info_of = self.src["head"], self.src["head_info"]
        seq = head.seq
        while not self._ahead_stop.is_set():
            img = head.wait(0.2, after_seq=seq)
            if img is None:
                continue
            seq = head.seq
            info = info_of.get()
            if info is None or info.tick != img.tick:  # the info is sent just before its image
                info_of.wait(0.05, after_seq=info_of.seq)
                info = info_of.get()
                if info is None or info.tick != img.tick:
                    continue  # the tick decodes it itself
            with self._ahead:
                self._ahead_busy = img
            try:
                people = self.core.detect_humans(img, info, self._ahead_detector)
                result = (img, info, people)
            except FrameError:
                result = None  # the tick decodes it itself, counting the error
            except Exception:  # noqa: BLE001 - never die; the tick does the work itself
                self.log.exception("head frame of tick %d: search ahead failed", img.tick)
                result = None
            with self._ahead:
                if result is not None:
                    self.core.head_ahead = result
                self._ahead_busy = None
                self._ahead.notify_all()

    def _await_ahead(self, img: object) -> None:
        """If ``img`` is being searched ahead, wait for that (rather than search it twice)."""
        with self._ahead:
            self._ahead.wait_for(lambda: self._ahead_busy is not img, timeout=self.config.wait_timeout)

    def run(self, stop: threading.Event) -> None:
        self._ahead_thread.start()
        try:
            self._run(stop)
        finally:
            self._ahead_stop.set()
            self._ahead_thread.join(timeout=1.0)

    def _run(self, stop: threading.Event) -> None:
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
