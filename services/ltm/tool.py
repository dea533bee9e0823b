"""Offline tools on an LTM database: ``python -m services.ltm.tool export|import|seed|show``.

Safe while the service runs (SQLite WAL: a reader sees a consistent snapshot); ``import``
and ``seed`` refuse a non-empty memory.

    python -m services.ltm.tool export --db runs/ltm/motive/baxter.sqlite runs/export1
    python -m services.ltm.tool import --db runs/ltm/motive/baxter2.sqlite runs/export1
    python -m services.ltm.tool seed   --db new.sqlite experiments/operational/ltm.yaml
    python -m services.ltm.tool show   --db new.sqlite
"""

from __future__ import annotations

import argparse
import sys

from motive.config import ConfigError
from services.ltm import memory_io
from services.ltm.store import LtmStore, StoreError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.ltm.tool", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name, helptext in (
        ("export", "write the whole memory to a folder"),
        ("import", "load an export folder into an empty memory"),
        ("seed", "load a designer file into an empty memory"),
        ("show", "print counts and the drive-goal graph"),
    ):
        sp = sub.add_parser(name, help=helptext)
        sp.add_argument("--db", required=True, help="SQLite file of the memory")
        if name != "show":
            sp.add_argument("path", help="folder (export/import) or memory file (seed)")
        if name == "export":
            sp.add_argument("--robot", default="", help="robot id recorded in the export")
    args = p.parse_args(argv)
    store = LtmStore(args.db)
    try:
        if args.cmd == "export":
            out = memory_io.export_memory(store, args.path, robot=args.robot)
            print(f"exported {store.counts()} to {out}")
        elif args.cmd in ("import", "seed"):
            if not store.is_empty():
                print(f"{args.db}: memory is not empty ({store.counts()}); refusing", file=sys.stderr)
                return 1
            seqs = memory_io.seed(store, args.path, writer=args.cmd)
            print(f"loaded {len(seqs)} items: {store.counts()}")
        else:
            seq, drives, goals, policies, edges = store.graph(include_retired=True)
            print(f"seq {seq}; {store.counts()}")
            for g in goals:
                print(f"  {g.id:4} {g.name:34} [{g.origin}{', retired' if g.retired else ''}] {g.predicate}")
            for e in edges:
                print(f"  {e.src} -> {e.dst} ({e.origin}, evidence {e.evidence})")
    except (ConfigError, StoreError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        store.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
