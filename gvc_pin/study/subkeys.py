"""Keys of a table-valued option varied one by one: ``trajectory.frequency = [0.5, 1, 2]``.

A study's ``[base]`` gives the table (``trajectory = {kind = "sine", ...}`` or a trajectory file);
``[grid]``, ``[zip]`` and ``[random]`` vary its keys as ``"trajectory.KEY"`` (or, the same in
TOML, ``trajectory = {KEY = [...]}``). Each run's table is the base table with its values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

TABLE_OPTIONS = ("trajectory",)
"""gvc-sim options whose value is a table, whose keys a study may vary."""


class SubkeyError(ValueError):
    """A bad varied key of a table-valued option (one line)."""


def split(key: str) -> tuple[str, str] | None:
    """(option, key) of ``"trajectory.frequency"``; None for any other key."""
    option, dot, sub = key.partition(".")
    return (option, sub) if dot and option in TABLE_OPTIONS and sub else None


def expand(section: dict[str, Any], where: str) -> dict[str, Any]:
    """The section with ``trajectory = {KEY = values}`` written as ``"trajectory.KEY" = values``
    (in [grid], [zip] and [random] a table-valued option's table holds varied keys)."""
    out: dict[str, Any] = {}
    for key, value in section.items():
        if key in TABLE_OPTIONS and isinstance(value, dict):
            if not value:
                raise SubkeyError(f"[{where}] {key} is an empty table; give the keys to vary, e.g. {key}.frequency")
            out.update({f"{key}.{sub}": v for sub, v in value.items()})
        else:
            out[key] = value
    return out


def fold(options: dict[str, Any], base: Path | None = None) -> dict[str, Any]:
    """The options with every ``"trajectory.KEY"`` merged into the ``trajectory`` table."""
    varied = {k: pair for k in options if (pair := split(k)) is not None}
    if not varied:
        return options
    from ..trajectories import trajectory_table

    out = {k: v for k, v in options.items() if k not in varied}
    for key, (option, sub) in varied.items():
        if option not in out:
            raise SubkeyError(f"{key} is varied but no {option} is given; give {option} = {{kind = ...}} in [base]")
        try:
            table = out[option] if isinstance(out[option], dict) else trajectory_table(out[option], base)
        except ValueError as exc:
            raise SubkeyError(f"{option}: {exc}") from None
        out[option] = {**table, sub: options[key]}
    return out
