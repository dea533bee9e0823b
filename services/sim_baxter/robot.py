"""The Baxter in pybullet: joints and their URDF limits, rate-limited joint control,
the electric grippers and the proprioceptive sensors (joints, grippers, hand range).

Joint control: each limb joint has a *setpoint* that moves toward the commanded target
by at most ``speed * velocity_limit * dt`` per physics step (position mode) or by the
commanded velocity (velocity mode); a PD position motor with the URDF's effort limit
tracks the setpoint. Holding (the safe state) sets every target to the current position.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from motive.joint_commands import check_joint_command
from services.sim_baxter.assets import FINGER_SLOT_SHIFT, baxter_urdf

LIMBS = ("right", "left", "head")
ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
# Baxter's "untucked" neutral pose (arms above the table, grippers down).
HOME = {
    "head_pan": 0.0,
    "right_s0": 0.08, "right_s1": -1.0, "right_e0": 1.19, "right_e1": 1.94,
    "right_w0": -0.67, "right_w1": 1.03, "right_w2": 0.50,
    "left_s0": -0.08, "left_s1": -1.0, "left_e0": -1.19, "left_e1": 1.94,
    "left_w0": 0.67, "left_w1": 1.03, "left_w2": -0.50,
}
FINGER_OPEN = 0.020833  # m, each finger's travel (URDF limit)
# Closed stop of each finger (software limit, like the real gripper's calibrated closed
# position), with the fingers in the wider slot (assets.FINGER_SLOT_SHIFT). Measured by ray
# casts (tests/sim_baxter/test_world.py): the gap between the finger tips is 0.026 m closed
# .. 0.058 m open, between the pads 0.040 .. 0.072 m, so an object narrower than 0.026 m is
# never pinched: it slips.
FINGER_CLOSED = 0.01075 - FINGER_SLOT_SHIFT
PAD_START = 0.02 + 0.0083  # m along the approach axis from the gripper base to the pads
PAD_END = 0.136  # m: the end of the finger tips



@dataclass
class Joint:
    name: str
    index: int
    lower: float
    upper: float
    effort: float
    velocity: float  # limit, rad/s


@dataclass
class LimbTarget:
    mode: str = "position"  # position | velocity
    targets: dict[str, float] = field(default_factory=dict)  # joint -> rad or rad/s
    speed: float = 1.0


Pose = tuple[tuple[float, float, float], tuple[float, float, float, float]]


def _link_frame(cid: int, body: int, link: int) -> Pose:
    """World pose of a link's URDF frame (-1: the base's; pybullet reports the base's inertial frame)."""
    if link >= 0:
        ls = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)
        return ls[4], ls[5]
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    local = p.getDynamicsInfo(body, -1, physicsClientId=cid)[3:5]
    return p.multiplyTransforms(pos, orn, *p.invertTransform(*local))


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C library's stdout (pybullet prints each merged link) for the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@functools.lru_cache(maxsize=4)
def folded_links(urdf: str) -> dict[str, tuple[str, Pose]]:
    """The links that ``URDF_MERGE_FIXED_LINKS`` folds into an ancestor: name -> (the moving link,
    or the base, that carries it; its fixed pose in that link's frame). Measured once on the URDF
    loaded unmerged in a private client."""
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        base = p.getBodyInfo(body, physicsClientId=cid)[0].decode()
        infos = [p.getJointInfo(body, j, physicsClientId=cid) for j in range(p.getNumJoints(body, physicsClientId=cid))]
        out: dict[str, tuple[str, Pose]] = {}
        for j, info in enumerate(infos):
            if info[2] != p.JOINT_FIXED:
                continue
            carrier = info[16]
            while carrier >= 0 and infos[carrier][2] == p.JOINT_FIXED:
                carrier = infos[carrier][16]
            inv = p.invertTransform(*_link_frame(cid, body, carrier))
            rel = p.multiplyTransforms(*inv, *_link_frame(cid, body, j))
            out[info[12].decode()] = (infos[carrier][12].decode() if carrier >= 0 else base, rel)
        return out
    finally:
        p.disconnect(cid)


class Robot:
    """Baxter loaded into physics client ``cid`` with a fixed base at the origin.

    The URDF's fixed links (cameras, sensors, the gripper frames, the finger tips, the torso's
    parts) are merged into the moving link that carries them (``URDF_MERGE_FIXED_LINKS``): the
    same bodies, masses and shapes, 19 links in the dynamics instead of 56, a quarter less
    physics per step (docs/performance.md). ``link`` still knows every URDF link by name (the
    index of the link that carries it) and ``link_pose`` gives any link's frame."""

    def __init__(self, cid: int, render: str = "fast", merge_fixed_links: bool = True) -> None:
        self.cid = cid
        urdf = str(baxter_urdf(render))
        flags = p.URDF_USE_INERTIA_FROM_FILE | (p.URDF_MERGE_FIXED_LINKS if merge_fixed_links else 0)
        with _quiet_stdout():
            self.body = p.loadURDF(urdf, [0, 0, 0], useFixedBase=True, flags=flags, physicsClientId=cid)
        # every URDF link name -> the pybullet link index that carries it (-1: the base)
        self.link: dict[str, int] = {p.getBodyInfo(self.body, physicsClientId=cid)[0].decode(): -1}
        self.joints: dict[str, Joint] = {}
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, j, physicsClientId=cid)
            self.link[info[12].decode()] = j
            if info[2] != p.JOINT_FIXED:
                name = info[1].decode()
                self.joints[name] = Joint(name, j, info[8], info[9], info[10], info[11])
        self._folded: dict[str, Pose] = {}  # a merged link -> its pose in its carrier's frame
        for name, (carrier, rel) in (folded_links(urdf) if merge_fixed_links else {}).items():
            self.link[name] = self.link[carrier]
            self._folded[name] = rel
        self.limb_joints = {
            "right": [f"right_{n}" for n in ARM_JOINTS],
            "left": [f"left_{n}" for n in ARM_JOINTS],
            "head": ["head_pan"],
        }
        self.fingers = {
            "right": ("r_gripper_l_finger_joint", "r_gripper_r_finger_joint"),
            "left": ("l_gripper_l_finger_joint", "l_gripper_r_finger_joint"),
        }
        self.finger_links = {
            side: {self.joints[f].index for f in pair}
            | {self.link[f"{pair[0][:2]}gripper_{k}_finger_tip"] for k in ("l", "r")}
            for side, pair in self.fingers.items()
        }
        self.controlled = [n for limb in LIMBS for n in self.limb_joints[limb]]
        self._idx = [self.joints[n].index for n in self.controlled]
        self._forces = [self.joints[n].effort for n in self.controlled]
        self.setpoint = {n: HOME[n] for n in self.controlled}
        self.target: dict[str, LimbTarget] = {limb: LimbTarget() for limb in LIMBS}
        self.gripper_target = {"right": 1.0, "left": 1.0}  # opening in [0, 1]
        self.gripper_force = 20.0  # N
        self._sent_targets: list[float] | None = None  # what control() last sent to the motors
        self._sent_fingers: dict[str, float] = {}
        for n, q in HOME.items():
            p.resetJointState(self.body, self.joints[n].index, q, physicsClientId=cid)
        for side in ("right", "left"):
            self._set_fingers(side, 1.0, reset=True)
        self.hold()
        self.all_names = sorted(self.joints, key=lambda n: self.joints[n].index)
        self._all_idx = [self.joints[n].index for n in self.all_names]

    # --- commands ------------------------------------------------------------
    def validate(self, limb: str, mode: str, names: list[str], values: list[float], speed: float) -> None:
        """Raise CommandRejected naming what is wrong with a joint command."""
        check_joint_command(limb, mode, names, values, speed, self.limb_joints, self.joints)

    def command(self, limb: str, mode: str, names: list[str], values: list[float], speed: float) -> None:
        self.validate(limb, mode, names, values, speed)
        t = self.target[limb]
        if mode != t.mode:
            t.targets = {}
        t.mode, t.speed = mode, speed
        t.targets.update(zip(names, values, strict=True))

    def hold(self, limbs: tuple[str, ...] = LIMBS) -> None:
        """The safe state: every joint of ``limbs`` holds its current position."""
        for limb in limbs:
            names = self.limb_joints[limb]
            q = self.positions(names)
            self.target[limb] = LimbTarget("position", dict(zip(names, q, strict=True)), 1.0)
            for n, v in zip(names, q, strict=True):
                self.setpoint[n] = v

    def gripper(self, side: str, opening: float) -> None:
        self.gripper_target[side] = min(1.0, max(0.0, opening))

    # --- control --------------------------------------------------------------
    def control(self, dt: float) -> None:
        """Advance setpoints by one physics step of ``dt`` s and drive the motors."""
        for limb in LIMBS:
            t = self.target[limb]
            for n, v in t.targets.items():
                j = self.joints[n]
                sp = self.setpoint[n]
                if t.mode == "position":
                    step = t.speed * j.velocity * dt
                    sp += max(-step, min(step, v - sp))
                else:
                    sp = min(j.upper, max(j.lower, sp + v * dt))
                self.setpoint[n] = sp
        targets = [self.setpoint[n] for n in self.controlled]
        if targets != self._sent_targets:  # a motor keeps its target: send only changes
            p.setJointMotorControlArray(
                self.body, self._idx, p.POSITION_CONTROL,
                targetPositions=targets, forces=self._forces, physicsClientId=self.cid,
            )
            self._sent_targets = targets
        for side in ("right", "left"):
            if self.gripper_target[side] != self._sent_fingers.get(side):
                self._set_fingers(side, self.gripper_target[side])
                self._sent_fingers[side] = self.gripper_target[side]

    def _set_fingers(self, side: str, opening: float, reset: bool = False) -> None:
        lj, rj = (self.joints[n] for n in self.fingers[side])
        q = FINGER_CLOSED + opening * (FINGER_OPEN - FINGER_CLOSED)
        for j, target in ((lj, q), (rj, -q)):
            if reset:
                p.resetJointState(self.body, j.index, target, physicsClientId=self.cid)
            p.setJointMotorControl2(self.body, j.index, p.POSITION_CONTROL, targetPosition=target,
                                    force=self.gripper_force, maxVelocity=0.1, physicsClientId=self.cid)

    # --- sensors --------------------------------------------------------------
    def positions(self, names: list[str]) -> list[float]:
        states = p.getJointStates(self.body, [self.joints[n].index for n in names], physicsClientId=self.cid)
        return [s[0] for s in states]

    def joint_states(self) -> tuple[list[str], list[float], list[float], list[float]]:
        states = p.getJointStates(self.body, self._all_idx, physicsClientId=self.cid)
        return (self.all_names, [s[0] for s in states], [s[1] for s in states], [s[3] for s in states])

    def opening(self, side: str) -> float:
        ql, qr = self.positions(list(self.fingers[side]))
        return float(min(1.0, max(0.0, ((ql - qr) / 2 - FINGER_CLOSED) / (FINGER_OPEN - FINGER_CLOSED))))

    def finger_force(self, side: str) -> float:
        states = p.getJointStates(self.body, [self.joints[n].index for n in self.fingers[side]], physicsClientId=self.cid)
        return float(max(abs(s[3]) for s in states))

    def link_frame(self, name: str) -> Pose:
        """World (= base frame) pose of a URDF link's frame, merged links included."""
        pose = _link_frame(self.cid, self.body, self.link[name])
        rel = self._folded.get(name)
        return p.multiplyTransforms(*pose, *rel) if rel is not None else pose

    def carrier_target(self, name: str, pos: tuple[float, ...], orn: tuple[float, ...]) -> tuple[int, Pose]:
        """The link index that carries URDF link ``name`` and the pose it must take for ``name``
        to be at ``pos``/``orn`` (what pybullet's IK needs for a merged link)."""
        rel = self._folded.get(name)
        if rel is None:
            return self.link[name], (tuple(pos), tuple(orn))
        return self.link[name], p.multiplyTransforms(pos, orn, *p.invertTransform(*rel))

    def link_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World (= base frame) position and 3x3 rotation of a link."""
        pos, orn = self.link_frame(name)
        return np.array(pos), np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)

    def gripper_axis(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gripper base position, approach axis (z) and closing axis (y) in base frame."""
        pos, rot = self.link_pose(f"{side}_gripper_base_link")
        return pos, rot[:, 2], rot[:, 1]

    def range_ray(self, side: str, max_range: float) -> tuple[float, int]:
        """Hand range sensor: a ray along the approach axis from the range link's depth,
        centred between the pads. Returns (distance from the range link's depth, body hit)."""
        base, ax, _ = self.gripper_axis(side)
        rpos, _ = self.link_pose(f"{side}_hand_range_link")
        depth = float(np.dot(rpos - base, ax))
        start_off = 0.055  # clear of the gripper base's own collision cylinder
        a = base + ax * start_off
        b = base + ax * (depth + max_range)
        hit = p.rayTest(a.tolist(), b.tolist(), physicsClientId=self.cid)[0]
        if hit[0] < 0 or hit[0] == self.body:
            return max_range, -1
        d = start_off - depth + hit[2] * (depth + max_range - start_off)
        return float(max(0.0, d)), hit[0]

    def pad_span(self, side: str) -> tuple[float, float]:
        """The pads' extent along the approach axis, in range-sensor distance."""
        base, ax, _ = self.gripper_axis(side)
        rpos, _ = self.link_pose(f"{side}_hand_range_link")
        depth = float(np.dot(rpos - base, ax))
        return PAD_START - depth, PAD_END - depth
