"""Strict YAML reading: every error names the file, the field and (when known) line:column.

Calibration and model-adjacent files are plain YAML mappings. :class:`YamlDocument` keeps the
PyYAML node marks so that a bad value is reported where it is written::

    K.yaml:4:3: field 'camera_matrix_px': expected 3 rows of 3 numbers, got 2 rows
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from perception.boundedio import read_text, short
from perception.errors import FileFormatError
from perception.limits import MAX_ABS_VALUE, MAX_YAML_BYTES
from perception.yamlparse import parse_yaml


class YamlDocument:
    """A YAML mapping read from ``path`` with the position of each top-level value.

    The file is read within the limits of :mod:`perception.limits` (size, nodes, nesting,
    scalar length; see :func:`perception.yamlparse.parse_yaml`), and every number taken from it
    is finite and at most :data:`~perception.limits.MAX_ABS_VALUE` in magnitude.

    Raises:
        FileFormatError: missing or not a regular file, too large, not UTF-8, a YAML syntax
            error or a limit passed (at ``file:line:col``), or a top level that is not a mapping.
    """

    def __init__(self, path: str | Path, kind: str | None = None, max_bytes: int = MAX_YAML_BYTES) -> None:
        self.path = Path(path)
        text = read_text(self.path, max_bytes, f"{kind.replace('_', ' ') if kind else 'YAML'} file")
        self.data: Any
        self.data, node = parse_yaml(text, str(self.path))
        if not isinstance(self.data, dict) or not isinstance(node, yaml.MappingNode):
            raise FileFormatError(f"{self.path}: expected a YAML mapping (key: value lines) at the top level")
        self._root: yaml.Node = node
        if kind is not None:
            found = self.data.get("kind")
            if found != kind:
                raise self.error("kind", f"expected {kind!r}, got {short(found)}")

    def where(self, *keys: str | int) -> str:
        """``path:line:col`` of the entry at ``keys`` (mapping keys / sequence indices): the key's
        position for a mapping entry, the item's for a list item; as deep as the document goes
        (just ``path`` when even the first key is absent)."""
        node: yaml.Node = self._root
        marked: yaml.Node = node
        found = False
        for key in keys:
            child = None
            mark_node = None
            if isinstance(node, yaml.MappingNode):
                pair = next(((k, value) for k, value in node.value if str(k.value) == str(key)), None)
                if pair is not None:
                    mark_node, child = pair
            elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and 0 <= key < len(node.value):
                child = mark_node = node.value[key]
            if child is None or mark_node is None:
                break
            node, marked, found = child, mark_node, True
        if not found:
            return str(self.path)
        return f"{self.path}:{marked.start_mark.line + 1}:{marked.start_mark.column + 1}"

    def error(self, field: str | tuple[str | int, ...], message: str) -> FileFormatError:
        """A :class:`FileFormatError` located at ``field`` (a key, or a path of keys/indices)."""
        keys = field if isinstance(field, tuple) else (field,)
        name = "".join(f"[{k}]" if isinstance(k, int) else (f".{k}" if i else str(k)) for i, k in enumerate(keys))
        return FileFormatError(f"{self.where(*keys)}: field '{name}': {message}")

    def check_keys(self, required: Iterable[str], optional: Iterable[str] = ()) -> None:
        """Refuse missing required keys and unknown keys (naming the allowed ones)."""
        required, optional = list(required), list(optional)
        allowed = set(required) | set(optional) | {"kind"}
        for key in self.data:
            if key not in allowed:
                raise self.error(str(key), f"unknown field; allowed fields are {', '.join(sorted(allowed))}")
        for key in required:
            if key not in self.data:
                raise FileFormatError(f"{self.path}: missing field '{key}' (required: {', '.join(required)})")

    def value(self, field: str | tuple[str | int, ...]) -> Any:
        """The value at a key or a path of keys/indices (None when absent)."""
        keys = field if isinstance(field, tuple) else (field,)
        value: Any = self.data
        for key in keys:
            if isinstance(value, dict):
                value = value.get(key)
            elif isinstance(value, list) and isinstance(key, int) and 0 <= key < len(value):
                value = value[key]
            else:
                return None
        return value

    def array(self, field: str | tuple[str | int, ...], shape: tuple[int, ...] | None = None,
              sizes: Iterable[int] | None = None, max_abs: float = MAX_ABS_VALUE) -> NDArray[np.float64]:
        """A numeric field as a float64 array of ``shape`` (or a 1-D array with a size in
        ``sizes``), every element finite with ``|x| <= max_abs``."""
        keys = field if isinstance(field, tuple) else (field,)
        value = self.value(field)
        if value is None:
            raise self.error(field, "expected numbers, got nothing")
        for index, leaf in _leaves(value, ()):
            if isinstance(leaf, bool) or not isinstance(leaf, (int, float)):
                raise self.error(keys + index, f"expected a number, got {short(leaf)}")
            if not math.isfinite(leaf):
                raise self.error(keys + index, f"expected a finite number, got {leaf!r}")
            if abs(leaf) > max_abs:
                raise self.error(keys + index, f"expected a number of magnitude at most {max_abs:g}, got {leaf!r}")
        try:
            array = np.asarray(value, dtype=np.float64)
        except ValueError:
            raise self.error(field, f"expected rows of equal length, got {short(value)}") from None
        if shape is not None and array.shape != shape:
            described = " x ".join(str(s) for s in shape)
            raise self.error(field, f"expected {described} numbers (shape {shape}), got shape {array.shape}")
        if sizes is not None:
            allowed = sorted(set(sizes))
            if array.ndim != 1 or array.size not in allowed:
                raise self.error(field, f"expected a list of {' or '.join(map(str, allowed))} numbers, "
                                        f"got {short(value)}")
        return array

    def number(self, field: str, minimum: float | None = None, optional: bool = False,
               max_abs: float = MAX_ABS_VALUE) -> float | None:
        """A scalar field (None when ``optional`` and absent), finite, ``|x| <= max_abs``."""
        if field not in self.data or self.data[field] is None:
            if optional:
                return None
            raise FileFormatError(f"{self.path}: missing field '{field}'")
        value = self.data[field]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.error(field, f"expected a number, got {short(value)}")
        if abs(value) > max_abs:
            raise self.error(field, f"expected a number of magnitude at most {max_abs:g}, got {short(value)}")
        if minimum is not None and value < minimum:
            raise self.error(field, f"expected a number >= {minimum}, got {short(value)}")
        return float(value)


def _leaves(value: Any, index: tuple[int, ...]) -> Iterator[tuple[tuple[int, ...], Any]]:
    """(index path, item) of every non-list item of nested lists (depth bounded by the parser)."""
    if isinstance(value, list):
        for position, item in enumerate(value):
            yield from _leaves(item, (*index, position))
    else:
        yield index, value


def dump_yaml(path: str | Path, data: dict[str, Any], header: str = "") -> None:
    """Write ``data`` as block YAML (matrices one row per line) with an optional comment header."""
    class _Dumper(yaml.SafeDumper):
        pass

    def represent_list(dumper: yaml.SafeDumper, value: list) -> yaml.Node:
        flow = all(not isinstance(item, (list, dict)) for item in value)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)

    _Dumper.add_representer(list, represent_list)
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=120)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    Path(path).write_text(comment + text, encoding="utf-8")


def to_plain(array: NDArray[np.float64] | float, digits: int = 12) -> Any:
    """Nested Python floats rounded to ``digits`` significant decimals, for YAML output."""
    if isinstance(array, (int, float, np.floating, np.integer)):
        return float(f"{float(array):.{digits}g}")
    return [to_plain(item, digits) for item in np.asarray(array).tolist()]
