"""The external observer of an experiment: what happened, tick by tick.

It reads the cognitive side's published state (motivation/state, motivation/events,
policies/status) and, as the paper's "external observer" does, the simulator's ground
truth (sim/truth, sim/events) for scoring. It never talks back to the robot.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from motive import keys as K
from motive.bus import Bus, Received
from motive.messages import (
    Clock,
    MotivationEvent,
    MotivationState,
    PolicyStatus,
    SimEvent,
    SimTruth,
    to_builtins,
)


@dataclass
class TickRecord:
    """What the observer knows of one tick."""

    tick: int
    drives: dict[str, float] = field(default_factory=dict)  # weighted drive values
    raw_drives: dict[str, float] = field(default_factory=dict)
    selected_goal: str = ""
    selected_drive: str = ""
    policy: str = ""
    policy_result: str = ""
    light: float = float("nan")
    humans: list[str] = field(default_factory=list)
    assembled: int = 0
    stored: int = 0
    verified: int = 0
    in_basket: int = 0
    bricks_on_table: int = 0
    button_present: bool = True


@dataclass
class Timeline:
    """Everything observed in a run, as plain data."""

    ticks: dict[int, TickRecord] = field(default_factory=dict)
    motivation_events: list[dict[str, Any]] = field(default_factory=list)
    sim_events: list[dict[str, Any]] = field(default_factory=list)
    policy_results: list[dict[str, Any]] = field(default_factory=list)  # finished policies
    drive_kinds: dict[str, str] = field(default_factory=dict)  # drive name -> operational / cognitive
    last_tick: int = -1

    def record(self, tick: int) -> TickRecord:
        rec = self.ticks.get(tick)
        if rec is None:
            rec = self.ticks[tick] = TickRecord(tick)
        return rec

    def to_data(self) -> dict[str, Any]:
        return {
            "ticks": [vars(self.ticks[t]) for t in sorted(self.ticks)],
            "motivation_events": self.motivation_events,
            "sim_events": self.sim_events,
            "policy_results": self.policy_results,
            "drive_kinds": self.drive_kinds,
        }


class Observer:
    """Subscribes to what an observer may see and builds a Timeline."""

    def __init__(self, bus: Bus) -> None:
        self.timeline = Timeline()
        self._lock = threading.Lock()
        self._tick_cond = threading.Condition(self._lock)
        bus.subscribe(K.CLOCK, self._on_clock)
        bus.subscribe(K.MOTIVATION_STATE, self._on_state)
        bus.subscribe(K.MOTIVATION_EVENTS, self._on_mevent)
        bus.subscribe(K.POLICIES_STATUS, self._on_status)
        bus.subscribe(K.SIM_TRUTH, self._on_truth)
        bus.subscribe(K.SIM_EVENTS, self._on_sevent)

    def _on_clock(self, item: Received[Clock]) -> None:
        with self._tick_cond:
            self.timeline.last_tick = max(self.timeline.last_tick, item.msg.tick)
            self._tick_cond.notify_all()

    def wait_tick(self, tick: int, timeout: float) -> int:
        """Wait until the clock reached ``tick``; return the last tick seen."""
        with self._tick_cond:
            self._tick_cond.wait_for(lambda: self.timeline.last_tick >= tick, timeout)
            return self.timeline.last_tick

    def _on_state(self, item: Received[MotivationState]) -> None:
        m = item.msg
        with self._lock:
            rec = self.timeline.record(m.tick)
            rec.drives = {d.name: d.weighted for d in m.drives}
            rec.raw_drives = {d.name: d.raw for d in m.drives}
            self.timeline.drive_kinds.update((d.name, d.kind) for d in m.drives)
            rec.selected_goal = m.selected_goal
            rec.selected_drive = m.selected_drive

    def _on_mevent(self, item: Received[MotivationEvent]) -> None:
        with self._lock:
            self.timeline.motivation_events.append(to_builtins(item.msg))

    def _on_status(self, item: Received[PolicyStatus]) -> None:
        s = item.msg
        with self._lock:
            rec = self.timeline.record(s.tick)
            if s.policy:
                rec.policy = s.policy
                rec.policy_result = s.result
            if s.result in ("success", "failure", "aborted"):
                self.timeline.policy_results.append(to_builtins(s))

    def _on_truth(self, item: Received[SimTruth]) -> None:
        t = item.msg
        with self._lock:
            rec = self.timeline.record(t.tick)
            rec.light = t.light_level
            rec.humans = list(t.humans_present)
            rec.assembled = t.assembled
            rec.stored = t.stored
            rec.verified = t.verified
            rec.in_basket = t.in_basket
            rec.bricks_on_table = t.bricks_on_table
            rec.button_present = t.button_present

    def _on_sevent(self, item: Received[SimEvent]) -> None:
        with self._lock:
            self.timeline.sim_events.append(to_builtins(item.msg))

    def snapshot(self) -> Timeline:
        with self._lock:
            import copy

            return copy.deepcopy(self.timeline)
