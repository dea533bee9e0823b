"""SIGKILL the LTM (under supervisord, autorestart) during a burst of writes from three
processes: after the supervisor restarts it, every acknowledged write is there, none is
half-written, each was applied exactly once, and every writer sees every change, in order,
through the change feed."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from motive.bus import Bus, BusConfig
from motive.ltm_client import LtmClient
from motive.testing import REPO, free_port

pytestmark = pytest.mark.multiprocess
WRITERS = ("a", "b", "c")
COUNT = 150  # transactions per writer, three ops each


def _supervisord_conf(run_dir: Path, endpoint: str, ns: str, robot: str, ltm_argv: list[str]) -> str:
    """supervisord with the router and the LTM (autorestart), as `motive up` would run them."""
    env = f'MOTIVE_CONNECT="{endpoint}",MOTIVE_NS="{ns}",MOTIVE_ROBOT="{robot}",PYTHONUNBUFFERED="1",PYTHONPATH="{REPO}"'

    def program(name: str, argv: list[str]) -> str:
        return (
            f"[program:{name}]\ncommand={' '.join(argv)}\nenvironment={env}\ndirectory={run_dir}\n"
            "autostart=true\nautorestart=true\nstartsecs=1\nstartretries=10\nstopsignal=TERM\n"
            "stopwaitsecs=10\nstopasgroup=true\nkillasgroup=true\nredirect_stderr=true\n"
            f"stdout_logfile={run_dir / 'logs' / (name + '.log')}\n\n"
        )

    return (
        f"[unix_http_server]\nfile={run_dir / 'supervisor.sock'}\n\n"
        f"[supervisord]\nlogfile={run_dir / 'logs' / 'supervisord.log'}\npidfile={run_dir / 'supervisord.pid'}\n"
        f"directory={run_dir}\nloglevel=info\n\n"
        "[rpcinterface:supervisor]\nsupervisor.rpcinterface_factory = supervisor.rpcinterface:make_main_rpcinterface\n\n"
        f"[supervisorctl]\nserverurl=unix://{run_dir / 'supervisor.sock'}\n\n"
        + program("router", [sys.executable, "-m", "motive.router", "--listen", endpoint])
        + program("ltm", ltm_argv)
    )


def _pid(run_dir: Path, name: str) -> int:
    out = subprocess.run(
        [sys.executable, "-m", "supervisor.supervisorctl", "-c", str(run_dir / "supervisord.conf"), "pid", name],
        capture_output=True, text=True, timeout=20,
    ).stdout.strip()
    return int(out) if out.isdigit() else 0


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _wait(cond, timeout: float, what: str) -> None:  # noqa: ANN001
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError(what)
        time.sleep(0.05)


def test_sigkill_during_write_burst(tmp_path: Path) -> None:
    port = free_port()
    ns, robot = f"crash{os.getpid()}", "r1"
    endpoint = f"tcp/127.0.0.1:{port}"
    db = tmp_path / "ltm.sqlite"
    seed = REPO / "experiments" / "operational" / "ltm.yaml"
    run_dir = tmp_path / "run"
    (run_dir / "logs").mkdir(parents=True)
    conf = run_dir / "supervisord.conf"
    conf.write_text(_supervisord_conf(run_dir, endpoint, ns, robot, [
        sys.executable, "-m", "services.ltm", "--set", f"db_path={db}", "--set", f"seed={seed}",
        "--set", "log_stats_s=0",
    ]))
    release = tmp_path / "release"
    outs = {w: tmp_path / f"writer_{w}.log" for w in WRITERS}
    procs: list[subprocess.Popen[bytes]] = []
    try:
        subprocess.run([sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)], check=True, timeout=30)
        _wait(lambda: _listening(port), 30, "router did not listen")
        with Bus(BusConfig(connect=[endpoint], ns=ns, robot=robot), "probe") as bus:
            missing = bus.wait_alive(["ltm"], 60)
        assert not missing, (run_dir / "logs" / "ltm.log").read_text()[-3000:]
        pid0 = _pid(run_dir, "ltm")
        assert pid0 > 0
        for w in WRITERS:
            procs.append(subprocess.Popen(
                [sys.executable, str(Path(__file__).with_name("writer_proc.py")), "--connect", endpoint,
                 "--ns", ns, "--robot", robot, "--name", w, "--count", str(COUNT), "--out", str(outs[w]),
                 "--release", str(release)],
                stdout=subprocess.DEVNULL, stderr=open(tmp_path / f"writer_{w}.err", "wb"), cwd=REPO,  # noqa: SIM115
            ))

        def acked() -> int:
            return sum(sum(ln.startswith("ack ") for ln in _lines(outs[w])) for w in WRITERS)

        # mid-burst: every writer has started and about a fifth of the writes are acknowledged
        _wait(lambda: acked() >= len(WRITERS) * COUNT // 5 and all(_lines(outs[w]) for w in WRITERS),
              90, "writers did not start writing")
        os.kill(pid0, signal.SIGKILL)
        acked_at_kill = acked()
        assert acked_at_kill < len(WRITERS) * COUNT, "the burst was over before the kill"

        _wait(lambda: all("writes_done" in _lines(outs[w]) for w in WRITERS), 180,
              "writers did not finish: " + "; ".join(f"{w}: {_lines(outs[w])[-1:]}" for w in WRITERS))
        pid1 = _pid(run_dir, "ltm")
        assert pid1 not in (0, pid0), "the supervisor did not restart the LTM"
        release.touch()
        for p in procs:
            assert p.wait(60) == 0
        # --- verify through the restarted LTM ---------------------------------------
        with Bus(BusConfig(connect=[endpoint], ns=ns, robot=robot), "checker") as bus:
            ltm = LtmClient(bus, retries=3)
            goals = {g.id for g in ltm.list_goals() if g.id.startswith("W")}
            edges = {e.dst: e for e in ltm.get_graph().edges if e.dst.startswith("W")}
            ctx = {c.goal: c for c in ltm.get_contexts() if c.goal.startswith("W")}
            last = ltm.last_seq()
        acks: dict[str, list[int]] = {}
        for w in WRITERS:
            lines = _lines(outs[w])
            assert lines[-1] == "done", lines[-3:]
            for ln in lines:
                if ln.startswith("ack "):
                    _, i, _rid, seqs, _dup = ln.split()
                    acks[f"W{w}_{i}"] = [int(s) for s in seqs.split(",")]
            caught = next(ln for ln in lines if ln.startswith("caught_up")).split()
            assert caught[1] == "1", caught
            seen = [int(s) for s in next(ln for ln in lines if ln.startswith("seen")).split()[1:]]
            # every change exactly once, in order, none missing (feed + catch-up after the restart)
            assert seen == list(range(1, int(caught[2]) + 1)), f"writer {w}: gaps or repeats"
            assert int(caught[2]) == last
        assert len(acks) == len(WRITERS) * COUNT
        # every acknowledged write is there ...
        assert set(acks) <= goals
        # ... none is half-written: a goal exists iff its edge and its context do
        assert goals == set(edges) == set(ctx)
        # ... and each was applied exactly once (a retried write is de-duplicated by its request id)
        assert all(c.successes == 1 and c.failures == 0 for c in ctx.values())
        assert all(edges[g].evidence == int(g.split("_")[1]) for g in goals)
        # the sequence numbers acknowledged are distinct and each names the op's own change
        all_seqs = [s for seqs in acks.values() for s in seqs]
        assert len(set(all_seqs)) == len(all_seqs) and max(all_seqs) <= last
    finally:
        release.touch()
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait(10)
        subprocess.run([sys.executable, "-m", "supervisor.supervisorctl", "-c", str(conf), "shutdown"],
                       capture_output=True, timeout=60)
        _wait(lambda: not (run_dir / "supervisord.pid").exists(), 30, "supervisord did not exit")
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
