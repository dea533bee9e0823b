"""The executive's own kinematic model of Baxter: FK and IK from the URDF.

A pybullet DIRECT instance of its own holds the robot alone (never the simulator's
world). IK is pybullet's null-space IK refined by damped least squares on the
7 arm joints, with the URDF's joint limits enforced; an answer whose residual
is above tolerance is reported as "no IK solution" (:class:`IKError`).

The tool frame is ``<side>_gripper`` (the fingertip centre of the electric
gripper). "Pointing down" means the tool z axis along -z of the base frame;
the yaw about that axis is a parameter (0: fingers close along the base y axis).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import tempfile
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb

ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
# A comfortable "gripper above the table, pointing down" posture (from IK; also the safe pose).
READY = {
    "right": (0.08, -0.88, 1.17, 1.88, -0.64, 1.05, 0.53),
    "left": (-0.08, -0.88, -1.17, 1.88, 0.64, 1.05, -0.53),
}


def baxter_urdf_path() -> Path:
    """The example-robot-data Baxter URDF, with package:// paths rewritten (cached file)."""
    import sysconfig

    roots = [Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"]
    for root in roots:
        src = root / "example-robot-data" / "robots" / "baxter_description" / "urdf" / "baxter.urdf"
        if src.exists():
            out = Path(tempfile.gettempdir()) / f"motive_policies_baxter_{os.getuid()}.urdf"
            text = src.read_text()
            text = re.sub(r"package://example-robot-data/", str(root / "example-robot-data") + "/", text)
            if not out.exists() or out.read_text() != text:
                tmp = out.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(text)
                tmp.replace(out)
            return out
    raise FileNotFoundError("example-robot-data's baxter.urdf not found (pip install example-robot-data)")


def arm_chain_urdf_path(side: str) -> Path:
    """The Baxter URDF cut down to the kinematic chain from the base to ``<side>_gripper`` (the
    links on that path and the joints between them, inertials kept, no visuals or collisions;
    cached file). FK, Jacobians and IK of that chain come out bit for bit as on the whole robot
    (the same operations along the same chain: tests/policies/test_kinematics.py), at a fraction
    of the cost: pybullet's forward kinematics and Jacobians run over every link (12, not 56)."""
    root = ET.fromstring(baxter_urdf_path().read_text())
    parent_joint = {j.find("child").get("link"): j for j in root.findall("joint")}
    keep, link = set(), f"{side}_gripper"
    while link in parent_joint:
        keep.add(link)
        link = parent_joint[link].find("parent").get("link")
    keep.add(link)
    def off_chain(el: ET.Element) -> bool:
        if el.tag == "link":
            return el.get("name") not in keep
        if el.tag == "joint":
            return el.find("child").get("link") not in keep
        return el.tag in ("transmission", "gazebo")

    for el in list(root):
        if off_chain(el):
            root.remove(el)
    for el in root.findall("link"):
        for tag in ("visual", "collision"):
            for e in el.findall(tag):
                el.remove(e)
    text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha1(text.encode()).hexdigest()[:10]
    out = Path(tempfile.gettempdir()) / f"motive_policies_baxter_{side}_chain_{os.getuid()}_{digest}.urdf"
    if not out.exists():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(out)
    return out


def down_quat(yaw: float = 0.0) -> tuple[float, float, float, float]:
    """Quaternion [x,y,z,w] of a tool frame whose z points down, rotated by ``yaw`` about -z."""
    q = pb.getQuaternionFromEuler((math.pi, 0.0, 0.0))
    qz = pb.getQuaternionFromEuler((0.0, 0.0, -yaw))
    return tuple(pb.multiplyTransforms((0, 0, 0), qz, (0, 0, 0), q)[1])  # type: ignore[return-value]


class IKError(ValueError):
    """No IK solution within tolerance for a target."""

    def __init__(self, target: tuple[float, ...], error: float, tol: float) -> None:
        self.target, self.error, self.tol = target, error, tol
        super().__init__(
            f"no IK solution for target {tuple(round(v, 3) for v in target)}: "
            f"residual {error * 100:.1f} cm > {tol * 100:.1f} cm"
        )


@dataclass
class IKResult:
    q: np.ndarray  # 7 arm joint angles
    pos_error: float  # m
    rot_error: float  # rad


class ArmKinematics:
    """FK/IK of one Baxter arm in a private pybullet DIRECT instance. Thread-safe.

    ``chain_only`` (default): the model holds only the arm's chain (arm_chain_urdf_path), 2x
    cheaper per IK than the whole robot and the same answers bit for bit."""

    def __init__(self, side: str = "right", tol: float = 0.01, rot_tol: float = 0.15,
                 chain_only: bool = True) -> None:
        if side not in ("left", "right"):
            raise ValueError(f"side must be left or right, not {side!r}")
        self.side = side
        self.tol = tol
        self.rot_tol = rot_tol
        self._lock = threading.Lock()
        self._cid = pb.connect(pb.DIRECT)
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        urdf = arm_chain_urdf_path(side) if chain_only else baxter_urdf_path()
        self._body = pb.loadURDF(str(urdf), useFixedBase=True, flags=flags, physicsClientId=self._cid)
        self.joint_names = [f"{side}_{j}" for j in ARM_JOINTS]
        name_to_index: dict[str, int] = {}
        link_to_index: dict[str, int] = {}
        self._movable: list[int] = []
        lower, upper, vmax = [], [], []
        for i in range(pb.getNumJoints(self._body, physicsClientId=self._cid)):
            info = pb.getJointInfo(self._body, i, physicsClientId=self._cid)
            name_to_index[info[1].decode()] = i
            link_to_index[info[12].decode()] = i
            if info[2] != pb.JOINT_FIXED:
                self._movable.append(i)
                lower.append(info[8])
                upper.append(info[9])
        self._jidx = [name_to_index[n] for n in self.joint_names]
        self._tool = link_to_index[f"{side}_gripper"]
        self._lower_all = np.array(lower)
        self._upper_all = np.array(upper)
        for i in self._jidx:
            info = pb.getJointInfo(self._body, i, physicsClientId=self._cid)
            vmax.append(info[11])
        self.lower = np.array([pb.getJointInfo(self._body, i, physicsClientId=self._cid)[8] for i in self._jidx])
        self.upper = np.array([pb.getJointInfo(self._body, i, physicsClientId=self._cid)[9] for i in self._jidx])
        self.velocity_limit = np.array(vmax)
        self._arm_in_movable = [self._movable.index(i) for i in self._jidx]
        # positions of every movable joint of this private model (only _set changes them)
        self._q_movable = np.array([pb.getJointState(self._body, j, physicsClientId=self._cid)[0]
                                    for j in self._movable])
        self.ready = np.array(READY[side])
        # the safe/ready pose: the tool 0.25 m above the table's near half, pointing down
        ready_pos = (0.62, -0.28 if side == "right" else 0.28, 0.06)
        self.ready = self.ik(ready_pos, 0.0, seed=self.ready).q
        self.ready_pos = self.fk(self.ready)[0]

    def close(self) -> None:
        with self._lock:
            if self._cid is not None and pb.isConnected(self._cid):
                pb.disconnect(self._cid)
            self._cid = None  # type: ignore[assignment]

    # --- low level ---------------------------------------------------------------
    def _set(self, q: np.ndarray) -> None:
        # one call for the 7 joints (a resetJointState each cost ~11 us, most of an IK solve)
        pb.resetJointStatesMultiDof(self._body, self._jidx, [[float(v)] for v in q],
                                    physicsClientId=self._cid)
        self._q_movable[self._arm_in_movable] = q

    def _tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        st = pb.getLinkState(self._body, self._tool, computeForwardKinematics=True, physicsClientId=self._cid)
        return np.array(st[4]), np.array(st[5])

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(q, dtype=float), self.lower, self.upper)

    def within_limits(self, q: np.ndarray, eps: float = 1e-6) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - eps) and np.all(q <= self.upper + eps))

    # --- FK ----------------------------------------------------------------------
    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool position (m, base frame) and quaternion [x,y,z,w] for arm joints ``q``."""
        with self._lock:
            self._set(np.asarray(q, dtype=float))
            return self._tool_pose()

    # --- IK ----------------------------------------------------------------------
    @staticmethod
    def _rot_error(q_cur: np.ndarray, q_des: np.ndarray) -> np.ndarray:
        """Axis-angle vector rotating the current orientation onto the desired one."""
        d = pb.getDifferenceQuaternion(tuple(q_cur), tuple(q_des))
        axis, angle = pb.getAxisAngleFromQuaternion(d)
        if angle > math.pi:
            angle -= 2 * math.pi
        return np.array(axis) * angle

    def _joint_vector(self) -> list[float]:
        """Every movable joint's position, as getJointState would read it (only _set moves joints)."""
        return self._q_movable.tolist()

    def _dls(self, q: np.ndarray, pos: np.ndarray, quat: np.ndarray, iters: int) -> np.ndarray:
        zeros = [0.0] * len(self._movable)
        for _ in range(iters):
            self._set(q)
            p, o = self._tool_pose()
            ep = pos - p
            eo = self._rot_error(o, quat)
            if np.linalg.norm(ep) < 1e-4 and np.linalg.norm(eo) < 1e-3:
                break
            allq = self._joint_vector()
            jl, ja = pb.calculateJacobian(
                self._body, self._tool, (0, 0, 0), allq, zeros, zeros, physicsClientId=self._cid
            )
            J = np.vstack([np.array(jl)[:, self._arm_in_movable], 0.3 * np.array(ja)[:, self._arm_in_movable]])
            e = np.concatenate([ep, 0.3 * eo])
            lam = 0.02
            dq = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(6), e)
            step = np.clip(dq, -0.3, 0.3)
            q = self.clip(q + step)
        return q

    def ik(
        self,
        pos: tuple[float, float, float] | np.ndarray,
        yaw: float = 0.0,
        seed: np.ndarray | None = None,
        quat: tuple[float, ...] | None = None,
    ) -> IKResult:
        """Joint angles putting the tool at ``pos`` pointing down (or at ``quat``).

        Tries the seed (current posture), then the ready posture; raises IKError when
        the best residual is above tolerance.
        """
        pos = np.asarray(pos, dtype=float)
        quat_t = np.asarray(quat if quat is not None else down_quat(yaw), dtype=float)
        seeds = [np.asarray(seed, dtype=float)] if seed is not None else []
        seeds.append(self.ready)
        best: IKError | IKResult | None = None
        ref = seeds[0]
        with self._lock:
            cands: list[IKResult] = []
            for s in seeds:
                s = self.clip(s)
                # the local solution (damped least squares from the seed) ...
                q = self._dls(s.copy(), pos, quat_t, 80)
                cands.append(self._result(q, pos, quat_t))
                if self._good(cands[-1], 0.2):
                    break
                # ... and pybullet's null-space IK, refined
                self._set(s)
                rest = [0.0] * len(self._movable)
                for k, qi in zip(self._arm_in_movable, s, strict=True):
                    rest[k] = float(qi)
                sol = pb.calculateInverseKinematics(
                    self._body, self._tool, tuple(pos), tuple(quat_t),
                    lowerLimits=list(self._lower_all), upperLimits=list(self._upper_all),
                    jointRanges=list(self._upper_all - self._lower_all), restPoses=rest,
                    maxNumIterations=100, residualThreshold=1e-5, physicsClientId=self._cid,
                )
                q = self._dls(self.clip(np.array(sol)[self._arm_in_movable]), pos, quat_t, 60)
                cands.append(self._result(q, pos, quat_t))
                if any(self._good(c, 1.0) for c in cands):
                    break
            good = [c for c in cands if self._good(c, 1.0)]
            if good:  # the solution closest to the seed: no jumps between IK branches
                best = min(good, key=lambda c: float(np.max(np.abs(c.q - ref))))
            else:
                best = min(cands, key=lambda c: c.pos_error + 0.05 * c.rot_error)
        assert best is not None
        if best.pos_error > self.tol or best.rot_error > self.rot_tol:
            raise IKError(tuple(pos), max(best.pos_error, best.rot_error * 0.1), self.tol)
        return best

    def _result(self, q: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> IKResult:
        self._set(q)
        p, o = self._tool_pose()
        return IKResult(q, float(np.linalg.norm(pos - p)), float(np.linalg.norm(self._rot_error(o, quat))))

    def _good(self, r: IKResult, frac: float) -> bool:
        return r.pos_error <= self.tol * frac and r.rot_error <= self.rot_tol * frac

    def reachable(self, pos: tuple[float, float, float], yaw: float = 0.0, seed: np.ndarray | None = None) -> bool:
        try:
            self.ik(pos, yaw, seed)
            return True
        except IKError:
            return False

    # --- named motions (targets for the tool, gripper pointing down) ------------
    def reach(self, pos, yaw: float = 0.0, seed=None) -> IKResult:
        """The tool at ``pos``."""
        return self.ik(pos, yaw, seed)

    def approach(self, pos, height: float = 0.12, yaw: float = 0.0, seed=None) -> IKResult:
        """Pre-grasp: the tool ``height`` above ``pos``."""
        return self.ik((pos[0], pos[1], pos[2] + height), yaw, seed)

    def descend(self, pos, yaw: float = 0.0, seed=None) -> IKResult:
        """Down onto ``pos`` (grasp height)."""
        return self.ik(pos, yaw, seed)

    def lift(self, pos, height: float = 0.15, yaw: float = 0.0, seed=None) -> IKResult:
        """Up ``height`` above ``pos`` (after a grasp)."""
        return self.ik((pos[0], pos[1], pos[2] + height), yaw, seed)

    def place(self, pos, clearance: float = 0.0, yaw: float = 0.0, seed=None) -> IKResult:
        """The tool at ``pos`` + ``clearance`` above it (release height)."""
        return self.ik((pos[0], pos[1], pos[2] + clearance), yaw, seed)


def interpolate(q0: np.ndarray, q1: np.ndarray, max_step: float) -> list[np.ndarray]:
    """Joint waypoints from q0 to q1, no joint moving more than ``max_step`` rad per waypoint."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    n = max(1, int(math.ceil(float(np.max(np.abs(q1 - q0))) / max_step)))
    return [q0 + (q1 - q0) * (k / n) for k in range(1, n + 1)]
