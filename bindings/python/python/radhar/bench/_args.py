"""Command-line numbers of the benchmarks, checked where they are read: a count is an
integer ≥ 1, a duration a finite number of seconds > 0 and at most
:data:`MAX_SECONDS`; argparse names the option in the error (exit 2)."""

from __future__ import annotations

import argparse
import math

__all__ = ["MAX_SECONDS", "count", "positive", "seconds"]

#: The longest simulated duration a benchmark run takes [s]: a day.
MAX_SECONDS = 86_400.0


def count(text: str) -> int:
    """An integer ≥ 1 (``--repeats``, ``--ticks``, ...); 0 is refused, not replaced."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; give 1 or more") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: give 1 or more")
    return value


def positive(text: str) -> float:
    """A finite number > 0 (``--tick-hz``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: give a finite number > 0")
    return value


def seconds(text: str) -> float:
    """A finite duration > 0 and at most :data:`MAX_SECONDS` [s] (``--seconds``)."""
    value = positive(text)
    if value > MAX_SECONDS:
        raise argparse.ArgumentTypeError(f"{text} s: at most {MAX_SECONDS:g} s (a day) per run")
    return value
