"""An independent Motive client: plain zenoh-python, plain msgpack, and docs/contract.md.

It imports nothing of Motive. From the contract page it reads the key table (every key whose
QoS is ``latest`` or ``reliable``) and the field table of every schema, subscribes to every
such key (``<param>`` chunks become ``*``) and checks each sample: a MessagePack map whose
``schema`` is the one the contract names for the key, with every required field present and
of the documented type (nested schemas checked the same way). It also lists the liveliness
tokens ``health/*``.

    python tests/cli/independent_client.py --contract docs/contract.md \
        --connect tcp/127.0.0.1:7447 --ns motive --robot baxter --timeout 20

Prints ``READY`` once subscribed, then one JSON report line; exits 0 when every key got at
least one sample and every sample fitted.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import threading

import msgpack
import zenoh

CELL = re.compile(r"(?<!\\)\|")


def cells(line: str) -> list[str]:
    return [c.strip().replace("\\|", "|") for c in CELL.split(line.strip())[1:-1]]


def parse_contract(text: str) -> tuple[dict[str, str], dict[str, dict[str, tuple[str, bool]]]]:
    """(key template -> schema name, schema name -> {field: (type, required)}).

    Topics are the rows of a key table whose QoS column says ``latest`` or ``reliable``, and
    rows that describe a key as ``topic `motive/X`, reliable`` (section 7).
    """
    keys: dict[str, str] = {}
    schemas: dict[str, dict[str, tuple[str, bool]]] = {}
    current: str | None = None
    for line in text.splitlines():
        head = re.match(r"^###\s+`(motive/\w+)`", line)
        if head:
            current = head.group(1)
            schemas[current] = {}
            continue
        if line.startswith("#"):
            current = None
        if not line.startswith("|"):
            continue
        row = cells(line)
        if len(row) >= 3 and row[2] in ("latest", "reliable"):
            key = re.fullmatch(r"`([^`]+)`", row[0])
            schema = re.fullmatch(r"`(motive/\w+)`", row[1])
            if key and schema:
                keys[key.group(1)] = schema.group(1)
        elif len(row) >= 2 and (
            topic := re.search(r"topic `(motive/\w+)`, (?:reliable|latest)", row[1])
        ):  # a topic among the queries of a service's key table (e.g. ltm/changes)
            key = re.fullmatch(r"`([^`]+)`", row[0])
            if key:
                keys[key.group(1)] = topic.group(1)
        elif current and len(row) >= 3:
            name = re.fullmatch(r"`(\w+)`", row[0])
            if name:
                schemas[current][name.group(1)] = (row[1], row[2].startswith("yes"))
    return keys, schemas


def split_top(text: str, sep: str) -> list[str]:
    """Split at ``sep`` outside brackets."""
    out, depth, cur = [], 0, ""
    i = 0
    while i < len(text):
        ch = text[i]
        depth += ch == "["
        depth -= ch == "]"
        if depth == 0 and text.startswith(sep, i):
            out.append(cur.strip())
            cur = ""
            i += len(sep)
            continue
        cur += ch
        i += 1
    out.append(cur.strip())
    return out


class Checker:
    def __init__(self, schemas: dict[str, dict[str, tuple[str, bool]]]) -> None:
        self.schemas = schemas

    def message(self, value: object, schema: str, where: str = "$") -> list[str]:
        if not isinstance(value, dict):
            return [f"{where}: not a map"]
        if value.get("schema") != schema:
            return [f"{where}.schema: {value.get('schema')!r}, expected {schema!r}"]
        if not isinstance(value.get("v"), int):
            return [f"{where}.v: missing or not an int"]
        fields = self.schemas.get(schema)
        if fields is None:
            return [f"{where}: schema {schema} not documented in the contract"]
        errors = []
        for name, (typ, required) in fields.items():
            if name not in value:
                if required:
                    errors.append(f"{where}.{name}: required field missing")
                continue
            errors += self.value(value[name], typ, f"{where}.{name}")
        return errors

    def value(self, v: object, typ: str, where: str) -> list[str]:
        typ = typ.strip()
        alts = split_top(typ, "|")
        if len(alts) > 1:
            for alt in alts:
                if not self.value(v, alt, where):
                    return []
            return [f"{where}: {v!r:.40} is none of {typ}"]
        nested = re.fullmatch(r"`?(motive/\w+)`?", typ)
        if nested:
            return self.message(v, nested.group(1), where)
        lit = re.fullmatch(r"'(.*)'", typ)
        if lit:
            return [] if v == lit.group(1) else [f"{where}: {v!r} != {typ}"]
        m = re.fullmatch(r"list\[(.*)\]", typ)
        if m:
            if not isinstance(v, list):
                return [f"{where}: not a list"]
            return [e for i, x in enumerate(v) for e in self.value(x, m.group(1), f"{where}[{i}]")]
        m = re.fullmatch(r"map\[(.*)\]", typ)
        if m:
            if not isinstance(v, dict):
                return [f"{where}: not a map"]
            _kt, vt = split_top(m.group(1), ",")
            return [e for k, x in v.items() for e in self.value(x, vt, f"{where}[{k!r}]")]
        simple = {
            "int": lambda x: isinstance(x, int) and not isinstance(x, bool),
            "float": lambda x: isinstance(x, int | float) and not isinstance(x, bool),
            "str": lambda x: isinstance(x, str),
            "bool": lambda x: isinstance(x, bool),
            "bytes": lambda x: isinstance(x, bytes),
            "Any": lambda x: True,
            "None": lambda x: x is None,
        }
        if typ in simple:
            return [] if simple[typ](v) else [f"{where}: {type(v).__name__} is not {typ}"]
        return [f"{where}: the contract type {typ!r} is not understood"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--contract", required=True)
    ap.add_argument("--connect", required=True)
    ap.add_argument("--ns", default="motive")
    ap.add_argument("--robot", default="baxter")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()
    with open(args.contract, encoding="utf-8") as f:
        keys, schemas = parse_contract(f.read())
    checker = Checker(schemas)
    lock = threading.Lock()
    report = {k: {"schema": s, "received": 0, "ok": 0, "errors": []} for k, s in keys.items()}
    done = threading.Event()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")

    def handler(template: str):  # noqa: ANN202
        def on_sample(sample: zenoh.Sample) -> None:
            try:
                data = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
                errors = checker.message(data, keys[template])
            except Exception as exc:  # noqa: BLE001
                errors = [f"not MessagePack: {exc}"]
            with lock:
                r = report[template]
                r["received"] += 1
                if errors:
                    r["errors"] = (r["errors"] + [f"{sample.key_expr}: {e}" for e in errors])[:5]
                else:
                    r["ok"] += 1
                if all(x["ok"] for x in report.values()):
                    done.set()

        return on_sample

    with zenoh.open(conf) as session:
        subs = []
        for template in keys:
            expr = re.sub(r"<\w+>", "*", f"{args.ns}/{args.robot}/{template}")
            subs.append(session.declare_subscriber(expr, handler(template)))
        print("READY", flush=True)
        done.wait(args.timeout)
        alive = sorted(
            str(r.ok.key_expr).rsplit("/", 1)[-1]
            for r in session.liveliness().get(f"{args.ns}/{args.robot}/health/*", timeout=2.0)
            if r.ok is not None
        )
        for s in subs:
            s.undeclare()
    with lock:
        ok = all(r["ok"] and not r["errors"] for r in report.values())
        print(json.dumps({"keys": report, "alive": alive, "ok": ok}), flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
