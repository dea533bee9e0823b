"""The LTM process: opens (and if empty, seeds) one store per robot and serves it."""

from __future__ import annotations

import threading
from pathlib import Path

import msgspec

from motive.bus import Bus
from motive.service import Service
from services.ltm import memory_io
from services.ltm.config import LtmConfig
from services.ltm.endpoint import RobotEndpoint
from services.ltm.store import LtmStore

REPO = Path(__file__).resolve().parents[2]


def resolve(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else REPO / p


class LtmService(Service[LtmConfig]):
    """Long-term memory: goals, policies, models, the drive-goal graph, contexts, episodes."""

    name = "ltm"
    Config = LtmConfig

    def __init__(self, config: LtmConfig, bus: Bus) -> None:
        super().__init__(config, bus)
        self._extra_buses: list[Bus] = []
        self.endpoints: list[RobotEndpoint] = []
        robots = config.robots or [bus.config.robot]
        if len(set(robots)) != len(robots):
            raise ValueError(f"robots: duplicate robot in {robots}")
        if len(robots) > 1 and "{robot}" not in config.db_path:
            raise ValueError("db_path must contain {robot} when serving several robots")
        for robot in robots:
            if robot == bus.config.robot:
                rbus = bus
            else:
                rbus = Bus(msgspec.structs.replace(bus.config, robot=robot), self.name)
                self._extra_buses.append(rbus)
            store = self._open(robot)
            ep = RobotEndpoint(rbus, store, self.log)
            ep.declare()
            self.endpoints.append(ep)
            self.log.info(
                "serving %s from %s (seq %d, %s)",
                rbus.keys.prefix, store.path, store.last_seq(), store.counts(),
            )

    def _open(self, robot: str) -> LtmStore:
        c = self.config
        path = resolve(c.db_path.format(ns=self.bus.config.ns, robot=robot))
        store = LtmStore(
            path,
            max_blob_bytes=c.max_blob_bytes,
            episode_sync=c.episode_sync,
            allowed_names=c.allowed_names or None,
            keep_requests=c.keep_requests,
            max_episode_batch=c.max_episode_batch,
        )
        if store.is_empty():
            source = c.import_dir or c.seed
            if source:
                seqs = memory_io.seed(store, resolve(source), writer="import" if c.import_dir else "seed")
                self.log.info("memory of %s was empty: loaded %d items from %s", robot, len(seqs), source)
        return store

    def run(self, stop: threading.Event) -> None:
        period = self.config.log_stats_s
        while not stop.wait(period if period > 0 else 3600.0):
            if period > 0:
                for ep in self.endpoints:
                    self.log.info(
                        "%s: seq %d, %d writes, %d episodes since start, rejected %s",
                        ep.robot, ep.store.last_seq(), ep.writes, ep.episodes, ep.rejected(),
                    )

    def close(self) -> None:
        for b in self._extra_buses:
            b.close()
        for ep in self.endpoints:
            ep.store.close()
