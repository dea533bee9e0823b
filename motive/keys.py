"""Every key of the Motive key space, in one place.

A :class:`KeyDef` names a key relative to ``<ns>/<robot>/``, the schema of its
payload (and of its reply, for queries), its QoS and who publishes it. Code binds a
KeyDef to a deployment with :meth:`KeySpace.key`; no module outside this one
writes key strings. docs/contract.md is the prose of this table.
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from enum import Enum

from motive.messages import (
    CameraInfo,
    Clock,
    ClockAck,
    GripperCommand,
    GripperState,
    Image,
    JointCommand,
    JointState,
    Message,
    MotivationEvent,
    MotivationState,
    NoveltyReply,
    NoveltyRequest,
    Percept,
    PolicyStatus,
    RangeState,
    SayCommand,
    SimEvent,
    SimResetReply,
    SimResetRequest,
    SimTruth,
    WorldModelError,
)


class QoS(Enum):
    """Delivery class of a key."""

    LATEST = "latest"  # best effort, congestion drops old samples; readers want the newest
    RELIABLE = "reliable"  # reliable, publisher blocks on congestion; nothing may be lost
    QUERY = "query"  # request/reply (queryable)
    LIVELINESS = "liveliness"  # a Zenoh liveliness token


class Side(Enum):
    """Which part of the system publishes (or serves) a key."""

    ROBOT = "robot"  # sim_baxter, baxter_bridge or a replay
    COGNITIVE = "cognitive"  # perception, motivation, policies, ltm
    SIM = "sim"  # simulator only: never read by the cognitive side
    ANY = "any"


@dataclass(frozen=True)
class KeyDef:
    """A key of the contract. ``template`` may hold ``{param}`` placeholders."""

    template: str
    schema: type[Message] | None
    qos: QoS
    side: Side
    doc: str
    reply: type[Message] | None = None  # reply schema of a query key
    rate_hz: float = 0.0  # nominal rate in robot-time Hz (0: event-driven)

    @property
    def params(self) -> tuple[str, ...]:
        return tuple(f for _, f, _, _ in string.Formatter().parse(self.template) if f)

    def relative(self, **params: str) -> str:
        """The key under ``<ns>/<robot>/`` with params filled (``*`` allowed for subscriptions)."""
        missing = set(self.params) - set(params)
        extra = set(params) - set(self.params)
        if missing or extra:
            raise KeyError(
                f"key '{self.template}' takes params {sorted(self.params)}; "
                f"missing {sorted(missing)}, unexpected {sorted(extra)}"
            )
        for name, value in params.items():
            if not value or "/" in value or value in ("**",) or ("*" in value and value != "*"):
                raise ValueError(f"key '{self.template}': bad value {value!r} for param '{name}'")
        return self.template.format(**params)


# --- robot side -------------------------------------------------------------
CLOCK = KeyDef("clock", Clock, QoS.RELIABLE, Side.ROBOT, "the robot side's tick", rate_hz=1.0)
CLOCK_ACK = KeyDef(
    "clock/ack/{service}", ClockAck, QoS.RELIABLE, Side.COGNITIVE,
    "lockstep acknowledgement of a tick by a service",
)
JOINTS = KeyDef(
    "sensors/joints", JointState, QoS.LATEST, Side.ROBOT, "all joint states", rate_hz=10.0
)
GRIPPER = KeyDef(
    "sensors/gripper/{side}", GripperState, QoS.LATEST, Side.ROBOT, "gripper state", rate_hz=10.0
)
RANGE = KeyDef(
    "sensors/range/{side}", RangeState, QoS.LATEST, Side.ROBOT, "hand range sensor", rate_hz=10.0
)
CAMERA_IMAGE = KeyDef(
    "sensors/camera/{camera}/image", Image, QoS.LATEST, Side.ROBOT, "camera frame", rate_hz=1.0
)
CAMERA_INFO = KeyDef(
    "sensors/camera/{camera}/info", CameraInfo, QoS.LATEST, Side.ROBOT,
    "camera intrinsics and pose", rate_hz=1.0,
)
CMD_JOINTS = KeyDef(
    "cmd/joints/{limb}", JointCommand, QoS.RELIABLE, Side.COGNITIVE, "joint targets for a limb"
)
CMD_GRIPPER = KeyDef(
    "cmd/gripper/{side}", GripperCommand, QoS.RELIABLE, Side.COGNITIVE, "gripper command"
)
CMD_SAY = KeyDef("cmd/say", SayCommand, QoS.RELIABLE, Side.COGNITIVE, "speech and help requests")

# --- cognitive side ---------------------------------------------------------
PERCEPT = KeyDef("percept", Percept, QoS.RELIABLE, Side.COGNITIVE, "the percept of a tick", rate_hz=1.0)
MOTIVATION_STATE = KeyDef(
    "motivation/state", MotivationState, QoS.RELIABLE, Side.COGNITIVE,
    "drives, goal activations and the selected goal", rate_hz=1.0,
)
MOTIVATION_EVENTS = KeyDef(
    "motivation/events", MotivationEvent, QoS.RELIABLE, Side.COGNITIVE, "motivational events"
)
MOTIVATION_NOVELTY = KeyDef(
    "motivation/novelty", NoveltyRequest, QoS.QUERY, Side.COGNITIVE,
    "score candidate states against the novelty trajectory buffer", reply=NoveltyReply,
)
POLICIES_STATUS = KeyDef(
    "policies/status", PolicyStatus, QoS.RELIABLE, Side.COGNITIVE, "the executive's status"
)
WORLD_MODEL = KeyDef(
    "policies/world_model", WorldModelError, QoS.RELIABLE, Side.COGNITIVE,
    "world-model prediction error of the last action",
)
HEALTH = KeyDef("health/{service}", None, QoS.LIVELINESS, Side.ANY, "liveliness token of a service")

# --- simulator only ---------------------------------------------------------
SIM_TRUTH = KeyDef("sim/truth", SimTruth, QoS.RELIABLE, Side.SIM, "ground truth", rate_hz=1.0)
SIM_EVENTS = KeyDef("sim/events", SimEvent, QoS.RELIABLE, Side.SIM, "scenario events")
SIM_RESET = KeyDef(
    "sim/reset", SimResetRequest, QoS.QUERY, Side.SIM, "reset the world", reply=SimResetReply
)

# --- long-term memory (docs/contract.md section 7) ----------------------------
from motive.messages import ltm as _ltm  # noqa: E402

LTM_GRAPH = KeyDef(
    "ltm/graph", _ltm.LtmGraphRequest, QoS.QUERY, Side.COGNITIVE,
    "read the drive-goal graph with all goals and policies", reply=_ltm.LtmGraph,
)
LTM_GOAL = KeyDef(
    "ltm/goal", _ltm.LtmGetRequest, QoS.QUERY, Side.COGNITIVE,
    "read one goal with its edges and contexts", reply=_ltm.LtmGoalDetail,
)
LTM_GOALS = KeyDef(
    "ltm/goals", _ltm.LtmListRequest, QoS.QUERY, Side.COGNITIVE, "list goals", reply=_ltm.LtmGoalList
)
LTM_POLICIES = KeyDef(
    "ltm/policies", _ltm.LtmListRequest, QoS.QUERY, Side.COGNITIVE, "list policies",
    reply=_ltm.LtmPolicyList,
)
LTM_MODELS = KeyDef(
    "ltm/models", _ltm.LtmListRequest, QoS.QUERY, Side.COGNITIVE,
    "list utility and world models (without weights)", reply=_ltm.LtmModelList,
)
LTM_MODEL = KeyDef(
    "ltm/model", _ltm.LtmGetRequest, QoS.QUERY, Side.COGNITIVE, "read one model with its weights",
    reply=_ltm.LtmModelReply,
)
LTM_CONTEXTS = KeyDef(
    "ltm/contexts", _ltm.LtmListRequest, QoS.QUERY, Side.COGNITIVE,
    "policy success/failure counts per goal and context", reply=_ltm.LtmContextList,
)
LTM_WRITE = KeyDef(
    "ltm/write", _ltm.LtmWrite, QoS.QUERY, Side.COGNITIVE,
    "transactional knowledge write; replied after commit", reply=_ltm.LtmWriteReply,
)
LTM_CHANGES = KeyDef(
    "ltm/changes", _ltm.LtmChange, QoS.RELIABLE, Side.COGNITIVE, "committed knowledge changes"
)
LTM_CHANGES_SINCE = KeyDef(
    "ltm/changes/since", _ltm.LtmChangesRequest, QoS.QUERY, Side.COGNITIVE,
    "committed changes after a sequence number (catch-up)", reply=_ltm.LtmChangeList,
)
LTM_EPISODES = KeyDef(
    "ltm/episodes", _ltm.LtmEpisodeBatch, QoS.QUERY, Side.COGNITIVE,
    "append a batch of episodes to the log", reply=_ltm.LtmEpisodeAck,
)
LTM_EPISODES_READ = KeyDef(
    "ltm/episodes/read", _ltm.LtmEpisodesRequest, QoS.QUERY, Side.COGNITIVE,
    "read the episode log", reply=_ltm.LtmEpisodeList,
)
LTM_STATS = KeyDef(
    "ltm/stats", _ltm.LtmStatsRequest, QoS.QUERY, Side.COGNITIVE,
    "counts, sequence number and rejected writes of the memory", reply=_ltm.LtmStats,
)

ALL_KEYS: tuple[KeyDef, ...] = tuple(v for v in dict(globals()).values() if isinstance(v, KeyDef))
ROBOT_SIDE_KEYS: tuple[KeyDef, ...] = tuple(k for k in ALL_KEYS if k.side is Side.ROBOT)


@dataclass(frozen=True)
class KeySpace:
    """A deployment's key prefix ``<ns>/<robot>``."""

    ns: str
    robot: str

    def __post_init__(self) -> None:
        for name, value in (("ns", self.ns), ("robot", self.robot)):
            if not value or any(c in value for c in "*$?#/ "):
                raise ValueError(f"bad {name} {value!r}: one non-empty key chunk, no wildcards")

    @property
    def prefix(self) -> str:
        return f"{self.ns}/{self.robot}"

    def key(self, kd: KeyDef, **params: str) -> str:
        """The absolute key (or key expression, with ``*`` params) of ``kd``."""
        return f"{self.prefix}/{kd.relative(**params)}"

    def all(self) -> str:
        """Key expression matching every key of this robot."""
        return f"{self.prefix}/**"

    def match(self, key: str) -> KeyDef | None:
        """The KeyDef a concrete key belongs to, or None."""
        if not key.startswith(self.prefix + "/"):
            return None
        rel = key[len(self.prefix) + 1 :].split("/")
        for kd in ALL_KEYS:
            parts = kd.template.split("/")
            if len(parts) == len(rel) and all(
                p.startswith("{") or p == r for p, r in zip(parts, rel, strict=True)
            ):
                return kd
        return None

    def params_of(self, kd: KeyDef, key: str) -> dict[str, str]:
        """The template params of a concrete key of ``kd``."""
        rel = key[len(self.prefix) + 1 :].split("/")
        return {
            p[1:-1]: r for p, r in zip(kd.template.split("/"), rel, strict=True) if p.startswith("{")
        }
