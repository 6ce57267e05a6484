"""Readers of radhar's input files: path sets, obstacle points and footprints.

* :func:`read_paths_csv` -- CSV ``v,omega,horizon`` [m/s, rad/s, s] → array (n, 3);
* :func:`read_points_csv` -- CSV ``x,y`` (robot frame [m]) → array (n, 2);
* :func:`read_footprint_json` -- JSON ``{"polygon": [[x, y], ...]}`` or
  ``{"polygons": [[[x, y], ...], ...]}`` (robot frame [m]) → list of arrays (k, 2);
  :func:`load_footprint` also builds the :class:`radhar.Footprint`.

Errors
------
Every bad input raises :class:`InputError`, a ``ValueError`` whose message reads
``FILE: line L, column C, WHERE: REASON`` (each location part when it is known: lines and
columns 1-based as an editor shows them; ``WHERE`` names the field, e.g. ``field
horizon``, or the item, e.g. ``polygon 1, vertex 2, field y``, indices 0-based as the
core counts them) and whose parts are attributes (``file``, ``line``, ``column``,
``where``, ``reason``). A file that cannot be read at all (missing, a folder, no
permission) raises its subclass :class:`InputFileError`, which is also an ``OSError``
(with ``filename`` and ``errno``), so that ``except InputError`` catches every bad
input and ``except OSError`` every unreadable file. Bad geometry in a footprint (a
self-intersecting or degenerate polygon) is the core's :class:`radhar.GeometryError`,
raised by :func:`load_footprint` with the file name in front.

Example::

    from radhar.io import read_paths_csv

    paths = read_paths_csv("paths.csv")   # array([[1.0, 0.0, 4.0], ...])
"""

from __future__ import annotations

from .errors import InputError, InputFileError
from .footprint import load_footprint, read_footprint_json
from .tables import PATH_COLUMNS, POINT_COLUMNS, read_csv_columns, read_paths_csv, read_points_csv

__all__ = [
    "PATH_COLUMNS",
    "POINT_COLUMNS",
    "InputError",
    "InputFileError",
    "load_footprint",
    "read_csv_columns",
    "read_footprint_json",
    "read_paths_csv",
    "read_points_csv",
]
