"""Memory files: the designer's seed file, and export/import of a whole memory.

A memory file is YAML (or JSON) with the lists ``drives``, ``goals``, ``policies``,
``models``, ``edges`` and ``contexts``; each item has the fields of its wire message
(docs/contract.md section 7). A designer file may leave out an edge's ``src_kind`` (a
known drive name means ``drive``, else ``goal``) and a context's ``context`` digest.

An export is a folder::

    memory.yaml        every knowledge item (models without weights, with weights_file)
    models/<id>.bin    the weights of each model
    episodes.jsonl     the episode log, one JSON object per line, in append order

Importing an export into an empty memory gives an identical memory
(:func:`snapshot` of both is equal): same items, counts, versions, weights, episodes.
Sequence numbers of the change feed are not part of the memory; the import is recorded
as new changes.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any

import msgspec
import yaml

from motive.config import ConfigError, read_file
from motive.messages import DecodeError, decode, from_builtins, to_builtins
from motive.messages.ltm import (
    ContextStat,
    DriveRef,
    Edge,
    Episode,
    Goal,
    Model,
    Policy,
    PutDrive,
    PutEdge,
    PutGoal,
    PutModel,
    PutPolicy,
)
from services.ltm.store import LtmStore

FORMAT = "motive-ltm"
FORMAT_VERSION = 1
SECTIONS = ("drives", "goals", "models", "policies", "edges", "contexts")  # load order


def _plain(obj: Any) -> Any:
    """Wire message as plain data without the ``schema``/``v`` header fields."""
    if isinstance(obj, msgspec.Struct):
        obj = to_builtins(obj)
    if isinstance(obj, dict):
        return {
            k: _plain(v) for k, v in obj.items() if not (k == "schema" or (k == "v" and "schema" in obj))
        }
    if isinstance(obj, list):
        return [_plain(v) for v in obj]
    return obj


def _item(data: Any, tp: type, where: str) -> Any:
    try:
        return from_builtins(data, tp, where)
    except DecodeError as exc:
        raise ConfigError(where, exc.field, exc.reason) from None


def load_ops(path: str | Path) -> tuple[list[Any], list[Episode]]:
    """Parse a memory file into restore ops (in dependency order) and episodes."""
    path = Path(path)
    if path.is_dir():
        path = path / "memory.yaml"
    data = read_file(path)
    src = str(path)
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        raise ConfigError(src, "$.format", f"expected {FORMAT!r}, got {fmt!r}")
    if int(data.get("version", FORMAT_VERSION)) > FORMAT_VERSION:
        raise ConfigError(src, "$.version", f"newer than supported {FORMAT_VERSION}")
    unknown = set(data) - set(SECTIONS) - {"format", "version", "robot", "exported_at", "last_seq",
                                           "schema_version", "episodes_file", "doc"}
    if unknown:
        raise ConfigError(src, "$", f"unknown sections {sorted(unknown)}; expected {list(SECTIONS)}")
    for sec in SECTIONS:
        if not isinstance(data.get(sec) or [], list):
            raise ConfigError(src, f"$.{sec}", "must be a list")
    drive_names = {d.get("name") for d in data.get("drives") or [] if isinstance(d, dict)}
    ops: list[Any] = []
    for i, d in enumerate(data.get("drives") or []):
        ops.append(PutDrive(drive=_item(d, DriveRef, f"{src}: drives[{i}]")))
    for i, g in enumerate(data.get("goals") or []):
        ops.append(PutGoal(goal=_item(g, Goal, f"{src}: goals[{i}]")))
    for i, m in enumerate(data.get("models") or []):
        m = dict(m)
        wfile = m.pop("weights_file", "")
        m.pop("blob_size", None)
        sha = m.pop("blob_sha256", "")
        model = _item(m, Model, f"{src}: models[{i}]")
        if wfile:
            try:
                weights = (path.parent / wfile).read_bytes()
            except OSError as exc:
                raise ConfigError(src, f"$.models[{i}].weights_file", str(exc)) from None
            model = msgspec.structs.replace(model, weights=weights)
            if sha and hashlib.sha256(weights).hexdigest() != sha:
                raise ConfigError(src, f"$.models[{i}].weights_file", f"{wfile}: sha256 mismatch")
        ops.append(PutModel(model=model))
    for i, p in enumerate(data.get("policies") or []):
        ops.append(PutPolicy(policy=_item(p, Policy, f"{src}: policies[{i}]")))
    for i, e in enumerate(data.get("edges") or []):
        e = dict(e)
        e.setdefault("src_kind", "drive" if e.get("src") in drive_names else "goal")
        ops.append(PutEdge(edge=_item(e, Edge, f"{src}: edges[{i}]")))
    for i, c in enumerate(data.get("contexts") or []):
        c = dict(c)
        c.setdefault("context", "")
        ops.append(_item(c, ContextStat, f"{src}: contexts[{i}]"))
    episodes: list[Episode] = []
    ep_file = data.get("episodes_file", "")
    if ep_file:
        with open(path.parent / ep_file) as fh:
            for n, line in enumerate(fh):
                if line.strip():
                    episodes.append(_item(json.loads(line), Episode, f"{ep_file}:{n + 1}"))
    return ops, episodes


def seed(store: LtmStore, path: str | Path, writer: str = "seed") -> list[int]:
    """Load a designer file (or an export) into ``store`` in one transaction."""
    ops, episodes = load_ops(path)
    if not ops:
        raise ConfigError(str(path), "$", "no knowledge items")
    seqs, _, _ = store.write(ops, writer=writer, restore=True)
    if episodes:
        for i in range(0, len(episodes), store.max_episode_batch):
            store.append_episodes(episodes[i : i + store.max_episode_batch])
    return seqs


import_memory = seed


def snapshot(store: LtmStore) -> dict[str, Any]:
    """The whole memory as canonical plain data (models with weights, every episode)."""
    _, drives, goals, policies, edges = store.graph(include_retired=True)
    _, models = store.models()
    _, contexts = store.contexts()
    full_models = [_plain(store.model(m.id)[1]) for m in models]
    episodes: list[Any] = []
    since_n = 0
    while True:  # page by append order
        rows = store._conn.execute(  # noqa: SLF001 - same package
            "SELECT n, data FROM episodes WHERE n > ? ORDER BY n LIMIT 10000", (since_n,)
        ).fetchall()
        if not rows:
            break
        episodes += [_plain(decode(r[1], Episode)) for r in rows]
        since_n = rows[-1][0]
    return {
        "drives": _plain(drives),
        "goals": _plain(goals),
        "models": full_models,
        "policies": _plain(policies),
        "edges": _plain(edges),
        "contexts": _plain(contexts),
        "episodes": episodes,
    }


def export_memory(store: LtmStore, out_dir: str | Path, robot: str = "") -> Path:
    """Write the whole memory to ``out_dir`` (created); returns the memory.yaml path."""
    out = Path(out_dir)
    (out / "models").mkdir(parents=True, exist_ok=True)
    snap = snapshot(store)
    models = []
    for m in snap["models"]:
        weights = m.pop("weights")
        wfile = f"models/{m['id']}.bin"
        (out / wfile).write_bytes(weights)
        m["weights_file"] = wfile
        models.append(m)
    with open(out / "episodes.jsonl", "w") as fh:
        for ep in snap["episodes"]:
            fh.write(json.dumps(ep, sort_keys=True) + "\n")
    doc = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "robot": robot,
        "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "last_seq": store.last_seq(),
        "drives": snap["drives"],
        "goals": snap["goals"],
        "models": models,
        "policies": snap["policies"],
        "edges": snap["edges"],
        "contexts": snap["contexts"],
        "episodes_file": "episodes.jsonl",
    }
    path = out / "memory.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(
        "# Motive long-term memory export (docs/contract.md section 7). Import with\n"
        "#   python -m services.ltm.tool import --db NEW.sqlite " + str(out) + "\n"
        + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=100)
    )
    tmp.replace(path)
    return path
