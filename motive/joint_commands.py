"""The robot side's check of a joint command (docs/contract.md: cmd/joints/<limb>).

Every robot-side implementation (simulator, Baxter bridge) rejects the same commands with
the same reasons: unknown limb or joint, mismatched lengths, a non-finite value, a
position outside the URDF's limits, a velocity beyond its velocity limit, a bad speed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Protocol


class CommandRejected(ValueError):
    """A command that cannot be applied to the robot; the message says why."""


class JointLimit(Protocol):
    lower: float  # rad (m)
    upper: float  # rad (m)
    velocity: float  # rad/s (m/s)


def check_joint_command(
    limb: str,
    mode: str,
    names: Sequence[str],
    values: Sequence[float],
    speed: float,
    limb_joints: Mapping[str, Sequence[str]],
    limits: Mapping[str, JointLimit],
) -> None:
    """Raise CommandRejected naming what is wrong with a joint command."""
    if limb not in limb_joints:
        raise CommandRejected(f"unknown limb {limb!r}")
    if len(names) != len(values):
        raise CommandRejected(f"{len(names)} names but {len(values)} values")
    if not names:
        raise CommandRejected("no joints named")
    if not (math.isfinite(speed) and 0 < speed <= 1):
        raise CommandRejected(f"speed {speed} not in (0, 1]")
    allowed = limb_joints[limb]
    for n, v in zip(names, values, strict=True):
        if n not in allowed:
            raise CommandRejected(f"unknown joint {n!r} for limb {limb} (joints: {', '.join(allowed)})")
        if not math.isfinite(v):
            raise CommandRejected(f"joint {n}: value {v} is not finite")
        j = limits[n]
        if mode == "position" and not (j.lower - 1e-6 <= v <= j.upper + 1e-6):
            raise CommandRejected(f"joint {n}: {v:.4f} rad outside limits [{j.lower:.4f}, {j.upper:.4f}]")
        if mode == "velocity" and abs(v) > j.velocity + 1e-6:
            raise CommandRejected(f"joint {n}: {v:.4f} rad/s beyond velocity limit {j.velocity:.4f}")
