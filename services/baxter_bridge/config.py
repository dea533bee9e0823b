"""Configuration of the Baxter bridge. Defaults are those of a stock Baxter (SDK 1.2, ROS 1)."""

from __future__ import annotations

from typing import Literal

import msgspec

from services.baxter_bridge.limits import ALL_JOINTS


class PoseConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A static pose in the robot base frame (Baxter's torso base link)."""

    position: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0])  # m
    orientation: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0, 1.0])  # [x,y,z,w]


class CameraSource(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A ROS camera served as ``sensors/camera/<name>/image`` and ``.../info``."""

    name: str  # the <cam> of the keys: "head" or "ceiling"
    image_topic: str  # a ROS image topic
    image_type: Literal["sensor_msgs/Image", "sensor_msgs/CompressedImage"] = "sensor_msgs/Image"
    info_topic: str = ""  # sensor_msgs/CameraInfo; "" -> the intrinsics below
    depth_topic: str = ""  # sensor_msgs/Image, 32FC1 (m) or 16UC1 (mm), registered to the colour
    throttle_ms: int = 500  # rosbridge-side throttle of the image topics (JSON images are large)
    resize: list[int] = msgspec.field(default_factory=list)  # [width, height] on the bus; [] as is
    output: Literal["rgb8", "jpeg"] = "rgb8"  # Image.encoding on the bus
    jpeg_quality: int = 90
    # the optical frame (z forward, x right, y down) in the base frame (calibrate it)
    pose: PoseConfig = msgspec.field(default_factory=PoseConfig)
    # the camera pans with the head: ``pose`` is at head_pan 0 and turns about the base z axis
    # through ``pan_pivot`` (x, y in m: Baxter's head_pan joint) by the reported head_pan
    follow_head_pan: bool = False
    pan_pivot: list[float] = msgspec.field(default_factory=lambda: [0.06, 0.0])
    # used when info_topic is "" or before the first CameraInfo arrives
    fx: float = 0.0
    fy: float = 0.0
    cx: float = 0.0
    cy: float = 0.0


def _head_camera() -> CameraSource:
    # Baxter's head camera at head_pan 0 (the URDF's head_camera_link position), looking forward
    # and 10.3 degrees down: optical z = (cos, 0, -sin), optical x = base -y
    return CameraSource(
        name="head",
        image_topic="/cameras/head_camera/image",
        info_topic="/cameras/head_camera/camera_info",
        resize=[320, 240],
        pose=PoseConfig(position=[0.18839, 0.0, 0.74968], orientation=[-0.54286, 0.54286, -0.4531, 0.4531]),
        follow_head_pan=True,
    )


class Topics(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """ROS topic names; ``{side}`` is ``left`` or ``right``."""

    joint_states: str = "/robot/joint_states"  # sensor_msgs/JointState
    joint_command: str = "/robot/limb/{side}/joint_command"  # baxter_core_msgs/JointCommand
    speed_ratio: str = "/robot/limb/{side}/set_speed_ratio"  # std_msgs/Float64
    head_pan: str = "/robot/head/command_head_pan"  # baxter_core_msgs/HeadPanCommand
    gripper_state: str = "/robot/end_effector/{side}_gripper/state"  # baxter_core_msgs/EndEffectorState
    gripper_command: str = "/robot/end_effector/{side}_gripper/command"  # .../EndEffectorCommand
    range: str = "/robot/range/{side}_hand_range/state"  # sensor_msgs/Range
    super_enable: str = "/robot/set_super_enable"  # std_msgs/Bool
    say: str = "/motive/say"  # std_msgs/String, e.g. read by a speech node


class BridgeConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """The bridge between a Baxter (through rosbridge) and the Motive bus."""

    rosbridge_url: str = "ws://localhost:9090"  # rosbridge_websocket on the robot's workstation
    connect_timeout: float = 10.0  # s to wait for rosbridge before logging and retrying
    max_retry_delay: float = 5.0  # s, longest back-off between reconnection attempts
    tick_period: float = 1.0  # s (wall = robot time): the clock is published at this period
    sensor_rate_hz: float = 10.0  # joints, grippers and range on the bus (contract rate)
    stale_after: float = 1.0  # s: a ROS sensor older than this is not republished
    command_rate_hz: float = 20.0  # active joint targets are re-sent at this rate (Baxter
    # drops a joint command mode after 0.2 s without a command)
    watchdog_timeout: float = 5.0  # s without cmd/joints/<limb>: the limb holds its position
    send_on_receive: bool = True  # forward a joint command at once (else at the next re-send)
    sides: list[Literal["left", "right"]] = msgspec.field(default_factory=lambda: ["left", "right"])
    joints: list[str] = msgspec.field(default_factory=lambda: list(ALL_JOINTS))  # published
    topics: Topics = msgspec.field(default_factory=Topics)
    cameras: list[CameraSource] = msgspec.field(default_factory=lambda: [_head_camera()])
    gripper_commands: Literal["go", "grip_release"] = "go"  # open/close as "go" to position
    # 100/0 (what baxter_interface does for the electric gripper) or as "grip"/"release"
    gripper_id: int = 65538  # EndEffectorCommand.id until a state reports the hardware id
    gripper_max_force: float = 35.0  # N at EndEffectorState.force = 100 %
    calibrate_grippers: bool = True  # send "calibrate" to a gripper that reports calibrated=0
    range_between_pads: float = 0.07  # m: a range reading below this is an object between the pads
    head_speed_ratio: float = 0.5  # HeadPanCommand.speed_ratio when the command says speed 1
    enable_on_start: bool = True  # publish set_super_enable true at start
    disable_on_stop: bool = True  # safe-stop: hold, then set_super_enable false on shutdown
    check_topics: bool = True  # ask rosapi whether the configured topics exist, log the missing

    def __post_init__(self) -> None:
        if self.tick_period <= 0 or self.sensor_rate_hz <= 0 or self.command_rate_hz <= 0:
            raise ValueError("tick_period, sensor_rate_hz and command_rate_hz must be > 0")
        if not self.rosbridge_url.startswith(("ws://", "wss://")):
            raise ValueError(f"rosbridge_url {self.rosbridge_url!r} must start with ws:// or wss://")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"camera names must be unique: {names}")
        for c in self.cameras:
            if c.resize and (len(c.resize) != 2 or min(c.resize) <= 0):
                raise ValueError(f"camera {c.name}: resize must be [width, height] > 0")
            if len(c.pose.position) != 3 or len(c.pose.orientation) != 4 or len(c.pan_pivot) != 2:
                raise ValueError(f"camera {c.name}: pose needs position [x,y,z], orientation [x,y,z,w], "
                                 f"pan_pivot [x,y]")
            if abs(sum(q * q for q in c.pose.orientation) - 1.0) > 1e-3:
                raise ValueError(f"camera {c.name}: orientation {c.pose.orientation} is not a unit quaternion")
        unknown = [j for j in self.joints if j not in ALL_JOINTS]
        if unknown:
            raise ValueError(f"unknown joints {unknown}; Baxter's are {ALL_JOINTS}")
