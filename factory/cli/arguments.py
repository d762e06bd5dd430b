"""What every command of ``factory`` shares: one-line argument errors (exit code 2),
:class:`UsageError` for bad values, and helpers to read them."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from ..sim.timeparse import DurationError, parse_duration

__all__ = ["Parser", "UsageError", "duration_arg", "first_line"]


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


class UsageError(ValueError):
    """A bad command-line value: ``error: <message>`` on one line, exit code 2."""


def duration_arg(flag: str, value: str | None) -> float | None:
    """``value`` of ``flag`` as seconds >= 0 (None if not given); :class:`UsageError` if it is not one."""
    if value is None:
        return None
    try:
        s = parse_duration(value)
    except DurationError as exc:
        raise UsageError(f"{flag}: {exc}") from None
    if s < 0:
        raise UsageError(f"{flag}: got {value!r} (expected a duration >= 0)")
    return s


def first_line(exc: BaseException) -> str:
    """The first line of an exception's text, without zenoh's source locations."""
    text = str(exc).split(" at /")[0].strip()
    return text.splitlines()[0] if text else type(exc).__name__
