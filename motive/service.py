"""The base every Motive service runs on: config, logging, signals, bus, health token.

A service subclasses :class:`Service`, declares its config Struct and implements ``run``;
its ``__main__`` calls :func:`main`. The runner parses ``--config`` / ``--set`` / bus flags,
validates the config (errors name the file and the field), opens the bus in a ``with``
block, declares ``health/<name>``, runs until SIGTERM/SIGINT, closes everything and exits
without waiting on stray threads.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar

import msgspec

from motive import config as cfgmod
from motive.bus import Bus, BusConfig

C = TypeVar("C", bound=msgspec.Struct)


class Service(Generic[C]):
    """One Motive process. Subclasses set ``name`` and ``Config`` and implement ``run``."""

    name: ClassVar[str] = "service"
    Config: ClassVar[type[msgspec.Struct]]
    # True: ``run`` declares the liveliness token itself (``bus.declare_health()``) once it listens,
    # for a service that sets up in ``run``; a lockstep robot side starts tick 0 only then
    declares_health_in_run: ClassVar[bool] = False

    def __init__(self, config: C, bus: Bus) -> None:
        self.config = config
        self.bus = bus
        self.log = logging.getLogger(self.name)

    def run(self, stop: threading.Event) -> None:
        """The service's main loop; must return soon after ``stop`` is set."""
        raise NotImplementedError


def bus_from_env(base: BusConfig | None = None) -> BusConfig:
    """Bus config with the MOTIVE_CONNECT / MOTIVE_NS / MOTIVE_ROBOT / MOTIVE_MODE overrides."""
    b = base or BusConfig()
    data = msgspec.to_builtins(b)
    if os.environ.get("MOTIVE_CONNECT"):
        data["connect"] = os.environ["MOTIVE_CONNECT"].split(",")
    for env, key in (("MOTIVE_NS", "ns"), ("MOTIVE_ROBOT", "robot"), ("MOTIVE_MODE", "mode")):
        if os.environ.get(env):
            data[key] = os.environ[env]
    return cfgmod.convert(data, BusConfig, "environment")


def add_bus_args(parser: argparse.ArgumentParser) -> None:
    """The transport flags shared by every process (as zenoh-python's examples do)."""
    g = parser.add_argument_group("bus")
    g.add_argument("--connect", action="append", help="Zenoh endpoint to connect to (repeatable)")
    g.add_argument("--listen", action="append", help="Zenoh endpoint to listen on (repeatable)")
    g.add_argument("--mode", choices=["client", "peer"], help="Zenoh session mode")
    g.add_argument("--ns", help="key namespace (first key chunk)")
    g.add_argument("--robot", help="robot id (second key chunk)")


def bus_config_from(args: argparse.Namespace, data: dict[str, Any] | None = None) -> BusConfig:
    """Bus config: file section, then environment, then command-line flags."""
    base = cfgmod.convert(data or {}, BusConfig, "bus") if data else None
    bus = msgspec.to_builtins(bus_from_env(base))
    if args.connect:
        bus["connect"] = args.connect
    if args.listen:
        bus["listen"] = args.listen
    for key in ("mode", "ns", "robot"):
        if getattr(args, key):
            bus[key] = getattr(args, key)
    return cfgmod.convert(bus, BusConfig, "command line")


def setup_logging(name: str, level: str = "INFO") -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO),
        format=f"%(asctime)s {name}[%(process)d] %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
        force=True,
    )


def load_service_config(
    service_cls: type[Service[Any]], path: str | None, overrides: list[str]
) -> tuple[msgspec.Struct, dict[str, Any]]:
    """The validated service config and the raw ``bus`` section of the file."""
    data: dict[str, Any] = cfgmod.read_file(path) if path else {}
    for ov in overrides:
        cfgmod.apply_override(data, ov)
    bus_section = data.pop("bus", {}) or {}
    source = path or "<defaults>"
    return cfgmod.convert(data, service_cls.Config, source), bus_section


def main(service_cls: type[Service[Any]], argv: list[str] | None = None) -> int:
    """Run ``service_cls`` as a process; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog=f"python -m services.{service_cls.name}",
        description=(service_cls.__doc__ or service_cls.name).strip().splitlines()[0],
    )
    parser.add_argument("--config", help="service config file (YAML, TOML or JSON)")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config field"
    )
    parser.add_argument("--log-level", default=os.environ.get("MOTIVE_LOG_LEVEL", "INFO"))
    add_bus_args(parser)
    args = parser.parse_args(argv)
    setup_logging(service_cls.name, args.log_level)
    log = logging.getLogger(service_cls.name)
    try:
        config, bus_section = load_service_config(service_cls, args.config, args.set)
        bus_cfg = bus_config_from(args, bus_section)
    except cfgmod.ConfigError as exc:
        log.error("bad config: %s", exc)
        return 2

    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        log.info("received %s, stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    code = 0
    try:
        with Bus(bus_cfg, service_cls.name) as bus:
            service = service_cls(config, bus)
            if not service_cls.declares_health_in_run:
                bus.declare_health()
            log.info("up on %s (%s)", bus.keys.prefix, ",".join(bus_cfg.connect))
            try:
                service.run(stop)
            finally:
                close = getattr(service, "close", None)
                if close:
                    close()
                # closing a session can hang if the router goes away at the same moment
                _exit_if_stuck(log, CLOSE_TIMEOUT)
    except Exception:
        log.exception("service failed")
        code = 1
    log.info("stopped")
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # zenoh threads may linger after close; never hang at exit


CLOSE_TIMEOUT = 10.0  # s: a shutdown that takes longer is cut short with os._exit(3)


def _exit_if_stuck(log: logging.Logger, timeout: float) -> None:
    """Start a daemon timer that ends the process if the shutdown hangs."""

    def bail() -> None:
        log.error("shutdown hung for %.0f s (zenoh session close); exiting", timeout)
        logging.shutdown()
        os._exit(3)

    timer = threading.Timer(timeout, bail)
    timer.daemon = True
    timer.start()


def default_config_path(package_file: str, name: str = "config.yaml") -> str | None:
    """A service's embedded default config next to its package, if present."""
    p = Path(package_file).with_name(name)
    return str(p) if p.exists() else None
