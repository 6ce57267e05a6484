"""Tests of the native core's Python API (radhar._core, re-exported by radhar).

Small tables only (5 cm grids, 20 paths) so that the suite stays fast; the one test on
the paper's table measures and prints the Python overhead of a query.
"""

from __future__ import annotations

import errno
import os
import pickle
import statistics
import time
from pathlib import Path

import numpy as np
import pytest
import radhar
from radhar import (
    BuildError,
    CollisionTable,
    Footprint,
    GeometryError,
    GridError,
    GridSpec,
    MapError,
    OccupancyMap,
    PathError,
    PathSet,
    QueryError,
    TableFileError,
    _core,
    first_contact,
)

DATA = Path(os.environ.get("RADHAR_DATA", Path(__file__).resolve().parents[3] / ".." / "shared" / "data"))


@pytest.fixture(scope="module")
def spec() -> GridSpec:
    # Large enough to hold every sweep of `paths` (3 m and the chair's 0.86 m): a path
    # that reaches past the grid is free at most until it does.
    return GridSpec.centred(0.05, 8.0, 8.0)


@pytest.fixture(scope="module")
def paths() -> PathSet:
    return PathSet.grid(5, 4, 1.0, 1.0, 3.0)


@pytest.fixture(scope="module")
def table(paths: PathSet, spec: GridSpec) -> CollisionTable:
    return CollisionTable.build(paths, [Footprint.wheelchair(), Footprint.wheelchair_arm_out_left()], spec)


def wall_cells(spec: GridSpec, x: float = 1.3) -> np.ndarray:
    """A wall across the chair's way, x [m] ahead."""
    ys = np.arange(-1.5, 1.5, spec.resolution / 2)
    return spec.cells_of_points(np.c_[np.full_like(ys, x), ys])


# --- exceptions ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "exc, base",
    [
        (GeometryError, ValueError),
        (PathError, ValueError),
        (GridError, ValueError),
        (BuildError, ValueError),
        (QueryError, ValueError),
        (MapError, OSError),
        (TableFileError, OSError),
    ],
)
def test_exceptions_subclass_the_right_builtin(exc: type, base: type) -> None:
    assert issubclass(exc, base)
    assert exc.__module__ == "radhar"
    assert getattr(radhar, exc.__name__) is exc


# --- Footprint -------------------------------------------------------------------------


def test_footprint_wheelchair() -> None:
    f = Footprint.wheelchair()
    (poly,) = f.polygons
    assert poly.dtype == np.float64 and poly.shape == (8, 2)
    assert f.bounds == pytest.approx((-0.75, -0.33, 0.30, 0.33))
    assert f.radius == pytest.approx(np.hypot(poly[:, 0], poly[:, 1]).max())
    assert f.contains(0.0, 0.0) and not f.contains(0.5, 0.0)
    assert "1 polygon" in repr(f)
    assert len(Footprint.wheelchair_arm_out_left().polygons) == 2


def test_footprint_round_trips() -> None:
    f = Footprint.wheelchair_arm_out_left()
    assert Footprint(f.polygons) == f
    assert pickle.loads(pickle.dumps(f)) == f
    assert f != Footprint.wheelchair()
    # Clockwise input is stored counter-clockwise, so it compares equal.
    sq = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])
    a = Footprint.from_vertices(sq)
    assert a == Footprint.from_vertices(sq[::-1]) == Footprint([sq.tolist()])
    assert a.contains(0.5, 0.5)


def test_footprint_errors_name_the_vertex() -> None:
    with pytest.raises(GeometryError, match="vertex 1 is not finite"):
        Footprint.from_vertices([[0.0, 0.0], [np.nan, 0.0], [0.0, 1.0]])
    with pytest.raises(GeometryError, match="polygon 1: vertex 2 is not finite"):
        Footprint([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[0.0, 0.0], [1.0, 0.0], [0.0, np.inf]]])
    with pytest.raises(GeometryError, match="2 vertices"):
        Footprint.from_vertices([[0, 0], [1, 0]])
    with pytest.raises(GeometryError, match="self-intersecting"):
        Footprint.from_vertices([[0, 0], [2, 0], [2, 2], [1, -1], [0, 2]])
    with pytest.raises(GeometryError, match="no polygon"):
        Footprint([])
    with pytest.raises(GeometryError, match=r"shape \(3, 3\)"):
        Footprint.from_vertices(np.zeros((3, 3)))
    with pytest.raises(GeometryError, match="from_vertices"):
        Footprint(np.zeros((3, 2)))  # type: ignore[arg-type]


# --- PathSet ---------------------------------------------------------------------------


def test_pathset_array_and_round_trips(paths: PathSet) -> None:
    a = paths.array
    assert a.dtype == np.float64 and a.shape == (20, 3) and len(paths) == 20
    assert PathSet(a) == paths and PathSet(a.tolist()) == paths
    assert pickle.loads(pickle.dumps(paths)) == paths
    assert paths.max_horizon == 3.0
    assert len(PathSet.paper_1000()) == 1000 and len(PathSet.paper_200()) == 200
    # (0, 0) is left out of an odd grid.
    assert len(PathSet.grid(3, 3, 1.0, 1.0, 1.0)) == 8
    assert "20 paths" in repr(paths)


def test_pathset_errors_name_index_and_field() -> None:
    with pytest.raises(PathError, match="path 1: v = NaN"):
        PathSet([[0.5, 0.0, 4.0], [np.nan, 0.0, 4.0]])
    with pytest.raises(PathError, match="path 2: omega = inf"):
        PathSet([[0.5, 0.0, 4.0], [0.5, 0.0, 4.0], [0.5, np.inf, 4.0]])
    with pytest.raises(PathError, match="path 0: horizon = 0"):
        PathSet([[0.5, 0.0, 0.0]])
    with pytest.raises(PathError, match="empty"):
        PathSet(np.zeros((0, 3)))
    with pytest.raises(PathError, match=r"shape \(2, 2\)"):
        PathSet(np.zeros((2, 2)))
    with pytest.raises(PathError, match="cannot read"):
        PathSet([["a", "b", "c"]])
    with pytest.raises(PathError, match="nv = -1"):
        PathSet.grid(-1, 3, 1.0, 1.0, 1.0)
    with pytest.raises(PathError, match="exceed"):
        PathSet.grid(100_000, 100_000, 1.0, 1.0, 1.0)


# --- GridSpec --------------------------------------------------------------------------


def test_gridspec_paper() -> None:
    g = GridSpec.paper()
    assert (g.nx, g.ny, g.shape, g.cells) == (490, 350, (350, 490), 171_500)
    assert g.extent == pytest.approx((-4.9, -3.5, 4.9, 3.5))
    assert g.resolution == 0.02 and (g.i_min, g.j_min) == (-245, -175)


def test_gridspec_round_trips(spec: GridSpec) -> None:
    g = GridSpec(spec.resolution, spec.i_min, spec.j_min, spec.nx, spec.ny)
    assert g == spec and hash(g) == hash(spec)
    assert eval(repr(spec), {"GridSpec": GridSpec}) == spec
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert GridSpec.covering(0.05, -1.0, -1.0, 2.0, 1.0).extent[0] <= -1.0
    assert spec != GridSpec.paper() and spec != "grid"


def test_gridspec_validates() -> None:
    with pytest.raises(GridError, match="resolution"):
        GridSpec(0.0, 0, 0, 10, 10)
    with pytest.raises(GridError, match="nx = 0"):
        GridSpec(0.1, 0, 0, 0, 10)
    with pytest.raises(GridError, match="ny = -3"):
        GridSpec(0.1, 0, 0, 10, -3)
    with pytest.raises(GridError, match="exceeds"):
        GridSpec(0.1, 0, 0, 100_000, 100_000)
    with pytest.raises(GridError, match="i_min = 2147483648 is outside"):
        GridSpec(0.1, 2**31, 0, 10, 10)
    with pytest.raises(GridError, match="resolution"):
        GridSpec.centred(-1.0, 1.0, 1.0)
    with pytest.raises(GridError, match="index range"):
        GridSpec.covering(0.01, 1e12, 0.0, 1e12 + 1, 1.0)


def test_cells_of_points_and_centres(spec: GridSpec) -> None:
    pts = np.array([[0.01, 0.01], [0.02, 0.03], [-0.01, 0.0], [100.0, 0.0], [1.0, -1.0]])
    cells = spec.cells_of_points(pts)
    assert cells.dtype == np.uint32 and cells.ndim == 1
    assert len(cells) == 3 and np.all(np.diff(cells.astype(np.int64)) > 0)  # sorted, unique, off-grid dropped
    # Row-major numbering: index = (j - j_min) * nx + (i - i_min).
    i, j = np.floor(pts[[0, 1, 2, 4]] / spec.resolution).astype(int).T
    want = np.unique((j - spec.j_min) * spec.nx + (i - spec.i_min))
    assert np.array_equal(cells, want)
    centres = spec.cell_centres(cells)
    assert centres.dtype == np.float64 and centres.shape == (3, 2)
    assert np.array_equal(spec.cells_of_points(centres), cells)
    assert spec.cells_of_points(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(GridError, match=r"points: point 1 is not finite"):
        spec.cells_of_points([[0.0, 0.0], [np.nan, 1.0]])
    with pytest.raises(GridError, match=r"shape \(3,\)"):
        spec.cells_of_points([1.0, 2.0, 3.0])
    with pytest.raises(GridError, match=r"cells\[1\]: cell index"):
        spec.cell_centres(np.array([0, spec.cells], np.uint32))


# --- CollisionTable: properties, files -------------------------------------------------


def test_table_properties(table: CollisionTable, paths: PathSet, spec: GridSpec) -> None:
    assert len(table) == 20 and table.spec == spec and table.paths == paths
    assert table.footprints == [Footprint.wheelchair(), Footprint.wheelchair_arm_out_left()]
    stats = table.stats()
    assert set(stats) == {"entries", "windows", "zero_cells", "bytes"}
    assert stats["bytes"] == table.nbytes > 0 and stats["entries"] > 0
    dt = table.step_durations()
    assert dt.dtype == np.float32 and dt.shape == (20,) and np.all(dt > 0)
    assert "20 paths × 2 footprints" in repr(table)


def test_single_footprint_build(paths: PathSet, spec: GridSpec) -> None:
    t = CollisionTable.build(paths, Footprint.wheelchair(), spec)
    assert len(t.footprints) == 1
    assert _core.time_build(paths, Footprint.wheelchair(), spec) > 0.0


def test_build_errors(paths: PathSet, spec: GridSpec) -> None:
    with pytest.raises(BuildError, match="no footprint"):
        CollisionTable.build(paths, [], spec)
    with pytest.raises(BuildError, match="pose steps"):
        CollisionTable.build(PathSet([[1.0, 0.0, 2000.0]]), Footprint.wheelchair(), spec)
    with pytest.raises(TypeError):
        CollisionTable.build(paths, ["not a footprint"], spec)  # type: ignore[list-item]


def test_save_load_round_trip(table: CollisionTable, tmp_path: Path) -> None:
    f = tmp_path / "t.rct"
    table.save(f)
    back = CollisionTable.load(str(f))
    cells = wall_cells(table.spec)
    assert np.array_equal(back.query(cells), table.query(cells))
    assert back.paths == table.paths and back.spec == table.spec and back.footprints == table.footprints
    same = CollisionTable.load_matching(f, table.paths, table.footprints, table.spec)
    assert len(same) == len(table)
    with pytest.raises(TableFileError, match="built for other paths") as e:
        CollisionTable.load_matching(f, PathSet.paper_200(), table.footprints, table.spec)
    assert isinstance(e.value, OSError)


def test_corrupt_and_missing_table_files(table: CollisionTable, tmp_path: Path) -> None:
    f = tmp_path / "t.rct"
    table.save(f)
    raw = bytearray(f.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    f.write_bytes(bytes(raw))
    with pytest.raises(TableFileError, match="checksum") as e:
        CollisionTable.load(f)
    assert isinstance(e.value, OSError) and str(f) in str(e.value)
    with pytest.raises(OSError) as e2:
        CollisionTable.load(tmp_path / "missing.rct")
    assert isinstance(e2.value, TableFileError) and e2.value.errno == errno.ENOENT
    (tmp_path / "junk.rct").write_bytes(b"not a table at all")
    with pytest.raises(TableFileError, match="bad magic"):
        CollisionTable.load(tmp_path / "junk.rct")


def test_cached(paths: PathSet, spec: GridSpec, tmp_path: Path) -> None:
    fp = Footprint.wheelchair()
    t1, s1 = CollisionTable.cached(tmp_path, paths, fp, spec)
    _t2, s2 = CollisionTable.cached(tmp_path, paths, [fp], spec)
    assert (s1, s2) == ("built", "loaded")
    (file,) = tmp_path.glob("*.rct")
    file.write_bytes(file.read_bytes()[:100])
    t3, s3 = CollisionTable.cached(tmp_path, paths, fp, spec)
    assert s3.startswith("rebuilt: ")
    cells = wall_cells(spec)
    assert np.array_equal(t1.query(cells), t3.query(cells))


# --- CollisionTable: queries -----------------------------------------------------------


def test_query_shapes_and_out_in_place(table: CollisionTable) -> None:
    cells = wall_cells(table.spec)
    t = table.query(cells)
    assert t.dtype == np.float32 and t.shape == (len(table),)
    assert np.all(t >= 0) and np.all(t <= table.paths.array[:, 2])
    assert np.any(t < 3.0)
    out = np.full(len(table), -1.0, np.float32)
    r = table.query(cells, out=out)
    assert r is out and np.array_equal(out, t)
    # Any order, repeats, other integer dtypes, lists and strided views agree.
    shuffled = np.concatenate([cells[::-1], cells[:5]])
    assert np.array_equal(table.query(shuffled), t)
    assert np.array_equal(table.query(cells.astype(np.int64)), t)
    assert np.array_equal(table.query(cells.tolist()), t)
    doubled = np.repeat(cells, 2)[::2]
    assert not doubled.flags.c_contiguous and np.array_equal(table.query(doubled), t)
    # No obstacle: every path runs its horizon.
    free = table.query(np.empty(0, np.uint32))
    assert np.array_equal(free, table.paths.array[:, 2].astype(np.float32))


def test_query_mask_and_points_agree(table: CollisionTable) -> None:
    spec = table.spec
    ys = np.arange(-1.5, 1.5, spec.resolution / 2)
    pts = np.c_[np.full_like(ys, 1.3), ys]
    cells = spec.cells_of_points(pts)
    want = table.query(cells, footprint=1)
    mask = np.zeros(spec.shape, bool)
    mask.flat[cells] = True
    out = np.empty(len(table), np.float32)
    assert table.query_mask(mask, footprint=1, out=out) is out
    assert np.array_equal(out, want)
    assert np.array_equal(table.query_mask(mask.astype(np.uint8), 1), want)
    assert np.array_equal(table.query_mask(np.asfortranarray(mask), 1), want)
    assert table.query_points(pts, 1, out=out) is out
    assert np.array_equal(out, want)
    # The arm sticks out: footprint 1 is never freer than footprint 0.
    assert np.all(want <= table.query(cells, 0))


def test_query_timed(table: CollisionTable) -> None:
    spec = table.spec
    cells = wall_cells(spec)
    static = table.query(cells)
    rows = np.c_[cells, np.full(len(cells), 0.0), np.full(len(cells), 10.0)]
    # Occupied the whole time: the same as static.
    assert np.array_equal(table.query(np.empty(0, np.uint32), timed=rows), static)
    structured = np.zeros(len(cells), radhar.TIMED_DTYPE)
    structured["cell"], structured["t0"], structured["t1"] = cells, 0.0, 10.0
    assert np.array_equal(table.query(np.empty(0, np.uint32), timed=structured), static)
    # Gone before any path gets there: nothing blocks.
    gone = np.c_[cells, np.zeros(len(cells)), np.full(len(cells), 1e-3)]
    t = table.query(np.empty(0, np.uint32), timed=gone)
    assert np.all(t >= static)
    # Empty timed and None are the same.
    assert np.array_equal(table.query(cells, timed=np.zeros((0, 3))), static)


def test_query_errors(table: CollisionTable) -> None:
    cells = wall_cells(table.spec)
    n = len(table)
    with pytest.raises(QueryError, match="holds 3 values"):
        table.query(cells, out=np.empty(3, np.float32))
    with pytest.raises(ValueError, match="dtype float64"):
        table.query(cells, out=np.empty(n))  # type: ignore[arg-type]
    with pytest.raises(QueryError, match="not C-contiguous"):
        table.query(cells, out=np.empty(2 * n, np.float32)[::2])
    with pytest.raises(QueryError, match="not a numpy array"):
        table.query(cells, out=[0.0] * n)  # type: ignore[arg-type]
    ro = np.empty(n, np.float32)
    ro.flags.writeable = False
    with pytest.raises(QueryError, match="out"):
        table.query(cells, out=ro)
    with pytest.raises(QueryError, match="footprint 2 is not in the table"):
        table.query(cells, footprint=2)
    with pytest.raises(QueryError, match="footprint -1"):
        table.query(cells, footprint=-1)
    with pytest.raises(GridError, match="cells: cell index 99999999 is outside"):
        table.query(np.array([1, 99_999_999], np.uint32))
    with pytest.raises(GridError, match=r"cells\[1\] = -5 is not a cell index"):
        table.query([3, -5])
    with pytest.raises(GridError, match="dtype float64"):
        table.query(np.array([1.5, 2.0]))
    with pytest.raises(GridError, match=r"shape \(2, 2\)"):
        table.query(np.zeros((2, 2), np.uint32))
    with pytest.raises(GridError, match=r"mask: array of shape \(3, 3\)"):
        table.query_mask(np.zeros((3, 3), bool))
    with pytest.raises(GridError, match="mask: dtype float64"):
        table.query_mask(np.zeros(table.spec.shape))
    with pytest.raises(GridError, match="points: point 0 is not finite"):
        table.query_points([[np.inf, 0.0]])
    with pytest.raises(GridError, match=r"timed: time window 0 \[2, 1\] s is invalid"):
        table.query(cells, timed=[[int(cells[0]), 2.0, 1.0]])
    with pytest.raises(GridError, match=r"timed\[0\]: cell = 1.5"):
        table.query(cells, timed=[[1.5, 0.0, 1.0]])
    with pytest.raises(GridError, match=r"timed: array of shape \(1, 2\)"):
        table.query(cells, timed=[[1, 0.0]])
    with pytest.raises(GridError, match="without field"):
        table.query(cells, timed=np.zeros(2, [("cell", "<u4"), ("t0", "<f4")]))
    # The table still works after refused calls.
    assert np.array_equal(table.query(cells), table.query(cells.copy()))


def test_query_is_reentrant(table: CollisionTable) -> None:
    """Converting an argument may run Python code that queries the same table (or let
    another thread do so): the nested query must neither block nor disturb the outer."""
    cells = wall_cells(table.spec)
    want = table.query(cells)
    nested = []

    class Cells:
        def __array__(self, dtype: object = None, copy: object = None) -> np.ndarray:
            nested.append(table.query(np.empty(0, np.uint32)))
            return cells.astype(np.int64)

    assert np.array_equal(table.query(Cells()), want)
    assert np.array_equal(nested[0], table.paths.array[:, 2].astype(np.float32))


def test_free_length_and_clearance(table: CollisionTable) -> None:
    cells = wall_cells(table.spec)
    t = table.query(cells)
    length = table.free_length(t)
    v = table.paths.array[:, 0]
    assert length.dtype == np.float32
    assert np.allclose(length, np.abs(v) * t, rtol=1e-6)
    out = np.empty(len(table), np.float32)
    assert table.free_length(t.astype(np.float64), out=out) is out
    assert np.array_equal(out, length)
    c = table.clearance(cells, t)
    assert c.dtype == np.float32 and c.shape == (len(table),) and np.all(c >= 0)
    assert table.clearance(cells, t, footprint=1, out=out) is out
    assert np.all(np.isinf(table.clearance(np.empty(0, np.uint32), t)))
    with pytest.raises(QueryError, match=r"free_time: array of shape \(3,\)"):
        table.free_length(np.zeros(3, np.float32))
    with pytest.raises(QueryError, match=r"free_time\[1\] = NaN is not finite"):
        table.clearance(cells, np.r_[0.0, np.nan, np.zeros(len(table) - 2)])


def test_query_never_later_than_exact_contact(table: CollisionTable) -> None:
    """On random scenes of boxes, the table's time is never later than the exact first
    contact, and never earlier than the contact of the footprint grown by one cell."""
    spec, r = table.spec, table.spec.resolution
    rng = np.random.default_rng(2012)
    arr = table.paths.array
    for _scene in range(4):
        pts = []
        for _box in range(3):
            while True:
                c = rng.uniform([-2.8, -1.8], [2.8, 1.8])
                if np.hypot(*c) > 1.2:  # not under the chair at the start
                    break
            size = rng.uniform(0.05, 0.4, 2)
            gx, gy = np.meshgrid(np.arange(0, size[0], r / 2), np.arange(0, size[1], r / 2))
            pts.append(np.c_[c[0] + gx.ravel(), c[1] + gy.ravel()])
        cells = spec.cells_of_points(np.vstack(pts))
        centres = spec.cell_centres(cells)
        boxes = np.c_[centres - r / 2, centres + r / 2]
        for fp_index, fp in enumerate(table.footprints):
            t = table.query(cells, footprint=fp_index)
            for k, (v, w, h) in enumerate(arr):
                exact = first_contact(v, w, h, fp, boxes)
                exact = h if exact is None else exact
                assert t[k] <= exact + 1e-4, (k, t[k], exact)
                grown = first_contact(v, w, h, fp, boxes, grow=r)
                grown = h if grown is None else grown
                assert t[k] >= grown - 1e-4, (k, t[k], grown)


def test_a_path_is_free_at_most_until_it_leaves_the_grid() -> None:
    spec = GridSpec.centred(0.02, 2.0, 2.0)
    table = CollisionTable.build(PathSet(np.array([[1.0, 0.0, 3.0]])), [Footprint.wheelchair()], spec)
    t = table.query(np.array([], dtype=np.uint32))
    # The chair's front (x = 0.30 m) reaches the grid's edge (x = 1.0 m) after ~0.7 s.
    assert 0.6 < t[0] <= 0.7


# --- first_contact ---------------------------------------------------------------------


def test_first_contact() -> None:
    fp = Footprint.from_vertices([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    # Straight at 1 m/s towards a box 1 m ahead of the front edge.
    assert first_contact(1.0, 0.0, 4.0, fp, [[1.1, -0.05, 1.2, 0.05]]) == pytest.approx(1.0)
    assert first_contact(1.0, 0.0, 4.0, fp, [[1.1, -0.05, 1.2, 0.05]], grow=0.25) == pytest.approx(0.75)
    assert first_contact(1.0, 0.0, 0.5, fp, [[1.1, -0.05, 1.2, 0.05]]) is None
    assert first_contact(1.0, 0.0, 4.0, fp, np.zeros((0, 4))) is None
    assert first_contact(1.0, 0.0, 4.0, fp, [[1.1, -0.05, 1.2, 0.05]], t_start=2.0) is None
    with pytest.raises(PathError, match="omega = NaN"):
        first_contact(1.0, np.nan, 4.0, fp, [[1.0, 0.0, 1.1, 0.1]])
    with pytest.raises(PathError, match="horizon"):
        first_contact(1.0, 0.0, 0.0, fp, [[1.0, 0.0, 1.1, 0.1]])
    with pytest.raises(GeometryError, match=r"boxes\[0, 2\] = NaN"):
        first_contact(1.0, 0.0, 4.0, fp, [[1.0, 0.0, np.nan, 0.1]])
    with pytest.raises(GeometryError, match="xmin ≤ xmax"):
        first_contact(1.0, 0.0, 4.0, fp, [[1.0, 0.0, 0.5, 0.1]])
    with pytest.raises(GeometryError, match="grow"):
        first_contact(1.0, 0.0, 4.0, fp, [[1.0, 0.0, 1.1, 0.1]], grow=-1.0)


# --- OccupancyMap ----------------------------------------------------------------------


def some_map_yaml() -> Path:
    maps = sorted((DATA / "maps").glob("**/*.yaml"))
    if not maps:
        pytest.skip(f"no maps under {DATA / 'maps'} (set RADHAR_DATA)")
    return maps[0]


def test_map_loads_from_the_data_folder(spec: GridSpec) -> None:
    yaml = some_map_yaml()
    m = OccupancyMap.load(yaml)
    d = m.data
    assert d.dtype == np.int8 and d.shape == (m.height, m.width)
    assert not d.flags.writeable and d.base is not None  # a view of the map's memory
    assert m.source == str(yaml) and m.resolution > 0 and len(m.origin) == 3
    assert m.mode in ("trinary", "scale", "raw")
    assert m.occupied_fraction + m.free_fraction + m.unknown_fraction <= 1.0 + 1e-12
    assert m.occupied_fraction == pytest.approx(np.mean(d >= 100))
    # Cut a local grid where the map has an occupied cell.
    row, col = np.argwhere(d >= 100)[0]
    x = m.origin[0] + (col + 0.5) * m.resolution
    y = m.origin[1] + (row + 0.5) * m.resolution
    cells = m.local_cells(x, y, 0.3, spec)
    assert cells.dtype == np.uint32 and len(cells) > 0 and int(cells.max()) < spec.cells
    assert np.all(np.diff(cells.astype(np.int64)) > 0)
    unknown = m.local_cells(x, y, 0.3, spec, unknown_is_occupied=True)
    assert set(cells.tolist()) <= set(unknown.tolist())
    with pytest.raises(GeometryError, match="theta = NaN"):
        m.local_cells(x, y, np.nan, spec)


def test_map_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(MapError) as e:
        OccupancyMap.load(missing)
    assert isinstance(e.value, OSError) and str(missing) in str(e.value)
    assert e.value.errno == errno.ENOENT
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n")
    with pytest.raises(MapError, match="bad.yaml"):
        OccupancyMap.load(bad)


def test_map_from_array() -> None:
    values = np.zeros((20, 30), np.int8)
    values[5, 10] = 100  # row 5 from the bottom, column 10
    m = OccupancyMap.from_array(values, 0.1, (-1.0, -0.5, 0.0))
    assert (m.width, m.height, m.source) == (30, 20, "<in-memory map>")
    assert np.array_equal(m.data, values)
    # The robot standing on that cell's centre sees it around its origin.
    spec = GridSpec.centred(0.05, 1.0, 1.0)
    cells = m.local_cells(-1.0 + 1.05, -0.5 + 0.55, 0.0, spec)
    centres = spec.cell_centres(cells)
    assert len(cells) == 4 and np.all(np.abs(centres) < 0.1)
    with pytest.raises(GridError, match="outside int8"):
        OccupancyMap.from_array(np.full((2, 2), 300), 0.1)
    with pytest.raises(GridError, match="resolution"):
        OccupancyMap.from_array(values, 0.0)


# --- timing helpers --------------------------------------------------------------------


def test_time_queries(table: CollisionTable) -> None:
    cells = wall_cells(table.spec)
    warm = _core.time_queries(table, cells, 0, 50, False)
    assert warm.dtype == np.float64 and warm.shape == (50,) and np.all(warm > 0)
    cold = _core.time_queries(table, cells, footprint=1, repeats=3, cold=True, evict_bytes=1 << 20)
    assert cold.shape == (3,)
    assert 256 << 20 <= _core.cache_eviction_bytes() <= 1 << 30
    with pytest.raises(QueryError):
        _core.time_queries(table, cells, 5, 1, False)


def test_python_overhead_of_query_is_printed(capsys: pytest.CaptureFixture[str]) -> None:
    """Python overhead of `query(cells, out=out)` on the paper's table and corridor:
    time per call seen from Python minus the core query's own time (median of runs).
    Printed, never asserted: timings depend on the machine."""
    spec, paths = GridSpec.paper(), PathSet.paper_1000()
    table = CollisionTable.build(paths, Footprint.wheelchair(), spec)
    xs = -4.9 + 0.02 * np.arange(490) + 0.01
    a, b = np.meshgrid(np.arange(20), np.arange(20))
    pts = np.vstack(
        [
            np.c_[xs, np.full(490, 0.91)],
            np.c_[xs, np.full(490, -0.91)],
            np.c_[2.0 + 0.02 * a.ravel() + 0.01, -0.2 + 0.02 * b.ravel() + 0.01],
        ]
    )
    cells = spec.cells_of_points(pts)
    out = np.empty(len(table), np.float32)
    calls, runs = 10_000, 5
    per_call, core = [], []
    for _ in range(runs):
        query = table.query
        start = time.perf_counter()
        for _ in range(calls):
            query(cells, out=out)
        per_call.append((time.perf_counter() - start) / calls * 1e6)
        core.append(float(np.median(_core.time_queries(table, cells, 0, calls, False))))
    overhead = statistics.median(p - c for p, c in zip(per_call, core))
    # With no occupied cell the conversion of `cells` into the table's occupancy costs
    # nothing: what remains is the binding's own cost per call.
    empty, bare = np.empty(0, np.uint32), []
    for _ in range(runs):
        start = time.perf_counter()
        for _ in range(calls):
            query(empty, out=out)
        py_us = (time.perf_counter() - start) / calls * 1e6
        bare.append(py_us - float(np.median(_core.time_queries(table, empty, 0, calls, False))))
    with capsys.disabled():
        print(
            f"\n[radhar] query on the paper table, corridor of {len(cells)} cells: "
            f"{statistics.median(per_call):.2f} µs per Python call, "
            f"core query {statistics.median(core):.2f} µs, "
            f"overhead {overhead:.2f} µs (copying the cells into the occupancy included; "
            f"{statistics.median(bare):.2f} µs with no cell), median of {runs} runs of {calls} calls"
        )
    assert np.all(out <= 4.0)
