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
from experiments.sweep import (
    CASES,
    case_agrees,
    case_overrides,
    measured_behaviour,
    predicted_behaviour,
    run_behaviour,
)

pytestmark = pytest.mark.multiprocess


def _achieved(data: dict, goal: str) -> list[int]:
    return [e["tick"] for e in data["motivation_events"]
            if e["kind"] == "goal_achieved" and e["goal_id"] == goal]


def test_operational_short_run_assembles_and_restores_the_light(tmp_path: Path) -> None:
    exp = load_experiment(EXPERIMENTS["operational"])
    sets = {"sim_baxter": ["operators=[]"]}  # the light decays and the energy drive takes over at ~50
    result = run_experiment(exp, tmp_path / "op", seed=3, service_sets=sets, progress=False, steps=75)
    assert result.complete, f"only {result.steps_done} steps; logs in {tmp_path / 'op' / 'logs'}"
    # the real-time factor while ticking leaves start-up (and shutdown) out
    assert result.startup_seconds > 0 and result.ticks_timed >= 70
    assert result.rtf_ticking > result.rtf > 0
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
    # c_energy > c_task: the energy drive takes control while the light still serves the
    # cameras (drive limit at 0.35), not only once it is dark
    light = {t["tick"]: t["light"] for t in data["ticks"]}
    assert light[min(energy_ticks)] >= 0.3, light[min(energy_ticks)]
    # the run left its recording, readable with CRC validation
    with open(tmp_path / "op" / "run.mcap", "rb") as f:
        n = sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    assert n > 1000
    assert (tmp_path / "op" / "configs" / "stack.json").exists()


# a lockstep run is the same whatever the load (test_reproducible.py), and the simulator stops at
# the budget, so this is one fixed trajectory to its last tick. Seed 1 with the learner of 4be94a1
# (session 7) masters the grasp at 80 and the push at 314: at 240 its push model was still
# slightly wrong in speed (fast - slow at contact -0.001), so the run goes to 330, with no early
# stop (which would end on a tick that depends on the load). With session 8's grasp rules seed 1
# masters the grasp at 81 and the push at 169. Before, with a stack that ticked on
# for 1-6 ticks while it stopped, the models stored at the exit varied with the load.
def test_bootstrap_short_run_explores_and_makes_virtual_goals(tmp_path: Path) -> None:
    exp = load_experiment(EXPERIMENTS["bootstrap"])
    exp.stop_when_retired = []
    result = run_experiment(exp, tmp_path / "bs", seed=1, progress=False, steps=330)
    assert result.complete
    data = result.timeline.to_data()
    drives = {d for t in data["ticks"] for d in t["drives"]}
    assert drives == {"novelty", "effectance"}
    assert _achieved(data, "G1"), "novelty exploration never reached a novel state"
    created = [e for e in data["motivation_events"] if e["kind"] == "virtual_goal_created"]
    assert created, "no unpredicted effect became a virtual goal in 120 steps"
    # the world model's error is normalized (1 = the whole change unpredicted): ~0 on the
    # ticks where nothing changed (effectance is not saturated by ordinary steps)
    from motive.recorder.ticks import by_tick

    wm = {tick: ms[-1] for tick, ms in by_tick(tmp_path / "bs" / "run.mcap")["policies/world_model"].items()}
    assert len(wm) >= 100 and all(0.0 <= d["error"] <= 1.0 for d in wm.values())
    quiet = []
    for t, d in wm.items():
        before = wm.get(t - 1)
        if before is not None and before["variables"] == d["variables"] and d["actual"]:
            change = max(abs(a - b) for a, b in zip(d["actual"], before["actual"], strict=True))
            if change < 0.012:  # nothing moved, no sensor changed
                quiet.append(d["error"])
    assert len(quiet) >= 20, len(quiet)
    # (measured: 0.68-0.94 of them; the rest are pushes or grasps the model expected and
    # that did not happen: it learns effects that are uncertain)
    assert sum(e < 0.3 for e in quiet) / len(quiet) >= 0.6, sorted(quiet)[-10:]
    # the executive learned a utility model for a virtual goal from the robot's own samples
    # and stored it in the run's LTM
    from experiments.bootstrap_report import learned_models

    models = learned_models(tmp_path / "bs")
    assert any(m["model"].stats.get("samples", 0) > 0 and m["origin"] == "virtual" for m in models), models
    # issue 7: a utility model trained on-line from the robot's own samples in the simulator
    # ranks states as Fig. 7 shows, checked on a grid over the (distance, speed) region the
    # robot experienced (the 95th percentiles of its samples): push highest at distance ~0
    # with a speed above 0, falling with distance, faster better at contact; grasp higher the
    # closer and the slower. Only models of goals reached at least 3 times count.
    from experiments.bootstrap_report import grasp_shape_ok, push_shape_ok
    from services.policies.utility import UtilityModel

    checks: dict[str, list[dict]] = {}
    for m in models:
        st = m["model"].stats
        if m["origin"] != "virtual" or st.get("reached", 0) < 3 or m["skill"] not in ("push", "grasp"):
            continue
        um = UtilityModel.from_model(m["model"])
        extent = (st["distance_p95"], st["gripper_speed_p95"])
        shape = push_shape_ok if m["skill"] == "push" else grasp_shape_ok
        checks.setdefault(m["skill"], []).append({"goal": m["goal"], "reached": st["reached"],
                                                  **shape(um.value, extent)})
    assert any(c["ok"] for c in checks.get("grasp", [])), json.dumps(checks)
    assert any(c["ok"] for c in checks.get("push", [])), json.dumps(checks)


@pytest.mark.slow
@pytest.mark.timeout(3600)  # ten runs of up to 800 steps, 1-3 min each; the default 300 s stopped it at seed 7
def test_bootstrap_learns_push_and_grasp_with_fig7_shapes(tmp_path: Path) -> None:
    """Issue 8 "bootstrap learns both skills" and issue 7's Fig. 7 ranking, on utility models
    trained from the robot's own samples in the simulator (the run's LTM), over seeds 1-10: a
    floor at what the code of session 9 measured (docs/experiments.md, bootstrap, session 9):
    push learned in 9 of 10, grasp in 9, both in 8 (all but 3: no push; 6: no grasp). Session
    8's code, with grasps that are pinches: 5, 7 and 5."""
    from experiments.bootstrap_report import bootstrap_summary

    exp = load_experiment(EXPERIMENTS["bootstrap"])
    push, grasp, both = set(), set(), set()
    for seed in range(1, 11):
        result = run_experiment(exp, tmp_path / f"bs-{seed}", seed=seed, progress=False)
        assert result.complete, seed
        summary = bootstrap_summary(result.timeline.to_data(), tmp_path / f"bs-{seed}")
        push |= {seed} if summary["push_learned"] else set()
        grasp |= {seed} if summary["grasp_learned"] else set()
        both |= {seed} if summary["push_learned"] and summary["grasp_learned"] else set()
    assert len(push) >= 9 and len(grasp) >= 9 and len(both) >= 8, (push, grasp, both)


def test_short_sweep_runs_parallel_stacks_and_the_energy_order_decides_the_light(tmp_path: Path) -> None:
    """The CI version of Fig. 9: `motive sweep`'s runner with two stacks in parallel (each its
    own namespace and port), cases b (c_energy > c_task) and c (c_task > c_energy) without
    operators, 140 steps: the table, the plot and the JSON are written, and the light is
    kept up in b and runs out in c (the robot cannot act in the dark and its task drive
    never lets the energy drive in). Margin 0.1: in c the energy drive may still press the
    switch now and then while the task has no goal for a tick and the light is above the
    skills' 0.15 (measured: c 0.19 over 110 steps in one run, 0.75-0.77 over 400 in the
    sweep); in 140 steps two such presses leave c at least ~0.14 dark, b stays ~0."""
    from experiments.sweep import run_sweep

    run_sweep(tmp_path, steps=140, seed=2, jobs=2, cases=["b", "c"], scenarios=["none"])
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert (tmp_path / "fig9.png").stat().st_size > 0 and (tmp_path / "table.md").exists()
    rows = {r["case"]: r for r in data["runs"]}
    assert set(rows) == {"b", "c"} and all(r["complete"] for r in rows.values()), json.dumps(rows)
    assert rows["b"]["measured"] == "assembles", json.dumps(rows)
    assert rows["c"]["dark_fraction"] > rows["b"]["dark_fraction"] + 0.1, json.dumps(rows)


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1.0, 0.9])
def test_the_energy_order_decides_whether_the_light_runs_out(tmp_path: Path, scale: float) -> None:
    """Cases b (c_energy > c_task) and c (c_task > c_energy) in the no-operator scenario:
    the law predicts the light is kept up in b and runs out in c, for any values with
    those orders (scale 0.9 changes every value, not the order; the values stay above
    c_novelty 0.6, the order among all the drives is what counts)."""
    exp = load_experiment(EXPERIMENTS["operational"])
    rows = {}
    for case in ("b", "c"):
        r = run_experiment(exp, tmp_path / case, seed=2, service_sets=case_overrides(case, "none", scale),
                           progress=False, steps=140)
        assert r.complete
        rows[case] = count_summary(r.timeline.to_data())
    assert predicted_behaviour(CASES["b"]) == "desired"
    assert predicted_behaviour(CASES["c"]) == "light_runs_out"
    # (margin: see the short sweep test above; 0.2 failed once at 110 steps, c 0.19 dark)
    assert rows["c"]["dark_fraction"] > rows["b"]["dark_fraction"] + 0.1, json.dumps(rows)


def _shifted_scenario(tmp_path: Path) -> Path:
    """The operational scenario with the operators, the button removal and the run-out
    moved (still inside the paper's reading: verifier ~85, collector ~200, 250, ~370)."""
    import yaml

    src = Path(__file__).resolve().parents[2] / "experiments/scenarios/operational.yaml"
    sc = yaml.safe_load(src.read_text())
    for op in sc["operators"]:
        shift = 8 if op["role"] == "verifier" else -8
        op["arrive"] = {"min": op["arrive"]["min"] + shift, "max": op["arrive"]["max"] + shift}
    for ev in sc["events"]:
        shift = -10 if ev["kind"] == "remove_button" else -12
        ev["at"] = {"min": ev["at"]["min"] + shift, "max": ev["at"]["max"] + shift}
    out = tmp_path / "operational_shifted.yaml"
    out.write_text(yaml.safe_dump(sc))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["seed2", "seed3-shifted", "seed5-shifted"])
def test_the_fig10_stages_hold_for_other_seeds_and_event_times(tmp_path: Path, variant: str) -> None:
    """Issue 8: every Fig. 10 stage in the 400-step operational run, for another seed and
    other operator arrival / button-removal / run-out times. Acceptance test: see
    docs/experiments.md for which stages were measured to hold. Seed 5 shifted: the light
    need comes while the collector is there, after the button's removal (G3 was
    "human_present" and already held: no request until the collector left)."""
    exp = load_experiment(EXPERIMENTS["operational"])
    exp.record = False
    seed = int(variant[4])
    sets: dict[str, list[str]] = {}
    if "shifted" in variant:
        sets["sim_baxter"] = [f"scenario={_shifted_scenario(tmp_path)}"]
    r = run_experiment(exp, tmp_path / variant, seed=seed, service_sets=sets, progress=False)
    assert r.complete
    summary = operational_summary(r.timeline.to_data())
    failed = {k: v for k, v in summary["stages"].items() if not v["ok"]}
    assert not failed, json.dumps(failed)
    if variant == "seed5-shifted":
        assert summary["stages"]["interrupted_for_light"]["arose"], summary["stages"]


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
    good = [dict(r, verified=3 if r["scenario"] in ("verifier", "both") else 0,
                 in_basket=2 if r["scenario"] in ("collector", "both") else 0) for r in ignore]
    assert measured_behaviour(good) == "desired"
    # a collector left without pieces is ignored even when the verifier was served
    half = [dict(r, verified=3 if r["scenario"] in ("verifier", "both") else 0) for r in ignore]
    assert measured_behaviour(half) == "mixed"
    # without operators there is nobody to ignore: "assembles", what the law predicts
    # there for every case whose light does not run out
    none_run = dict(ignore[0])
    assert run_behaviour(none_run) == "assembles"
    for case in ("a", "b", "e", "g"):
        assert predicted_behaviour(CASES[case], "none") == "assembles"
        assert case_agrees(case, [none_run])
    assert predicted_behaviour(CASES["c"], "none") == "light_runs_out"
    assert not case_agrees("c", [none_run])
    assert case_agrees("a", ignore) and not case_agrees("b", ignore) and case_agrees("b", good)
    assert case_agrees("d", dark) and not case_agrees("a", dark)


def test_the_simulator_stops_at_the_budget(tmp_path: Path) -> None:
    """Every process of a run ends on the same tick under any load: the lockstep clock stops
    at the step budget (the executive's stored models had been trained on a few ticks more or
    fewer, by how fast the stack stopped)."""
    from experiments.runner import prepare_stack

    exp = load_experiment(EXPERIMENTS["bootstrap"])
    stack = prepare_stack(exp, tmp_path / "run", 1, {"sim_baxter": ["max_ticks=7"]}, max_ticks=240)
    sets = {e.service: e.set for e in stack.services}
    assert sets["sim_baxter"][0] == "max_ticks=240" and sets["sim_baxter"][-1] == "max_ticks=7"
    assert not any(s.startswith("max_ticks") for name, ss in sets.items() if name != "sim_baxter" for s in ss)
