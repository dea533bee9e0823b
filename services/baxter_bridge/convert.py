"""ROS 1 messages (as rosbridge JSON dicts) to Motive messages and back. Pure functions.

rosbridge encodes ``uint8[]`` fields (image data) as base64 strings and times as
``{"secs", "nsecs"}``. Every function raises :class:`RosMessageError` naming the ROS type
and the field when a message does not have the expected shape.
"""

from __future__ import annotations

import base64
import json
import math
from typing import Any

import cv2
import numpy as np

from motive.messages import (
    CameraInfo,
    GripperState,
    Image,
    JointCommand,
    Pose,
    RangeState,
)
from services.baxter_bridge.config import CameraSource

POSITION_MODE = 1  # baxter_core_msgs/JointCommand
VELOCITY_MODE = 2


class RosMessageError(ValueError):
    """A ROS message that does not fit its type."""

    def __init__(self, ros_type: str, field: str, reason: str) -> None:
        self.ros_type, self.field, self.reason = ros_type, field, reason
        super().__init__(f"bad {ros_type} at {field}: {reason}")


def _get(msg: dict[str, Any], ros_type: str, name: str, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(msg, dict):
        raise RosMessageError(ros_type, "$", f"expected an object, got {type(msg).__name__}")
    if name not in msg:
        raise RosMessageError(ros_type, name, "missing")
    value = msg[name]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise RosMessageError(ros_type, name, f"expected {'/'.join(k.__name__ for k in kinds)}, "
                              f"got {type(value).__name__}")
    return value


def _floats(msg: dict[str, Any], ros_type: str, name: str) -> list[float]:
    values = _get(msg, ros_type, name, list)
    out = []
    for i, v in enumerate(values):
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            raise RosMessageError(ros_type, f"{name}[{i}]", f"expected a number, got {type(v).__name__}")
        out.append(float(v))
    return out


def _bytes(msg: dict[str, Any], ros_type: str, name: str) -> bytes:
    value = msg.get(name) if isinstance(msg, dict) else None
    if isinstance(value, str):
        try:
            return base64.b64decode(value, validate=True)
        except ValueError as exc:
            raise RosMessageError(ros_type, name, f"not base64: {exc}") from None
    if isinstance(value, list):  # some bridges send uint8[] as a list of ints
        return bytes(value)
    raise RosMessageError(ros_type, name, "expected base64 string or list of bytes")


# --- sensors ----------------------------------------------------------------


def merge_joint_state(into: dict[str, tuple[float, float, float]], msg: dict[str, Any]) -> int:
    """Merge a sensor_msgs/JointState into ``into`` (name -> (position, velocity, effort)).

    Returns the number of joints updated. Velocity and effort may be empty (as ROS allows).
    """
    t = "sensor_msgs/JointState"
    names = _get(msg, t, "name", list)
    pos = _floats(msg, t, "position")
    vel = _floats(msg, t, "velocity") if msg.get("velocity") else [0.0] * len(names)
    eff = _floats(msg, t, "effort") if msg.get("effort") else [0.0] * len(names)
    if not (len(pos) == len(vel) == len(eff) == len(names)):
        raise RosMessageError(
            t, "$", f"lengths differ: name {len(names)}, position {len(pos)}, velocity {len(vel)}, "
            f"effort {len(eff)}"
        )
    for i, n in enumerate(names):
        if not isinstance(n, str):
            raise RosMessageError(t, f"name[{i}]", "expected a string")
        into[n] = (pos[i], vel[i], eff[i])
    return len(names)


def gripper_state(
    msg: dict[str, Any], side: str, tick: int, stamp: float, max_force: float
) -> GripperState:
    """baxter_core_msgs/EndEffectorState -> GripperState (position and force are 0..100 %)."""
    t = "baxter_core_msgs/EndEffectorState"
    position = float(_get(msg, t, "position", (int, float)))
    force = float(_get(msg, t, "force", (int, float)))
    gripping = int(_get(msg, t, "gripping", (int, bool)))
    missed = int(msg.get("missed", 0) or 0)
    if not math.isfinite(position) or not math.isfinite(force):
        raise RosMessageError(t, "position/force", "not finite")
    return GripperState(
        tick=tick, stamp=stamp, side=side,  # type: ignore[arg-type]
        holding=gripping == 1 and missed != 1,
        opening=min(1.0, max(0.0, position / 100.0)),
        force=max(0.0, force) / 100.0 * max_force,
    )


def range_state(
    msg: dict[str, Any], side: str, tick: int, stamp: float, between_pads: float
) -> RangeState:
    """sensor_msgs/Range -> RangeState; out-of-range readings become max_range."""
    t = "sensor_msgs/Range"
    value = float(_get(msg, t, "range", (int, float)))
    max_range = float(_get(msg, t, "max_range", (int, float)))
    min_range = float(msg.get("min_range", 0.0) or 0.0)
    if not (math.isfinite(max_range) and max_range > 0):
        raise RosMessageError(t, "max_range", f"{max_range} is not > 0")
    seen = math.isfinite(value) and min_range <= value <= max_range
    distance = value if seen else max_range
    return RangeState(
        tick=tick, stamp=stamp, side=side,  # type: ignore[arg-type]
        distance=distance, max_range=max_range, object_between_pads=seen and distance < between_pads,
    )


_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8UC1": 1, "8UC3": 3}


def image_array(msg: dict[str, Any], ros_type: str) -> np.ndarray:
    """sensor_msgs/Image or CompressedImage -> an RGB uint8 array (h, w, 3)."""
    data = _bytes(msg, ros_type, "data")
    if ros_type == "sensor_msgs/CompressedImage":
        arr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if arr is None:
            raise RosMessageError(ros_type, "data", f"cannot decode format {msg.get('format')!r}")
        return cv2.cvtColor(arr, cv2.COLOR_BGR2RGB)
    enc = _get(msg, ros_type, "encoding", str)
    h = int(_get(msg, ros_type, "height", int))
    w = int(_get(msg, ros_type, "width", int))
    step = int(msg.get("step") or 0)
    ch = _CHANNELS.get(enc)
    if ch is None:
        raise RosMessageError(ros_type, "encoding", f"{enc!r} not supported ({sorted(_CHANNELS)})")
    step = step or w * ch
    if h <= 0 or w <= 0 or step < w * ch or len(data) < step * h:
        raise RosMessageError(ros_type, "data", f"{len(data)} bytes for {w}x{h} {enc} step {step}")
    rows = np.frombuffer(data, np.uint8, count=step * h).reshape(h, step)
    arr = rows[:, : w * ch].reshape(h, w, ch)
    if enc in ("bgr8", "8UC3"):
        return arr[:, :, ::-1].copy()
    if enc == "bgra8":
        return arr[:, :, 2::-1].copy()
    if enc == "rgba8":
        return arr[:, :, :3].copy()
    if ch == 1:
        return np.repeat(arr, 3, axis=2)
    return arr.copy()


def depth_array(msg: dict[str, Any]) -> np.ndarray:
    """sensor_msgs/Image 32FC1 (m) or 16UC1 (mm) -> float32 metres (h, w); 0 mm -> NaN."""
    t = "sensor_msgs/Image"
    data = _bytes(msg, t, "data")
    enc = _get(msg, t, "encoding", str)
    h, w = int(_get(msg, t, "height", int)), int(_get(msg, t, "width", int))
    big = bool(msg.get("is_bigendian", 0))
    if enc == "32FC1":
        dt, size = np.dtype(">f4" if big else "<f4"), 4
    elif enc == "16UC1":
        dt, size = np.dtype(">u2" if big else "<u2"), 2
    else:
        raise RosMessageError(t, "encoding", f"depth {enc!r} not supported (32FC1, 16UC1)")
    step = int(msg.get("step") or w * size)
    if len(data) < step * h:
        raise RosMessageError(t, "data", f"{len(data)} bytes for {w}x{h} {enc} step {step}")
    rows = np.frombuffer(data, np.uint8, count=step * h).reshape(h, step)[:, : w * size]
    arr = np.ascontiguousarray(rows).view(dt).reshape(h, w)
    if enc == "16UC1":
        out = arr.astype(np.float32) / 1000.0
        out[arr == 0] = np.nan
        return out
    return arr.astype(np.float32)


def camera_intrinsics(msg: dict[str, Any]) -> tuple[int, int, float, float, float, float]:
    """sensor_msgs/CameraInfo -> (width, height, fx, fy, cx, cy) from K."""
    t = "sensor_msgs/CameraInfo"
    k = _floats(msg, t, "K") if "K" in msg else _floats(msg, t, "k")
    if len(k) != 9:
        raise RosMessageError(t, "K", f"{len(k)} values, expected 9")
    return int(_get(msg, t, "width", int)), int(_get(msg, t, "height", int)), k[0], k[4], k[2], k[5]


def panned_pose(src: CameraSource, head_pan: float) -> Pose:
    """The camera pose turned about the base z axis through ``src.pan_pivot`` by ``head_pan``."""
    c, s = math.cos(head_pan), math.sin(head_pan)
    px, py = src.pan_pivot
    x, y, z = src.pose.position
    position = [px + c * (x - px) - s * (y - py), py + s * (x - px) + c * (y - py), z]
    qx, qy, qz, qw = src.pose.orientation
    hz, hw = math.sin(head_pan / 2), math.cos(head_pan / 2)  # rotation about z, then the camera's
    orientation = [hw * qx - hz * qy, hw * qy + hz * qx, hw * qz + hz * qw, hw * qw - hz * qz]
    return Pose(position=position, orientation=orientation)


def camera_messages(
    src: CameraSource,
    rgb: np.ndarray,
    depth: np.ndarray | None,
    intrinsics: tuple[int, int, float, float, float, float] | None,
    tick: int,
    stamp: float,
    head_pan: float | None = None,
) -> tuple[CameraInfo, Image]:
    """Build the bus CameraInfo and Image of one frame, resized as configured.

    ``head_pan`` (rad, the reported joint) turns the pose of a camera that follows the head.
    """
    h0, w0 = rgb.shape[:2]
    if intrinsics is not None:
        iw, ih, fx, fy, cx, cy = intrinsics
        sx0, sy0 = w0 / iw if iw else 1.0, h0 / ih if ih else 1.0  # info of another resolution
        fx, fy, cx, cy = fx * sx0, fy * sy0, cx * sx0, cy * sy0
    else:
        fx, fy, cx, cy = src.fx, src.fy, src.cx, src.cy
        if fx <= 0 or fy <= 0:  # no intrinsics known: a 60 degree horizontal field of view
            fx = fy = w0 / (2 * math.tan(math.radians(30)))
            cx, cy = w0 / 2, h0 / 2
    w, h = (src.resize[0], src.resize[1]) if src.resize else (w0, h0)
    if (w, h) != (w0, h0):
        sx, sy = w / w0, h / h0
        rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        if depth is not None:
            depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST)
        fx, fy, cx, cy = fx * sx, fy * sy, cx * sx, cy * sy
    if depth is not None and depth.shape != (h, w):
        depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST)
    if src.output == "jpeg":
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, src.jpeg_quality])
        data, enc = (buf.tobytes(), "jpeg") if ok else (np.ascontiguousarray(rgb).tobytes(), "rgb8")
    else:
        data, enc = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes(), "rgb8"
    info = CameraInfo(
        tick=tick, stamp=stamp, camera=src.name, width=w, height=h, fx=fx, fy=fy, cx=cx, cy=cy,
        pose=panned_pose(src, head_pan) if src.follow_head_pan and head_pan is not None
        else Pose(position=list(src.pose.position), orientation=list(src.pose.orientation)),
        has_depth=depth is not None,
    )
    image = Image(
        tick=tick, stamp=stamp, camera=src.name, width=w, height=h, encoding=enc,  # type: ignore[arg-type]
        data=data,
        depth_encoding="32FC1" if depth is not None else "",
        depth=np.ascontiguousarray(depth, dtype="<f4").tobytes() if depth is not None else b"",
    )
    return info, image


# --- commands ---------------------------------------------------------------


def joint_command(cmd: JointCommand) -> dict[str, Any]:
    """JointCommand (an arm) -> baxter_core_msgs/JointCommand."""
    return {
        "mode": POSITION_MODE if cmd.mode == "position" else VELOCITY_MODE,
        "command": [float(v) for v in cmd.values],
        "names": list(cmd.names),
    }


def head_pan_command(target: float, speed: float, head_speed_ratio: float) -> dict[str, Any]:
    """A head target -> baxter_core_msgs/HeadPanCommand (SDK >= 1.1 fields)."""
    return {
        "target": float(target),
        "speed_ratio": max(0.01, min(1.0, speed * head_speed_ratio)),
        "enable_pan_request": 1,
    }


def gripper_command(
    action: str, position: float, hw_id: int, sequence: int, style: str
) -> dict[str, Any]:
    """GripperCommand -> baxter_core_msgs/EndEffectorCommand."""
    if style == "grip_release" and action in ("open", "close"):
        command, args = ("release" if action == "open" else "grip"), ""
    else:
        target = {"open": 100.0, "close": 0.0}.get(action, min(1.0, max(0.0, position)) * 100.0)
        command, args = "go", json.dumps({"position": target})
    return {"id": int(hw_id), "command": command, "args": args, "sender": "motive", "sequence": sequence}
