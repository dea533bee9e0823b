"""`motive up` / `status` / `down` with the real supervisor; SIGKILL -> restart within 3 s."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from motive.bus import Bus, BusConfig
from motive.testing import REPO, free_port

pytestmark = pytest.mark.multiprocess


def _motive(*args: str, timeout: float = 90) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "motive", *args], capture_output=True, text=True, timeout=timeout, cwd=REPO
    )


def _service_pid(log_dir: Path, run_dir: Path, name: str) -> int:
    out = subprocess.run(
        [sys.executable, "-m", "supervisor.supervisorctl", "-c", str(run_dir / "supervisord.conf"), "pid", name],
        capture_output=True, text=True, timeout=20,
    ).stdout.strip()
    return int(out)


def test_up_status_kill_restart_down(tmp_path: Path) -> None:
    port = free_port()
    ns = f"sup{os.getpid()}"
    stack_file = tmp_path / "stack.yaml"
    db = tmp_path / "ltm.sqlite"
    stack_file.write_text(
        f"bus: {{ns: {ns}, robot: r1}}\n"
        f"router: {{listen: 'tcp/127.0.0.1:{port}'}}\n"
        "services:\n"
        f"  - service: ltm\n    set: ['db_path={db}']\n"
    )
    run_dir = tmp_path / "run"
    args = ["--stack", str(stack_file), "--run-dir", str(run_dir)]
    try:
        up = _motive("up", *args, "--wait", "60")
        assert up.returncode == 0, up.stdout + up.stderr
        st = _motive("status", "--stack", str(stack_file), "--run-dir", str(run_dir), "--duration", "0.5")
        assert st.returncode == 0, st.stdout + st.stderr
        assert "ltm" in st.stdout and "yes" in st.stdout

        pid = _service_pid(run_dir / "logs", run_dir, "ltm")
        os.kill(pid, signal.SIGKILL)
        t0 = time.monotonic()
        cfg = BusConfig(connect=[f"tcp/127.0.0.1:{port}"], ns=ns, robot="r1")
        with Bus(cfg, "probe") as bus:
            # the token of the killed process disappears, then the restarted one declares it again
            deadline = t0 + 10
            back = None
            while time.monotonic() < deadline:
                if "ltm" in bus.alive_services(timeout=0.3):
                    new_pid = _service_pid(run_dir / "logs", run_dir, "ltm")
                    if new_pid != pid:
                        back = time.monotonic() - t0
                        break
                time.sleep(0.05)
        assert back is not None, (run_dir / "logs" / "ltm.log").read_text()[-2000:]
        assert back < 3.0, f"alive again after {back:.2f} s"
    finally:
        down = _motive("down", "--run-dir", str(run_dir))
    assert down.returncode == 0, down.stdout + down.stderr
    assert not (run_dir / "supervisord.pid").exists() or not _alive_pidfile(run_dir)


def _alive_pidfile(run_dir: Path) -> bool:
    try:
        os.kill(int((run_dir / "supervisord.pid").read_text()), 0)
        return True
    except (OSError, ValueError):
        return False
