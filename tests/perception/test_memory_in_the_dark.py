"""A dark frame is no evidence of absence: remembered objects are kept while depth shows them.

In-process ``Sim`` with its default camera noise (the test reads the sim's truth; perception
does not). One perception sees the operational scene in full light, then the light goes out:
the bricks it saw stay in its scene; a brick taken away in the dark is dropped (depth shows
the table where it was); a brick put down in the dark is not seen (its colour is unknown).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from services.perception.config import Config
from services.perception.percept import PerceptionCore

REPO = Path(__file__).resolve().parents[2]
BRICKS = ("green_brick", "orange_brick")


def _bricks(pc) -> list:
    return [o for o in pc.objects if o.cls in BRICKS]


def _near(objs, xy, tol: float = 0.03) -> bool:
    return any(abs(o.position[0] - xy[0]) < tol and abs(o.position[1] - xy[1]) < tol for o in objs)


@pytest.mark.timeout(600)
@pytest.mark.parametrize("keep", [True, False])
def test_bricks_seen_in_the_light_are_remembered_in_the_dark(keep: bool) -> None:
    sys.path.insert(0, str(REPO / "bench"))
    import bench_perception as bp

    from services.sim_baxter.scenario import ObjectSpec

    sim = bp.make_sim("operational")
    cfg = Config(keep_in_dark_below=0.25 if keep else 0.0)
    core = PerceptionCore(cfg)
    try:
        sim.reset(3)
        tick = 0

        def look(level: float):
            nonlocal tick
            tick += 1
            sim.light.level = level
            sim.world.set_lamp(level)
            return core.step(bp._sim_inputs(sim, tick, sim.proprio(tick)))

        for _ in range(2):
            bright = _bricks(look(1.0))
        names = [n for n, o in sim.world.objects.items() if o.cls in BRICKS]
        assert len(bright) == len(names) >= 2, bright
        dark = _bricks(look(0.05))
        if not keep:
            assert len(dark) == 0, dark  # without the memory the dark frame loses them
            return
        assert len(dark) == len(bright), dark
        # taken away in the dark: depth shows the table there, the brick is dropped
        gone = sim.world.objects[names[0]].pose(sim.cid)[0]
        sim.world.remove(names[0])
        for _ in range(3):
            dark = _bricks(look(0.05))
        assert not _near(dark, gone) and len(dark) == len(bright) - 1, dark
        # put down in the dark: not seen
        new = sim.world.add(ObjectSpec(name="late_green", cls="green_brick", xy=[0.56, -0.22]), 0.56, -0.22, 0.0)
        for _ in range(3):
            dark = _bricks(look(0.05))
        assert not _near(dark, new.pose(sim.cid)[0]), dark
        # the light comes back: everything on the table is seen again
        for _ in range(2):
            lit = _bricks(look(1.0))
        assert _near(lit, new.pose(sim.cid)[0]) and len(lit) == len(bright), lit
    finally:
        sim.close()
