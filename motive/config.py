"""Declarative, validated configuration: load YAML/TOML/JSON into msgspec Structs."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration that does not validate; names the file and the field."""

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source, self.field, self.reason = source, field, reason
        super().__init__(f"{source}: {field}: {reason}")


def read_file(path: str | Path) -> dict[str, Any]:
    """Parse a YAML, TOML or JSON file into a dict."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), "$", f"cannot read: {exc.strerror}") from None
    try:
        if path.suffix == ".toml":
            data = tomllib.loads(text)
        elif path.suffix == ".json":
            data = json.loads(text)
        else:
            data = yaml.safe_load(text)
    except (yaml.YAMLError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(str(path), "$", f"not valid {path.suffix.lstrip('.') or 'yaml'}: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "$", "the top level must be a mapping")
    return data


def convert(data: Any, config_type: type[T], source: str = "<config>") -> T:
    """Validate plain data against ``config_type``; errors name ``source`` and the field."""
    try:
        return msgspec.convert(data, config_type, strict=False)
    except msgspec.ValidationError as exc:
        text = str(exc)
        field = "$"
        if " - at `" in text:
            text, _, loc = text.partition(" - at `")
            field = loc.rstrip("`")
        raise ConfigError(source, field, text) from None


def load(path: str | Path, config_type: type[T]) -> T:
    """Read and validate a config file."""
    return convert(read_file(path), config_type, str(path))


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply ``a.b.c=value`` (value parsed as YAML) to nested dict ``data`` in place."""
    if "=" not in assignment:
        raise ConfigError("--set", assignment, "expected KEY=VALUE")
    dotted, _, raw = assignment.partition("=")
    node = data
    parts = dotted.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError("--set", dotted, f"'{part}' is not a mapping")
    node[parts[-1]] = yaml.safe_load(raw)


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``over`` into a copy of ``base``."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
