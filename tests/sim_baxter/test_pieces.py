"""The bricks' meaning in the simulator (pieces.py, the supply of sim.py) agrees with what the
robot can perceive and use: a piece lying on its side is two bricks, bricks lying in an area
are no supply, new bricks never lie in an area."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p

from motive.regions import area_containing
from services.sim_baxter.sim import Sim
from services.sim_baxter.world import TABLE_TOP
from tests.sim_baxter.helpers import in_process_sim as _sim
from tests.sim_baxter.helpers import tick_sim as _tick

SCENARIOS = Path(__file__).resolve().parents[2] / "experiments" / "scenarios"
SIDE = [math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)]  # 90 deg about x: local z -> world -y


def _place(sim: Sim, name: str, x: float, y: float, z: float | None = None,
           orn: list[float] | None = None) -> None:
    o = sim.world.objects[name]
    z = TABLE_TOP + o.size[2] / 2 + 0.001 if z is None else z
    p.resetBasePositionAndOrientation(o.body, [x, y, z], orn or [0, 0, 0, 1], physicsClientId=sim.cid)
    p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0], physicsClientId=sim.cid)


def _assemble(sim: Sim, x: float, y: float, z0: float = TABLE_TOP) -> None:
    _place(sim, "green_brick_1", x, y, z0 + 0.021)
    _place(sim, "orange_brick_1", x, y, z0 + 0.04 + 0.02 + 0.002)
    _tick(sim)
    assert sim.pieces.pieces() == ["green_brick_1"]


def _topple(sim: Sim, x: float, y: float, z0: float = TABLE_TOP) -> None:
    """The piece lying on its side (as the weld holds it): the orange brick beside the green."""
    _place(sim, "green_brick_1", x, y, z0 + 0.021, SIDE)
    _place(sim, "orange_brick_1", x, y - 0.04, z0 + 0.021, SIDE)


def test_a_piece_that_falls_over_on_the_table_comes_apart(tmp_path: Path) -> None:
    """Lying on its side, a piece is a green brick beside an orange one for the robot's
    perception and skills; for the simulator too: two single bricks, usable again (kept
    welded, it was a piece for the simulator and two unusable bricks for the robot)."""
    sim = _sim(tmp_path, supply={"enabled": False})
    try:
        _assemble(sim, 0.62, -0.40)  # in the storage area
        sim.take_events()
        _tick(sim, 3)  # an upright piece at rest stays whole
        assert sim.pieces.pieces() == ["green_brick_1"] and sim.truth(sim.tick).stored == 1
        _topple(sim, 0.62, -0.05)  # on its side, on the table
        _tick(sim)
        kinds = [(e.kind, e.detail) for e in sim.take_events()]
        assert ("fell_apart", {"piece": "green_brick_1"}) in kinds, kinds
        t = sim.truth(sim.tick)
        assert t.assembled == 0 and t.stored == 0 and t.bricks_on_table == 2
        assert not sim.pieces.no_pair()  # a green and an orange brick to assemble
        # apart: the two bricks collide again (the weld's collision filter is gone)
        a, b = (sim.world.objects[n].body for n in ("green_brick_1", "orange_brick_1"))
        _place(sim, "green_brick_1", 0.62, -0.05)
        _place(sim, "orange_brick_1", 0.62, -0.05, TABLE_TOP + 0.04 + 0.02 + 0.002)
        _tick(sim)  # ... and snap together again, stacked
        assert sim.pieces.pieces() == ["green_brick_1"], p.getContactPoints(a, b, physicsClientId=sim.cid)
    finally:
        sim.close()


def test_a_held_piece_or_one_in_the_basket_stays_whole_whatever_its_tilt(tmp_path: Path) -> None:
    sim = _sim(tmp_path, supply={"enabled": False})
    try:
        _assemble(sim, 0.62, -0.40)
        sim.robot.gripper("right", 0.0)
        sim.grasper._attach("right", "orange_brick_1", sim.world.objects["orange_brick_1"].body)
        assert sim.held_names() == {"green_brick_1", "orange_brick_1"}
        _topple(sim, 0.62, -0.05)
        assert sim.pieces.fall_apart(sim.held_names()) == []
        assert sim.pieces.pieces() == ["green_brick_1"]
        sim.grasper.release("right")
        sim.robot.gripper("right", 1.0)
        sim._bring_basket()
        bx, by = sim.sc.basket_xy
        _topple(sim, bx, by + 0.02, TABLE_TOP + 0.012)  # on the basket's floor
        _tick(sim, 2)
        assert sim.pieces.pieces() == ["green_brick_1"]
        assert not any(e.kind == "fell_apart" for e in sim.take_events())
    finally:
        sim.close()


def test_bricks_lying_in_an_area_are_no_supply(tmp_path: Path) -> None:
    """The supply keeps one brick of each colour the robot can use on the table: a green one
    lying in the storage area or an orange one beside the green in the assembly area is
    replaced (counted, they kept the robot without a pair until the bricks ran out)."""
    sim = _sim(tmp_path)
    try:
        delay = sim.sc.supply.refill_delay_ticks
        _place(sim, "green_brick_1", 0.62, -0.40)  # in the storage area
        _tick(sim, delay + 1)
        supplied = [e.detail["cls"] for e in sim.take_events() if e.kind == "brick_supplied"]
        assert supplied == ["green_brick"], supplied
        assert sim.truth(sim.tick).bricks_on_table == 2  # the stored green is not on the table
        _place(sim, "green_brick_s1", 0.72, -0.20)  # a green waits in the assembly area...
        _place(sim, "orange_brick_1", 0.75, -0.16)  # ...with an orange beside it, not on it
        _tick(sim, delay + 1)
        supplied = [e.detail["cls"] for e in sim.take_events() if e.kind == "brick_supplied"]
        assert supplied == ["orange_brick"], supplied
        # the run-out takes every single brick, wherever it lies (the stored one too)
        sim._scheduled("bricks_run_out")
        assert not [o for o in sim.world.objects.values() if o.cls in ("green_brick", "orange_brick")]
    finally:
        sim.close()


def test_new_bricks_never_lie_in_an_area(tmp_path: Path) -> None:
    """The supply's spot, also in the fallback around a full supply region (which overlaps
    the assembly area), lies outside every area's footprint by a brick's half width: the
    helper's refill put an orange brick in the assembly area, where the skills never take
    one, and the robot had no pair."""
    sim = _sim(tmp_path)
    try:
        sup = sim.sc.supply
        areas = [(o.cls, p.getBasePositionAndOrientation(o.body, physicsClientId=sim.cid)[0],
                  [v + 0.04 for v in o.size[:2]])
                 for o in sim.world.objects.values() if o.cls in ("storage_area", "assembly_area")]
        spots = [sim._free_spot(sup.region_center, [2 * v for v in sup.region_size], clearance=0.0)
                 for _ in range(300)]
        assert all(s is not None for s in spots)
        inside = [s for s in spots if area_containing(s, areas)]
        assert not inside, inside[:5]
        # and the region is still covered where it is free
        xs = np.array([s[0] for s in spots])
        assert xs.min() < sup.region_center[0] - 0.05 and xs.max() > sup.region_center[0] + 0.05
    finally:
        sim.close()


def test_new_bricks_made_after_a_piece_was_taken_away_collide(tmp_path: Path) -> None:
    """pybullet gives the ids of removed bodies to the next bodies made and keeps the
    collision filter of an id pair: the weld's filter must go with the weld, or a new orange
    brick put on a new green one with a taken piece's ids falls into it and never snaps."""
    from services.sim_baxter.scenario import ObjectSpec

    sim = _sim(tmp_path, supply={"enabled": False})
    try:
        _assemble(sim, 0.62, -0.40)
        old = {n: sim.world.objects[n].body for n in ("green_brick_1", "orange_brick_1")}
        sim._bring_basket()  # the collector takes the basket with the piece in it
        bx, by = sim.sc.basket_xy
        _place(sim, "green_brick_1", bx, by, TABLE_TOP + 0.031)
        _place(sim, "orange_brick_1", bx, by, TABLE_TOP + 0.031 + 0.04 + 0.001)
        _tick(sim)
        assert sim.pieces.in_basket(set()) == ["green_brick_1"]
        sim._take_basket()
        made = {}  # new body id -> name, until both old ids are given out again
        for i in range(12):
            name = f"box_{i}"
            sim.world.add(ObjectSpec(name=name, cls="box", xy=[0.5, 0.3]), 0.45 + 0.03 * i, 0.3, 0.0)
            made[sim.world.objects[name].body] = name
            if set(old.values()) <= set(made):
                break
        assert set(old.values()) <= set(made)
        low, high = made[old["green_brick_1"]], made[old["orange_brick_1"]]
        _place(sim, low, 0.62, -0.05)
        _place(sim, high, 0.62, -0.05, TABLE_TOP + 0.03 + 0.015 + 0.002)
        _tick(sim)
        z = p.getBasePositionAndOrientation(sim.world.objects[high].body, physicsClientId=sim.cid)[0][2]
        assert z > TABLE_TOP + 0.04, z  # resting on the other one, not inside it
    finally:
        sim.close()


def test_a_stored_piece_that_came_apart_is_not_waited_for_by_the_verifier() -> None:
    """The verifier wants as many pieces shown as were stored when it came; one of those that
    came apart before it was shown cannot be shown (the robot showed the other one again and
    again until the verifier left unsatisfied, run h1-b-6)."""
    from services.sim_baxter import operators
    from services.sim_baxter.scenario import OperatorSpec, Range

    op = operators.Operator(OperatorSpec(role="verifier", arrive=Range(min=0, max=0), min_shown=1), 0)

    def world(pieces: set[str]) -> operators.World:
        return operators.World(stored=sorted(pieces & {"a", "b"}), in_basket=[], dark=False, no_bricks=False,
                               pieces=frozenset(pieces))

    operators.tick_operator(op, 0, world({"a", "b"}))
    assert op.state == "present" and op.target == 2
    assert operators.show(op, "a")
    operators.tick_operator(op, 1, world({"a", "b"}))
    assert op.state == "present"  # b is still wanted
    operators.tick_operator(op, 2, world({"a"}))  # b fell apart
    assert op.state == "satisfied"
