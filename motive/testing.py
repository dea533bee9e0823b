"""Test harness: a real Zenoh router and real service processes on free ports.

Used by the pytest fixtures in ``tests/conftest.py``; also usable from benchmarks.
Every stack gets its own namespace and port, so tests can run side by side.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from motive.bus import Bus, BusConfig

REPO = Path(__file__).resolve().parent.parent


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        return self.popen.poll() is None


@dataclass
class Stack:
    """A running router plus service processes, all under one namespace."""

    endpoint: str
    ns: str
    robot: str
    workdir: Path
    procs: dict[str, Proc] = field(default_factory=dict)

    @property
    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env.update(
            MOTIVE_CONNECT=self.endpoint,
            MOTIVE_NS=self.ns,
            MOTIVE_ROBOT=self.robot,
            PYTHONUNBUFFERED="1",
        )
        env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
        return env

    def bus_config(self) -> BusConfig:
        return BusConfig(connect=[self.endpoint], ns=self.ns, robot=self.robot)

    def bus(self, service: str = "test") -> Bus:
        """A client bus of the test itself (use in a ``with`` block)."""
        return Bus(self.bus_config(), service)

    def start(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> Proc:
        """Start ``argv`` (e.g. ``[sys.executable, '-m', 'services.ltm', ...]``) as ``name``."""
        log_path = self.workdir / f"{name}.log"
        fh = open(log_path, "wb")  # noqa: SIM115 - owned by the child
        popen = subprocess.Popen(
            argv,
            stdout=fh,
            stderr=subprocess.STDOUT,
            env={**self.env, **(env or {})},
            cwd=str(self.workdir),
            start_new_session=True,
        )
        fh.close()
        proc = Proc(name, popen, log_path)
        self.procs[name] = proc
        return proc

    def start_service(self, package: str, *args: str, name: str | None = None) -> Proc:
        """Start ``python -m services.<package> args...``."""
        return self.start(name or package, [sys.executable, "-m", f"services.{package}", *args])

    def wait_alive(self, services: list[str], timeout: float = 30.0) -> None:
        """Wait for the liveliness tokens of ``services``; fail with their logs if missing."""
        with self.bus("harness") as bus:
            missing = bus.wait_alive(services, timeout)
        if missing:
            logs = "\n".join(f"--- {n} ---\n{p.log()[-3000:]}" for n, p in self.procs.items())
            raise TimeoutError(f"services not alive after {timeout}s: {sorted(missing)}\n{logs}")

    def stop(self, name: str, timeout: float = 10.0) -> int | None:
        """SIGTERM a process (its group), SIGKILL after ``timeout``; return its exit code."""
        proc = self.procs[name]
        if proc.alive():
            try:
                os.killpg(proc.popen.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                proc.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.popen.pid, signal.SIGKILL)
                proc.popen.wait(5)
        return proc.popen.returncode

    def stop_all(self) -> dict[str, int | None]:
        codes = {}
        for name in reversed(list(self.procs)):
            if name != "router":
                codes[name] = self.stop(name)
        if "router" in self.procs:
            codes["router"] = self.stop("router")
        return codes


@contextmanager
def running_stack(workdir: Path, robot: str = "baxter") -> Iterator[Stack]:
    """A router on a free port and a unique namespace; everything is torn down on exit."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    stack = Stack(endpoint=endpoint, ns=f"t{uuid.uuid4().hex[:10]}", robot=robot, workdir=workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    stack.start("router", [sys.executable, "-m", "motive.router", "--listen", endpoint])
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.05)
    else:
        raise TimeoutError(f"router did not listen on {endpoint}:\n{stack.procs['router'].log()}")
    try:
        yield stack
    finally:
        stack.stop_all()
