"""A lockstep run is reproducible from its seed, whatever else the machine runs (contract 5).

Two stacks of one seed run side by side, each loading the other: the load that used to change
runs (a sensor sample dropped or seen first, a world-model error or an LTM change a tick late).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from experiments.cli import EXPERIMENTS
from experiments.runner import load_experiment, run_experiment
from motive.recorder.ticks import by_tick

pytestmark = pytest.mark.multiprocess

STEPS = 90


def _decisions(mcap: Path) -> dict[str, dict[int, list]]:
    """What the cognitive side decided, tick by tick (wall times left out)."""
    t = by_tick(mcap)
    joints = {k: [(m["mode"], m["values"]) for m in ms] for k, ms in t["cmd/joints/right"].items()}
    state = {k: [(m["selected_goal"], [d["raw"] for d in m["drives"]], m["achieved"]) for m in ms]
             for k, ms in t["motivation/state"].items()}
    percept = {k: [sorted(m["scalars"].items()) for m in ms] for k, ms in t["percept"].items()}
    return {"cmd/joints": joints, "motivation/state": state, "percept": percept}


def test_two_runs_of_one_seed_side_by_side_decide_the_same_at_every_tick(tmp_path: Path) -> None:
    exp = load_experiment(EXPERIMENTS["bootstrap"])

    def run(name: str):
        return run_experiment(exp, tmp_path / name, seed=1, progress=False, steps=STEPS)

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(run, ["a", "b"]))
    assert all(r.complete for r in results), [r.steps_done for r in results]
    a, b = (_decisions(tmp_path / name / "run.mcap") for name in ("a", "b"))
    for key in a:
        ticks = sorted(set(a[key]) & set(b[key]))
        assert len(ticks) >= STEPS - 5, (key, len(ticks))
        first = next((t for t in ticks if a[key][t] != b[key][t]), None)
        assert first is None, f"{key} differs from tick {first}: {a[key][first]} vs {b[key][first]}"
