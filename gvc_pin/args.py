"""The argparse side of gvc-pin's command lines: a parser whose errors are one line, and the
types that turn an option's text into its value (each raising ``argparse.ArgumentTypeError``
with a one-line message). Shared by gvc-sim, gvc-study and gvc-tune; the settings they parse
are described once in :mod:`gvc_pin.settings`."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from difflib import get_close_matches
from pathlib import Path
from typing import Any, NoReturn

from .controllers import resolve
from .trajectories import trajectory_table


class UsageError(ValueError):
    """A bad option: one line naming the option and the fix."""


class OneLineParser(argparse.ArgumentParser):
    """argparse with errors in one line (exit 2, no usage dump); comma lists of negative numbers are values."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # "--goal -2.8,1.0": a comma list starting with a minus sign is a value, not an option
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?[\d.eE+-]*)*$")

    def error(self, message: str) -> NoReturn:  # one line, exit 2, no usage dump
        self.exit(2, f"{self.prog}: error: {message}{self._suggestion(message)}; see {self.prog} --help\n")

    def _suggestion(self, message: str) -> str:
        """``; did you mean --controller?`` for a mistyped option (the close matches of each unknown one)."""
        prefix = "unrecognized arguments: "
        if not message.startswith(prefix):
            return ""
        known = [s for action in self._actions for s in action.option_strings if s.startswith("--")]
        hints = []
        for word in message[len(prefix) :].split():
            if word.startswith("--"):
                close = get_close_matches(word.split("=", 1)[0], known, n=1, cutoff=0.7)
                if close:
                    hints.append(f"{word.split('=', 1)[0]}: did you mean {close[0]}?")
        return "; " + "; ".join(hints) if hints else ""


def numbers(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma list of numbers") from None
    if not all(math.isfinite(x) for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite")
    return values


def positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def nonnegative_numbers(text: str) -> tuple[float, ...]:
    values = numbers(text)
    if any(x < 0 for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return values


def pair(text: str) -> tuple[float, float]:
    values = nonnegative_numbers(text)
    if len(values) > 2:
        raise argparse.ArgumentTypeError(f"{text!r} has {len(values)} values; give one or two numbers >= 0")
    return (values[0], values[1] if len(values) == 2 else 0.0)


def noise(text: str) -> tuple[float, float]:
    values = nonnegative_numbers(text)
    if len(values) != 2:
        raise argparse.ArgumentTypeError(
            f"{text!r} has {len(values)} value{'s' * (len(values) != 1)}; give SIGMA_Q,SIGMA_V (e.g. {values[0]:g},0 "
            "for noise on θ alone)"
        )
    return values[0], values[1]


def percent(text: str) -> float:
    (value,) = nonnegative_numbers(text) if "," not in text else (float("nan"),)
    if not 0 <= value < 100:
        raise argparse.ArgumentTypeError(f"{text!r} must be a percentage in [0, 100)")
    return value


def whole_number(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum`` (one line naming the value otherwise)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {minimum}")
        return value

    return parse


whole, seed = whole_number(1), whole_number(0)


def payload(text: str) -> tuple[float, str | None]:
    mass, _, frame = text.partition("@")
    value = positive(mass) if mass.strip() not in ("0", "0.0") else 0.0
    if "@" in text and not frame.strip():
        raise argparse.ArgumentTypeError(f"{text!r} names no frame after @; give MASS@FRAME or MASS")
    return value, frame.strip() or None


def limit(text: str) -> tuple[float, ...] | str:
    if text.strip().lower() == "urdf":
        return "urdf"
    values = numbers(text)
    if any(x <= 0 for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be positive (N m), or urdf")
    return values


def time_range(text: str) -> tuple[float, float]:
    values = numbers(text)
    if len(values) != 2 or not values[0] < values[1] or values[0] < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a time range; give T0,T1 in s with 0 <= T0 < T1")
    return values[0], values[1]


def controllers(text: str) -> tuple[str, ...]:
    try:
        return resolve(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def robot(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty; give a URDF file or a stock robot name (gvc-sim --list-robots)")
    return text


def out(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty; give an output directory, e.g. --out results")
    return Path(text)


def names(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no joint; give JOINT[,JOINT...]")
    return names


def trajectory(value: str | dict) -> dict:
    """A ``--trajectory`` value (kind, TOML or CSV file, inline table; a table in a scenario file)."""
    try:
        return trajectory_table(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--trajectory ")) from None
