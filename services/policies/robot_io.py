"""The executive's side of the contract: per-tick inputs in, commands and status out.

For tick k :meth:`RobotIO.observe` waits (at most ``input_timeout`` wall seconds in all)
for the joint state stamped k, ``Percept(k)`` and, once a motivation service has been
heard or found alive, ``MotivationState(k)``; what did not arrive is listed in ``Observation.stale`` and
the newest older sample is used. :meth:`send` publishes the commands stamped k (an arm
command every tick, for the watchdog), the statuses and the world-model error; the
caller then acknowledges k. Reads only robot-side and cognitive keys, never ``sim/*``.
"""

from __future__ import annotations

import time

import numpy as np

from motive.bus import Bus, QueryError
from motive.clock import ClockFollower, tick_end, wait_sample
from motive.keys import (
    CLOCK,
    CMD_GRIPPER,
    CMD_JOINTS,
    CMD_SAY,
    GRIPPER,
    JOINTS,
    MOTIVATION_NOVELTY,
    MOTIVATION_STATE,
    PERCEPT,
    POLICIES_STATUS,
    RANGE,
    WORLD_MODEL,
)
from motive.messages import (
    GripperCommand,
    JointCommand,
    MotivationState,
    NoveltyRequest,
    Percept,
    SayCommand,
)
from services.policies.executive import TickOutput
from services.policies.kinematics import ArmKinematics
from services.policies.types import Observation


class RobotIO:
    def __init__(self, bus: Bus, kin: ArmKinematics, side: str = "right", input_timeout: float = 2.0,
                 wait_motivation: bool = True, novelty_timeout: float = 0.3, ack_service: str | None = None) -> None:
        self.bus, self.kin, self.side = bus, kin, side
        self.input_timeout = input_timeout
        self.wait_motivation = wait_motivation
        self.motivation_expected = False  # wait for MotivationState(k) also before the first one came
        self.novelty_timeout = novelty_timeout
        self.clock_inbox = bus.inbox(CLOCK, maxsize=64)
        self.follower = ClockFollower(bus, ack_service)
        self.joints = bus.latest(JOINTS)
        self.gripper = bus.latest(GRIPPER, side=side)
        self.range = bus.latest(RANGE, side=side)
        self.percepts = bus.latest(PERCEPT)
        self.motivation = bus.latest(MOTIVATION_STATE)
        self._pub_joints = bus.publisher(CMD_JOINTS, limb=side)
        self._pub_gripper = bus.publisher(CMD_GRIPPER, side=side)
        self._pub_say = bus.publisher(CMD_SAY)
        self._pub_status = bus.publisher(POLICIES_STATUS)
        self._pub_wm = bus.publisher(WORLD_MODEL)
        self._prev_tool: np.ndarray | None = None
        self._prev_tick = -1
        self.period = 1.0
        self.tick_end: float | None = None  # robot time of the tick's last sensor sample (lockstep)
        self.stale_counts: dict[str, int] = {}
        self.novelty_failures = 0
        self.last_q: np.ndarray | None = None

    # --- clock ------------------------------------------------------------------------
    def next_tick(self, timeout: float) -> int | None:
        """The newest tick waiting (older ones queued behind it are skipped), or None."""
        item = self.clock_inbox.get(timeout)
        if item is None:
            return None
        for newer in self.clock_inbox.drain():
            item = newer
        self.period = float(item.msg.tick_period) or 1.0
        self.tick_end = tick_end(item.msg)
        return int(item.msg.tick)

    def ack(self, tick: int) -> None:
        self.follower.ack(tick)

    # --- inputs -----------------------------------------------------------------------
    def arm_q(self, js) -> np.ndarray:
        if js is None:
            return self.kin.ready.copy()
        pos = dict(zip(js.names, js.position, strict=False))
        return np.array([pos.get(n, r) for n, r in zip(self.kin.joint_names, self.kin.ready, strict=True)])

    def observe(self, tick: int) -> Observation:
        deadline = time.monotonic() + self.input_timeout
        stale: list[str] = []
        js, ok = wait_sample(self.joints, tick, deadline, self.tick_end)
        if not ok:
            stale.append("joints")
        gripper, ok = wait_sample(self.gripper, tick, deadline, self.tick_end)
        if not ok:
            stale.append("gripper")
        range_, ok = wait_sample(self.range, tick, deadline, self.tick_end)
        if not ok:
            stale.append("range")
        percept: Percept | None
        percept, ok = wait_sample(self.percepts, tick, deadline)
        if not ok:
            stale.append("percept")
        mot: MotivationState | None = self.motivation.get()
        if self.wait_motivation and (mot is not None or self.motivation_expected):
            mot, ok = wait_sample(self.motivation, tick, deadline)
            if not ok:
                stale.append("motivation")
        for s in stale:
            self.stale_counts[s] = self.stale_counts.get(s, 0) + 1
        q = self.arm_q(js)
        self.last_q = q if js is not None else None
        tool = self.kin.fk(q)[0]
        speed = 0.0
        if self._prev_tool is not None and tick == self._prev_tick + 1:
            speed = float(np.linalg.norm(tool - self._prev_tool)) / self.period
        self._prev_tool, self._prev_tick = tool, tick
        return Observation(tick=tick, percept=percept, q=q, tool=tool, tool_speed=speed,
                           gripper=gripper, range=range_, motivation=mot, stale=stale)

    # --- outputs ----------------------------------------------------------------------
    def send(self, out: TickOutput, tick: int) -> None:
        a = out.action
        q = self.kin.clip(a.arm)
        speed = float(min(1.0, max(0.05, a.speed)))
        if a.mode == "velocity" and self.last_q is not None:
            vmax = self.kin.velocity_limit * speed
            values = np.clip((q - self.last_q) / self.period, -vmax, vmax)
            mode = "velocity"
        else:
            values, mode = q, "position"
        self._pub_joints.put(JointCommand(tick=tick, limb=self.side, mode=mode,
                                          names=list(self.kin.joint_names), values=[float(v) for v in values],
                                          speed=speed))
        if a.gripper is not None:
            self._pub_gripper.put(GripperCommand(tick=tick, side=self.side, action=a.gripper))
        if a.say is not None:
            self._pub_say.put(SayCommand(tick=tick, text=a.say[0], kind=a.say[1]))
        for st in out.statuses:
            self._pub_status.put(st)
        if out.world_model is not None:
            self._pub_wm.put(out.world_model)

    def novelty(self, variables: list[str], candidates: list[list[float]]) -> list[float] | None:
        try:
            rep = self.bus.query(MOTIVATION_NOVELTY, NoveltyRequest(variables=variables, candidates=candidates),
                                 timeout=self.novelty_timeout)
            return list(rep.novelty)
        except QueryError:
            self.novelty_failures += 1
            return None
