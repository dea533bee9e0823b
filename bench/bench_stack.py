"""Whole-stack speed: the operational experiment's real-time factor and where the CPU goes.

Runs `motive run operational` (the real stack under supervisord, lockstep) for --steps
ticks, then reads every service's CPU time from /proc before the stack stops. Prints the
real-time factor (robot seconds per wall second; a tick is 1 s of robot time) and the CPU
seconds per tick of each process, side by side.

    python bench/bench_stack.py [--steps 100] [--record]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from experiments.cli import EXPERIMENTS  # noqa: E402
from experiments.runner import load_experiment, run_experiment  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process and its reaped children, in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(x) for x in fields[11:15]) / TICKS


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--record", action="store_true", help="also run the recorder")
    args = ap.parse_args()
    exp = load_experiment(EXPERIMENTS["operational"])
    exp.record = args.record
    usage: dict[str, tuple[float, float]] = {}

    def sample(run_dir: Path) -> None:
        out = subprocess.run(
            [sys.executable, "-m", "supervisor.supervisorctl", "-c", str(run_dir / "supervisord.conf"),
             "status"], capture_output=True, text=True, timeout=30).stdout
        for line in out.splitlines():
            parts = line.split()
            if "pid" in parts:
                pid = int(parts[parts.index("pid") + 1].rstrip(","))
                usage[parts[0]] = (cpu_seconds(pid), rss_mib(pid))

    with tempfile.TemporaryDirectory() as tmp:
        result = run_experiment(exp, Path(tmp) / "bench", seed=1, progress=False,
                                steps=args.steps, before_stop=sample)
    steps = max(1, result.steps_done)
    print(f"operational run, {steps} steps (1 s of robot time each), lockstep, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print(f"wall {result.wall_seconds:.1f} s including start-up; "
          f"real-time factor {result.rtf:.2f} (target >= 10)")
    total_cpu = sum(c for c, _ in usage.values())
    total_rss = sum(r for _, r in usage.values())
    print(f"{'process':<14} {'CPU s':>8} {'CPU ms/tick':>12} {'share':>7} {'RSS MiB':>8}")
    for name, (cpu, rss) in sorted(usage.items(), key=lambda kv: -kv[1][0]):
        print(f"{name:<14} {cpu:>8.1f} {1000 * cpu / steps:>12.1f} "
              f"{cpu / total_cpu:>7.1%} {rss:>8.0f}")
    print(f"{'all':<14} {total_cpu:>8.1f} {1000 * total_cpu / steps:>12.1f} {'':>7} {total_rss:>8.0f}")
    print(f"CPU-bound real-time factor on 2 cores if perfectly parallel: "
          f"{2 * steps / total_cpu:.1f}; serial (lockstep): {steps / total_cpu:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
