"""Helpers of the sim_baxter tests: start the sim under the stack, drive it in lockstep,
and an IK of the test's own (pybullet on the same URDF, in the test process)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import yaml

from motive import keys as K
from motive.bus import Bus
from motive.clock import ClockFollower
from motive.messages import GripperCommand, JointCommand, SimTruth
from motive.testing import Stack

ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def start_sim(stack: Stack, *sets: str, scenario: str | Path = "bootstrap", name: str = "sim_baxter") -> None:
    args = ["--set", f"scenario={scenario}"]
    for s in sets:
        args += ["--set", s]
    stack.start_service("sim_baxter", *args, name=name)
    stack.wait_alive([name], 30)


def write_scenario(tmp: Path, base: str = "bootstrap", **over: object) -> Path:
    """A copy of a shipped scenario with top-level fields replaced."""
    src = Path(__file__).resolve().parents[2] / "experiments" / "scenarios" / f"{base}.yaml"
    data = yaml.safe_load(src.read_text())
    data.update(over)
    out = tmp / f"{base}_test.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def in_process_sim(tmp: Path, **over: object):  # noqa: ANN201 - a services.sim_baxter.sim.Sim
    """The operational scenario (top-level fields replaced) in a Sim of this process, no cameras."""
    from services.sim_baxter.config import SimConfig
    from services.sim_baxter.scenario import load_scenario
    from services.sim_baxter.sim import Sim

    return Sim(SimConfig(cameras=False), load_scenario(write_scenario(tmp, "operational", **over)))


def tick_sim(sim, n: int = 1) -> None:  # noqa: ANN001
    """Advance an in-process Sim ``n`` ticks as the service does (samples, then the tick's logic)."""
    for _ in range(n):
        sim.tick += 1
        for _ in range(sim.samples_per_tick):
            sim.sample()
        sim.end_tick()


class Driver:
    """Drives a lockstep sim whose ``ack_from`` is ``[service]``: one ``step`` = one tick."""

    def __init__(self, bus: Bus, service: str = "test", declare: bool = True) -> None:
        self.bus = bus
        bus.declare_health(service)  # a lockstep sim waits for its acknowledgers to be alive
        self.clock = ClockFollower(bus, service)
        self.truth = bus.latest(K.SIM_TRUTH)
        self.joints = bus.latest(K.JOINTS)
        self.grip = {s: bus.latest(K.GRIPPER, side=s) for s in ("right", "left")}
        self.events = bus.inbox(K.SIM_EVENTS, 10000)
        self.seen_events: list = []
        self.tick = -1
        if declare:  # publishers declared up front, as an executive does (not required: the
            # sim handles commands and acks in arrival order, test_motion.py)
            for limb in ("right", "left", "head"):
                bus.publisher(K.CMD_JOINTS, limb=limb)
            for side in ("right", "left"):
                bus.publisher(K.CMD_GRIPPER, side=side)
            bus.publisher(K.CMD_SAY)

    def first(self, timeout: float = 30.0) -> int:
        """Wait for the first clock (a sim started before this subscribed republishes on ack)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            c = self.clock.wait_tick(self.tick, 1.0)
            if c is not None:
                self.tick = c.tick
                return c.tick
            self.clock.ack(0)  # the sim waits for ack(0) of tick 0, which we may have missed
        raise TimeoutError("no clock from the sim")

    def step(self, n: int = 1, timeout: float = 30.0) -> SimTruth:
        for _ in range(n):
            self.clock.ack(self.tick)
            c = self.clock.wait_tick(self.tick, timeout)
            assert c is not None, f"no tick after {self.tick}"
            self.tick = c.tick
        # truth of this tick was published just before its clock, the joints of the tick's last
        # sensor period before that (stamped with the clock's sim_time); each subscription's
        # callback runs in a thread of its own, so they may be handled after the clock's. Joint
        # samples are best effort: if the last one was dropped, the newest of the tick will do
        now = time.monotonic()
        deadline, last_wait = now + 5, now + 0.5
        while time.monotonic() < deadline:
            t, js = self.truth.get(), self.joints.get()
            if t is not None and t.tick >= self.tick and js is not None and js.tick >= self.tick and (
                    js.stamp >= c.sim_time - 1e-9 or time.monotonic() > last_wait):
                return t
            time.sleep(0.005)
        raise TimeoutError(f"no sim/truth or joint state for tick {self.tick}")

    def drain_events(self) -> list:
        self.seen_events += [r.msg for r in self.events.drain()]
        return self.seen_events

    def kinds(self) -> list[str]:
        return [e.kind for e in self.drain_events()]

    def q(self) -> dict[str, float]:
        js = self.joints.get()
        return dict(zip(js.names, js.position, strict=True))

    def arm(self, names: list[str], values: list[float], side: str = "right", speed: float = 0.6,
            mode: str = "position") -> None:
        self.bus.publish(K.CMD_JOINTS, JointCommand(tick=self.tick, limb=side, mode=mode, names=names,
                                                     values=values, speed=speed), limb=side)

    def gripper(self, action: str, side: str = "right") -> None:
        self.bus.publish(K.CMD_GRIPPER, GripperCommand(tick=self.tick, side=side, action=action), side=side)

    def obj(self, name: str) -> np.ndarray:
        t = self.truth.get()
        return np.array(next(o.position for o in t.objects if o.name == name))


class IK:
    """The test's own kinematic model: pybullet IK on the same URDF, gripper pointing down."""

    def __init__(self) -> None:
        import pybullet as p

        from services.sim_baxter.assets import baxter_urdf

        self.p = p
        self.c = p.connect(p.DIRECT)
        self.body = p.loadURDF(str(baxter_urdf("fast")), useFixedBase=True, physicsClientId=self.c)
        self.joints: dict[str, tuple[int, float, float]] = {}
        self.link: dict[str, int] = {}
        for i in range(p.getNumJoints(self.body, physicsClientId=self.c)):
            ji = p.getJointInfo(self.body, i, physicsClientId=self.c)
            self.link[ji[12].decode()] = i
            if ji[2] != p.JOINT_FIXED:
                self.joints[ji[1].decode()] = (i, ji[8], ji[9])
        self.movable = sorted(self.joints, key=lambda n: self.joints[n][0])

    def solve(self, pos: list[float], q_now: dict[str, float], side: str = "right",
              yaw: float = 0.0) -> tuple[list[str], list[float]]:
        p = self.p
        for n, q in q_now.items():
            p.resetJointState(self.body, self.joints[n][0], q, physicsClientId=self.c)
        lo = [self.joints[n][1] for n in self.movable]
        hi = [self.joints[n][2] for n in self.movable]
        names = [f"{side}_{j}" for j in ARM]
        for _ in range(5):  # re-solve from the last solution: pybullet's IK converges in steps
            sol = p.calculateInverseKinematics(
                self.body, self.link[f"{side}_gripper"], pos, p.getQuaternionFromEuler([np.pi, 0, yaw]),
                lowerLimits=lo, upperLimits=hi, jointRanges=[h - lo_ for lo_, h in zip(lo, hi, strict=True)],
                restPoses=[q_now[n] for n in self.movable], maxNumIterations=200, residualThreshold=1e-5,
                physicsClientId=self.c)
            d = dict(zip(self.movable, sol, strict=True))
            for n in names:
                p.resetJointState(self.body, self.joints[n][0], float(np.clip(d[n], *self.joints[n][1:])),
                                  physicsClientId=self.c)
        return names, [p.getJointState(self.body, self.joints[n][0], physicsClientId=self.c)[0] for n in names]


def move_to(drv: Driver, ik: IK, pos: np.ndarray, ticks: int = 3, waypoints: int = 1, side: str = "right") -> None:
    """Move the gripper tip to ``pos`` along ``waypoints`` straight-line segments (lockstep)."""
    pos = np.asarray(pos, float)
    start = np.asarray(_tip(drv, ik, side))
    per = max(1, ticks // waypoints)
    for a in np.linspace(0, 1, waypoints + 1)[1:]:
        names, vals = ik.solve((start + (pos - start) * a).tolist(), drv.q(), side)
        drv.arm(names, vals, side)
        drv.step(per)


def _tip(drv: Driver, ik: IK, side: str) -> list[float]:
    p = ik.p
    for n, q in drv.q().items():
        p.resetJointState(ik.body, ik.joints[n][0], q, physicsClientId=ik.c)
    return list(p.getLinkState(ik.body, ik.link[f"{side}_gripper"], computeForwardKinematics=True,
                               physicsClientId=ik.c)[4])


def python() -> str:
    return sys.executable
