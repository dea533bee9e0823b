"""Whole-stack speed: the operational experiment's real-time factor and where the CPU goes.

Runs `motive run operational` (the real stack under supervisord, lockstep) for --steps
ticks per variant and reads every service's CPU time from /proc once tick 25 is out and
again before the stack stops (the difference: CPU per tick without start-up).
Prints, per variant, the real-time factor (robot seconds per wall second; a tick is 1 s of
robot time) with and without start-up, and the CPU milliseconds per tick of each process.
Variants (alternated, --rounds times each, so machine load hits them alike):

- ``before``: the simulator as it was in session 1 (``physics_hz=240``, ``solver_iterations=50``,
  ``cull_unseen=false``: one floor body, drawn in both frames);
- ``after``: the defaults (the operational experiment's: physics at 60 Hz since session 5);
- ``physics120``: the defaults with physics at 120 Hz (the simulator's own default, and the
  operational run's until session 5);
- ``physics60``: the defaults with physics at 60 Hz (the same as ``after`` now; kept for ``base60``);
- ``drawn`` / ``drawn60``: the defaults (at 120 / 60 Hz) with the table and the wall rasterised
  instead of filled in as backdrops (``fill_backdrops=false``: session 3's rendering, same frames);
- ``base`` / ``base60``: the whole code base at git revision ``--base`` (default: the start of session 5,
  physics at 120 Hz and the world model learning before the ack), exported with ``git archive`` to a
  temporary directory and run there by its own copy of this benchmark, its defaults (its ``after``;
  ``base60``: its ``physics60``), in the same invocation.

    python bench/bench_stack.py [--steps 100] [--rounds 1] [--variants base,after] [--base REV] [--record]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from experiments.cli import EXPERIMENTS  # noqa: E402
from experiments.runner import load_experiment, run_experiment  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")
VARIANTS: dict[str, list[str]] = {
    "before": ["physics_hz=240", "solver_iterations=50", "cull_unseen=false"],
    "after": [],
    "base": [],  # another revision's code (run_base)
    "base60": ["physics_hz=60"],  # the same at 60 Hz (that revision's physics60 variant)
    "physics60": ["physics_hz=60"],  # the operational experiment's rate since session 5 (= after)
    "physics120": ["physics_hz=120"],  # the simulator's default, the operational run's until session 5
    "drawn": ["fill_backdrops=false"],  # session 3's rendering: the table and the wall rasterised
    "drawn60": ["physics_hz=60", "fill_backdrops=false"],
}
BASE_REV = "91d4748"  # main at the start of session 5
ROW = re.compile(r"^(CPU ms/tick \S+|real-time factor, with start-up|real-time factor, after tick 0|"
                 r"load average at the end|RSS MiB all|sim_baxter: physics|sim_baxter: rendering|"
                 r"sim_baxter: rest \(bus, logic\)|sim_baxter: other threads \(zenoh\))\s+([-0-9.na]+)\s*$")
KEYS = {"real-time factor, with start-up": "rtf", "real-time factor, after tick 0": "steady",
        "load average at the end": "load", "sim_baxter: physics": "sim physics",
        "sim_baxter: rendering": "sim rendering", "sim_baxter: rest (bus, logic)": "sim rest",
        "sim_baxter: other threads (zenoh)": "sim other threads"}
# the simulator's pace log (services/sim_baxter/service.py)
PACE = re.compile(r"([0-9.]+) s wall per tick over the last (\d+) .*?per tick ([0-9.]+) ms CPU of this process, "
                  r"of which physics ([0-9.]+) ms, rendering ([0-9.]+) ms")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process and its reaped children, in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(x) for x in fields[11:15]) / TICKS


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds of a process's threads, by thread name ("main" for the main thread)."""
    out: dict[str, float] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat = (task / "stat").read_text()
        except OSError:
            continue
        name = "main" if task.name == str(pid) else stat.split("(", 1)[1].rsplit(")", 1)[0]
        fields = stat.rsplit(")", 1)[1].split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / TICKS
    return out


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def pace(log: Path) -> dict[str, float]:
    """From the simulator's pace log: robot s per wall s after tick 0 (start-up excluded) and
    the simulator's CPU ms per tick (all its threads), of which physics and rendering."""
    n = span = cpu = phys = rend = 0.0
    for m in PACE.finditer(log.read_text(errors="replace") if log.exists() else ""):
        k = int(m.group(2))
        n += k
        span += float(m.group(1)) * k
        cpu, phys, rend = cpu + float(m.group(3)) * k, phys + float(m.group(4)) * k, rend + float(m.group(5)) * k
    if not n:
        return {"steady": float("nan"), "sim physics": float("nan"), "sim rendering": float("nan"),
                "sim rest": float("nan")}
    return {"steady": n / span, "sim physics": phys / n, "sim rendering": rend / n,
            "sim rest": (cpu - phys - rend) / n}


def pids(run_dir: Path) -> dict[str, int]:
    status = subprocess.run(
        [sys.executable, "-m", "supervisor.supervisorctl", "-c", str(run_dir / "supervisord.conf"),
         "status"], capture_output=True, text=True, timeout=30).stdout
    out = {}
    for line in status.splitlines():
        parts = line.split()
        if "pid" in parts:
            out[parts[0]] = int(parts[parts.index("pid") + 1].rstrip(","))
    return out


def run_once(steps: int, record: bool, sets: list[str]) -> dict:
    """One run; CPU per tick is counted from the simulator's first pace log (tick 25) to the end,
    so start-up (imports, URDF, models) is left out."""
    exp = load_experiment(EXPERIMENTS["operational"])
    exp.record = record
    usage: dict[str, tuple[float, float]] = {}
    out: dict = {}
    start: dict[str, float] = {}
    stop = threading.Event()

    def mark_start(run_dir: Path) -> None:  # CPU of every process once tick 25 is out
        log = run_dir / "logs" / "sim_baxter.log"
        while not stop.wait(0.2):
            if log.exists() and PACE.search(log.read_text(errors="replace")):
                for name, pid in pids(run_dir).items():
                    start[name] = cpu_seconds(pid)
                start["sim threads"] = sum(thread_cpu(pid).values()) - thread_cpu(pid).get("main", 0.0) \
                    if (pid := pids(run_dir).get("sim_baxter")) else 0.0
                return

    def sample(run_dir: Path) -> None:
        stop.set()
        for name, pid in pids(run_dir).items():
            usage[name] = (cpu_seconds(pid) - start.get(name, 0.0), rss_mib(pid))
            if name == "sim_baxter":
                th = thread_cpu(pid)
                out["sim other"] = sum(th.values()) - th.get("main", 0.0) - start.get("sim threads", 0.0)
        out.update(pace(run_dir / "logs" / "sim_baxter.log"))

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "bench"
        watcher = threading.Thread(target=mark_start, args=(run_dir,), daemon=True)
        watcher.start()
        result = run_experiment(exp, run_dir, seed=1, progress=False, steps=steps,
                                service_sets={"sim_baxter": sets}, before_stop=sample)
        stop.set()
    counted = max(1, result.steps_done - (25 if start else 0))
    out.update(steps=counted, wall=result.wall_seconds, rtf=result.rtf, usage=usage, load=os.getloadavg()[0])
    return out


def base_tree(rev: str) -> Path:
    """The code base at ``rev`` in a temporary directory (``git archive``; the repository and its
    working tree are not touched)."""
    sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short=12", rev], capture_output=True,
                         text=True, check=True, timeout=30).stdout.strip()
    out = Path(tempfile.gettempdir()) / f"motive-base-{sha}"
    if not (out / "bench" / "bench_stack.py").exists():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(REPO), "archive", sha], capture_output=True, check=True,
                                 timeout=120).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True, timeout=120)
        tmp.replace(out)
    return out


def run_base(rev: str, steps: int, record: bool, variant: str = "after") -> dict:
    """One run of revision ``rev``'s own bench_stack (its defaults), parsed into run_once's form
    (medians of one run are the run's figures)."""
    tree = base_tree(rev)
    cmd = [sys.executable, str(tree / "bench" / "bench_stack.py"), "--steps", str(steps), "--variants", variant]
    if record:
        cmd.append("--record")
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=tree, timeout=3600)
    if res.returncode:
        raise RuntimeError(f"revision {rev}: bench_stack failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    vals: dict[str, float] = {}
    for line in res.stdout.splitlines():
        m = ROW.match(line)
        if m:
            vals[m.group(1)] = float(m.group(2))
    out: dict = {KEYS[k]: v for k, v in vals.items() if k in KEYS}
    out["usage"] = {k.split()[-1]: (v / 1000, 0.0) for k, v in vals.items()
                    if k.startswith("CPU ms/tick ") and not k.endswith(" all")}
    out["rss"] = vals.get("RSS MiB all", 0.0)
    out["steps"] = 1
    out["sim other"] = out.pop("sim other threads", 0.0) / 1000
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=1, help="runs per variant (alternated)")
    ap.add_argument("--variants", default="base,after", help=f"comma-separated, of {sorted(VARIANTS)}")
    ap.add_argument("--record", action="store_true", help="also run the recorder")
    ap.add_argument("--base", default=BASE_REV, help=f"git revision of the base variant (default {BASE_REV})")
    args = ap.parse_args()
    names = [v for v in args.variants.split(",") if v]
    unknown = set(names) - set(VARIANTS)
    if unknown:
        ap.error(f"unknown variants {sorted(unknown)}")
    runs: dict[str, list[dict]] = {n: [] for n in names}
    for _ in range(args.rounds):
        for n in names:
            if n in ("base", "base60"):
                runs[n].append(run_base(args.base, args.steps, args.record, "after" if n == "base" else "physics60"))
            else:
                runs[n].append(run_once(args.steps, args.record, VARIANTS[n]))
    print(f"operational run, {args.steps} steps (1 s of robot time each), lockstep, "
          f"{os.cpu_count()} cores; {args.rounds} run(s) per variant, medians")
    procs = sorted({p for rs in runs.values() for r in rs for p in r["usage"]})
    med = {n: {} for n in names}
    for n, rs in runs.items():
        m = med[n]
        m["rtf"] = statistics.median(r["rtf"] for r in rs)
        for k in ("steady", "sim physics", "sim rendering", "sim rest"):
            m[k] = statistics.median(r[k] for r in rs)
        m["sim other threads"] = statistics.median(1000 * r.get("sim other", 0.0) / r["steps"] for r in rs)
        m["load"] = statistics.median(r["load"] for r in rs)
        for p in procs:
            m[p] = statistics.median(1000 * r["usage"].get(p, (0.0, 0.0))[0] / r["steps"] for r in rs)
            m[p + " rss"] = statistics.median(r["usage"].get(p, (0.0, 0.0))[1] for r in rs)
        m["all"] = sum(m[p] for p in procs)
        m["all rss"] = sum(m[p + " rss"] for p in procs) or statistics.median(r.get("rss", 0.0) for r in rs)
    w = 12
    print(f"{'':32s}" + "".join(f"{n:>{w}s}" for n in names))
    for n, sets in VARIANTS.items():
        if n in names:
            what = (f"revision {args.base}, its defaults" + (" at 60 Hz" if n == "base60" else "")
                    if n.startswith("base") else " ".join(sets) or "defaults")
            print(f"  {n}: {what}")
    rows = [("real-time factor, with start-up", "rtf", "{:.2f}"),
            ("real-time factor, after tick 0", "steady", "{:.2f}"),
            ("load average at the end", "load", "{:.1f}")]
    rows += [(f"CPU ms/tick {p}", p, "{:.1f}") for p in sorted(procs, key=lambda p: -med[names[-1]][p])]
    rows += [("CPU ms/tick all", "all", "{:.1f}"), ("RSS MiB all", "all rss", "{:.0f}"),
             ("sim_baxter: physics", "sim physics", "{:.1f}"), ("sim_baxter: rendering", "sim rendering", "{:.1f}"),
             ("sim_baxter: rest (bus, logic)", "sim rest", "{:.1f}"),
             ("sim_baxter: other threads (zenoh)", "sim other threads", "{:.1f}")]
    for label, key, fmt in rows:
        print(f"{label:32s}" + "".join(f"{fmt.format(med[n][key]):>{w}s}" for n in names))
    for n in names:
        cpu = med[n]["all"] / 1000
        print(f"{n}: CPU-bound real-time factor on 2 cores if perfectly parallel {2 / cpu:.1f}, "
              f"serial (lockstep) {1 / cpu:.1f}; target >= 10")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
