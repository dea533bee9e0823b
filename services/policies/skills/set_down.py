"""set_down: put a held piece down on the table straight below, then open (preemption).

The executive runs it before switching away from a goal while something is held and
the new policy does not use a held piece, so that nothing is dropped in mid-air.
Phases: lower -> release -> retreat (straight up until the fingers clear the piece's top;
success on the tick whose motion gets there). Params: ``table_z`` (m, the table height in
the base frame), ``held_height``.
"""

from __future__ import annotations

import numpy as np

from services.policies.skills.base import Skill
from services.policies.types import Observation, StepResult


class SetDown(Skill):
    name = "set_down"
    needs_sight = False  # straight down from where the arm is

    def atomic(self) -> bool:
        return True  # never interrupted: it is what makes an interruption safe

    def _step(self, obs: Observation) -> StepResult:
        z_table = float(self.params.get("table_z", -0.18))
        h = float(self.params.get("held_height", 0.05))
        if self.phase == "start":
            if not obs.holding:
                return self.success(self.hold(obs, "open"), "nothing held")
            self._down = np.array([obs.tool[0], obs.tool[1], z_table + h / 2 + 0.01])
            self.set_phase("lower")
            return self.running(self.move(obs, self._down, "close", fine=True))
        if self.phase == "lower":
            if self.arrived(obs):
                self.set_phase("release")
                return self.running(self.hold(obs, "open"))
            return self.running(self.move(obs, self._down, "close", fine=True))
        if self.phase == "release":
            if obs.holding and self.phase_ticks <= self.cfg.close_ticks:
                return self.running(self.hold(obs, "open"))
            self.set_phase("retreat")  # released: the way up starts with this tick's motion
            self._up = obs.tool + np.array([0, 0, h / 2 + self.cfg.approach_height])  # clear of the piece's top
            return self.retreat(obs, self._up, "set down")
        if self.phase == "retreat":
            return self.retreat(obs, self._up, "set down")
        return self.failure(self.hold(obs), f"unknown phase {self.phase}")


class SafePose(Skill):
    """Move the arm to the safe (ready) pose, gripper unchanged."""

    name = "safe_pose"
    needs_sight = False

    def _step(self, obs: Observation) -> StepResult:
        from services.policies.types import Action

        q = self.kin.ready
        if self.ticks > 1 and float(np.max(np.abs(obs.q - q))) < 0.05:
            return self.success(Action(arm=q.copy()), "in safe pose")
        return self.running(Action(arm=q.copy(), speed=self.cfg.speed))
