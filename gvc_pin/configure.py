"""The scenario of a set of setting values (:data:`gvc_pin.settings.SETTINGS`, by name): the one
path from gvc-sim's options and a study's values to a :class:`~gvc_pin.scenario.Scenario`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .args import UsageError
from .controllers import PAPER_CONTROLLERS, controller_class
from .robot import Robot, check_configuration
from .scenario import Scenario, default_scenario, from_coordinates, stable_step, step_limit
from .settings import SETTINGS

Note = Callable[[str], None]


def warn(message: str) -> None:
    """A warning on stderr, one line."""
    print(f"gvc-sim: warning: {message}", file=sys.stderr)


def per_joint(
    values: tuple[float, ...] | str | None, name: str, n: int, positive: bool = False
) -> float | tuple[float, ...] | str | None:
    """An option of one value or one per joint (``--kd``, ``--armature``), as the scenario holds
    it (one value as a number); a word (``urdf``) as it is."""
    if values is None or isinstance(values, str):
        return values
    if len(values) not in (1, n):
        raise UsageError(f"--{name} has {len(values)} values for {n} joints; give one value or {n}")
    if positive and any(x <= 0 for x in values):
        raise UsageError(f"--{name} must be positive, got {','.join(map(str, values))}")
    return values[0] if len(values) == 1 else values


def coordinates(values: tuple[float, ...] | None, name: str, robot: Robot, note: Note) -> tuple[float, ...] | None:
    """``--start``/``--goal``: one coordinate per joint velocity, as a configuration."""
    if values is None:
        return None
    if len(values) != robot.nv:
        raise UsageError(
            f"--{name} has {len(values)} values for the {robot.nv} joint coordinates of {robot.name} "
            f"({', '.join(robot.joint_names)}); give {robot.nv}"
        )
    for warning in check_configuration(robot.model, values, f"--{name}"):
        note(warning)
    return tuple(from_coordinates(robot.model, values).tolist())


def plant_path(text: str) -> str:
    """The ``--plant`` file as an absolute path (so that ``--from`` finds it from anywhere), or a
    stock robot name as given."""
    path = Path(text)
    return str(path.resolve()) if path.exists() else text


CONVERTED = frozenset(
    {"start", "goal", "kd", "lam", "offset", "gamma", "switching", "boundary", "payload", "payload_frame"}
    | {"plant", "torque_limit", "armature", "record_every"}
)
"""Scenario fields whose setting's value is converted below (per joint, coordinates, a path) or
set by a later step (the recording, from ``record_every`` or ``record_dt``)."""

AS_GIVEN: tuple[str, ...] = tuple(s.name for s in SETTINGS if s.field == s.name and s.name not in CONVERTED)
"""Settings whose value is the Scenario field's as it is: every other setting of the schema that
sets a field (a new one needs no line here)."""


def _fields(v: Mapping[str, Any], robot: Robot, note: Note) -> dict[str, Any]:
    """The Scenario fields the given values set (None: not given)."""
    n, payload = robot.nv, v.get("payload")
    gamma = v.get("gamma")
    return {
        "start": coordinates(v.get("start"), "start", robot, note),
        "goal": coordinates(v.get("goal"), "goal", robot, note),
        "kd": per_joint(v.get("kd"), "kd", n, positive=True),
        "lam": per_joint(v.get("lam"), "lambda", n, positive=True),
        "offset": per_joint(v.get("offset"), "offset", n),
        "gamma": None if gamma is None else (gamma[0] if len(gamma) == 1 else gamma),
        "switching": per_joint(v.get("switching"), "switching", n),
        "boundary": per_joint(v.get("boundary"), "boundary", n, positive=True),
        "payload": None if payload is None else payload[0],
        "payload_frame": None if payload is None else payload[1],
        "plant": None if v.get("plant") is None else plant_path(v["plant"]),
        "torque_limit": per_joint(v.get("torque_limit"), "torque-limit", n, positive=True),
        "armature": per_joint(v.get("armature"), "armature", n),
        **{key: v.get(key) for key in AS_GIVEN},
    }


def _step(v: Mapping[str, Any], robot: Robot, scenario: Scenario, recorded: bool, controllers, note: Note) -> Scenario:
    """The RK4 step: the given one (a warning beyond the stability limit), else the stable one."""
    dt = v.get("dt")
    if dt is None and not recorded:
        scenario = scenario.with_(dt=stable_step(robot, scenario, controllers))
    elif dt is None and any(v.get(k) is not None for k in ("kd", "lam", "controller")):
        # a recorded run with new gains or controllers: its step, shortened if they need it, never lengthened
        stable = stable_step(robot, scenario.with_(dt=Scenario.dt), controllers)
        scenario = scenario.with_(dt=min(scenario.dt, stable))
    elif dt is not None:
        limit, cause = step_limit(robot, scenario, controllers)
        if dt > limit:
            note(
                f"--dt {dt:g} is beyond the RK4 stability limit of this closed loop: stable steps are below "
                f"{limit:.3g} s, set by {cause}; the run may diverge (lower --dt or the gains)"
            )
    if dt is not None and v.get("duration") is None and dt > scenario.duration:
        raise UsageError(f"--dt {dt:g} is longer than the duration {scenario.duration:g} s; give --dt <= --duration")
    return scenario


def configure(
    values: Mapping[str, Any] | argparse.Namespace,
    robot: Robot,
    base: Scenario | None = None,
    controllers: tuple[str, ...] = PAPER_CONTROLLERS,
    note: Note | None = None,
) -> Scenario:
    """The scenario of the given settings (by name; a parsed command line too): ``base``
    (default: the robot's) with the values given; its warnings go to ``note`` (default: a
    ``gvc-sim: warning:`` line on stderr).

    Without ``dt`` (and without a recorded run) the step is the paper's 0.005 s, made smaller
    when the arm, the gains and the chosen controllers need it
    (:func:`gvc_pin.scenario.stable_dt`; never for the paper's arm and gains). A ``dt`` beyond
    the closed loop's RK4 stability limit (:func:`gvc_pin.scenario.stability_limit`) is kept, with a
    warning naming the limit and what sets it."""
    v = vars(values) if isinstance(values, argparse.Namespace) else values
    say = note or warn
    scenario = (base or default_scenario(robot, controllers)).with_(**_fields(v, robot, say))
    scenario = _step(v, robot, scenario, base is not None, controllers, say)
    if v.get("gamma") is not None and not any("gamma" in controller_class(c).options for c in controllers):
        say(
            f"--gamma sets the adaptation of the adaptive laws and none of {', '.join(controllers)} adapts; "
            "it has no effect (add --controller adaptive or leave --gamma out)"
        )
    record_every = v.get("record_every")
    if record_every is None and v.get("record_dt") is not None:
        record_every = max(1, round(v["record_dt"] / scenario.dt))
    return scenario if record_every is None else scenario.with_(record_every=record_every)


__all__ = ["UsageError", "configure", "coordinates", "per_joint", "plant_path", "warn"]
