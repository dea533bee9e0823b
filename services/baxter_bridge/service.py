"""The bridge process: Baxter topics (via rosbridge) <-> the Motive robot-side keys.

Threads: roslibpy's reactor receives ROS messages and stores the newest of each; Zenoh
threads receive commands, validate them (as the simulator does) and store the active
target per limb; the service thread is the only one that publishes, on a schedule:
sensors at ``sensor_rate_hz``, cameras then ``clock`` every ``tick_period`` (the bridge is
the clock master, realtime), joint targets re-sent at ``command_rate_hz`` with the
watchdog checked before each send.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

from motive.bus import Bus, Received
from motive.keys import (
    CAMERA_IMAGE,
    CAMERA_INFO,
    CLOCK,
    CMD_GRIPPER,
    CMD_JOINTS,
    CMD_SAY,
    GRIPPER,
    JOINTS,
    RANGE,
)
from motive.messages import Clock, GripperCommand, JointCommand, JointState, SayCommand
from motive.service import Service
from services.baxter_bridge import convert
from services.baxter_bridge.config import BridgeConfig, CameraSource
from services.baxter_bridge.limits import LIMB_JOINTS, CommandRejected, validate
from services.baxter_bridge.ros import RosLink


@dataclass
class Active:
    """The target a limb is driven to (re-sent until replaced or the watchdog trips)."""

    mode: str  # position | velocity
    names: list[str]
    values: list[float]
    speed: float
    at: float  # robot time of the command (the watchdog's reference)
    hold: bool = False  # the watchdog's (or safe-stop's) hold of the current position
    sent: bool = False  # sent at least once (the head is sent once)


@dataclass
class _Slot:
    msg: Any = None
    at: float = -1.0  # robot time of arrival
    seq: int = 0


@dataclass
class _Camera:
    src: CameraSource
    image: _Slot = field(default_factory=_Slot)
    info: _Slot = field(default_factory=_Slot)
    depth: _Slot = field(default_factory=_Slot)
    intrinsics: tuple[int, int, float, float, float, float] | None = None


class BaxterBridge(Service[BridgeConfig]):
    """Serve the robot-side contract from a real Baxter through rosbridge."""

    name = "baxter_bridge"
    Config = BridgeConfig

    def __init__(self, config: BridgeConfig, bus: Bus) -> None:
        super().__init__(config, bus)
        c = config
        self.t0 = time.monotonic()
        self.lock = threading.Lock()
        self.tick = -1  # last published tick
        self.joint_values: dict[str, tuple[float, float, float]] = {}
        self.joints_at = -1.0
        self.grippers = {s: _Slot() for s in c.sides}
        self.ranges = {s: _Slot() for s in c.sides}
        self.cameras = {cam.name: _Camera(cam) for cam in c.cameras}
        self.active: dict[str, Active | None] = {limb: None for limb in LIMB_JOINTS}
        self.speed_sent: dict[str, float] = {}
        self.pending_gripper: list[GripperCommand] = []
        self.pending_say: list[SayCommand] = []
        self.gripper_seq = 0
        self.calibrating: set[str] = set()
        self.counts: dict[str, int] = {}
        self.send_lock = threading.Lock()  # commands go out from the Zenoh and the service threads
        self.ros = RosLink(c.rosbridge_url, c.max_retry_delay)
        self._wire_ros()
        bus.subscribe(CMD_JOINTS, self._on_joint_cmd, limb="*")
        bus.subscribe(CMD_GRIPPER, self._on_gripper_cmd, side="*")
        bus.subscribe(CMD_SAY, self._on_say)

    # --- helpers -------------------------------------------------------------------
    def now(self) -> float:
        """Robot time: wall seconds since the bridge started (the clock's sim_time base)."""
        return time.monotonic() - self.t0

    def _count(self, what: str) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1

    def _sample_tick(self, t: float) -> tuple[int, float]:
        """(tick, stamp) of a sensor sample: samples after clock k-1 carry tick k."""
        k = self.tick + 1
        return k, min(t, k * self.config.tick_period)

    # --- ROS side ------------------------------------------------------------------
    def _wire_ros(self) -> None:
        c, t, ros = self.config, self.config.topics, self.ros
        ros.subscribe(t.joint_states, "sensor_msgs/JointState", self._on_joint_states)
        for side in c.sides:
            ros.subscribe(t.gripper_state.format(side=side), "baxter_core_msgs/EndEffectorState",
                          lambda m, s=side: self._store(self.grippers[s], m))
            ros.subscribe(t.range.format(side=side), "sensor_msgs/Range",
                          lambda m, s=side: self._store(self.ranges[s], m))
            ros.advertise(t.joint_command.format(side=side), "baxter_core_msgs/JointCommand")
            ros.advertise(t.speed_ratio.format(side=side), "std_msgs/Float64")
            ros.advertise(t.gripper_command.format(side=side), "baxter_core_msgs/EndEffectorCommand")
        ros.advertise(t.head_pan, "baxter_core_msgs/HeadPanCommand")
        ros.advertise(t.super_enable, "std_msgs/Bool")
        ros.advertise(t.say, "std_msgs/String")
        for cam in self.cameras.values():
            src = cam.src
            ros.subscribe(src.image_topic, src.image_type, lambda m, c=cam: self._store(c.image, m),
                          throttle_ms=src.throttle_ms)
            if src.info_topic:
                ros.subscribe(src.info_topic, "sensor_msgs/CameraInfo",
                              lambda m, c=cam: self._store(c.info, m), throttle_ms=src.throttle_ms)
            if src.depth_topic:
                ros.subscribe(src.depth_topic, "sensor_msgs/Image",
                              lambda m, c=cam: self._store(c.depth, m), throttle_ms=src.throttle_ms)

    def _store(self, slot: _Slot, msg: dict[str, Any]) -> None:
        with self.lock:
            slot.msg, slot.at, slot.seq = msg, self.now(), slot.seq + 1

    def _on_joint_states(self, msg: dict[str, Any]) -> None:
        try:
            with self.lock:
                convert.merge_joint_state(self.joint_values, msg)
                self.joints_at = self.now()
        except convert.RosMessageError as exc:
            self._count("bad_ros")
            self.log.warning("rejected %s: %s", self.config.topics.joint_states, exc)

    def _check_topics(self) -> None:
        wanted = {self.config.topics.joint_states} | {
            cam.src.image_topic for cam in self.cameras.values()
        } | {self.config.topics.gripper_state.format(side=s) for s in self.config.sides}

        def ok(resp: dict[str, Any]) -> None:
            missing = sorted(wanted - set(resp.get("topics", [])))
            if missing:
                self.log.warning("rosbridge does not know these topics (yet): %s", missing)
            else:
                self.log.info("rosapi: every subscribed topic exists")

        def err(e: Any) -> None:
            self.log.warning("rosapi /rosapi/topics failed (%s); topics not checked", e)

        self.ros.call("/rosapi/topics", "rosapi/Topics", {}, ok, err)

    def _enable(self, on: bool) -> None:
        if self.ros.publish(self.config.topics.super_enable, {"data": on}):
            self.log.info("set_super_enable %s", on)
        else:
            self.log.warning("set_super_enable %s not sent: rosbridge is not connected", on)

    # --- commands from the bus -----------------------------------------------------
    def _on_joint_cmd(self, item: Received[JointCommand]) -> None:
        cmd = item.msg
        limb = item.key.rsplit("/", 1)[-1]
        try:
            if cmd.limb != limb:
                raise CommandRejected(f"limb {cmd.limb!r} on the key of limb {limb!r}")
            validate(limb, cmd.mode, cmd.names, cmd.values, cmd.speed)
        except CommandRejected as exc:
            self._count("rejected_cmd")
            self.log.warning("rejected %s (tick %d): %s", item.key, cmd.tick, exc)
            return
        active = Active(cmd.mode, list(cmd.names), list(cmd.values), cmd.speed, self.now())
        with self.lock:
            self.active[limb] = active
        if self.config.send_on_receive and self.ros.connected:
            self._send_limb(limb, active)

    def _on_gripper_cmd(self, item: Received[GripperCommand]) -> None:
        side = item.key.rsplit("/", 1)[-1]
        cmd = item.msg
        if cmd.side != side or side not in self.grippers:
            self._count("rejected_cmd")
            self.log.warning("rejected %s: side %r (bridged sides %s)", item.key, cmd.side, self.config.sides)
            return
        with self.lock:
            self.pending_gripper.append(cmd)

    def _on_say(self, item: Received[SayCommand]) -> None:
        with self.lock:
            self.pending_say.append(item.msg)

    # --- the schedule --------------------------------------------------------------
    def _publish_sensors(self, t: float) -> None:
        c = self.config
        k, stamp = self._sample_tick(t)
        with self.lock:
            fresh = t - self.joints_at <= c.stale_after
            have = [n for n in c.joints if n in self.joint_values]
            values = [self.joint_values[n] for n in have]
            grippers = {s: (sl.msg, sl.at) for s, sl in self.grippers.items()}
            ranges = {s: (sl.msg, sl.at) for s, sl in self.ranges.items()}
        if fresh and have:
            self.bus.publish(JOINTS, JointState(
                tick=k, stamp=stamp, names=have, position=[v[0] for v in values],
                velocity=[v[1] for v in values], effort=[v[2] for v in values],
            ))
        for side, (msg, at) in grippers.items():
            if msg is None or t - at > c.stale_after:
                continue
            try:
                self.bus.publish(GRIPPER, convert.gripper_state(msg, side, k, stamp, c.gripper_max_force), side=side)
            except convert.RosMessageError as exc:
                self._count("bad_ros")
                self.log.warning("rejected %s: %s", c.topics.gripper_state.format(side=side), exc)
                continue
            if c.calibrate_grippers and not msg.get("calibrated", 1) and side not in self.calibrating:
                self.calibrating.add(side)
                self._send_gripper(side, {"command": "calibrate", "args": ""})
        for side, (msg, at) in ranges.items():
            if msg is None or t - at > c.stale_after:
                continue
            try:
                self.bus.publish(RANGE, convert.range_state(msg, side, k, stamp, c.range_between_pads), side=side)
            except convert.RosMessageError as exc:
                self._count("bad_ros")
                self.log.warning("rejected %s: %s", c.topics.range.format(side=side), exc)

    def _publish_tick(self, k: int) -> None:
        """Camera frames stamped k, then ``clock`` k."""
        c = self.config
        stamp = k * c.tick_period
        for cam in self.cameras.values():
            with self.lock:
                img, info, depth = cam.image.msg, cam.info.msg, cam.depth.msg
                img_at = cam.image.at
                pan = self.joint_values.get("head_pan", (None,))[0]
            if img is None or self.now() - img_at > max(c.stale_after, 2 * c.tick_period):
                continue
            try:
                if info is not None:
                    cam.intrinsics = convert.camera_intrinsics(info)
                rgb = convert.image_array(img, cam.src.image_type)
                d = convert.depth_array(depth) if depth is not None else None
                info_msg, image_msg = convert.camera_messages(cam.src, rgb, d, cam.intrinsics, k, stamp, pan)
            except convert.RosMessageError as exc:
                self._count("bad_ros")
                self.log.warning("rejected camera %s: %s", cam.src.name, exc)
                continue
            self.bus.publish(CAMERA_INFO, info_msg, camera=cam.src.name)
            self.bus.publish(CAMERA_IMAGE, image_msg, camera=cam.src.name)
        self.bus.publish(CLOCK, Clock(tick=k, sim_time=stamp, wall_time=time.time(), mode="realtime",
                                      tick_period=c.tick_period))
        self.tick = k

    def _hold_targets(self, limbs: tuple[str, ...]) -> None:
        """The safe state: each limb of ``limbs`` holds its current reported position."""
        with self.lock:
            for limb in limbs:
                names = [n for n in LIMB_JOINTS[limb] if n in self.joint_values]
                if names:
                    self.active[limb] = Active(
                        "position", names, [self.joint_values[n][0] for n in names], 1.0, self.now(), hold=True
                    )

    def _send_commands(self, t: float) -> None:
        c = self.config
        for limb in LIMB_JOINTS:
            a = self.active[limb]
            if a is not None and not a.hold and t - a.at > c.watchdog_timeout:
                self.log.warning("watchdog: no cmd/joints/%s for %.1f s: holding position", limb, t - a.at)
                self._count("watchdog")
                self._hold_targets((limb,))
        for limb in LIMB_JOINTS:
            with self.lock:
                a = self.active[limb]
            if a is not None:
                self._send_limb(limb, a)
        with self.lock:
            grips, self.pending_gripper = self.pending_gripper, []
            says, self.pending_say = self.pending_say, []
        for g in grips:
            args = convert.gripper_command(g.action, g.position, 0, 0, c.gripper_commands)
            self._send_gripper(g.side, {"command": args["command"], "args": args["args"]})
        for s in says:
            self.ros.publish(c.topics.say, {"data": s.text})
            self.log.info("say (%s): %s", s.kind, s.text)

    def _send_limb(self, limb: str, a: Active) -> None:
        """Send a limb's active target to the robot (the head once, the arms every time)."""
        c = self.config
        with self.send_lock:
            if limb == "head":
                if not a.sent:
                    a.sent = self.ros.publish(
                        c.topics.head_pan, convert.head_pan_command(a.values[0], a.speed, c.head_speed_ratio)
                    )
                return
            if self.speed_sent.get(limb) != a.speed and self.ros.publish(
                c.topics.speed_ratio.format(side=limb), {"data": a.speed}
            ):
                self.speed_sent[limb] = a.speed
            cmd = JointCommand(tick=self.tick, limb=limb, mode=a.mode, names=a.names, values=a.values)  # type: ignore[arg-type]
            a.sent = self.ros.publish(c.topics.joint_command.format(side=limb), convert.joint_command(cmd)) or a.sent

    def _send_gripper(self, side: str, body: dict[str, Any]) -> None:
        c = self.config
        with self.lock:
            state = self.grippers[side].msg
        hw_id = int(state.get("id", c.gripper_id)) if isinstance(state, dict) else c.gripper_id
        self.gripper_seq += 1
        msg = {"id": hw_id, "sender": "motive", "sequence": self.gripper_seq, **body}
        if not self.ros.publish(c.topics.gripper_command.format(side=side), msg):
            self.log.warning("gripper %s command %s dropped: rosbridge is not connected", side, body["command"])

    # --- main loop -----------------------------------------------------------------
    def run(self, stop: threading.Event) -> None:
        c = self.config
        self.log.info("connecting to rosbridge at %s", c.rosbridge_url)
        while not self.ros.start(c.connect_timeout):
            self.log.warning("rosbridge at %s not reachable after %.0f s; retrying", c.rosbridge_url,
                             c.connect_timeout)
            if stop.is_set():
                return
        self.log.info("rosbridge connected")
        if c.check_topics:
            self._check_topics()
        if c.enable_on_start:
            stop.wait(0.5)  # let ROS subscribers connect to the freshly advertised topic
            self._enable(True)
        self.t0 = time.monotonic()
        sensor_dt, cmd_dt = 1.0 / c.sensor_rate_hz, 1.0 / c.command_rate_hz
        next_sensor, next_cmd, k = 0.0, 0.0, 0
        was_connected = True
        self._publish_tick(0)
        while not stop.is_set():
            t = self.now()
            if t >= next_sensor:
                self._publish_sensors(t)
                next_sensor = max(next_sensor + sensor_dt, t - sensor_dt)
            if t >= next_cmd:
                self._send_commands(t)
                next_cmd = max(next_cmd + cmd_dt, t - cmd_dt)
            if t >= (k + 1) * c.tick_period:
                k = max(k + 1, int(t / c.tick_period))
                self._publish_tick(k)
            if self.ros.connected != was_connected:
                was_connected = self.ros.connected
                self.log.warning("rosbridge %s", "reconnected" if was_connected else "connection lost")
            stop.wait(max(0.0, min(next_sensor, next_cmd, (k + 1) * c.tick_period) - self.now()))
        self.safe_stop()

    def safe_stop(self) -> None:
        """Hold every limb at its position, then (config) set_super_enable false."""
        self.log.info("safe-stop: holding position%s", ", then disabling" if self.config.disable_on_stop else "")
        self._hold_targets(("right", "left"))
        for _ in range(3):
            self._send_commands(self.now())
            time.sleep(0.05)
        if self.config.disable_on_stop:
            self._enable(False)
        time.sleep(0.3)  # let the reactor flush
        self.log.info("counters: %s; dropped while disconnected: %d", self.counts, self.ros.dropped)

    def close(self) -> None:
        self.ros.close()

