"""A typed use of the simulator, which mypy checks in `make lint` (and
`test_types.py` runs): a configuration, the ticks and the metrics as the TypedDicts of
:mod:`radhar.types`, and component parameters as dicts."""

from __future__ import annotations

import radhar
from radhar import sim
from radhar.types import EpisodeConfig, Metrics, SafetyLimiterParams, StepRecord, Tick


def main() -> str:
    """Drives the corridor for 0.5 s under the haptic guidance and the limiter; returns
    the status."""
    config: EpisodeConfig = {
        "policy": "haptic+safety_limiter",
        "chair": {"v_max": 0.8, "accel": 0.6},
        "scanners": [{"name": "front", "mount": {"x": 0.3, "y": 0.0, "theta": 0.0}, "beams": 360}],
        "limiter": {"margin": 0.05},
        "assist": {"autonomy": None, "levels": {"expert": 0.3}},
    }
    config["seed"] = 4
    ep = sim.make_episode("corridor", config=config)
    record: StepRecord = ep.step(plans=True)
    for _ in range(49):
        record = ep.step()
    tick: Tick = record
    v, omega = tick["velocity"]  # [m/s], [rad/s]
    x, y, theta = tick["pose"]  # [m], [m], [rad]
    assert tick["t"] > 0.0 and abs(v) <= 0.8 and all(abs(c) < 100.0 for c in (x, y, theta, omega))
    metrics: Metrics = ep.metrics()
    assert metrics["collisions"] == 0 and metrics["duration"] == tick["t"]
    limiter: SafetyLimiterParams = {"decel": 1.0, "margin": 0.05}
    lim = radhar.SafetyLimiter(limiter)
    assert lim.stopping_distance(0.5) > 0.05
    return tick["status"]


if __name__ == "__main__":
    print(main())
