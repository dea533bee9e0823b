"""A rosbridge v2 protocol server with a simulated Baxter behind it: the bridge's test double.

It speaks the JSON protocol of rosbridge_server (``rosbridge_websocket``) over a websocket:
``advertise``, ``unadvertise``, ``publish``, ``subscribe`` (with ``throttle_rate``),
``unsubscribe``, ``call_service`` -> ``service_response``, ``set_level``, and answers
errors with ``status`` messages as rosbridge does. Incoming messages are checked against the
field types of their ROS message type (unknown fields are an error, missing fields take
their defaults, as in rosbridge's message conversion); ``uint8[]`` is base64.

Behind it, Baxter-shaped topics of a stock Baxter (SDK 1.2): ``/robot/joint_states`` with
the robot's 17 joints (moving toward commanded positions at the commanded speed ratio,
velocity mode integrated, Baxter's 0.2 s joint command timeout, commands ignored while the
robot is disabled), both electric grippers (calibration, ``go``/``grip``/``release``), both
hand range sensors, the head pan, the head camera (``sensor_msgs/Image`` bgra8 plus
CameraInfo) and a ceiling RGB-D camera (CompressedImage jpeg, 16UC1 depth, CameraInfo).

Run standalone: ``python tests/baxter_bridge/rosbridge_server.py --port 9090``.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import websockets
from websockets.asyncio.server import ServerConnection, serve

log = logging.getLogger("rosbridge_server")

# --- ROS message types the double knows: field -> type ("float64", "string[]", nested type) ---
TYPES: dict[str, dict[str, str]] = {
    "std_msgs/Header": {"seq": "uint32", "stamp": "time", "frame_id": "string"},
    "std_msgs/Bool": {"data": "bool"},
    "std_msgs/Float64": {"data": "float64"},
    "std_msgs/String": {"data": "string"},
    "sensor_msgs/JointState": {
        "header": "std_msgs/Header", "name": "string[]", "position": "float64[]",
        "velocity": "float64[]", "effort": "float64[]",
    },
    "sensor_msgs/Range": {
        "header": "std_msgs/Header", "radiation_type": "uint8", "field_of_view": "float32",
        "min_range": "float32", "max_range": "float32", "range": "float32",
    },
    "sensor_msgs/Image": {
        "header": "std_msgs/Header", "height": "uint32", "width": "uint32", "encoding": "string",
        "is_bigendian": "uint8", "step": "uint32", "data": "uint8[]",
    },
    "sensor_msgs/CompressedImage": {"header": "std_msgs/Header", "format": "string", "data": "uint8[]"},
    "sensor_msgs/CameraInfo": {
        "header": "std_msgs/Header", "height": "uint32", "width": "uint32",
        "distortion_model": "string", "D": "float64[]", "K": "float64[9]", "R": "float64[9]",
        "P": "float64[12]",
    },
    "baxter_core_msgs/JointCommand": {"mode": "int32", "command": "float64[]", "names": "string[]"},
    "baxter_core_msgs/HeadPanCommand": {
        "target": "float32", "speed_ratio": "float32", "enable_pan_request": "uint8",
    },
    "baxter_core_msgs/EndEffectorCommand": {
        "id": "uint32", "command": "string", "args": "string", "sender": "string", "sequence": "uint32",
    },
    "baxter_core_msgs/EndEffectorState": {
        "timestamp": "time", "id": "uint32", "enabled": "uint8", "calibrated": "uint8",
        "ready": "uint8", "moving": "uint8", "gripping": "uint8", "missed": "uint8", "error": "uint8",
        "reverse": "uint8", "position": "float32", "force": "float32", "state": "string",
        "command": "string", "command_sender": "string", "command_sequence": "uint32",
    },
}
_INT = {"int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64"}
_FLOAT = {"float32", "float64"}


class ConversionError(ValueError):
    pass


def _check_value(kind: str, value: Any, where: str) -> Any:
    """Validate (and fill defaults of) one field value, as rosbridge's message_conversion does."""
    base, _, arr = kind.partition("[")
    if arr:
        if base == "uint8" and isinstance(value, str):  # uint8[] travels as base64
            try:
                base64.b64decode(value, validate=True)
            except ValueError as exc:
                raise ConversionError(f"{where}: not base64 ({exc})") from None
            return value
        if not isinstance(value, list):
            raise ConversionError(f"{where}: expected an array of {base}, got {type(value).__name__}")
        size = arr.rstrip("]")
        if size and len(value) != int(size):
            raise ConversionError(f"{where}: expected {size} elements, got {len(value)}")
        return [_check_value(base, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if base in _INT:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConversionError(f"{where}: expected {base}, got {type(value).__name__} {value!r}")
        if base.startswith("uint") and value < 0:
            raise ConversionError(f"{where}: {base} cannot be negative ({value})")
        return value
    if base in _FLOAT:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConversionError(f"{where}: expected {base}, got {type(value).__name__} {value!r}")
        return float(value)
    if base == "bool":
        if not isinstance(value, bool):
            raise ConversionError(f"{where}: expected bool, got {type(value).__name__} {value!r}")
        return value
    if base == "string":
        if not isinstance(value, str):
            raise ConversionError(f"{where}: expected string, got {type(value).__name__}")
        return value
    if base == "time":
        if not (isinstance(value, dict) and set(value) <= {"secs", "nsecs"}):
            raise ConversionError(f"{where}: expected {{secs, nsecs}}")
        return value
    return convert_message(base, value, where)


def _default(kind: str) -> Any:
    base, _, arr = kind.partition("[")
    if arr:
        return []
    if base in _INT:
        return 0
    if base in _FLOAT:
        return 0.0
    simple = {"bool": False, "string": "", "time": {"secs": 0, "nsecs": 0}}
    if base in simple:
        return simple[base]
    return {k: _default(v) for k, v in TYPES[base].items()}


def convert_message(ros_type: str, msg: Any, where: str = "msg") -> dict[str, Any]:
    """Check ``msg`` against ``ros_type``; return it with the missing fields at their defaults."""
    fields = TYPES.get(ros_type)
    if fields is None:
        raise ConversionError(f"unknown message type {ros_type}")
    if not isinstance(msg, dict):
        raise ConversionError(f"{where}: expected an object for {ros_type}, got {type(msg).__name__}")
    unknown = sorted(set(msg) - set(fields))
    if unknown:
        raise ConversionError(f"Message type {ros_type} does not have a field {unknown[0]}")
    return {k: _check_value(t, msg[k], f"{where}.{k}") if k in msg else _default(t) for k, t in fields.items()}


# --- the simulated Baxter ---------------------------------------------------------------------

ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
LIMITS = {  # lower, upper, velocity limit (rad, rad/s), as in the Baxter URDF
    "s0": (-1.7017, 1.7017, 1.5), "s1": (-2.147, 1.047, 1.5), "e0": (-3.0542, 3.0542, 1.5),
    "e1": (-0.05, 2.618, 1.5), "w0": (-3.059, 3.059, 4.0), "w1": (-1.5708, 2.094, 4.0),
    "w2": (-3.059, 3.059, 4.0),
}
HOME = {"s0": 0.08, "s1": -1.0, "e0": 1.19, "e1": 1.94, "w0": -0.67, "w1": 1.03, "w2": 0.50}
JOINT_COMMAND_TIMEOUT = 0.2  # s: Baxter leaves a command mode when commands stop
GRIPPER_ID = 65538


@dataclass
class _Arm:
    side: str
    q: dict[str, float] = field(default_factory=dict)
    v: dict[str, float] = field(default_factory=dict)
    mode: int = 0
    target: dict[str, float] = field(default_factory=dict)
    command_at: float = -1.0
    speed_ratio: float = 0.3


@dataclass
class _Gripper:
    calibrated: int = 0
    position: float = 0.0  # %
    target: float = 0.0
    sequence: int = 0
    command: str = ""
    error: int = 0


class SimBaxter:
    """The robot behind the server: kinematics only, Baxter's command semantics."""

    def __init__(self) -> None:
        sign = {"right": 1.0, "left": -1.0}
        self.arms = {
            s: _Arm(s, q={j: HOME[j] * (sign[s] if j in ("s0", "e0", "w0", "w2") else 1.0) for j in ARM},
                    v={j: 0.0 for j in ARM})
            for s in ("right", "left")
        }
        self.head_pan = 0.0
        self.head_target = 0.0
        self.head_speed = 0.5
        self.grippers = {s: _Gripper() for s in ("right", "left")}
        self.enabled = False
        self.enable_history: list[bool] = []
        self.said: list[str] = []
        self.rejected: list[str] = []  # commands the robot refused, and why
        self.now = time.monotonic()

    def names_positions(self) -> tuple[list[str], list[float], list[float], list[float]]:
        names = ["head_nod", "head_pan"]
        pos, vel, eff = [0.0, self.head_pan], [0.0, 0.0], [0.0, 0.0]
        for side in ("left", "right"):
            for j in ARM:
                names.append(f"{side}_{j}")
                pos.append(self.arms[side].q[j])
                vel.append(self.arms[side].v[j])
                eff.append(0.0)
        names.append("torso_t0")
        pos.append(0.0)
        vel.append(0.0)
        eff.append(0.0)
        return names, pos, vel, eff

    # commands (ROS messages already converted)
    def joint_command(self, side: str, msg: dict[str, Any]) -> None:
        arm = self.arms[side]
        if not self.enabled:
            self.rejected.append(f"{side} joint command while disabled")
            return
        if len(msg["names"]) != len(msg["command"]) or msg["mode"] not in (1, 2):
            self.rejected.append(f"{side} joint command: bad mode or lengths")
            return
        targets = {}
        for n, c in zip(msg["names"], msg["command"], strict=True):
            j = n.removeprefix(f"{side}_")
            if j not in ARM or not n.startswith(f"{side}_"):
                self.rejected.append(f"{side} joint command: unknown joint {n}")
                return
            targets[j] = c
        if msg["mode"] != arm.mode:
            arm.target = {}
        arm.mode = msg["mode"]
        arm.target.update(targets)
        arm.command_at = self.now

    def gripper_command(self, side: str, msg: dict[str, Any]) -> None:
        g = self.grippers[side]
        if msg["id"] != GRIPPER_ID:
            self.rejected.append(f"{side} gripper: command for id {msg['id']}, this gripper is {GRIPPER_ID}")
            return
        g.sequence, g.command = msg["sequence"], msg["command"]
        cmd = msg["command"]
        if cmd == "calibrate":
            g.calibrated, g.target = 1, 100.0
            return
        if not g.calibrated:
            g.error = 1
            self.rejected.append(f"{side} gripper: {cmd} before calibration")
            return
        if cmd == "grip":
            g.target = 0.0
        elif cmd == "release":
            g.target = 100.0
        elif cmd == "go":
            try:
                g.target = min(100.0, max(0.0, float(json.loads(msg["args"])["position"])))
            except (ValueError, KeyError, TypeError):
                self.rejected.append(f"{side} gripper: go with bad args {msg['args']!r}")
        else:
            self.rejected.append(f"{side} gripper: unknown command {cmd!r}")

    def step(self, now: float) -> None:
        dt = max(0.0, min(0.05, now - self.now))
        self.now = now
        for arm in self.arms.values():
            live = self.enabled and now - arm.command_at <= JOINT_COMMAND_TIMEOUT
            for j in ARM:
                lo, hi, vmax = LIMITS[j]
                q = arm.q[j]
                if live and arm.mode == 1 and j in arm.target:
                    step = arm.speed_ratio * vmax * dt
                    nq = q + max(-step, min(step, arm.target[j] - q))
                elif live and arm.mode == 2 and j in arm.target:
                    nq = min(hi, max(lo, q + max(-vmax, min(vmax, arm.target[j])) * dt))
                else:
                    nq = q  # no live command: the robot holds its position
                arm.v[j] = (nq - q) / dt if dt > 0 else 0.0
                arm.q[j] = nq
        if self.enabled:
            step = self.head_speed * 1.0 * dt
            self.head_pan += max(-step, min(step, self.head_target - self.head_pan))
        for g in self.grippers.values():
            step = 200.0 * dt
            g.position += max(-step, min(step, g.target - g.position))

    def gripper_state(self, side: str) -> dict[str, Any]:
        g = self.grippers[side]
        return {
            "timestamp": _stamp(time.time()), "id": GRIPPER_ID, "enabled": 1, "calibrated": g.calibrated,
            "ready": int(g.calibrated == 1), "moving": int(abs(g.target - g.position) > 0.5),
            "gripping": 0, "missed": int(g.target < 1.0 and g.position < 1.0), "error": g.error,
            "reverse": 0, "position": round(g.position, 3), "force": 0.0, "state": "{}",
            "command": g.command, "command_sender": "motive", "command_sequence": g.sequence,
        }

    def range_value(self, side: str, now: float) -> float:
        if side == "left":
            return 65.535  # Baxter's reading when nothing is in range
        return 0.30 + 0.04 * math.sin(now)


def _stamp(t: float) -> dict[str, int]:
    return {"secs": int(t), "nsecs": int((t - int(t)) * 1e9)}


def _header(seq: int, frame: str = "") -> dict[str, Any]:
    return {"seq": seq, "stamp": _stamp(time.time()), "frame_id": frame}


def _camera_info(w: int, h: int, frame: str) -> dict[str, Any]:
    f = w / (2 * math.tan(math.radians(30)))
    return {
        "header": _header(0, frame), "height": h, "width": w, "distortion_model": "plumb_bob",
        "D": [0.0] * 5, "K": [f, 0.0, w / 2, 0.0, f, h / 2, 0.0, 0.0, 1.0],
        "R": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], "P": [f, 0, w / 2, 0, 0, f, h / 2, 0, 0, 0, 1.0, 0],
    }


# --- the protocol server ----------------------------------------------------------------------


@dataclass
class _Sub:
    ids: dict[str, int] = field(default_factory=dict)  # subscription id -> throttle ms
    last_sent: float = 0.0

    @property
    def throttle(self) -> float:
        return min(self.ids.values(), default=0) / 1000.0


@dataclass
class _Client:
    ws: ServerConnection
    subs: dict[str, _Sub] = field(default_factory=dict)  # topic -> subscription
    advertised: dict[str, str] = field(default_factory=dict)  # topic -> type


class RosbridgeServer:
    """rosbridge_websocket's protocol, in a thread, with :class:`SimBaxter` behind it."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, camera_size: tuple[int, int] = (320, 240)):
        self.host, self.port = host, port
        self.camera_size = camera_size
        self.baxter = SimBaxter()
        self.topic_types: dict[str, str] = {
            "/robot/joint_states": "sensor_msgs/JointState",
            "/robot/set_super_enable": "std_msgs/Bool",
            "/robot/head/command_head_pan": "baxter_core_msgs/HeadPanCommand",
            "/cameras/head_camera/image": "sensor_msgs/Image",
            "/cameras/head_camera/camera_info": "sensor_msgs/CameraInfo",
            "/ceiling_camera/rgb/image_raw/compressed": "sensor_msgs/CompressedImage",
            "/ceiling_camera/rgb/camera_info": "sensor_msgs/CameraInfo",
            "/ceiling_camera/depth_registered/image_raw": "sensor_msgs/Image",
            "/robot/say": "std_msgs/String",
        }
        for side in ("left", "right"):
            self.topic_types.update({
                f"/robot/limb/{side}/joint_command": "baxter_core_msgs/JointCommand",
                f"/robot/limb/{side}/set_speed_ratio": "std_msgs/Float64",
                f"/robot/end_effector/{side}_gripper/command": "baxter_core_msgs/EndEffectorCommand",
                f"/robot/end_effector/{side}_gripper/state": "baxter_core_msgs/EndEffectorState",
                f"/robot/range/{side}_hand_range/state": "sensor_msgs/Range",
            })
        self.clients: list[_Client] = []
        self.received: dict[str, list[dict[str, Any]]] = {}  # topic -> messages published by clients
        self.received_at: dict[str, list[float]] = {}  # topic -> time.monotonic() of each arrival
        self.errors: list[str] = []  # status errors sent to clients
        self.ops: dict[str, int] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._started = threading.Event()
        self._stop: asyncio.Event | None = None
        self._seq = 0

    # lifecycle
    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def start(self) -> RosbridgeServer:
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True,
                                        name="rosbridge-server")
        self._thread.start()
        if not self._started.wait(10):
            raise RuntimeError("rosbridge test server did not start")
        return self

    def stop(self) -> None:
        """Close the server and every connection (as a rosbridge that goes away). Idempotent."""
        if self._loop and self._stop and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread:
            self._thread.join(10)
            self._thread = None

    def __enter__(self) -> RosbridgeServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with serve(self._handle, self.host, self.port, max_size=2**24) as server:
            self.port = server.sockets[0].getsockname()[1] if server.sockets else self.port
            self._started.set()
            sim = asyncio.create_task(self._simulate())
            await self._stop.wait()
            sim.cancel()

    # protocol
    async def _handle(self, ws: ServerConnection) -> None:
        client = _Client(ws)
        self.clients.append(client)
        try:
            async for raw in ws:
                await self._on_message(client, raw)
        except websockets.ConnectionClosed:
            pass
        finally:
            self.clients.remove(client)

    async def _status(self, client: _Client, msg: str, op_id: Any = None, level: str = "error") -> None:
        self.errors.append(msg)
        log.warning("status %s: %s", level, msg)
        out: dict[str, Any] = {"op": "status", "level": level, "msg": msg}
        if op_id is not None:
            out["id"] = op_id
        await self._send(client, out)

    async def _send(self, client: _Client, obj: dict[str, Any]) -> None:
        try:
            await client.ws.send(json.dumps(obj))
        except websockets.ConnectionClosed:
            pass

    async def _on_message(self, client: _Client, raw: str | bytes) -> None:
        try:
            msg = json.loads(raw)
        except ValueError as exc:
            await self._status(client, f"Unable to load JSON: {exc}")
            return
        op = msg.get("op") if isinstance(msg, dict) else None
        self.ops[str(op)] = self.ops.get(str(op), 0) + 1
        handler = {
            "advertise": self._advertise, "unadvertise": self._unadvertise, "publish": self._publish,
            "subscribe": self._subscribe, "unsubscribe": self._unsubscribe,
            "call_service": self._call_service, "set_level": self._set_level,
        }.get(op)
        if handler is None:
            await self._status(client, f"Unknown operation: {op!r}", msg.get("id") if isinstance(msg, dict) else None)
            return
        try:
            await handler(client, msg)
        except (KeyError, ConversionError, TypeError) as exc:
            await self._status(client, f"{op} failed: {exc}", msg.get("id"))

    async def _set_level(self, client: _Client, msg: dict[str, Any]) -> None:
        return

    async def _advertise(self, client: _Client, msg: dict[str, Any]) -> None:
        topic, ros_type = msg["topic"], msg["type"]
        if ros_type not in TYPES:
            raise ConversionError(f"Unable to import msg class {ros_type}")
        known = self.topic_types.get(topic)
        if known and known != ros_type:
            raise ConversionError(f"Tried to register topic {topic} with type {ros_type} but it is "
                                  f"already established with type {known}")
        self.topic_types[topic] = ros_type
        client.advertised[topic] = ros_type

    async def _unadvertise(self, client: _Client, msg: dict[str, Any]) -> None:
        client.advertised.pop(msg["topic"], None)

    async def _subscribe(self, client: _Client, msg: dict[str, Any]) -> None:
        topic = msg["topic"]
        ros_type = msg.get("type") or self.topic_types.get(topic)
        if not ros_type:
            raise ConversionError(f"Cannot infer topic type for topic {topic} as it is not yet advertised")
        known = self.topic_types.get(topic)
        if known and known != ros_type:
            raise ConversionError(f"{topic} has type {known}, not {ros_type}")
        if msg.get("compression", "none") not in ("none", None):
            raise ConversionError(f"compression {msg.get('compression')!r} not supported by this double")
        self.topic_types.setdefault(topic, ros_type)
        sub = client.subs.setdefault(topic, _Sub())
        sub.ids[str(msg.get("id", f"sub:{topic}"))] = int(msg.get("throttle_rate", 0) or 0)

    async def _unsubscribe(self, client: _Client, msg: dict[str, Any]) -> None:
        topic = msg["topic"]
        sub = client.subs.get(topic)
        if sub is None:
            return
        if "id" in msg:
            sub.ids.pop(str(msg["id"]), None)
        else:
            sub.ids.clear()
        if not sub.ids:
            del client.subs[topic]

    async def _publish(self, client: _Client, msg: dict[str, Any]) -> None:
        topic = msg["topic"]
        ros_type = client.advertised.get(topic) or self.topic_types.get(topic)
        if ros_type is None:
            raise ConversionError(f"Cannot infer topic type for topic {topic} as it is not yet advertised")
        body = convert_message(ros_type, msg.get("msg", {}))
        self.received.setdefault(topic, []).append(body)
        self.received_at.setdefault(topic, []).append(time.monotonic())
        self._deliver_command(topic, body)
        await self.broadcast(topic, body, force=True)

    async def _call_service(self, client: _Client, msg: dict[str, Any]) -> None:
        service = msg["service"]
        out: dict[str, Any] = {"op": "service_response", "service": service}
        if "id" in msg:
            out["id"] = msg["id"]
        if service == "/rosapi/topics":
            topics = sorted(self.topic_types)
            out.update(values={"topics": topics, "types": [self.topic_types[t] for t in topics]}, result=True)
        elif service == "/rosapi/get_time":
            out.update(values={"time": _stamp(time.time())}, result=True)
        else:
            out.update(values=f"Service {service} does not exist", result=False)
        await self._send(client, out)

    async def broadcast(self, topic: str, body: dict[str, Any] | None, force: bool = False,
                        make: Any = None) -> None:
        """Send a message of ``topic`` to every subscriber whose throttle allows it now."""
        now = time.monotonic()
        for client in list(self.clients):
            sub = client.subs.get(topic)
            if sub is None or (not force and now - sub.last_sent < sub.throttle):
                continue
            if body is None:
                body = make()
            sub.last_sent = now
            await self._send(client, {"op": "publish", "topic": topic, "msg": body})

    def subscribed(self, topic: str) -> bool:
        return any(topic in c.subs for c in self.clients)

    # the robot
    def _deliver_command(self, topic: str, body: dict[str, Any]) -> None:
        b = self.baxter
        if topic == "/robot/set_super_enable":
            b.enabled = bool(body["data"])
            b.enable_history.append(b.enabled)
            return
        if topic == "/robot/head/command_head_pan":
            if b.enabled:
                b.head_target = max(-1.3963, min(1.3963, body["target"]))
                b.head_speed = max(0.0, min(1.0, body["speed_ratio"]))
            return
        if topic == "/robot/say":
            b.said.append(body["data"])
            return
        for side in ("left", "right"):
            if topic == f"/robot/limb/{side}/joint_command":
                b.joint_command(side, body)
            elif topic == f"/robot/limb/{side}/set_speed_ratio":
                b.arms[side].speed_ratio = max(0.0, min(1.0, body["data"]))
            elif topic == f"/robot/end_effector/{side}_gripper/command":
                b.gripper_command(side, body)

    def _head_image(self) -> dict[str, Any]:
        w, h = self.camera_size
        img = np.zeros((h, w, 4), np.uint8)
        img[:, :, 0] = np.linspace(40, 200, w, dtype=np.uint8)[None, :]  # blue ramp
        img[:, :, 1] = 90
        img[:, :, 2] = int(120 + 80 * math.sin(self.baxter.head_pan))  # red follows the head
        img[:, :, 3] = 255
        return {"header": _header(self._seq, "head_camera"), "height": h, "width": w, "encoding": "bgra8",
                "is_bigendian": 0, "step": w * 4, "data": base64.b64encode(img.tobytes()).decode()}

    def _ceiling_image(self) -> dict[str, Any]:
        w, h = self.camera_size
        img = np.full((h, w, 3), (185, 190, 190), np.uint8)  # table grey (BGR)
        cv2.rectangle(img, (w // 3, h // 3), (w // 3 + 20, h // 3 + 20), (60, 160, 30), -1)  # green brick
        ok, buf = cv2.imencode(".jpg", img)
        assert ok
        return {"header": _header(self._seq, "ceiling_camera"), "format": "jpeg",
                "data": base64.b64encode(buf.tobytes()).decode()}

    def _ceiling_depth(self) -> dict[str, Any]:
        w, h = self.camera_size
        depth = np.full((h, w), 1500, "<u2")  # mm
        return {"header": _header(self._seq, "ceiling_camera"), "height": h, "width": w,
                "encoding": "16UC1", "is_bigendian": 0, "step": w * 2,
                "data": base64.b64encode(depth.tobytes()).decode()}

    async def _simulate(self) -> None:
        period = 0.01
        n = 0
        w, h = self.camera_size
        while True:
            await asyncio.sleep(period)
            now = time.monotonic()
            b = self.baxter
            b.step(now)
            n += 1
            self._seq += 1
            if n % 2 == 0:  # 50 Hz joint states
                names, pos, vel, eff = b.names_positions()
                await self.broadcast("/robot/joint_states", {
                    "header": _header(self._seq), "name": names, "position": pos, "velocity": vel,
                    "effort": eff})
            if n % 5 == 0:  # 20 Hz grippers and range
                for side in ("left", "right"):
                    await self.broadcast(f"/robot/end_effector/{side}_gripper/state", b.gripper_state(side))
                    await self.broadcast(f"/robot/range/{side}_hand_range/state", {
                        "header": _header(self._seq, f"{side}_hand_range"), "radiation_type": 1,
                        "field_of_view": 0.0, "min_range": 0.004, "max_range": 0.4,
                        "range": b.range_value(side, now)})
            if n % 10 == 0:  # 10 Hz cameras (throttled per subscriber)
                await self.broadcast("/cameras/head_camera/image", None, make=self._head_image)
                await self.broadcast("/cameras/head_camera/camera_info", None,
                                     make=lambda: _camera_info(w, h, "head_camera"))
                await self.broadcast("/ceiling_camera/rgb/image_raw/compressed", None, make=self._ceiling_image)
                await self.broadcast("/ceiling_camera/rgb/camera_info", None,
                                     make=lambda: _camera_info(w, h, "ceiling_camera"))
                await self.broadcast("/ceiling_camera/depth_registered/image_raw", None, make=self._ceiling_depth)


def main() -> None:
    p = argparse.ArgumentParser(description="rosbridge v2 protocol server with a simulated Baxter")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=9090)
    args = p.parse_args()
    logging.basicConfig(level=logging.INFO)
    srv = RosbridgeServer(args.host, args.port).start()
    print(f"rosbridge test server on {srv.url}", flush=True)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        srv.stop()


if __name__ == "__main__":
    main()
