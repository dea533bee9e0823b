"""The motivation service's config (defaults = config.yaml next to this file)."""

from __future__ import annotations

from typing import Literal

import msgspec

from services.motivation.effectance import EffectanceConfig
from services.motivation.learning import LearningConfig
from services.motivation.novelty import NoveltyConfig


class MotivationConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    # the designer's drives (relative paths: to the working directory, else to the repo)
    drives: str = "experiments/operational/drives.yaml"
    # override of drive coefficients by name (the Fig. 9 sweep sets coefficients.task=...)
    coefficients: dict[str, float] = {}
    # where the drive-goal graph comes from: the LTM service, or a memory file (read-only)
    graph: Literal["ltm", "file"] = "ltm"
    graph_file: str = "experiments/operational/ltm.yaml"  # for graph: file
    ltm_wait: float = 60.0  # s to wait for the LTM at start
    # s wall: the step on Percept(k) waits this long for the executive's world-model error of k-1
    # (only once errors have been heard) and for its own LTM writes to commit
    input_timeout: float = 2.0
    # activation factor per goal -> sub-goal edge, in (0, 1). 0.95: after G8 -> G3 is learned,
    # G3 gets 0.85 * 0.95^4 = 0.69 from the task drive, above a fully active novelty drive
    # (0.6), so asking a human wins when the bricks run out again (4.3.4)
    decay: float = 0.95
    min_activation: float = 1e-6  # goals at or below this are never selected
    # activation: the most activated available goal over all drives (sub-goals decay per
    # edge); drive_first: the strongest drive with an available goal takes control, then its
    # most activated available goal ("the drive with the highest c_j * D_j takes control")
    selection: Literal["activation", "drive_first"] = "activation"
    min_evidence: int = 1  # learned edges with less evidence do not propagate
    # the goal being pursued stays selectable this many steps after its context goes false
    # (0: off). Perception flickers for a step when the arm hides an area or a piece from the
    # ceiling camera; without this the robot switched goals (and aborted its policy) each tick
    context_grace: int = 0
    seed: int = 0  # seeds the novelty candidates' RNG
    max_reported_goals: int = 256  # goals listed in motivation/state (most activated first)
    inbox: int = 1000  # queued percepts
    reset_on_rewind: bool = True  # a percept tick going back resets the step state (a replay)
    novelty: NoveltyConfig = msgspec.field(default_factory=NoveltyConfig)
    effectance: EffectanceConfig = msgspec.field(default_factory=EffectanceConfig)
    learning: LearningConfig = msgspec.field(default_factory=LearningConfig)
