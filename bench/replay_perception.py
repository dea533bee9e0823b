"""Replay a recorded run's robot-side sensors through this checkout's perception.

    python bench/replay_perception.py RUN_DIR_OR_MCAP [--set key=value ...] [--ticks A:B] [--show N]
        [--wrong N] [--config FILE] [--no-run-config] [--light-tol X]

Reads the run's ``run.mcap``, feeds every tick's sensor samples (ceiling and head camera
frames and infos, joints, both grippers and both range sensors) to a fresh
:class:`services.perception.percept.PerceptionCore` of the current checkout, as the perception
service does (the tick's last sample of each stream; a camera frame once, on the first tick
that sees it), and prints one row per percept scalar: the ticks compared, how many equal the
percept recorded in the run, the first tick that differs, and, where the simulator's truth has
a counterpart (``TRUTH``), on how many ticks the recorded and the replayed percept are wrong,
with the ticks the replay fixed and broke. ``--show N`` lists up to N ticks per scalar that
differ from the recording (recorded, replayed, truth), ``--wrong N`` up to N where the
replayed percept is wrong vs the truth.

Change perception, replay an existing run, and see at once which ticks changed and whether they
got closer to the truth, without running the whole stack. A lockstep run replays exactly: with
the code and config that recorded it, every scalar equals the recorded one on every tick
(tests/perception/test_replay_perception.py). What the percept changes would have changed in
the rest of the run (other actions, other frames) is not replayed: the frames are the run's.

Config: the run's own perception config (its ``configs/stack.json``: the service's ``config``
file and ``set`` list, read as the service runner reads them), or ``--config FILE`` instead,
or the defaults (``--no-run-config``); then the ``--set key=value`` overrides (dotted keys,
YAML values, e.g. ``--set objects.classes.orange_brick.s_min=220``), validated by
:mod:`motive.config` (an unknown field or a wrong type is an error naming it).

``--ticks A:B`` compares ticks A to B (either may be left out); perception keeps state from
tick to tick (tracks, remembered pieces, held counts), so the replay still starts at the
run's first tick and stops after B.

This is an offline developer tool: it reads the simulator's truth (``sim/truth``) to judge the
percept. The cognitive side never does (docs/contract.md); nothing here runs in a stack.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import msgspec

from motive import config as cfgmod
from motive import keys as K
from motive.messages import from_builtins
from motive.recorder.ticks import wire_messages
from motive.stack import load_stack, resolve
from services.perception.config import Config
from services.perception.percept import SCALARS, SIDES, Inputs, PerceptionCore

# A scalar's counterpart in the simulator's truth: (what it is, its value of a SimTruth given as
# plain data and the primary side). The other scalars have none (distances, speeds, the focus)
# or none as defined (``assembled`` excludes held and stored pieces; the truth counts all).
TRUTH: dict[str, tuple[str, Callable[[dict[str, Any], str], float]]] = {
    "light": ("light_level", lambda t, p: float(t["light_level"])),
    "human_present": ("humans_present != []", lambda t, p: float(bool(t["humans_present"]))),
    "verifier_present": (
        "verifier in humans_present",
        lambda t, p: float("verifier" in t["humans_present"]),
    ),
    "collector_present": (
        "collector in humans_present",
        lambda t, p: float("collector" in t["humans_present"]),
    ),
    "helper_present": (
        "helper in humans_present",
        lambda t, p: float("helper" in t["humans_present"]),
    ),
    "thumbs_up": ("thumbs_up != []", lambda t, p: float(bool(t["thumbs_up"]))),
    "holding": ("holding[primary]", lambda t, p: float(p in t.get("holding", {}))),
    "gripper_free": ("no holding[primary]", lambda t, p: float(p not in t.get("holding", {}))),
    "in_storage": ("stored > 0", lambda t, p: float(t["stored"] > 0)),
    "pieces_in_storage": ("stored", lambda t, p: float(t["stored"])),
    "pieces_in_basket": ("in_basket", lambda t, p: float(t["in_basket"])),
    "basket_present": (
        "a basket in objects",
        lambda t, p: float(any(o["cls"] == "basket" for o in t["objects"])),
    ),
    "bricks_on_table": ("bricks_on_table", lambda t, p: float(t["bricks_on_table"])),
    "button_present": ("button_present", lambda t, p: float(t["button_present"])),
}
LIGHT_TOL = 0.05  # |light - light_level| above this is wrong (a calibrated fit: within 0.005 in
# the operational run of docs/perception.md)
EQUAL_TOL = 1e-9  # replayed and recorded scalars closer than this are equal


@dataclass
class Replay:
    """What a replay produced: tick -> scalars, replayed, recorded and the truth's counterparts."""

    mcap: Path
    config: Config
    base: str  # where the config came from, before ``sets``
    sets: list[str]  # the overrides applied to it
    replayed: dict[int, dict[str, float]] = field(default_factory=dict)
    recorded: dict[int, dict[str, float]] = field(default_factory=dict)
    truth: dict[int, dict[str, float]] = field(default_factory=dict)
    errors: Counter[str] = field(default_factory=Counter)  # frames perception could not use
    seconds: float = 0.0  # wall time of the whole replay (reading the file included)
    step_seconds: float = 0.0  # of that, in PerceptionCore.step
    steps: int = 0  # ticks stepped (from the first: the ticks before ``ticks`` too)


@dataclass
class Row:
    """One scalar's comparison (``compare``)."""

    scalar: str
    ticks: int  # ticks with a replayed and a recorded percept
    equal: int  # of those, replayed == recorded
    first_diff: int | None
    diffs: list[tuple[int, float, float, float | None]]  # (tick, recorded, replayed, truth)
    wrong: list[tuple[int, float, float, float]] = field(default_factory=list)  # replayed wrong
    truth: str = ""  # the counterpart ("": none)
    judged: int = 0  # ticks with a truth too
    wrong_recorded: int = 0
    wrong_replayed: int = 0
    fixed: int = 0  # recorded wrong, replayed right
    broken: int = 0  # recorded right, replayed wrong


# --- config -------------------------------------------------------------------
def run_dir_of(path: str | Path) -> tuple[Path, Path | None]:
    """(the MCAP, the run directory or None) of a run directory or an MCAP file."""
    path = Path(path)
    if path.is_dir():
        return path / "run.mcap", path
    return path, path.parent if (path.parent / "configs" / "stack.json").exists() else None


def run_settings(run_dir: Path | None) -> tuple[str | None, list[str]]:
    """(config file, ``set`` list) of the run's perception service (``configs/stack.json``)."""
    stack = run_dir / "configs" / "stack.json" if run_dir else None
    if stack is None or not stack.exists():
        return None, []
    for entry in load_stack(stack).services:
        if entry.service == "perception" and entry.enabled:
            path = entry.config
            if path and not Path(path).is_absolute() and (run_dir / path).exists():
                return str(run_dir / path), list(entry.set)
            return (resolve(path) if path else None), list(entry.set)
    return None, []


def perception_config(
    config_file: str | None = None, run_sets: Iterable[str] = (), sets: Iterable[str] = ()
) -> Config:
    """The perception Config: ``config_file`` and ``run_sets`` as the service runner reads them
    (motive.service.load_service_config), then ``sets`` over that whole config, so that they
    may change one entry of a mapping (``objects.classes.orange_brick.s_min=220``; on the
    runner's command line that mapping would hold that entry alone). Raises ConfigError."""
    data: dict[str, Any] = cfgmod.read_file(config_file) if config_file else {}
    for s in run_sets:
        cfgmod.apply_override(data, s)
    cfg = cfgmod.convert(data, Config, config_file or "the run's perception config")
    sets = list(sets)
    if not sets:
        return cfg
    data = msgspec.to_builtins(cfg)
    for s in sets:
        cfgmod.apply_override(data, s)
    return cfgmod.convert(data, Config, "--set")


# --- replay -------------------------------------------------------------------
def _sources(cfg: Config) -> dict[str, tuple[str, type]]:
    """Input name -> (key relative to <ns>/<robot>/, schema) of every stream the core reads."""
    src = {
        "clock": K.CLOCK,
        "ceiling": (K.CAMERA_IMAGE, {"camera": cfg.ceiling}),
        "ceiling_info": (K.CAMERA_INFO, {"camera": cfg.ceiling}),
        "head": (K.CAMERA_IMAGE, {"camera": cfg.head}),
        "head_info": (K.CAMERA_INFO, {"camera": cfg.head}),
        "joints": K.JOINTS,
    }
    for side in SIDES:
        src[f"gripper_{side}"] = (K.GRIPPER, {"side": side})
        src[f"range_{side}"] = (K.RANGE, {"side": side})
    out = {}
    for name, kd in src.items():
        kd, params = kd if isinstance(kd, tuple) else (kd, {})
        out[name] = (kd.relative(**params), kd.schema)
    return out


def _ticks(
    messages: Iterable[tuple[str, int, Any]],
    keys: dict[str, str],
    last: int | None,
    on_other: Callable[[str, dict[str, Any]], None],
) -> Iterator[tuple[int, dict[str, Any]]]:
    """(tick, input name -> the tick's last sample) of the robot-side streams, in tick order,
    up to tick ``last``; every other message goes to ``on_other``. A tick is given once a
    message two ticks later is read (the recorder logs streams in threads of their own)."""
    name_of = {v: k for k, v in keys.items()}
    pending: dict[int, dict[str, Any]] = {}
    for key, _, data in messages:
        name = name_of.get(key)
        if name is None:
            if isinstance(data, dict):
                on_other(key, data)
            continue
        t = int(data["tick"])
        pending.setdefault(t, {})[name] = data
        for k in sorted(x for x in pending if x < t - 1):
            if last is not None and k > last:
                return
            yield k, pending.pop(k)
    for k in sorted(pending):
        if last is not None and k > last:
            return
        yield k, pending[k]


def replay(
    mcap: str | Path,
    sets: Iterable[str] = (),
    *,
    config_file: str | None = None,
    run_config: bool = True,
    ticks: tuple[int | None, int | None] = (None, None),
) -> Replay:
    """Replay ``mcap`` (or a run directory) through a fresh PerceptionCore.

    The config is ``config_file``, else the run's own (unless ``run_config`` is False), else
    the defaults; then ``sets``. ``ticks``: (first, last) tick kept in the result (None:
    open); the replay runs from the recording's first tick (perception's state) and stops
    after ``last``.
    """
    t0 = time.perf_counter()
    mcap, run_dir = run_dir_of(mcap)
    base_file, base_sets = run_settings(run_dir) if run_config and not config_file else (None, [])
    sets = list(sets)
    cfg = perception_config(config_file or base_file, base_sets, sets)
    if config_file:
        base = f"file {config_file}"
    elif run_config and run_dir is not None and (run_dir / "configs" / "stack.json").exists():
        base = f"the run's (file {base_file or '-'}, set {base_sets})"
    else:
        base = "the defaults"
    cv2.setNumThreads(cfg.cv_threads)  # as the service
    src = _sources(cfg)
    core = PerceptionCore(cfg)
    out = Replay(mcap=mcap, config=cfg, base=base, sets=sets)
    first, last = ticks

    def keep(k: int) -> bool:
        return (first is None or k >= first) and (last is None or k <= last)

    percept_key, truth_key = K.PERCEPT.relative(), K.SIM_TRUTH.relative()

    def other(key: str, data: dict[str, Any]) -> None:
        k = data.get("tick")
        if k is None or not keep(int(k)):
            return
        if key == percept_key:  # a tick processed twice (a re-published clock): the last
            out.recorded[int(k)] = {s: float(v) for s, v in data["scalars"].items()}
        elif key == truth_key:
            out.truth[int(k)] = {s: f(data, cfg.primary) for s, (_, f) in TRUTH.items()}

    latest: dict[str, Any] = {}  # input name -> the newest sample so far (the service's Latest)
    done: dict[str, int] = {}  # camera -> tick of the last frame passed (a frame is used once)
    for k, samples in _ticks(
        wire_messages(mcap), {n: key for n, (key, _) in src.items()}, last, other
    ):
        latest.update({n: from_builtins(d, src[n][1]) for n, d in samples.items()})
        clk = latest.get("clock")
        if "clock" not in samples or clk is None:
            continue  # no tick k (the recording began within it)
        inp = Inputs(clock=clk, joints=latest.get("joints"))
        for name in ("ceiling", "head"):
            img = latest.get(name)
            if img is not None and k - img.tick < cfg.stale_ticks and done.get(name) != img.tick:
                done[name] = img.tick
                setattr(inp, name, img)
                setattr(inp, f"{name}_info", latest.get(f"{name}_info"))
        for side in SIDES:
            if (g := latest.get(f"gripper_{side}")) is not None:
                inp.grippers[side] = g
            if (r := latest.get(f"range_{side}")) is not None:
                inp.ranges[side] = r
        s0 = time.perf_counter()
        percept = core.step(inp)
        out.step_seconds += time.perf_counter() - s0
        out.steps += 1
        if keep(k):
            out.replayed[k] = dict(percept.scalars)
    out.errors = Counter(core.errors)
    out.seconds = time.perf_counter() - t0
    return out


# --- comparison ---------------------------------------------------------------
def _wrong(scalar: str, value: float, truth: float, light_tol: float) -> bool:
    if scalar == "light":
        return abs(value - truth) > light_tol
    return not math.isclose(value, truth, abs_tol=EQUAL_TOL)


def compare(rep: Replay, light_tol: float = LIGHT_TOL) -> list[Row]:
    """One Row per scalar of the contract (percept.SCALARS), in its order."""
    ticks = sorted(set(rep.replayed) & set(rep.recorded))
    rows = []
    for s in SCALARS:
        both = [k for k in ticks if s in rep.replayed[k] and s in rep.recorded[k]]
        diffs = []
        for k in both:
            a, b = rep.recorded[k][s], rep.replayed[k][s]
            if not math.isclose(a, b, rel_tol=EQUAL_TOL, abs_tol=EQUAL_TOL):
                diffs.append((k, a, b, rep.truth.get(k, {}).get(s)))
        row = Row(s, len(both), len(both) - len(diffs), diffs[0][0] if diffs else None, diffs)
        if s in TRUTH:
            row.truth = TRUTH[s][0]
            for k in both:
                t = rep.truth.get(k, {}).get(s)
                if t is None:
                    continue
                row.judged += 1
                wa = _wrong(s, rep.recorded[k][s], t, light_tol)
                wb = _wrong(s, rep.replayed[k][s], t, light_tol)
                row.wrong_recorded += wa
                row.wrong_replayed += wb
                if wb:
                    row.wrong.append((k, rep.recorded[k][s], rep.replayed[k][s], t))
                row.fixed += wa and not wb
                row.broken += wb and not wa
        rows.append(row)
    return rows


def _v(x: float | None) -> str:
    return "-" if x is None else f"{x:g}" if x == int(x) else f"{x:.3f}"


def _listing(rows: list[Row], attr: str, n: int, what: str) -> list[str]:
    lines = []
    for r in rows:
        ticks = getattr(r, attr)
        if not ticks:
            continue
        shown = ", ".join(
            f"{k}: {_v(a)} -> {_v(b)}" + (f" (truth {_v(t)})" if t is not None else "")
            for k, a, b, t in ticks[:n]
        )
        more = f", ... {len(ticks) - n} more" if len(ticks) > n else ""
        lines.append(f"  {r.scalar}, {what} (tick: recorded -> replayed): {shown}{more}")
    return lines


def report(
    rep: Replay, rows: list[Row], show: int = 0, light_tol: float = LIGHT_TOL, wrong: int = 0
) -> str:
    """The table ``main`` prints; ``show``/``wrong``: up to that many ticks per scalar that
    differ from the recording / where the replay is wrong vs the truth."""
    lines = [
        f"replayed {len(rep.replayed)} ticks of {rep.mcap} in {rep.seconds:.1f} s ({rep.steps} "
        f"stepped, {1000 * rep.step_seconds / max(1, rep.steps):.0f} ms/tick in PerceptionCore.step)",
        f"config: {rep.base}" + (f", then --set {rep.sets}" if rep.sets else ""),
    ]
    if rep.errors:
        lines.append(f"frames perception could not use: {dict(rep.errors)}")
    lines += [
        f"wrong vs truth: recorded -> replayed (light: off by more than {light_tol}); "
        "fixed/broken: ticks the replay made right/wrong",
        "",
        f"{'scalar':<22} {'ticks':>5} {'=rec':>5} {'first':>6}  {'wrong vs truth':<16} {'fixed':>5} {'broken':>6}  truth",
    ]
    for r in rows:
        first = "-" if r.first_diff is None else str(r.first_diff)
        w = f"{r.wrong_recorded} -> {r.wrong_replayed}" if r.truth else ""
        fb = f"{r.fixed:>5} {r.broken:>6}" if r.truth else f"{'':>5} {'':>6}"
        lines.append(
            f"{r.scalar:<22} {r.ticks:>5} {r.equal:>5} {first:>6}  {w:<16} {fb}  {r.truth}".rstrip()
        )
    if show:
        lines += ["", "ticks that differ from the recording:"] + (
            _listing(rows, "diffs", show, "differs") or ["  none"]
        )
    if wrong:
        lines += ["", "ticks where the replayed percept is wrong vs the truth:"] + (
            _listing(rows, "wrong", wrong, "wrong") or ["  none"]
        )
    return "\n".join(lines)


def _range(text: str) -> tuple[int | None, int | None]:
    a, sep, b = text.partition(":")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected A:B, got {text!r}")
    try:
        return (int(a) if a else None, int(b) if b else None)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integer ticks A:B, got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a run directory (with run.mcap) or an MCAP file")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a perception config field (repeatable)",
    )
    ap.add_argument("--config", help="perception config file (instead of the run's)")
    ap.add_argument(
        "--no-run-config",
        action="store_true",
        help="start from the defaults, not from the run's perception config",
    )
    ap.add_argument(
        "--ticks",
        type=_range,
        default=(None, None),
        metavar="A:B",
        help="compare ticks A to B only (inclusive; either may be left out)",
    )
    ap.add_argument(
        "--show",
        type=int,
        default=0,
        metavar="N",
        help="list up to N ticks per scalar that differ from the recording",
    )
    ap.add_argument(
        "--wrong",
        type=int,
        default=0,
        metavar="N",
        help="list up to N ticks per scalar where the replay is wrong vs the truth",
    )
    ap.add_argument(
        "--light-tol",
        type=float,
        default=LIGHT_TOL,
        help="light is wrong when off the truth's light_level by more than this",
    )
    args = ap.parse_args(argv)
    mcap, _ = run_dir_of(args.run)
    if not mcap.exists():
        print(f"no recording at {mcap}", file=sys.stderr)
        return 2
    try:
        rep = replay(
            mcap,
            args.set,
            config_file=args.config,
            run_config=not args.no_run_config,
            ticks=args.ticks,
        )
    except cfgmod.ConfigError as exc:
        print(f"config: {exc}", file=sys.stderr)
        return 2
    if not rep.replayed:
        print(f"no ticks replayed from {mcap} (range {args.ticks})", file=sys.stderr)
        return 1
    print(report(rep, compare(rep, args.light_tol), args.show, args.light_tol, args.wrong))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
