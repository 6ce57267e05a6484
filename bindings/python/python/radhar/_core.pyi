"""Native core of radhar (Rust, PyO3): types, queries and timing helpers.

Units are SI (m, s, rad, m/s, rad/s); the robot frame has x forward, y left, origin at
the point that follows the path. Geometry is float64, per-path results float32, cell
indices uint32.
"""

import os
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Literal, final, overload

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, TypeAlias

from radhar.types import (
    AssistConfig,
    ChairParams,
    EpisodeConfig,
    HapticGuidanceParams,
    JoystickMapParams,
    JoystickParams,
    Metrics,
    SafetyLimiterParams,
    StepRecord,
    TransitionPrior,
    UserModel,
)

_Path: TypeAlias = str | os.PathLike[str]
_F64: TypeAlias = npt.NDArray[np.float64]
_F32: TypeAlias = npt.NDArray[np.float32]
_U32: TypeAlias = npt.NDArray[np.uint32]

__all__ = [
    "CHAIR_PRESETS",
    "DEFAULT_DELTA",
    "DRIVER_GROUPS",
    "LOG_LOSS_FLOOR",
    "POLICY_COMPONENTS",
    "TICK_FIELDS",
    "AssistError",
    "Assistance",
    "BuildError",
    "CollisionTable",
    "ConfigError",
    "ControlConfigError",
    "ControlError",
    "Episode",
    "Footprint",
    "GeometryError",
    "GridError",
    "GridSpec",
    "HapticGuidance",
    "Joystick",
    "JoystickMap",
    "KernelError",
    "MapError",
    "OccupancyMap",
    "PathError",
    "PathSet",
    "PlanFilter",
    "QueryError",
    "RecognitionConfigError",
    "RecognitionError",
    "SafetyLimiter",
    "Scenario",
    "ScenarioError",
    "TableFileError",
    "World",
    "__version__",
    "cache_eviction_bytes",
    "chair_preset",
    "chair_responses",
    "chair_table",
    "default_config",
    "default_table",
    "default_transition_prior",
    "default_user_model",
    "driver_params",
    "first_contact",
    "kernel",
    "kernel_from_env",
    "kernels",
    "parse_policy",
    "plan_commands",
    "route_scores",
    "score_recognition",
    "set_kernel",
    "time_build",
    "time_plain_queries",
    "time_queries",
    "visual_guidance",
]

__version__: str
#: Names of the driver groups (RADHAR's user groups and cases).
DRIVER_GROUPS: list[str]

class GeometryError(ValueError):
    """Bad geometric input: a polygon, a footprint, a pose or a box (units: m, rad)."""

class PathError(ValueError):
    """Bad path input: the message names the path index and the field (v, omega or horizon)."""

class GridError(ValueError):
    """Bad grid input: a grid spec, cell indices, points, a mask or timed cells."""

class BuildError(ValueError):
    """A collision table cannot be built for these paths, footprints and grid."""

class QueryError(ValueError):
    """Bad query arguments: footprint index, output buffer, collision-free times."""

class MapError(OSError):
    """A world map (map_server YAML + image) cannot be read; the message names the file.

    ``errno`` is set when an operating-system error caused it (e.g. ENOENT).
    """

class TableFileError(OSError):
    """A collision-table file cannot be read or written, is corrupt, or was built for
    other parameters; the message names the file.

    ``errno`` is set when an operating-system error caused it (e.g. ENOENT).
    """

@final
class Footprint:
    """A robot footprint: the union of one or more simple polygons, vertices in metres
    in the robot frame (x forward, y left, origin at the point that follows the path).

    Supports ``==`` (so it is unhashable, like a list) and pickling.
    """

    def __new__(cls, polygons: Sequence[npt.ArrayLike]) -> Self:
        """Footprint(polygons): the union of ``polygons``, each an array-like of shape
        (k, 2) of vertices [m] (either orientation; stored counter-clockwise).

        Raises GeometryError naming the polygon and vertex (too few vertices, NaN/inf,
        self-intersection, no area, empty list).
        """
    @staticmethod
    def from_vertices(vertices: npt.ArrayLike) -> Footprint:
        """A footprint of one polygon from its (k, 2) vertices [m]."""
    @staticmethod
    def wheelchair() -> Footprint:
        """The default front-wheel-drive powered wheelchair: 1.05 m long (0.30 m ahead of
        the drive axle, 0.75 m behind it), 0.66 m wide, corners chamfered."""
    @staticmethod
    def wheelchair_arm_out_left() -> Footprint:
        """The default wheelchair with the driver's left arm outside the chair: a
        0.40 m × 0.15 m region beside the left armrest."""
    @property
    def polygons(self) -> list[_F64]:
        """The polygons, each a new (k, 2) float64 array of vertices [m], counter-clockwise."""
    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds (xmin, ymin, xmax, ymax) [m]."""
    @property
    def radius(self) -> float:
        """Largest distance of the footprint from the robot origin [m]."""
    def contains(self, x: float, y: float) -> bool:
        """Whether the robot-frame point (x, y) [m] lies inside or on the footprint."""
    def __eq__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

@final
class PathSet:
    """A validated, non-empty set of circular paths: each drives constant linear
    velocity v [m/s] and angular velocity omega [rad/s] for its horizon [s] from the
    robot's current pose.

    Supports ``len``, ``==`` (so it is unhashable, like a list) and pickling.
    """

    def __new__(cls, array: npt.ArrayLike) -> Self:
        """PathSet(array): paths from an array-like of shape (n, 3) of rows
        [v m/s, omega rad/s, horizon s]; v and omega finite, 0 < horizon < inf.

        Raises PathError naming the path index and the field.
        """
    @staticmethod
    def grid(nv: int, nw: int, v_max: float, w_max: float, horizon: float) -> PathSet:
        """The grid of nv × nw pairs: v evenly over [-v_max, v_max] [m/s], omega over
        [-w_max, w_max] [rad/s], each driven for ``horizon`` [s]; v-major order, the
        pair (0, 0) left out."""
    @staticmethod
    def paper_1000() -> PathSet:
        """The paper's 1000 paths: 25 speeds over |v| ≤ 1 m/s × 40 turn rates over
        |omega| ≤ 1 rad/s, horizon 4 s."""
    @staticmethod
    def paper_200() -> PathSet:
        """The paper's 200 paths (its Fig. 3): 5 speeds × 40 turn rates, horizon 4 s."""
    @property
    def array(self) -> _F64:
        """The paths as a new (n, 3) float64 array of rows [v m/s, omega rad/s, horizon s]."""
    @property
    def max_horizon(self) -> float:
        """Longest horizon [s]."""
    def __len__(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

@final
class GridSpec:
    """Geometry of a robot-centred local grid: cell (i, j) covers
    [i·r, (i+1)·r) × [j·r, (j+1)·r) in the robot frame [m], r the resolution; the grid
    holds columns i_min..i_min+nx and rows j_min..j_min+ny. Cells are numbered row by
    row like a numpy array of shape (ny, nx): index = (j − j_min)·nx + (i − i_min).

    Immutable; supports ``==``, ``hash`` and pickling.
    """

    def __new__(cls, resolution: float, i_min: int, j_min: int, nx: int, ny: int) -> Self:
        """GridSpec(resolution, i_min, j_min, nx, ny): cell side ``resolution`` [m] > 0,
        first column ``i_min`` and row ``j_min`` (cell indices), ``nx`` columns and
        ``ny`` rows (≥ 1). Raises GridError."""
    @staticmethod
    def centred(resolution: float, length: float, width: float) -> GridSpec:
        """A grid of ``length`` × ``width`` [m] centred on the robot origin, cells of
        ``resolution`` [m]."""
    @staticmethod
    def paper() -> GridSpec:
        """The paper's grid: 2 cm cells over 9.8 m × 7 m (490 × 350 = 171,500 cells)."""
    @staticmethod
    def covering(resolution: float, x0: float, y0: float, x1: float, y1: float) -> GridSpec:
        """The smallest grid of cells of ``resolution`` [m] that covers the robot-frame
        box [x0, x1] × [y0, y1] [m] (with a margin of a cell or two)."""
    @property
    def resolution(self) -> float:
        """Cell side [m]."""
    @property
    def i_min(self) -> int:
        """Index i of the first column."""
    @property
    def j_min(self) -> int:
        """Index j of the first row."""
    @property
    def nx(self) -> int:
        """Number of columns (along x)."""
    @property
    def ny(self) -> int:
        """Number of rows (along y)."""
    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): the shape of a row-major numpy array of the grid's cells."""
    @property
    def cells(self) -> int:
        """Number of cells, nx·ny."""
    @property
    def extent(self) -> tuple[float, float, float, float]:
        """The robot-frame box the grid covers: (xmin, ymin, xmax, ymax) [m]."""
    def cells_of_points(self, points: npt.ArrayLike) -> _U32:
        """Indices (uint32, sorted, unique) of the cells that contain the robot-frame
        ``points``, an (n, 2) array [m]; points outside the grid are dropped, non-finite
        points refused (GridError naming the point)."""
    def cell_centres(self, cells: npt.ArrayLike) -> _F64:
        """Centres of the given cells (uint32 indices) as an (n, 2) float64 array
        [x m, y m], robot frame. Raises GridError for an index outside the grid."""
    def __eq__(self, value: object, /) -> bool: ...
    def __hash__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

@final
class CollisionTable:
    """The precomputed collision table of a path set × one or more footprints on one
    local grid (paper section III). Queries give every path's collision-free time [s]:
    never later than the exact first contact, at most about one cell of travel earlier.

    The table keeps its query working memory, so a warm query allocates nothing on the
    Rust side. Queries keep the GIL (about 10 µs on the paper's table; a thread that
    gives the GIL away may wait up to the interpreter's switch interval to get it back
    while another thread runs Python); build, cached, load, load_matching, save and
    clearance release it.
    """

    @staticmethod
    def build(paths: PathSet, footprints: Footprint | Sequence[Footprint], spec: GridSpec) -> CollisionTable:
        """Builds the table of ``paths`` × ``footprints`` (one Footprint or a list;
        queries pick one by index) over the local grid ``spec``, on all cores, without
        the GIL. Raises BuildError."""
    @staticmethod
    def cached(
        dir: _Path, paths: PathSet, footprints: Footprint | Sequence[Footprint], spec: GridSpec
    ) -> tuple[CollisionTable, str]:
        """Loads the table for these parameters from the folder ``dir``, or builds it and
        saves it there when the file is missing, corrupt or for other parameters.
        Returns (table, status), status "loaded", "built" or "rebuilt: <why>".
        Raises TableFileError (an OSError) when the folder cannot be written."""
    def save(self, path: _Path) -> None:
        """Writes the table to the file ``path`` (atomically: a temporary file renamed
        into place); raises TableFileError (an OSError)."""
    @staticmethod
    def load(path: _Path) -> CollisionTable:
        """Reads a table file, checking its version, checksum and layout; raises
        TableFileError (an OSError) naming the file when it is unreadable or corrupt."""
    @staticmethod
    def load_matching(
        path: _Path, paths: PathSet, footprints: Footprint | Sequence[Footprint], spec: GridSpec
    ) -> CollisionTable:
        """As ``load``, and checks that the file was built for exactly these paths,
        footprints and grid (TableFileError otherwise)."""
    @property
    def spec(self) -> GridSpec:
        """The local grid the table was built for."""
    @property
    def paths(self) -> PathSet:
        """The paths, in the user's order (the order of every per-path result)."""
    @property
    def footprints(self) -> list[Footprint]:
        """The footprints; queries choose one by its index in this list."""
    def __len__(self) -> int:
        """Number of paths."""
    @property
    def nbytes(self) -> int:
        """Memory of the table's arrays [bytes]."""
    def stats(self) -> dict[str, int]:
        """Size figures: {"entries": (cell, path) entries outside the start footprints,
        "windows": 32-path windows holding them, "zero_cells": cells under a footprint
        at the start pose, "bytes": memory of the arrays}, summed over footprints."""
    def step_durations(self) -> _F32:
        """Time step of each path's pose sampling [s], float32, user order."""
    def query(
        self,
        cells: npt.ArrayLike,
        footprint: int = 0,
        timed: npt.ArrayLike | None = None,
        out: _F32 | None = None,
    ) -> _F32:
        """Collision-free time of every path [s] (float32, len(table), user order)
        against the occupied ``cells`` (uint32 indices into the grid, any order, repeats
        allowed; a C-contiguous np.uint32 array is read without a copy, other integer
        arrays are checked and converted). A path free to its horizon gets its horizon;
        never later than the exact contact, at most one cell early. A path whose
        footprint would reach past the grid before its horizon is free at most until
        then: beyond the grid nothing is known.

        ``footprint`` indexes ``footprints``. ``timed`` adds cells occupied only during a
        window: a float array (m, 3) of rows [cell, t0 s, t1 s], or a structured array
        with fields cell, t0, t1 (``radhar.TIMED_DTYPE``). ``out``, when given, must be a
        writeable C-contiguous float32 array of len(table); it is filled in place and
        returned.

        Raises GridError (cells, timed), QueryError (footprint, out).
        """
    def query_mask(
        self,
        mask: npt.ArrayLike,
        footprint: int = 0,
        timed: npt.ArrayLike | None = None,
        out: _F32 | None = None,
    ) -> _F32:
        """As ``query``, the occupied cells given by a bool ``mask`` of shape
        spec.shape = (ny, nx), row-major (True = occupied; integer masks: non-zero).
        Raises GridError for another shape."""
    def query_points(
        self,
        points: npt.ArrayLike,
        footprint: int = 0,
        timed: npt.ArrayLike | None = None,
        out: _F32 | None = None,
    ) -> _F32:
        """As ``query``, the occupied cells being those that contain the robot-frame
        ``points``, an (n, 2) float64 array [m]; points off the grid are ignored,
        non-finite points refused (GridError)."""
    def free_length(self, free_time: npt.ArrayLike, out: _F32 | None = None) -> _F32:
        """Collision-free length of every path [m] (float32): the distance the robot
        origin travels, |v|·t, from the collision-free times ``free_time`` [s]."""
    def clearance(
        self,
        cells: npt.ArrayLike,
        free_time: npt.ArrayLike,
        footprint: int = 0,
        out: _F32 | None = None,
    ) -> _F32:
        """Clearance of every path [m] (float32): distance from the footprint swept up to
        its collision-free time ``free_time[k]`` [s] to the nearest occupied cell of
        ``cells`` (uint32 indices), accurate to about one cell; 0 for a path blocked at
        once, inf when no cell is occupied. Runs without the GIL (a distance transform
        of the whole grid: milliseconds), reusing its working memory between calls."""

@final
class OccupancyMap:
    """A world occupancy map as ROS map_server loads it: cell (col, row) covers
    [col·r, (col+1)·r) × [row·r, (row+1)·r) [m] in the map frame, whose pose in the
    world is ``origin``; row 0 is the bottom row. Values: 0 free … 100 occupied,
    −1 unknown.
    """

    @staticmethod
    def load(yaml_path: _Path) -> OccupancyMap:
        """Reads a map from its map_server YAML (``image``, ``resolution`` [m/pixel],
        ``origin`` [x m, y m, yaw rad], ``negate``, ``occupied_thresh``, ``free_thresh``,
        optional ``mode``) and the PGM/PPM image it names. Raises MapError (an OSError)
        naming the file and what to fix."""
    @staticmethod
    def from_array(
        data: npt.ArrayLike, resolution: float, origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> OccupancyMap:
        """A map from cell values: an integer array of shape (height, width), bottom row
        first (0 free … 100 occupied, −1 unknown; int8 range), cells of ``resolution``
        [m], the lower-left cell's corner at ``origin`` = (x m, y m, yaw rad) in the
        world. Raises GridError / GeometryError."""
    @property
    def resolution(self) -> float:
        """Side of a cell [m]."""
    @property
    def origin(self) -> tuple[float, float, float]:
        """Pose of the map frame in the world (x m, y m, yaw rad): the lower-left corner
        of cell (0, 0)."""
    @property
    def width(self) -> int:
        """Number of columns (along the map's x)."""
    @property
    def height(self) -> int:
        """Number of rows (along the map's y)."""
    @property
    def source(self) -> str:
        """The YAML the map was read from (``<in-memory map>`` for ``from_array``)."""
    @property
    def mode(self) -> str:
        """How pixels became values: "trinary", "scale" or "raw"."""
    @property
    def data(self) -> npt.NDArray[np.int8]:
        """The cell values, a read-only int8 array of shape (height, width), bottom row
        first: a view of the map's memory (no copy), kept alive by the array."""
    @property
    def occupied_fraction(self) -> float:
        """Fraction of cells that are occupied (value ≥ 100)."""
    @property
    def free_fraction(self) -> float:
        """Fraction of cells that are free (value 0)."""
    @property
    def unknown_fraction(self) -> float:
        """Fraction of cells that are unknown (value < 0)."""
    def local_cells(
        self, x: float, y: float, theta: float, spec: GridSpec, unknown_is_occupied: bool = False
    ) -> _U32:
        """The occupied cells (uint32 indices, sorted, unique) of the local grid ``spec``
        cut at the robot's world pose (x m, y m, theta rad). Conservative: every local
        cell that overlaps an occupied map cell is occupied; with
        ``unknown_is_occupied``, unknown cells and everything off the map are too.
        A non-finite pose raises GeometryError. Keeps the GIL (a per-tick call, about
        0.1 ms on the paper's grid)."""

def first_contact(
    v: float,
    omega: float,
    horizon: float,
    footprint: Footprint,
    boxes: npt.ArrayLike,
    grow: float = 0.0,
    t_start: float = 0.0,
) -> float | None:
    """First time t in [t_start, horizon] [s] at which ``footprint``, grown by ``grow``
    [m] on every side, touches one of the closed ``boxes`` (an (m, 4) array of rows
    [xmin, ymin, xmax, ymax] [m], robot frame at the path's start) while driving the
    circular path (v [m/s], omega [rad/s]) for ``horizon`` [s]; None if it never does.

    Exact (continuous geometry, no grid) and slow: every vertex against every box. The
    table's query must never report a later time than this with grow = 0 for the
    boxes of the occupied cells. Raises PathError / GeometryError. Runs without the GIL
    from 1000 boxes on.
    """

def time_queries(
    table: CollisionTable,
    cells: npt.ArrayLike,
    footprint: int = 0,
    repeats: int = 1000,
    cold: bool = False,
    evict_bytes: int | None = None,
    kernel: str | None = None,
) -> _F64:
    """Wall time of each of ``repeats`` queries [µs], float64, measured with a monotonic
    clock around the core query alone (no Python, no argument conversion), on the
    occupied ``cells`` (uint32 indices) with footprint ``footprint``.

    After one untimed warm-up query, with ``cold`` each timed query is preceded by a
    read-and-write pass over a scratch buffer of ``evict_bytes`` bytes (default
    ``cache_eviction_bytes()``: 2 × the last-level cache, 256 MiB … 1 GiB, allocated
    once per call) so that the table is not in any cache. ``kernel`` names the kernel
    path (default: the active one; ``KernelError`` for one this CPU lacks). Runs
    without the GIL.
    """

def time_plain_queries(
    table: CollisionTable, cells: npt.ArrayLike, footprint: int = 0, repeats: int = 1000
) -> tuple[_F64, bool]:
    """Wall time of each of ``repeats`` hot queries [µs], float64, of the plain
    Algorithm 1 on ``table``'s entries (a list of (path, first step) per cell, the least
    step per path over the occupied cells: no windows, no vectors), on the same
    ``cells``; and whether it gave the table's free times bit for bit. The baseline
    that ``radhar bench collision`` times the kernels against. Runs without the GIL."""

class KernelError(ValueError):
    """A kernel path (``RADHAR_KERNEL``, ``set_kernel``) that is unknown or that this
    CPU lacks."""

def kernel() -> str:
    """The kernel path the core runs now: "avx512", "avx2" or "portable"."""

def kernels() -> list[str]:
    """The kernel paths this CPU runs, fastest first."""

def set_kernel(name: str) -> None:
    """Makes every later kernel call of this process run the path ``name``; raises
    KernelError for an unknown name or a path this CPU lacks. Every path gives the same
    results bit for bit."""

def kernel_from_env() -> str | None:
    """The path ``RADHAR_KERNEL`` asks for (None when unset); raises KernelError when it
    names an unknown path or one this CPU lacks (the library then warns and runs the
    default path; the command line refuses)."""

def time_build(paths: PathSet, footprints: Footprint | Sequence[Footprint], spec: GridSpec) -> float:
    """Wall time of building the table of ``paths`` × ``footprints`` on ``spec`` [s],
    measured in Rust around the core build alone (all cores, without the GIL)."""

def cache_eviction_bytes() -> int:
    """The default size of the cache-evicting buffer of ``time_queries`` [bytes]: twice
    the largest last-level cache that sysfs reports for CPU 0, clamped to
    256 MiB … 1 GiB; 1 GiB when sysfs says nothing."""

class ScenarioError(ValueError):
    """A scenario file is malformed: the message names the file, the line and the field."""

class ConfigError(ValueError):
    """An episode setting is out of range or misspelt: the message names the field;
    `path` is its path in the configuration (``chair.v_max``), `value` its value and
    `allowed` what it must be, each None where the error is not one parameter's."""

    path: str | None
    value: str | None
    allowed: str | None

@final
class Scenario:
    """A scenario: world, start, goals, time limit, success condition and people, read
    from a versioned YAML file."""

    @staticmethod
    def load(path: _Path) -> Scenario:
        """Reads and validates a scenario file; errors name the file, line and field."""
    @staticmethod
    def parse(text: str, file: _Path = ..., folder: _Path | None = None) -> Scenario:
        """Parses scenario text; `file` names it in messages, relative map paths resolve
        against `folder`."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def start(self) -> tuple[float, float, float]:
        """Start pose (x [m], y [m], theta [rad])."""
    @property
    def time_limit(self) -> float:
        """[s]"""
    @property
    def chair(self) -> str | None:
        """The chair preset the scenario is meant for, or None."""
    @property
    def map_path(self) -> str | None:
        """The map file the world stands on, if any."""
    def to_dict(self) -> dict[str, Any]:
        """The whole scenario as plain data."""
    def obstacles(self) -> list[_F64]:
        """Every drawn obstacle as a convex polygon (k, 2) [m, world]."""

@final
class World:
    """The rasterised static world of a scenario."""

    def __new__(cls, scenario: Scenario, resolution: float = 0.02) -> Self: ...
    @property
    def occupancy(self) -> npt.NDArray[np.uint8]:
        """(ny, nx), 1 = occupied; row 0 is the lowest y."""
    @property
    def resolution(self) -> float:
        """Cell side [m]."""
    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [m]."""
    def raycast(self, x: float, y: float, angle: float, max_range: float) -> float:
        """Range [m] to the first occupied cell, inf beyond max_range."""
    def distance(self, x: float, y: float) -> float:
        """Distance [m] to the nearest occupied cell (within a cell)."""

@final
class Episode:
    """A scenario stepped with a driver at a fixed tick; deterministic given the seed."""

    def __new__(
        cls,
        scenario: Scenario,
        table: CollisionTable,
        config: EpisodeConfig | Mapping[str, Any] | str | None = None,
        world: World | None = None,
    ) -> Self:
        """An episode of `scenario` checking plans with `table`; `config` overrides the
        defaults (``radhar.sim.default_config()``), a mapping or JSON text. A field
        misspelt or out of range raises ConfigError with its `path`."""
    def step(
        self,
        joystick: tuple[float, float] | None = None,
        command: tuple[float, float] | None = None,
        plans: bool = False,
        meant_plan: int | None = None,
        meant_command: tuple[float, float] | None = None,
    ) -> StepRecord:
        """One tick; returns the tick record (``radhar.types.Tick``, with ``plans`` when
        asked) and its events. A non-finite or out-of-range command, or joystick under
        policy ``none``, raises ValueError and integrates nothing; under any other
        policy a broken joystick signal brakes the chair to a stop (an
        ``assistance_stop`` event says why). With `joystick`, `meant_plan` (a path
        index) or `meant_command` (v [m/s], omega [rad/s], read as the nearest plan
        in command space) says what the driver means, and the recognition is scored
        against it; without either the update counts as ``recognition_unscored``."""
    def run(self, max_time: float | None = None) -> str:
        """Runs the driver model to the end or `max_time` [s]; returns the status."""
    def time_run(self, seconds: float) -> tuple[float, float]:
        """Times `seconds` of simulated time: (simulated s, wall s)."""
    def time_decision_ticks(
        self,
        ticks: int,
        user_model: UserModel | Mapping[str, Any] | str | None = None,
        prior: TransitionPrior | Mapping[str, Any] | str | None = None,
        policy: str | None = None,
    ) -> _F64:
        """Duration of each of `ticks` cycles of the assistance pipeline (``Assistance::update``)
        on the episode's scans, with the episode's settings and every component on unless
        `policy` names others [µs]."""
    @property
    def time(self) -> float:
        """Simulated time [s]."""
    @property
    def status(self) -> str: ...
    def metrics(self) -> Metrics:
        """The metrics so far."""
    def set_policy(self, policy: str) -> None:
        """Switches the shared-control policy from the next tick on (e.g. "haptic+safety_limiter")."""
    def set_profiling(self, on: bool) -> None:
        """Switches the timing of each phase of a tick on (from zero) or off."""
    def phase_times(self) -> dict[str, Any] | None:
        """Wall-clock seconds per phase of the ticks stepped since profiling was switched on."""
    def config(self) -> str:
        """The configuration as JSON text."""
    def acting_posterior(self) -> _F64 | None:
        """The posterior of the plan filter that acts (plan assistance's), None without one."""
    def local_cells(self) -> _U32:
        """Occupied cells of the scan-built local grid of the last tick."""
    def trajectory(self) -> _F64:
        """The true pose every 0.1 s from the start and at the end: (n, 4) of t [s], x [m], y [m], θ [rad]."""
    def driver_free_time(self) -> _F32:
        """Each path's collision-free time as the driver model last saw the scene [s]."""
    @property
    def footprints(self) -> list[Footprint]:
        """The footprints the episode checks plans with (its table's: upright, then, if
        any, with the driver's arm out) [m], robot frame: the origin at the drive-axle
        midpoint, the point the pose follows."""
    @property
    def world(self) -> World: ...

def default_config() -> str:
    """The default episode configuration as JSON text."""

def default_table() -> CollisionTable:
    """The table episodes use by default (``Episode::default_table``): the paper's 1000
    paths, the default chair upright and with the left arm out, on the 2 cm grid."""

#: Names of the built-in chairs (``radhar::sim::CHAIR_PRESETS``).
CHAIR_PRESETS: tuple[str, ...]

def chair_preset(name: str) -> str:
    """The built-in chair `name` as JSON text: name, source, config (chair, scanners,
    the recognition's limits), footprints; ConfigError at ``chair.preset`` otherwise."""

def chair_table(name: str) -> CollisionTable:
    """The collision table of the built-in chair `name` (about 0.3 s to build)."""

#: The tick record's fields (``radhar::sim::TICK_FIELDS``): name, kind, length (of a
#: vector), entry names, required, lowest, highest (None: unbounded), description.
TICK_FIELDS: tuple[tuple[str, str, int, str, bool, float | None, float | None, str], ...]

def chair_responses(
    chair: ChairParams | Mapping[str, Any] | str,
    commands: npt.NDArray[np.float64],
    v0: float,
    w0: float,
    dt: float,
    ticks: Sequence[int],
) -> npt.NDArray[np.float64]:
    """Poses (P, S, 3) [m, m, rad] of the chair holding each command (P, 2) from
    (v0 [m/s], w0 [rad/s]), stepped in ticks of `dt` [s], after each of `ticks`."""

def route_scores(
    scenario: Scenario,
    paths: PathSet,
    goal: npt.NDArray[np.int64],
    pose: npt.NDArray[np.float64],
    free: npt.NDArray[np.float32],
    *,
    resolution: float = 0.05,
    clearance: float = 0.3,
    world_resolution: float = 0.02,
) -> npt.NDArray[np.float64]:
    """How well each plan follows the route to destination `goal[k]` (T,) from
    `pose[k]` (T, 3) with free times `free[k]` (T, N) [s]: (T, N) [m of route], -inf
    for plans ruled out (``radhar::sim::RouteLabeller::scores``)."""

def driver_params(group: str) -> str:
    """The parameters of a driver group as JSON text."""

class RecognitionError(ValueError):
    """Bad recognition input or model: the message names the field or parameter."""

class RecognitionConfigError(RecognitionError, ConfigError):
    """A user model or transition prior misspelt: a RecognitionError and a ConfigError,
    whose `path` names the field within the model."""

@final
class PlanFilter:
    """The posterior over a path set's plans given the joystick signals so far."""

    def __new__(
        cls,
        paths: PathSet,
        user_model: UserModel | Mapping[str, Any] | str | None = None,
        prior: TransitionPrior | Mapping[str, Any] | str | None = None,
    ) -> Self:
        """A filter over the plans of `paths`; `user_model` and `prior` each a mapping
        or JSON text (default: the parametric model and the default prior). A misspelt
        field raises RecognitionConfigError with its `path`."""
    def update(self, joystick: tuple[float, float], free_time: npt.NDArray[np.float32], dt: float) -> str:
        """One tick; returns "updated", "all_blocked" or "underflow"."""
    @property
    def posterior(self) -> _F64:
        """Probability of each plan, summing to 1."""
    def most_likely(self) -> int: ...
    def reset(self) -> None: ...
    def user_model(self) -> str:
        """The user model as JSON text."""
    @property
    def log_evidence(self) -> float:
        """ln p(u_k | u_1..k-1) of the last update (NaN before one, -inf after an underflow)."""
    @property
    def spasm_probability(self) -> float:
        """Probability that the driver is in a spasm after the last update [1]: 0
        without the user model's ``spasm``, before the first update and after a reset."""
    @overload
    def run(
        self,
        joystick: npt.NDArray[np.float64],
        free_time: npt.NDArray[np.float32],
        dt: float,
        posteriors: bool = False,
        spasm: Literal[False] = False,
    ) -> tuple[_F64, npt.NDArray[np.float64] | None]:
        """Filters a whole drive: each tick's log evidence (T,) and posteriors (T, N) or None."""
    @overload
    def run(
        self,
        joystick: npt.NDArray[np.float64],
        free_time: npt.NDArray[np.float32],
        dt: float,
        posteriors: bool = False,
        *,
        spasm: Literal[True],
    ) -> tuple[_F64, npt.NDArray[np.float64] | None, _F64]:
        """With ``spasm=True`` also each tick's spasm probability (T,) [1], third."""
    @overload
    def run(
        self,
        joystick: npt.NDArray[np.float64],
        free_time: npt.NDArray[np.float32],
        dt: float,
        posteriors: bool = False,
        spasm: bool = False,
    ) -> tuple[_F64, npt.NDArray[np.float64] | None] | tuple[_F64, npt.NDArray[np.float64] | None, _F64]:
        """The pair (log evidence, posteriors or None), or with ``spasm`` the triple."""
    def time_updates(
        self, joystick: tuple[float, float], free_time: npt.NDArray[np.float32], dt: float, repeats: int
    ) -> _F64:
        """Duration of each of `repeats` updates on a copy of the filter [µs]."""

def default_user_model() -> str:
    """The default user model as JSON text."""

def default_transition_prior() -> str:
    """The default transition prior as JSON text."""

#: Probability floor in the recognition scorer's log loss.
LOG_LOSS_FLOOR: float

#: The default tolerance in command space of the recognition scorer [1, deflection].
DEFAULT_DELTA: float

def score_recognition(
    posteriors: npt.NDArray[np.float64],
    true_plans: npt.NDArray[np.int64],
    blocked: npt.NDArray[np.bool_] | None = None,
    commands: npt.NDArray[np.float64] | None = None,
    delta: float | None = None,
) -> dict[str, Any]:
    """The core's recognition scorer (ties count against the true plan, blocked ticks
    apart): a dict of the score's fields, ``mass`` and ``rank`` per scored tick."""

def plan_commands(paths: PathSet, limits: tuple[float, float, float]) -> npt.NDArray[np.float64]:
    """Each plan's command as deflections (N, 2) for a chair of `limits` (v_max,
    v_reverse_max, omega_max), clamped to [-1, 1]: the parametric user model's mean."""

#: The shared-control policy's components, in the order a policy's name lists them.
POLICY_COMPONENTS: tuple[str, ...]

def parse_policy(text: str) -> str:
    """The canonical name of the policy `text` names (ValueError with the reason)."""

class ControlError(ValueError):
    """Bad shared-control input or parameter: the message names it."""

class ControlConfigError(ControlError, ConfigError):
    """A shared-control parameter misspelt or out of range: a ControlError and a
    ConfigError, whose `path` names the field within the parameters."""

@final
class Joystick:
    """The 2-DOF haptic joystick (mass, centring spring, damper, gate, motor)."""

    def __new__(cls, params: JoystickParams | Mapping[str, Any] | str | None = None) -> Self:
        """A stick at rest; `params` a mapping or JSON text (ControlConfigError naming
        a misspelt or out-of-range field)."""
    def step(self, dt: float, hand: tuple[float, float], motor: tuple[float, float]) -> tuple[float, float]:
        """Advances `dt` [s] under the hand and motor forces [N]; returns the motor force applied [N]."""
    @property
    def deflection(self) -> tuple[float, float]:
        """Deflection (forward, turn) [1], inside the unit disc."""
    def params(self) -> str:
        """The parameters as JSON text."""
    def holding_force(self, deflection: tuple[float, float]) -> tuple[float, float]:
        """Hand force that holds the stick at `deflection` against the spring [N]."""

@final
class JoystickMap:
    """The map from deflection to the command (v [m/s], omega [rad/s])."""

    def __new__(cls, params: JoystickMapParams | Mapping[str, Any] | str | None = None) -> Self:
        """`params` a mapping or JSON text (ControlConfigError naming a misspelt or
        out-of-range field)."""
    def command(self, deflection: tuple[float, float]) -> tuple[float, float]:
        """The command (v, omega) of a deflection."""
    def params(self) -> str:
        """The parameters as JSON text."""

@final
class SafetyLimiter:
    """The safety limiter: a free path at least as long as the stopping distance plus a margin."""

    def __new__(cls, params: SafetyLimiterParams | Mapping[str, Any] | str | None = None) -> Self:
        """`params` a mapping or JSON text (ControlConfigError naming a misspelt or
        out-of-range field)."""
    def limit(
        self, asked: tuple[float, float], paths: PathSet, free_time: npt.NDArray[np.float32]
    ) -> dict[str, Any]:
        """{"command": (v, omega), "path": int | None, "free": m (rad on the spot), "reason": str}."""
    def stopping_distance(self, speed: float) -> float:
        """Distance needed to stop from `speed` [m/s], margin included [m]."""
    def params(self) -> str:
        """The parameters as JSON text."""

class AssistError(ValueError):
    """Malformed input to the assistance (a missing or unknown scan field, a wrong shape): the message names the field."""

@final
class Assistance:
    """The assistance pipeline on your own data: scans -> local grid (with memory) -> every path's
    collision check -> recognition -> limiter with deflection, haptic force, screen."""

    def __new__(
        cls, table: CollisionTable, config: AssistConfig | Mapping[str, Any] | str | None = None
    ) -> Self:
        """The assistance checking plans with `table`; `config` a mapping or JSON text
        (ConfigError naming a misspelt or out-of-range field)."""
    def update(
        self,
        t: float,
        odom: tuple[float, float, float],
        joystick: tuple[float, float],
        scans: Sequence[dict[str, Any] | None],
        people: Sequence[tuple[float, float, float, float, float]] = ...,
        footprint: int = 0,
        velocity: tuple[float, float] = ...,
    ) -> dict[str, Any]:
        """One cycle at `t` [s]: {"status", "command", "force", "free_time", "plan", "screen", "limit", "why", "error"}."""
    def reset(self) -> None:
        """Starts afresh: forgets the memory, the posterior, the deflection's side and the last time."""
    def config(self) -> str:
        """The settings as JSON text."""
    def remembered(self) -> int:
        """Points the memory holds now."""

@final
class HapticGuidance:
    """Haptic guidance from the collision-free paths."""

    def __new__(cls, params: HapticGuidanceParams | Mapping[str, Any] | str | None = None) -> Self:
        """`params` a mapping or JSON text (ControlConfigError naming a misspelt or
        out-of-range field)."""
    def field(
        self,
        paths: PathSet,
        free_time: npt.NDArray[np.float32],
        deflections: npt.NDArray[np.float64],
        map: JoystickMapParams | Mapping[str, Any] | str | None = None,
        reach: float = 0.6,
    ) -> tuple[npt.NDArray[np.float64], _F64]:
        """Motor force [N] (M, 2) and freedom [1] (M,) at each deflection (M, 2)."""
    def params(self) -> str:
        """The parameters as JSON text."""

def visual_guidance(paths: PathSet, free_time: npt.NDArray[np.float32], sectors: int = 36) -> _F64:
    """Free reach [m] in `sectors` equal directions around the chair: entry s covers the
    bearings [-π + s·2π/n, -π + (s+1)·2π/n) [rad] (0 = ahead, positive to the left), so
    straight ahead is the middle entry; 0 where no path goes that way."""
