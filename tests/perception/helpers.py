"""Small helpers shared by the perception tests."""

from __future__ import annotations

from motive.messages import Clock, GripperState, JointState, RangeState
from services.perception.config import Config
from services.perception.percept import Inputs, PerceptionCore
from tests.perception.scenes import CEILING, HEAD, World


def clock(k: int = 0) -> Clock:
    return Clock(tick=k, sim_time=float(k), wall_time=0.0, mode="lockstep", tick_period=1.0)


def joints(q: dict[str, float] | None = None, qd: dict[str, float] | None = None,
           effort: dict[str, float] | None = None, k: int = 0) -> JointState:
    names = sorted(set(q or {}) | set(qd or {}) | set(effort or {})) or ["right_s0"]
    return JointState(
        tick=k, stamp=float(k), names=names,
        position=[(q or {}).get(n, 0.0) for n in names],
        velocity=[(qd or {}).get(n, 0.0) for n in names],
        effort=[(effort or {}).get(n, 0.0) for n in names],
    )


def gripper(holding: bool, k: int = 0, side: str = "right") -> GripperState:
    return GripperState(tick=k, stamp=float(k), side=side, holding=holding,
                        opening=0.2 if holding else 1.0, force=5.0 if holding else 0.0)


def range_state(d: float = 0.3, between: bool = False, k: int = 0) -> RangeState:
    return RangeState(tick=k, stamp=float(k), side="right", distance=d, max_range=0.4,
                      object_between_pads=between)


def perceive(world: World, level: float = 0.8, core: PerceptionCore | None = None, k: int = 0,
             head: bool = True, **kw):
    """Render the world's cameras and run one perception step."""
    core = core or PerceptionCore(Config())
    img, info = world.render(CEILING, level, k)
    inp = Inputs(clock=clock(k), ceiling=img, ceiling_info=info, **kw)
    if head:
        inp.head, inp.head_info = world.render(HEAD, level, k)
    return core.step(inp), core
