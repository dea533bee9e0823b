"""The object in focus: one configurable rule, with hysteresis.

Rules (``attention.rule``):

- ``nearest_graspable`` (default): among graspable objects (bricks, assembled pieces), the
  one nearest to the primary gripper tip.
- ``nearest``: any object that is not an area or the basket, nearest to the tip.
- ``salient``: the most novel object: the youngest track (fewest frames seen), then the one
  that moved most since the last frame; ties by distance. This is the "something changed
  over there" rule used for exploration.

The current focus is kept unless the candidate is at least ``hysteresis`` metres nearer
(``nearest*`` rules), so the focus does not flicker between two equidistant objects. The
object held in the primary gripper is never the focus when ``exclude_held`` is set.
"""

from __future__ import annotations

from dataclasses import dataclass

from motive.regions import AREAS
from services.perception.config import AttentionConfig

RULES = ("nearest_graspable", "nearest", "salient")


@dataclass
class Candidate:
    track_id: int
    cls: str
    distance: float  # m from the primary gripper tip
    graspable: bool
    age: int = 1
    moved: float = 0.0
    held: bool = False


class Attention:
    def __init__(self, cfg: AttentionConfig) -> None:
        if cfg.rule not in RULES:
            raise ValueError(f"attention.rule {cfg.rule!r}: expected one of {RULES}")
        self.cfg = cfg
        self.focus = -1

    def select(self, cands: list[Candidate]) -> int:
        cfg = self.cfg
        pool = [c for c in cands if not (cfg.exclude_held and c.held)]
        if cfg.rule == "nearest_graspable":
            pool = [c for c in pool if c.graspable]
        else:
            pool = [c for c in pool if c.cls not in AREAS]
        if not pool:
            self.focus = -1
            return -1
        if cfg.rule == "salient":
            best = min(pool, key=lambda c: (c.age, -c.moved, c.distance))
            self.focus = best.track_id
            return self.focus
        best = min(pool, key=lambda c: (c.distance, c.track_id))
        cur = next((c for c in pool if c.track_id == self.focus), None)
        if cur is not None and cur.distance - best.distance < cfg.hysteresis:
            best = cur
        self.focus = best.track_id
        return self.focus
