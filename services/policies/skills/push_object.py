"""push_object: push an object along the table to a chosen place.

The destination is ``to`` ([x, y] in the base frame, or a place class such as
``assembly_area``), else ``distance`` m along ``direction`` ([dx, dy]; default: from the
tool towards the object). Phases: above (over the pre-push point) -> down (to push
height behind the object) -> push (``push_step`` m per tick along the line) ->
retreat (up) -> look (the arm out of the camera's view) -> check (the object, seen again, is within ``push_tol`` of the
destination, the object is perceived).
"""

from __future__ import annotations

import numpy as np

from services.policies.skills.base import Skill, SkillError
from services.policies.types import Observation, StepResult


class PushObject(Skill):
    name = "push_object"

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.cls = str(self.params.get("object", "orange_brick"))
        self.track_id = int(self.params.get("track_id", -1))
        self.start_xy: np.ndarray | None = None
        self.dest: np.ndarray | None = None
        self.u: np.ndarray | None = None
        self.table_z = 0.0
        self.radius = 0.03
        self.cursor: np.ndarray | None = None

    def _plan(self, obs: Observation) -> None:
        o = self.need(obs, self.cls, self.track_id)
        self.track_id = o.track_id
        p = np.array(o.position[:2], dtype=float)
        to = self.params.get("to")
        if isinstance(to, str):
            place = self.need(obs, to)
            dest = np.array(place.position[:2], dtype=float)
        elif to is not None:
            dest = np.array(to[:2], dtype=float)
        else:
            d = self.params.get("direction")
            u = np.array(d[:2], dtype=float) if d is not None else p - obs.tool[:2]
            if float(np.linalg.norm(u)) < 1e-6:
                u = np.array([0.0, -1.0])
            dest = p + u / np.linalg.norm(u) * float(self.params.get("distance", 0.10))
        if float(np.linalg.norm(dest - p)) < 1e-3:
            raise SkillError(f"{self.cls} is already at the destination")
        self.start_xy, self.dest = p, dest
        self.u = (dest - p) / np.linalg.norm(dest - p)
        self.table_z = float(o.position[2] - o.size[2])
        self.radius = max(float(o.size[0]), float(o.size[1])) / 2
        self.push_z = self.table_z + min(self.cfg.push_height, 0.5 * float(o.size[2]))
        self.above_z = self.table_z + float(o.size[2]) + self.cfg.approach_height  # over the object's top
        self.cursor = p - self.u * (self.radius + self.cfg.push_clearance)
        self.end = dest - self.u * (self.radius + self.cfg.push_contact)

    def _pt(self, xy: np.ndarray, z: float) -> np.ndarray:
        return np.array([xy[0], xy[1], z])

    def _step(self, obs: Observation) -> StepResult:
        if self.phase == "start":
            self._plan(obs)
            self.set_phase("above")
            return self.running(self.move(obs, self._pt(self.cursor, self.above_z), None if obs.between_pads else "close"))
        if self.phase == "above":
            if self.arrived(obs):
                self.set_phase("down")
                return self.running(self.move(obs, self._pt(self.cursor, self.push_z), "close", fine=True))
            return self.running(self.move(obs, self._pt(self.cursor, self.above_z), None if obs.between_pads else "close"))
        if self.phase == "down":
            if self.arrived(obs):
                self.set_phase("push")
            else:
                return self.running(self.move(obs, self._pt(self.cursor, self.push_z), "close", fine=True))
        if self.phase == "push":
            left = float(np.dot(self.end - self.cursor, self.u))
            if left <= 1e-3 and self.arrived(obs):
                self.set_phase("retreat")
                self._up = self._pt(self.cursor, self.above_z)  # straight up
                return self.running(self.move(obs, self._up, "close", fine=True))
            if self.target is None or self.arrived(obs):
                self.cursor = self.cursor + self.u * min(self.cfg.push_step, max(left, 0.0))
                self.phase_ticks = 0
            return self.running(self.move(obs, self._pt(self.cursor, self.push_z), "close", speed=0.4, fine=True))
        if self.phase == "retreat":
            if self.arrived(obs):
                self.set_phase("look")
            else:
                return self.running(self.move(obs, self._up, "close", fine=True))
        if self.phase == "look":  # the arm out of the ceiling camera's view, then look
            if self.target is not None and self.arrived(obs):
                self.set_phase("check")
            else:
                return self.running(self.move(obs, self.cfg.look_pose, "close"))
        if self.phase == "check":
            o = self.find(obs, self.cls, self.track_id)
            if o is None:
                if self.phase_ticks <= 1:
                    return self.running(self.hold(obs))
                raise SkillError(f"object {self.cls} not perceived after the push")
            p = np.array(o.position[:2])
            err = float(np.linalg.norm(p - self.dest))
            moved = float(np.dot(p - self.start_xy, self.u))
            want = float(np.linalg.norm(self.dest - self.start_xy))
            if err <= self.cfg.push_tol:
                return self.success(self.hold(obs), f"moved {moved * 100:.1f} cm, {err * 100:.1f} cm from destination")
            dp = p - self.start_xy
            lat = float(self.u[0] * dp[1] - self.u[1] * dp[0])
            return self.failure(self.hold(obs), f"object moved {moved * 100:.1f} cm of {want * 100:.1f} cm, "
                                f"{lat * 100:+.1f} cm sideways")
        raise SkillError(f"unknown phase {self.phase}")

    def progress(self) -> float:
        order = ["start", "above", "down", "push", "retreat", "look", "check"]
        return order.index(self.phase) / len(order) if self.phase in order else 0.0
