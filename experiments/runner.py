"""Run one experiment on a real stack: its own run directory, namespace, port and seed.

An experiment file (``experiments/<name>/experiment.yaml``) holds a stack (the
``deploy/stack.yaml`` format) whose service ``set`` entries may use the placeholders
``{seed}``, ``{run_dir}`` and ``{repo}``. The runner starts that stack under supervisord,
observes it until the step budget ends, stops it and saves what it saw.
"""

from __future__ import annotations

import json
import shutil
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec

from experiments.observer import Observer, Timeline
from motive import config as cfgmod
from motive.bus import Bus, BusConfig
from motive.cli.stack import start_stack, stop_stack, wait_services
from motive.stack import LOCKSTEP_CLOCKS, REPO, StackFile
from motive.testing import free_port


class ExperimentFile(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """An experiment: a stack plus how long to run it."""

    name: str
    description: str = ""
    steps: int = 400  # cognitive steps (ticks) to run
    seed: int = 1
    wall_timeout: float = 1800.0  # s; the run is stopped (and marked incomplete) after this
    record: bool = True  # record every key to run.mcap
    # stop before the budget once, for each of these strings, a virtual goal whose predicate
    # contains it was retired (bootstrap: push and grasp learned); [] = run the whole budget
    stop_when_retired: list[str] = []
    stack: StackFile = msgspec.field(default_factory=StackFile)


@dataclass
class RunResult:
    run_dir: Path
    steps_done: int
    complete: bool
    wall_seconds: float
    timeline: Timeline
    experiment: ExperimentFile
    overrides: dict[str, list[str]] = field(default_factory=dict)
    startup_seconds: float = 0.0  # wall from starting the stack to the first tick seen
    ticking_seconds: float = 0.0  # wall from the first tick seen to the last
    ticks_timed: int = 0  # ticks in ticking_seconds

    @property
    def rtf(self) -> float:
        """Real-time factor: robot seconds per wall second (tick period 1 s), start-up and
        shutdown included."""
        return self.steps_done / self.wall_seconds if self.wall_seconds else 0.0

    @property
    def rtf_ticking(self) -> float:
        """Real-time factor while the stack ticks: start-up and shutdown left out."""
        return self.ticks_timed / self.ticking_seconds if self.ticking_seconds > 0 else 0.0


def load_experiment(path: str | Path, overrides: list[str] | None = None) -> ExperimentFile:
    data = cfgmod.read_file(path)
    for ov in overrides or []:
        cfgmod.apply_override(data, ov)
    return cfgmod.convert(data, ExperimentFile, str(path))


def _fill(text: str, values: dict[str, str]) -> str:
    for k, v in values.items():
        text = text.replace("{" + k + "}", v)
    return text


def prepare_stack(
    exp: ExperimentFile,
    run_dir: Path,
    seed: int,
    service_sets: dict[str, list[str]],
    max_ticks: int = 0,
) -> StackFile:
    """The experiment's stack with a free port, a unique namespace and filled placeholders.

    ``max_ticks``: the lockstep clock stops there (0: it runs until stopped). Then every process
    ends on the same tick under any load: the models the executive stores at its exit had been
    trained on 1-6 ticks more or fewer, by how fast the stack stopped (the CI bootstrap test's
    push shape flipped with the load)."""
    values = {"seed": str(seed), "run_dir": str(run_dir.resolve()), "repo": str(REPO)}
    stack = msgspec.convert(msgspec.to_builtins(exp.stack), StackFile)
    stack.router.listen = f"tcp/127.0.0.1:{free_port()}"
    stack.bus.ns = f"{exp.name.replace('-', '')}{uuid.uuid4().hex[:8]}"
    for entry in stack.services:
        clock = [f"max_ticks={max_ticks}"] if max_ticks and entry.service in LOCKSTEP_CLOCKS else []
        entry.set = clock + [_fill(s, values) for s in entry.set] + service_sets.get(entry.instance, [])
        entry.config = _fill(entry.config, values)
        entry.restart.respawn = True
    if exp.record:
        from motive.stack import ServiceEntry

        stack.services.append(
            ServiceEntry(service="recorder", set=[f"output={run_dir.resolve() / 'run.mcap'}"])
        )
    return stack


def run_experiment(
    exp: ExperimentFile,
    run_dir: Path,
    seed: int | None = None,
    service_sets: dict[str, list[str]] | None = None,
    progress: bool = True,
    steps: int | None = None,
    before_stop: Callable[[Path], None] | None = None,
) -> RunResult:
    """Start the stack, observe ``steps`` ticks, stop it; save configs and the timeline."""
    seed = exp.seed if seed is None else seed
    steps = exp.steps if steps is None else steps
    service_sets = service_sets or {}
    if run_dir.exists():
        shutil.rmtree(run_dir)
    (run_dir / "configs").mkdir(parents=True)
    stack = prepare_stack(exp, run_dir, seed, service_sets, max_ticks=steps)
    _save_configs(exp, stack, run_dir, seed, steps)
    t0 = time.monotonic()
    code = start_stack(stack, run_dir)
    if code:
        raise RuntimeError(f"could not start the stack in {run_dir}")
    done = -1
    try:
        missing = wait_services(stack, 120.0)
        if missing:
            raise RuntimeError(f"services not alive: {sorted(missing)}; logs in {run_dir / 'logs'}")
        bus_cfg = BusConfig(connect=[stack.router.listen], ns=stack.bus.ns, robot=stack.bus.robot)
        with Bus(bus_cfg, "observer") as bus:
            obs = Observer(bus)
            bar = _progress(steps, exp.name, seed) if progress else None
            deadline = t0 + exp.wall_timeout
            last_tick = first_tick = -1
            first_at = last_at = t0
            while time.monotonic() < deadline:
                seen, last_tick = last_tick, obs.wait_tick(max(last_tick + 1, 0), timeout=2.0)
                if last_tick > seen:  # a new tick: when it came
                    last_at = time.monotonic()
                    if first_tick < 0:
                        first_tick, first_at = last_tick, last_at
                if bar is not None:
                    bar.n = max(0, min(last_tick + 1, steps))
                    bar.refresh()
                if last_tick >= steps - 1:
                    break
                if exp.stop_when_retired and _all_retired(obs, exp.stop_when_retired):
                    steps = last_tick + 1  # done early: the run is complete
                    break
            if bar is not None:
                bar.close()
            if last_tick == steps - 1:  # the budget's end: the simulator publishes one more tick, then stops
                last_tick = max(last_tick, obs.wait_tick(steps, timeout=10.0))
            time.sleep(1.0)  # the last tick's state, events, and the executive's learning after its ack
            done = last_tick + 1
            timeline = obs.snapshot()
        if before_stop is not None:
            before_stop(run_dir)
    finally:
        stop_stack(run_dir)
    wall = time.monotonic() - t0
    result = RunResult(run_dir, max(done, 0), done >= steps, wall, timeline, exp, service_sets,
                       startup_seconds=first_at - t0, ticking_seconds=last_at - first_at,
                       ticks_timed=max(0, last_tick - first_tick))
    (run_dir / "timeline.json").write_text(json.dumps(timeline.to_data()))
    return result


def _all_retired(obs: Observer, parts: list[str]) -> bool:
    preds = [str(e.get("detail", {}).get("predicate", "")) for e in obs.snapshot().motivation_events
             if e.get("kind") == "virtual_goal_retired" and e.get("detail", {}).get("mastered", 1.0) > 0.5]
    return all(any(p in q for q in preds) for p in parts)


def _progress(steps: int, name: str, seed: int) -> Any:
    from tqdm import tqdm

    return tqdm(total=steps, desc=f"{name} seed {seed}", unit="step", leave=False)


def _save_configs(exp: ExperimentFile, stack: StackFile, run_dir: Path, seed: int, steps: int) -> None:
    """Copy every config the run uses into run_dir/configs, plus the resolved stack."""
    cfg_dir = run_dir / "configs"
    (cfg_dir / "experiment.json").write_text(
        json.dumps({**msgspec.to_builtins(exp), "seed": seed, "steps": steps}, indent=2)
    )
    (cfg_dir / "stack.json").write_text(json.dumps(msgspec.to_builtins(stack), indent=2))
    for entry in stack.services:
        paths = [entry.config] + [s.split("=", 1)[1] for s in entry.set if "=" in s]
        for p in paths:
            src = Path(p) if Path(p).is_absolute() else REPO / p
            if p and src.is_file() and src.suffix in (".yaml", ".yml", ".toml", ".json"):
                shutil.copy(src, cfg_dir / f"{entry.instance}-{src.name}")
