"""Joint commands reach their targets; grasping holds the green brick and not a too-small
object (multi-process, lockstep driven by the test)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from tests.sim_baxter.helpers import IK, Driver, move_to, start_sim

pytestmark = pytest.mark.multiprocess

TOLERANCE = 0.01  # rad: a position target is reached within this


def test_joint_command_reaches_target(stack) -> None:
    start_sim(stack, "ack_from=[test]", "cameras=false")
    with stack.bus("test") as bus:
        drv = Driver(bus)
        drv.first()
        drv.step()
        q0 = drv.q()
        target = {"right_s0": -0.3, "right_s1": -0.6, "right_e1": 1.5, "right_w1": 1.2}
        drv.arm(list(target), list(target.values()), speed=0.5)
        # s0 moves 0.38 rad at 0.5 * 1.5 rad/s: ~0.5 s; e1 0.44 rad; allow 3 ticks
        drv.step(3)
        q = drv.q()
        for n, v in target.items():
            assert abs(q[n] - v) < TOLERANCE, (n, q[n], v)
        assert abs(q["right_e0"] - q0["right_e0"]) < 0.02  # untouched joint held
        # rate limit: a slow command is still on its way after one tick
        t0 = drv.clock.last.sim_time  # the command applies from here (the next sensor period)
        drv.arm(["right_s0"], [0.5], speed=0.1)  # 0.8 rad at 0.15 rad/s
        drv.step()
        js = drv.joints.get()
        mid = dict(zip(js.names, js.position, strict=True))["right_s0"]
        # 1.0 s of motion, less if the tick's last joint samples were dropped (best effort)
        dt = js.stamp - t0
        assert js.tick == drv.tick and dt > 0.45, (js.tick, drv.tick, dt)
        assert -0.3 + 0.10 * dt < mid < -0.3 + 0.20 * dt, (mid, dt)
        # velocity mode on the head: 0.5 rad/s for one tick
        drv.arm(["head_pan"], [0.5], side="head", mode="velocity")
        drv.step()
        drv.arm(["head_pan"], [0.0], side="head", mode="velocity")
        drv.step()
        assert abs(drv.q()["head_pan"] - 0.5) < 0.05
    assert stack.stop("sim_baxter") == 0


def test_a_command_sent_before_the_ack_applies_from_the_next_tick(stack) -> None:
    """Lockstep: a command published before ClockAck(k) drives the joint from the first
    sensor period of tick k+1, also as the first put on a freshly declared publisher. Velocity
    pulses of one tick at 0.5 rad/s: a start or a stop one sensor period late leaves the head
    0.05 rad off (the sim once counted the ack before the command queued ahead of it: zenoh
    runs each subscription's callback in a thread of its own unless it is ordered)."""
    start_sim(stack, "ack_from=[test]", "cameras=false")
    with stack.bus("test") as bus:
        drv = Driver(bus, declare=False)
        drv.first()
        drv.step()
        for i in range(8):
            sign = 1.0 if i % 2 == 0 else -1.0
            drv.arm(["head_pan"], [0.5 * sign], side="head", mode="velocity")
            drv.step()
            drv.arm(["head_pan"], [0.0], side="head", mode="velocity")
            drv.step(2)  # the PD motor settles on the setpoint
            want = 0.5 if sign > 0 else 0.0
            assert abs(drv.q()["head_pan"] - want) < TOLERANCE, (i, drv.q()["head_pan"], want)
    assert stack.stop("sim_baxter") == 0


def _pick(drv: Driver, ik: IK, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Open, go above ``name``, descend, close, lift 0.2 m; returns (start, lifted) positions."""
    start = drv.obj(name)
    drv.gripper("open")
    move_to(drv, ik, start + [0, 0, 0.15], ticks=3)
    move_to(drv, ik, start + [0, 0, 0.0], ticks=2, waypoints=2)
    drv.gripper("close")
    drv.step()
    move_to(drv, ik, start + [0, 0, 0.20], ticks=2, waypoints=2)
    return start, drv.obj(name)


def test_grasp_green_holds_and_carries_small_slips(stack) -> None:
    with _driven_sim(stack) as (drv, ik):
        start, lifted = _pick(drv, ik, "green_block")
        g = drv.grip["right"].get()
        assert g.holding and g.force > 1.0, g
        assert drv.truth.get().holding == {"right": "green_block"}
        assert lifted[2] - start[2] > 0.15, (start, lifted)
        assert np.linalg.norm(lifted[:2] - start[:2]) < 0.03
        # put it back down and release
        move_to(drv, ik, start + [0, 0, 0.005], ticks=2, waypoints=2)
        drv.gripper("open")
        drv.step()
        assert not drv.grip["right"].get().holding
        move_to(drv, ik, start + [0, 0, 0.15], ticks=1)
        assert abs(drv.obj("green_block")[2] - start[2]) < 0.01
        # the orange block (0.02 m) is narrower than the closed finger gap: it slips
        start, lifted = _pick(drv, ik, "orange_block")
        assert not drv.grip["right"].get().holding
        assert lifted[2] - start[2] < 0.02, (start, lifted)
        assert "right" not in drv.truth.get().holding
        assert "grasped" in drv.kinds()


@contextmanager
def _driven_sim(stack) -> Iterator[tuple[Driver, IK]]:  # noqa: ANN001
    """A lockstep sim driven by the test, past its first tick; yields the driver and the IK."""
    start_sim(stack, "ack_from=[test]", "cameras=false")
    with stack.bus("test") as bus:
        drv = Driver(bus)
        drv.first()
        drv.step()
        yield drv, IK()
    assert stack.stop("sim_baxter") == 0


@contextmanager
def _closed_fingers(stack) -> Iterator[tuple[Driver, IK, np.ndarray]]:  # noqa: ANN001
    """The gripper commanded closed; yields the driver, the IK and the green brick's position.
    Nothing may be grasped."""
    with _driven_sim(stack) as (drv, ik):
        start = drv.obj("green_block")
        drv.gripper("close")
        yield drv, ik, start
        assert "right" not in drv.truth.get().holding
        assert "grasped" not in drv.kinds()


def test_closed_fingers_pressed_onto_a_brick_do_not_grasp_it(stack) -> None:
    """Closed fingers brought down onto the green brick touch its top with both tips, then
    spread around it (the push learner's moves did, and each was taken for a grasp), but hold
    nothing (a grasp with open fingers: test_grasp_green_holds_and_carries_small_slips)."""
    with _closed_fingers(stack) as (drv, ik, start):
        move_to(drv, ik, start + [0, 0, 0.15], ticks=3)
        # down onto its top (0.02 above its middle), then on down to its middle: the tips on
        # it, then the fingers spread around it
        for dz in (0.04, 0.02, 0.01, 0.0, -0.01):
            move_to(drv, ik, start + [0, 0, dz], ticks=1)
            assert not drv.grip["right"].get().holding, dz


def test_closed_fingers_pushing_a_brick_face_on_do_not_grasp_it(stack) -> None:
    """Closed fingers pushing the green brick face-on (across the line between the fingers)
    touch it with both fingers from one side: a push, not a grasp (it was taken for one)."""
    with _closed_fingers(stack) as (drv, ik, start):
        move_to(drv, ik, start + [0.07, 0, 0.10], ticks=3)
        move_to(drv, ik, start + [0.07, 0, 0.005], ticks=2, waypoints=2)  # beside it, low
        for dx in (0.04, 0.02, 0.0, -0.02):  # push it 4-5 cm along -x
            move_to(drv, ik, start + [dx, 0, 0.005], ticks=1)
            assert not drv.grip["right"].get().holding, dx
        assert start[0] - drv.obj("green_block")[0] > 0.02  # pushed
