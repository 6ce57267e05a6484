"""Chair presets: the default chair and the WHILL Model CR from its measured figures.

The measured figures are read in place from $RADHAR_DATA/chairs (default ../shared/data
beside the repository) and compared with the built-in preset; without that folder the
comparison is skipped, and the preset works all the same.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
import radhar
from radhar import sim
from radhar.bench import suite

DATA = Path(os.environ.get("RADHAR_DATA", Path(__file__).resolve().parents[3] / ".." / "shared" / "data"))
WHILL_FILE = DATA / "chairs" / "whill-model-cr.yaml"


def test_the_presets_are_listed_and_the_default_one_is_the_default_chair() -> None:
    assert sim.CHAIR_PRESETS == ("default", "whill_model_cr")
    default = sim.chair_preset("default")
    assert default["config"]["chair"] == sim.default_config()["chair"]
    assert default["config"]["scanners"] == sim.default_config()["scanners"]
    assert sim.chair_table("default") is sim.default_table()
    assert sim.chair_table({"chair": "default"}) is sim.default_table()
    assert sim.resolve_chair({"policy": "none"}) == {"policy": "none"}


def test_the_whill_preset_holds_the_measured_figures_of_the_data_file() -> None:
    if not WHILL_FILE.is_file():
        pytest.skip(f"{WHILL_FILE} not found (set RADHAR_DATA to the data folder)")
    import yaml

    measured = yaml.safe_load(WHILL_FILE.read_text())
    p = sim.chair_preset("whill_model_cr")
    assert p["config"]["chair"]["v_max"] == measured["top_speed"]
    upright = np.array(p["footprints"][0][0])
    front, back = upright[:, 0].max(), upright[:, 0].min()
    assert front - back == pytest.approx(measured["body_length"])
    assert (front + back) / 2 == pytest.approx(measured["body_centre_x"])  # the drive axle is the origin
    assert upright[:, 1].max() - upright[:, 1].min() == pytest.approx(measured["body_width"])
    # The figures not in the file are our choice, and the preset says so.
    assert "our choice" in p["source"] and "measured" in p["source"]
    assert measured["drive"] == "rear_wheel" and back < 0 < front


def test_an_episode_on_the_whill_chair_uses_its_limits_footprint_scanners_and_recognition() -> None:
    for config in ({"chair": "whill_model_cr"}, {"chair": {"preset": "whill_model_cr", "accel": 0.5}}):
        ep = sim.make_episode("doorway", config=config)
        full = json.loads(ep.config())
        assert full["chair"]["v_max"] == 1.667
        assert full["assist"]["prior"]["limits"] == [1.667, 0.6, 1.0]
        assert full["assist"]["user_model"]["kind"]["parametric"]["v_max"] == 1.667
        mounts = {s["name"]: s["mount"]["x"] for s in full["scanners"]}
        assert mounts["front_left"] == pytest.approx(0.7525) and mounts["rear"] == pytest.approx(-0.1725)
        for _ in range(20):
            ep.step()
    assert (
        json.loads(
            sim.make_episode("doorway", config={"chair": {"preset": "whill_model_cr", "accel": 0.5}}).config()
        )["chair"]["accel"]
        == 0.5
    )
    table = sim.chair_table({"chair": "whill_model_cr"})
    assert table is not sim.default_table() and table is sim.chair_table("whill_model_cr")
    assert len(table.paths) == len(sim.default_table().paths)


@pytest.mark.parametrize(
    "config", [{"chair": "tank"}, {"chair": {"preset": "tank"}}, {"chair": {"preset": 3}}]
)
def test_an_unknown_preset_is_refused_naming_the_field(config: dict) -> None:
    with pytest.raises(radhar.ConfigError) as info:
        sim.make_episode("doorway", config=config)
    assert info.value.path == "chair.preset"
    assert "default, whill_model_cr" in str(info.value)


def test_a_suite_runs_on_the_chair_its_configuration_names(tmp_path: Path) -> None:
    text = (
        "radhar_suite: 1\nname: tiny_whill\nscenarios: [doorway]\ndrivers: [expert]\n"
        "policies: [none]\nseeds: 1\nmax_time: 3\nconfig: {chair: whill_model_cr}\n"
    )
    (tmp_path / "s.yaml").write_text(text)
    s = suite.load_suite(tmp_path / "s.yaml")
    whill = suite.run_suite(s, workers=1).doc["rows"]
    (tmp_path / "d.yaml").write_text(text.replace("config: {chair: whill_model_cr}\n", ""))
    default = suite.run_suite(suite.load_suite(tmp_path / "d.yaml"), workers=1).doc["rows"]
    assert whill[0]["path_length"] != default[0]["path_length"]
    (tmp_path / "bad.yaml").write_text(text.replace("whill_model_cr", "tank"))
    with pytest.raises(suite.SuiteError, match="chair.preset"):
        suite.load_suite(tmp_path / "bad.yaml")
    assert "whill_model_cr" in suite.suite_names()


def test_a_scenario_names_the_chair_it_is_meant_for() -> None:
    text = (
        "radhar_scenario: 1\nname: open\nworld: {bounds: [-2, -2, 6, 2]}\n"
        "start: [0, 0, 0]\ngoals: [{pose: [3, 0, 0]}]\ntime_limit: 20\nchair: whill_model_cr\n"
    )
    scen = radhar.Scenario.parse(text)
    assert scen.chair == "whill_model_cr" and scen.to_dict()["chair"] == "whill_model_cr"
    ep = sim.make_episode(scen)
    assert json.loads(ep.config())["chair"]["v_max"] == 1.667
    # The configuration's own chair wins over the scenario's.
    ep = sim.make_episode(scen, config={"chair": "default"})
    assert json.loads(ep.config())["chair"]["v_max"] == 1.0
    assert radhar.Scenario.parse(text.replace("chair: whill_model_cr\n", "")).chair is None
    with pytest.raises(radhar.ScenarioError, match="chair") as info:
        radhar.Scenario.parse(text.replace("whill_model_cr", "tank"))
    assert "default, whill_model_cr" in str(info.value)


def test_a_table_of_another_chair_is_refused() -> None:
    with pytest.raises(radhar.ConfigError, match="not built for chair 'whill_model_cr'"):
        sim.make_episode("doorway", config={"chair": "whill_model_cr"}, table=sim.default_table())
    # The chair's own table, given, is taken; without a chair named, any table is.
    sim.make_episode("doorway", config={"chair": "whill_model_cr"}, table=sim.chair_table("whill_model_cr"))
    sim.make_episode("doorway", table=sim.chair_table("whill_model_cr"))


TINY = (
    "radhar_suite: 1\nname: tiny\nscenarios: [doorway]\ndrivers: [expert]\n"
    "policies: [none]\nseeds: 2\nmax_time: 3\n"
)


def test_a_suite_takes_the_chair_as_a_preset_with_fields_over_it(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(TINY + "config: {chair: {preset: whill_model_cr, v_max: 0.8}}\n")
    s = suite.load_suite(path)
    assert suite.suite_chair(s) == {"preset": "whill_model_cr", "fields": {"v_max": 0.8}, "by": "suite"}
    job = suite.expand(s)[0]
    ep = sim.make_episode(job.scenario_file, config=json.loads(job.config))
    full = json.loads(ep.config())
    assert full["chair"]["v_max"] == 0.8 and full["assist"]["prior"]["limits"][0] == 0.8
    assert full["scanners"][0]["mount"]["x"] == pytest.approx(0.7525)  # the WHILL's
    rows = suite.run_suite(s, workers=1).doc["rows"]
    assert rows[0]["status"] != "error"
    # The same in a policy's configuration.
    path.write_text(
        TINY.replace(
            "[none]", "[{name: slow, config: {policy: none, chair: {preset: whill_model_cr, v_max: 0.8}}}]"
        )
    )
    suite.load_suite(path)


@pytest.mark.parametrize(
    ("chair", "field"),
    [
        ("{preset: tank}", r"config: .*chair\.preset: .tank. is not a chair preset"),
        ("{preset: whill_model_cr, v_max: -1}", r"config: .*chair\.v_max: -1"),
        ("{preset: whill_model_cr, v_max: fast}", r"config: .*chair\.v_max"),
        ("{preset: whill_model_cr, speed: 1}", r"config\.chair\.speed: unknown configuration key"),
        ("{preset: [whill_model_cr]}", r"config: .*chair\.preset"),
    ],
)
def test_a_bad_chair_in_a_suite_names_the_file_and_the_field(tmp_path: Path, chair: str, field: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(TINY + f"config: {{chair: {chair}}}\n")
    with pytest.raises(suite.SuiteError, match=f"^{re.escape(str(path))}: {field}"):
        suite.load_suite(path)
    path.write_text(TINY.replace("[none]", f"[{{name: none, config: {{chair: {chair}}}}}]"))
    with pytest.raises(suite.SuiteError, match=re.escape(str(path)) + r": policies\[0\]"):
        suite.load_suite(path)


def _bench(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    from radhar import cli

    code = cli.main(["bench", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_bench_suite_runs_any_suite_on_a_chosen_chair_and_resumes_on_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from radhar.bench import journal

    path = tmp_path / "s.yaml"
    path.write_text(TINY + "config: {chair: {preset: default, v_max: 0.8}}\n")
    whill = tmp_path / "whill"
    path_w = tmp_path / "w.yaml"
    path_w.write_text(TINY + "config: {chair: whill_model_cr}\n")
    want = suite.run_suite(suite.load_suite(path_w), workers=1).doc
    other = suite.run_suite(suite.load_suite(path), workers=1).doc
    assert want["digest"] != other["digest"]

    common = ["--quiet", "--no-report", "--workers", "1"]
    code, out, _ = _bench(
        ["--suite", str(path), "--chair", "whill_model_cr", "--out", str(whill), *common], capsys
    )
    assert code == 0
    assert "chair: whill_model_cr (--chair)" in out
    doc = json.loads((whill / "suite.json").read_text())
    # The suite's own chair (the default at 0.8 m/s) gives way to the preset as it is.
    assert doc["suite"]["chair"] == {"preset": "whill_model_cr", "fields": {}, "by": "--chair"}
    assert doc["suite"]["definition"]["chair"] == "whill_model_cr"
    assert doc["digest"] == want["digest"]

    # Cut the journal to one episode: the resume finishes on the chair the run began on.
    jpath = whill / journal.JOURNAL_NAME
    lines = jpath.read_bytes().splitlines(keepends=True)
    assert json.loads(lines[0])["chair"] == "whill_model_cr"
    jpath.write_bytes(b"".join(lines[:2]))
    code, _, err = _bench(["--resume", str(whill), "--chair", "default", *common], capsys)
    assert code == 2 and "began on chair 'whill_model_cr'" in err and "drop --chair" in err
    code, out, _ = _bench(["--resume", str(whill), *common, "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert doc["timing"]["episodes_resumed"] == 1 and doc["digest"] == want["digest"]
    jpath.write_bytes(b"".join(lines[:2]))
    assert _bench(["--resume", str(whill), "--chair", "whill_model_cr", *common], capsys)[0] == 0

    # A run begun on the suite's own chair resumes on it; another --chair is refused.
    own = tmp_path / "own"
    assert _bench(["--suite", str(path), "--out", str(own), *common], capsys)[0] == 0
    assert json.loads((own / "suite.json").read_text())["suite"]["chair"]["by"] == "suite"
    code, _, err = _bench(["--resume", str(own), "--chair", "whill_model_cr", *common], capsys)
    assert code == 2 and "on the suite's own chair" in err
    code, _, err = _bench(
        ["--suite", str(path), "--chair", "tank", "--out", str(tmp_path / "t"), *common], capsys
    )
    assert code == 2 and "--chair: 'tank' is not a chair preset" in err


def test_the_recognition_takes_the_limits_of_the_configured_chair() -> None:
    cases = [
        ({"chair": {"v_max": 0.5}}, [0.5, 0.6, 1.0]),
        ({"chair": {"preset": "whill_model_cr", "v_max": 0.8, "omega_max": 0.7}}, [0.8, 0.6, 0.7]),
        ({"chair": "whill_model_cr"}, [1.667, 0.6, 1.0]),
        ({}, [1.0, 0.6, 1.0]),
    ]
    for config, want in cases:
        full = json.loads(sim.make_episode("doorway", config=config).config())
        assert full["assist"]["prior"]["limits"] == want, config
        p = full["assist"]["user_model"]["kind"]["parametric"]
        assert [p["v_max"], p["v_reverse_max"], p["omega_max"]] == want, config
    # What the configuration sets itself stays as it is.
    config = {"chair": {"v_max": 0.5}, "assist": {"prior": {"limits": [1.0, 0.6, 1.0]}}}
    full = json.loads(sim.make_episode("doorway", config=config).config())
    assert full["assist"]["prior"]["limits"] == [1.0, 0.6, 1.0]
    assert full["assist"]["user_model"]["kind"]["parametric"]["v_max"] == 0.5
    # The filter that follows a drive takes them too: the same posteriors as one given
    # the 0.5 m/s models, other ones than the default chair's models give.
    slow = {"chair": {"v_max": 0.5}}
    models = json.loads(sim.make_episode("doorway", config=slow).config())["assist"]
    got = sim.recognise_drive("doorway", seed=1, config=slow)
    given = sim.recognise_drive(
        "doorway", seed=1, config=slow, user_model=models["user_model"], prior=models["prior"]
    )
    default = sim.recognise_drive(
        "doorway",
        seed=1,
        config=slow,
        user_model=radhar.recognition.default_user_model(),
        prior=radhar.recognition.default_prior(),
    )
    for k in ("top1", "top5", "log_loss", "true_plan_mass"):
        assert np.array_equal(got[k], given[k]), k
    assert not np.array_equal(got["true_plan_mass"], default["true_plan_mass"])
    # And the core's own scorer.
    scored = {"score_recognition_hz": 10.0, "chair": {"v_max": 0.5}}
    a = sim.make_episode("doorway", seed=1, config=scored)
    b = sim.make_episode(
        "doorway", seed=1, config={**scored, "assist": {"prior": {"limits": [1.0, 0.6, 1.0]}}}
    )
    a.run(8.0)
    b.run(8.0)
    assert a.metrics()["recognition_mass"] != b.metrics()["recognition_mass"]
