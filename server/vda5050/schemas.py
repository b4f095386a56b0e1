"""The official VDA 5050 2.1.0 schemas (copied in ``schemas/v2.1.0``, MIT): validation and the
field names each message may carry (the schemas allow unknown fields; carga does not)."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any, Literal

from jsonschema import Draft202012Validator, FormatChecker

SCHEMA_DIR = Path(__file__).resolve().parent / "schemas" / "v2.1.0"

Topic = Literal["order", "instantActions", "state", "visualization", "connection", "factsheet"]
TOPICS: tuple[Topic, ...] = (
    "order",
    "instantActions",
    "state",
    "visualization",
    "connection",
    "factsheet",
)


@cache
def schema(topic: Topic) -> dict[str, Any]:
    """The official schema of ``topic``'s message."""
    with (SCHEMA_DIR / f"{topic}.schema").open(encoding="utf-8") as f:
        loaded: dict[str, Any] = json.load(f)
    return loaded


@cache
def validator(topic: Topic) -> Draft202012Validator:
    """A validator of ``topic``'s messages (date-time formats checked where a checker exists)."""
    return Draft202012Validator(schema(topic), format_checker=FormatChecker())


def schema_errors(topic: Topic, message: Any) -> list[str]:
    """What makes ``message`` invalid for ``topic``, one line per problem (empty: valid)."""
    errors = sorted(validator(topic).iter_errors(message), key=lambda e: list(e.path))
    return [f"{_where(e.absolute_path)}: {e.message}" for e in errors]


def unknown_fields(topic: Topic, message: Any) -> list[str]:
    """Paths of fields in ``message`` that ``topic``'s schema does not define."""
    root = schema(topic)
    found: list[str] = []
    _walk(root, root, message, "", found)
    return found


def _walk(
    root: dict[str, Any], node: dict[str, Any], value: Any, path: str, out: list[str]
) -> None:
    if "$ref" in node:
        ref = node["$ref"]
        target: Any = root
        for part in ref.removeprefix("#/").split("/"):
            target = target[part]
        node = target
    if isinstance(value, dict) and "properties" in node:
        props: dict[str, Any] = node["properties"]
        for key, item in value.items():
            if key not in props:
                out.append(f"{path}.{key}" if path else key)
            elif isinstance(props[key], dict):
                _walk(root, props[key], item, f"{path}.{key}" if path else key, out)
    elif isinstance(value, list) and isinstance(node.get("items"), dict):
        for i, item in enumerate(value):
            _walk(root, node["items"], item, f"{path}[{i}]", out)


def _where(path: Any) -> str:
    text = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)
    return text.lstrip(".") or "(message)"
