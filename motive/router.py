"""``motive router``: a Zenoh router (zenoh-python in router mode) from a standard json5 config."""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
import threading
from pathlib import Path

import zenoh

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent / "deploy" / "zenoh" / "router.json5"
log = logging.getLogger("router")


def router_config(path: str | None, listen: list[str] | None) -> zenoh.Config:
    """The router config: the json5 file, with ``--listen`` replacing its endpoints."""
    conf = zenoh.Config.from_file(path) if path else zenoh.Config()
    conf.insert_json5("mode", '"router"')
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="motive router", description="Run the Zenoh router.")
    default = str(DEFAULT_CONFIG) if DEFAULT_CONFIG.exists() else None
    parser.add_argument("--config", default=default, help="zenohd-compatible json5 config")
    parser.add_argument("--listen", action="append", help="endpoint, e.g. tcp/127.0.0.1:7447")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s router[%(process)d] %(message)s")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        conf = router_config(args.config, args.listen)
        with zenoh.open(conf) as session:
            log.info("router %s listening (%s)", session.zid(), args.listen or args.config)
            stop.wait()
    except Exception:
        log.exception("router failed")
        os._exit(1)
    log.info("router stopped")
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
