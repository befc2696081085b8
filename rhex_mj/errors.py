"""User-facing errors: one line that names the problem, exit status 2, no traceback.

Anything a user can cause (a bad option, a broken XML, a setup that cannot fly, a simulation
that diverges) raises a ``RhexError``; the command-line entry points turn it into one line on
stderr. Programming errors stay ordinary exceptions with their tracebacks.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence


class RhexError(Exception):
    """A problem the user can fix, said in one line."""


class ModelError(RhexError):
    """An XML or parameter file that does not load (names the file and, where known, the line)."""


class DivergenceError(RhexError):
    """The simulation produced NaN or a MuJoCo warning; says when and what."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (with a pointer to --help) and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def run_cli(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None) -> int:
    """Run a command's ``main``; print a ``RhexError`` as one line and return 2."""
    try:
        return main(argv)
    except RhexError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _parse(text: str, convert, noun: str):
    try:
        return convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a {noun}") from None


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = _parse(text, float, "number")
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = _parse(text, float, "number")
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must not be negative")
    return value


def positive_int(text: str) -> int:
    """argparse type: a whole number > 0."""
    value = _parse(text, int, "whole number")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive whole number")
    return value
