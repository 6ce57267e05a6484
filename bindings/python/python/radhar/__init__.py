"""radhar: semi-autonomous wheelchair navigation after the RADHAR framework (KU Leuven).

The native core (Rust, module :mod:`radhar._core`) checks a large, fixed set of circular
paths for collisions against a robot-centred occupancy grid through a precomputed
lookup table, fast enough for a 1 kHz control loop. This package re-exports it:

* :class:`Footprint` -- the robot outline, a union of polygons [m];
* :class:`PathSet` -- candidate paths (v [m/s], omega [rad/s], horizon [s]);
* :class:`GridSpec` -- the local grid (cell side [m], index ranges);
* :class:`CollisionTable` -- the table: build, cache, save/load, query;
* :class:`OccupancyMap` -- ROS map_server world maps, cut into local grids;
* :func:`first_contact` -- the exact, table-free checker, for cross-checks;
* :class:`PlanFilter` -- Bayesian recognition of the plan the driver means (see
  :mod:`radhar.recognition`);
* :class:`Scenario`, :class:`World`, :class:`Episode` -- the simulator (see
  :mod:`radhar.sim` for built-in scenarios, drivers and episode runs);
* :class:`Joystick`, :class:`JoystickMap`, :class:`SafetyLimiter`,
  :class:`HapticGuidance`, :func:`visual_guidance` -- shared control (parameters as
  dicts or JSON text);
* :mod:`radhar.types` -- the configuration, the tick record and the metrics as
  ``TypedDict`` classes for mypy (:class:`EpisodeConfig`, :class:`Tick`, ...).

Units are SI everywhere (m, s, rad, m/s, rad/s). The robot frame has x forward, y left
and its origin at the point that follows the path. Geometry goes in and out as numpy
float64, per-path results as float32, cell indices as uint32.

Errors are named exceptions: :class:`GeometryError`, :class:`PathError`,
:class:`GridError`, :class:`BuildError`, :class:`QueryError` subclass ``ValueError``;
:class:`ScenarioError` and :class:`ConfigError` (the simulator's),
:class:`RecognitionError` and :class:`ControlError` too; a misspelt or out-of-range
parameter of a shared-control class or of a plan filter's model raises
:class:`ControlConfigError` or :class:`RecognitionConfigError`, each both its
component's error and a :class:`ConfigError` (with the field's ``path``);
:class:`MapError` and :class:`TableFileError` subclass ``OSError``.

The hot kernels (the collision query, the scanners' ray walk, the local grid's
binning) run one of several code paths, all with the same results bit for bit:
:func:`kernels` lists those this CPU runs ("avx512", "avx2", "portable"), :func:`kernel`
names the one running, :func:`set_kernel` (or ``RADHAR_KERNEL`` in the environment)
forces one; :class:`KernelError` (a ``ValueError``) refuses an unknown one or one the
CPU lacks.

Example::

    import numpy as np
    import radhar

    spec = radhar.GridSpec.centred(0.05, 9.8, 7.0)
    table = radhar.CollisionTable.build(radhar.PathSet.grid(5, 8, 1.0, 1.0, 4.0),
                                        radhar.Footprint.wheelchair(), spec)
    wall = np.array([[1.3, -1.5 + 0.05 * k] for k in range(60)])
    free_time = table.query(spec.cells_of_points(wall))   # [s], one per path
"""

from __future__ import annotations

import numpy as np

from radhar._core import (
    Assistance,
    AssistError,
    BuildError,
    CollisionTable,
    ConfigError,
    ControlConfigError,
    ControlError,
    Episode,
    Footprint,
    GeometryError,
    GridError,
    GridSpec,
    HapticGuidance,
    Joystick,
    JoystickMap,
    KernelError,
    MapError,
    OccupancyMap,
    PathError,
    PathSet,
    PlanFilter,
    QueryError,
    RecognitionConfigError,
    RecognitionError,
    SafetyLimiter,
    Scenario,
    ScenarioError,
    TableFileError,
    World,
    __version__,
    first_contact,
    kernel,
    kernels,
    set_kernel,
    visual_guidance,
)
from radhar.types import AssistConfig, EpisodeConfig, Metrics, StepRecord, Tick

#: Structured dtype accepted as ``timed`` by the queries: a cell index and the window
#: [t0, t1] [s] during which it is occupied (an (m, 3) float array works too).
TIMED_DTYPE = np.dtype([("cell", "<u4"), ("t0", "<f4"), ("t1", "<f4")])

__all__ = [
    "TIMED_DTYPE",
    "AssistConfig",
    "AssistError",
    "Assistance",
    "BuildError",
    "CollisionTable",
    "ConfigError",
    "ControlConfigError",
    "ControlError",
    "Episode",
    "EpisodeConfig",
    "Footprint",
    "GeometryError",
    "GridError",
    "GridSpec",
    "HapticGuidance",
    "Joystick",
    "JoystickMap",
    "KernelError",
    "MapError",
    "Metrics",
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
    "StepRecord",
    "TableFileError",
    "Tick",
    "World",
    "__version__",
    "first_contact",
    "kernel",
    "kernels",
    "set_kernel",
    "visual_guidance",
]
