"""CSV readers: path sets (``v,omega,horizon``) and obstacle points (``x,y``).

The format: a header line naming the columns (any order, case and spaces ignored), then
one row of numbers per line. Blank lines and lines starting with ``#`` are skipped.
Every value must be a finite number. Errors are :class:`~radhar.io.InputError` naming
the file, the line (1-based, as an editor shows it) and the field.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Callable, Optional

import numpy as np

from ._text import read_text
from .errors import InputError, PathLike

__all__ = [
    "PATH_COLUMNS",
    "POINT_COLUMNS",
    "read_csv_columns",
    "read_paths_csv",
    "read_paths_csv_lines",
    "read_points_csv",
]

#: Columns of a path-set file: linear velocity [m/s], angular velocity [rad/s], horizon [s].
PATH_COLUMNS = ("v", "omega", "horizon")
#: Columns of an obstacle-point file: robot-frame x (forward) and y (left) [m].
POINT_COLUMNS = ("x", "y")

#: A check of one value: None when it is good, else the reason (e.g. ``"must be > 0"``).
Check = Callable[[float], Optional[str]]


def _rows(path: PathLike, text: str) -> Iterator[tuple[int, list[str]]]:
    """(first line of the row, stripped cells) of every row that is not blank or a comment."""
    reader = csv.reader(io.StringIO(text, newline=""))
    previous = 0
    try:
        for row in reader:
            line, previous = previous + 1, reader.line_num
            cells = [c.strip() for c in row]
            if not cells or cells == [""] or cells[0].startswith("#"):
                continue
            yield line, cells
    except csv.Error as e:
        raise InputError(path, f"malformed CSV: {e}", line=reader.line_num) from None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _header_order(path: PathLike, line: int, cells: list[str], columns: Sequence[str]) -> list[int]:
    """Index in the row of each of ``columns``, from the header ``cells``."""
    expected = ",".join(columns)
    if all(_is_number(c) for c in cells):
        raise InputError(path, f"no header; the first line must name the columns: {expected}", line=line)
    names = [c.lower() for c in cells]
    missing = [c for c in columns if c not in names]
    unexpected = [c for c, n in zip(cells, names) if n not in columns]
    repeated = sorted({c for c in columns if names.count(c) > 1})
    if missing or unexpected or repeated:
        details = [
            f"{label} {', '.join(items)}"
            for label, items in (("missing", missing), ("unexpected", unexpected), ("repeated", repeated))
            if items
        ]
        raise InputError(
            path,
            f"header {','.join(cells)!r} does not match; "
            f"expected the columns {expected} ({'; '.join(details)})",
            line=line,
        )
    return [names.index(c) for c in columns]


def _number(path: PathLike, line: int, field: str, text: str) -> float:
    where = f"field {field}"
    if text == "":
        raise InputError(path, "empty; give a number", line=line, where=where)
    try:
        value = float(text)
    except ValueError:
        raise InputError(path, f"{text!r} is not a number", line=line, where=where) from None
    if not math.isfinite(value):
        raise InputError(path, f"{text!r} is not finite; give a finite number", line=line, where=where)
    return value


def read_csv_columns(
    path: PathLike,
    columns: Sequence[str],
    *,
    checks: Mapping[str, Check] | None = None,
) -> tuple[np.ndarray, list[int]]:
    """The numbers of a CSV file with a header naming ``columns``, and where each row is.

    Returns a float64 array of shape (n, len(columns)), its columns in the order of
    ``columns`` whatever the file's order, and the line (1-based) of each of its rows.
    ``checks`` maps a column to a check of each of its values. Raises
    :class:`~radhar.io.InputError` (:class:`~radhar.io.InputFileError` when the file
    cannot be read).
    """
    checks = checks or {}
    text = read_text(path)
    rows = _rows(path, text)
    first = next(rows, None)
    if first is None:
        raise InputError(path, f"the file is empty; expected a header line {','.join(columns)} and rows")
    header_line, header = first
    order = _header_order(path, header_line, header, columns)
    values: list[float] = []
    lines: list[int] = []
    for line, cells in rows:
        if len(cells) != len(header):
            raise InputError(
                path,
                f"{len(cells)} fields, expected {len(header)} ({','.join(header)})",
                line=line,
            )
        for field, k in zip(columns, order):
            value = _number(path, line, field, cells[k])
            check = checks.get(field)
            reason = check(value) if check is not None else None
            if reason is not None:
                raise InputError(path, f"{reason}, got {cells[k]}", line=line, where=f"field {field}")
            values.append(value)
        lines.append(line)
    array = np.array(values, dtype=np.float64).reshape(len(lines), len(columns))
    return array, lines


def _positive(value: float) -> str | None:
    return None if value > 0 else "must be > 0 [s]"


def read_paths_csv(path: PathLike) -> np.ndarray:
    """A path set from a CSV file with the header ``v,omega,horizon``.

    Returns a float64 array of shape (n, 3), n ≥ 1, rows [v m/s, omega rad/s,
    horizon s] in file order, ready for :class:`radhar.PathSet`. Every value is finite
    and every horizon > 0. Raises :class:`~radhar.io.InputError`.
    """
    array, _ = read_paths_csv_lines(path)
    return array


def read_paths_csv_lines(path: PathLike) -> tuple[np.ndarray, list[int]]:
    """As :func:`read_paths_csv`, and the line (1-based) of each path."""
    array, lines = read_csv_columns(path, PATH_COLUMNS, checks={"horizon": _positive})
    if len(lines) == 0:
        raise InputError(path, "no paths after the header; add rows v,omega,horizon")
    return array, lines


def read_points_csv(path: PathLike) -> np.ndarray:
    """Obstacle points from a CSV file with the header ``x,y`` (robot frame [m]).

    Returns a float64 array of shape (n, 2); a file with only the header gives n = 0
    (no obstacles). Raises :class:`~radhar.io.InputError`.
    """
    array, _ = read_csv_columns(path, POINT_COLUMNS)
    return array
