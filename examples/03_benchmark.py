"""A benchmark suite of your own: your scenario, your drivers, your assistance policy.

Writes into OUT (default ``bench-example``):

* ``pillar_corridor.yaml`` -- a scenario file: a 1.4 m corridor with a pillar in it;
* ``my_suite.yaml`` -- a suite over that scenario and the built-in doorway, with
  - a driver *parameter set* (a starter who reacts late: ``group`` + ``params``),
  - a *Python driver class* (:class:`FreestPath`, below, by ``"03_benchmark.py:FreestPath"``),
  - an *assistance policy config* (``gentle_haptic``: the haptic policy with a weaker motor),
  beside the expert driver and the core's ``none`` and ``safety_limiter`` policies;

then runs it on two local processes and writes ``suite.json``, ``suite.csv`` and
``report.html`` next to them. The same from the command line::

    radhar bench --suite bench-example/my_suite.yaml --out bench-example --force

(``--force``: the script has written its results there already).

Nothing here touches the core: scenarios are YAML files, a driver is a parameter set
or any class with ``act(record) -> (forward, turn)``, a policy is a name and the
episode configuration it sets (``radhar.sim.default_config()`` shows every key).

Usage: ``python examples/03_benchmark.py [OUT]``
"""

from __future__ import annotations

import math
import sys
import textwrap
from pathlib import Path

import numpy as np

SCENARIO = """\
radhar_scenario: 1
name: pillar_corridor
description: A 1.4 m wide corridor with a pillar to pass on either side.
world:
  bounds: [-1.0, -1.5, 8.0, 1.5]
  walls:
    - {name: left wall, points: [[-1.0, 0.75], [8.0, 0.75]], thickness: 0.1}
    - {name: right wall, points: [[-1.0, -0.75], [8.0, -0.75]], thickness: 0.1}
  circles:
    - {name: pillar, centre: [3.5, 0.25], radius: 0.12}
start: [0.0, 0.0, 0.0]
goals:
  - {name: corridor end, pose: [6.5, 0.0, 0.0], tolerance: [0.3, 0.4], direction: forward}
time_limit: 40
"""

SUITE = """\
radhar_suite: 1
name: my-suite
description: My corridor and the doorway, with my own drivers and a gentler haptic policy.
scenarios: [pillar_corridor.yaml, doorway]
drivers:
  - expert
  - {name: late_starter, group: starter, params: {reaction_time: 0.7}}
  - {name: freest_path, class: "{script}:FreestPath", args: {speed: 0.5}}
policies:
  - none
  - safety_limiter
  - {name: gentle_haptic, config: {policy: haptic, haptic: {max_force: 1.5}}}
seeds: 2
"""


class FreestPath:
    """A driver written in Python: pushes the stick toward the path of the path set
    that is free the longest among those heading forward, a little against turning.

    `speed` is the forward deflection [1] it asks for on a fully free path.
    """

    def __init__(self, speed: float = 0.5) -> None:
        from radhar import sim

        self.speed = speed
        self.paths = (
            sim.default_table().paths.array
        )  # (v [m/s], omega [rad/s], horizon [s])
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        """Called before each episode with its seed: keep the driver repeatable."""
        self.rng = np.random.default_rng(seed)

    def act(self, record: dict) -> tuple[float, float]:
        free = np.asarray(record["plans"])  # each path's collision-free time [s]
        v, omega = self.paths[:, 0], self.paths[:, 1]
        score = np.where(v > 0.2, free * v - 0.5 * np.abs(omega), -math.inf)
        k = int(np.argmax(score))
        turn = float(np.clip(omega[k] + 0.02 * self.rng.standard_normal(), -1.0, 1.0))
        return (self.speed * min(1.0, free[k] / 2.0), turn)


def main(out: Path) -> None:
    from radhar.bench import suite

    out.mkdir(parents=True, exist_ok=True)
    (out / "pillar_corridor.yaml").write_text(SCENARIO)
    suite_file = out / "my_suite.yaml"
    suite_file.write_text(
        textwrap.dedent(SUITE).replace("{script}", str(Path(__file__).resolve()))
    )

    s = suite.load_suite(suite_file)  # errors name the file and the field
    print(f"suite {s.name}: {len(suite.expand(s))} episodes")
    res = suite.run_suite(s, workers=2)
    suite.write_results(res, out)
    suite.print_tables(res)
    for r in res.doc["summary"]["by_driver_policy"]:
        if r["driver"] == "freest_path":
            print(
                f"freest_path with {r['policy']}: {r['successes']}/{r['runs']} succeeded"
            )
    print(f"results in {out}: suite.json, suite.csv, report.html")


if (
    __name__ == "__main__"
):  # the suite imports this file for FreestPath: keep the run here
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("bench-example"))
