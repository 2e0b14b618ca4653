"""Command-line helpers shared by the ``athena`` verbs: one-line argument errors and checked numbers.

Bad input on the command line is bad input like any other: one line on
stderr naming the argument and what is wrong, exit status 2, no usage dump
and no traceback.  :class:`OneLineParser` makes argparse behave so (its
subparsers inherit it), and :func:`bounded_float` builds ``type=`` functions
that refuse NaN, infinities and values outside a documented range.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import NoReturn


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors are one line: ``PROG: error: MESSAGE (see PROG -h)``."""

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} -h)\n")


def bounded_float(
    what: str, *, low: float, high: float, low_open: bool = False, unit: str = ""
) -> Callable[[str], float]:
    """A ``type=`` for argparse: a finite number in [low, high] (``(low, high]`` with ``low_open``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            msg = f"{text!r} is not a number"
            raise argparse.ArgumentTypeError(msg) from None
        inside = (value > low if low_open else value >= low) and value <= high
        if not (math.isfinite(value) and inside):
            bracket = "(" if low_open else "["
            msg = f"{text!r}: {what} must be a finite number in {bracket}{low:g}, {high:g}]{unit}"
            raise argparse.ArgumentTypeError(msg)
        return value

    parse.__name__ = what  # argparse names the type in "invalid <name> value" messages
    return parse


def print_error(prog: str, message: object) -> None:
    """``PROG: error: MESSAGE`` on stderr, folded to one line."""
    text = " ".join(str(message).split())
    print(f"{prog}: error: {text}", file=sys.stderr)
