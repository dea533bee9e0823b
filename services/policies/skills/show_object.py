"""show_object: grab a piece (if the gripper is empty) and hold it towards the human in view.

The show pose is ``show_pose`` (config; in front of the head camera, above the table),
shifted sideways towards the bearing of the human in view. Phases: grasp (a
grasp_object sub-skill, only when nothing is held) -> raise -> present (held for
``show_ticks`` ticks); raise and present are atomic against the same drive's other goals
(finished before a switch, within the executive's ``atomic_ticks``), not against another drive. Success after presenting while still holding. Fails when no
human is in view. Params: ``object`` (class to grab, default: an assembled piece if
one is perceived, else green_brick), ``role`` (only show to this role, optional).
"""

from __future__ import annotations

import math

import numpy as np

from services.policies.skills.base import SkillError
from services.policies.skills.grasp_object import GraspFirstSkill
from services.policies.types import Observation, StepResult


class ShowObject(GraspFirstSkill):
    name = "show_object"

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.pose: np.ndarray | None = None

    def atomic(self) -> bool:
        return self.sub is not None and self.sub.atomic()

    def atomic_within_drive(self) -> bool:
        # presenting is one act: a piece swung up and taken away at once was not shown (the
        # verifier needs the sim's show_dwell to look at it). The motivation's G6 holds as
        # soon as the gripper points at the human, so without this the human drive's next
        # goal (G10: put it back) took the piece away on the same tick, over and over. A
        # stronger drive (the task, the light) still interrupts it at once
        return self.phase in ("raise", "present")

    def _human_bearing(self, obs: Observation) -> float:
        humans = obs.percept.humans if obs.percept else []
        role = self.params.get("role")
        if role:
            humans = [h for h in humans if h.role == role]
        if not humans:
            raise SkillError("no human in view" + (f" with role {role}" if role else ""))
        return float(humans[0].bearing)

    def _show_pose(self, obs: Observation) -> np.ndarray:
        b = self._human_bearing(obs)
        p = np.array(self.cfg.show_pose, dtype=float)
        p[1] = float(np.clip(p[1] + p[0] * math.tan(max(-0.6, min(0.6, b))), -0.45, 0.15))
        return p

    def _step(self, obs: Observation) -> StepResult:
        if self.phase == "start":
            self._human_bearing(obs)
            if obs.holding:
                self.set_phase("raise")
            else:
                cls = self.params.get("object") or ("assembled_piece" if obs.objects("assembled_piece")
                                                    else "green_brick")
                self.start_grasp(cls)
        if self.phase == "grasp":
            res = self.step_grasp(obs)
            if res.result != "success":
                return res
            self.set_phase("raise")
        if self.phase == "raise":
            if not obs.holding:
                raise SkillError("lost the piece before showing it")
            if self.pose is None:
                self.pose = self._show_pose(obs)
            if self.target is not None and self.arrived(obs):
                self.set_phase("present")
                return self.running(self.hold(obs, "close"))
            return self.running(self.move(obs, self.pose, "close"))
        if self.phase == "present":
            if not obs.holding:
                raise SkillError("lost the piece while showing it")
            if self.phase_ticks >= self.cfg.show_ticks:
                return self.success(self.hold(obs, "close"), "shown")
            return self.running(self.hold(obs, "close"))
        raise SkillError(f"unknown phase {self.phase}")
