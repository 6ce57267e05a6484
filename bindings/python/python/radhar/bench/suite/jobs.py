"""A suite's jobs: one plain-data :class:`Job` per episode, in the order of the suite's
definition (:func:`expand`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from radhar import sim
from radhar.bench.suite.schema import TABLE1_CONDITIONS, DriverSpec, PolicySpec, ScenarioSpec, Suite


@dataclass(frozen=True)
class Job:
    """One episode of a suite: plain data, so it pickles for any engine.

    `part` is ``"grid"`` (scenarios × drivers × policies × seeds) or ``"table1"``
    (then `condition` is ``"type1"``, ...); `config` is the episode configuration
    override (JSON text) over :func:`radhar.sim.default_config`.
    """

    index: int
    part: str
    condition: str | None
    scenario: str
    scenario_file: str
    driver: str
    driver_params: str | None
    driver_class: str | None
    driver_args: str
    policy: str
    config: str
    seed: int
    max_time: float | None

    @property
    def key(self) -> str:
        """A unique, readable name of the job: part/condition/scenario/driver/policy/seed."""
        return "/".join(
            [self.part, self.condition or "-", self.scenario, self.driver, self.policy, str(self.seed)]
        )


def _job(
    index: int,
    part: str,
    condition: str | None,
    scen: ScenarioSpec,
    driver: DriverSpec,
    policy: PolicySpec,
    config: Mapping[str, Any],
    seed: int,
    max_time: float | None,
) -> Job:
    return Job(
        index=index,
        part=part,
        condition=condition,
        scenario=scen.name,
        scenario_file=str(scen.file),
        driver=driver.name,
        driver_params=None if driver.params is None else json.dumps(driver.params, sort_keys=True),
        driver_class=driver.cls,
        driver_args=json.dumps(dict(driver.args), sort_keys=True),
        policy=policy.name,
        config=json.dumps(sim.merge_config(config, policy.config), sort_keys=True),
        seed=int(seed),
        max_time=max_time,
    )


def expand(suite: Suite, seed_offset: int = 0) -> list[Job]:
    """The suite's jobs in the order of its definition: the grid (scenario, driver,
    policy, seed, the last varying fastest), then Table I (condition, run)."""
    jobs: list[Job] = []
    for scen in suite.scenarios:
        for d in suite.drivers:
            for p in suite.policies:
                for s in suite.seeds:
                    jobs.append(
                        _job(
                            len(jobs), "grid", None, scen, d, p, suite.config, s + seed_offset, suite.max_time
                        )
                    )
    if suite.table1 is not None:
        scen = suite.table1["scenario"]
        for cond, c in TABLE1_CONDITIONS.items():
            params = sim.merge_config(sim.driver_params(c["driver"]), c["params"])
            d = DriverSpec(name=c["driver"], params=params, group=c["driver"])
            p = PolicySpec(name=c["policy"], config={"policy": c["policy"]})
            for s in suite.table1["seeds"]:
                jobs.append(_job(len(jobs), "table1", cond, scen, d, p, suite.config, s + seed_offset, None))
    return jobs
