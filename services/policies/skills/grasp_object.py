"""grasp_object: approach above the object, descend, close on the range sensor, lift.

Phases: approach -> descend -> close -> lift, one tick each when nothing goes wrong (a
``look`` first when the object is not in view: the arm moves up and back out of the ceiling
camera's line of sight once, then the object must be seen). The
close-gripper reflex fires when ``sensors/range/<side>`` reports an object between the
pads (or when the descent arrived). Success when the gripper reports holding after the
close; that tick's motion is the lift (straight up), which the robot executes whatever
runs next.
Params: ``object`` (class, default green_brick), ``track_id`` (optional), ``avoid_areas``
(optional: when the track is lost, never take one lying in these areas).
"""

from __future__ import annotations

import numpy as np

from services.policies.skills.base import Skill
from services.policies.types import Observation, StepResult


class GraspObject(Skill):
    name = "grasp_object"
    needs_holding = False

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.cls = str(self.params.get("object", "green_brick"))
        self.track_id = int(self.params.get("track_id", -1))
        self.obj_pos: np.ndarray | None = None
        self.obj_size: list[float] = [0.05, 0.05, 0.05]
        self.retries = 0

    def atomic(self) -> bool:
        return self.phase == "close"

    def _update_object(self, obs: Observation, required: bool) -> None:
        """Re-aim at the object, but only while the arm does not hide it from the ceiling camera."""
        o = self.find(obs, self.cls, self.track_id) if not required else self.need(obs, self.cls, self.track_id)
        if (o is not None and self.obj_pos is not None
                and float(np.linalg.norm(obs.tool[:2] - np.array(o.position[:2]))) < self.cfg.occlusion_radius):
            return  # the arm is over it: its blob is partly occluded, keep the last good fix
        if o is not None:
            self.track_id = o.track_id
            self.obj_pos = np.array(o.position, dtype=float)
            self.obj_size = list(o.size)

    def grasp_point(self) -> np.ndarray:
        assert self.obj_pos is not None
        h = max(0.0, float(self.obj_size[2]))
        table = self.obj_pos[2] - h
        z = max(self.obj_pos[2] - self.cfg.grasp_depth * h, table + self.cfg.min_tool_z_above_table)
        return np.array([self.obj_pos[0], self.obj_pos[1], z])

    def clear_point(self, obs: Observation) -> np.ndarray:
        """Up and back towards the robot, out of the ceiling camera's line of sight."""
        assert self.obj_pos is not None
        back = self.kin.ready_pos[:2] - self.obj_pos[:2]
        n = float(np.linalg.norm(back))
        xy = self.obj_pos[:2] + (back / n * self.cfg.occlusion_radius * 1.5 if n > 1e-6 else 0.0)
        return np.array([xy[0], xy[1], self.obj_pos[2] + self.cfg.approach_height])

    def look_point(self, obs: Observation) -> np.ndarray:
        """Up, and back towards the robot along x only (never sideways over the areas), out of the
        ceiling camera's line of sight (kept once set)."""
        if self.target is not None and self.phase == "look":
            return self.target
        x = max(float(obs.tool[0]) - self.cfg.occlusion_radius * 1.5, float(self.kin.ready_pos[0]) - 0.1)
        return np.array([x, float(obs.tool[1]), max(float(obs.tool[2]) + 0.05, float(self.kin.ready_pos[2]))])

    def above(self) -> np.ndarray:
        assert self.obj_pos is not None
        return np.array([self.obj_pos[0], self.obj_pos[1], self.obj_pos[2] + self.cfg.approach_height])

    def _step(self, obs: Observation) -> StepResult:
        if self.phase in ("start", "look"):
            if obs.holding:
                return self.failure(self.hold(obs), "gripper already holding something")
            if self.find(obs, self.cls, self.track_id) is None and self.phase == "start":
                # not in view: the arm may hide it (a piece just put down below it); look once
                self.set_phase("look")
                return self.running(self.move(obs, self.look_point(obs), gripper="open"), "not in view, looking")
            if self.phase == "look" and not self.arrived(obs) and self.find(obs, self.cls, self.track_id) is None:
                return self.running(self.move(obs, self.look_point(obs), gripper="open"), "not in view, looking")
            self._update_object(obs, required=True)
            self.set_phase("approach")
            return self.running(self.move(obs, self.above(), gripper="open"))
        if self.phase == "approach":
            self._update_object(obs, required=False)  # re-aim while the object is in view
            if self.arrived(obs) and float(np.linalg.norm(obs.tool[:2] - self.obj_pos[:2])) < 0.02:
                self.set_phase("descend")
                return self.running(self.move(obs, self.grasp_point(), gripper="open", fine=True))
            if self.phase_ticks > self.cfg.phase_ticks:
                self.set_phase("descend")
                return self.running(self.move(obs, self.grasp_point(), gripper="open", fine=True))
            return self.running(self.move(obs, self.above(), gripper="open"))
        if self.phase == "descend":
            if obs.between_pads or self.arrived(obs):
                self.set_phase("close")
                return self.running(self.hold(obs, gripper="close"), "reflex: object between pads"
                                    if obs.between_pads else "descent arrived")
            return self.running(self.move(obs, self.grasp_point(), gripper="open", fine=True))
        if self.phase == "close":
            if obs.holding:  # the grasp is done: the lift is this tick's motion, and it completes
                self.held = {"cls": self.cls, "size": self.obj_size, "track_id": self.track_id}
                self.set_phase("lift")
                lift = self.grasp_point() + np.array([0, 0, self.cfg.lift_height])
                return self.success(self.move(obs, lift, gripper="close", fine=True), f"holding {self.cls}")
            if self.phase_ticks >= self.cfg.close_ticks:
                if self.retries < self.cfg.grasp_retries:
                    self.retries += 1
                    self.set_phase("clear")
                    return self.running(self.move(obs, self.clear_point(obs), gripper="open"), "missed, retrying")
                return self.failure(self.hold(obs, gripper="open"), "closed but not holding")
            return self.running(self.hold(obs, gripper="close"))
        if self.phase == "clear":  # move out of the camera's way, then look again
            if self.arrived(obs):
                self.obj_pos = None
                self._update_object(obs, required=True)
                self.set_phase("approach")
                return self.running(self.move(obs, self.above(), gripper="open"))
            return self.running(self.move(obs, self.clear_point(obs), gripper="open"))
        return self.failure(self.hold(obs), f"unknown phase {self.phase}")


class GraspFirstSkill(Skill):
    """A skill that needs a piece in the gripper: it runs a grasp_object sub-skill first when
    the gripper is empty (put_object_in, show_object)."""

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.sub: GraspObject | None = None

    def start_grasp(self, cls: str) -> None:
        """Grasp ``cls`` (and the params' ``track_id``) as phase ``grasp``; its ticks add to ours."""
        gp = {"object": cls}
        for k in ("track_id", "avoid_areas"):
            if k in self.params:
                gp[k] = self.params[k]
        self.sub = GraspObject(self.kin, self.cfg, gp)
        self.timeout += self.sub.timeout
        self.set_phase("grasp")

    def step_grasp(self, obs: Observation) -> StepResult:
        """Advance the grasp: a failure or running result to return, or the grasp's success
        once the piece is held (``held`` set)."""
        assert self.sub is not None
        res = self.sub.step(obs)
        if res.result == "failure":
            return self.failure(res.action, f"grasp: {res.reason}")
        if res.result == "running":
            return StepResult(res.action, f"grasp/{res.phase}", "running", res.reason)
        self.held = self.sub.held
        self.sub = None
        return res
