"""Bounded reading of perception's input files: regular files only, a size cap, strict UTF-8,
and a CSV table reader with line numbers, a row cap and strict numbers.

Every refusal is a :class:`~perception.errors.FileFormatError` whose message starts with the
file (and ``:line`` where there is one). Reading never blocks on a FIFO and never reads more
than the cap plus one byte, whatever the file claims or grows to. The limits are in
:mod:`perception.limits`.
"""

from __future__ import annotations

import csv
import math
import os
import re
import reprlib
import stat
from dataclasses import dataclass
from pathlib import Path

from perception.errors import FileFormatError
from perception.limits import MAX_ABS_VALUE, MAX_CSV_BYTES, MAX_CSV_LINE_CHARS

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
_NUMBER = re.compile(r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?")
_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = 48
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = 6
_SHORT.maxlevel = 3


def short(value: object) -> str:
    """``repr(value)`` cut to a readable length (long strings, lists and nested lists elided)."""
    return _SHORT.repr(value)


def size_text(count: int) -> str:
    """A byte count for people: ``2.0 GiB``, ``512 KiB``, ``17 bytes``."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if count >= scale:
            return f"{count / scale:.1f} {unit}"
    return f"{count} bytes"


def read_bytes(path: str | Path, max_bytes: int, what: str) -> bytes:
    """The content of the regular file ``path``, at most ``max_bytes`` bytes (blocks only on
    the file system, never on a FIFO or a device).

    Args:
        what: the kind of file, for messages (``"intrinsics file"``).

    Raises:
        FileFormatError: missing, not a regular file (FIFO, device, folder, socket),
            unreadable, or larger than ``max_bytes``.
    """
    file = Path(path)
    try:
        fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise FileFormatError(f"{file}: {what} not found") from None
    except OSError as error:
        raise FileFormatError(f"{file}: cannot open the {what}: {error.strerror or error}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a regular file")
            raise FileFormatError(f"{file}: expected a regular file ({what}), found {kind}")
        if info.st_size > max_bytes:
            raise FileFormatError(f"{file}: {what} too large: {size_text(info.st_size)}, "
                                  f"at most {size_text(max_bytes)}")
        chunks: list[bytes] = []
        total = 0
        while total <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > max_bytes:  # the file grew while being read
            raise FileFormatError(f"{file}: {what} too large: more than {size_text(max_bytes)}")
        return b"".join(chunks)
    except OSError as error:
        raise FileFormatError(f"{file}: cannot read the {what}: {error.strerror or error}") from None
    finally:
        os.close(fd)


def read_text(path: str | Path, max_bytes: int, what: str) -> str:
    """:func:`read_bytes` decoded as strict UTF-8 (a leading BOM is dropped).

    Raises:
        FileFormatError: as :func:`read_bytes`, or bytes that are not UTF-8 (at ``file:line:col``).
    """
    data = read_bytes(path, max_bytes, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise FileFormatError(f"{path}:{line}:{column}: {what} is not UTF-8 text (byte "
                              f"0x{data[error.start]:02x}: {error.reason})") from None


@dataclass(frozen=True)
class CsvRow:
    """One data row of a CSV file: its 1-based line number and its cells by column name."""

    line: int
    cells: dict[str, str]


@dataclass(frozen=True)
class CsvTable:
    """A CSV file split into a header and data rows.

    ``#`` comment lines and blank lines are skipped; the header is the first other line.
    """

    path: Path
    header: list[str]
    header_line: int
    rows: list[CsvRow]

    def number(self, row: CsvRow, column: str, max_abs: float = MAX_ABS_VALUE) -> float:
        """The cell of ``column`` as a finite decimal number with ``|value| <= max_abs``.

        Raises:
            FileFormatError: at ``file:line``, naming the column.
        """
        text = row.cells[column]
        if len(text) > 64:
            raise FileFormatError(f"{self.path}:{row.line}: column '{column}': expected a number of at most 64 "
                                  f"characters, got {len(text)} characters ({short(text)})")
        if text.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise FileFormatError(f"{self.path}:{row.line}: column '{column}': expected a finite number, "
                                  f"got {short(text)}")
        if not _NUMBER.fullmatch(text):
            raise FileFormatError(f"{self.path}:{row.line}: column '{column}': expected a number, got {short(text)}")
        value = float(text)
        if not math.isfinite(value) or abs(value) > max_abs:
            raise FileFormatError(f"{self.path}:{row.line}: column '{column}': {short(text)} is out of range "
                                  f"(|value| <= {max_abs:g})")
        return value


def read_csv(path: str | Path, what: str, columns: tuple[str, ...], max_rows: int,
             max_bytes: int = MAX_CSV_BYTES) -> CsvTable:
    """Read a CSV file with a header naming at least ``columns`` (in any order, others allowed).

    Raises:
        FileFormatError: as :func:`read_text`; a line longer than
            :data:`~perception.limits.MAX_CSV_LINE_CHARS`, a malformed line, a missing or repeated
            column, a row with another number of cells than the header, no data row, or more
            than ``max_rows`` rows; at ``file:line``.
    """
    file = Path(path)
    text = read_text(file, max_bytes, what)
    header: list[str] | None = None
    header_line = 0
    rows: list[CsvRow] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if len(line) > MAX_CSV_LINE_CHARS:
            raise FileFormatError(f"{file}:{number}: line too long: {len(line)} characters, "
                                  f"at most {MAX_CSV_LINE_CHARS}")
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            cells = [cell.strip() for cell in next(csv.reader([line], strict=True))]
        except (csv.Error, StopIteration) as error:
            raise FileFormatError(f"{file}:{number}: malformed CSV line ({error})") from None
        if header is None:
            header, header_line = cells, number
            missing = [name for name in columns if name not in header]
            if missing:
                raise FileFormatError(f"{file}:{number}: missing column(s) {', '.join(missing)}; "
                                      f"expected the header {','.join(columns)}")
            repeated = sorted({name for name in header if header.count(name) > 1})
            if repeated:
                raise FileFormatError(f"{file}:{number}: column(s) {', '.join(repeated)} appear more than once")
            continue
        if len(cells) != len(header):
            raise FileFormatError(f"{file}:{number}: expected {len(header)} values, got {len(cells)}")
        if len(rows) >= max_rows:
            raise FileFormatError(f"{file}:{number}: too many rows: at most {max_rows} in a {what}")
        rows.append(CsvRow(number, dict(zip(header, cells))))
    if header is None:
        raise FileFormatError(f"{file}: empty; expected the header {','.join(columns)}")
    if not rows:
        raise FileFormatError(f"{file}: header only, no data rows")
    return CsvTable(file, header, header_line, rows)
