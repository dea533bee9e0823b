"""Forward kinematics of the Baxter arms in numpy, from the URDF's joint chain.

The URDF XML is parsed once (joint origins ``xyz``/``rpy``, axes, types, limits); a link's
pose in the ``base`` frame is the product of the joint transforms from the root to it.
The tip velocity uses the geometric Jacobian (revolute: ``axis x (p_tip - p_joint)``,
prismatic: ``axis``). No physics engine at run time.
"""

from __future__ import annotations

import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
_REL_URDF = "cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"


def default_urdf() -> Path:
    """The Baxter URDF shipped by the example-robot-data package of this environment."""
    for key in ("purelib", "platlib"):
        p = Path(sysconfig.get_paths()[key]) / _REL_URDF
        if p.exists():
            return p
    raise FileNotFoundError(f"Baxter URDF not found under site-packages ({_REL_URDF}); set urdf_path")


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_angle(axis: np.ndarray, q: float) -> np.ndarray:
    x, y, z = axis
    c, s = np.cos(q), np.sin(q)
    C = 1 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


@dataclass(frozen=True)
class Joint:
    name: str
    type: str  # revolute, continuous, prismatic, fixed
    parent: str
    child: str
    origin: np.ndarray  # 4x4
    axis: np.ndarray  # unit, in the child frame
    effort: float
    lower: float
    upper: float


class Kinematics:
    """The URDF's kinematic tree; poses of links in the root (``base``) frame."""

    def __init__(self, urdf: str | Path | None = None) -> None:
        path = Path(urdf) if urdf else default_urdf()
        root = ET.parse(path).getroot()
        self.joints: dict[str, Joint] = {}
        self._by_child: dict[str, Joint] = {}
        for j in root.iter("joint"):
            if j.get("type") is None or j.find("parent") is None:
                continue  # transmission-style references
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            T = np.eye(4)
            T[:3, :3] = rpy_matrix(*rpy)
            T[:3, 3] = xyz
            a = j.find("axis")
            axis = np.array([float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()])
            axis = axis / (np.linalg.norm(axis) or 1.0)
            lim = j.find("limit")
            joint = Joint(
                name=j.get("name", ""),
                type=j.get("type", "fixed"),
                parent=j.find("parent").get("link", ""),
                child=j.find("child").get("link", ""),
                origin=T,
                axis=axis,
                effort=float(lim.get("effort", "0")) if lim is not None else 0.0,
                lower=float(lim.get("lower", "0")) if lim is not None else 0.0,
                upper=float(lim.get("upper", "0")) if lim is not None else 0.0,
            )
            self.joints[joint.name] = joint
            self._by_child[joint.child] = joint
        self._chains: dict[str, list[Joint]] = {}

    def chain(self, link: str) -> list[Joint]:
        """Joints from the root to ``link``, root first."""
        c = self._chains.get(link)
        if c is None:
            if link not in self._by_child and not any(j.parent == link for j in self.joints.values()):
                raise KeyError(f"link '{link}' is not in the URDF")
            c = []
            cur = link
            while cur in self._by_child:
                j = self._by_child[cur]
                c.append(j)
                cur = j.parent
            c.reverse()
            self._chains[link] = c
        return c

    def effort_limit(self, joint: str) -> float:
        j = self.joints.get(joint)
        return j.effort if j else 0.0

    def frames(self, link: str, q: dict[str, float]) -> tuple[np.ndarray, list[tuple[Joint, np.ndarray]]]:
        """Pose (4x4) of ``link`` and the pose of every moving joint's frame on the way."""
        T = np.eye(4)
        moving = []
        for j in self.chain(link):
            T = T @ j.origin
            if j.type in ("revolute", "continuous", "prismatic"):
                moving.append((j, T.copy()))
                v = q.get(j.name, 0.0)
                M = np.eye(4)
                if j.type == "prismatic":
                    M[:3, 3] = j.axis * v
                else:
                    M[:3, :3] = axis_angle(j.axis, v)
                T = T @ M
        return T, moving

    def pose(self, link: str, q: dict[str, float]) -> np.ndarray:
        """4x4 pose of ``link`` in the root frame for joint values ``q`` (missing joints: 0)."""
        return self.frames(link, q)[0]

    def velocity(self, link: str, q: dict[str, float], qd: dict[str, float]) -> np.ndarray:
        """Linear velocity (m/s, root frame) of ``link``'s origin for joint velocities ``qd``."""
        T, moving = self.frames(link, q)
        p = T[:3, 3]
        v = np.zeros(3)
        for j, F in moving:
            rate = qd.get(j.name, 0.0)
            if not rate:
                continue
            a = F[:3, :3] @ j.axis
            v += rate * (a if j.type == "prismatic" else np.cross(a, p - F[:3, 3]))
        return v


def tip_link(side: str) -> str:
    """The gripper tip (tool) frame of an arm."""
    return f"{side}_gripper"
