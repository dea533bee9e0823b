"""``motive up``, ``motive down``, ``motive status``: the stack under supervisord."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from motive import config as cfgmod
from motive.bus import Bus, BusConfig
from motive.stack import DEFAULT_STACK, REPO, StackFile, load_stack, supervisord_conf

DEFAULT_RUN_DIR = REPO / "runs" / "stack"


def _args(prog: str, argv: list[str], extra: bool = False) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog=f"motive {prog}")
    p.add_argument("--stack", default=str(DEFAULT_STACK), help="stack file (deploy/stack.yaml)")
    p.add_argument("--run-dir", default=str(DEFAULT_RUN_DIR), help="logs, socket and pid file")
    p.add_argument("--set", action="append", default=[], help="override a stack field KEY=VALUE")
    if extra:
        p.add_argument("--foreground", action="store_true", help="run supervisord in the foreground")
        p.add_argument("--wait", type=float, default=60.0, help="s to wait for every service")
    return p.parse_args(argv)


def _supervisorctl(run_dir: Path, *cmd: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "supervisor.supervisorctl", "-c", str(run_dir / "supervisord.conf"), *cmd],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _pid(run_dir: Path) -> int | None:
    try:
        pid = int((run_dir / "supervisord.pid").read_text().strip())
        os.kill(pid, 0)
        return pid
    except (OSError, ValueError):
        return None


def _bus_config(stack: StackFile) -> BusConfig:
    return BusConfig(connect=[stack.router.listen], ns=stack.bus.ns, robot=stack.bus.robot)


def start_stack(stack: StackFile, run_dir: Path, foreground: bool = False) -> int:
    """Write the supervisord config and start supervisord (daemon unless ``foreground``)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "logs").mkdir(exist_ok=True)
    if _pid(run_dir):
        print(f"motive up: a stack is already running in {run_dir} (motive down first)", file=sys.stderr)
        return 1
    conf = run_dir / "supervisord.conf"
    conf.write_text(supervisord_conf(stack, run_dir))
    cmd = [sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)]
    if foreground:
        os.execv(sys.executable, [*cmd, "-n"])
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        print(f"motive up: supervisord failed: {done.stdout}{done.stderr}", file=sys.stderr)
        return 1
    return 0


def wait_services(stack: StackFile, timeout: float) -> set[str]:
    """Wait for every enabled service's liveliness token; return the missing ones."""
    names = {e.instance for e in stack.services if e.enabled}
    deadline = time.monotonic() + timeout
    while True:  # the router may still be starting
        try:
            bus = Bus(_bus_config(stack), "motive-cli")
            break
        except Exception:  # zenoh.ZError: nothing listening yet
            if time.monotonic() > deadline:
                return names | {"router"}
            time.sleep(0.2)
    with bus:
        return bus.wait_alive(names, max(0.1, deadline - time.monotonic()))


def up(argv: list[str]) -> int:
    args = _args("up", argv, extra=True)
    try:
        stack = load_stack(args.stack, args.set)
    except cfgmod.ConfigError as exc:
        print(f"motive up: bad stack file: {exc}", file=sys.stderr)
        return 2
    run_dir = Path(args.run_dir)
    code = start_stack(stack, run_dir, args.foreground)
    if code:
        return code
    print(f"supervisord started; logs in {run_dir / 'logs'}")
    missing = wait_services(stack, args.wait)
    if missing:
        print(f"not alive after {args.wait:.0f} s: {', '.join(sorted(missing))}", file=sys.stderr)
        print(_supervisorctl(run_dir, "status").stdout)
        return 1
    print(f"stack up: {len(stack.services)} services alive on {stack.bus.ns}/{stack.bus.robot}")
    return 0


def stop_stack(run_dir: Path, timeout: float = 30.0) -> int:
    """Shut supervisord and every process down; SIGKILL whatever remains after ``timeout``."""
    pid = _pid(run_dir)
    if pid is None:
        print(f"no stack running in {run_dir}")
        return 0
    _supervisorctl(run_dir, "shutdown", timeout=timeout)
    deadline = time.monotonic() + timeout
    while _pid(run_dir) and time.monotonic() < deadline:
        time.sleep(0.1)
    if _pid(run_dir):
        os.kill(pid, signal.SIGKILL)
        print("supervisord did not stop in time: killed", file=sys.stderr)
        return 1
    return 0


def down(argv: list[str]) -> int:
    args = _args("down", argv)
    code = stop_stack(Path(args.run_dir))
    if code == 0:
        print("stack down")
    return code


def measure_rates(bus: Bus, duration: float) -> dict[str, tuple[int, float]]:
    """Samples per key over ``duration`` seconds: key -> (count, Hz)."""
    counts: dict[str, int] = {}
    lock = threading.Lock()

    def on_sample(sample: object) -> None:
        key = str(sample.key_expr)  # type: ignore[attr-defined]
        with lock:
            counts[key] = counts.get(key, 0) + 1

    bus.subscribe_raw(bus.keys.all(), on_sample)
    time.sleep(duration)
    with lock:
        return {k: (n, n / duration) for k, n in sorted(counts.items())}


def status(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="motive status")
    p.add_argument("--stack", default=str(DEFAULT_STACK))
    p.add_argument("--run-dir", default=str(DEFAULT_RUN_DIR))
    p.add_argument("--duration", type=float, default=2.0, help="s to measure message rates")
    args = p.parse_args(argv)
    try:
        stack = load_stack(args.stack)
    except cfgmod.ConfigError as exc:
        print(f"motive status: bad stack file: {exc}", file=sys.stderr)
        return 2
    expected = [e.instance for e in stack.services if e.enabled]
    try:
        bus_ctx = Bus(_bus_config(stack), "motive-cli")
    except Exception as exc:  # zenoh.ZError: no router there
        print(f"motive status: no router at {stack.router.listen} ({exc})", file=sys.stderr)
        return 1
    with bus_ctx as bus:
        alive = bus.alive_services(timeout=1.0)
        rates = measure_rates(bus, args.duration)
    prefix = f"{stack.bus.ns}/{stack.bus.robot}/"
    print(f"{'service':<16} {'alive':<6}")
    for name in expected + sorted(alive - set(expected) - {"motive-cli"}):
        print(f"{name:<16} {'yes' if name in alive else 'NO':<6}")
    print(f"\n{'key':<40} {'msgs':>6} {'Hz':>8}")
    for key, (n, hz) in rates.items():
        print(f"{key.removeprefix(prefix):<40} {n:>6} {hz:>8.2f}")
    run_dir = Path(args.run_dir)
    if _pid(run_dir):
        print("\nsupervisor:\n" + _supervisorctl(run_dir, "status").stdout.rstrip())
    return 0 if all(n in alive for n in expected) else 1
