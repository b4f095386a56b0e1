"""Read a YAML file keeping line numbers, so that loaders can say where a value is wrong."""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from core.errors import MapFormatError

Key = str | int

MAX_YAML_BYTES = 4 * 1024 * 1024
"""Size of a map-side YAML file (map, stations, world); real ones are a few kilobytes."""

MAX_YAML_NODES = 200_000
"""Nodes of a YAML document once its aliases are expanded: an alias bomb (a few lines whose
nested aliases stand for billions of values) is refused before anything is built from it."""


def yaml_float(value: float) -> str:
    """``repr`` of a float in a form YAML 1.1 (PyYAML) also reads as a float: 1e-09 → 1.0e-09."""
    text = repr(float(value))
    if "e" in text and "." not in text:
        mantissa, exp = text.split("e")
        text = f"{mantissa}.0e{exp}"
    return text


def map_error(path: Path | str, line: int | None, what: str) -> MapFormatError:
    """A ``MapFormatError`` reading ``file:line: what`` (the line left out when unknown)."""
    where = f"{path}:{line}" if line else f"{path}"
    return MapFormatError(f"{where}: {what}")


@dataclass(frozen=True)
class YamlDoc:
    """A parsed YAML file with its node tree (for line numbers)."""

    path: Path
    data: Any
    root: yaml.Node | None

    def _node(self, keys: tuple[Key, ...]) -> yaml.Node | None:
        node = self.root
        for key in keys:
            if isinstance(node, yaml.MappingNode):
                node = next((v for k, v in node.value if k.value == key), None)
            elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
                node = node.value[key] if 0 <= key < len(node.value) else None
            else:
                return None
            if node is None:
                return None
        return node

    def line(self, *keys: Key) -> int | None:
        """1-based line of the value at ``keys`` (or of its deepest existing parent)."""
        for n in range(len(keys), -1, -1):
            node = self._node(keys[:n])
            if node is not None:
                return int(node.start_mark.line) + 1
        return None

    def error(self, what: str, *keys: Key) -> MapFormatError:
        """A ``MapFormatError`` pointing at the value at ``keys``."""
        return map_error(self.path, self.line(*keys), what)

    def get(self, *keys: Key) -> Any:
        """The value at ``keys``, or None if any step is missing."""
        value = self.data
        for key in keys:
            if isinstance(value, dict) and key in value:
                value = value[key]
            elif isinstance(value, list) and isinstance(key, int) and 0 <= key < len(value):
                value = value[key]
            else:
                return None
        return value

    def mapping(self, *keys: Key) -> dict[Any, Any]:
        """The mapping at ``keys``; error if it is missing or not a mapping."""
        value = self.get(*keys)
        if not isinstance(value, dict):
            raise self.error(f"expected a mapping at {_name(keys)}, got {_kind(value)}", *keys)
        return value

    def number(self, *keys: Key, default: float | None = None) -> float:
        """A finite number at ``keys``; ``default`` if missing (error if no default)."""
        value = self.get(*keys)
        if value is None and default is not None:
            return default
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(f"expected a number for {_name(keys)}, got {_kind(value)}", *keys)
        if not math.isfinite(value):
            raise self.error(f"expected a finite number for {_name(keys)}, got {value}", *keys)
        return float(value)

    def numbers(self, *keys: Key, count: int) -> list[float]:
        """A list of exactly ``count`` finite numbers at ``keys``."""
        value = self.get(*keys)
        if not isinstance(value, list) or len(value) != count:
            raise self.error(
                f"expected a list of {count} numbers for {_name(keys)}, got {_kind(value)}", *keys
            )
        return [self.number(*keys, i) for i in range(count)]

    def text(self, *keys: Key, default: str | None = None) -> str:
        """A non-empty string at ``keys``; ``default`` if missing (error if no default)."""
        value = self.get(*keys)
        if value is None and default is not None:
            return default
        if not isinstance(value, str) or not value:
            raise self.error(f"expected a text for {_name(keys)}, got {_kind(value)}", *keys)
        return value


def _name(keys: tuple[Key, ...]) -> str:
    return "'" + ".".join(str(k) for k in keys) + "'" if keys else "the top level"


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (missing)"
    return f"{type(value).__name__} {reprlib.repr(value)}"[:80]


def read_yaml(path: Path | str) -> YamlDoc:
    """Parse a YAML file; a syntax error becomes a ``MapFormatError`` naming the line.

    Files over ``MAX_YAML_BYTES`` and documents whose aliases expand to more than
    ``MAX_YAML_NODES`` nodes are refused before any value is built.
    """
    p = Path(path)
    try:
        size_bytes = p.stat().st_size
        if size_bytes > MAX_YAML_BYTES:
            raise map_error(
                p,
                None,
                f"the file has {size_bytes:,} bytes, more than the limit of "
                f"{MAX_YAML_BYTES:,} for a map YAML; is it the right file?",
            )
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise map_error(p, None, f"cannot read the file ({exc})") from exc
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            _check_expansion(p, root)
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = int(mark.line) + 1 if mark is not None else None
        raise map_error(p, line, f"not valid YAML: {exc.problem or exc}") from exc
    except yaml.YAMLError as exc:
        raise map_error(p, None, f"not valid YAML: {exc}") from exc
    except RecursionError as exc:
        raise map_error(p, None, "the YAML is nested too deeply for a map file") from exc
    finally:
        loader.dispose()
    return YamlDoc(p, data, root)


def _check_expansion(path: Path, root: yaml.Node) -> None:
    """Refuse a node graph whose expanded tree (aliases copied out) exceeds ``MAX_YAML_NODES``.

    Aliases share one node object, so each node's expanded size is counted once (memoised by
    identity) and the check costs the size of the file, not of the expansion.
    """
    sizes: dict[int, int] = {}
    on_path: set[int] = set()

    def expanded(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in on_path:
            raise map_error(path, int(node.start_mark.line) + 1, "a YAML alias refers to itself")
        on_path.add(key)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            total += sum(expanded(child) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            total += sum(expanded(k) + expanded(v) for k, v in node.value)
        on_path.discard(key)
        sizes[key] = min(total, MAX_YAML_NODES + 1)
        if total > MAX_YAML_NODES:
            raise map_error(
                path,
                int(node.start_mark.line) + 1,
                f"the YAML's aliases (*name) expand to more than {MAX_YAML_NODES:,} values, "
                "the limit for a map file; write the values out instead of nesting aliases",
            )
        return sizes[key]

    expanded(root)
