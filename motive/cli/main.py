"""``motive``: one entry point, subcommands registered as data (module, function, help).

Each subcommand lives in its own module and is imported only when used, so
``motive topics`` never imports torch or pybullet.
"""

from __future__ import annotations

import importlib
import sys

# name -> (module, function, one-line help). The function takes argv (list[str]) and returns an int.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "router": ("motive.router", "main", "run the Zenoh router"),
    "up": ("motive.cli.stack", "up", "start the stack under the supervisor"),
    "down": ("motive.cli.stack", "down", "stop the stack"),
    "status": ("motive.cli.stack", "status", "liveliness and message rates of the services"),
    "topics": ("motive.cli.introspect", "topics", "keys seen, rate, schema"),
    "echo": ("motive.cli.introspect", "echo", "print decoded messages of a key"),
    "hz": ("motive.cli.introspect", "hz", "rate of a key"),
    "pub": ("motive.cli.introspect", "pub", "publish a message given as YAML"),
    "record": ("motive.cli.record", "record", "record keys to MCAP"),
    "play": ("motive.cli.record", "play", "publish an MCAP recording back"),
    "info": ("motive.cli.record", "info", "summarize an MCAP recording"),
    "contract": ("motive.cli.contract", "main", "print the schema tables of docs/contract.md"),
    "conformance": ("motive.cli.conformance", "main", "check a robot side against the contract"),
    "run": ("experiments.cli", "run", "run an experiment (bootstrap, operational)"),
    "sweep": ("experiments.cli", "sweep", "run the coefficient sweep (Fig. 9)"),
}


def usage() -> str:
    lines = ["usage: motive COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<12} {help_}" for name, (_, _, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        import difflib

        near = difflib.get_close_matches(name, COMMANDS, n=1)
        hint = f" (did you mean '{near[0]}'?)" if near else ""
        print(f"motive: unknown command '{name}'{hint}\n\n{usage()}", file=sys.stderr)
        return 2
    module, func, _ = COMMANDS[name]
    code = getattr(importlib.import_module(module), func)(rest)
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
