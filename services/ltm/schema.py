"""The SQLite schema of the long-term memory and its migrations.

``MIGRATIONS[i]`` takes a database from version ``i`` to ``i + 1``; :func:`migrate` applies
the missing ones, each in its own transaction together with the new version number, so a
crash mid-migration leaves the previous version intact.
"""

from __future__ import annotations

import sqlite3

# Knowledge items are stored as the MessagePack of their wire message (``data``), next to
# the columns that are looked up or constrained.
_V1 = """
CREATE TABLE drives (
    name TEXT PRIMARY KEY,
    data BLOB NOT NULL
);
CREATE TABLE goals (
    id TEXT PRIMARY KEY,
    origin TEXT NOT NULL,
    retired INTEGER NOT NULL DEFAULT 0,
    data BLOB NOT NULL
);
CREATE TABLE policies (
    id TEXT PRIMARY KEY,
    data BLOB NOT NULL
);
CREATE TABLE edges (
    src TEXT NOT NULL,
    dst TEXT NOT NULL REFERENCES goals(id),
    src_kind TEXT NOT NULL CHECK (src_kind IN ('drive', 'goal')),
    data BLOB NOT NULL,
    PRIMARY KEY (src, dst)
);
CREATE INDEX edges_dst ON edges(dst);
CREATE TABLE models (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    goal TEXT NOT NULL DEFAULT '',
    policy TEXT NOT NULL DEFAULT '',
    info BLOB NOT NULL,            -- the Model message without weights
    weights BLOB NOT NULL
);
CREATE TABLE contexts (
    goal TEXT NOT NULL REFERENCES goals(id),
    policy TEXT NOT NULL REFERENCES policies(id),
    context TEXT NOT NULL,
    data BLOB NOT NULL,            -- the ContextStat message
    PRIMARY KEY (goal, policy, context)
);
CREATE TABLE episodes (
    n INTEGER PRIMARY KEY,         -- append order
    tick INTEGER NOT NULL,
    data BLOB NOT NULL             -- the Episode message
);
CREATE INDEX episodes_tick ON episodes(tick);
CREATE TABLE changes (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,   -- never reused
    kind TEXT NOT NULL,
    op TEXT NOT NULL,
    id TEXT NOT NULL,
    data BLOB NOT NULL             -- the LtmChange message
);
CREATE TABLE requests (
    request_id TEXT PRIMARY KEY,   -- de-duplication of retried writes
    n INTEGER NOT NULL,            -- insertion order, for pruning
    reply BLOB NOT NULL
);
CREATE INDEX requests_n ON requests(n);
"""

MIGRATIONS: list[str] = [_V1]
SCHEMA_VERSION = len(MIGRATIONS)


def version(conn: sqlite3.Connection) -> int:
    conn.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)")
    row = conn.execute("SELECT version FROM schema_version").fetchone()
    return int(row[0]) if row else 0


def migrate(conn: sqlite3.Connection) -> int:
    """Bring the database to ``SCHEMA_VERSION``; returns the version found before."""
    found = version(conn)
    if found > SCHEMA_VERSION:
        raise RuntimeError(
            f"database schema version {found} is newer than this LTM supports ({SCHEMA_VERSION})"
        )
    for v in range(found, SCHEMA_VERSION):
        conn.execute("BEGIN IMMEDIATE")
        try:
            for stmt in MIGRATIONS[v].split(";"):
                if stmt.strip():
                    conn.execute(stmt)
            conn.execute("DELETE FROM schema_version")
            conn.execute("INSERT INTO schema_version (version) VALUES (?)", (v + 1,))
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
    return found
