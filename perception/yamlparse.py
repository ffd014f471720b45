"""Bounded YAML parsing: one document composed from the parser's events, without recursion.

PyYAML's composer and constructor recurse once per nesting level (10 000 levels of ``[``
overflow the stack), expand nothing but let a caller expand aliases (a 341-byte "billion
laughs" document is 10^9 nodes once walked), and turn a 5000-digit integer into a
``ValueError``. :func:`parse_yaml` reads the event stream of libyaml's parser (PyYAML's own
when libyaml is absent; both keep an explicit stack) and builds the nodes and the plain
Python value in one loop that stops at the first event past a limit:

- nesting deeper than ``max_depth`` sequences/mappings;
- more than ``max_nodes`` nodes, where an alias counts as every node of what it repeats;
- a scalar longer than ``max_scalar_chars``, an integer of more than
  :data:`~perception.limits.MAX_INT_DIGITS` digits;
- explicit tags (``!!python/object/apply``, ``!!set``, ``!!str``), on scalars and collections
  alike; complex or duplicate mapping keys; recursive or undefined aliases; a second document.

Plain scalars are resolved by the YAML 1.2 core schema, like mission files: ``true``/``false``
(not ``yes``/``on``), ``null``/``~``, integers, ``1e9`` and ``1.5e-3`` as floats, ``.inf``,
``.nan``; everything else is a string.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml
from yaml import events
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from perception.errors import FileFormatError
from perception.limits import MAX_INT_DIGITS, MAX_YAML_DEPTH, MAX_YAML_NODES, MAX_YAML_SCALAR_CHARS

#: libyaml's parser (about 20x faster than PyYAML's) when PyYAML was built with it
_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_NULL = {"", "~", "null", "Null", "NULL"}
_BOOL = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}
_INT = re.compile(r"[-+]?[0-9]+")
_INT_OCT = re.compile(r"0o[0-7]+")
_INT_HEX = re.compile(r"0x[0-9a-fA-F]+")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
_INF = re.compile(r"[-+]?\.(?:inf|Inf|INF)")
_NAN = re.compile(r"\.(?:nan|NaN|NAN)")
_STR_TAG = "tag:yaml.org,2002:str"
_NUMBER_START = frozenset("0123456789+-.")


def resolve_plain(text: str) -> Any:
    """The value of an untagged plain scalar by the YAML 1.2 core schema (ValueError: an
    integer of more than MAX_INT_DIGITS digits)."""
    if not text or text[0] not in _NUMBER_START:
        if text in _NULL:
            return None
        return _BOOL.get(text, text)
    if _INT.fullmatch(text):
        if len(text.lstrip("+-")) > MAX_INT_DIGITS:
            raise ValueError(f"integer of {len(text.lstrip('+-'))} digits, at most {MAX_INT_DIGITS}")
        return int(text)
    if _FLOAT.fullmatch(text):
        return float(text)
    if _INT_OCT.fullmatch(text) or _INT_HEX.fullmatch(text):
        if len(text) - 2 > MAX_INT_DIGITS:
            raise ValueError(f"integer of {len(text) - 2} digits, at most {MAX_INT_DIGITS}")
        return int(text, 0)
    if _INF.fullmatch(text):
        return float("-inf") if text.startswith("-") else float("inf")
    if _NAN.fullmatch(text):
        return float("nan")
    return text


@dataclass
class _Open:
    """A sequence or mapping being composed."""

    node: SequenceNode | MappingNode
    data: Any
    anchor: str | None
    start_total: int  # nodes counted before this one
    key: tuple[Node, Any] | None = None
    keys: dict[Any, Node] = field(default_factory=dict)


class _Composer:
    def __init__(self, path: str, max_nodes: int, max_depth: int, max_scalar_chars: int) -> None:
        self.path = path
        self.max_nodes, self.max_depth, self.max_scalar_chars = max_nodes, max_depth, max_scalar_chars
        self.stack: list[_Open] = []
        self.anchors: dict[str, tuple[Node, Any, int]] = {}
        self.total = 0
        self.root: tuple[Node, Any] | None = None

    def fail(self, mark: Any, message: str) -> FileFormatError:
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        return FileFormatError(f"{self.path}{where}: {message}")

    def count(self, event: events.Event, nodes: int) -> None:
        self.total += nodes
        if self.total > self.max_nodes:
            raise self.fail(event.start_mark, f"document too large: more than {self.max_nodes} nodes "
                                              "(an alias counts as every node it repeats)")

    def check_tag(self, event: events.ScalarEvent | events.CollectionStartEvent) -> None:
        tag = getattr(event, "tag", None)
        if tag is not None and tag != "!":
            raise self.fail(event.start_mark, f"YAML tags are not allowed in this file, found {tag!r}")

    def feed(self, event: events.Event) -> None:
        """Take one node event (scalar, alias, collection start or end)."""
        if isinstance(event, events.ScalarEvent):
            self.scalar(event)
        elif isinstance(event, events.CollectionStartEvent):
            self.start(event)
        elif isinstance(event, events.AliasEvent):
            self.alias(event)
        else:  # SequenceEndEvent / MappingEndEvent
            frame = self.stack.pop()
            frame.node.end_mark = event.end_mark
            if frame.anchor is not None:
                self.anchors[frame.anchor] = (frame.node, frame.data, self.total - frame.start_total)
            self.add(frame.node, frame.data)

    def scalar(self, event: events.ScalarEvent) -> None:
        if event.tag is not None:
            self.check_tag(event)
        value = event.value
        if len(value) > self.max_scalar_chars:
            raise self.fail(event.start_mark,
                            f"value too long: {len(value)} characters, at most {self.max_scalar_chars}")
        self.total += 1
        if self.total > self.max_nodes:
            self.count(event, 0)
        try:
            data = resolve_plain(value) if event.implicit[0] else value
        except ValueError as error:
            raise self.fail(event.start_mark, str(error)) from None
        node = ScalarNode(_STR_TAG, value, event.start_mark, event.end_mark, event.style)
        if event.anchor is not None:
            self.anchors[event.anchor] = (node, data, 1)
        self.add(node, data)

    def alias(self, event: events.AliasEvent) -> None:
        found = self.anchors.get(event.anchor)
        if found is None:
            open_anchor = any(frame.anchor == event.anchor for frame in self.stack)
            problem = "refers to a node that contains it" if open_anchor else "is not defined before it is used"
            raise self.fail(event.start_mark, f"alias *{event.anchor} {problem}")
        node, data, size = found
        self.count(event, size)
        self.add(node, data)

    def start(self, event: events.CollectionStartEvent) -> None:
        self.check_tag(event)
        if len(self.stack) >= self.max_depth:
            raise self.fail(event.start_mark,
                            f"nesting too deep: more than {self.max_depth} levels of lists and mappings")
        if self.stack and isinstance(self.stack[-1].node, MappingNode) and self.stack[-1].key is None:
            raise self.fail(event.start_mark, "a mapping key must be a plain value, not a list or a mapping")
        start_total = self.total
        self.count(event, 1)
        collection: SequenceNode | MappingNode
        if isinstance(event, events.SequenceStartEvent):
            collection = SequenceNode("tag:yaml.org,2002:seq", [], event.start_mark, None, event.flow_style)
            self.stack.append(_Open(collection, [], event.anchor, start_total))
        else:
            collection = MappingNode("tag:yaml.org,2002:map", [], event.start_mark, None, event.flow_style)
            self.stack.append(_Open(collection, {}, event.anchor, start_total))

    def add(self, node: Node, data: Any) -> None:
        if not self.stack:
            self.root = (node, data)
            return
        frame = self.stack[-1]
        if type(frame.data) is list:
            frame.node.value.append(node)
            frame.data.append(data)
        elif frame.key is None:
            if not isinstance(node, ScalarNode):
                raise self.fail(node.start_mark, "a mapping key must be a plain value, not a list or a mapping")
            if data in frame.keys:
                first = frame.keys[data].start_mark.line + 1
                raise self.fail(node.start_mark, f"duplicate key {data!r} (first at line {first})")
            frame.key = (node, data)
        else:
            key_node, key = frame.key
            frame.keys[key] = key_node
            frame.node.value.append((key_node, node))
            frame.data[key] = data
            frame.key = None


def parse_yaml(text: str, path: str, max_nodes: int = MAX_YAML_NODES, max_depth: int = MAX_YAML_DEPTH,
               max_scalar_chars: int = MAX_YAML_SCALAR_CHARS) -> tuple[Any, Node | None]:
    """The plain value of the single YAML document in ``text`` and its root node (with marks);
    ``(None, None)`` for an empty document. ``path`` names the file in messages.

    Raises:
        FileFormatError: ``path:line:col: ...`` for syntax errors and every limit above.
    """
    composer = _Composer(path, max_nodes, max_depth, max_scalar_chars)
    loader = _LOADER(text)
    try:
        documents = 0
        while True:
            event = loader.get_event()
            if isinstance(event, events.StreamEndEvent):
                break
            if isinstance(event, events.DocumentStartEvent):
                documents += 1
                if documents > 1:
                    raise composer.fail(event.start_mark, "expected one YAML document, found a second one")
            elif isinstance(event, (events.NodeEvent, events.CollectionEndEvent)):
                composer.feed(event)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        problem = error.problem or error.context or "invalid YAML"
        raise composer.fail(mark, f"invalid YAML: {problem}") from None
    except yaml.YAMLError as error:  # a reader error: a character YAML does not allow
        position = getattr(error, "position", None)
        where = ""
        if isinstance(position, int):
            line = text.count("\n", 0, position) + 1
            where = f":{line}:{position - (text.rfind(chr(10), 0, position) + 1) + 1}"
        character, reason = getattr(error, "character", None), getattr(error, "reason", None)
        if isinstance(character, int):
            problem = f"character #x{character:04x}: {reason}"
        else:
            problem = " ".join(str(error).split())
        raise FileFormatError(f"{path}{where}: invalid YAML: {problem}") from None
    finally:
        loader.dispose()
    if composer.root is None:
        return None, None
    node, data = composer.root
    return data, node
