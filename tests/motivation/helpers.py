"""Percept streams and a Motivation built from the experiment files."""

from __future__ import annotations

from pathlib import Path

import msgspec

from motive.messages import Percept
from services.motivation.config import MotivationConfig
from services.motivation.core import Motivation
from services.motivation.spec import load_drives
from services.motivation.store import GraphData, load_memory_file

REPO = Path(__file__).resolve().parents[2]
OP_DRIVES = REPO / "experiments/operational/drives.yaml"
OP_LTM = REPO / "experiments/operational/ltm.yaml"

BASE = dict(
    light=1.0, operating_time=0.0, motor_effort=0.1, human_present=0.0, verifier_present=0.0,
    collector_present=0.0, helper_present=0.0, thumbs_up=0.0, holding=0.0, gripper_free=1.0,
    piece_in_gripper=0.0,
    assembled_in_gripper=0.0, assembled=0.0, in_storage=0.0, pieces_in_storage=0.0,
    piece_in_assembly_area=0.0, pieces_in_basket=0.0, basket_present=0.0, bricks_on_table=4.0, brick_to_assemble=1.0,
    button_present=1.0, gripper_speed=0.0, focus_distance=0.5, focus_angle=0.0, range=0.3,
    object_between_pads=0.0, gripper_towards_human=0.0,
)


def percept(tick: int, **scalars: float) -> Percept:
    sc = dict(BASE)
    sc.update(scalars)
    sc["operating_time"] = float(tick)
    return Percept(tick=tick, stamp=float(tick), scalars=sc, objects=[], humans=[])


def fig8_data(energy_g3_weight: float | None = 0.9) -> GraphData:
    """The Fig. 8 graph of experiments/operational/ltm.yaml.

    ``energy_g3_weight``: the designer's preference of the switch (G4) over asking a human
    (G3) for light, as an edge weight below 1 on energy -> G3 (applied only if the file
    leaves it at 1; without it the two tie and the tie goes to G3 by id).
    """
    data = load_memory_file(OP_LTM)
    if energy_g3_weight is not None:
        data.edges = [
            msgspec.structs.replace(e, weight=energy_g3_weight)
            if (e.src, e.dst) == ("energy", "G3") and e.weight == 1.0 else e
            for e in data.edges
        ]
    return data


def motivation(data: GraphData | None = None, drives: Path = OP_DRIVES, **cfg) -> Motivation:
    conf = msgspec.convert(cfg, MotivationConfig)
    return Motivation(conf, load_drives(drives), data if data is not None else fig8_data())


class Runner:
    """Feeds percepts built from ``BASE`` + persistent changes."""

    def __init__(self, m: Motivation) -> None:
        self.m = m
        self.tick = 0
        self.scalars: dict[str, float] = {}

    def step(self, **changes: float):
        self.scalars.update(changes)
        res = self.m.step(percept(self.tick, **self.scalars))
        self.tick += 1
        return res

    def steps(self, n: int, **changes: float):
        out = [self.step(**changes)]
        for _ in range(n - 1):
            out.append(self.step())
        return out
