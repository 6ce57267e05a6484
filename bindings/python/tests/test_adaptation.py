"""Online adaptation (radhar.adaptation) and the filter's evidence, batch run."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import radhar
from radhar import recognition, sim
from radhar.adaptation import AdaptiveRecogniser


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return sim.default_table()


@pytest.fixture(scope="module")
def drive(table: radhar.CollisionTable) -> list[dict[str, Any]]:
    """A spastic driver through the doorway, every tick with its plans."""
    ep = sim.make_episode(
        "doorway", driver="spastic", seed=2, table=table, config={"stop_on_collision": False}
    )
    records = []
    while ep.status == "running":
        records.append(ep.step(plans=True))
    return records


def arrays(drive: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    u = np.array([r["joystick"] for r in drive], dtype=np.float64)
    f = np.array([r["plans"] for r in drive], dtype=np.float32)
    return u, f


def vague(table: radhar.CollisionTable) -> dict[str, Any]:
    """A user model fitted to a bad stretch (a long run of spasms: the GP learnt
    they were the driver's noise): the plans' own commands, spread 0.8."""
    a = table.paths.array
    cmds = np.c_[np.where(a[:, 0] >= 0, a[:, 0], a[:, 0] / 0.6), a[:, 1]]
    return {
        "kind": {"table": {"bins": [1e9], "mean": cmds.tolist(), "std": [[0.8, 0.8]] * len(cmds)}},
        "outlier": 0.02,
    }


def test_run_is_the_updates_one_by_one(table: radhar.CollisionTable, drive: list[dict[str, Any]]) -> None:
    u, f = arrays(drive[:300])
    a = recognition.make_filter(table.paths)
    ev, post = a.run(u, f, 0.01, posteriors=True)
    assert post is not None and post.shape == (300, len(table))
    b = recognition.make_filter(table.paths)
    assert np.isnan(b.log_evidence)
    for k in range(300):
        b.update(tuple(u[k]), f[k], 0.01)
        assert b.log_evidence == ev[k]
        assert np.array_equal(b.posterior, post[k])
    # The filter is left after the last tick.
    assert np.array_equal(a.posterior, b.posterior)
    ev2, none = a.run(u[:5], f[:5], 0.01)
    assert none is None and ev2.shape == (5,)


def test_run_names_the_bad_tick_and_checks_shapes(
    table: radhar.CollisionTable, drive: list[dict[str, Any]]
) -> None:
    u, f = arrays(drive[:20])
    u[7, 0] = np.nan
    flt = recognition.make_filter(table.paths)
    with pytest.raises(radhar.RecognitionError, match="tick 7"):
        flt.run(u, f, 0.01)
    # Nothing of the failed run is kept.
    assert np.isnan(flt.log_evidence)
    with pytest.raises(radhar.RecognitionError, match="same T"):
        flt.run(u[:5], f[:6], 0.01)


def test_evidence_prefers_the_model_that_foresees_the_signal(
    table: radhar.CollisionTable, drive: list[dict[str, Any]]
) -> None:
    u, f = arrays(drive)
    good, _ = recognition.make_filter(table.paths).run(u, f, 0.01)
    bad_model = vague(table)
    bad, _ = recognition.make_filter(table.paths, bad_model).run(u, f, 0.01)
    assert np.nanmean(good) > np.nanmean(bad) + 0.5


def test_adaptation_refits_and_never_uses_a_worse_foreseer_than_the_default(
    table: radhar.CollisionTable, drive: list[dict[str, Any]]
) -> None:
    # Start from a model fitted to a bad stretch: the guard must drop it for the
    # default within its memory, and the refits come from the drive. (A model that
    # foresees the signal as well but ties it to the wrong plans -- every mean
    # shifted -- the evidence cannot tell apart: only the true plan could.)
    wrong = {"user_model": vague(table), "prior": recognition.default_prior()}
    rec = AdaptiveRecogniser(table.paths, wrong, window=8.0, refit_every=3.0, memory=1.0, max_points=60)
    assert rec.in_use == "model"
    used = []
    for r in drive:
        rec.update(
            r["t"], r["pose"], r["velocity"], tuple(r["joystick"]), np.asarray(r["plans"], np.float32), 0.01
        )
        used.append(rec.in_use)
        s = rec.evidence
        # The guard: what is used foresaw the signal at least as well as the default.
        assert s[rec.in_use] >= s["default"]
        assert np.isclose(rec.posterior.sum(), 1.0)
    assert rec.refits >= 2
    assert rec.last_refit is not None and rec.last_refit["samples"] >= 20
    # The wrong model is out within its first seconds, for good.
    assert "model" not in used[300:]
    assert rec.evidence["model"] < rec.evidence["default"]


def test_adaptation_refuses_bad_arguments(table: radhar.CollisionTable) -> None:
    with pytest.raises(ValueError, match="window"):
        AdaptiveRecogniser(table.paths, window=0.0)
    with pytest.raises(ValueError, match="max_points"):
        AdaptiveRecogniser(table.paths, max_points=3)
    rec = AdaptiveRecogniser(table.paths)
    free = np.full(len(table), 4.0, np.float32)
    rec.update(0.0, (0, 0, 0), (0, 0), (0.0, 0.0), free, 0.01)
    with pytest.raises(ValueError, match="pose"):
        rec.update(0.005, (0, float("nan"), 0), (0, 0), (0.0, 0.0), free, 0.01)
    with pytest.raises(ValueError, match="velocity"):
        rec.update(0.005, (0, 0, 0), (0,), (0.0, 0.0), free, 0.01)
    with pytest.raises(ValueError, match="time must increase"):
        rec.update(0.0, (0, 0, 0), (0, 0), (0.0, 0.0), free, 0.01)
    with pytest.raises(radhar.RecognitionError):
        rec.update(0.01, (0, 0, 0), (0, 0), (2.0, 0.0), free, 0.01)
