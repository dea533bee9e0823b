"""A kinematic table world for unit tests of the skills' state machines (not the simulator).

The arm reaches the commanded joints each tick (FK from our own model); a box-shaped
object is between the pads when the tool is inside its footprint and below its top; a
close with an object between the pads holds it if it is graspable; a held object follows
the tool and drops to the table on open; an object the tool moves into at contact height
is pushed along. Percepts carry the objects as perception would (top centre, size,
distance/angle from the tool).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from motive.messages import (
    GripperState,
    MotivationState,
    PerceivedHuman,
    PerceivedObject,
    Percept,
    RangeState,
)
from services.policies.kinematics import ArmKinematics
from services.policies.types import Action, Observation

TABLE_Z = -0.18


@dataclass
class Obj:
    cls: str
    xy: list[float]
    size: list[float] = field(default_factory=lambda: [0.05, 0.05, 0.05])
    graspable: bool = True
    flat: bool = False
    z0: float = TABLE_Z  # bottom
    captured: bool = False  # between the open fingers (entered from above)

    @property
    def top(self) -> float:
        return self.z0 + (0.0 if self.flat else self.size[2])


class KinWorld:
    def __init__(self, kin: ArmKinematics, objects: list[Obj]) -> None:
        self.kin = kin
        self.objects = objects
        self.q = kin.ready.copy()
        self.tool = kin.fk(self.q)[0]
        self.prev_tool = self.tool.copy()
        self.tick = 0
        self.opening = 1.0
        self.held: Obj | None = None
        self.humans: list[PerceivedHuman] = []
        self.said: list[tuple[int, str, str]] = []
        self.light = 0.5
        self.motivation: MotivationState | None = None

    def between(self) -> Obj | None:  # noqa: D401
        for o in self.objects:
            if o.flat or o is self.held:
                continue
            if (abs(self.tool[0] - o.xy[0]) < o.size[0] / 2 + 0.005 and abs(self.tool[1] - o.xy[1]) < o.size[1] / 2 + 0.005
                    and o.z0 - 0.01 < self.tool[2] < o.top):
                return o
        return None

    def apply(self, a: Action) -> None:
        if a.arm is not None:
            q_new = self.kin.clip(a.arm)
            # sub-steps: push objects the tool runs into at contact height
            steps = 10
            q0 = self.q.copy()
            for k in range(1, steps + 1):
                q = q0 + (q_new - q0) * k / steps
                p = self.kin.fk(q)[0]
                if self.held is None:
                    for o in self.objects:
                        if o.flat:
                            continue
                        in_pads = (abs(p[0] - o.xy[0]) < o.size[0] / 2 + 0.005
                                   and abs(p[1] - o.xy[1]) < o.size[1] / 2 + 0.005)
                        if not in_pads or p[2] >= o.top:
                            o.captured = False
                        elif self.opening > 0.5 and (o.captured or self.tool[2] >= o.top):
                            o.captured = True  # came down onto it with open fingers: between the pads
                            continue
                        if o.z0 - 0.01 < p[2] < o.top:
                            d = np.array(o.xy) - p[:2]
                            r = max(o.size[:2]) / 2 + 0.01
                            if np.linalg.norm(d) < r:
                                n = d / max(1e-9, np.linalg.norm(d))
                                o.xy = list(p[:2] + n * r)
                self.q = q
                self.tool = p
        if a.gripper == "close":
            o = self.between()
            if o is not None and o.graspable and self.opening > 0.5:
                self.held = o
            self.opening = 0.0
        elif a.gripper == "open":
            if self.held is not None:
                h = self.held
                h.xy = list(self.tool[:2])
                below = [o for o in self.objects if o is not h and not o.flat
                         and abs(o.xy[0] - h.xy[0]) < 0.03 and abs(o.xy[1] - h.xy[1]) < 0.03]
                h.z0 = max([TABLE_Z] + [o.top for o in below])
            self.held = None
            self.opening = 1.0
        if a.say is not None:
            self.said.append((self.tick, a.say[0], a.say[1]))
        if self.held is not None:
            self.held.xy = list(self.tool[:2])
            self.held.z0 = self.tool[2] - self.held.size[2] / 2

    def observe(self) -> Observation:
        objs = []
        for i, o in enumerate(self.objects):
            pos = [o.xy[0], o.xy[1], o.top]
            d = np.array(pos) - self.tool
            objs.append(PerceivedObject(track_id=i, cls=o.cls, position=pos,
                                        size=[o.size[0], o.size[1], 0.0 if o.flat else o.size[2]],
                                        distance={"right": float(np.linalg.norm(d))},
                                        angle={"right": float(math.atan2(d[1], d[0]))}, pixels=100))
        holding = self.held is not None
        scalars = {"holding": float(holding), "gripper_free": float(not holding), "light": self.light,
                   "human_present": float(bool(self.humans)),
                   "helper_present": float(any(h.role == "helper" for h in self.humans)),
                   "bricks_on_table": float(sum(o.cls.endswith("brick") for o in self.objects)),
                   "object_between_pads": float(self.between() is not None)}
        speed = float(np.linalg.norm(self.tool - self.prev_tool))
        p = Percept(tick=self.tick, stamp=float(self.tick), scalars=scalars, objects=objs, humans=list(self.humans),
                    focus=0 if objs else -1)
        g = GripperState(tick=self.tick, stamp=float(self.tick), side="right", holding=holding,
                         opening=self.opening, force=0.0)
        r = RangeState(tick=self.tick, stamp=float(self.tick), side="right", distance=0.1, max_range=0.4,
                       object_between_pads=self.between() is not None and self.opening > 0.5)
        return Observation(tick=self.tick, percept=p, q=self.q.copy(), tool=self.tool.copy(), tool_speed=speed,
                           gripper=g, range=r, motivation=self.motivation)

    def advance(self, a: Action) -> Observation:
        self.prev_tool = self.tool.copy()
        self.apply(a)
        self.tick += 1
        return self.observe()


def run_skill(world: KinWorld, skill, max_ticks: int = 60):
    obs = world.observe()
    results = []
    for _ in range(max_ticks):
        res = skill.step(obs)
        results.append(res)
        obs = world.advance(res.action)
        if res.result != "running":
            break
    return results
