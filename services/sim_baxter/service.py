"""sim_baxter: the pybullet Baxter behind the robot contract, and the clock master.

Per tick k (lockstep): wait for ClockAck(k-1) from ``ack_from`` (a missing ack after
``ack_timeout`` is a logged stall), apply the queued commands, integrate ``tick_period``
publishing joints/grippers/range at ``sensor_hz`` stamped k, run the scenario logic,
render and publish both cameras, then ``sim/truth`` and ``clock`` (k). In realtime the
same loop is paced by the wall clock and acknowledgements are ignored.
"""

from __future__ import annotations

import json
import threading
import time

from motive import keys as K
from motive.bus import QueryRejected
from motive.clock import AckCollector
from motive.joint_commands import CommandRejected
from motive.messages import Clock, SimResetReply
from motive.service import Service
from services.sim_baxter.config import SimConfig
from services.sim_baxter.scenario import ScenarioError, load_scenario, scenario_path
from services.sim_baxter.sim import Sim

_SENSOR_KEY = {"joints": K.JOINTS, "gripper": K.GRIPPER, "range": K.RANGE}


class SimService(Service[SimConfig]):
    """sim_baxter: the pybullet Baxter, its world, humans and scenarios; the clock master."""

    name = "sim_baxter"
    Config = SimConfig

    def __init__(self, config: SimConfig, bus) -> None:  # noqa: ANN001
        super().__init__(config, bus)
        self.scenario = load_scenario(scenario_path(config.scenario))
        roles = {o.role for o in self.scenario.operators} | {"helper"}
        unknown = set(config.operators or []) - roles
        if unknown:
            raise ScenarioError("config", "$.operators", f"roles {sorted(unknown)} not in scenario "
                                f"{self.scenario.name!r} (has {sorted(roles - {'helper'})})")
        t0 = time.perf_counter()
        self.sim = Sim(config, self.scenario)
        self.log.info("scenario %s loaded (render %s, seed %d) in %.2f s", self.scenario.name,
                      config.render, config.seed, time.perf_counter() - t0)
        self.rejected = 0
        self._reset_req: list[int] = []
        self._reset_done = threading.Condition()
        self._resets = 0
        # ordered (with the AckCollector's subscription): zenoh-python otherwise runs each
        # subscription's callback in a thread of its own, and an ack could be counted before a
        # command published ahead of it was queued: the command then applied one sensor period late
        self.joint_box = bus.inbox(K.CMD_JOINTS, 1000, ordered=True, limb="*")
        self.grip_box = bus.inbox(K.CMD_GRIPPER, 1000, ordered=True, side="*")
        self.say_box = bus.inbox(K.CMD_SAY, 1000, ordered=True)
        self.acks = AckCollector(bus, config.ack_from) if config.mode == "lockstep" else None
        # lockstep: every sample reaches every reader (a dropped one made the run depend on load)
        self.lossless = config.mode == "lockstep"
        bus.queryable(K.SIM_RESET, self._on_reset)
        self.clock_pub = bus.publisher(K.CLOCK)
        self.truth_pub = bus.publisher(K.SIM_TRUTH)
        self.events_pub = bus.publisher(K.SIM_EVENTS)

    # --- reset (from a zenoh thread; performed by the sim thread between ticks) ---
    def _on_reset(self, req, key: str):  # noqa: ANN001
        seed = self.config.seed if req is None or req.seed < 0 else req.seed
        with self._reset_done:
            n = self._resets
            self._reset_req.append(seed)
            if not self._reset_done.wait_for(lambda: self._resets > n, timeout=20.0):
                raise QueryRejected("timeout", "the simulator did not reset within 20 s")
        return SimResetReply(ok=True, seed=seed)

    # --- commands -----------------------------------------------------------
    def _reject(self, what: str, key: str, reason: str) -> None:
        self.rejected += 1
        self.log.warning("rejected %s on '%s': %s (rejected so far: %d)", what, key, reason, self.rejected)
        self.sim.event("command_rejected", key=key, reason=reason, count=float(self.rejected))

    def apply_commands(self) -> None:
        for item in self.joint_box.drain():
            limb = self.bus.keys.params_of(K.CMD_JOINTS, item.key).get("limb", "?")
            try:
                self.sim.joint_command(item.msg, limb)
            except CommandRejected as exc:
                self._reject("joint command", item.key, str(exc))
            except Exception as exc:  # noqa: BLE001 - a command must never stop the sim
                self.log.exception("joint command on '%s' failed", item.key)
                self._reject("joint command", item.key, f"internal error: {exc!r}")
        for item in self.grip_box.drain():
            side = self.bus.keys.params_of(K.CMD_GRIPPER, item.key).get("side", "?")
            try:
                if side not in ("left", "right"):
                    raise CommandRejected(f"unknown side {side!r}")
                self.sim.gripper_command(item.msg, side)
            except CommandRejected as exc:
                self._reject("gripper command", item.key, str(exc))
            except Exception as exc:  # noqa: BLE001
                self.log.exception("gripper command on '%s' failed", item.key)
                self._reject("gripper command", item.key, f"internal error: {exc!r}")
        for item in self.say_box.drain():
            try:
                self.sim.say(item.msg.text, item.msg.kind)
            except Exception as exc:  # noqa: BLE001
                self.log.exception("say on '%s' failed", item.key)
                self._reject("say command", item.key, f"internal error: {exc!r}")

    # --- publishing ---------------------------------------------------------
    def publish_proprio(self, tick: int) -> None:
        for kind, msg, params in self.sim.proprio(tick):
            self.bus.publish(_SENSOR_KEY[kind], msg, self.lossless, **params)

    def publish_tick(self, tick: int) -> None:
        if self.config.cameras:
            # the head frame first: perception searches it for humans while the ceiling renders
            for info, img in self.sim.render_each(tick, ("head", "ceiling")):
                self.bus.publish(K.CAMERA_INFO, info, self.lossless, camera=info.camera)
                self.bus.publish(K.CAMERA_IMAGE, img, self.lossless, camera=img.camera)
        for ev in self.sim.take_events():
            self.events_pub.put(ev)
        self.truth_pub.put(self.sim.truth(tick))
        self.clock_pub.put(Clock(tick=tick, sim_time=self.sim.sim_time, wall_time=time.time(),
                                 mode=self.config.mode, tick_period=self.config.tick_period))

    # --- the loop -----------------------------------------------------------
    def _maybe_reset(self) -> bool:
        with self._reset_done:
            if not self._reset_req:
                return False
            seed = self._reset_req[-1]
            self._reset_req.clear()
        self.joint_box.drain(), self.grip_box.drain(), self.say_box.drain()
        self.sim.tick += 1  # the tick the reset world is first published in
        self.sim.reset(seed)
        self.sim.event("reset", seed=float(seed))
        self.log.info("reset with seed %d", seed)
        with self._reset_done:
            self._resets += 1
            self._reset_done.notify_all()
        return True

    def run(self, stop: threading.Event) -> None:
        cfg = self.config
        tick = 0
        start_after = self.acks.required | set(cfg.start_after) if self.acks is not None else set()
        if start_after:
            # lockstep: start only once the acknowledgers (and the stack's other services) listen,
            # so that none misses tick 0
            missing = self.bus.wait_alive(start_after, cfg.ack_timeout)
            if missing:
                self.log.warning("starting without %s alive", ",".join(sorted(missing)))
        self.publish_proprio(tick)
        self.publish_tick(tick)
        wall0, tick0 = time.monotonic(), tick  # realtime pacing origin
        self._pace = [time.monotonic()]  # wall time of each tick published since the last pace log
        self._cpu0 = (time.process_time(), self.sim.timing["physics"], self.sim.timing["render"])
        while not stop.is_set():
            if cfg.max_ticks and tick >= cfg.max_ticks:
                self.log.info("max_ticks %d reached", cfg.max_ticks)
                stop.wait()
                break
            if self.acks is not None and self.acks.required:
                missing = self._wait_acks(tick, stop)
                if missing:
                    self.log.warning("stall: no ClockAck(%d) from %s within %.1f s; advancing",
                                     tick, ",".join(sorted(missing)), cfg.ack_timeout)
                    self.sim.event("stall", tick=float(tick), missing=",".join(sorted(missing)))
            if stop.is_set():
                break
            if self._maybe_reset():  # ticks keep counting: followers never see the clock go back
                tick = self.sim.tick
                self.publish_proprio(tick)
                self.publish_tick(tick)
                wall0, tick0 = time.monotonic(), tick
                continue
            tick += 1
            self.sim.tick = tick
            for i in range(self.sim.samples_per_tick):
                self.apply_commands()
                self.sim.sample()
                self.publish_proprio(tick)
                if cfg.mode == "realtime":
                    due = wall0 + (tick - tick0 - 1 + (i + 1) / self.sim.samples_per_tick) * cfg.tick_period
                    if stop.wait(max(0.0, due - time.monotonic())):
                        return
            self.sim.end_tick()
            self.publish_tick(tick)
            self._pace.append(time.monotonic())
            if len(self._pace) > 1 and tick % 25 == 0:
                self._log_pace(tick)

    def _log_pace(self, tick: int) -> None:
        """Wall time per tick since the last log, and where this process's CPU went."""
        n, span = len(self._pace) - 1, self._pace[-1] - self._pace[0]
        cpu, tm = time.process_time(), self.sim.timing
        phys, rend = tm["physics"] - self._cpu0[1], tm["render"] - self._cpu0[2]
        self.log.info("tick %d: %.3f s wall per tick over the last %d (real-time factor %.2f); per tick "
                      "%.1f ms CPU of this process, of which physics %.1f ms, rendering %.1f ms",
                      tick, span / n, n, n * self.config.tick_period / span, 1000 * (cpu - self._cpu0[0]) / n,
                      1000 * phys / n, 1000 * rend / n)
        self._pace = self._pace[-1:]
        self._cpu0 = (cpu, tm["physics"], tm["render"])

    def _wait_acks(self, tick: int, stop: threading.Event) -> set[str]:
        deadline = time.monotonic() + self.config.ack_timeout
        republish_at = time.monotonic() + self.config.ack_republish
        while not stop.is_set():
            if self._reset_req:
                return set()
            left = deadline - time.monotonic()
            missing = self.acks.wait(tick, min(0.5, max(0.0, left)))
            if not missing or left <= 0:
                return missing
            if time.monotonic() >= republish_at:
                # a follower that joined late (or a restarted one) missed this tick: say it again
                republish_at = time.monotonic() + self.config.ack_republish
                self.publish_proprio(tick)
                self.publish_tick(tick)
        return set()

    def close(self) -> None:
        prefix = self.bus.keys.prefix + "/"
        counts = {k.removeprefix(prefix): c.published for k, c in sorted(self.bus.counters.items()) if c.published}
        self.log.info("published: %s", json.dumps(counts))
        self.log.info("commands rejected: %d", self.rejected)
        self.sim.close()
