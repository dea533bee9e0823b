"""Short versions of the paper's experiments on the real stack (the CI versions).

Each starts the whole stack under supervisord with its own namespace and port, as
`motive run` does, and checks what the external observer measured.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from experiments.cli import EXPERIMENTS
from experiments.runner import load_experiment, run_experiment
from experiments.summary import count_summary, operational_summary
from experiments.sweep import CASES, case_overrides, measured_behaviour, predicted_behaviour

pytestmark = pytest.mark.multiprocess


def _achieved(data: dict, goal: str) -> list[int]:
    return [e["tick"] for e in data["motivation_events"]
            if e["kind"] == "goal_achieved" and e["goal_id"] == goal]


def test_operational_short_run_assembles_and_restores_the_light(tmp_path: Path) -> None:
    exp = load_experiment(EXPERIMENTS["operational"])
    sets = {"sim_baxter": ["operators=[]"]}  # the light decays and the energy drive takes over at ~50
    result = run_experiment(exp, tmp_path / "op", seed=3, service_sets=sets, progress=False, steps=75)
    assert result.complete, f"only {result.steps_done} steps; logs in {tmp_path / 'op' / 'logs'}"
    data = result.timeline.to_data()
    assert len(data["ticks"]) >= 75
    # the task drive leads at the start and the assembly chain makes progress
    first = data["ticks"][1]
    assert first["selected_drive"] == "task"
    assert _achieved(data, "G8"), "no brick was ever grasped"
    assert _achieved(data, "G9"), "no brick was ever put in the assembly area"
    # the light decays until the energy drive wins; the switch (G4) restores it
    summary = operational_summary(data)
    assert summary["stages"]["light_restored_by_switch"]["ok"], summary["stages"]
    energy_ticks = [t["tick"] for t in data["ticks"] if t["selected_drive"] == "energy"]
    assert energy_ticks and min(energy_ticks) > 20
    # the run left its recording, readable with CRC validation
    with open(tmp_path / "op" / "run.mcap", "rb") as f:
        n = sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    assert n > 1000
    assert (tmp_path / "op" / "configs" / "stack.json").exists()


def test_bootstrap_short_run_explores_and_makes_virtual_goals(tmp_path: Path) -> None:
    exp = load_experiment(EXPERIMENTS["bootstrap"])
    result = run_experiment(exp, tmp_path / "bs", seed=1, progress=False, steps=120)
    assert result.complete
    data = result.timeline.to_data()
    drives = {d for t in data["ticks"] for d in t["drives"]}
    assert drives == {"novelty", "effectance"}
    assert _achieved(data, "G1"), "novelty exploration never reached a novel state"
    created = [e for e in data["motivation_events"] if e["kind"] == "virtual_goal_created"]
    assert created, "no unpredicted effect became a virtual goal in 120 steps"


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1.0, 0.7])
def test_the_energy_order_decides_whether_the_light_runs_out(tmp_path: Path, scale: float) -> None:
    """Cases b (c_energy > c_task) and c (c_task > c_energy) in the no-operator scenario:
    the law predicts the light is kept up in b and runs out in c, for any values with
    those orders (scale 0.7 changes every value, not the order).

    Acceptance test of issue 8, not yet met (measured 2026-12-13: dark fraction 0.117 in b,
    0.144 in c): perception works down to light 0, so darkness never stops the task, and
    the energy drive gets the robot after every stored piece in both cases."""
    exp = load_experiment(EXPERIMENTS["operational"])
    rows = {}
    for case in ("b", "c"):
        r = run_experiment(exp, tmp_path / case, seed=2, service_sets=case_overrides(case, "none", scale),
                           progress=False, steps=110)
        assert r.complete
        rows[case] = count_summary(r.timeline.to_data())
    assert predicted_behaviour(CASES["b"]) == "desired"
    assert predicted_behaviour(CASES["c"]) == "light_runs_out"
    assert rows["c"]["dark_fraction"] > rows["b"]["dark_fraction"] + 0.2, json.dumps(rows)


def test_predicted_behaviour_depends_only_on_the_order() -> None:
    import itertools
    import random

    rng = random.Random(5)
    for case, coeffs in CASES.items():
        base = predicted_behaviour(coeffs)
        for _ in range(20):
            # new values with the same order (and the same ties)
            levels = sorted(set(coeffs.values()))
            new_levels = sorted(rng.uniform(0.1, 1.0) for _ in levels)
            while len(set(new_levels)) < len(levels):
                new_levels = sorted(rng.uniform(0.1, 1.0) for _ in levels)
            remap = dict(zip(levels, new_levels, strict=True))
            assert predicted_behaviour({k: remap[v] for k, v in coeffs.items()}) == base, case
    # the seven cases are the six strict orders of (task, human, energy) plus one tie
    strict = {tuple(sorted(c, key=c.get, reverse=True)) for c in CASES.values()
              if len(set(c.values())) == 3}
    assert strict == set(itertools.permutations(("task", "human", "energy")))


def test_measured_behaviour_classification() -> None:
    dark = [{"scenario": s, "assembled": 1, "verified": 0, "in_basket": 0, "dark_fraction": 0.6}
            for s in ("none", "verifier", "collector", "both")]
    assert measured_behaviour(dark) == "light_runs_out"
    ignore = [{"scenario": s, "assembled": 6, "verified": 0, "in_basket": 0, "dark_fraction": 0.0}
              for s in ("none", "verifier", "collector", "both")]
    assert measured_behaviour(ignore) == "ignores_operators"
    good = [dict(r, verified=3 if r["scenario"] in ("verifier", "both") else 0) for r in ignore]
    assert measured_behaviour(good) == "desired"
