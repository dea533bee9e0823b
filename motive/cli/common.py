"""Helpers shared by the CLI commands: bus from flags, key arguments, stop on signals."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from motive.bus import Bus, BusConfig
from motive.keys import KeyDef, KeySpace
from motive.service import add_bus_args, bus_config_from


def parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"motive {prog}", description=description)
    add_bus_args(p)
    return p


def bus_config(args: argparse.Namespace) -> BusConfig:
    return bus_config_from(args)


CLOSE_TIMEOUT = 10.0  # s a command waits for its Zenoh session to close before it gives up


def _close_hung(name: str) -> None:
    print(f"motive: the Zenoh session of '{name}' did not close within {CLOSE_TIMEOUT:.0f} s; "
          "exiting anyway", file=sys.stderr, flush=True)
    os._exit(3)


@contextmanager
def open_bus(args: argparse.Namespace, name: str) -> Iterator[Bus]:
    """A client bus from the flags / environment, closed on exit of the ``with`` block.

    Closing is guarded: a session whose close hangs (seen once with a router that went away
    at the same moment) ends the process with exit code 3 after CLOSE_TIMEOUT seconds, so a
    command never hangs.
    """
    bus = Bus(bus_config(args), name)
    try:
        yield bus
    finally:
        guard = threading.Timer(CLOSE_TIMEOUT, _close_hung, args=(name,))
        guard.daemon = True
        guard.start()
        try:
            bus.close()
        finally:
            guard.cancel()


def setup_logging(verbose: bool = False) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )


def stop_event() -> threading.Event:
    """An Event set by SIGINT or SIGTERM (so commands end cleanly and close their session)."""
    stop = threading.Event()

    def on_signal(_signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def resolve_expr(keys: KeySpace, arg: str) -> str:
    """An absolute key expression from a CLI key argument.

    ``sensors/joints`` is relative to ``<ns>/<robot>``; a key that already starts with the
    prefix, or one given with a leading ``/`` (``/other/robot/clock``), is taken as absolute.
    """
    arg = arg.strip()
    if arg.startswith("/"):
        return arg.lstrip("/")
    if arg == keys.prefix or arg.startswith(keys.prefix + "/"):
        return arg
    return f"{keys.prefix}/{arg}" if arg else keys.all()


def keydef_of(key: str) -> KeyDef | None:
    """The contract KeyDef of a concrete absolute key, whatever its ns/robot."""
    parts = key.split("/")
    if len(parts) < 3:
        return None
    try:
        return KeySpace(parts[0], parts[1]).match(key)
    except ValueError:
        return None
