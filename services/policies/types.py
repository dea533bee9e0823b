"""What a skill sees each tick (:class:`Observation`) and what it asks for (:class:`Action`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from motive.messages import GripperState, MotivationState, PerceivedObject, Percept, RangeState

Result = Literal["running", "success", "failure", "aborted", "idle"]


@dataclass
class Observation:
    """Inputs of one tick, as the contract delivers them (nothing from ``sim/*``)."""

    tick: int
    percept: Percept | None  # Percept(tick), or the newest one if it did not arrive in time
    q: np.ndarray  # primary arm joint positions (7), from sensors/joints
    tool: np.ndarray  # primary tool position from our own FK of ``q``
    tool_speed: float  # m/s, displacement of the tool over the last tick / tick period
    gripper: GripperState | None = None
    range: RangeState | None = None
    motivation: MotivationState | None = None
    stale: list[str] = field(default_factory=list)  # inputs that did not arrive for this tick

    @property
    def holding(self) -> bool:
        if self.gripper is not None:
            return bool(self.gripper.holding)
        return bool(self.percept and self.percept.scalars.get("holding", 0.0) > 0.5)

    @property
    def between_pads(self) -> bool:
        if self.range is not None:
            return bool(self.range.object_between_pads)
        return bool(self.percept and self.percept.scalars.get("object_between_pads", 0.0) > 0.5)

    @property
    def gripper_open(self) -> bool:
        return self.gripper is None or self.gripper.opening > 0.5

    def scalar(self, name: str, default: float = 0.0) -> float:
        if self.percept is None:
            return default
        return float(self.percept.scalars.get(name, default))

    def objects(self, cls: str | None = None) -> list[PerceivedObject]:
        if self.percept is None:
            return []
        return [o for o in self.percept.objects if cls is None or o.cls == cls]

    def nearest(self, cls: str, side: str = "right") -> PerceivedObject | None:
        objs = self.objects(cls)
        if not objs:
            return None
        return min(objs, key=lambda o: float(np.linalg.norm(np.array(o.position[:2]) - self.tool[:2])))

    def track(self, track_id: int) -> PerceivedObject | None:
        for o in self.objects():
            if o.track_id == track_id:
                return o
        return None


@dataclass
class Action:
    """Commands of one tick. ``arm`` None holds the arm where it is (still commanded)."""

    arm: np.ndarray | None = None  # 7 joint targets of the primary arm
    speed: float = 0.6  # fraction of the joint velocity limits
    gripper: Literal["open", "close"] | None = None
    say: tuple[str, Literal["speech", "help"]] | None = None
    tool_target: np.ndarray | None = None  # the Cartesian target behind ``arm`` (for prediction)
    # position: the robot side ramps each joint at its own rate (a curve in Cartesian space);
    # velocity: sent as (arm - q) / tick_period, so all joints arrive together at the end of
    # the tick (a near-straight line for the short steps near objects)
    mode: Literal["position", "velocity"] = "position"


@dataclass
class StepResult:
    action: Action
    phase: str
    result: Result = "running"
    reason: str = ""
    progress: float = 0.0
