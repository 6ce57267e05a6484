"""Plan recognition: the filter, its scoring, and recognition of simulated drivers."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
import radhar
from radhar import cli, recognition, sim

PATHS = radhar.PathSet.paper_200()
FREE = np.full(len(PATHS), 4.0, dtype=np.float32)


def targets(paths: radhar.PathSet) -> np.ndarray:
    a = paths.array
    fwd = np.where(a[:, 0] >= 0, a[:, 0] / 1.0, a[:, 0] / 0.6)
    return np.c_[np.clip(fwd, -1, 1), np.clip(a[:, 1] / 1.0, -1, 1)]


def test_score_by_hand() -> None:
    post = np.array([[0.7, 0.2, 0.1], [0.1, 0.3, 0.6], [0.2, 0.5, 0.3], [0.5, 0.5, 0.0]])
    truth = np.array([0, 1, -1, 2])
    s = recognition.score(post, truth)
    assert s["ticks"] == 3  # the tick without a true plan is left out
    assert s["true_plan_mass"] == pytest.approx((0.7 + 0.3 + 0.0) / 3)
    assert s["top1"] == pytest.approx(1 / 3)
    assert list(s["per_tick"]["rank"]) == [0, 1, 2]
    want = (-math.log(0.7) - math.log(0.3) - math.log(recognition.LOG_LOSS_FLOOR)) / 3
    assert s["log_loss"] == pytest.approx(want)
    with pytest.raises(ValueError, match="true plan index"):
        recognition.score(post, np.array([0, 1, 2, 3]))


def test_a_tie_is_no_hit() -> None:
    # Issue 18: counting a tie as a hit credited a uniform posterior with top-1 = 1.
    s = recognition.score(np.array([[0.5, 0.5]]), np.array([1]))
    assert s["top1"] == 0.0 and s["top5"] == 1.0
    assert list(s["per_tick"]["rank"]) == [1]
    uniform = np.full((4, 4), 0.25)
    assert recognition.score(uniform, np.arange(4))["top1"] == 0.0
    # Tied for second place: rank 2 (both others at least as probable).
    s = recognition.score(np.array([[0.6, 0.2, 0.2]]), np.array([2]))
    assert list(s["per_tick"]["rank"]) == [2]
    # Strictly the most probable is a hit.
    assert recognition.score(np.array([[0.2, 0.8]]), np.array([1]))["top1"] == 1.0


def test_the_filter_follows_the_joystick_and_stays_a_distribution() -> None:
    f = recognition.make_filter(PATHS)
    for _ in range(20):
        assert f.update((0.5, -0.5), FREE, 0.1) == "updated"
        assert f.posterior.sum() == pytest.approx(1.0)
        assert np.all(np.isfinite(f.posterior))
    v, w, _ = PATHS.array[f.most_likely()]
    assert abs(v - 0.5) < 0.15 and abs(w + 0.5) < 0.15
    f.reset()
    assert np.allclose(f.posterior, 1 / len(PATHS))


def test_blocked_plans_and_bad_input() -> None:
    f = recognition.make_filter(PATHS)
    assert f.update((1.0, 0.0), np.zeros(len(PATHS), np.float32), 0.1) == "all_blocked"
    assert np.allclose(f.posterior, 1 / len(PATHS))
    with pytest.raises(radhar.RecognitionError, match="joystick"):
        f.update((math.nan, 0.0), FREE, 0.1)
    with pytest.raises(radhar.RecognitionError, match="199 collision-free times for 200 plans"):
        f.update((0.0, 0.0), FREE[1:], 0.1)
    with pytest.raises(radhar.RecognitionError, match="dt"):
        f.update((0.0, 0.0), FREE, -1.0)
    bad = FREE.copy()
    bad[3] = np.nan
    with pytest.raises(radhar.RecognitionError, match="time NaN s of plan 3"):
        f.update((0.0, 0.0), bad, 0.1)
    model = recognition.default_user_model()
    model["outlier"] = 1.5
    with pytest.raises(radhar.RecognitionError, match="outlier"):
        recognition.make_filter(PATHS, model)
    with pytest.raises(radhar.RecognitionError, match="field switch_rat"):
        recognition.make_filter(PATHS, prior={"switch_rat": 1.0})


def test_a_signal_no_plan_explains_is_reported_not_nan() -> None:
    model = recognition.default_user_model()
    model["outlier"] = 0.0
    model["kind"]["parametric"]["sigma"] = [1e-3, 1e-3]
    f = recognition.make_filter(PATHS, model)
    assert f.update((0.25, 0.987), FREE, 0.1) == "underflow"
    assert np.all(np.isfinite(f.posterior)) and f.posterior.sum() == pytest.approx(1.0)


def test_a_table_model_equal_to_the_parametric_one_gives_the_same_posterior() -> None:
    base = recognition.default_user_model()
    sigma = base["kind"]["parametric"]["sigma"]
    mean = targets(PATHS)
    table = {
        "kind": {
            "table": {
                "bins": [100.0],
                "mean": mean.tolist(),
                "std": [sigma] * len(PATHS),
                # The default hand's lag, undone the same way.
                "delay": base["kind"]["parametric"]["delay"],
            }
        },
        "outlier": base["outlier"],
    }
    a, b = recognition.make_filter(PATHS), recognition.make_filter(PATHS, table)
    rng = np.random.default_rng(3)
    for _ in range(30):
        u = tuple(rng.uniform(-1, 1, 2))
        free = rng.uniform(0, 4, len(PATHS)).astype(np.float32)
        a.update(u, free, 0.05)
        b.update(u, free, 0.05)
    assert np.allclose(a.posterior, b.posterior, rtol=1e-9, atol=1e-15)
    bad = json.loads(json.dumps(table))
    bad["kind"]["table"]["std"][3] = [0.0, 0.1]
    with pytest.raises(radhar.RecognitionError, match="standard deviations positive"):
        recognition.make_filter(PATHS, bad)


def test_a_simulated_driver_is_recognised_far_better_than_chance() -> None:
    res = sim.recognise_drive("doorway", driver="expert", seed=0)
    n = len(sim.default_table())
    assert res["status"] == "succeeded" and res["ticks"] > 300
    assert res["top5"] > 50 * 5 / n
    assert res["true_plan_mass"] > 20 / n


def test_bench_recognition_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "recognition", "--quick", "--repeats", "50", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["plans"] == 1000
    assert 0 < res["update_us"]["min"] <= res["update_us"]["median"] <= res["update_us"]["max"]
    assert [b["width"] for b in res["update_us_by_width"]] == [0.08, 0.25, 0.5]
    assert all(b["median"] > 0 for b in res["update_us_by_width"])
    assert res["kernel"] == radhar.kernel() and res["machine"]["cpu"]
    names = {(d["name"], d["model"]) for d in res["drivers"]}
    assert names == {("expert", "default"), ("spastic", "default")}
    for d in res["drivers"]:
        assert 0 <= d["top1"] <= d["top5"] <= 1 and d["log_loss"] > 0


def test_an_episode_recognised_as_it_runs_logs_its_posteriors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from radhar.io.episode_log import EpisodeLog

    log = tmp_path / "e.mcap"
    res = sim.run_episode("elevator", driver="expert", seed=0, log=log, recognise=True, plans_every=5)
    rec = res["recognition"]
    assert rec["ticks"] > 100 and 0 < rec["true_plan_mass"] <= 1
    ticks = EpisodeLog.open(log).ticks
    with_post = [t for t in ticks if t.get("posterior") is not None]
    assert len(with_post) == len([t for t in ticks if t.get("plans") is not None]) > 50
    assert all(abs(sum(t["posterior"]) - 1.0) < 1e-6 for t in with_post)


def test_the_plans_figure_draws_both_panels(tmp_path) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    from radhar import plots

    table = sim.default_table()
    n = len(table)
    rng = np.random.default_rng(0)
    free = rng.uniform(0, 4, n).astype(np.float32)
    post = rng.dirichlet(np.ones(n))
    cells = table.spec.cells_of_points(np.array([[1.5, y] for y in np.linspace(-1, 1, 50)]))
    fig = plots.plans_figure(table, cells, free, post, future=np.array([[0, 0], [0.5, 0.1], [1.0, 0.3]]))
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["(a) local plans adapted to the obstacles", "(b) plans shaded by posterior probability"]
    out = tmp_path / "fig2.png"
    fig.savefig(out, dpi=50)
    assert out.stat().st_size > 10_000
    with pytest.raises(ValueError, match="one value per path"):
        plots.plans_figure(table, cells, free[:10], post)


def test_bench_recognition_writes_its_figure(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    args = ["bench", "recognition", "--quick", "--repeats", "20", "--out", str(tmp_path)]
    assert cli.main(args) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "recognition.json").read_text())["plans"] == 1000
    assert (tmp_path / "fig2_plans.png").stat().st_size > 10_000


def test_one_follower_shows_the_filter_that_acts_under_plan_assist() -> None:
    # Issue 18: "follow a drive with a filter" was written six times, and under
    # plan_assist the page showed a second filter, not the one that acts.
    table = sim.default_table()
    ep = sim.make_episode("doorway", config={"policy": "plan_assist"}, table=table)
    follower = recognition.PlanFollower(table.paths)
    own = recognition.PlanFollower(table.paths, recognition.default_user_model())
    for _ in range(50):
        rec = ep.step(plans=True)
        post = follower.follow(ep, rec, 0.01)
        own.follow(ep, rec, 0.01)
    acting = ep.acting_posterior()
    assert acting is not None and follower.acting and np.array_equal(post, acting)
    assert not own.acting and own.posterior is not None and own.posterior.shape == acting.shape
    # Without plan assistance nothing acts: the follower runs its own filter.
    ep = sim.make_episode("doorway", table=table)
    rec = ep.step(plans=True)
    follower = recognition.PlanFollower(table.paths)
    follower.follow(ep, rec, 0.01)
    assert ep.acting_posterior() is None and not follower.acting
    # Non-finite free times (as logs may hold them) count as the horizon.
    ft = recognition.free_times([np.inf, np.nan, 1.0], [4.0, 3.0, 2.0])
    assert ft.tolist() == [4.0, 3.0, 1.0]


def test_recognition_imports_no_simulator() -> None:
    # The sim -> recognition -> sim circle is gone: recognition is below sim and learn.
    import subprocess
    import sys

    code = (
        "import sys, radhar.recognition, radhar.learn; "
        "print(sorted(m for m in sys.modules if m in ('radhar.sim', 'radhar.learn', 'radhar.recognition')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['radhar.learn', 'radhar.recognition']"
    with pytest.warns(DeprecationWarning, match="radhar.sim.recognise_drive"):
        assert recognition.recognise_drive is sim.recognise_drive


def test_models_cross_as_dicts_equal_to_their_json_and_misspelt_fields_are_named() -> None:
    model = recognition.default_user_model()
    model["kind"]["parametric"]["sigma"] = [0.1, 0.3]
    prior = recognition.default_prior()
    prior["switch_rate"] = 1.5
    by_dict = radhar.PlanFilter(PATHS, model, prior)
    by_text = radhar.PlanFilter(PATHS, json.dumps(model), json.dumps(prior))
    assert by_dict.user_model() == by_text.user_model()
    assert json.loads(by_dict.user_model()) == model
    free = np.full(len(PATHS), 4.0, dtype=np.float32)
    for f in (by_dict, by_text):
        f.update((0.5, 0.1), free, 0.01)
    np.testing.assert_array_equal(by_dict.posterior, by_text.posterior)
    for bad, path in [
        ({"kind": {"parametric": {"sigmaa": [0.1, 0.1]}}}, "kind.parametric.sigmaa"),
        ({"kind": {"parametric": {"sigma": "wide"}}}, "kind.parametric.sigma"),
        (
            {"outlier": 0.1, "kind": {"table": {"bins": [1.0], "mean": [], "std": [], "dely": 0}}},
            "kind.table.dely",
        ),
    ]:
        for given in (bad, json.dumps(bad)):
            with pytest.raises(radhar.ConfigError) as info:
                radhar.PlanFilter(PATHS, given)
            assert info.value.path == path, str(info.value)
            assert isinstance(info.value, radhar.RecognitionError)
            assert isinstance(info.value, radhar.RecognitionConfigError)
    with pytest.raises(radhar.ConfigError) as info:
        radhar.PlanFilter(PATHS, None, {"switch_rat": 1.0})
    assert info.value.path == "switch_rat"


def test_decision_ticks_take_their_models_as_dicts() -> None:
    ep = sim.make_episode("corridor", table=sim.default_table())
    model = recognition.default_user_model()
    assert len(ep.time_decision_ticks(3, user_model=model, prior=recognition.default_prior())) == 3
    assert len(ep.time_decision_ticks(3, user_model=json.dumps(model))) == 3
    with pytest.raises(radhar.ConfigError) as info:
        ep.time_decision_ticks(3, prior={"width": [0.1, 0.1], "switch_rat": 1.0})
    assert info.value.path == "switch_rat"


def broad_model() -> dict[str, Any]:
    """The broad user model the assistance acts with (its default), which the spasm
    tests' figures were measured with."""
    model: dict[str, Any] = sim.default_config()["assist"]["user_model"]
    return model


def spasm_model(**spasm: float) -> dict[str, Any]:
    """The broad user model with a spasm state (`onset_rate` 0.2 /s, `duration` 0.4 s
    unless given)."""
    model = broad_model()
    model["spasm"] = {"onset_rate": 0.2, "duration": 0.4, **spasm}
    return model


def a_drive_with_a_held_push(ticks: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """Joystick (T, 2) of a steady drive at 100 Hz with a push held for 0.3 s from tick
    50, and free times (T, N): a steady scene, every plan blocked at tick 30."""
    rng = np.random.default_rng(11)
    u = np.tile([0.5, 0.1], (ticks, 1)) + rng.normal(0, 0.05, (ticks, 2))
    u[50:80] = [-0.9, 0.9]
    free = np.tile(rng.uniform(0.5, 4.0, len(PATHS)).astype(np.float32), (ticks, 1))
    free[30] = 0.0
    return np.clip(u, -1, 1), free


def test_a_spasm_model_crosses_as_a_dict_and_its_probability_is_read() -> None:
    default = broad_model()
    model = {"kind": {"parametric": default["kind"]["parametric"]}, "outlier": 0.02}
    model["spasm"] = {"onset_rate": 0.2, "duration": 0.4}
    f = radhar.PlanFilter(PATHS, model, None)
    assert json.loads(f.user_model()) == model
    assert f.spasm_probability == 0.0
    u, free = a_drive_with_a_held_push()
    q = []
    for k in range(len(u)):
        f.update(tuple(u[k]), free[k], 0.01)
        q.append(f.spasm_probability)
        assert 0.0 <= q[-1] <= 1.0
    assert isinstance(q[-1], float)
    # The push is taken for a spasm when it starts, far more than the drive before it.
    assert q[50] > 10 * max(q[:50])
    f.reset()
    assert f.spasm_probability == 0.0
    # Without the spasm state the probability stays 0.
    g = radhar.PlanFilter(PATHS, default)
    g.update((0.5, 0.1), FREE, 0.01)
    assert g.spasm_probability == 0.0


def test_run_gives_the_spasm_probability_of_each_tick_as_update_does() -> None:
    u, free = a_drive_with_a_held_push()
    one = radhar.PlanFilter(PATHS, spasm_model())
    want_ev, want_post, want_q = [], [], []
    for k in range(len(u)):
        one.update(tuple(u[k]), free[k], 0.01)
        want_ev.append(one.log_evidence)
        want_post.append(one.posterior)
        want_q.append(one.spasm_probability)
    batch = radhar.PlanFilter(PATHS, spasm_model())
    ev, post, q = batch.run(u, free, 0.01, posteriors=True, spasm=True)
    assert q.shape == (len(u),) and q.dtype == np.float64
    np.testing.assert_array_equal(ev, want_ev)
    assert post is not None
    np.testing.assert_array_equal(post, np.array(want_post))
    np.testing.assert_array_equal(q, want_q)
    assert np.isnan(ev[30])  # the tick with every plan blocked
    # The filter is left after the last tick.
    assert batch.spasm_probability == want_q[-1]
    np.testing.assert_array_equal(batch.posterior, want_post[-1])
    # Without the posteriors; and without `spasm` the pair as before.
    ev2, none, q2 = radhar.PlanFilter(PATHS, spasm_model()).run(u, free, 0.01, spasm=True)
    assert none is None
    np.testing.assert_array_equal(ev2, want_ev)
    np.testing.assert_array_equal(q2, want_q)
    pair = radhar.PlanFilter(PATHS, spasm_model()).run(u, free, 0.01)
    assert len(pair) == 2 and pair[1] is None
    np.testing.assert_array_equal(pair[0], want_ev)
    # A model without the spasm state: the same evidence as before, q all 0.
    plain = radhar.PlanFilter(PATHS).run(u, free, 0.01)[0]
    ev3, _, q3 = radhar.PlanFilter(PATHS).run(u, free, 0.01, spasm=True)
    np.testing.assert_array_equal(ev3, plain)
    np.testing.assert_array_equal(q3, np.zeros(len(u)))


def test_a_bad_spasm_is_refused_naming_its_field() -> None:
    for field, value in [("duration", 0.0), ("duration", -1.0), ("duration", math.inf), ("onset_rate", -0.1)]:
        with pytest.raises(ValueError, match=f"spasm\\.{field}") as info:
            radhar.PlanFilter(PATHS, spasm_model(**{field: value}))
        assert isinstance(info.value, radhar.RecognitionError)
    # A misspelt or missing field inside it: a RecognitionConfigError with its path.
    for spasm, path in [
        ({"onset_rate": 0.2, "duration": 0.4, "amplitude": 1.0}, "spasm.amplitude"),
        ({"onset_rate": 0.2, "duraton": 0.4}, "spasm.duraton"),
    ]:
        model = {**recognition.default_user_model(), "spasm": spasm}
        for given in (model, json.dumps(model)):
            with pytest.raises(radhar.RecognitionConfigError) as cinfo:
                radhar.PlanFilter(PATHS, given)
            assert cinfo.value.path == path, str(cinfo.value)
    with pytest.raises(radhar.RecognitionConfigError, match="duration"):
        radhar.PlanFilter(PATHS, {**recognition.default_user_model(), "spasm": {"onset_rate": 0.2}})


def test_steady_driving_among_blocked_plans_is_not_taken_for_a_spasm() -> None:
    rng = np.random.default_rng(11)
    u = np.clip(np.tile([0.5, 0.1], (100, 1)) + rng.normal(0, 0.05, (100, 2)), -1, 1)
    free = np.full((100, len(PATHS)), 4.0, np.float32)
    free[:, ::7] = 0.0  # one plan in seven blocked, the whole second
    q = radhar.PlanFilter(PATHS, spasm_model()).run(u, free, 0.01, spasm=True)[2]
    # All free, the same drive stays below 0.01; the chain's own stationary share is
    # 0.2 / (0.2 + 1 / 0.4) = 0.074.
    assert q.max() < 0.1, q[[0, 49, 99]]
