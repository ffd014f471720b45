"""YAML loading that keeps line and column of every key and value.

``load_yaml`` reads a document with PyYAML's safe loader (no object construction from tags) and
the YAML 1.2 core schema (:mod:`executive.yaml12`: only ``true``/``false`` are booleans, so
``on:`` stays a key; ``1e9`` is a number), bounded in size, nodes, alias expansion and depth. It
returns the plain Python value plus a :class:`Locator` that maps a key path such as
``("root", "states", "approach", "params", "speed_mps")`` to its position in the file.
Duplicate mapping keys, which PyYAML silently merges, are reported as errors, and so are tags
on mappings and sequences (``!!set``, ``!!python/object/apply``).
"""

from __future__ import annotations

import hashlib
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from executive.errors import Diagnostic, MissionError
from executive.yaml12 import MAX_FILE_BYTES, Yaml12Constructor, Yaml12Loader, Yaml12PyLoader, scan_limits

KeyPath = tuple[Any, ...]
MissionLoader = Yaml12Loader
"""The loader of mission files (YAML 1.2 core schema), for ``yaml.load(text, Loader=...)``."""
_PLAIN_TAGS = {MappingNode: "tag:yaml.org,2002:map", SequenceNode: "tag:yaml.org,2002:seq"}


@dataclass(frozen=True)
class Mark:
    """A position in a source: 1-based line and column; ``file`` overrides the document's
    file name (values set from the command line); line 0 means "no line"."""

    line: int
    col: int
    file: str | None = None


@dataclass
class Locator:
    """Positions of the keys and values of one YAML document.

    ``key_marks[path]`` is where the mapping key of ``path`` starts, ``value_marks[path]``
    where its value starts. The empty path is the document itself.
    """

    file: str
    key_marks: dict[KeyPath, Mark] = field(default_factory=dict)
    value_marks: dict[KeyPath, Mark] = field(default_factory=dict)
    sha256: str = ""

    def mark(self, path: KeyPath, *, key: bool = False) -> Mark:
        """Best position for ``path``: the key or the value, or the nearest known ancestor."""
        path = tuple(path)
        while True:
            table = self.key_marks if key else self.value_marks
            if path in table:
                return table[path]
            other = self.value_marks if key else self.key_marks
            if path in other:
                return other[path]
            if not path:
                return Mark(1, 1)
            path = path[:-1]

    def diag(self, path: KeyPath, message: str, *, key: bool = False) -> Diagnostic:
        """A diagnostic located at ``path``."""
        m = self.mark(path, key=key)
        return Diagnostic(m.file or self.file, m.line, m.col, message)

    def relocate(self, prefix: KeyPath, file: str) -> None:
        """Make ``prefix`` and everything below it point at ``file`` (no line): used for
        values replaced from the command line."""
        for table in (self.key_marks, self.value_marks):
            for p in [p for p in table if p[: len(prefix)] == prefix]:
                del table[p]
        self.key_marks[prefix] = self.value_marks[prefix] = Mark(0, 0, file)


def _mark(node: Node) -> Mark:
    return Mark(node.start_mark.line + 1, node.start_mark.column + 1)


class _Builder:
    def __init__(self, locator: Locator) -> None:
        self.loc = locator
        self.constructor = Yaml12Constructor()
        self.errors: list[Diagnostic] = []
        self._open: set[int] = set()  # nodes being built: an alias back into one is a cycle

    def build(self, node: Node, path: KeyPath) -> Any:
        self.loc.value_marks[path] = _mark(node)
        if id(node) in self._open:
            m = _mark(node)
            raise MissionError([Diagnostic(self.loc.file, m.line, m.col,
                                           "expected a finite document, found an alias that contains itself")])
        plain = _PLAIN_TAGS.get(type(node))
        if plain is not None and node.tag != plain:
            m = _mark(node)
            raise MissionError([Diagnostic(self.loc.file, m.line, m.col,
                                           f"expected a plain {'mapping' if plain.endswith('map') else 'list'}, "
                                           f"found one tagged '{node.tag}' (tags are not allowed)")])
        if isinstance(node, MappingNode):
            self._open.add(id(node))
            try:
                return self._mapping(node, path)
            finally:
                self._open.discard(id(node))
        if isinstance(node, SequenceNode):
            self._open.add(id(node))
            try:
                return [self.build(child, path + (i,)) for i, child in enumerate(node.value)]
            finally:
                self._open.discard(id(node))
        assert isinstance(node, ScalarNode)
        return self.constructor.construct_object(node)

    def _mapping(self, node: MappingNode, path: KeyPath) -> dict[Any, Any]:
        own = {id(k) for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge"}
        self.constructor.flatten_mapping(node)
        out: dict[Any, Any] = {}
        merged: set[Any] = set()
        for key_node, value_node in node.value:
            key = self.constructor.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float, bool)) or key is None:
                m = _mark(key_node)
                self.errors.append(Diagnostic(self.loc.file, m.line, m.col,
                                              f"expected a plain mapping key, found {key!r}"))
                continue
            if key in out:
                if key in merged and id(key_node) in own:
                    merged.discard(key)  # an own key overrides one merged from `<<: *anchor`
                elif id(key_node) not in own:
                    continue  # merged twice: the first merge wins, as in YAML
                else:
                    m = _mark(key_node)
                    first = self.loc.key_marks[path + (key,)]
                    self.errors.append(Diagnostic(
                        self.loc.file, m.line, m.col,
                        f"duplicate key '{key}' (first defined at line {first.line}); "
                        "keys and state names must be unique in their mapping"))
                    continue
            elif id(key_node) not in own:
                merged.add(key)
            self.loc.key_marks[path + (key,)] = _mark(key_node)
            out[key] = self.build(value_node, path + (key,))
        return out


def parse_yaml(text: str, file: str) -> tuple[Any, Locator]:
    """Parse one YAML document from ``text``; ``file`` names it in messages.

    Raises MissionError (with line and column) on syntax errors and duplicate keys.
    """
    locator = Locator(file, sha256=hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest())
    scan_limits(text, file)
    try:
        try:
            node = yaml.compose(text, Loader=Yaml12Loader)
        except yaml.MarkedYAMLError:
            node = yaml.compose(text, Loader=Yaml12PyLoader)  # for its clearer message (or no error)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        what = exc.problem or "invalid YAML"
        ctx = f" ({exc.context})" if exc.context else ""
        raise MissionError([Diagnostic(file, line, col, f"YAML syntax error: {what}{ctx}")]) from None
    except yaml.YAMLError as exc:
        raise MissionError([Diagnostic(file, 0, 0, f"YAML error: {exc}")]) from None
    if node is None:
        return None, locator
    builder = _Builder(locator)
    try:
        value = builder.build(node, ())
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        raise MissionError([Diagnostic(file, line, col, f"YAML error: {exc.problem}")]) from None
    if builder.errors:
        raise MissionError(builder.errors)
    return value, locator


def read_text_file(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``. Raises MissionError naming the
    file otherwise (a FIFO, ``/dev/zero`` or a directory is refused before it is read, so
    nothing hangs). Blocks on file I/O only."""
    name = str(path)
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise MissionError([Diagnostic(name, 0, 0, f"cannot read file: {exc.strerror}")]) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise MissionError([Diagnostic(name, 0, 0, "expected a regular file, found "
                                           f"{_file_kind(info.st_mode)}")])
        if info.st_size > max_bytes:
            raise MissionError([Diagnostic(name, 0, 0, f"expected a file of at most {max_bytes} bytes, "
                                                       f"found {info.st_size} bytes")])
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise MissionError([Diagnostic(name, 0, 0, f"cannot read file: {exc.strerror}")]) from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise MissionError([Diagnostic(name, 0, 0, f"expected a file of at most {max_bytes} bytes, found more")])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MissionError([Diagnostic(name, 0, 0, f"expected UTF-8 text: {exc.reason} at byte {exc.start}")]) from None


def _file_kind(mode: int) -> str:
    for test, what in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a pipe (FIFO)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "a special file"


def load_yaml(path: str | Path) -> tuple[Any, Locator]:
    """Read and parse a YAML file (see :func:`read_text_file` and :func:`parse_yaml`).
    Raises MissionError when it cannot be read or parsed."""
    return parse_yaml(read_text_file(path), str(path))
