"""The stack file (deploy/*.yaml) and its translation into a supervisord configuration.

A stack lists the router and the services of one robot deployment. Services are picked
by their registered name (``SERVICES``), never by a dotted path from the file.
"""

from __future__ import annotations

import sys
from pathlib import Path

import msgspec

from motive import config as cfgmod

REPO = Path(__file__).resolve().parent.parent
DEFAULT_STACK = REPO / "deploy" / "stack.yaml"

# registered service name -> python module run with ``python -m``
SERVICES: dict[str, str] = {
    "sim_baxter": "services.sim_baxter",
    "baxter_bridge": "services.baxter_bridge",
    "perception": "services.perception",
    "motivation": "services.motivation",
    "ltm": "services.ltm",
    "policies": "services.policies",
    "recorder": "services.recorder",
}


class RestartPolicy(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """How the supervisor treats a process that exits (ros2/launch-style names)."""

    respawn: bool = True  # restart when it exits, whatever the code
    respawn_max_retries: int = 10  # give up after this many quick failures in a row
    startsecs: int = 1  # s a process must live to count as started
    sigterm_timeout: int = 10  # s between SIGTERM and SIGKILL on stop


class ServiceEntry(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """One process of the stack."""

    service: str  # a registered service name (see motive.stack.SERVICES)
    name: str = ""  # instance name (default: the service name)
    config: str = ""  # config file, relative to the repository root or absolute
    set: list[str] = msgspec.field(default_factory=list)  # config overrides KEY=VALUE
    restart: RestartPolicy = msgspec.field(default_factory=RestartPolicy)
    enabled: bool = True

    @property
    def instance(self) -> str:
        return self.name or self.service


class RouterEntry(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    config: str = "deploy/zenoh/router.json5"
    listen: str = "tcp/127.0.0.1:7447"


class StackBus(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    ns: str = "motive"
    robot: str = "baxter"


class StackFile(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """A deployment: router, namespace and services."""

    bus: StackBus = msgspec.field(default_factory=StackBus)
    router: RouterEntry = msgspec.field(default_factory=RouterEntry)
    services: list[ServiceEntry] = msgspec.field(default_factory=list)


def load_stack(path: str | Path, overrides: list[str] | None = None) -> StackFile:
    """Read and validate a stack file; unknown services are a ConfigError."""
    data = cfgmod.read_file(path)
    for ov in overrides or []:
        cfgmod.apply_override(data, ov)
    stack = cfgmod.convert(data, StackFile, str(path))
    seen: set[str] = set()
    for i, entry in enumerate(stack.services):
        if entry.service not in SERVICES:
            import difflib

            near = difflib.get_close_matches(entry.service, SERVICES, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise cfgmod.ConfigError(
                str(path), f"$.services[{i}].service", f"unknown service '{entry.service}'{hint}"
            )
        if entry.instance in seen:
            raise cfgmod.ConfigError(
                str(path), f"$.services[{i}].name", f"duplicate instance '{entry.instance}'"
            )
        seen.add(entry.instance)
    return stack


def resolve(path: str) -> str:
    p = Path(path)
    return str(p if p.is_absolute() else REPO / p)


# robot-side services that run a lockstep clock: their tick 0 waits for the stack's other services
LOCKSTEP_CLOCKS = ("sim_baxter",)


def stack_overrides(stack: StackFile, entry: ServiceEntry) -> list[str]:
    """The overrides a stack gives ``entry`` before the entry's own: a lockstep clock starts
    tick 0 once every other enabled service of the stack listens (``start_after``), so that
    none misses it and a run is the same under any load."""
    if entry.service not in LOCKSTEP_CLOCKS:
        return []
    others = [e.instance for e in stack.services if e.enabled and e is not entry]
    return [f"start_after=[{','.join(others)}]"]


def service_argv(entry: ServiceEntry, stack: StackFile | None = None) -> list[str]:
    """The command line of a service entry (with the overrides of its ``stack``, if given)."""
    argv = [sys.executable, "-m", SERVICES[entry.service]]
    if entry.config:
        argv += ["--config", resolve(entry.config)]
    for ov in (stack_overrides(stack, entry) if stack is not None else []) + entry.set:
        argv += ["--set", ov]
    return argv


def _quote(arg: str) -> str:
    if not arg or any(c in arg for c in " \t\"'%;"):
        return '"' + arg.replace("\\", "\\\\").replace('"', '\\"').replace("%", "%%") + '"'
    return arg


def supervisord_conf(stack: StackFile, run_dir: Path) -> str:
    """A supervisord configuration for ``stack`` with logs and socket under ``run_dir``."""
    run_dir = run_dir.resolve()
    logs = run_dir / "logs"
    env = {
        "MOTIVE_CONNECT": stack.router.listen,
        "MOTIVE_NS": stack.bus.ns,
        "MOTIVE_ROBOT": stack.bus.robot,
        "PYTHONUNBUFFERED": "1",
        "PYTHONPATH": str(REPO),
    }
    env_line = ",".join(f'{k}="{v}"' for k, v in env.items())
    lines = [
        "; generated by `motive up` from the stack file; do not edit",
        "[unix_http_server]",
        f"file={run_dir / 'supervisor.sock'}",
        "",
        "[supervisord]",
        f"logfile={logs / 'supervisord.log'}",
        f"pidfile={run_dir / 'supervisord.pid'}",
        f"directory={run_dir}",
        "loglevel=info",
        "",
        "[rpcinterface:supervisor]",
        "supervisor.rpcinterface_factory = supervisor.rpcinterface:make_main_rpcinterface",
        "",
        "[supervisorctl]",
        f"serverurl=unix://{run_dir / 'supervisor.sock'}",
        "",
    ]

    def program(name: str, argv: list[str], policy: RestartPolicy, priority: int) -> list[str]:
        return [
            f"[program:{name}]",
            "command=" + " ".join(_quote(a) for a in argv),
            f"environment={env_line}",
            f"directory={run_dir}",
            f"priority={priority}",
            "autostart=true",
            f"autorestart={'true' if policy.respawn else 'false'}",
            f"startsecs={policy.startsecs}",
            f"startretries={policy.respawn_max_retries}",
            "stopsignal=TERM",
            f"stopwaitsecs={policy.sigterm_timeout}",
            "stopasgroup=true",
            "killasgroup=true",
            "redirect_stderr=true",
            f"stdout_logfile={logs / (name + '.log')}",
            "stdout_logfile_maxbytes=20MB",
            "stdout_logfile_backups=2",
            "",
        ]

    router_argv = [sys.executable, "-m", "motive.router", "--listen", stack.router.listen]
    if stack.router.config:
        router_argv += ["--config", resolve(stack.router.config)]
    lines += program("router", router_argv, RestartPolicy(startsecs=1), 10)
    for i, entry in enumerate(stack.services):
        if entry.enabled:
            lines += program(entry.instance, service_argv(entry, stack), entry.restart, 100 + i)
    return "\n".join(lines)
