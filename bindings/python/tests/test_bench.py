"""The collision benchmark end to end, in its quick form: the JSON it promises, and the
reference cross-check it carries (never late on the corridor and on a real-map room)."""

from __future__ import annotations

import json

import pytest
import radhar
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
        # Every kernel path this CPU runs, and the plain Algorithm 1 with the same times.
        assert list(s["kernels"]) == radhar.kernels() and s["kernel"] == radhar.kernel()
        for k in s["kernels"].values():
            assert 0 < k["query_us"]["median"] and 0 < k["query_cold_us"]["median"]
        assert s["plain"]["query_us"]["median"] > 0 and s["plain"]["same_free_times"], s["name"]
    assert res["kernels"] == radhar.kernels()
    corridor = next(s for s in res["scenes"] if s["name"] == "corridor" and s["paths"] == 1000)
    assert 1000 < corridor["occupied_cells"] < 2000
    assert res["peers"] == [] and "no-peers" in res["peer_status"]


def test_kernel_paths_can_be_listed_forced_and_refused(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    names = radhar.kernels()
    assert names[-1] == "portable" and radhar.kernel() in names
    before = radhar.kernel()
    try:
        for k in names:
            radhar.set_kernel(k)
            assert radhar.kernel() == k
    finally:
        radhar.set_kernel(before)
    with pytest.raises(radhar.KernelError, match="unknown"):
        radhar.set_kernel("sse9")
    assert issubclass(radhar.KernelError, ValueError)
    # The command line refuses a RADHAR_KERNEL it cannot honour, naming the variable.
    monkeypatch.setenv("RADHAR_KERNEL", "sse9")
    assert main(["scenario", "list"]) == 2
    err = capsys.readouterr().err
    assert "RADHAR_KERNEL" in err and "sse9" in err and "Traceback" not in err
    monkeypatch.setenv("RADHAR_KERNEL", "portable")
    assert radhar._core.kernel_from_env() == "portable"
