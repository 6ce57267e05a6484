"""Output paths checked before the work that fills them.

A command that runs for minutes and then finds that it cannot write its result has
lost those minutes; one that writes over a file the user meant to keep has lost more.
The ``radhar`` commands call these before they start: a file's folder must exist and
be writable, a results folder must be a folder (it is created if missing), and
nothing that exists is overwritten unless the user said ``--force``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path


class OutputError(ValueError):
    """An output path that cannot be written, or that would overwrite a file without
    ``--force``. ``path`` is the path at fault."""

    def __init__(self, path: Path, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = path


def check_file(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Checks that `path` can be written as a file: not a folder, in an existing
    writable folder, and not existing yet unless `force`. Returns it as a ``Path``;
    raises :class:`OutputError` naming it."""
    p = Path(path)
    if p.is_dir():
        raise OutputError(p, "is a folder; give a file name")
    if p.exists() and not force:
        raise OutputError(p, "exists already; --force overwrites it")
    folder = p.parent
    if not folder.is_dir():
        raise OutputError(p, f"its folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise OutputError(p, f"its folder {folder} is not writable")
    return p


def check_folder(path: str | os.PathLike[str], names: Iterable[str], *, force: bool = False) -> Path:
    """Checks that `path` can hold the results `names`: a folder (made now, with its
    parents, if missing), writable, and holding none of `names` unless `force`.
    Returns it as a ``Path``; raises :class:`OutputError` naming it."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(p, "exists and is not a folder; give a results folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(p, f"cannot make the results folder ({e.strerror or e})") from e
    if not os.access(p, os.W_OK):
        raise OutputError(p, "is not writable")
    if not force:
        taken = [n for n in names if (p / n).exists()]
        if taken:
            raise OutputError(p, f"holds {', '.join(taken)} already; --force overwrites")
    return p
