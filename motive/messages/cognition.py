"""Cognitive-side messages: percept, motivation state and events, policy status."""

from __future__ import annotations

from typing import Literal

from motive.messages.base import Message


class PerceivedObject(Message):
    """One blob of the ceiling camera, as perception describes it."""

    SCHEMA = "motive/PerceivedObject"
    track_id: int  # stable across frames while the object stays in view
    cls: str  # green_brick, orange_brick, assembled_piece, button, box, storage_area, assembly_area, basket
    position: list[float]  # m, base frame, centre of the visible top
    size: list[float]  # m, extent [x, y, z] (z from depth, 0 if flat)
    distance: dict[str, float]  # per gripper side: m from the gripper tip to the object
    angle: dict[str, float]  # per gripper side: rad, bearing of the object in the base xy plane
    pixels: int  # blob area in the image


class PerceivedHuman(Message):
    """A human in the head camera."""

    SCHEMA = "motive/PerceivedHuman"
    badge_id: int  # ArUco id of the identity badge, -1 if not decoded
    role: str  # from perception config (e.g. verifier, collector), "unknown" if unmapped
    thumbs_up: bool
    bearing: float  # rad, positive to the robot's left


class Percept(Message):
    """Everything the cognitive side knows of the world at ``tick``."""

    SCHEMA = "motive/Percept"
    tick: int
    stamp: float
    scalars: dict[str, float]  # the named scalars of docs/contract.md section 4
    objects: list[PerceivedObject]
    humans: list[PerceivedHuman]
    focus: int = -1  # track_id of the object in attention, -1 if none
    stale: list[str] = []  # sources older than their staleness limit (e.g. "ceiling", "joints")


class DriveState(Message):
    SCHEMA = "motive/DriveState"
    name: str
    kind: Literal["operational", "cognitive"]
    raw: float  # D_j in [0, 1]
    coefficient: float  # c_j
    weighted: float  # c_j * D_j
    satiated: bool = False


class GoalActivation(Message):
    SCHEMA = "motive/GoalActivation"
    goal_id: str
    activation: float
    available: bool
    inhibited_reason: str = ""  # why the context does not hold, "" when available
    drive: str = ""  # the drive this activation comes from


class MotivationState(Message):
    """The motivational system after evaluating ``Percept(tick)``."""

    SCHEMA = "motive/MotivationState"
    tick: int
    drives: list[DriveState]
    goals: list[GoalActivation]
    selected_goal: str  # "" if none
    selected_drive: str
    reason: str
    achieved: list[str] = []  # goals whose predicate holds in this percept
    # the LTM's change seq once motivation's writes up to this tick are committed (0: no LTM);
    # a reader that acts on this state with LTM knowledge first follows the changes up to it
    ltm_seq: int = 0


class MotivationEvent(Message):
    SCHEMA = "motive/MotivationEvent"
    tick: int
    kind: Literal[
        "goal_achieved",
        "drive_reduced",
        "edge_learned",
        "goal_learned",
        "virtual_goal_created",
        "virtual_goal_retired",
    ]
    goal_id: str = ""
    drive: str = ""
    detail: dict[str, str | float] = {}


class PolicyStatus(Message):
    """What the executive is doing."""

    SCHEMA = "motive/PolicyStatus"
    tick: int
    policy: str  # "" when idle
    goal_id: str
    phase: str  # skill-defined phase name (approach, descend, close, lift, ...)
    result: Literal["running", "success", "failure", "aborted", "idle"]
    reason: str = ""
    progress: float = 0.0  # 0..1


class WorldModelError(Message):
    """The executive's world-model prediction for the last action, and its error."""

    SCHEMA = "motive/WorldModelError"
    tick: int
    model_id: str
    error: float  # normalized prediction error e >= 0
    variables: list[str]
    predicted: list[float]
    actual: list[float]


class NoveltyRequest(Message):
    """Candidate states (same variables, same order) to score against the trajectory buffer."""

    SCHEMA = "motive/NoveltyRequest"
    variables: list[str]
    candidates: list[list[float]]


class NoveltyReply(Message):
    SCHEMA = "motive/NoveltyReply"
    novelty: list[float]  # Nov_k in [0, 1], one per candidate


class ErrorReply(Message):
    """Error answer to any query: what failed and why."""

    SCHEMA = "motive/ErrorReply"
    code: str  # short machine-readable reason, e.g. "bad_schema", "unknown_goal"
    message: str
