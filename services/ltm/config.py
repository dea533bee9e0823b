"""LTM configuration. Every default here is the embedded default of the service."""

from __future__ import annotations

from typing import Literal

import msgspec


class LtmConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """How the long-term memory stores and serves knowledge."""

    # SQLite file of one robot; {ns} and {robot} are filled in; relative to the repository root
    db_path: str = "runs/ltm/{ns}/{robot}.sqlite"
    # robots served by this process ([] = the bus's robot only); one database per robot
    robots: list[str] = msgspec.field(default_factory=list)
    # designer file loaded into an empty memory, e.g. experiments/operational/ltm.yaml ("" = none)
    seed: str = ""
    # an export folder (services.ltm.tool export) loaded into an empty memory; wins over seed
    import_dir: str = ""
    # largest model weights blob accepted, bytes (bigger: blob_too_large)
    max_blob_bytes: int = 8 * 1024 * 1024
    # most episodes in one ltm/episodes batch
    max_episode_batch: int = 10_000
    # SQLite synchronous level of episode batches (knowledge writes are always FULL)
    episode_sync: Literal["OFF", "NORMAL", "FULL"] = "NORMAL"
    # percept names allowed in goal predicates and contexts ([] = any name that parses)
    allowed_names: list[str] = msgspec.field(default_factory=list)
    # request ids remembered for de-duplication of retried writes
    keep_requests: int = 100_000
    # s between stats lines in the log (0 = never)
    log_stats_s: float = 300.0
