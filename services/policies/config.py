"""The policies service's configuration (defaults are the embedded default)."""

from __future__ import annotations

import msgspec

from services.policies.executive import ExecutiveConfig


class Config(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    side: str = "right"  # the primary arm
    input_timeout: float = 2.0  # s wall: how long a tick waits for joints, Percept(k), MotivationState(k)
    clock_timeout: float = 0.5  # s: poll period of the stop flag while waiting for a tick
    # s: motivation/novelty query timeout (then the local buffer). Not shorter: a query that timed
    # out on a loaded machine changed what the robot explored
    novelty_timeout: float = 2.0
    ltm: bool = True  # use the LTM (goals, policies, contexts; records and models written back)
    ltm_timeout: float = 2.0  # s per LTM query attempt (in the background thread)
    motivation_service: str = "motivation"  # its liveliness at the first tick: wait for its states ("" = never)
    ltm_wait: float = 60.0  # s: the first tick waits this long for the LTM's goals and policies
    goal: str = ""  # fixed goal instead of motivation's selected goal ("" = follow motivation)
    executive: ExecutiveConfig = msgspec.field(default_factory=ExecutiveConfig)
