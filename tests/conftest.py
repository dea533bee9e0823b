"""Shared fixtures: ``stack`` brings up a real router on a free port with a unique namespace."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from motive.testing import Stack, running_stack


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    """A running Zenoh router; start services with ``stack.start_service(...)``."""
    with running_stack(tmp_path / "stack") as s:
        yield s
