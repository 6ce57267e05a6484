"""Learning a user model from a calibration drive: matching, fitting, model files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import radhar
from radhar import cli, learn, sim

pytest.importorskip("sklearn")


class Straight:
    """A Python driver that holds the joystick at 60 % forward."""

    def act(self, record: dict) -> tuple[float, float]:
        return (0.6, 0.0)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("logs")
    out = {"straight": d / "straight.mcap", "drive": d / "drive.mcap"}
    # Straight down an open hall for 6 s.
    hall = radhar.Scenario.parse(
        "radhar_scenario: 1\nname: hall\nworld: {bounds: [-2, -3, 12, 3]}\n"
        "start: [0, 0, 0]\ngoals: [{pose: [11, 0, 0]}]\ntime_limit: 6\n"
    )
    sim.run_episode(hall, driver=Straight(), log=out["straight"], plans_every=1)
    sim.run_episode("doorway", driver="expert", seed=1, log=out["drive"], plans_every=1)
    return out


def test_the_matched_plan_of_a_straight_drive_is_straight_ahead(logs: dict[str, Path]) -> None:
    from radhar.io.episode_log import EpisodeLog

    log = EpisodeLog.open(logs["straight"])
    m = learn.matched_plans(log)
    paths = np.asarray(log.meta["paths"])
    a = log.arrays()
    # Once up to speed (the motors take a while) and before the end of the log.
    steady = (a["t"] > 2.0) & (m >= 0) & (np.abs(a["velocity"][:, 0] - 0.6) < 0.02)
    assert steady.sum() > 50
    v, w = paths[m[steady], 0], paths[m[steady], 1]
    assert np.all(np.abs(v - 0.6) <= 0.05) and np.all(np.abs(w) <= 0.03)
    assert np.all(m[-10:] == -1), "no future left to match at the end"
    some = learn.matched_plans(log, ticks=[250, 300])
    assert list(np.flatnonzero(some >= 0)) == [250, 300] and some[250] == m[250]


def test_fit_save_load_evaluate(logs: dict[str, Path], tmp_path: Path) -> None:
    doc = learn.fit(logs["drive"], max_points=150)
    assert doc["radhar_model"] == learn.MODEL_VERSION and doc["diagnostics"]["samples"] == 150
    table = doc["user_model"]["kind"]["table"]
    assert len(table["mean"]) == len(doc["paths"]) * len(learn.BINS)
    assert min(min(s) for s in table["std"]) >= learn.STD_FLOOR
    path = tmp_path / "model.json"
    learn.save_model(doc, path)
    assert learn.load_model(path)["kind"] == "gp_table"
    res = learn.evaluate(path, logs["drive"])
    assert set(res) == {
        *("ticks", "blocked_ticks", "true_plan_mass", "top1", "top5", "log_loss", "delta"),
        *("top1_within", "top5_within", "mass_within", "command_error"),
    }
    assert 0 <= res["top1"] <= res["top5"] <= 1 and res["ticks"] > 100
    # The true plan itself lies within δ: within δ can only add hits.
    assert res["top1"] <= res["top1_within"] <= res["top5_within"] <= 1


def test_bad_model_files_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"radhar_model": 7}')
    with pytest.raises(learn.ModelFileError, match="radhar_model: 7 is not version 1"):
        learn.load_model(bad)
    bad.write_text("{not json")
    with pytest.raises(learn.ModelFileError, match="line 1, column 2"):
        learn.load_model(bad)
    bad.write_text(json.dumps({"radhar_model": 1, "paths": [[0.5, 0.0, 4.0]], "prior": {}}))
    with pytest.raises(learn.ModelFileError, match="user_model is missing"):
        learn.load_model(bad)
    doc = {
        "radhar_model": 1,
        "paths": [[0.5, 0.0, 4.0]],
        "prior": {},
        "user_model": {"kind": {"table": {"bins": [1.0], "mean": [], "std": []}}, "outlier": 0.0},
    }
    bad.write_text(json.dumps(doc))
    with pytest.raises(learn.ModelFileError, match="1 bands × 1 plans need 1 means"):
        learn.load_model(bad)
    with pytest.raises(learn.ModelFileError, match="cannot read"):
        learn.load_model(tmp_path / "missing.json")


def test_cli_learn_and_evaluate(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "m.json"
    argv = ["learn", str(logs["drive"]), "--out", str(out), "--max-points", "100", "--json"]
    assert cli.main(argv) == 0
    got = capsys.readouterr()
    assert json.loads(got.out)["diagnostics"]["samples"] == 100
    # Issue 21: a line per stage on stderr, in order, stdout left one JSON object.
    stages = [
        *("opening", "labelling", "fitting the user model", "fitting the transition prior"),
        *("fitting the spasm state", "done"),
    ]
    lines = got.err.strip().splitlines()
    assert len(lines) == len(stages) and all(s in line for s, line in zip(stages, lines)), got.err
    assert cli.main([*argv, "--quiet", "--force"]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["learn", "--evaluate", str(out), str(logs["drive"]), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"learned", "default"}
    for r in res.values():  # the one scorer's fields, in command space for the log's chair
        assert r["blocked_ticks"] >= 0 and r["top1_within"] >= r["top1"] and r["command_error"] >= 0
    assert cli.main(["learn"]) == 2
    assert "give CALIBRATION.mcap" in capsys.readouterr().err


def test_fit_prior_recovers_the_switch_rate_of_a_sequence() -> None:
    rng = np.random.default_rng(4)
    paths = radhar.PathSet.paper_200().array
    cmds = np.c_[np.where(paths[:, 0] >= 0, paths[:, 0], paths[:, 0] / 0.6), paths[:, 1]]
    dt, rate, n = 0.1, 1.0, 3000
    seq = [int(rng.integers(len(cmds)))]
    for _ in range(n - 1):
        seq.append(int(rng.integers(len(cmds))) if rng.random() < 1 - np.exp(-rate * dt) else seq[-1])
    free = np.full((n, len(cmds)), 4.0)
    prior, ll = learn.fit_prior(cmds, np.array(seq), free, dt)
    assert ll["fitted"] >= ll["default"]
    # Stays put or jumps anywhere: the sequence's switch rate, and a kernel that
    # spreads as little to neighbours as it may: the turn width at its floor (the
    # default is twice that); along forward the set's spacing (0.5) already isolates
    # plans at any width ≤ 0.1, and the likelihood is flat there.
    assert prior["switch_rate"] == pytest.approx(rate, rel=0.25)
    assert prior["width"][1] == pytest.approx(learn.WIDTH_FLOOR, rel=0.02) and prior["width"][0] <= 0.1


def test_fit_prior_skips_transitions_into_blocked_plans() -> None:
    # Ticks whose matched plan is blocked (the chair touching a wall) would have
    # zero prior under any parameters; they are left out, not scored as -inf.
    paths = radhar.PathSet.paper_200().array
    cmds = np.c_[np.where(paths[:, 0] >= 0, paths[:, 0], paths[:, 0] / 0.6), paths[:, 1]]
    seq = np.array([5, 5, 6, 6, 6, 7, 7, 7, 7, 8] * 20)
    free = np.full((len(seq), len(cmds)), 4.0)
    free[::10, :] = 0.0
    _, ll = learn.fit_prior(cmds, seq, free, 0.1)
    assert np.isfinite(ll["default"]) and ll["default"] > -10.0
    with pytest.raises(ValueError, match="free"):
        learn.fit_prior(cmds, seq[:3], np.zeros((3, len(cmds))), 0.1)


def test_fit_delay_finds_the_hand_lag_of_a_lagging_signal() -> None:
    # A hand that follows a stepping command with a first-order lag of 80 ms: undoing
    # that lag brings the signal back to the command.
    rng = np.random.default_rng(3)
    dt, tau = 0.01, 0.08
    target = np.repeat(rng.uniform(-0.8, 0.8, size=(60, 2)), 30, axis=0)
    u = np.zeros_like(target)
    for k in range(1, len(u)):
        u[k] = u[k - 1] + dt / tau * (target[k] - u[k - 1])
    assert learn.fit_delay(target[1:], u[1:], u[:-1], dt) == pytest.approx(tau, abs=0.021)
    assert learn.fit_delay(target, target, target, dt) == 0.0


def test_the_gp_mean_is_kept_only_for_a_habit_that_carries_over() -> None:
    # Samples over the plans' commands, in time order; a driver who pushes every turn
    # 0.25 to the right keeps the GP's turn mean, one with only noise does not.
    # (Plans away from the joystick's edges: there a clipped signal is a real habit.)
    paths = radhar.PathSet.paper_200().array
    all_cmds = np.c_[np.where(paths[:, 0] >= 0, paths[:, 0], paths[:, 0] / 0.6), paths[:, 1]]
    inner = np.flatnonzero((np.abs(all_cmds[:, 0]) <= 0.7) & (np.abs(all_cmds[:, 1]) <= 0.6))
    rng = np.random.default_rng(5)
    plans = rng.choice(inner, size=240)
    cmds = all_cmds[plans]
    noise = rng.normal(0.0, 0.05, size=cmds.shape)
    free = np.full(len(plans), 4.0)
    biased, d1 = learn.fit_user_model(paths, cmds + noise + [0.0, -0.25], plans, free)
    assert d1["mean_kept"][1] is True
    m = np.array(biased["kind"]["table"]["mean"]).reshape(len(paths), len(learn.BINS), 2)
    seen = np.unique(plans)
    assert np.median(m[seen, -1, 1] - all_cmds[seen, 1]) == pytest.approx(-0.25, abs=0.05)
    plain, d2 = learn.fit_user_model(paths, cmds + noise, plans, free)
    assert d2["mean_kept"] == [False, False]
    m2 = np.array(plain["kind"]["table"]["mean"]).reshape(len(paths), len(learn.BINS), 2)
    assert np.allclose(m2[:, :, 1], np.clip(all_cmds[:, None, 1], -1.2, 1.2))


def test_fit_prior_filtered_lowers_the_calibration_log_loss(logs: dict[str, Path]) -> None:
    from radhar.io.episode_log import EpisodeLog

    log = EpisodeLog.open(logs["drive"])
    ks = [k for k, t in enumerate(log.ticks) if t.get("plans") is not None][:400]
    matched = learn.matched_plans(log, ticks=ks)[ks]
    paths = np.asarray(log.meta["paths"])
    joy = np.array([log.ticks[k]["joystick"] for k in ks])
    free = np.array([log.ticks[k]["plans"] for k in ks])
    prior, loss = learn.fit_prior_filtered(
        paths, radhar_default_model(), joy, free, matched, 0.01, max_evals=15
    )
    assert loss["fitted"] <= loss["start"]
    # Issue 21: a fit that ends on a bound says which parameters.
    assert set(loss["at_bound"]) <= set(learn.PRIOR_PARAMETERS)
    assert learn.WIDTH_FLOOR * (1 - 1e-9) <= min(prior["width"]) and max(
        prior["width"]
    ) <= learn.WIDTH_CEILING * (1 + 1e-9)
    with pytest.raises(ValueError, match="matched"):
        learn.fit_prior_filtered(paths, radhar_default_model(), joy, free, np.full(len(ks), -1), 0.01)


def radhar_default_model() -> dict:
    from radhar import recognition

    return recognition.default_user_model()


def test_a_log_from_another_chair_is_matched_with_its_chair() -> None:
    # Issue 18: the response was a 20 ms midpoint copy with the default chair's limits;
    # now it is the core's chair, stepped at the log's tick, with the log's chair.
    chair = {"v_max": 0.5, "accel": 0.3, "decel": 0.5, "alpha": 0.8, "motor_tau": 0.4}
    text = (
        "radhar_scenario: 1\nname: open\nworld: {bounds: [-5, -5, 10, 10]}\n"
        "start: [0, 0, 0]\ngoals: [{pose: [9, 9, 0]}]\ntime_limit: 30\n"
    )
    table = sim.default_table()
    paths = table.paths.array
    k = int(np.argmin(np.abs(paths[:, 0] - 0.45) + np.abs(paths[:, 1] - 0.3)))
    cmd = (float(paths[k, 0]), float(paths[k, 1]))
    ep = radhar.Episode(radhar.Scenario.parse(text), table, config={"chair": chair})
    recs = [ep.step(joystick=(0.0, 0.0), command=cmd) for _ in range(300)]
    t = np.array([r["t"] for r in recs])
    pose = np.array([r["pose"] for r in recs])
    vel = np.array([r["velocity"] for r in recs])
    full = {**learn.DEFAULT_CHAIR, **chair}
    # From standstill every command above 0.13 m/s is the same acceleration-limited
    # motion for the 0.4 s matched: the ticks are taken once the chair has speed.
    ticks = [60, 100, 150]
    assert list(learn.match_arrays(paths, t, pose, vel, full, ticks=ticks)[ticks]) == [k, k, k]
    # The default chair (faster motors, 0.8 m/s^2) would take it for a slower plan.
    assert learn.match_arrays(paths, t, pose, vel, None, ticks=ticks)[60] != k
    # The core's chair is the simulator's: its response is the log's motion exactly.
    r = radhar._core.chair_responses(full, paths[[k], :2], vel[0, 0], vel[0, 1], 0.01, [100])
    c, s = math.cos(pose[0, 2]), math.sin(pose[0, 2])
    d = pose[100, :2] - pose[0, :2]
    assert r[0, 0, :2] == pytest.approx([c * d[0] + s * d[1], -s * d[0] + c * d[1]], abs=1e-9)
    with pytest.raises(radhar.ConfigError) as info:
        radhar._core.chair_responses({"v_max": -1}, paths[[k], :2], 0.0, 0.0, 0.01, [1])
    assert info.value.path == "chair.v_max"


def test_a_calibration_log_from_a_slow_chair_is_fitted_with_its_own_limits(tmp_path: Path) -> None:
    # Issue 18: learn's plan commands used the default chair's limits (1 m/s, 1 rad/s)
    # whatever chair the log came from. A chair of half the speed asks for a plan of
    # 0.5 m/s with full deflection: the plans' commands, the table's base and the
    # prior's kernel are now the core's for the log's chair.
    slow = {"v_max": 0.5, "v_reverse_max": 0.3, "omega_max": 0.6}
    log = tmp_path / "slow.mcap"
    sim.run_episode("doorway", driver="expert", seed=2, log=log, plans_every=1, config={"chair": slow})
    paths = sim.default_table().paths
    cmds = learn._commands(paths.array, slow)
    assert np.array_equal(cmds, radhar._core.plan_commands(paths, (0.5, 0.3, 0.6)))
    v, w = paths.array[:, 0], paths.array[:, 1]
    assert np.allclose(cmds[:, 0], np.clip(np.where(v >= 0, v / 0.5, v / 0.3), -1, 1))
    assert np.allclose(cmds[:, 1], np.clip(w / 0.6, -1, 1))
    doc = learn.fit(log, max_points=200, prior_ticks=300)
    assert doc["prior"]["limits"] == [0.5, 0.3, 0.6]
    mean = np.array(doc["user_model"]["kind"]["table"]["mean"]).reshape(len(paths), len(learn.BINS), 2)
    kept = doc["diagnostics"]["mean_kept"]
    for axis in range(2):
        if not kept[axis]:  # without the GP's departure, the table is the chair's commands
            assert np.allclose(mean[:, :, axis], cmds[:, None, axis])
    # The same samples fitted as if from the default chair give other commands.
    assert not np.allclose(cmds, learn._commands(paths.array))
    # And the model reads back and scores the drive.
    assert 0.0 <= learn.evaluate(doc, log)["top1"] <= 1.0


def test_route_labels_follow_the_route_and_say_how_often_they_name_the_meant_plan(
    logs: dict[str, Path],
) -> None:
    from radhar.io.episode_log import EpisodeLog

    log = EpisodeLog.open(logs["drive"])
    paths = np.asarray(log.meta["paths"])
    cmds = learn._commands(paths)
    labels = learn.route_plans(log)
    have = labels >= 0
    # Every tick with plans and a goal gets a free plan, forward (the doorway's
    # destination is not to be reached backwards).
    assert have.mean() > 0.9
    free = np.array([log.ticks[k]["plans"][p] for k, p in zip(np.flatnonzero(have), labels[have])])
    assert np.all(free > 0) and np.all(paths[labels[have], 0] >= 0)
    truth = log.arrays()["intended_plan"]
    agree = learn.label_agreement(labels, truth, cmds)
    assert agree["ticks"] > 100 and 0 < agree["exact"] <= agree["within"] <= 1
    some = learn.route_plans(log, ticks=[100, 200])
    assert list(np.flatnonzero(some >= 0)) == [100, 200] and some[100] == labels[100]
    with pytest.raises(ValueError, match="neither a file nor a built-in scenario"):
        learn.route_plans(log, scenario="no-such-scenario")


def test_label_agreement_counts_exact_and_within_delta() -> None:
    cmds = np.array([[0.0, 0.0], [0.05, 0.0], [0.5, 0.0]])
    labels = np.array([0, 1, 2, -1, 0])
    truth = np.array([0, 0, 0, 0, -1])
    got = learn.label_agreement(labels, truth, cmds)
    # Three ticks where both are known: one exact, two within 0.1 (0 and 0.05 away).
    assert got == {"ticks": 3, "exact": pytest.approx(1 / 3), "within": pytest.approx(2 / 3)}
    assert learn.label_agreement(np.array([-1]), np.array([0]), cmds)["ticks"] == 0


def test_fit_parametric_recovers_the_lag_noise_and_outliers_of_a_hand() -> None:
    rng = np.random.default_rng(3)
    dt, lag, n = 0.01, 0.08, 20000
    # A meant command that changes now and then; the hand aims beside it (a
    # Gaussian aim per command) and follows its aim with a first-order lag.
    cmd = np.repeat(rng.uniform(-0.8, 0.8, size=(n // 100, 2)), 100, axis=0)
    aim = cmd + np.repeat(rng.normal(0.0, [0.05, 0.03], size=(n // 100, 2)), 100, axis=0)
    hand = np.zeros_like(cmd)
    for k in range(1, n):
        hand[k] = hand[k - 1] + dt / lag * (aim[k] - hand[k - 1])
    signal = hand.copy()
    slips = rng.random(n) < 0.03
    signal[slips] = rng.uniform(-1, 1, size=(slips.sum(), 2))
    signal = np.clip(signal, -1, 1)
    model, diag = learn.fit_parametric(cmd[1:], signal[1:], signal[:-1], dt)
    p = model["kind"]["parametric"]
    assert p["delay"] in learn.DELAYS and abs(p["delay"] - lag) <= 0.04
    assert p["v_max"] == learn.DEFAULT_CHAIR["v_max"]
    # A slip's tick and the one after it read as a jump that undoing the lag
    # magnifies: the spread is a little above the aim's.
    assert 0.04 <= p["sigma"][0] <= 0.08 and 0.025 <= p["sigma"][1] <= 0.06, p
    assert 0.01 <= model["outlier"] <= 0.1 and diag["samples"] == n - 1
    radhar.PlanFilter(radhar.PathSet.paper_200(), model, None)  # the core takes it
    with pytest.raises(ValueError, match="only 5 samples"):
        learn.fit_parametric(cmd[:5], signal[:5], signal[:5], dt)
    with pytest.raises(ValueError, match="previous must be"):
        learn.fit_parametric(cmd[1:], signal[1:], signal[:-2], dt)
    bad = signal.copy()
    bad[7, 0] = np.nan
    with pytest.raises(ValueError, match="joystick must be finite"):
        learn.fit_parametric(cmd, bad, signal, dt)
    with pytest.raises(ValueError, match="dt 0 s"):
        learn.fit_parametric(cmd, signal, signal, 0)


def _held_drive(spasms: bool, n: int = 2000, dt: float = 0.01) -> tuple[np.ndarray, ...]:
    """A hand holding one plan's command with a little noise, and (with `spasms`)
    pushes of 0.4 s toward random directions about every 2 s."""
    from radhar import recognition

    paths = radhar.PathSet.paper_200()
    cmds = learn._commands(paths.array)
    meant = int(np.argmin(np.hypot(cmds[:, 0] - 0.5, cmds[:, 1] - 0.1)))
    rng = np.random.default_rng(5)
    joy = cmds[meant] + rng.normal(0, 0.03, size=(n, 2))
    if spasms:
        for start in range(150, n - 40, 200):
            joy[start : start + 40] = rng.uniform(-0.9, 0.9, size=2) + rng.normal(0, 0.02, size=(40, 2))
    joy = np.clip(joy, -1, 1)
    free = np.full((n, len(paths)), 4.0)
    model = recognition.default_user_model()
    model["kind"]["parametric"]["delay"] = 0.0
    return paths.array, model, joy, free, np.full(n, meant), np.float64(dt)


def test_a_spasm_state_is_fitted_for_held_pushes_and_not_without_them() -> None:
    from radhar import recognition

    paths, model, joy, free, meant, dt = _held_drive(spasms=True)
    spasm, fit = learn.fit_spasm(paths, model, recognition.default_prior(), joy, free, meant, float(dt))
    assert spasm is not None and fit["kept"] and fit["with"] <= fit["without"] - learn.SPASM_GAIN
    # Ten pushes of 0.4 s in 20 s. The fit is what recognition gains most from, not
    # the pushes' statistics (it also takes in slips): a state of tenths of a
    # second, within its bounds, not one slip per tick.
    assert 0.1 <= spasm["duration"] <= 1.0 and 0.1 <= spasm["onset_rate"] <= 5.0, spasm
    assert not fit["at_bound"]
    paths, model, joy, free, meant, dt = _held_drive(spasms=False)
    spasm, fit = learn.fit_spasm(paths, model, recognition.default_prior(), joy, free, meant, float(dt))
    assert spasm is None and not fit["kept"]
    with pytest.raises(ValueError, match="have a label"):
        learn.fit_spasm(paths, model, None, joy, free, np.full(len(meant), -1), float(dt))
