"""Long-term memory messages: the knowledge model, requests and replies of ``ltm/**``.

See docs/contract.md section 7. Knowledge items (drives, goals, policies, edges,
models, contexts) are written with :class:`LtmWrite` (a list of operations applied in
one transaction) and announced on ``ltm/changes`` as :class:`LtmChange` with a
monotonically increasing sequence number. The episode log is written in batches with
:class:`LtmEpisodeBatch`.
"""

from __future__ import annotations

from typing import Any, Literal

from motive.messages.base import Message

GoalOrigin = Literal["innate", "discovered", "virtual"]
EdgeOrigin = Literal["innate", "learned"]
Skill = Literal[
    "grasp_object",
    "put_object_in",
    "push_object",
    "show_object",
    "press_object",
    "ask_nicely",
    "explore",
    "utility_model",
]
ModelKind = Literal["utility", "world"]
ChangeKind = Literal["drive", "goal", "policy", "edge", "model", "context"]

# --- the knowledge model ----------------------------------------------------


class DriveRef(Message):
    """A drive, by reference to the designer's spec (the spec itself lives in the drives config)."""

    SCHEMA = "motive/DriveRef"
    name: str  # e.g. task, human, energy, novelty, effectance
    kind: Literal["operational", "cognitive"]
    spec_hash: str = ""  # hash of the designer's drive spec (sha256 hex, or "" if unknown)
    source: str = ""  # where the spec lives, e.g. experiments/operational/drives.yaml
    doc: str = ""


class ContextCondition(Message):
    """A context precondition of a goal: the goal is available only while ``expr`` holds."""

    SCHEMA = "motive/ContextCondition"
    expr: str  # expression over percept scalars (motive.expr), e.g. "human_present > 0.5"
    reason: str  # human-readable reason shown when the goal is inhibited


class Goal(Message):
    """A goal: a predicate (or region) over percept scalars that the robot can reach."""

    SCHEMA = "motive/Goal"
    id: str  # e.g. "G7"; one key chunk, no '/', '*', '$', '?', '#', spaces
    name: str  # e.g. assembled_piece_in_storage
    predicate: str  # expression over percept scalars (motive.expr) that holds when reached
    origin: GoalOrigin = "innate"
    contexts: list[ContextCondition] = []  # all must hold for the goal to be available
    target: dict[str, str] = {}  # hints for the executive, e.g. {object: green_brick, place: assembly_area}
    retired: bool = False  # a virtual goal that has been retired
    created_tick: int = -1  # tick at which it was discovered (-1: designer-given)
    doc: str = ""


class Policy(Message):
    """A policy the executive can run: a skill with parameters."""

    SCHEMA = "motive/Policy"
    id: str  # e.g. "push_object"; one key chunk
    name: str
    skill: Skill
    params: dict[str, Any] = {}  # skill parameters (plain data)
    model_id: str = ""  # the utility model a utility_model policy follows
    doc: str = ""


class Edge(Message):
    """An edge of the drive-goal graph: drive -> goal or goal -> sub-goal.

    Rules (checked on write): ``dst`` is a known goal; ``src`` is a known drive
    (``src_kind`` drive) or goal (``src_kind`` goal); no self-loops; goal -> goal edges
    never form a cycle.
    """

    SCHEMA = "motive/Edge"
    src: str  # drive name or goal id
    dst: str  # goal id
    src_kind: Literal["drive", "goal"]
    origin: EdgeOrigin = "innate"
    evidence: int = 0  # how many times the link was observed
    weight: float = 1.0  # propagation factor of activation along the edge


class Model(Message):
    """A utility model or world model: architecture, weights and training statistics.

    Listings (``ltm/models``) carry ``weights = b""``; ``ltm/model`` returns the weights.
    ``blob_size`` and ``blob_sha256`` are set by the LTM from the stored weights.
    """

    SCHEMA = "motive/Model"
    id: str  # e.g. "um_push"; one key chunk
    kind: ModelKind
    name: str = ""
    goal: str = ""  # goal id the model serves ("" if none)
    policy: str = ""  # policy id that uses it ("" if none)
    inputs: list[str] = []  # input variable names, in order
    outputs: list[str] = []  # output variable names, in order
    architecture: dict[str, Any] = {}  # e.g. {type: mlp, hidden: [5, 5], activation: tanh}
    weights_format: str = ""  # e.g. "torch_state_dict", "npz", "msgpack_floats"
    weights: bytes = b""
    stats: dict[str, float] = {}  # training statistics, e.g. {samples: 412, loss: 0.013}
    curve: list[float] = []  # training curve (loss per update block)
    version: int = 0  # incremented by the LTM on every put
    blob_size: int = 0  # set by the LTM
    blob_sha256: str = ""  # set by the LTM
    doc: str = ""


class ContextStat(Message):
    """How often ``policy`` reached (success) or failed to reach ``goal`` in a context."""

    SCHEMA = "motive/ContextStat"
    goal: str
    policy: str
    context: str  # canonical digest of ``conditions`` (see motive.ltm_client.context_digest)
    conditions: dict[str, float] = {}  # percept scalars that define the context ({} = any context)
    successes: int = 0
    failures: int = 0
    last_tick: int = -1


class Episode(Message):
    """One entry of the append-only episode log."""

    SCHEMA = "motive/Episode"
    tick: int
    stamp: float = 0.0  # robot time, s
    percept_digest: str = ""  # short hash of the percept scalars
    scalars: dict[str, float] = {}  # the percept scalars (optional; may be a subset)
    goal: str = ""  # selected goal
    drive: str = ""  # drive in control
    policy: str = ""
    result: str = ""  # running, success, failure, ...
    rewards: dict[str, float] = {}  # e.g. drive reductions per drive


# --- writes -------------------------------------------------------------------


class PutDrive(Message):
    SCHEMA = "motive/PutDrive"
    drive: DriveRef


class PutGoal(Message):
    """Insert or replace a goal (its predicate and contexts must parse)."""

    SCHEMA = "motive/PutGoal"
    goal: Goal


class PutPolicy(Message):
    SCHEMA = "motive/PutPolicy"
    policy: Policy


class PutEdge(Message):
    """Insert or replace an edge; with ``add_evidence`` > 0 an existing edge's evidence grows by it."""

    SCHEMA = "motive/PutEdge"
    edge: Edge
    add_evidence: int = 0


class DeleteEdge(Message):
    SCHEMA = "motive/DeleteEdge"
    src: str
    dst: str


class PutModel(Message):
    """Insert or replace a model with its weights (bounded by the LTM's ``max_blob_bytes``)."""

    SCHEMA = "motive/PutModel"
    model: Model


class RecordContext(Message):
    """Count one (or ``count``) success or failure of ``policy`` for ``goal`` in a context."""

    SCHEMA = "motive/RecordContext"
    goal: str
    policy: str
    success: bool
    conditions: dict[str, float] = {}
    count: int = 1
    tick: int = -1


WriteOp = PutDrive | PutGoal | PutPolicy | PutEdge | DeleteEdge | PutModel | RecordContext


class LtmWrite(Message):
    """Knowledge write on ``ltm/write``: every op in one transaction, all or nothing.

    ``request_id`` (client-chosen, unique) makes a retried write idempotent: a write whose
    ``request_id`` was already committed is not applied again, and gets the same reply.
    """

    SCHEMA = "motive/LtmWrite"
    ops: list[WriteOp]
    writer: str = ""  # the writing service
    request_id: str = ""  # "" disables de-duplication


class LtmWriteReply(Message):
    """Sent only after the transaction is committed (durable: synchronous=FULL)."""

    SCHEMA = "motive/LtmWriteReply"
    request_id: str
    seqs: list[int]  # change sequence number of each op, in order
    last_seq: int  # newest sequence number in the memory after this write
    duplicate: bool = False  # the request_id had been committed before; nothing was applied now


# --- the change feed ------------------------------------------------------------


class LtmChange(Message):
    """A committed knowledge change, on ``ltm/changes`` and in ``ltm/changes/since`` replies."""

    SCHEMA = "motive/LtmChange"
    seq: int  # monotonically increasing, stored in the memory; never reused
    kind: ChangeKind
    op: Literal["put", "delete"]
    id: str  # drive name, goal id, policy id, "src->dst", model id, "goal|policy|context"
    item: DriveRef | Goal | Policy | Edge | Model | ContextStat | None = None  # models without weights
    writer: str = ""
    request_id: str = ""
    stamp: float = 0.0  # wall time of the commit (UNIX s)


class LtmChangesRequest(Message):
    SCHEMA = "motive/LtmChangesRequest"
    since: int = 0  # return changes with seq > since
    limit: int = 1000  # at most this many (the LTM caps it at 10000)


class LtmChangeList(Message):
    SCHEMA = "motive/LtmChangeList"
    changes: list[LtmChange]
    last_seq: int  # newest sequence number in the memory
    more: bool = False  # more changes after the last one returned


# --- reads ----------------------------------------------------------------------


class LtmGraphRequest(Message):
    SCHEMA = "motive/LtmGraphRequest"
    include_retired: bool = False  # include retired virtual goals


class LtmGraph(Message):
    """The drive-goal graph with every goal and policy, consistent as of ``seq``."""

    SCHEMA = "motive/LtmGraph"
    seq: int
    drives: list[DriveRef]
    goals: list[Goal]
    policies: list[Policy]
    edges: list[Edge]


class LtmGetRequest(Message):
    """Read one item by id (``ltm/goal``, ``ltm/model``)."""

    SCHEMA = "motive/LtmGetRequest"
    id: str


class LtmGoalDetail(Message):
    SCHEMA = "motive/LtmGoalDetail"
    seq: int
    goal: Goal
    edges_in: list[Edge]  # drives and goals this goal is a sub-goal of
    edges_out: list[Edge]  # its sub-goals
    contexts: list[ContextStat]


class LtmListRequest(Message):
    """Filters of the list queries; "" matches everything."""

    SCHEMA = "motive/LtmListRequest"
    goal: str = ""
    policy: str = ""
    kind: str = ""  # models: utility or world
    include_retired: bool = True


class LtmGoalList(Message):
    SCHEMA = "motive/LtmGoalList"
    seq: int
    goals: list[Goal]


class LtmPolicyList(Message):
    SCHEMA = "motive/LtmPolicyList"
    seq: int
    policies: list[Policy]


class LtmModelList(Message):
    SCHEMA = "motive/LtmModelList"
    seq: int
    models: list[Model]  # weights omitted (b"")


class LtmModelReply(Message):
    SCHEMA = "motive/LtmModelReply"
    seq: int
    model: Model  # with weights


class LtmContextList(Message):
    SCHEMA = "motive/LtmContextList"
    seq: int
    contexts: list[ContextStat]


# --- episodes -------------------------------------------------------------------


class LtmEpisodeBatch(Message):
    """A batch of episodes on ``ltm/episodes``, appended in one transaction."""

    SCHEMA = "motive/LtmEpisodeBatch"
    episodes: list[Episode]
    writer: str = ""
    request_id: str = ""  # de-duplicates a retried batch


class LtmEpisodeAck(Message):
    SCHEMA = "motive/LtmEpisodeAck"
    request_id: str
    appended: int  # episodes appended by this batch (0 for a duplicate)
    total: int  # episodes in the log
    duplicate: bool = False


class LtmEpisodesRequest(Message):
    SCHEMA = "motive/LtmEpisodesRequest"
    since_tick: int = -1  # episodes with tick > since_tick
    limit: int = 1000  # at most this many, oldest first (the LTM caps it at 10000)
    last: bool = False  # the newest ``limit`` episodes instead (still oldest first)


class LtmEpisodeList(Message):
    SCHEMA = "motive/LtmEpisodeList"
    episodes: list[Episode]
    total: int


# --- stats ----------------------------------------------------------------------


class LtmStatsRequest(Message):
    SCHEMA = "motive/LtmStatsRequest"


class LtmStats(Message):
    SCHEMA = "motive/LtmStats"
    robot: str
    schema_version: int
    seq: int
    counts: dict[str, int]  # drives, goals, policies, edges, models, contexts, episodes
    rejected: dict[str, int]  # rejected writes per error code since start
    db_bytes: int
    started_at: float  # UNIX time the service started
