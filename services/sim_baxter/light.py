"""The room light: a level in [0, 1] that decays each tick and that the lamp restores.

Rendering scales TinyRenderer's ambient and diffuse coefficients with the level, so the
mean brightness of the ceiling image tracks it (perception calibrates light from it). Level
0 is dim, not black; what makes the dark cost sight is the camera's noise floor on the
dim frames (sensor_noise.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from services.sim_baxter.scenario import LightSpec

AMBIENT_MAX, DIFFUSE_MAX = 0.75, 0.45  # coefficients at level 1
AMBIENT_MIN, DIFFUSE_MIN = 0.04, 0.02  # at level 0 (not pitch black)


@dataclass
class Light:
    spec: LightSpec
    level: float = 1.0
    last_switch: float = -1e9  # robot time of the last restore

    def reset(self) -> None:
        self.level = self.spec.initial
        self.last_switch = -1e9

    def tick(self) -> None:
        self.level = max(0.0, self.level - self.spec.decay_per_tick)

    def restore(self, now: float) -> bool:
        """Switch the lamp on; False while the switch is cooling down."""
        if now - self.last_switch < self.spec.press_cooldown:
            return False
        self.last_switch = now
        self.level = self.spec.restore_level
        return True

    def off(self) -> None:
        self.level = 0.0

    def coefficients(self) -> tuple[float, float]:
        lv = min(1.0, max(0.0, self.level))
        return (AMBIENT_MIN + (AMBIENT_MAX - AMBIENT_MIN) * lv, DIFFUSE_MIN + (DIFFUSE_MAX - DIFFUSE_MIN) * lv)
