"""A campaign's rows as typed columns, and ``DIR/trials.parquet``.

Rows come either fresh from the workers (Python numbers) or back from ``trials.csv`` on a
resume (strings); both become the same typed columns here, so the Parquet file, the figures
and the report read one table. Types: ``seed``, ``exit_code``, ``corrections`` and integer
``--randomize`` keys are int64; ``safe`` bool; the labels and reasons
(:data:`STRING_COLUMNS`) strings; every other column float64 (times in s, forces in N,
depths and errors in mm or deg, as their names say). A missing or empty value is a null (NaN
when read into pandas; no fault, no failing state, no reason are nulls too). pyarrow is
imported only when the file is written.
"""

from __future__ import annotations

import math
import os
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

INT_COLUMNS = frozenset({"seed", "exit_code", "corrections"})
BOOL_COLUMNS = frozenset({"safe"})
STRING_COLUMNS = frozenset({"fault", "outcome", "failed_state", "failure", "faults"})
Column = list[Any]


def column_kind(name: str, integer_keys: Collection[str] = ()) -> str:
    """``"int64"``, ``"bool"``, ``"string"`` or ``"float64"`` for the column ``name``."""
    if name in INT_COLUMNS or name in integer_keys:
        return "int64"
    if name in BOOL_COLUMNS:
        return "bool"
    if name in STRING_COLUMNS:
        return "string"
    return "float64"


def _float(value: Any) -> float | None:
    if value is None or value == "" or isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _int(value: Any) -> int | None:
    number = _float(value)
    return int(number) if number is not None and number == int(number) else None


def _bool(value: Any) -> bool | None:
    if isinstance(value, bool):
        return value
    return {"True": True, "False": False, "true": True, "false": False}.get(str(value))


def _str(value: Any) -> str | None:
    return None if value is None or value == "" else str(value)


CONVERT = {"int64": _int, "float64": _float, "bool": _bool, "string": _str}


def typed_columns(rows: Sequence[dict[str, Any]], columns: Sequence[str],
                  integer_keys: Collection[str] = ()) -> dict[str, Column]:
    """``{column: [value per row]}``, each value converted to its column's kind (None where
    missing or not a number). A float column whose values are non-empty but none a number
    (a backend reporting text under that name) is kept as strings instead of all nulls."""
    out: dict[str, Column] = {}
    for name in columns:
        kind = column_kind(name, integer_keys)
        raw = [r.get(name) for r in rows]
        values = [CONVERT[kind](v) for v in raw]
        if kind == "float64" and all(v is None for v in values) and any(_str(v) is not None for v in raw):
            values = [_str(v) for v in raw]
        out[name] = values
    return out


def write_parquet(path: str | Path, rows: Sequence[dict[str, Any]], columns: Sequence[str],
                  integer_keys: Collection[str] = (), metadata: dict[str, str] | None = None) -> Path:
    """Write ``rows`` as ``path`` (one row each, typed columns in ``columns`` order),
    atomically: a temporary file beside it, then renamed over it, so a reader or a kill never
    sees half a file. ``metadata``: key/value strings stored in the file's schema. Returns
    the path. Raises OSError when it cannot be written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow_types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string()}
    data = typed_columns(rows, columns, integer_keys)
    fields, arrays = [], []
    for name, values in data.items():
        kind = column_kind(name, integer_keys)
        if kind == "float64" and any(isinstance(v, str) for v in values):
            kind = "string"
        fields.append(pa.field(name, arrow_types[kind]))
        arrays.append(pa.array(values, type=arrow_types[kind]))
    schema = pa.schema(fields, metadata={k.encode(): v.encode() for k, v in (metadata or {}).items()})
    table = pa.Table.from_arrays(arrays, schema=schema)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
