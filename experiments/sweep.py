"""Fig. 9: 7 coefficient combinations x 4 scenarios, as parallel stacks.

The paper's law: behaviour depends only on the order of (task, human, energy):
- c_task > c_human: the robot assembles and ignores the operators (cases a, c, d);
- c_task > c_energy: the light runs out, few pieces assembled, none verified (c, d, f);
- otherwise (b, e, g): the desired behaviour.
Each run (a case in a scenario) is classified from what it measured and compared with
what the law predicts from the coefficients' order; a case agrees when every one of its
runs does.

Without operators (scenario ``none``) there is nobody to serve or to ignore: "ignores the
operators" and "desired" are the same behaviour there (the paper's robot assembles either
way), so both are read as ``assembles`` in that scenario and only the energy order
(``light_runs_out``) can be told apart. In the ``verifier`` scenario serving is showing
pieces, in ``collector`` filling the basket, in ``both`` either.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from experiments.cli import EXPERIMENTS

# The six strict orders of (task, human, energy) plus the tie human = energy > task.
CASES: dict[str, dict[str, float]] = {
    "a": {"energy": 1.0, "task": 0.95, "human": 0.85},
    "b": {"energy": 1.0, "human": 0.95, "task": 0.85},
    "c": {"task": 1.0, "energy": 0.95, "human": 0.85},
    "d": {"task": 1.0, "human": 0.95, "energy": 0.85},
    "e": {"human": 1.0, "energy": 0.95, "task": 0.85},
    "f": {"human": 1.0, "task": 0.95, "energy": 0.85},
    "g": {"human": 0.95, "energy": 0.95, "task": 0.85},
}
# which operators appear in each scenario of Fig. 9
SCENARIOS: dict[str, list[str]] = {
    "none": [],
    "verifier": ["verifier"],
    "collector": ["collector"],
    "both": ["verifier", "collector"],
}


DARK_LIMIT = 0.25  # the light ran out: dark (light < 0.3) more than a quarter of the run


def predicted_behaviour(c: dict[str, float], scenario: str = "both") -> str:
    """What the law predicts from the coefficients' order (in ``scenario``)."""
    if c["task"] > c["energy"]:
        return "light_runs_out"
    if not SCENARIOS[scenario]:
        return "assembles"  # no operator to serve or to ignore
    if c["task"] > c["human"]:
        return "ignores_operators"
    return "desired"


def run_behaviour(row: dict[str, Any]) -> str:
    """Classify one run from what it measured (not from the order).

    The light runs out: dark more than ``DARK_LIMIT`` of the run. The paper's consequences
    (about two pieces, none verified) are reported next to it, not required: they need
    darkness to cost the robot its sight (the sim's camera noise). Otherwise, with operators
    present, no piece shown and none in the basket: the operators were ignored.
    """
    if row["dark_fraction"] > DARK_LIMIT:
        return "light_runs_out"
    if not SCENARIOS[row["scenario"]]:
        return "assembles"
    if row["verified"] + row["in_basket"] == 0:
        return "ignores_operators"
    return "desired"


def measured_behaviour(rows: list[dict[str, Any]]) -> str:
    """A case's behaviour over its runs: the one all of them show (``assembles`` without
    operators is compatible with ``desired`` and ``ignores_operators``), else ``mixed``."""
    kinds = {run_behaviour(r) for r in rows}
    if len(kinds) == 2 and "assembles" in kinds and kinds & {"desired", "ignores_operators"}:
        kinds.discard("assembles")
    return kinds.pop() if len(kinds) == 1 else "mixed"


def case_agrees(case: str, rows: list[dict[str, Any]]) -> bool:
    """The law holds for a case when each of its runs shows what it predicts there."""
    return all(run_behaviour(r) == predicted_behaviour(CASES[case], r["scenario"]) for r in rows)


def case_overrides(case: str, scenario: str, scale: float) -> dict[str, list[str]]:
    coeffs = CASES[case]
    sets = {"motivation": [f"coefficients.{k}={v * scale:.6g}" for k, v in coeffs.items()]}
    roles = SCENARIOS[scenario]
    sets["sim_baxter"] = [f"operators={json.dumps(roles)}"]
    return sets


def run_sweep(
    out: Path, steps: int, seed: int, jobs: int, cases: list[str], scenarios: list[str],
    scale: float = 1.0, extra_sets: dict[str, list[str]] | None = None,
) -> bool:
    from experiments.plots import plot_fig9
    from experiments.runner import load_experiment, run_experiment
    from experiments.summary import count_summary

    unknown = [c for c in cases if c not in CASES]
    if unknown:
        raise ValueError(f"unknown case(s) {unknown}; the cases are {sorted(CASES)}")
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown:
        raise ValueError(f"unknown scenario(s) {unknown}; the scenarios are {sorted(SCENARIOS)}")
    exp = load_experiment(EXPERIMENTS["operational"])
    exp.record = False
    jobs = jobs or max(1, len(os.sched_getaffinity(0)))
    out.mkdir(parents=True, exist_ok=True)
    work = [(c, s) for c in cases for s in scenarios]
    rows: list[dict[str, Any]] = []

    def one(case: str, scenario: str) -> dict[str, Any]:
        sets = case_overrides(case, scenario, scale)
        for service, assignments in (extra_sets or {}).items():
            sets.setdefault(service, []).extend(assignments)
        result = run_experiment(
            exp, out / f"{case}-{scenario}", seed, sets,
            progress=False, steps=steps,
        )
        row = {"case": case, "scenario": scenario, **count_summary(result.timeline.to_data()),
               "wall_seconds": round(result.wall_seconds, 1), "complete": result.complete}
        row["predicted"] = predicted_behaviour(CASES[case], scenario)
        row["measured"] = run_behaviour(row)
        print(f"case {case} {scenario:<9} assembled {row['assembled']:>2} verified "
              f"{row['verified']:>2} basket {row['in_basket']:>2} dark {row['dark_fraction']:.2f} "
              f"({row['wall_seconds']} s)", flush=True)
        return row

    with ThreadPoolExecutor(jobs) as pool:
        futures = [pool.submit(one, c, s) for c, s in work]
        for f in as_completed(futures):
            rows.append(f.result())
    rows.sort(key=lambda r: (r["case"], scenarios.index(r["scenario"])))
    table = []
    law_holds = True
    for case in cases:
        case_rows = [r for r in rows if r["case"] == case]
        pred = predicted_behaviour(CASES[case])
        meas = measured_behaviour(case_rows)
        agrees = case_agrees(case, case_rows)
        law_holds &= agrees
        table.append({"case": case, "coefficients": CASES[case], "predicted": pred,
                      "measured": meas, "agrees": agrees,
                      "runs_agreeing": sum(r["predicted"] == r["measured"] for r in case_rows),
                      "runs": len(case_rows)})
    (out / "sweep.json").write_text(json.dumps({"runs": rows, "cases": table, "law_holds": law_holds,
                                                "scale": scale, "service_sets": extra_sets or {}}, indent=2))
    plot_fig9(rows, out / "fig9.png")
    lines = ["| case | scenario | task | human | energy | predicted | measured | assembled | verified "
             "| basket | dark fraction |", "|---|---|---|---|---|---|---|---:|---:|---:|---:|"]
    for r in rows:
        c = CASES[r["case"]]
        lines.append(f"| {r['case']} | {r['scenario']} | {c['task']} | {c['human']} | {c['energy']} "
                     f"| {r['predicted']} | {r['measured']}"
                     f"{'' if r['predicted'] == r['measured'] else ' (DISAGREES)'} "
                     f"| {r['assembled']} | {r['verified']} | {r['in_basket']} | {r['dark_fraction']:.2f} |")
    lines += ["", "| case | task | human | energy | predicted | measured | runs agreeing | assembled "
              "| verified | basket | dark fraction |", "|---|---|---|---|---|---|---:|---:|---:|---:|---:|"]
    for t in table:
        c = t["coefficients"]
        rs = [r for r in rows if r["case"] == t["case"]]
        dark = sum(r["dark_fraction"] for r in rs) / max(1, len(rs))
        lines.append(f"| {t['case']} | {c['task']} | {c['human']} | {c['energy']} | {t['predicted']} "
                     f"| {t['measured']}{'' if t['agrees'] else ' (DISAGREES)'} "
                     f"| {t['runs_agreeing']}/{t['runs']} | {sum(r['assembled'] for r in rs)} | {sum(r['verified'] for r in rs)} "
                     f"| {sum(r['in_basket'] for r in rs)} | {dark:.2f} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"law holds for all cases: {law_holds}")
    return law_holds
