"""``motive record``, ``motive play``, ``motive info``: MCAP recordings of the bus."""

from __future__ import annotations

import sys
import time

from motive.cli import common


def record(argv: list[str]) -> int:
    p = common.parser("record", "Record keys of the bus to an MCAP file (chunked, zstd, indexed).")
    p.add_argument("keys", nargs="*", help="key expressions relative to <ns>/<robot> (default: all)")
    p.add_argument("-o", "--output", required=True, help="the .mcap file to write")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds")
    p.add_argument("--queue", type=int, default=10000, help="samples queued before dropping")
    p.add_argument("--image-format", choices=["jpeg", "png", "none"], default="jpeg",
                   help="format of the foxglove.CompressedImage view of rgb8 images")
    p.add_argument("--no-json", action="store_true", help="write only the MessagePack channels")
    p.add_argument("--name", default="recorder", help="liveliness token health/<name>")
    p.add_argument("--report", type=float, default=5.0, help="seconds between progress lines")
    args = p.parse_args(argv)
    common.setup_logging()
    from motive.recorder import Recorder

    stop = common.stop_event()
    with common.open_bus(args, args.name) as bus:
        exprs = [common.resolve_expr(bus.keys, k) for k in args.keys] or [bus.keys.all()]
        rec = Recorder(bus, args.output, exprs, queue_size=args.queue,
                       image_format=args.image_format, json_views=not args.no_json)
        with rec:
            bus.declare_health(args.name)
            print(f"recording {', '.join(exprs)} -> {args.output}", file=sys.stderr, flush=True)
            deadline = time.monotonic() + args.duration if args.duration > 0 else None
            next_report = time.monotonic() + args.report
            while not stop.is_set():
                now = time.monotonic()
                if deadline is not None and now >= deadline:
                    break
                timeout = min(x for x in (deadline, next_report) if x is not None) - now
                if stop.wait(max(0.01, timeout)):
                    break
                if args.report > 0 and time.monotonic() >= next_report:
                    next_report += args.report
                    print(f"record: {rec.stats.summary()}, queued {rec.queued()}",
                          file=sys.stderr, flush=True)
        print(f"record: done: {rec.stats.summary()}", file=sys.stderr, flush=True)
    return 0


def play(argv: list[str]) -> int:
    p = common.parser(
        "play",
        "Publish the MessagePack channels of a recording with their original timing. "
        "--ns / --robot remap the recorded keys into another namespace.",
    )
    p.add_argument("file", help="the .mcap recording")
    p.add_argument("--speed", type=float, default=1.0, help="time factor (2: twice as fast)")
    p.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    p.add_argument("--keys", nargs="+", default=[],
                   help="only these key expressions (relative to the recording's <ns>/<robot>)")
    p.add_argument("--robot-side", action="store_true",
                   help="act as the robot side: play only the robot-side keys (clock, sensors) "
                        "into the bus's <ns>/<robot> (flags or MOTIVE_NS / MOTIVE_ROBOT)")
    args = p.parse_args(argv)
    if args.robot_side:
        from motive.keys import ROBOT_SIDE_KEYS

        args.keys = list(args.keys) + [
            kd.relative(**{name: "*" for name in kd.params}) for kd in ROBOT_SIDE_KEYS
        ]
    common.setup_logging()
    from mcap.exceptions import McapError

    from motive.keys import KeySpace
    from motive.recorder import Player, recording_prefix

    try:
        prefix = recording_prefix(args.file)
    except (OSError, McapError) as exc:
        print(f"motive play: {args.file}: {exc or type(exc).__name__}", file=sys.stderr)
        return 2
    filters = []
    if args.keys:
        if prefix is None:
            print(f"motive play: {args.file}: cannot tell its namespace", file=sys.stderr)
            return 2
        ks = KeySpace(*prefix)
        filters = [common.resolve_expr(ks, k) for k in args.keys]
    stop = common.stop_event()
    with common.open_bus(args, "player") as bus:
        ns, robot = args.ns, args.robot
        if args.robot_side:  # serve the keys of the bus's deployment, whatever the recording's
            ns, robot = ns or bus.config.ns, robot or bus.config.robot
        player = Player(bus, args.file, speed=args.speed, loop=args.loop, keys=filters,
                        ns=ns, robot=robot)
        try:
            stats = player.run(stop)
        except (OSError, ValueError, McapError) as exc:
            print(f"motive play: {exc or type(exc).__name__}", file=sys.stderr)
            return 2
        print(f"play: published {stats.published} messages on {len(stats.per_key)} keys in "
              f"{stats.elapsed:.2f} s ({stats.loops} loop(s)), max lag {stats.max_lag * 1e3:.1f} ms",
              file=sys.stderr, flush=True)
    return 0


def info(argv: list[str]) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="motive info", description="Summarize an MCAP recording.")
    p.add_argument("file")
    args = p.parse_args(argv)
    from mcap.exceptions import McapError

    from motive.recorder import format_info, read_info

    try:
        print(format_info(read_info(args.file)))
    except (OSError, ValueError, McapError) as exc:
        print(f"motive info: {exc}", file=sys.stderr)
        return 2
    return 0
