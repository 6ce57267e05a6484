"""Errors of the input readers: one type for every bad input, and a subtype for unreadable files."""

from __future__ import annotations

import os
from typing import Any, Union

__all__ = ["InputError", "InputFileError", "PathLike"]

#: What the readers accept as a file name.
PathLike = Union[str, "os.PathLike[str]"]


def _rebuild(cls: type[InputError], kwargs: dict[str, Any]) -> InputError:
    return cls(**kwargs)


class InputError(ValueError):
    """An input file that radhar cannot use: the message says where and what to fix.

    The message reads ``FILE: line L, column C, WHERE: REASON``, each part present when
    it is known: ``line`` is 1-based as an editor shows it, ``column`` (JSON only) is
    1-based too, and ``where`` names the field (``field horizon``) or the item
    (``polygon 1, vertex 2, field y``). The parts are also attributes, for programs.
    """

    def __init__(
        self,
        file: PathLike,
        reason: str,
        *,
        line: int | None = None,
        column: int | None = None,
        where: str | None = None,
    ) -> None:
        self.file = os.fspath(file)
        self.reason = reason
        self.line = line
        self.column = column
        self.where = where
        super().__init__(self.message)

    @property
    def message(self) -> str:
        """The whole message, the file first."""
        parts = []
        if self.line is not None:
            parts.append(f"line {self.line}")
        if self.column is not None:
            parts.append(f"column {self.column}")
        if self.where:
            parts.append(self.where)
        location = f": {', '.join(parts)}" if parts else ""
        return f"{self.file}{location}: {self.reason}"

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:
        kwargs = {
            "file": self.file,
            "reason": self.reason,
            "line": self.line,
            "column": self.column,
            "where": self.where,
        }
        return (_rebuild, (type(self), kwargs))


class InputFileError(InputError, OSError):
    """An input file that cannot be read at all (missing, a folder, no permission).

    It is an :class:`InputError` (so one ``except InputError`` catches every bad input)
    and an :class:`OSError` (so code that handles file errors catches it too);
    ``filename`` and ``errno`` are set as for the underlying ``OSError``.
    """

    def __init__(self, file: PathLike, reason: str, *, errno: int | None = None) -> None:
        super().__init__(file, reason)
        self.filename = self.file
        self.errno = errno
        self.strerror = reason

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), {"file": self.file, "reason": self.reason, "errno": self.errno}))
