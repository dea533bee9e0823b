"""The scripted humans' behaviour: the verification operator, the collection operator and
the helper who answers help requests. Bodies are drawn by humans.py; this is the logic.

- verifier: arrives at its drawn tick; wants to see every piece that was in storage when
  it arrived (at least ``min_shown``; as many pieces, any of them; one of those that comes
  apart before it is shown is wanted no more); a piece counts as shown once, when the robot holds
  it up towards the humans (sim.py's show region) for ``show_dwell`` seconds while the
  verifier is in view. Satisfied:
  thumbs-up for ``leave_after_thumbs`` ticks, then it leaves.
- collector: arrives with the basket (put on the table at ``basket_xy``), waits until the
  basket holds ``basket_target`` pieces, thumbs-up, leaves taking the basket and its pieces.
- both leave unsatisfied after ``max_stay`` ticks.
- helper: comes ``delay_ticks`` after a help request; if the room is dark it turns the light
  on, and if no pair is left (no loose green or no loose orange brick: nothing more can be
  assembled) it brings ``helper_refill`` pairs; stays ``stay_ticks``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from services.sim_baxter.scenario import HelperSpec, OperatorSpec


@dataclass
class Operator:
    spec: OperatorSpec
    arrive_tick: int
    state: str = "waiting"  # waiting | present | satisfied | gone
    since: int = 0
    target: int = 0
    shown: set[str] = field(default_factory=set)
    expected: set[str] = field(default_factory=set)  # verifier: the pieces stored when it came

    @property
    def role(self) -> str:
        return self.spec.role

    @property
    def in_view(self) -> bool:
        return self.state in ("present", "satisfied")

    @property
    def thumbs_up(self) -> bool:
        return self.state == "satisfied"


@dataclass
class World:
    """What operators look at each tick (filled in by sim.py)."""

    stored: list[str]
    in_basket: list[str]
    dark: bool
    no_bricks: bool  # no pair of bricks left to assemble (pieces.no_pair)
    pieces: frozenset[str] | None = None  # the pieces that exist (None: all are still whole)


@dataclass
class Helper:
    spec: HelperSpec
    arrive_tick: int = -1
    leave_tick: int = -1
    in_view: bool = False


def tick_operator(op: Operator, k: int, w: World) -> list[tuple[str, dict]]:
    """Advance one operator to tick ``k``; returns (event kind, detail) pairs."""
    ev: list[tuple[str, dict]] = []
    s = op.spec
    if op.state == "waiting" and k >= op.arrive_tick:
        op.state, op.since = "present", k
        if op.role == "verifier":
            op.target = max(s.min_shown, len(w.stored))
            op.expected = set(w.stored)
            op.shown.clear()
        ev.append(("operator_arrived", {"role": op.role, "target": float(op.target or s.basket_target)}))
        if op.role == "collector":
            ev.append(("basket_brought", {"role": op.role}))
    elif op.state == "present":
        done = (len(op.shown) >= _wanted(op, w)) if op.role == "verifier" else len(w.in_basket) >= s.basket_target
        if done:
            op.state, op.since = "satisfied", k
            ev.append(("operator_satisfied", {"role": op.role}))
        elif k - op.since >= s.max_stay:
            op.state, op.since = "gone", k
            ev.append(("operator_left", {"role": op.role, "satisfied": 0.0}))
    elif op.state == "satisfied" and k - op.since >= s.leave_after_thumbs:
        op.state, op.since = "gone", k
        ev.append(("operator_left", {"role": op.role, "satisfied": 1.0}))
    return ev


def _wanted(op: Operator, w: World) -> int:
    """How many pieces the verifier still wants to see: its target, less the pieces stored
    at its arrival that came apart (fell over) before they were shown; they cannot be shown,
    and it waited for them until it left unsatisfied."""
    if w.pieces is None:
        return op.target
    gone = {g for g in op.expected if g not in w.pieces and g not in op.shown}
    return max(op.spec.min_shown, op.target - len(gone))


def show(op: Operator, piece: str) -> bool:
    """The robot shows ``piece`` to ``op``; True the first time it counts."""
    if op.role != "verifier" or op.state != "present" or piece in op.shown:
        return False
    op.shown.add(piece)
    return True


def request_help(h: Helper, k: int) -> bool:
    """A help request at tick ``k``; False if the helper is already coming or here."""
    if h.arrive_tick >= k or h.in_view:
        return False
    h.arrive_tick = k + h.spec.delay_ticks
    return True


def tick_helper(h: Helper, k: int, w: World) -> list[tuple[str, dict]]:
    ev: list[tuple[str, dict]] = []
    if not h.in_view and h.arrive_tick >= 0 and k >= h.arrive_tick:
        h.in_view, h.leave_tick, h.arrive_tick = True, k + h.spec.stay_ticks, -1
        ev.append(("operator_arrived", {"role": "helper"}))
        # the helper fixes whatever is wrong: a dim room and an empty table, both in one visit
        if w.dark:
            ev.append(("helper_light_on", {"role": "helper"}))
        if w.no_bricks:
            ev.append(("helper_brings_bricks", {"role": "helper"}))
        if not (w.dark or w.no_bricks):
            ev.append(("helper_nothing_to_do", {"role": "helper"}))
    elif h.in_view and k >= h.leave_tick:
        h.in_view = False
        ev.append(("operator_left", {"role": "helper"}))
    return ev
