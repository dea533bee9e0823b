"""The scenario's timeline: scheduled events drawn once per reset from the seeded RNG."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.sim_baxter.scenario import Range, Scenario


def draw(rng: np.random.Generator, r: Range) -> int:
    """An integer tick uniform in [min, max]."""
    lo, hi = int(round(r.min)), int(round(r.max))
    return lo if hi <= lo else int(rng.integers(lo, hi + 1))


@dataclass
class Timeline:
    due: list[tuple[int, str]] = field(default_factory=list)  # (tick, kind), sorted

    @classmethod
    def from_scenario(cls, sc: Scenario, rng: np.random.Generator) -> Timeline:
        return cls(sorted((draw(rng, e.at), e.kind) for e in sc.events))

    def pop(self, k: int) -> list[str]:
        """Kinds of the events due at or before tick ``k`` (each returned once)."""
        out = [kind for t, kind in self.due if t <= k]
        self.due = [(t, kind) for t, kind in self.due if t > k]
        return out
