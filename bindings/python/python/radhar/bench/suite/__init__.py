"""``radhar bench``: the repeatable benchmark of navigation assistance.

A *suite* is a YAML file that names scenarios × drivers × assistance policies × seeds
(and, optionally, the paper's elevator experiment, Table I). Expanding it gives one
*job* per episode; the jobs run on local processes (default) or on a Ray cluster
(``--engine ray``), each worker process building the collision table and the
rasterised worlds once. Every episode is run by the core, deterministic given its
seed, so the same suite, seeds and radhar version give the same numbers bit for bit,
whatever the engine or the number of workers: rows are put in the order of the
suite's definition, and the wall-clock figures are kept apart under ``"timing"``.

Suite file (``radhar_suite: 1``; relative paths resolve against the suite's folder)::

    radhar_suite: 1
    name: my-suite
    description: what it is for
    scenarios: all                       # or [elevator, my_room.yaml, ...]
    drivers:                             # or all
      - expert                           # a driver group (radhar.sim.DRIVER_GROUPS)
      - {name: slow_expert, group: expert, params: {reaction_time: 0.6}}
      - {name: wall_follower, class: "my_drivers.py:WallFollower", args: {gain: 0.5}}
    policies:
      - none                             # a core policy, passed through as config["policy"]
      - {name: gentle_haptic, config: {policy: haptic, haptic: {max_force: 1.5}}}
    seeds: 3                             # 0, 1, 2; or a list [0, 5, 7]
    config: {}                           # episode configuration over radhar.sim.default_config()
                                         # (and SUITE_CONFIG: recognition scored at 10 Hz)
    max_time: null                       # cut every episode at this simulated time [s]
    table1: {scenario: elevator, runs: 10}   # the paper's Table I (or true)
    report:
      moments:                           # force fields and posteriors drawn at these moments
        - {scenario: elevator, driver: expert, params: {look_back: false}, policy: haptic,
           seed: 0, fractions: [0.3, 0.7]}   # or times: [2.0, 4.0] [s]

A Python driver class is ``"module:Class"`` or ``"file.py:Class"``: one object per
episode, ``Class(**args)``, whose ``act(record) -> (forward, turn)`` moves the joystick
every tick (see :class:`radhar.sim.Driver`); ``reset(seed)`` is called first when it
has one. A file is imported under a private module name: keep its script part under
``if __name__ == "__main__":``.

Results (:func:`write_results`): ``suite.json`` (the configuration, versions, the
sha256 of every scenario file, one row per episode, summaries per driver × policy,
scenario × policy and policy, Table I, and ``timing``), ``suite.csv`` (one row per
episode), ``trajectories.npz`` (each episode's (t [s], x [m], y [m], theta [rad]) at
10 Hz, named by the row's key with ``/`` written ``__``) and ``report.html``
(:mod:`radhar.bench.report`).

Row fields: ``key``, ``part`` (``grid`` or ``table1``), ``condition`` (Table I's
``type1`` ...), ``scenario``, ``driver``, ``policy``, ``seed``, ``status``, then every
metric of :meth:`radhar.Episode.metrics` as the core gives it: success, completion
time [s], duration [s], collisions, minimum clearance [m], path length [m], effort
(mean hand force [N]), disagreement [1], interventions, intervention time [s] and
strength [1], guidance force [N], recognition top-1 and mass [1] (null without
recognition), ... The bit-for-bit part is ``rows``, ``digest``, ``summary`` and
``table1``; ``timing`` holds the wall-clock figures.

Example::

    from radhar.bench import suite
    s = suite.load_suite("quick")
    res = suite.run_suite(s, workers=2)
    print(res.doc["summary"]["by_policy"])

The package holds one job per module: :mod:`~radhar.bench.suite.schema` (the suite
file, parsed and checked), :mod:`~radhar.bench.suite.drivers` (Python driver classes),
:mod:`~radhar.bench.suite.jobs` (one job per episode), :mod:`~radhar.bench.suite.worker`
(one episode in a process), :mod:`~radhar.bench.suite.engine` (local processes, Ray),
:mod:`~radhar.bench.suite.results` (the run, its rows, summaries and files),
:mod:`~radhar.bench.suite.printing` (the tables) and :mod:`~radhar.bench.suite.cli`
(``radhar bench [suite]``). Every public name is importable from here, as before
the split; ``name as name`` marks those outside ``__all__``.
"""

from __future__ import annotations

from radhar.bench.suite.cli import add_arguments as add_arguments
from radhar.bench.suite.cli import main as main
from radhar.bench.suite.engine import Progress as Progress
from radhar.bench.suite.jobs import Job, expand
from radhar.bench.suite.printing import TABLE_METRICS as TABLE_METRICS
from radhar.bench.suite.printing import print_tables as print_tables
from radhar.bench.suite.results import Results, run_suite, write_results
from radhar.bench.suite.results import digest as digest
from radhar.bench.suite.results import summarise as summarise
from radhar.bench.suite.results import table1 as table1
from radhar.bench.suite.results import versions as versions
from radhar.bench.suite.schema import DEFAULT_EPISODE_TIMEOUT as DEFAULT_EPISODE_TIMEOUT
from radhar.bench.suite.schema import MAX_SEEDS as MAX_SEEDS
from radhar.bench.suite.schema import SEED_LIMIT as SEED_LIMIT
from radhar.bench.suite.schema import SUITE_CONFIG as SUITE_CONFIG
from radhar.bench.suite.schema import (
    SUITE_DIR,
    TABLE1_CONDITIONS,
    DriverSpec,
    PolicySpec,
    Suite,
    SuiteError,
    load_suite,
    on_chair,
    parse_suite,
    suite_chair,
    suite_names,
)
from radhar.bench.suite.schema import SUITE_FORMAT as SUITE_FORMAT
from radhar.bench.suite.schema import Moment as Moment
from radhar.bench.suite.schema import ScenarioSpec as ScenarioSpec
from radhar.bench.suite.worker import EpisodeFailure as EpisodeFailure
from radhar.bench.suite.worker import failed_output as failed_output
from radhar.bench.suite.worker import run_job
from radhar.bench.suite.worker import run_job_safe as run_job_safe

__all__ = [
    "SUITE_DIR",
    "TABLE1_CONDITIONS",
    "DriverSpec",
    "Job",
    "PolicySpec",
    "Results",
    "Suite",
    "SuiteError",
    "expand",
    "load_suite",
    "on_chair",
    "parse_suite",
    "run_job",
    "run_suite",
    "suite_chair",
    "suite_names",
    "write_results",
]
