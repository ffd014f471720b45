"""YAML for mission files: the YAML 1.2 core schema, bounded in time and memory.

PyYAML implements YAML 1.1, where ``on`` and ``yes`` are booleans, ``012`` is octal, ``1:20``
is 80, ``2026-12-15`` is a date and ``1e9`` is a string. Mission files and ``--set`` values
use the YAML 1.2 core schema instead: ``true``/``false`` are the only booleans; integers are
``[-+]?[0-9]+``, ``0o17``, ``0x1F``; floats are ``1.5``, ``.5``, ``1e9``, ``-2.5E-3``,
``.inf``, ``.nan``; ``null``, ``~`` and nothing are null; everything else is a string.

:func:`scan_limits` walks the event stream (no recursion, nothing built) before a document is
composed, and refuses a document that is too large: more than :data:`MAX_NODES` nodes once
aliases are expanded (a 341-byte "billion laughs" alias bomb expands to 10^9), nested deeper
than :data:`MAX_DEPTH`, or with a scalar longer than :data:`MAX_SCALAR_CHARS`. Integers are
limited to :data:`MAX_INT_DIGITS` digits. Each refusal is a :class:`MissionError` at the
line and column where the limit was passed.
"""

from __future__ import annotations

import math
import re
from typing import Any

import yaml
from yaml.constructor import ConstructorError, SafeConstructor

from executive.errors import Diagnostic, MissionError

MAX_FILE_BYTES = 512 << 10
"""Largest mission file read (512 KiB); the EV mission is 6 KiB."""
MAX_VALUE_BYTES = 64 << 10
"""Largest ``--set`` value (64 KiB)."""
MAX_NODES = 20_000
"""Most YAML nodes in a document, counting every expansion of every alias."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and sequences."""
MAX_SCALAR_CHARS = 100_000
"""Longest single scalar (a string or a number), characters."""
MAX_INT_DIGITS = 30
"""Most digits in an integer (Python refuses to parse more than 4300; no robot needs 30)."""

_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_NULL = re.compile(r"^(?:~|null|Null|NULL|)$")
_MERGE = re.compile(r"^<<$")


_SafeLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser: ~10x faster


class Yaml12Loader(_SafeLoader):
    """PyYAML's safe loader (no object construction from tags; libyaml's parser when PyYAML has
    it) with the YAML 1.2 core schema's implicit types."""


class Yaml12PyLoader(yaml.SafeLoader):
    """The same in pure Python: slower, but its syntax errors say what was found
    (``expected ',' or ']', but got ':'``), so it re-reads a document libyaml refused."""


for _loader in (Yaml12Loader, Yaml12PyLoader):
    _loader.yaml_implicit_resolvers = {}
    for _tag, _rx, _first in (
        ("tag:yaml.org,2002:bool", _BOOL, list("tTfF")),
        ("tag:yaml.org,2002:int", _INT, list("-+0123456789")),
        ("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789.")),
        ("tag:yaml.org,2002:null", _NULL, ["~", "n", "N", ""]),
        ("tag:yaml.org,2002:merge", _MERGE, ["<"]),
    ):
        _loader.add_implicit_resolver(_tag, _rx, _first)


class Yaml12Constructor(SafeConstructor):
    """Builds scalars by the YAML 1.2 core schema (see the module docstring)."""

    def construct_yaml_bool(self, node: Any) -> bool:
        return str(self.construct_scalar(node)).lower() == "true"

    def construct_yaml_int(self, node: Any) -> int:
        text = str(self.construct_scalar(node))
        digits = text.lstrip("+-")
        if len(digits) > MAX_INT_DIGITS:
            raise ConstructorError(None, None, f"expected an integer of at most {MAX_INT_DIGITS} digits, "
                                               f"found one of {len(digits)}", node.start_mark)
        if digits.startswith("0o"):
            return int(digits[2:], 8)
        if digits.startswith("0x"):
            return int(digits[2:], 16)
        return int(text, 10)

    def construct_yaml_float(self, node: Any) -> float:
        text = str(self.construct_scalar(node)).lower()
        if text.lstrip("+-") == ".inf":
            return -math.inf if text.startswith("-") else math.inf
        if text == ".nan":
            return math.nan
        return float(text)


for _cls in (Yaml12Constructor, Yaml12Loader, Yaml12PyLoader):  # the loaders too, for yaml.load(..., Loader=)
    _cls.add_constructor("tag:yaml.org,2002:bool", Yaml12Constructor.construct_yaml_bool)
    _cls.add_constructor("tag:yaml.org,2002:int", Yaml12Constructor.construct_yaml_int)
    _cls.add_constructor("tag:yaml.org,2002:float", Yaml12Constructor.construct_yaml_float)


def _error(file: str, mark: Any, message: str) -> MissionError:
    line, col = (mark.line + 1, mark.column + 1) if mark is not None else (0, 0)
    return MissionError([Diagnostic(file, line, col, message)])


def _flow_depth_exceeded(text: str, limit: int) -> int | None:
    """Offset where ``[``/``{`` nesting (outside quotes and comments) passes ``limit``, else
    None. PyYAML's scanner is quadratic in unclosed flow collections, so very deep ones are
    refused before it sees them (the event walk below then checks the exact depth)."""
    depth, quote, comment = 0, "", False
    for i, ch in enumerate(text):
        if comment:
            comment = ch != "\n"
        elif quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return i
        elif ch in "]}":
            depth = max(0, depth - 1)
    return None


def scan_limits(text: str, file: str) -> None:
    """Walk the YAML events of ``text`` and raise MissionError at the first limit passed
    (nodes with aliases expanded, nesting depth, scalar length). Syntax errors are left to the
    composer, which reports them with their position."""
    where = _flow_depth_exceeded(text, 4 * MAX_DEPTH)
    if where is not None:
        line = text.count("\n", 0, where) + 1
        col = where - (text.rfind("\n", 0, where) + 1) + 1
        raise MissionError([Diagnostic(file, line, col, f"expected at most {MAX_DEPTH} levels of nesting, found more")])
    nodes = 0
    depth = 0
    sizes: dict[str, int] = {}
    open_: list[tuple[str | None, int]] = []  # (anchor, nodes before it) of open collections
    try:
        for event in yaml.parse(text, Loader=Yaml12Loader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                nodes += 1
                depth += 1
                if depth > MAX_DEPTH:
                    raise _error(file, event.start_mark, f"expected at most {MAX_DEPTH} levels of nesting, "
                                                         f"found more")
                open_.append((event.anchor, nodes - 1))
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
                anchor, before = open_.pop()
                if anchor is not None:
                    sizes[anchor] = nodes - before
            elif isinstance(event, yaml.ScalarEvent):
                nodes += 1
                if len(event.value) > MAX_SCALAR_CHARS:
                    raise _error(file, event.start_mark, f"expected a value of at most {MAX_SCALAR_CHARS} "
                                                         f"characters, found {len(event.value)}")
                if event.anchor is not None:
                    sizes[event.anchor] = 1
            elif isinstance(event, yaml.AliasEvent):
                if event.anchor not in sizes:
                    if any(a == event.anchor for a, _ in open_):
                        raise _error(file, event.start_mark,
                                     "expected a finite document, found an alias that contains itself")
                    continue  # an undefined alias: the composer reports it
                nodes += sizes[event.anchor]
            if nodes > MAX_NODES:
                raise _error(file, event.start_mark, f"expected at most {MAX_NODES} YAML nodes (an alias "
                                                     f"counts its whole anchor at each use), found more")
    except yaml.YAMLError:
        return
