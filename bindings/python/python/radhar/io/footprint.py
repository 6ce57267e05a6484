"""Footprint files: JSON ``{"polygon": [[x, y], ...]}`` or ``{"polygons": [[[x, y], ...], ...]}``.

Vertices are in metres in the robot frame (x forward, y left, origin at the point that
follows the path); ``polygons`` is a union. No other key is allowed, so that a
misspelt key is an error rather than an ignored footprint. Errors are
:class:`~radhar.io.InputError` naming the file, the line and column of the offending
value (1-based, as an editor shows them), and the polygon and vertex (0-based, as
:class:`radhar.Footprint` counts them).
"""

from __future__ import annotations

import json
import json.decoder
import json.scanner
import math
import os
import re
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ._text import line_and_column, read_text
from .errors import InputError, PathLike
from .limits import LimitError, check_json_depth

if TYPE_CHECKING:
    from radhar import Footprint

__all__ = ["load_footprint", "read_footprint_json"]

_EXPECTED = 'expected {"polygon": [[x, y], ...]} or {"polygons": [[[x, y], ...], ...]}'


class _Located(NamedTuple):
    """Where an array starts in the text and where each of its items starts."""

    start: int
    items: list[int]


class _LocatingDecoder(json.JSONDecoder):
    """A JSON decoder that records the position of every array and of its items.

    It swaps in the standard library's pure-Python scanner, whose hook for arrays is
    the decoder's ``parse_array`` attribute; footprint files are small.
    """

    def __init__(self) -> None:
        super().__init__()
        self.arrays: dict[int, _Located] = {}
        self.parse_array = self._parse_array
        # Both names are in the standard library but not in its type stubs.
        self.scan_once = json.scanner.py_make_scanner(self)  # type: ignore[attr-defined]

    def _parse_array(self, s_and_end: tuple[str, int], scan_once: Any) -> tuple[list[Any], int]:
        items: list[int] = []

        def scan(text: str, index: int) -> Any:
            items.append(index)
            return scan_once(text, index)

        values, end = json.decoder.JSONArray(s_and_end, scan)  # type: ignore[attr-defined]
        self.arrays[id(values)] = _Located(s_and_end[1] - 1, items)
        return values, end


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    return "an object"


class _Reader:
    def __init__(self, path: PathLike) -> None:
        self.path = path
        self.text = read_text(path)
        self.decoder = _LocatingDecoder()

    def error(self, reason: str, index: int | None = None, where: str | None = None) -> InputError:
        if index is None:
            return InputError(self.path, reason, where=where)
        line, column = line_and_column(self.text, index)
        return InputError(self.path, reason, line=line, column=column, where=where)

    def where(self, value: list[Any]) -> int | None:
        located = self.decoder.arrays.get(id(value))
        return None if located is None else located.start

    def item(self, parent: list[Any], k: int) -> int | None:
        located = self.decoder.arrays.get(id(parent))
        return None if located is None else located.items[k]

    def parse(self) -> tuple[list[np.ndarray], list[int | None], bool]:
        """(polygons, start of each in the text, whether the file holds a union)."""
        if not self.text.strip():
            raise self.error(f"the file is empty; {_EXPECTED}")
        try:
            check_json_depth(self.text)
        except LimitError as e:
            raise InputError(self.path, e.reason, line=e.line, column=e.column) from None
        try:
            doc, end = self.decoder.raw_decode(self.text, len(self.text) - len(self.text.lstrip()))
        except json.JSONDecodeError as e:
            raise InputError(self.path, f"malformed JSON: {e.msg}", line=e.lineno, column=e.colno) from None
        if self.text[end:].strip():
            index = end + len(self.text[end:]) - len(self.text[end:].lstrip())
            raise self.error("malformed JSON: extra data after the footprint object", index)
        if not isinstance(doc, dict):
            raise self.error(f"the file holds {_kind(doc)}; {_EXPECTED}", 0)
        unexpected = [k for k in doc if k not in ("polygon", "polygons")]
        if unexpected:
            raise self.error(f"unexpected key {unexpected[0]!r}; {_EXPECTED}")
        if "polygon" in doc and "polygons" in doc:
            raise self.error(f'give "polygon" or "polygons", not both; {_EXPECTED}')
        if "polygon" in doc:
            return [self.polygon(doc["polygon"], None)], [self.where(doc["polygon"])], False
        if "polygons" not in doc:
            raise self.error(f"no key polygon or polygons; {_EXPECTED}")
        polygons = doc["polygons"]
        if not isinstance(polygons, list):
            raise self.error(f'"polygons" is {_kind(polygons)}; give a list of polygons', where="polygons")
        if not polygons:
            raise self.error("no polygon; give at least one", self.where(polygons), where="polygons")
        return (
            [self.polygon(p, (polygons, k)) for k, p in enumerate(polygons)],
            [self.item(polygons, k) for k in range(len(polygons))],
            True,
        )

    def polygon(self, value: Any, parent: tuple[list[Any], int] | None) -> np.ndarray:
        label = "polygon" if parent is None else f"polygon {parent[1]}"
        index = self.where(value) if isinstance(value, list) else None
        if index is None and parent is not None:
            index = self.item(*parent)
        if not isinstance(value, list):
            raise self.error(f"{_kind(value)}; give a list of [x, y] vertices", index, where=label)
        if len(value) < 3:
            raise self.error(
                f"{len(value)} vertices; a polygon needs at least 3 [x, y] vertices", index, where=label
            )
        vertices = np.empty((len(value), 2), dtype=np.float64)
        for k, vertex in enumerate(value):
            at = self.item(value, k)
            name = f"vertex {k}" if parent is None else f"{label}, vertex {k}"
            if not isinstance(vertex, list) or len(vertex) != 2:
                got = f"a list of {len(vertex)} values" if isinstance(vertex, list) else _kind(vertex)
                raise self.error(f"{got}; give [x, y] in metres", at, where=name)
            for axis, coordinate in enumerate(vertex):
                field = f"{name}, field {'xy'[axis]}"
                where = self.item(vertex, axis)
                if isinstance(coordinate, bool) or not isinstance(coordinate, (int, float)):
                    raise self.error(f"{_kind(coordinate)} is not a number", where, where=field)
                if not math.isfinite(coordinate):
                    raise self.error(
                        f"{json.dumps(coordinate)} is not finite; give a finite number", where, where=field
                    )
                vertices[k, axis] = coordinate
        return vertices


def read_footprint_json(path: PathLike) -> list[np.ndarray]:
    """The polygons of a footprint file, each a float64 array (k, 2), k ≥ 3 [m].

    Checks the structure and the numbers, not the geometry (that a polygon is simple
    and encloses an area): :func:`load_footprint` does, through the core. Raises
    :class:`~radhar.io.InputError`.
    """
    polygons, _, _ = _Reader(path).parse()
    return polygons


_CORE_POLYGON = re.compile(r"^polygon (\d+): ")


def load_footprint(path: PathLike) -> Footprint:
    """The :class:`radhar.Footprint` of a footprint file.

    Raises :class:`~radhar.io.InputError` for a malformed file and the core's
    :class:`radhar.GeometryError` for bad geometry (a self-intersecting or degenerate
    polygon), its message prefixed with the file and the polygon's line and column.
    """
    import radhar  # imported here: the readers themselves need only numpy

    reader = _Reader(path)
    polygons, starts, union = reader.parse()
    try:
        return radhar.Footprint(polygons)
    except radhar.GeometryError as e:
        message = str(e)
        prefix = os.fspath(path)
        match = _CORE_POLYGON.match(message)
        start = starts[int(match.group(1))] if match and int(match.group(1)) < len(starts) else None
        if match and start is not None:
            line, column = line_and_column(reader.text, start)
            prefix += f": line {line}, column {column}"
            if not union:
                message = message[match.end() :]
        raise radhar.GeometryError(f"{prefix}: {message}") from None
