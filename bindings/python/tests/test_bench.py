"""The collision benchmark end to end, in its quick form: the JSON it promises, and the
reference cross-check it carries (never late on the corridor and on a real-map room)."""

from __future__ import annotations

import json

import pytest
from radhar.cli import main


def test_quick_collision_benchmark_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "collision", "--quick", "--no-peers", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"scenes", "peers"}
    names = {s["name"] for s in res["scenes"]}
    assert {"corridor", "scattered_20000", "full", "full_outside_chair"} <= names
    assert any(n.startswith("room_") for n in names)
    for s in res["scenes"]:
        assert set(s) >= {
            "name",
            "paths",
            "occupied_cells",
            "query_us",
            "query_cold_us",
            "build_s",
            "table_bytes",
        }
        assert s["paths"] in (200, 1000)
        for k in ("query_us", "query_cold_us"):
            q = s[k]
            assert 0 < q["min"] <= q["median"] <= q["max"]
        assert s["build_s"] > 0 and s["table_bytes"] > 0
        if "reference" in s:
            assert s["reference"]["late_paths"] == 0, s
    corridor = next(s for s in res["scenes"] if s["name"] == "corridor" and s["paths"] == 1000)
    assert 1000 < corridor["occupied_cells"] < 2000
    assert res["peers"] == [] and "no-peers" in res["peer_status"]
