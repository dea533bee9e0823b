"""``motive conformance``: check a running robot side (sim, bridge, replay) against the contract."""

from __future__ import annotations

import argparse
import logging
import sys

import msgspec

from motive import conformance
from motive.bus import Bus
from motive.service import add_bus_args, bus_config_from


def _parser() -> argparse.ArgumentParser:
    d = conformance.Options()
    p = argparse.ArgumentParser(
        prog="motive conformance",
        description=(
            "Check the running robot side against docs/contract.md: clock, every robot-side key at "
            "its rate with valid schemas, a joint command, a gripper command and the watchdog. "
            "Moves one joint of one arm a little and back. Exits 1 on any failure. In lockstep it "
            "acknowledges ticks as 'policies': do not run it next to a live policies service."
        ),
    )
    p.add_argument("--duration", type=float, default=d.duration,
                   help=f"minimum robot-time window of the rate measurement, s (default {d.duration:g})")
    p.add_argument("--timeout", type=float, default=d.timeout, help=f"wall-time limit, s (default {d.timeout:g})")
    p.add_argument("--first-clock-timeout", type=float, default=d.first_clock_timeout,
                   help="wall s to wait for the first tick")
    p.add_argument("--sides", default=",".join(d.sides), help="gripper/range sides expected")
    p.add_argument("--cameras", default=",".join(d.cameras), help="cameras expected")
    p.add_argument("--limb", default=d.limb, choices=["left", "right"], help="arm moved by the joint check")
    p.add_argument("--joint", default=d.joint, choices=list(conformance.ARM_JOINTS), help="joint moved")
    p.add_argument("--delta", type=float, default=d.delta, help="rad of the joint move")
    p.add_argument("--gripper-side", default=d.gripper_side, choices=["left", "right"])
    p.add_argument("--watchdog-timeout", type=float, default=d.watchdog_timeout,
                   help="the robot side's watchdog_timeout, s robot time")
    p.add_argument("--watchdog-velocity", type=float, default=d.watchdog_velocity,
                   help="rad/s of the last command before silence (0: a position command)")
    p.add_argument("--lockstep-hold", type=float, default=d.lockstep_hold,
                   help="wall s the ack is withheld to see that lockstep waits")
    p.add_argument("--rate-tolerance", type=float, default=d.rate_tolerance,
                   help="relative tolerance of the rates")
    p.add_argument("--max-loss", type=float, default=d.max_loss,
                   help="fraction of sensor samples that may be lost in transit")
    p.add_argument("--ack-as", default=d.ack_as, help="service name of the acks sent in lockstep")
    p.add_argument("--passive", action="store_true",
                   help="send no command, withhold no ack: check only the clock and the keys "
                        "(a replay, or a robot that must not move)")
    p.add_argument("--quiet", action="store_true", help="print the report only")
    add_bus_args(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        opts = msgspec.convert(
            {
                "duration": args.duration, "timeout": args.timeout,
                "first_clock_timeout": args.first_clock_timeout,
                "sides": [s for s in args.sides.split(",") if s],
                "cameras": [c for c in args.cameras.split(",") if c],
                "limb": args.limb, "joint": args.joint, "delta": args.delta,
                "gripper_side": args.gripper_side, "watchdog_timeout": args.watchdog_timeout,
                "watchdog_velocity": args.watchdog_velocity, "lockstep_hold": args.lockstep_hold,
                "rate_tolerance": args.rate_tolerance, "max_loss": args.max_loss, "passive": args.passive, "ack_as": args.ack_as,
            },
            conformance.Options,
        )
        bus_cfg = bus_config_from(args)
    except (msgspec.ValidationError, ValueError) as exc:
        print(f"motive conformance: bad arguments: {exc}", file=sys.stderr)
        return 2

    def progress(text: str) -> None:
        if not args.quiet:
            print(f"... {text}", file=sys.stderr, flush=True)

    try:
        bus = Bus(bus_cfg, "conformance")
    except Exception as exc:  # noqa: BLE001 - zenoh raises its own error types
        print(f"motive conformance: cannot open the bus on {','.join(bus_cfg.connect)}: {exc}",
              file=sys.stderr)
        return 2
    with bus:
        report = conformance.run(bus, opts, progress)
    print(report.text(), flush=True)
    return 0 if report.ok else 1
