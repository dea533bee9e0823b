"""press_object: press an object (the button) with the closed gripper.

Phases: above -> press (the tool ``press_depth`` below the button's top) -> up, one tick
each when nothing goes wrong. Success when the press reached its depth (that tick's
motion is the way back up); the reason says how the light changed (the light may change
a tick later). Params: ``object`` (default button).
"""

from __future__ import annotations

import numpy as np

from services.policies.skills.base import Skill
from services.policies.types import Observation, StepResult


class PressObject(Skill):
    name = "press_object"

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.cls = str(self.params.get("object", "button"))
        self.pos: np.ndarray | None = None
        self.light0 = 0.0
        self.min_z = 1e9

    def atomic(self) -> bool:
        return self.phase == "press"

    def _grip(self, obs: Observation) -> str | None:
        """Close the fingers on the way, but not around something (a piece just released)."""
        return None if obs.between_pads else "close"

    def _above(self) -> np.ndarray:
        return self.pos + np.array([0, 0, self.cfg.approach_height])

    def _down(self) -> np.ndarray:
        return self.pos - np.array([0, 0, self.cfg.press_depth])

    def _step(self, obs: Observation) -> StepResult:
        if self.phase == "start":
            o = self.need(obs, self.cls)
            self.pos = np.array(o.position, dtype=float)
            self.light0 = obs.scalar("light")
            self.set_phase("above")
            return self.running(self.move(obs, self._above(), self._grip(obs)))
        if self.phase == "above":
            o = self.find(obs, self.cls)
            if o is not None and float(np.linalg.norm(obs.tool[:2] - np.array(o.position[:2]))) > self.cfg.occlusion_radius:
                self.pos = np.array(o.position, dtype=float)  # re-aim only while the arm does not hide it
            if self.arrived(obs):
                self.set_phase("press")
                return self.running(self.move(obs, self._down(), "close", speed=0.4, fine=True))
            return self.running(self.move(obs, self._above(), self._grip(obs)))
        if self.phase == "press":
            self.min_z = min(self.min_z, float(obs.tool[2]))
            if self.arrived(obs) or obs.tool[2] <= self.pos[2] + 0.004:
                # the press is done: the way up is this tick's motion
                if self.min_z > self.pos[2] + 0.01:
                    return self.failure(self.move(obs, self._above(), "close", fine=True),
                                        f"press did not reach the {self.cls} "
                                        f"({(self.min_z - self.pos[2]) * 100:.1f} cm above its top)")
                self.set_phase("up")
                dl = obs.scalar("light") - self.light0
                return self.success(self.move(obs, self._above(), "close", fine=True),
                                    f"pressed {self.cls}; light {dl:+.2f}")
            return self.running(self.move(obs, self._down(), "close", speed=0.4, fine=True))
        return self.failure(self.hold(obs), f"unknown phase {self.phase}")
