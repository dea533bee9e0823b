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
    mode: ClockMode  # lockstep: waits for acknowledgements; realtime: free-running
    tick_period: float  # robot-time seconds per tick


class ClockAck(Message):
    """A service's acknowledgement that it finished its work for ``tick`` (lockstep)."""

    SCHEMA = "motive/ClockAck"
    tick: int  # the tick acknowledged
    service: str  # name of the acknowledging service


class JointState(Message):
    """Joint positions (rad, m for prismatic), velocities (rad/s, m/s) and efforts (Nm, N)."""

    SCHEMA = "motive/JointState"
    tick: int  # tick this sample belongs to
    stamp: float  # robot time, s
    names: list[str]  # URDF joint names
    position: list[float]  # rad (m for prismatic), same order as names
    velocity: list[float]  # rad/s (m/s)
    effort: list[float]  # Nm (N)


class GripperState(Message):
    """Electric gripper state."""

    SCHEMA = "motive/GripperState"
    tick: int  # tick this sample belongs to
    stamp: float  # robot time, s
    side: Side  # left or right
    holding: bool  # an object is held between the fingers
    opening: float  # 0 closed .. 1 fully open
    force: float  # N, grip force (0 when open)


class RangeState(Message):
    """Hand range sensor (IR, pointing out of the palm between the pads)."""

    SCHEMA = "motive/RangeState"
    tick: int  # tick this sample belongs to
    stamp: float  # robot time, s
    side: Side  # left or right
    distance: float  # m to the first surface, max_range if none
    max_range: float  # m
    object_between_pads: bool  # an object sits between the open fingers


class Pose(Message):
    """A pose in the robot base frame: position (m) and quaternion [x, y, z, w]."""

    SCHEMA = "motive/Pose"
    position: list[float]  # m [x, y, z]
    orientation: list[float]  # quaternion [x, y, z, w]


class CameraInfo(Message):
    """Pinhole intrinsics and the optical-frame pose (z forward, x right, y down) in base frame."""

    SCHEMA = "motive/CameraInfo"
    tick: int  # tick this sample belongs to
    stamp: float  # robot time, s
    camera: str  # "head" or "ceiling"
    width: int  # pixels
    height: int  # pixels
    fx: float  # focal length, pixels
    fy: float  # focal length, pixels
    cx: float  # principal point, pixels
    cy: float  # principal point, pixels
    pose: Pose  # optical frame in the base frame
    has_depth: bool  # the images of this camera carry depth


class Image(Message):
    """A camera frame: colour plus optional depth.

    ``encoding``: ``rgb8`` (row-major, height x width x 3 bytes), ``jpeg`` or ``png``.
    ``depth_encoding``: ``""`` (none) or ``32FC1`` (little-endian float32 metres
    along the optical axis, height x width).
    """

    SCHEMA = "motive/Image"
    tick: int  # tick this sample belongs to
    stamp: float  # robot time, s
    camera: str  # camera name
    width: int  # pixels
    height: int  # pixels
    encoding: Literal["rgb8", "jpeg", "png"]  # colour encoding
    data: bytes  # colour pixels
    depth_encoding: Literal["", "32FC1"] = ""  # "" none, 32FC1 float32 metres
    depth: bytes = b""  # depth pixels


class JointCommand(Message):
    """Joint targets for one limb. ``mode`` position: rad; velocity: rad/s."""

    SCHEMA = "motive/JointCommand"
    tick: int  # the tick this command answers
    limb: Limb  # left, right or head
    mode: Literal["position", "velocity"]  # position targets or velocity targets
    names: list[str]  # joints of the limb
    values: list[float]  # rad (position) or rad/s (velocity)
    speed: float = 1.0  # fraction (0, 1] of each joint's velocity limit


class GripperCommand(Message):
    """Open or close an electric gripper, or set an opening in [0, 1]."""

    SCHEMA = "motive/GripperCommand"
    tick: int  # the tick this command answers
    side: Side  # left or right
    action: Literal["open", "close", "position"]  # what to do
    position: float = 1.0  # target opening in [0, 1] for action position


class SayCommand(Message):
    """Speech to the humans around the robot; ``kind`` help is a request for help."""

    SCHEMA = "motive/SayCommand"
    tick: int  # the tick this command answers
    text: str  # what to say
    kind: Literal["speech", "help"] = "speech"  # help: ask a human for help
