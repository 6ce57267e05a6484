"""The suite's journal: every finished episode, written as it finishes.

``episodes.jsonl`` in the results folder is one JSON object a line: first a header
(``{"format": "radhar-suite-journal", "format_version", "suite", "seeds",
"seed_offset", "jobs", "jobs_sha256"}``: what ran, and the sha256 of the expanded job
list, so that a resume runs the same episodes), then one line per finished episode
(``{"index", "key", "row", "wall_s", "trajectory"}``; the trajectory as base64 of
its little-endian float64 (n, 4) array: t [s], x [m], y [m], theta [rad]). Each line
is flushed and synced to disk before the next episode is counted, so that a suite cut
by Ctrl-C, SIGTERM, SIGKILL or a power loss keeps every episode it finished; a line
cut in the middle is ignored when the journal is read (that episode runs again).

JSON writes a float as the shortest text that reads back as the same double, so a
row read back from the journal is the row that was written, bit for bit: a resumed
suite gives the digest of an uninterrupted one.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["JOURNAL_NAME", "Journal", "JournalError", "jobs_sha256", "read_journal"]

#: File name of the journal in the results folder.
JOURNAL_NAME = "episodes.jsonl"
_FORMAT = "radhar-suite-journal"
_VERSION = 1


class JournalError(ValueError):
    """A journal cannot be resumed: not one, another suite's, or unreadable; the
    message names the file and says why."""


def jobs_sha256(jobs: Sequence[Any]) -> str:
    """sha256 of the expanded jobs (every field, in order): equal, the same episodes."""
    text = json.dumps([asdict(j) for j in jobs], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _encode(traj: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(traj, dtype="<f8").tobytes()).decode("ascii")


def _decode(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f8").reshape(-1, 4).astype(np.float64)


class Journal:
    """Appends finished episodes to ``episodes.jsonl`` (see the module's doc)."""

    def __init__(self, path: Path, header: Mapping[str, Any] | None, keep: int | None = None) -> None:
        """Opens `path` for appending after its first `keep` bytes (the whole lines
        :func:`read_journal` read: a cut last line is dropped, not glued to the next);
        with `header`, a new journal (the file is replaced) starting with that line."""
        self.path = path
        # Open for the journal's life (closed by close()), not for one block.
        self._f: IO[str] = open(path, "w" if header is not None else "a", encoding="utf-8")  # noqa: SIM115
        if header is None and keep is not None:
            self._f.truncate(keep)
        if header is not None:
            self._line({"format": _FORMAT, "format_version": _VERSION, **header})

    def _line(self, obj: Mapping[str, Any]) -> None:
        self._f.write(json.dumps(obj) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def write(self, out: Mapping[str, Any]) -> None:
        """Appends one finished episode (a worker's output: index, row, trajectory, wall_s)."""
        self._line(
            {
                "index": out["index"],
                "key": out["row"]["key"],
                "row": out["row"],
                "wall_s": out["wall_s"],
                "trajectory": _encode(out["trajectory"]),
            }
        )

    def close(self) -> None:
        """Closes the file."""
        self._f.close()


def read_journal(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]], int]:
    """The header, the finished episodes (as worker outputs, by first appearance of
    each index) and the length [bytes] of the whole lines of a journal; a cut last
    line is skipped. Raises :class:`JournalError`."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise JournalError(
            f"{path}: no journal here; --resume takes the --out folder of a suite run by this version"
        ) from None
    except OSError as e:
        raise JournalError(f"{path}: cannot read: {e.strerror or e}") from None
    lines = data.split(b"\n")
    try:
        header = json.loads(lines[0])
    except (ValueError, UnicodeDecodeError):
        header = None
    if not isinstance(header, dict) or header.get("format") != _FORMAT:
        raise JournalError(f"{path}: line 1: not a radhar suite journal")
    if header.get("format_version") != _VERSION:
        raise JournalError(
            f"{path}: line 1: journal format {header.get('format_version')!r}, this radhar reads {_VERSION}"
        )
    outs: dict[int, dict[str, Any]] = {}
    good = len(lines[0]) + 1
    for n, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            good += len(raw) + 1
            continue
        try:
            obj = json.loads(raw)
            index = int(obj["index"])
            out = {
                "index": index,
                "row": dict(obj["row"]),
                "wall_s": float(obj["wall_s"]),
                "trajectory": _decode(obj["trajectory"]),
            }
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            if n == len(lines) or (n == len(lines) - 1 and not lines[-1]):
                continue  # the line being written when the suite was cut
            raise JournalError(f"{path}: line {n}: not a finished episode") from None
        good += len(raw) + 1
        outs.setdefault(index, out)
    return header, list(outs.values()), min(good, len(data))
