"""A client written from docs/contract.md alone (plain zenoh + msgpack) decodes every key."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import time

import pytest

from motive import keys as K
from motive.keys import QoS
from motive.testing import REPO, Stack
from tests.cli.examples import example

pytestmark = pytest.mark.multiprocess
CLIENT = REPO / "tests" / "cli" / "independent_client.py"
CONTRACT = REPO / "docs" / "contract.md"
PARAMS = {"side": "right", "limb": "head", "camera": "ceiling", "service": "policies"}
TOPICS = [kd for kd in K.ALL_KEYS if kd.qos in (QoS.LATEST, QoS.RELIABLE)]


def test_client_imports_only_zenoh_msgpack_and_stdlib() -> None:
    tree = ast.parse(CLIENT.read_text())
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    third_party = names - set(sys.stdlib_module_names) - {"__future__"}
    assert third_party == {"zenoh", "msgpack"}


def test_contract_lists_every_topic_key_of_the_code() -> None:
    sys.path.insert(0, str(CLIENT.parent))
    try:
        from independent_client import parse_contract  # type: ignore[import-not-found]
    finally:
        sys.path.pop(0)
    text = CONTRACT.read_text()
    keys, _ = parse_contract(text)
    code = {kd.template.replace("{", "<").replace("}", ">"): kd.schema.SCHEMA for kd in TOPICS}  # type: ignore[union-attr]
    missing = sorted(set(code) - set(keys))
    assert not missing, f"topic keys of motive/keys.py absent from docs/contract.md: {missing}"
    assert {k: keys[k] for k in code} == code


def test_independent_client_decodes_every_contract_key(stack: Stack) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-I", str(CLIENT), "--contract", str(CONTRACT), "--connect", stack.endpoint,
         "--ns", stack.ns, "--robot", stack.robot, "--timeout", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd="/",
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "READY", proc.stderr.read() if proc.stderr else ""
        with stack.bus("source") as bus:
            bus.declare_health("independent-probe")
            for _ in range(10):  # a few rounds: latest keys are best effort
                for kd in TOPICS:
                    params = {p: PARAMS.get(p, "x") for p in kd.params}
                    bus.publish(kd, example(kd.schema), **params)  # type: ignore[arg-type]
                if proc.poll() is not None:
                    break
                time.sleep(0.2)
            out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    report = json.loads(out.strip().splitlines()[-1])
    bad = {k: r for k, r in report["keys"].items() if not r["ok"] or r["errors"]}
    assert not bad, json.dumps(bad, indent=1) + err
    assert "independent-probe" in report["alive"]
    assert proc.returncode == 0
