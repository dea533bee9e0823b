"""Run the executive in the test process against a live sim + perception (multi-process tests, bench).

The test process plays the ``policies`` service: the same RobotIO and Executive the service
runs, acknowledging every tick as ``policies``. The sim is reset with ``sim/reset`` between
seeds. Ground truth (``sim/truth``) is read only by the test, to score, never by the executive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from motive import keys as K
from motive.messages import SimResetRequest
from motive.testing import Stack
from services.policies.executive import Executive, ExecutiveConfig
from services.policies.kinematics import ArmKinematics
from services.policies.robot_io import RobotIO


def start_world(stack: Stack, scenario: str = "bootstrap", *sets: str) -> None:
    args = ["--set", f"scenario={scenario}"]
    for s in sets:
        args += ["--set", s]
    stack.start_service("sim_baxter", *args)
    stack.start_service("perception")
    stack.wait_alive(["sim_baxter", "perception"], 60)


@dataclass
class Episode:
    result: str
    reason: str
    ticks: int
    wall: float
    statuses: list[Any] = field(default_factory=list)
    truth: Any = None
    step_ms: list[float] = field(default_factory=list)


class SimRunner:
    def __init__(self, bus, kin: ArmKinematics | None = None, cfg: ExecutiveConfig | None = None,
                 knowledge: Any = None) -> None:
        self.bus = bus
        self.kin = kin or ArmKinematics("right")
        self.io = RobotIO(bus, self.kin, "right", input_timeout=5.0, wait_motivation=False, ack_service="policies")
        self.ex = Executive(cfg or ExecutiveConfig(), self.kin, knowledge, None)
        self.truth = bus.latest(K.SIM_TRUTH)
        self.tick = -1

    def reset(self, seed: int, timeout: float = 30.0, settle: int = 2) -> None:
        rep = self.bus.query(K.SIM_RESET, SimResetRequest(seed=seed), timeout=timeout)
        assert rep.ok, rep
        self.ex.reset_episode()
        self.io.clock_inbox.drain()
        self.tick = -1
        self.run(settle, goal="")  # the first percepts after a reset may still show the old scene


    def next_tick(self, timeout: float = 30.0) -> int:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            t = self.io.next_tick(1.0)
            if t is not None and t == self.tick:  # republished (our ack was late): ack again
                self.io.ack(t)
                continue
            if t is not None:
                self.tick = t
                return t
            self.io.ack(max(self.tick, 0))  # the sim may be waiting for an ack we never sent
        raise TimeoutError("no clock from the sim")

    def run(self, max_ticks: int, start=None, goal: str | None = "", until=None) -> Episode:
        """Tick the executive; ``start(ex, obs)`` is called on the first tick (e.g. start_skill)."""
        t0 = time.monotonic()
        statuses, steps = [], []
        result, reason, n = "running", "", 0
        for n in range(1, max_ticks + 1):
            tick = self.next_tick()
            obs = self.io.observe(tick)
            if n == 1 and start is not None:
                start(self.ex, obs)
            out = self.ex.step(obs, goal)
            self.io.send(out, tick)
            self.io.ack(tick)
            steps.append(out.step_ms)
            statuses += out.statuses
            last = [s for s in out.statuses if s.result in ("success", "failure")]
            if last and start is not None:
                result, reason = last[-1].result, last[-1].reason
                break
            if until is not None and until(obs, out):
                result = "until"
                break
        # one more tick so the truth reflects the final commands
        tick = self.next_tick()
        obs = self.io.observe(tick)
        out = self.ex.step(obs, goal if start is None else "")
        self.io.send(out, tick)
        statuses += out.statuses
        truth = self.wait_truth(tick)
        self.io.ack(tick)
        return Episode(result, reason, n, time.monotonic() - t0, statuses, truth, steps)

    def wait_truth(self, tick: int, timeout: float = 5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            t = self.truth.get()
            if t is not None and t.tick >= tick:
                return t
            time.sleep(0.01)
        return self.truth.get()

    def skill(self, name: str, params: dict, max_ticks: int = 40, goal: str = "test") -> Episode:
        return self.run(max_ticks, start=lambda ex, obs: ex.start_skill(goal, name, name, params, obs), goal=goal)
