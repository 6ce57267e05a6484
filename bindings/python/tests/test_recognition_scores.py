"""Issue 21: honest recognition scores (blocked ticks apart, scores in command space)
and Python drivers that say what they mean."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
import radhar
from radhar import recognition, sim

#: Plan 0 commands (1, 0); plan 1 (0.9, 0), 0.1 from it; plan 2 (0.5, 0.5), √0.5
#: from it; plan 3 (0.85, 0), 0.15 from it.
CMDS = np.array([[1.0, 0.0], [0.9, 0.0], [0.5, 0.5], [0.85, 0.0]])


def test_scores_in_command_space_by_hand() -> None:
    post = np.array([[0.2, 0.5, 0.1, 0.2]])
    s = recognition.score(post, np.array([0]), commands=CMDS)
    # The most probable plan (1) is not the meant one (0), but lies on δ = 0.1 of it.
    assert s["top1"] == 0.0 and s["top1_within"] == 1.0 and s["top5_within"] == 1.0
    assert s["mass_within"] == pytest.approx(0.7)
    assert s["command_error"] == pytest.approx(0.5 * 0.1 + 0.1 * math.sqrt(0.5) + 0.2 * 0.15)
    assert s["delta"] == recognition.DEFAULT_DELTA == 0.1
    # Just inside the boundary no longer.
    s = recognition.score(post, np.array([0]), commands=CMDS, delta=0.0999)
    assert s["top1_within"] == 0.0 and s["mass_within"] == pytest.approx(0.2)
    # Without the plans' commands, no command-space scores.
    s = recognition.score(post, np.array([0]))
    assert s["top1_within"] is None and s["mass_within"] is None and s["command_error"] is None


def test_a_uniform_posterior_is_no_hit_in_command_space_either() -> None:
    uniform = np.full((1, 4), 0.25)
    s = recognition.score(uniform, np.array([1]), commands=CMDS)
    assert s["top1"] == 0.0 and s["top1_within"] == 0.0
    # Four plans tied: each has rank 3 < 5, so top-5 within δ holds (the meant one).
    assert s["top5"] == 1.0 and s["top5_within"] == 1.0
    # Plans 0 and 1 lie within 0.1 of plan 1 (plan 3 at 0.05 too): 3 × 0.25.
    assert s["mass_within"] == pytest.approx(0.75)


def test_blocked_ticks_are_counted_apart_and_never_hits() -> None:
    post = np.array([[0.25] * 4, [0.1, 0.7, 0.1, 0.1], [0.25] * 4])
    truth = np.array([1, 1, 2])
    flags = np.array([True, False, True])
    s = recognition.score(post, truth, blocked=flags, commands=CMDS)
    assert s["ticks"] == 1 and s["blocked_ticks"] == 2
    assert s["top1"] == 1.0 and s["true_plan_mass"] == pytest.approx(0.7)
    assert list(s["per_tick"]["rank"]) == [0]
    # Not flagged, the same uniform ticks are scored as what they are: misses.
    s = recognition.score(post, truth, commands=CMDS)
    assert s["ticks"] == 3 and s["blocked_ticks"] == 0 and s["top1"] == pytest.approx(1 / 3)
    with pytest.raises(radhar.RecognitionError, match="blocked"):
        recognition.score(post[:1], truth[:1], blocked=flags[:1])
    with pytest.raises(ValueError, match="blocked must be"):
        recognition.score(post, truth, blocked=flags[:2])
    with pytest.raises(ValueError, match="commands must be"):
        recognition.score(post, truth, commands=CMDS[:3])
    with pytest.raises(radhar.RecognitionError, match="delta"):
        recognition.score(post, truth, delta=-1.0)
    assert recognition.blocked(np.zeros(5)) and not recognition.blocked([0, 0, 0.01])
    assert not recognition.blocked([0.0, math.inf])  # no contact within the horizon: free


def test_the_follower_counts_blocked_ticks_from_what_its_filter_saw() -> None:
    paths = radhar.PathSet.paper_200()
    f = recognition.PlanFollower(paths, limits=(1.0, 0.6, 1.0))
    free = np.full(len(paths), 4.0, dtype=np.float32)
    for _ in range(5):
        f.update((1.0, 0.0), free, 0.1, intended=0)
    f.update((1.0, 0.0), np.zeros(len(paths), np.float32), 0.1, intended=0)
    s = f.score()
    assert s is not None and s["ticks"] == 5 and s["blocked_ticks"] == 1
    assert s["top1_within"] is not None and 0.0 <= s["command_error"]


def _doorway() -> dict[str, Any]:
    return {"score_recognition_hz": 10.0}


class Pusher:
    """Drives straight ahead slowly; says what it means as `how` asks."""

    def __init__(self, how: str) -> None:
        self.how = how

    def act(self, record: Any) -> Any:
        stick = (0.4, 0.0)
        if self.how == "plan":
            return {"joystick": stick, "meant_plan": PLAN}
        if self.how == "command":
            return {"joystick": stick, "meant_command": (0.4, 0.0)}
        return stick


ep0 = sim.make_episode("doorway")
LIMITS = json.loads(ep0.config())["chair"]
CMD = radhar._core.plan_commands(
    sim.default_table().paths, (LIMITS["v_max"], LIMITS["v_reverse_max"], LIMITS["omega_max"])
)
#: The plan nearest to (0.4 m/s, 0) in command space.
PLAN = int(np.argmin(np.hypot(CMD[:, 0] - 0.4 / LIMITS["v_max"], CMD[:, 1])))


@pytest.mark.parametrize("how", ["plan", "command"])
def test_a_python_driver_that_says_what_it_means_is_scored(how: str) -> None:
    if how == "plan":
        m = sim.run_episode("doorway", driver=Pusher(how), config=_doorway())["metrics"]
    else:
        ep = sim.make_episode("doorway", config=_doorway())
        for _ in range(300):
            ep.step(joystick=(0.4, 0.0), meant_command=(0.4, 0.0))
        m = ep.metrics()
    assert m["recognition_ticks"] and m["recognition_ticks"] > 20
    # run_episode's first tick comes before the driver has a record to act on.
    assert m["recognition_unscored"] == (1 if how == "plan" else 0)
    # The filter follows a steady straight push: the meant command is found.
    assert m["recognition_top1_within"] is not None and m["recognition_top1_within"] > 0.5
    assert m["recognition_command_error"] is not None and m["recognition_command_error"] < 0.2
    ep = sim.make_episode("doorway", config=_doorway())
    rec = ep.step(
        joystick=(0.4, 0.0), **({"meant_plan": PLAN} if how == "plan" else {"meant_command": (0.4, 0.0)})
    )
    assert rec["intended_plan"] == PLAN


def test_a_python_driver_that_does_not_say_is_reported_unscored() -> None:
    with pytest.warns(UserWarning, match="not scored"):
        res = sim.run_episode("doorway", driver=Pusher("silent"), config=_doorway())
    m = res["metrics"]
    assert m["recognition_ticks"] == 0 and m["recognition_unscored"] > 20
    assert m["recognition_top1"] is None and m["recognition_top1_within"] is None
    # Without a filter nothing recognises: no counts at all.
    ep = sim.make_episode("doorway")
    for _ in range(50):
        ep.step(joystick=(0.4, 0.0))
    m = ep.metrics()
    assert m["recognition_unscored"] is None and m["recognition_top1"] is None


def test_what_a_driver_means_is_checked() -> None:
    ep = sim.make_episode("doorway", config=_doorway())
    with pytest.raises(ValueError, match="meant_plan 5000 is not a plan"):
        ep.step(joystick=(0.0, 0.0), meant_plan=5000)
    with pytest.raises(ValueError, match="not both"):
        ep.step(joystick=(0.0, 0.0), meant_plan=1, meant_command=(0.1, 0.0))
    with pytest.raises(ValueError, match="with joystick"):
        ep.step(meant_plan=1)
    with pytest.raises(ValueError, match="meant_command"):
        ep.step(joystick=(0.0, 0.0), meant_command=(math.nan, 0.0))
    assert ep.time == 0.0  # nothing was integrated
    with pytest.raises(ValueError, match="at most one"):
        sim.driver_action({"joystick": (0, 0), "meant": 3})
    with pytest.raises(ValueError, match="plan index"):
        sim.driver_action({"joystick": (0, 0), "meant_plan": 1.5})
    assert sim.driver_action((0.5, 0)) == ((0.5, 0.0), {})
    assert sim.driver_action({"joystick": (0.5, 0), "meant_command": (1, 0)}) == (
        (0.5, 0.0),
        {"meant_command": (1.0, 0.0)},
    )
