"""The scenario file: the objects on the table, the light, the humans and the timeline.

A scenario is YAML under ``experiments/scenarios/``; :func:`load_scenario` validates it
into these Structs and every error names the file and the field
(e.g. ``bootstrap.yaml: $.objects[2].size: Expected array of length 3``).
Positions are metres in the robot ``base`` frame; ``z`` of an object is chosen by the
world (it rests on the table top).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import msgspec

from motive import config as cfgmod

ObjectClass = Literal[
    "green_brick", "orange_brick", "button", "box", "storage_area", "assembly_area", "basket"
]

# RGB 0-255 of each class (docs/contract.md "The experiment world"); perception relies on it.
PALETTE: dict[str, tuple[int, int, int]] = {
    "green_brick": (30, 160, 60),
    "orange_brick": (240, 130, 20),
    "button": (230, 220, 40),
    "box": (120, 60, 160),
    "storage_area": (200, 30, 30),
    "assembly_area": (40, 80, 200),
    "basket": (130, 90, 50),
    "table": (190, 190, 185),
}


class _S(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    pass


class Range(_S, kw_only=True):
    """A value drawn uniformly in [min, max] from the scenario's seeded generator."""

    min: float
    max: float


class ObjectSpec(_S, kw_only=True):
    name: str  # unique name (appears in sim/truth)
    cls: ObjectClass
    xy: list[float]  # nominal centre on the table, m in base frame
    jitter: float = 0.0  # m, uniform +-jitter on x and y at each reset (seeded)
    yaw_jitter: float = 0.0  # rad, uniform +-yaw_jitter
    size: list[float] | None = None  # m [x, y, z]; None: the class default
    mass: float | None = None  # kg; None: the class default
    friction: float = 0.8  # lateral friction coefficient
    graspable: bool = True  # False: the gripper never forms a grasp on it


class LightSpec(_S, kw_only=True):
    initial: float = 1.0  # level at reset, [0, 1]
    decay_per_tick: float = 0.015  # subtracted each tick (linear decay to 0)
    restore_level: float = 1.0  # level set by the lamp (button press or helper)
    dark_threshold: float = 0.3  # below this the helper turns the light on when asked
    press_force: float = 3.0  # N, normal force of a robot link on the button that presses it
    press_cooldown: float = 2.0  # s robot time before the button can switch again


class SupplySpec(_S, kw_only=True):
    """Keeps loose bricks on the table until the bricks run out."""

    enabled: bool = False
    region_center: list[float] = msgspec.field(default_factory=lambda: [0.62, -0.04])
    region_size: list[float] = msgspec.field(default_factory=lambda: [0.12, 0.12])
    keep: dict[str, int] = msgspec.field(default_factory=lambda: {"green_brick": 1, "orange_brick": 1})
    refill_delay_ticks: int = 2  # ticks after a brick left the supply region
    max_bricks: int = 24  # bricks of each colour that can exist at once
    helper_refill: int = 2  # pairs of bricks the helper brings when asked
    # what the bricks_run_out event does: "stop" only stops the supply (loose bricks stay and
    # can be used); "clear" also takes away every loose brick not in the gripper (the stock is
    # used up: nothing is left to assemble until the helper brings more; a brick left in the
    # assembly area would otherwise wait for its pair forever)
    run_out: Literal["stop", "clear"] = "clear"


class OperatorSpec(_S, kw_only=True):
    role: Literal["verifier", "collector"]
    arrive: Range  # tick of arrival (drawn once per reset)
    max_stay: int = 120  # ticks; leaves unsatisfied after this
    leave_after_thumbs: int = 3  # ticks the thumbs-up is shown before leaving
    basket_target: int = 5  # collector: pieces in the basket that satisfy it
    min_shown: int = 1  # verifier: pieces to see when none are stored on arrival


class HelperSpec(_S, kw_only=True):
    delay_ticks: int = 3  # ticks from the help request to the helper's arrival
    stay_ticks: int = 4  # ticks in view


class Event(_S, kw_only=True):
    at: Range  # tick
    kind: Literal["remove_button", "bricks_run_out", "light_off"]


class Scenario(_S, kw_only=True):
    name: str
    description: str = ""
    objects: list[ObjectSpec]
    light: LightSpec = msgspec.field(default_factory=LightSpec)
    supply: SupplySpec = msgspec.field(default_factory=SupplySpec)
    operators: list[OperatorSpec] = msgspec.field(default_factory=list)
    helper: HelperSpec = msgspec.field(default_factory=HelperSpec)
    events: list[Event] = msgspec.field(default_factory=list)
    basket_xy: list[float] = msgspec.field(default_factory=lambda: [0.68, 0.16])  # where the collector puts it


class ScenarioError(cfgmod.ConfigError):
    pass


def _check(sc: Scenario, source: str) -> None:
    names = set()
    for i, o in enumerate(sc.objects):
        where = f"$.objects[{i}]"
        if o.name in names:
            raise ScenarioError(source, f"{where}.name", f"duplicate object name {o.name!r}")
        names.add(o.name)
        if len(o.xy) != 2:
            raise ScenarioError(source, f"{where}.xy", f"expected [x, y], got {o.xy}")
        if o.size is not None and (len(o.size) != 3 or min(o.size) <= 0):
            raise ScenarioError(source, f"{where}.size", f"expected 3 positive lengths, got {o.size}")
        if o.mass is not None and o.mass <= 0:
            raise ScenarioError(source, f"{where}.mass", f"must be > 0, got {o.mass}")
    for i, op in enumerate(sc.operators):
        if op.arrive.min > op.arrive.max:
            raise ScenarioError(source, f"$.operators[{i}].arrive", "min > max")
    for i, ev in enumerate(sc.events):
        if ev.at.min > ev.at.max:
            raise ScenarioError(source, f"$.events[{i}].at", "min > max")
    if not 0 <= sc.light.initial <= 1:
        raise ScenarioError(source, "$.light.initial", "must be in [0, 1]")
    for key in sc.supply.keep:
        if key not in ("green_brick", "orange_brick"):
            raise ScenarioError(source, f"$.supply.keep.{key}", "only green_brick and orange_brick")
    if sum(1 for o in sc.objects if o.cls == "button") > 1:
        raise ScenarioError(source, "$.objects", "at most one button")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; ScenarioError names the file and field."""
    path = Path(path)
    data = cfgmod.read_file(path)
    try:
        sc = cfgmod.convert(data, Scenario, path.name)
    except cfgmod.ConfigError as exc:
        raise ScenarioError(exc.source, exc.field, exc.reason) from None
    _check(sc, path.name)
    return sc


def scenario_path(name_or_path: str) -> Path:
    """``bootstrap`` -> experiments/scenarios/bootstrap.yaml; a path is returned as is."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml", ".json", ".toml") or p.exists():
        return p
    return Path(__file__).resolve().parents[2] / "experiments" / "scenarios" / f"{name_or_path}.yaml"
