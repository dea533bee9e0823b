"""``motive run bootstrap|operational`` and ``motive sweep coefficients``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from motive import config as cfgmod
from motive.stack import REPO

EXPERIMENTS = {
    "operational": REPO / "experiments" / "operational" / "experiment.yaml",
    "bootstrap": REPO / "experiments" / "bootstrap" / "experiment.yaml",
}


def _service_sets(items: list[str]) -> dict[str, list[str]]:
    """``service:key=value`` -> {service: [key=value]}."""
    out: dict[str, list[str]] = {}
    for item in items:
        service, sep, assignment = item.partition(":")
        if not sep or "=" not in assignment:
            raise cfgmod.ConfigError("--service-set", item, "expected SERVICE:KEY=VALUE")
        out.setdefault(service, []).append(assignment)
    return out


def run(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="motive run", description="Run an experiment of the paper.")
    p.add_argument("experiment", choices=sorted(EXPERIMENTS))
    p.add_argument("--seed", type=int, help="seed of the run (default: the experiment file's)")
    p.add_argument("--steps", type=int, help="override the step budget")
    p.add_argument("--out", help="run directory (default runs/<experiment>-<seed>)")
    p.add_argument("--set", action="append", default=[], help="override an experiment-file field")
    p.add_argument("--service-set", action="append", default=[], metavar="SERVICE:KEY=VALUE",
                   help="override a service config field for this run")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)

    from experiments.runner import load_experiment, run_experiment

    try:
        exp = load_experiment(EXPERIMENTS[args.experiment], args.set)
        sets = _service_sets(args.service_set)
    except cfgmod.ConfigError as exc:
        print(f"motive run: {exc}", file=sys.stderr)
        return 2
    seed = exp.seed if args.seed is None else args.seed
    run_dir = Path(args.out) if args.out else REPO / "runs" / f"{args.experiment}-{seed}"
    result = run_experiment(exp, run_dir, seed, sets, progress=not args.no_progress, steps=args.steps)
    data = result.timeline.to_data()
    if args.experiment == "operational":
        from experiments.plots import plot_fig10
        from experiments.summary import operational_summary

        summary = operational_summary(data)
        plot_fig10(data, run_dir)
    else:
        from experiments.bootstrap_report import bootstrap_summary

        summary = bootstrap_summary(data, run_dir)
    summary.update(
        seed=seed, complete=result.complete, steps_done=result.steps_done,
        wall_seconds=round(result.wall_seconds, 1), real_time_factor=round(result.rtf, 2),
        startup_seconds=round(result.startup_seconds, 1),
        real_time_factor_ticking=round(result.rtf_ticking, 2),  # start-up and shutdown left out
        run_dir=str(run_dir), mcap=str(run_dir / "run.mcap") if exp.record else None,
    )
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: v for k, v in summary.items() if k != "stages"}, indent=2))
    if "stages" in summary:
        for name, st in summary["stages"].items():
            mark = "NOT" if not st["ok"] else "ok " if st.get("arose", True) else "n/a"
            print(f"  {mark} {name}{'' if st.get('arose', True) else ' (its situation did not arise)'}")
    print(f"run directory: {run_dir}")
    return 0 if result.complete else 1


def sweep(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="motive sweep", description="The Fig. 9 coefficient study.")
    p.add_argument("study", choices=["coefficients"])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--jobs", type=int, default=0, help="parallel stacks (default: cores available)")
    p.add_argument("--out", default=str(REPO / "runs" / "sweep"))
    p.add_argument("--cases", default="abcdefg", help="subset of the 7 cases (abcdefg, or a,b,...)")
    p.add_argument("--scenarios", default="none,verifier,collector,both")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply every coefficient (the law depends only on their order)")
    p.add_argument("--service-set", action="append", default=[], metavar="SERVICE:KEY=VALUE",
                   help="override a service config field in every run of the sweep")
    args = p.parse_args(argv)
    from experiments.sweep import run_sweep

    try:
        sets = _service_sets(args.service_set)
    except cfgmod.ConfigError as exc:
        print(f"motive sweep: {exc}", file=sys.stderr)
        return 2
    try:
        ok = run_sweep(
            out=Path(args.out), steps=args.steps, seed=args.seed, jobs=args.jobs,
            cases=list(args.cases.replace(",", "").strip()), scenarios=args.scenarios.split(","),
            scale=args.scale, extra_sets=sets,
        )
    except ValueError as exc:
        print(f"motive sweep: {exc}", file=sys.stderr)
        return 2
    return 0 if ok else 1
