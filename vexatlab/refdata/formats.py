"""Readers of the four file formats of the reference data (see ``data/README.md``).

* Format A — digitised series blocks: a header line ``x,<label>``, then ``x,y`` rows; blocks
  separated by empty lines (:func:`read_format_a`).
* Format B — a sampled time series with a header line ``Time (s),F43 (N),L43 (mm),...``
  (:func:`read_format_b`).
* Format C — a small table with a header, fields separated by comma + space, rows ending with
  a trailing comma (:func:`read_format_c`).
* Format D — a single number, no header (:func:`read_format_d`).

Every reader raises :class:`~vexatlab.refdata.errors.ReferenceDataError` for a missing or
malformed file, with a one-line message naming the file, the line and what was wrong.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Collection
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vexatlab.refdata.errors import ReferenceDataError

__all__ = ["read_format_a", "read_format_b", "read_format_c", "read_format_d", "sorted_by_x"]

_HEADER_FIELD = re.compile(r"^(?P<name>[^()\s]+)\s*\((?P<unit>[^()]+)\)$")


def _lines(path: str | os.PathLike[str]) -> tuple[Path, list[str]]:
    """The file's lines (a UTF-8 byte-order mark is dropped); a clear error if unreadable."""
    p = Path(path)
    if not p.is_file():
        raise ReferenceDataError(f"{p}: file not found")
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ReferenceDataError(f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ReferenceDataError(f"{p}: cannot be read ({exc.strerror})") from None
    return p, text.splitlines()


def _number(text: str) -> float | None:
    """``float(text)``, or None if ``text`` is not a number."""
    try:
        return float(text)
    except ValueError:
        return None


def _finite(path: Path, lineno: int, what: str, text: str) -> float:
    """``float(text)``; a ReferenceDataError naming ``path:lineno`` if it is not a finite number."""
    value = _number(text)
    if value is None:
        raise ReferenceDataError(f"{path}:{lineno}: {what} {text!r} is not a number")
    if not math.isfinite(value):
        raise ReferenceDataError(f"{path}:{lineno}: {what} {text!r} is not a finite number")
    return value


def read_format_a(path: str | os.PathLike[str]) -> dict[str, NDArray[np.float64]]:
    """Parse a Format-A file (digitised series blocks) into its series.

    A line ``x,<label>`` (first field the letter x) is a header and starts a series; any other
    non-empty line is an ``x,y`` row of the current series and must hold two finite numbers (a
    non-numeric, NaN, inf or missing cell is an error naming the line, never the start of a
    new series); an empty line ends the current series.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    dict of str to ndarray, shape (n, 2)
        Series label -> ``[x, y]`` rows in digitising order (not sorted), in file order. A
        repeated label gets a ``#k`` suffix (k from 2): repeated labels never merge.

    Raises
    ------
    ReferenceDataError
        If the file is missing, not UTF-8, holds no series, a data row does not have exactly
        two finite numbers, a data row comes before any header line (or after an empty line
        without a new header), or a header has no data rows.
    """
    path, lines = _lines(path)
    series: dict[str, list[tuple[float, float]]] = {}
    header_line: dict[str, int] = {}
    label: str | None = None
    for lineno, raw in enumerate(lines, start=1):
        if not raw.strip():
            label = None
            continue
        fields = [f.strip() for f in raw.split(",")]
        if fields[0].lower() == "x" and len(fields) == 2:  # a header line (the format's rule)
            name = fields[1] if len(fields) > 1 and fields[1] else f"series{len(series) + 1}"
            base, k = name, 2
            while name in series:  # a repeated label starts a new series, never merges
                name = f"{base}#{k}"
                k += 1
            label = name
            series[label] = []
            header_line[label] = lineno
            continue
        if len(fields) != 2:
            raise ReferenceDataError(f"{path}:{lineno}: expected 2 fields (x,y), got {len(fields)}")
        if label is None:
            raise ReferenceDataError(
                f"{path}:{lineno}: data row before a header line (expected 'x,<label>')"
            )
        x = _finite(path, lineno, "x value", fields[0])
        y = _finite(path, lineno, "y value", fields[1])
        series[label].append((x, y))
    if not series:
        raise ReferenceDataError(f"{path}: no series blocks found (expected 'x,<label>' lines)")
    for name, rows in series.items():
        if not rows:
            raise ReferenceDataError(
                f"{path}:{header_line[name]}: series {name!r} has no data rows"
            )
    return {k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in series.items()}


def sorted_by_x(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rows of an ``(n, 2)`` series sorted by x (stable)."""
    return points[np.argsort(points[:, 0], kind="mergesort")]


def _b_key(path: Path, index: int, field: str) -> str:
    """Header field -> array key: ``Time (s)`` -> ``time_s``, ``F43 (N)`` -> ``F43_N``."""
    if index == 0:
        if not field.lower().startswith("time"):
            raise ReferenceDataError(f"{path}:1: the first column must be the time, got {field!r}")
        return "time_s"
    m = _HEADER_FIELD.match(field)
    if m is None:
        raise ReferenceDataError(
            f"{path}:1: header field {field!r} is not of the form 'NAME (unit)'"
        )
    return f"{m['name']}_{m['unit'].strip()}"


def read_format_b(
    path: str | os.PathLike[str], *, include_untimed: bool = False, line_numbers: bool = False
) -> dict[str, NDArray[np.float64]]:
    """Read a Format-B time-series table (Herzog & Leonard 2002 ``data*.csv``).

    Parameters
    ----------
    path : path-like
        The CSV file.
    include_untimed : bool, default False
        Keep the rows without a time value (the F50/L50-only tail of the Fig. 6/7A file) after
        the timed ones, with empty fields read as 0 (as MATLAB ``csvread`` does), so that row
        numbers match the file's. By default those rows are dropped.
    line_numbers : bool, default False
        Add a ``"line"`` array: the file's line number (1 = header) of each returned row, so
        that a caller that finds a bad value can name the line.

    Returns
    -------
    dict of str to ndarray
        ``"time_s"`` and one array per column, keyed ``<name>_<unit>`` from the header
        (``"F43 (N)"`` -> ``"F43_N"``, ``"L43 (mm)"`` -> ``"L43_mm"``). Empty fields of timed
        rows are NaN.

    Raises
    ------
    ReferenceDataError
        If the file is missing, its header is not ``Time (s),NAME (unit),...`` (or repeats a
        column), a row has a different number of fields than the header, a field is not a
        finite number, or there is no data row.
    """
    path, lines = _lines(path)
    if not lines:
        raise ReferenceDataError(f"{path}: empty file (expected a header line)")
    header = [f.strip() for f in lines[0].split(",")]
    keys = [_b_key(path, i, f) for i, f in enumerate(header)]
    if len(set(keys)) != len(keys):
        raise ReferenceDataError(f"{path}:1: repeated column in the header {lines[0]!r}")
    timed: list[list[float]] = []
    untimed: list[list[float]] = []
    timed_lines: list[int] = []
    untimed_lines: list[int] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            continue
        fields = [f.strip() for f in raw.split(",")]
        if len(fields) != len(keys):
            raise ReferenceDataError(
                f"{path}:{lineno}: expected {len(keys)} fields, got {len(fields)}"
            )
        if not any(fields):
            continue
        values = [
            _finite(path, lineno, f"column {header[j]!r} value", f) if f else math.nan
            for j, f in enumerate(fields)
        ]
        if fields[0]:
            timed.append(values)
            timed_lines.append(lineno)
        elif include_untimed:
            untimed.append([0.0 if math.isnan(v) else v for v in values])
            untimed_lines.append(lineno)
    if not timed:
        raise ReferenceDataError(f"{path}: no data rows with a time value")
    data = np.asarray(timed + untimed, dtype=float)
    out = {key: data[:, j].copy() for j, key in enumerate(keys)}
    if line_numbers:
        out["line"] = np.asarray(timed_lines + untimed_lines, dtype=float)
    return out


def read_format_c(
    path: str | os.PathLike[str],
    numeric: Collection[str] = (),
    required: Collection[str] = (),
) -> list[dict[str, str | float]]:
    """Read a Format-C table (header line, then rows; fields trimmed; trailing commas allowed).

    Parameters
    ----------
    path : path-like
        The CSV file.
    numeric : collection of str
        Columns converted to float (the others stay text); they must be in the header.
    required : collection of str
        Further columns that must be in the header.

    Returns
    -------
    list of dict
        One dict per data row, header name -> value, in file order.

    Raises
    ------
    ReferenceDataError
        If the file is missing or has no data row, a ``numeric`` or ``required`` column is not
        in the header,
        a row has a different number of fields than the header (empty trailing fields
        excepted), or a ``numeric`` field is not a finite number.
    """
    path, lines = _lines(path)
    if not lines or not lines[0].strip():
        raise ReferenceDataError(f"{path}:1: expected a header line")
    header = [f.strip() for f in lines[0].split(",")]
    while header and not header[-1]:
        header.pop()
    missing = [c for c in (*numeric, *required) if c not in header]
    if missing:
        raise ReferenceDataError(f"{path}:1: no column {missing[0]!r} in the header")
    rows: list[dict[str, str | float]] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        fields = [f.strip() for f in raw.split(",")]
        while fields and not fields[-1] and len(fields) > len(header):
            fields.pop()
        if not any(fields):
            continue
        if len(fields) != len(header):
            raise ReferenceDataError(
                f"{path}:{lineno}: expected {len(header)} fields, got {len(fields)}"
            )
        row: dict[str, str | float] = dict(zip(header, fields, strict=True))
        for col in numeric:
            row[col] = _finite(path, lineno, f"column {col!r} value", str(row[col]))
        rows.append(row)
    if not rows:
        raise ReferenceDataError(f"{path}: no data rows")
    return rows


def read_format_d(path: str | os.PathLike[str]) -> float:
    """Read a Format-D file: a single number, no header (a trailing newline is optional).

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    float

    Raises
    ------
    ReferenceDataError
        If the file is missing, empty, holds more than one line or field, or the value is not
        a finite number.
    """
    path, lines = _lines(path)
    content = [(i, line.strip()) for i, line in enumerate(lines, start=1) if line.strip()]
    if not content:
        raise ReferenceDataError(f"{path}: empty file (expected a single number)")
    if len(content) > 1:
        raise ReferenceDataError(
            f"{path}:{content[1][0]}: expected a single number, found a second line"
        )
    lineno, text = content[0]
    if "," in text:
        raise ReferenceDataError(f"{path}:{lineno}: expected a single number, got {text!r}")
    return _finite(path, lineno, "value", text)
