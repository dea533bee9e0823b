"""Helpers of the recorder tests: run motive CLI commands against the test stack, read MCAP."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader

from motive.testing import Stack

MOTIVE = [sys.executable, "-m", "motive.cli.main"]


def start_record(stack: Stack, name: str, out: Path, *keys: str) -> None:
    """``motive record`` as a stack process; returns once its subscription is live."""
    stack.start(name, [*MOTIVE, "record", "-o", str(out), "--name", name, *keys])
    stack.wait_alive([name])


def run_motive(stack: Stack, *args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*MOTIVE, *args], env=stack.env, capture_output=True, text=True, timeout=timeout,
        cwd=str(stack.workdir),
    )


def wire_messages(path: Path, validate: bool = True) -> list[tuple[str, bytes, int]]:
    """(key, payload, log_time) of every MessagePack channel message, in log-time order."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=validate)
        for _s, ch, msg in reader.iter_messages(log_time_order=True):
            if ch.message_encoding == "msgpack":
                out.append((ch.metadata["key"], msg.data, msg.log_time))
    return out
