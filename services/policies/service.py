"""The policies service (the executive): one tick of motor commands per clock tick, in lockstep.

Loop: wait for ``clock`` k -> observe (joints, Percept(k), MotivationState(k)) -> the
executive's step -> commands, ``policies/status`` and ``policies/world_model`` stamped k
-> ``clock/ack/policies`` k. The ack is sent for every tick, also when the step failed
or there was nothing to do. A clock that goes back (the robot side was reset or
restarted) starts a new episode: the running policy is dropped, learned models are kept;
the same tick again (the robot side republishes a tick whose ack is late) is only re-acked.
"""

from __future__ import annotations

import threading

from motive.service import Service
from services.policies.config import Config
from services.policies.executive import Executive
from services.policies.kinematics import ArmKinematics
from services.policies.robot_io import RobotIO


class PoliciesService(Service[Config]):
    """Policies: the executive, the Table 2 skills, exploration and utility models."""

    name = "policies"
    Config = Config

    def __init__(self, config: Config, bus) -> None:
        super().__init__(config, bus)
        cfg = config
        self.kin = ArmKinematics(cfg.side)
        self.io = RobotIO(bus, self.kin, cfg.side, cfg.input_timeout, novelty_timeout=cfg.novelty_timeout)
        self.knowledge = None
        if cfg.ltm:
            from services.policies.knowledge import Knowledge

            self.knowledge = Knowledge(bus, timeout=cfg.ltm_timeout)
        self.executive = Executive(cfg.executive, self.kin, self.knowledge, self.io.novelty)
        self.last_tick = -1

    def run(self, stop: threading.Event) -> None:
        cfg = self.config
        if self.knowledge is not None and not self.knowledge.loaded.wait(cfg.ltm_wait):
            self.log.warning("LTM not loaded after %.0f s: starting without its goals", cfg.ltm_wait)
        while not stop.is_set():
            tick = self.io.next_tick(cfg.clock_timeout)
            if tick is None:
                continue
            if tick == self.last_tick:  # the robot side said it again (our ack was late): re-ack
                self.io.ack(tick)
                continue
            if self.last_tick < 0 and cfg.motivation_service:
                # in lockstep the robot side started tick 0 once motivation listened: wait for its state
                self.io.motivation_expected = cfg.motivation_service in self.bus.alive_services(timeout=0.5)
            if tick < self.last_tick:
                self.log.info("clock went back %d -> %d: new episode", self.last_tick, tick)
                self.executive.reset_episode()
            try:
                obs = self.io.observe(tick)
                mot = obs.motivation
                if self.knowledge is not None and mot is not None and mot.ltm_seq:
                    # the goals motivation made or retired up to this state, at the same tick under any load
                    self.knowledge.caught_up(mot.ltm_seq, cfg.input_timeout)
                out = self.executive.step(obs, cfg.goal or None)
                self.io.send(out, tick)
            except Exception:  # noqa: BLE001 - never miss an ack
                self.log.exception("tick %d failed", tick)
            finally:
                self.io.ack(tick)
            self.last_tick = tick
            try:
                self.executive.learn_pending()  # off the critical path: the sim runs meanwhile
            except Exception:  # noqa: BLE001 - learning must never stop the service
                self.log.exception("tick %d: world-model learning failed", tick)

    def close(self) -> None:
        io, kn = self.io, self.knowledge
        self.log.info("inputs late (ticks that went on with an older sample): %s; novelty queries failed: %d; "
                      "ticks before the LTM changes caught up: %d", io.stale_counts or "none",
                      io.novelty_failures, kn.late if kn is not None else 0)
        if self.knowledge is not None:
            for lr in self.executive.learners.values():
                lr.store(self.knowledge)
            self.knowledge.flush(3.0)
            self.knowledge.close()
        self.kin.close()
