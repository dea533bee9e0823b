"""The first tick at which two recordings of one seed differ, key by key.

    python bench/first_divergence.py runs/a/run.mcap runs/b/run.mcap [--skip sensors]

A lockstep run is reproducible from its seed (docs/contract.md section 5): two runs of one
seed, alone or side by side, should differ nowhere but in wall times. Keys are compared per
tick on their decoded messages, wall-time fields left out and floats rounded to 1e-4; the
output lists each key with the first tick that differs ("same" if none), earliest first.
Messages without a tick count as tick -1: the LTM's change feed always differs there (its
request ids are random).
Best-effort keys are not lossless outside lockstep, and the recorder may miss samples there:
``--skip sensors`` leaves the sensor streams out.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from motive.recorder.ticks import by_tick

WALL_FIELDS = {"wall_time", "stamp", "received_at"}


def per_tick(path: Path) -> dict[str, dict[int, list[Any]]]:
    """key (relative to <ns>/<robot>/) -> tick -> its messages, normalised."""
    return {key: {t: [_normalised(m) for m in ms] for t, ms in ticks.items()}
            for key, ticks in by_tick(path).items()}


def _normalised(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _normalised(v) for k, v in x.items() if k not in WALL_FIELDS}
    if isinstance(x, list):
        return [_normalised(v) for v in x]
    if isinstance(x, float):
        return round(x, 4)
    return x


def first_divergence(a: dict[str, dict[int, list[Any]]], b: dict[str, dict[int, list[Any]]],
                     skip: list[str]) -> list[tuple[int | None, str]]:
    rows = []
    for key in sorted(set(a) | set(b)):
        if any(s in key for s in skip):
            continue
        ticks = sorted(set(a.get(key, {})) | set(b.get(key, {})))
        first = next((t for t in ticks if a.get(key, {}).get(t) != b.get(key, {}).get(t)), None)
        rows.append((first, key))
    return sorted(rows, key=lambda r: (r[0] is None, r[0] or 0, r[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--skip", action="append", default=[], help="leave out keys containing this")
    args = ap.parse_args()
    for first, key in first_divergence(per_tick(args.a), per_tick(args.b), args.skip):
        print(f"{'same' if first is None else first:>6}  {key}")


if __name__ == "__main__":
    main()
