"""The numbered examples run and print what they promise."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


@pytest.mark.parametrize("name", ["01_corridor.py", "02_episode.py", "03_benchmark.py"])
def test_example_runs(name: str, tmp_path: Path) -> None:
    if not (EXAMPLES / name).exists():
        pytest.skip(f"{EXAMPLES / name} not in this checkout")
    args = [sys.executable, str(EXAMPLES / name)]
    if name == "02_episode.py":
        args += ["elevator", "expert", "0", "--log"]
    if name == "03_benchmark.py":
        args += [str(tmp_path / "out")]
    out = subprocess.run(args, check=False, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    if name == "02_episode.py":
        assert "succeeded" in out.stdout
        assert (tmp_path / "elevator-expert-0.mcap").stat().st_size > 0
    elif name == "03_benchmark.py":
        assert "results in" in out.stdout
        assert (tmp_path / "out" / "suite.json").stat().st_size > 0
    else:
        assert "paths free for 4 s" in out.stdout
