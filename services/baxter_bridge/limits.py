"""Baxter's joints, their limits and the validation of joint commands.

The limits are those of the Baxter URDF (``baxter_description``, the file the simulator
loads), so the bridge rejects exactly what the simulator rejects.
"""

from __future__ import annotations

from dataclasses import dataclass

from motive.joint_commands import CommandRejected, check_joint_command

ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")



@dataclass(frozen=True)
class JointLimit:
    lower: float  # rad
    upper: float  # rad
    velocity: float  # rad/s
    effort: float  # Nm


_ARM = {
    "s0": JointLimit(-1.70167993878, 1.70167993878, 1.5, 50.0),
    "s1": JointLimit(-2.147, 1.047, 1.5, 50.0),
    "e0": JointLimit(-3.05417993878, 3.05417993878, 1.5, 50.0),
    "e1": JointLimit(-0.05, 2.618, 1.5, 50.0),
    "w0": JointLimit(-3.059, 3.059, 4.0, 15.0),
    "w1": JointLimit(-1.57079632679, 2.094, 4.0, 15.0),
    "w2": JointLimit(-3.059, 3.059, 4.0, 15.0),
}
LIMITS: dict[str, JointLimit] = {f"{side}_{j}": lim for side in ("right", "left") for j, lim in _ARM.items()}
LIMITS["head_pan"] = JointLimit(-1.3963, 1.3963, 10000.0, 50000.0)

LIMB_JOINTS: dict[str, list[str]] = {
    "right": [f"right_{j}" for j in ARM_JOINTS],
    "left": [f"left_{j}" for j in ARM_JOINTS],
    "head": ["head_pan"],
}
ALL_JOINTS: list[str] = LIMB_JOINTS["head"] + LIMB_JOINTS["right"] + LIMB_JOINTS["left"]


def validate(limb: str, mode: str, names: list[str], values: list[float], speed: float) -> None:
    """Raise CommandRejected naming what is wrong with a joint command (as the simulator does)."""
    if limb == "head" and mode != "position" and limb in LIMB_JOINTS:
        raise CommandRejected("the head takes position commands only (HeadPanCommand)")
    check_joint_command(limb, mode, names, values, speed, LIMB_JOINTS, LIMITS)
