"""Fuzz-style tests of every reader (issue 20): seeded malformed inputs, each refused
with the reader's own error naming the input, none panicking, hanging or growing
without bound. ``RADHAR_FUZZ_CASES`` inputs per reader (default 200, ``make test``;
``make test-fuzz`` runs 10,000) from ``RADHAR_FUZZ_SEED`` (default 2012). Each reader
runs in its own process (fuzz_readers.py) under an address-space limit, watched here:
an input that takes longer than PER_INPUT_S fails the test, naming the input.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from fuzz_readers import MEMORY_LIMIT, READERS

CASES = int(os.environ.get("RADHAR_FUZZ_CASES", "200"))
SEED = int(os.environ.get("RADHAR_FUZZ_SEED", "2012"))
#: Longest any one input may take [s] (the slowest seen is a suite YAML at about 2 s).
PER_INPUT_S = 20.0
#: Most resident memory a reader's process may reach [MiB].
MAX_RSS_MIB = 1024


@pytest.mark.parametrize("reader", sorted(READERS))
def test_a_reader_refuses_malformed_input_cleanly(reader: str, tmp_path: Path) -> None:
    script = Path(__file__).with_name("fuzz_readers.py")
    proc = subprocess.Popen(
        [sys.executable, str(script), reader, str(CASES), str(SEED), str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RAYON_NUM_THREADS": "1"},
    )
    lines: queue.Queue[str | None] = queue.Queue()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    last, summary = "nothing yet", None
    try:
        while True:
            try:
                line = lines.get(timeout=PER_INPUT_S)
            except queue.Empty:
                pytest.fail(f"{reader}: no answer for {PER_INPUT_S} s after '{last}' (seed {SEED}): a hang")
            if line is None:
                break
            if line.startswith("start "):
                last = line.strip()
            else:
                summary = json.loads(line)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = proc.stderr.read() if proc.stderr else ""
    assert proc.returncode == 0 and summary is not None, (
        f"{reader}: the process died (exit {proc.returncode}) at '{last}' (seed {SEED}), "
        f"a panic that aborts or memory past {MEMORY_LIMIT >> 20} MiB:\n{err[-3000:]}"
    )
    print(
        f"\n{reader}: {summary['cases']} inputs in {summary['seconds']} s, slowest {summary['slowest_s']} s "
        f"(case {summary['slowest_case']}), {summary['max_rss_mib']} MiB at most, {summary['outcomes']}"
    )
    assert summary["failed"] == 0, json.dumps(summary["failures"], indent=1)
    assert summary["cases"] == CASES and summary["slowest_s"] < PER_INPUT_S
    assert summary["max_rss_mib"] < MAX_RSS_MIB
    refused = CASES - summary["outcomes"].get("ok", 0)
    assert refused >= 0.5 * CASES, (
        f"{reader}: only {refused} of {CASES} inputs were malformed enough to refuse"
    )
