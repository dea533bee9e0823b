"""Simulator-only messages: ground truth and scenario events (for observers and tests only)."""

from __future__ import annotations

from motive.messages.base import Message


class TruthObject(Message):
    SCHEMA = "motive/TruthObject"
    name: str
    cls: str
    position: list[float]  # m, base frame
    orientation: list[float]  # quaternion xyzw
    size: list[float]


class SimTruth(Message):
    """Ground truth published by the simulator each tick."""

    SCHEMA = "motive/SimTruth"
    tick: int
    sim_time: float
    light_level: float  # [0, 1]
    objects: list[TruthObject]
    assembled: int  # assembled pieces (orange on green) anywhere
    stored: int  # assembled pieces in the storage area
    verified: int  # pieces verified by the verification operator
    in_basket: int
    humans_present: list[str]  # roles in view of the head camera
    thumbs_up: list[str]  # roles showing a thumbs-up
    button_present: bool
    bricks_on_table: int
    holding: dict[str, str] = {}  # side -> object name held


class SimEvent(Message):
    SCHEMA = "motive/SimEvent"
    tick: int
    kind: str  # light_on, operator_arrived, operator_left, button_removed, bricks_ran_out, bricks_refilled, ...
    detail: dict[str, str | float] = {}


class SimResetRequest(Message):
    SCHEMA = "motive/SimResetRequest"
    seed: int = -1  # -1: keep the configured seed


class SimResetReply(Message):
    SCHEMA = "motive/SimResetReply"
    ok: bool
    seed: int
