"""Robot-side messages: the clock, sensors and motor commands.

Frames: positions are metres in the robot ``base`` frame (Baxter's torso base link:
x forward, y left, z up). Angles are radians, times are seconds.
"""

from __future__ import annotations

from typing import Literal

from motive.messages.base import Message

ClockMode = Literal["lockstep", "realtime"]
Side = Literal["left", "right"]
Limb = Literal["left", "right", "head"]


class Clock(Message):
    """The robot side's clock: one sample per tick."""

    SCHEMA = "motive/Clock"
    tick: int  # tick counter, starts at 0 after each (re)start of the robot side
    sim_time: float  # seconds of robot time since start (simulated or wall)
    wall_time: float  # UNIX time when the tick was published
    mode: ClockMode
    tick_period: float  # robot-time seconds per tick


class ClockAck(Message):
    """A service's acknowledgement that it finished its work for ``tick`` (lockstep)."""

    SCHEMA = "motive/ClockAck"
    tick: int
    service: str


class JointState(Message):
    """Joint positions (rad, m for prismatic), velocities (rad/s, m/s) and efforts (Nm, N)."""

    SCHEMA = "motive/JointState"
    tick: int
    stamp: float  # robot time, s
    names: list[str]
    position: list[float]
    velocity: list[float]
    effort: list[float]


class GripperState(Message):
    """Electric gripper state."""

    SCHEMA = "motive/GripperState"
    tick: int
    stamp: float
    side: Side
    holding: bool  # an object is held between the fingers
    opening: float  # 0 closed .. 1 fully open
    force: float  # N, grip force (0 when open)


class RangeState(Message):
    """Hand range sensor (IR, pointing out of the palm between the pads)."""

    SCHEMA = "motive/RangeState"
    tick: int
    stamp: float
    side: Side
    distance: float  # m to the first surface, max_range if none
    max_range: float  # m
    object_between_pads: bool  # an object sits between the open fingers


class Pose(Message):
    """A pose in the robot base frame: position (m) and quaternion [x, y, z, w]."""

    SCHEMA = "motive/Pose"
    position: list[float]
    orientation: list[float]


class CameraInfo(Message):
    """Pinhole intrinsics and the optical-frame pose (z forward, x right, y down) in base frame."""

    SCHEMA = "motive/CameraInfo"
    tick: int
    stamp: float
    camera: str  # "head" or "ceiling"
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: Pose
    has_depth: bool


class Image(Message):
    """A camera frame: colour plus optional depth.

    ``encoding``: ``rgb8`` (row-major, height x width x 3 bytes), ``jpeg`` or ``png``.
    ``depth_encoding``: ``""`` (none) or ``32FC1`` (little-endian float32 metres
    along the optical axis, height x width).
    """

    SCHEMA = "motive/Image"
    tick: int
    stamp: float
    camera: str
    width: int
    height: int
    encoding: Literal["rgb8", "jpeg", "png"]
    data: bytes
    depth_encoding: Literal["", "32FC1"] = ""
    depth: bytes = b""


class JointCommand(Message):
    """Joint targets for one limb. ``mode`` position: rad; velocity: rad/s."""

    SCHEMA = "motive/JointCommand"
    tick: int
    limb: Limb
    mode: Literal["position", "velocity"]
    names: list[str]
    values: list[float]
    speed: float = 1.0  # fraction (0, 1] of each joint's velocity limit


class GripperCommand(Message):
    """Open or close an electric gripper, or set an opening in [0, 1]."""

    SCHEMA = "motive/GripperCommand"
    tick: int
    side: Side
    action: Literal["open", "close", "position"]
    position: float = 1.0


class SayCommand(Message):
    """Speech to the humans around the robot; ``kind`` help is a request for help."""

    SCHEMA = "motive/SayCommand"
    tick: int
    text: str
    kind: Literal["speech", "help"] = "speech"
