"""Chair presets: the default chair and the WHILL Model CR from its measured figures.

The measured figures are read in place from $RADHAR_DATA/chairs (default ../shared/data
beside the repository) and compared with the built-in preset; without that folder the
comparison is skipped, and the preset works all the same.
"""

from __future__ import annotations

import json
import os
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
