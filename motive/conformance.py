"""The robot-side conformance check: does a running robot side honour docs/contract.md?

Any robot side (the simulator, the Baxter bridge, a replay that claims to be a robot) must
pass it. It connects to the bus like any other service, listens to every robot-side key of
:data:`motive.keys.ROBOT_SIDE_KEYS` and drives a short, safe scenario tick by tick:

1. the clock: consecutive ticks, ``sim_time = tick * tick_period``, a constant mode and
   period; in lockstep, no tick advances while the acknowledgement (sent as ``policies``)
   is withheld; in realtime, a tick every ``tick_period`` wall seconds without any ack;
2. every robot-side key at its contract rate (``KeyDef.rate_hz``, robot time measured
   against the clock's ``sim_time``), valid schemas, no rejected payload, consistent fields;
3. a joint command moves the reported joint state (one joint of one arm, a small move
   toward the middle of its range, and back);
4. a gripper command changes the gripper state (and the opposite command restores it);
5. the watchdog: after a velocity command and then silence, the arm is still (velocities
   about 0, positions held) once ``watchdog_timeout`` has passed.

Like Gymnasium's ``check_env``: one check, every implementation. ``run`` returns a
:class:`Report`; ``motive conformance`` prints it and exits non-zero on any failure.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec

from motive.bus import Bus, Received
from motive.keys import (
    CAMERA_IMAGE,
    CAMERA_INFO,
    CLOCK,
    CLOCK_ACK,
    CMD_GRIPPER,
    CMD_JOINTS,
    ROBOT_SIDE_KEYS,
    KeyDef,
)
from motive.messages import (
    CameraInfo,
    Clock,
    ClockAck,
    GripperCommand,
    GripperState,
    Image,
    JointCommand,
    JointState,
    RangeState,
)

ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def arm_joint_names(limb: str) -> list[str]:
    """The seven joint names of a Baxter arm, e.g. ``right_s0`` .. ``right_w2``."""
    return [f"{limb}_{j}" for j in ARM_JOINTS]


REQUIRED_JOINTS = tuple(arm_joint_names("left") + arm_joint_names("right") + ["head_pan"])


class Options(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """What the check does and how strict it is. Times are robot time unless marked wall."""

    duration: float = 10.0  # s, minimum window over which the rates are measured
    timeout: float = 180.0  # s wall, the whole check
    first_clock_timeout: float = 45.0  # s wall to see the first tick (a stalled lockstep robot
    # waiting for an ack of a tick we never saw advances only after its ack_timeout)
    tick_wait: float = 20.0  # s wall: longest gap between two ticks before "clock stopped"
    sides: list[str] = msgspec.field(default_factory=lambda: ["left", "right"])
    cameras: list[str] = msgspec.field(default_factory=lambda: ["head", "ceiling"])
    limb: str = "right"  # the arm moved by the joint check
    joint: str = "w2"  # the joint moved (wrist roll: the safest on a real robot)
    delta: float = 0.2  # rad, size of the move, toward the middle of the range
    speed: float = 0.3  # JointCommand.speed of the moves
    move_timeout: float = 8.0  # s to reach a target
    position_tol: float = 0.03  # rad, "reached"
    gripper_side: str = "right"
    gripper_change: float = 0.3  # minimum change of GripperState.opening
    gripper_timeout: float = 6.0  # s
    watchdog_timeout: float = 5.0  # s, the robot side's watchdog (contract default)
    watchdog_velocity: float = 0.05  # rad/s of the last (velocity) command; 0: position command
    settle: float = 2.0  # s after watchdog_timeout before looking
    still_window: float = 2.0  # s over which the arm must be still
    still_velocity: float = 0.02  # rad/s, "velocity about 0"
    still_drift: float = 0.01  # rad, "position held" (max - min over the window)
    lockstep_hold: float = 2.0  # s wall the ack is withheld in lockstep
    rate_tolerance: float = 0.2  # relative tolerance of the rates
    max_loss: float = 0.5  # fraction of samples that may be lost ("latest" keys drop under load)
    time_tolerance: float = 1e-3  # s, |sim_time - tick * tick_period|
    ack_as: str = "policies"  # the acknowledger the robot side waits for in lockstep
    passive: bool = False  # send no command and withhold no ack: only the clock and the keys
    # (for a robot side that cannot obey, such as a replay of a recording)


@dataclass
class CheckResult:
    name: str
    ok: bool
    detail: str


@dataclass
class Report:
    """The outcome of one run of the check."""

    prefix: str
    mode: str = "?"
    tick_period: float = 0.0
    results: list[CheckResult] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return bool(self.results) and all(r.ok for r in self.results)

    def add(self, name: str, ok: bool, detail: str) -> CheckResult:
        r = CheckResult(name, bool(ok), detail)
        self.results.append(r)
        return r

    def text(self) -> str:
        lines = [
            f"robot-side conformance on '{self.prefix}' "
            f"(mode {self.mode}, tick_period {self.tick_period:g} s)"
        ]
        width = max((len(r.name) for r in self.results), default=10)
        for r in self.results:
            lines.append(f"{'PASS' if r.ok else 'FAIL'}  {r.name:<{width}}  {r.detail}")
        failed = sum(not r.ok for r in self.results)
        lines.append(
            f"{len(self.results)} checks, {failed} failed: {'CONFORMANT' if self.ok else 'NOT CONFORMANT'}"
        )
        return "\n".join(lines)


# --- per-message field checks beyond the schema ---------------------------------------


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


def field_issues(msg: Any, params: dict[str, str]) -> list[str]:
    """Problems of a decoded robot-side message that the schema alone cannot see."""
    out: list[str] = []
    stamp = getattr(msg, "stamp", 0.0)
    if not _finite(stamp) or stamp < 0:
        out.append(f"stamp {stamp} is not a finite robot time >= 0")
    if isinstance(msg, JointState):
        n = len(msg.names)
        if not (len(msg.position) == len(msg.velocity) == len(msg.effort) == n):
            out.append(
                f"lengths differ: names {n}, position {len(msg.position)}, "
                f"velocity {len(msg.velocity)}, effort {len(msg.effort)}"
            )
        if len(set(msg.names)) != n:
            out.append("duplicate joint names")
        missing = [j for j in REQUIRED_JOINTS if j not in msg.names]
        if missing:
            out.append(f"joints missing: {missing}")
        if not _finite(*msg.position, *msg.velocity, *msg.effort):
            out.append("non-finite position/velocity/effort")
    elif isinstance(msg, GripperState):
        if msg.side != params.get("side"):
            out.append(f"side {msg.side!r} on the key of side {params.get('side')!r}")
        if not (0.0 <= msg.opening <= 1.0):
            out.append(f"opening {msg.opening} outside [0, 1]")
        if not _finite(msg.force) or msg.force < 0:
            out.append(f"force {msg.force} not a finite value >= 0")
    elif isinstance(msg, RangeState):
        if msg.side != params.get("side"):
            out.append(f"side {msg.side!r} on the key of side {params.get('side')!r}")
        if not _finite(msg.max_range) or msg.max_range <= 0:
            out.append(f"max_range {msg.max_range} not > 0")
        elif not _finite(msg.distance) or not (0.0 <= msg.distance <= msg.max_range * (1 + 1e-6)):
            out.append(f"distance {msg.distance} outside [0, max_range {msg.max_range}]")
    elif isinstance(msg, CameraInfo):
        if msg.camera != params.get("camera"):
            out.append(f"camera {msg.camera!r} on the key of camera {params.get('camera')!r}")
        if msg.width <= 0 or msg.height <= 0:
            out.append(f"size {msg.width}x{msg.height}")
        if not (_finite(msg.fx, msg.fy, msg.cx, msg.cy) and msg.fx > 0 and msg.fy > 0):
            out.append(f"intrinsics fx {msg.fx} fy {msg.fy} cx {msg.cx} cy {msg.cy}")
        p, q = msg.pose.position, msg.pose.orientation
        if len(p) != 3 or len(q) != 4 or not _finite(*p, *q):
            out.append(f"pose position {p} orientation {q}")
        elif abs(math.sqrt(sum(x * x for x in q)) - 1.0) > 1e-3:
            out.append(f"pose quaternion {q} not unit")
    elif isinstance(msg, Image):
        if msg.camera != params.get("camera"):
            out.append(f"camera {msg.camera!r} on the key of camera {params.get('camera')!r}")
        w, h = msg.width, msg.height
        if w <= 0 or h <= 0:
            out.append(f"size {w}x{h}")
        elif msg.encoding == "rgb8" and len(msg.data) != w * h * 3:
            out.append(f"rgb8 data has {len(msg.data)} bytes, expected {w}*{h}*3 = {w * h * 3}")
        elif msg.encoding == "jpeg" and not msg.data.startswith(b"\xff\xd8"):
            out.append("jpeg data does not start with a JPEG marker")
        elif msg.encoding == "png" and not msg.data.startswith(b"\x89PNG"):
            out.append("png data does not start with the PNG signature")
        if msg.depth_encoding == "32FC1" and len(msg.depth) != w * h * 4:
            out.append(f"32FC1 depth has {len(msg.depth)} bytes, expected {w * h * 4}")
        if msg.depth_encoding == "" and msg.depth:
            out.append("depth bytes without a depth_encoding")
    return out


# --- what the listener records ------------------------------------------------------


@dataclass
class _KeyLog:
    kd: KeyDef
    key: str
    params: dict[str, str]
    samples: list[tuple[int, float]] = field(default_factory=list)  # (tick, stamp)
    issues: dict[str, int] = field(default_factory=dict)  # issue text -> count
    last: Any = None


@dataclass
class _ArmSample:
    stamp: float
    q: list[float]
    v: list[float]


class _Listener:
    """Subscribes to every robot-side key and keeps what the analysis needs."""

    def __init__(self, bus: Bus, opts: Options) -> None:
        self.bus = bus
        self.opts = opts
        self.lock = threading.Lock()
        self.logs: dict[str, _KeyLog] = {}
        self.arm_names = arm_joint_names(opts.limb)
        self.arm: list[_ArmSample] = []
        self.joints: JointState | None = None
        self.gripper: GripperState | None = None
        for kd in ROBOT_SIDE_KEYS:
            if kd is CLOCK:
                continue
            for params in self._expand(kd):
                key = bus.key(kd, **params)
                self.logs[key] = _KeyLog(kd, key, params)
                bus.subscribe(kd, self._make_cb(key), **params)

    def _expand(self, kd: KeyDef) -> list[dict[str, str]]:
        if not kd.params:
            return [{}]
        (name,) = kd.params
        values = {"side": self.opts.sides, "camera": self.opts.cameras}.get(name)
        if values is None:
            raise ValueError(f"conformance does not know how to expand '{{{name}}}' of {kd.template}")
        return [{name: v} for v in values]

    def _make_cb(self, key: str) -> Callable[[Received[Any]], None]:
        log = self.logs[key]

        def cb(item: Received[Any]) -> None:
            msg = item.msg
            issues = field_issues(msg, log.params)
            with self.lock:
                log.samples.append((msg.tick, msg.stamp))
                log.last = msg
                for text in issues:
                    log.issues[text] = log.issues.get(text, 0) + 1
                if isinstance(msg, JointState):
                    self.joints = msg
                    idx = {n: i for i, n in enumerate(msg.names)}
                    if all(n in idx for n in self.arm_names) and not issues:
                        self.arm.append(
                            _ArmSample(
                                msg.stamp,
                                [msg.position[idx[n]] for n in self.arm_names],
                                [msg.velocity[idx[n]] for n in self.arm_names],
                            )
                        )
                elif isinstance(msg, GripperState) and msg.side == self.opts.gripper_side:
                    self.gripper = msg

        return cb

    def arm_now(self) -> _ArmSample | None:
        with self.lock:
            return self.arm[-1] if self.arm else None

    def arm_between(self, t0: float, t1: float) -> list[_ArmSample]:
        with self.lock:
            return [s for s in self.arm if t0 <= s.stamp <= t1]


# --- the scenario, one step per tick --------------------------------------------------


@dataclass
class _Phase:
    name: str
    started: float = 0.0  # robot time
    data: dict[str, Any] = field(default_factory=dict)


class _Scenario:
    """Joint move and back, gripper change and back, watchdog, restore; one ``step`` per tick."""

    ORDER = ("wait_state", "move", "back", "grip", "grip_back", "watchdog", "restore", "measure")

    def __init__(self, bus: Bus, opts: Options, listener: _Listener, report: Report) -> None:
        self.bus, self.opts, self.lis, self.report = bus, opts, listener, report
        self.joint = f"{opts.limb}_{opts.joint}"
        self.j = ARM_JOINTS.index(opts.joint)
        self.phase = _Phase("wait_state")
        self.q0: list[float] = []
        self.direction = 1.0
        self.opening0 = 0.0
        self.results: dict[str, str] = {}
        self.t_first = 0.0
        self.done = False

    # helpers
    def _enter(self, name: str, t: float) -> None:
        self.phase = _Phase(name, started=t)

    def _next(self, t: float) -> None:
        i = self.ORDER.index(self.phase.name)
        self._enter(self.ORDER[i + 1], t)

    def _send_position(self, tick: int, values: list[float]) -> None:
        self.bus.publish(
            CMD_JOINTS,
            JointCommand(
                tick=tick, limb=self.opts.limb, mode="position",
                names=self.lis.arm_names, values=list(values), speed=self.opts.speed,
            ),
            limb=self.opts.limb,
        )

    def _send_gripper(self, tick: int, action: str) -> None:
        self.bus.publish(
            CMD_GRIPPER,
            GripperCommand(tick=tick, side=self.opts.gripper_side, action=action),  # type: ignore[arg-type]
            side=self.opts.gripper_side,
        )

    def step(self, clk: Clock) -> None:
        t, k, o = clk.sim_time, clk.tick, self.opts
        ph = self.phase
        if not self.t_first:
            self.t_first = t or 1e-9
            ph.started = t
        now = self.lis.arm_now()
        name = ph.name

        if name == "wait_state" and o.passive:
            self._enter("measure", t)
            return
        if name == "wait_state":
            grip = self.lis.gripper
            if now is not None and grip is not None:
                self.q0 = list(now.q)
                self.direction = -1.0 if self.q0[self.j] > 0 else 1.0
                self.opening0 = grip.opening
                self._next(t)
                self.step(clk)
                return
            if t - ph.started > 5 * max(clk.tick_period, 1.0):
                what = [n for n, v in (("joints", now), ("gripper", grip)) if v is None]
                for check in ("joint_command", "gripper_command", "watchdog"):
                    self.report.add(check, False, f"no valid {'/'.join(what)} state: cannot test")
                self._enter("measure", t)
            return

        if name in ("move", "back"):
            target = list(self.q0)
            if name == "move":
                target[self.j] = self.q0[self.j] + self.direction * o.delta
            self._send_position(k, target)
            assert now is not None
            err = abs(now.q[self.j] - target[self.j])
            if err <= o.position_tol or t - ph.started > o.move_timeout:
                self.results[name] = (
                    f"{'reached' if err <= o.position_tol else 'NOT reached'} "
                    f"{target[self.j]:+.3f} (at {now.q[self.j]:+.3f}) in {t - ph.started:.1f} s"
                )
                self.results[name + "_ok"] = "1" if err <= o.position_tol else ""
                if name == "back":
                    others = max(
                        (abs(a - b) for i, (a, b) in enumerate(zip(now.q, self.q0, strict=True)) if i != self.j),
                        default=0.0,
                    )
                    ok = bool(self.results["move_ok"] and self.results["back_ok"])
                    self.report.add(
                        "joint_command", ok,
                        f"{self.joint} from {self.q0[self.j]:+.3f}: move {self.results['move']}; "
                        f"back {self.results['back']}; other joints off by <= {others:.3f} rad",
                    )
                self._next(t)
            return

        if name in ("grip", "grip_back"):
            self._send_position(k, self.q0)  # keep the arm held while the gripper moves
            grip = self.lis.gripper
            assert grip is not None
            closing = self.opening0 > 0.5
            if name == "grip":
                if not ph.data:
                    ph.data["action"] = "close" if closing else "open"
                    self._send_gripper(k, ph.data["action"])
                changed = abs(grip.opening - self.opening0)
                if changed >= o.gripper_change or t - ph.started > o.gripper_timeout:
                    self.results["grip"] = (
                        f"'{ph.data['action']}' took opening {self.opening0:.2f} -> {grip.opening:.2f} "
                        f"in {t - ph.started:.1f} s"
                    )
                    self.results["grip_ok"] = "1" if changed >= o.gripper_change else ""
                    self._next(t)
            else:
                if not ph.data:
                    ph.data["action"] = "open" if closing else "close"
                    self._send_gripper(k, ph.data["action"])
                back = abs(grip.opening - self.opening0)
                if back <= o.gripper_change / 3 or t - ph.started > o.gripper_timeout:
                    ok = bool(self.results["grip_ok"]) and back <= o.gripper_change / 3
                    self.report.add(
                        "gripper_command", ok,
                        f"{o.gripper_side}: {self.results['grip']}; '{ph.data['action']}' back to "
                        f"{grip.opening:.2f} in {t - ph.started:.1f} s (holding={grip.holding})",
                    )
                    self._next(t)
            return

        if name == "watchdog":
            if not ph.data:
                if o.watchdog_velocity > 0:
                    values = [0.0] * len(ARM_JOINTS)
                    values[self.j] = self.direction * o.watchdog_velocity
                    self.bus.publish(
                        CMD_JOINTS,
                        JointCommand(tick=k, limb=o.limb, mode="velocity",
                                     names=self.lis.arm_names, values=values, speed=o.speed),
                        limb=o.limb,
                    )
                else:
                    self._send_position(k, self.q0)
                assert now is not None
                ph.data.update(t_cmd=t, q_cmd=now.q[self.j])
                return
            t_obs = ph.data["t_cmd"] + o.watchdog_timeout + o.settle
            if t < t_obs + o.still_window:
                return
            window = self.lis.arm_between(t_obs, t_obs + o.still_window)
            if len(window) < 2:
                self.report.add("watchdog", False, f"only {len(window)} joint samples in the window")
            else:
                vmax = max(abs(v) for s in window for v in s.v)
                drift = max(
                    max(s.q[i] for s in window) - min(s.q[i] for s in window)
                    for i in range(len(ARM_JOINTS))
                )
                after = self.lis.arm_between(ph.data["t_cmd"], t_obs + o.still_window)
                stop_at = next(
                    (s.stamp for s in after
                     if all(abs(x) < o.still_velocity for x in s.v)
                     and all(all(abs(x) < o.still_velocity for x in r.v) for r in after if r.stamp >= s.stamp)),
                    None,
                )
                moved = window[-1].q[self.j] - ph.data["q_cmd"]
                ok = vmax <= o.still_velocity and drift <= o.still_drift
                when = f"still from +{stop_at - ph.data['t_cmd']:.1f} s" if stop_at is not None else "never still"
                self.report.add(
                    "watchdog", ok,
                    f"last command ({'velocity' if o.watchdog_velocity > 0 else 'position'}) at "
                    f"t={ph.data['t_cmd']:.1f} s; {when}; over [{t_obs - ph.data['t_cmd']:.1f}, "
                    f"{t_obs - ph.data['t_cmd'] + o.still_window:.1f}] s after it: max |v| {vmax:.4f} rad/s "
                    f"(<= {o.still_velocity}), drift {drift:.4f} rad (<= {o.still_drift}); "
                    f"{self.joint} moved {moved:+.3f} rad meanwhile",
                )
            self._next(t)
            return

        if name == "restore":
            self._send_position(k, self.q0)
            assert now is not None
            if (
                max(abs(a - b) for a, b in zip(now.q, self.q0, strict=True)) <= o.position_tol
                or t - ph.started > o.move_timeout
            ):
                self._next(t)
            return

        if name == "measure" and t - self.t_first >= o.duration:
            self.done = True


# --- the run --------------------------------------------------------------------------


def _check_clock(report: Report, clocks: list[Clock], opts: Options) -> None:
    if len(clocks) < 2:
        report.add("clock.sequence", False, f"{len(clocks)} tick(s) seen")
        return
    ticks = [c.tick for c in clocks]
    # a tick may be repeated (a lockstep robot side republishes a tick whose ack is missing),
    # never skipped nor going back
    bad = [(a, b) for a, b in zip(ticks, ticks[1:], strict=False) if b not in (a, a + 1)]
    repeats = sum(b == a for a, b in zip(ticks, ticks[1:], strict=False))
    modes = sorted({c.mode for c in clocks})
    periods = sorted({c.tick_period for c in clocks})
    walls = [c.wall_time for c in clocks]
    back_wall = sum(b < a for a, b in zip(walls, walls[1:], strict=False))
    ok = not bad and len(modes) == 1 and len(periods) == 1 and periods[0] > 0 and not back_wall
    report.add(
        "clock.sequence", ok,
        f"{len(ticks)} ticks {ticks[0]}..{ticks[-1]} ({repeats} repeated); non-consecutive steps: "
        f"{bad[:3] if bad else 'none'}{'...' if len(bad) > 3 else ''}; modes {modes}; "
        f"tick_period {periods}; wall_time going back {back_wall}x",
    )
    errs = [abs(c.sim_time - c.tick * c.tick_period) for c in clocks]
    report.add(
        "clock.sim_time", max(errs) <= opts.time_tolerance,
        f"max |sim_time - tick*tick_period| = {max(errs):.6f} s (<= {opts.time_tolerance})",
    )


def _check_keys(report: Report, lis: _Listener, bus: Bus, t0: float, t1: float, opts: Options) -> None:
    span = t1 - t0
    for key, log in lis.logs.items():
        rel = log.kd.relative(**log.params)
        counters = bus.counters.get(key)
        rejected = counters.rejected if counters else 0
        with lis.lock:
            samples = list(log.samples)
            issues = dict(log.issues)
        inside = sorted(s[1] for s in samples if t0 < s[1] <= t1 + 1e-9)
        received = len(inside) / span if span > 0 else 0.0
        nominal = log.kd.rate_hz
        # the publication rate from the stamps (robust to dropped samples): 1 / (lower) median
        # spacing; a dropped sample doubles one gap, the median ignores it while most arrive
        gaps = sorted(b - a for a, b in zip(inside, inside[1:], strict=False))
        median = gaps[(len(gaps) - 1) // 2] if gaps else 0.0
        published = 1.0 / median if median > 0 else float("inf") if gaps else 0.0
        rate_ok = (
            span > 0
            and abs(published - nominal) <= opts.rate_tolerance * nominal
            and received >= (1.0 - opts.max_loss) * nominal - 1.0 / span
            and received <= (1.0 + opts.rate_tolerance) * nominal + 1.0 / span
        )
        period = report.tick_period
        tick_bad = sum(
            1 for tick, stamp in samples
            if period > 0 and abs(stamp - tick * period) > period + opts.time_tolerance
        )
        stamps = [s[1] for s in samples]
        back = sum(b < a - 1e-9 for a, b in zip(stamps, stamps[1:], strict=False))
        ok = bool(samples) and rate_ok and not rejected and not issues and not tick_bad and not back
        lost = max(0.0, 1.0 - received / nominal) if nominal else 0.0
        detail = (
            f"{published:.2f} Hz robot time by stamps (nominal {nominal:g}); received {received:.2f} Hz "
            f"({len(inside)} samples in {span:.1f} s, {lost:.0%} lost); "
            f"{len(samples)} valid, {rejected} rejected"
        )
        if rejected and counters:
            detail += f" (last: {counters.last_error})"
        if issues:
            detail += "; field issues: " + "; ".join(f"{t} ({n}x)" for t, n in list(issues.items())[:3])
        if tick_bad:
            detail += f"; {tick_bad} samples with |stamp - tick*tick_period| > tick_period"
        if back:
            detail += f"; stamp went back {back}x"
        report.add(f"key {rel}", ok, detail)
    # image and info of a camera agree
    for cam in opts.cameras:
        img = lis.logs.get(bus.key(CAMERA_IMAGE, camera=cam))
        info = lis.logs.get(bus.key(CAMERA_INFO, camera=cam))
        if img and info and img.last is not None and info.last is not None:
            same = (img.last.width, img.last.height) == (info.last.width, info.last.height)
            if not same:
                report.add(
                    f"camera {cam}", False,
                    f"image {img.last.width}x{img.last.height} but info {info.last.width}x{info.last.height}",
                )


def run(bus: Bus, opts: Options | None = None, progress: Callable[[str], None] | None = None) -> Report:
    """Run the check against the robot side on ``bus``'s key space; return the report."""
    opts = opts or Options()
    say = progress or (lambda _s: None)
    report = Report(prefix=bus.keys.prefix)
    if opts.joint not in ARM_JOINTS:
        raise ValueError(f"joint {opts.joint!r} is not one of {ARM_JOINTS}")
    clock_box = bus.inbox(CLOCK, maxsize=100000)
    ack_pub = bus.publisher(CLOCK_ACK, service=opts.ack_as)
    lis = _Listener(bus, opts)
    scenario = _Scenario(bus, opts, lis, report)
    clocks: list[Clock] = []
    deadline = time.monotonic() + opts.timeout

    if not opts.passive:
        alive = bus.alive_services(timeout=1.0)
        if opts.ack_as in alive:
            report.add("preflight", False, f"a live '{opts.ack_as}' service would send commands and "
                       f"acks too; stop it first (or run with --passive)")
            return report
        # stand in for the executive: a lockstep robot side may wait for its liveliness to start
        bus.declare_health(opts.ack_as)
    say(f"waiting up to {opts.first_clock_timeout:g} s for the clock on {bus.key(CLOCK)}")
    first = clock_box.get(timeout=opts.first_clock_timeout)
    if first is None:
        report.add("clock.sequence", False, f"no tick within {opts.first_clock_timeout:g} s wall")
        return report
    report.mode, report.tick_period = first.msg.mode, first.msg.tick_period
    lockstep = first.msg.mode == "lockstep"
    say(f"clock: tick {first.msg.tick}, mode {report.mode}, tick_period {report.tick_period:g} s")
    pending: Received[Clock] | None = first
    hold_done = False
    arrivals: list[float] = []
    while time.monotonic() < deadline:
        item = pending or clock_box.get(timeout=opts.tick_wait)
        pending = None
        if item is None:
            report.add("clock.running", False, f"no tick for {opts.tick_wait:g} s wall after tick "
                       f"{clocks[-1].tick if clocks else '?'} (phase {scenario.phase.name})")
            break
        clk: Clock = item.msg
        clocks.append(clk)
        arrivals.append(item.received_at)
        prev_phase = scenario.phase.name
        scenario.step(clk)
        if scenario.phase.name != prev_phase:
            say(f"t={clk.sim_time:.1f} s tick {clk.tick}: {prev_phase} -> {scenario.phase.name}")
        if lockstep and not opts.passive and not hold_done and len(clocks) >= 2:
            hold_done = True
            t_hold = time.monotonic()
            early = None
            while (left := t_hold + opts.lockstep_hold - time.monotonic()) > 0:
                got = clock_box.get(timeout=left)
                if got is None:
                    break
                clocks.append(got.msg)  # a republished tick is allowed; an advance is not
                arrivals.append(got.received_at)
                if got.msg.tick > clk.tick:
                    early = got
                    clocks.pop()
                    arrivals.pop()
                    break
            if early is not None:
                report.add(
                    "clock.lockstep", False,
                    f"tick {early.msg.tick} came {early.received_at - t_hold:.2f} s after tick {clk.tick} "
                    f"without an ack from '{opts.ack_as}'",
                )
                pending = early
            else:
                t_ack = time.monotonic()
                ack_pub.put(ClockAck(tick=clk.tick, service=opts.ack_as))
                nxt = clock_box.get(timeout=opts.tick_wait)
                while nxt is not None and nxt.msg.tick == clk.tick:  # republished just before the ack
                    clocks.append(nxt.msg)
                    arrivals.append(nxt.received_at)
                    nxt = clock_box.get(timeout=opts.tick_wait)
                if nxt is None:
                    report.add("clock.lockstep", False, f"held tick {clk.tick} for {opts.lockstep_hold:g} s; "
                               f"no tick within {opts.tick_wait:g} s after the ack")
                else:
                    report.add(
                        "clock.lockstep", nxt.msg.tick == clk.tick + 1,
                        f"no tick while the ack of tick {clk.tick} was withheld {opts.lockstep_hold:g} s wall; "
                        f"tick {nxt.msg.tick} {nxt.received_at - t_ack:.2f} s after the ack",
                    )
                    pending = nxt
                continue
        if lockstep:
            ack_pub.put(ClockAck(tick=clk.tick, service=opts.ack_as))
        if scenario.done:
            break
    else:
        report.add("timeout", False, f"the check did not finish within {opts.timeout:g} s wall "
                   f"(phase {scenario.phase.name})")

    if opts.passive:
        report.add("passive", True, "no command sent and no ack withheld: joint_command, "
                   "gripper_command, watchdog and the lockstep wait NOT tested")
    elif not lockstep and len(arrivals) >= 3:
        gaps = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
        mean = sum(gaps) / len(gaps)
        ok = abs(mean - report.tick_period) <= opts.rate_tolerance * report.tick_period
        report.add(
            "clock.realtime", ok,
            f"a tick every {mean:.3f} s wall on average (tick_period {report.tick_period:g}), "
            f"max gap {max(gaps):.3f} s, with no ack sent",
        )
    _check_clock(report, clocks, opts)
    if clocks:
        _check_keys(report, lis, bus, clocks[0].sim_time, clocks[-1].sim_time, opts)
    order = {"preflight": -1, "passive": -1, "clock": 0, "key": 1, "camera": 1}
    report.results.sort(key=lambda r: order.get(r.name.split(".")[0].split(" ")[0], 2))
    return report
