"""What gvc-sim prints besides the table: the run's description, the lists of robots,
controllers and motions, the files written, and the progress bar."""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from ..controllers import describe
from ..results import human_size
from ..robot import Robot, list_packaged_robots, list_stock_robots
from ..scenario import Scenario, format_numbers
from ..trajectories import describe as describe_trajectories
from .table import _pad


def list_robots() -> str:
    """The ``--list-robots`` table: name, joints (nv), URDF file and origin of each robot known
    by name, the ones shipped with gvc-pin first, then the stock robots of example-robot-data."""
    rows = [(r, "gvc-pin") for r in list_packaged_robots()] + [(r, "example-robot-data") for r in list_stock_robots()]
    width = max((len(r.name) for r, _ in rows), default=4)
    files = max((len(Path(r.urdf).name) for r, _ in rows), default=4)
    lines = [f"{'name':<{width}}  nv  {'urdf':<{files}}  from"]
    lines += [f"{r.name:<{width}}  {r.nv:>2}  {Path(r.urdf).name:<{files}}  {origin}" for r, origin in rows]
    return "\n".join(lines)


class Progress:
    """The run's progress bar (tqdm, only on a terminal): the integration of every controller
    (in simulated seconds) and then the writing, with the rate and time left from the start;
    nothing for a run over within ``delay`` seconds.
    ``bar(name)`` is the per-controller callback factory :func:`gvc_pin.scenario.run` takes."""

    WRITING = 0.15
    """Share of the bar given to post-processing and writing the files."""

    def __init__(
        self,
        duration: float,
        controllers: Sequence[str],
        disable: bool | None = None,
        stream=None,
        delay: float = 0.5,
    ):
        self.duration, self.controllers = duration, list(controllers)
        total = duration * len(self.controllers)
        self.writing = self.WRITING * total
        self.bar = tqdm(
            total=total + self.writing,
            disable=disable,
            file=stream or sys.stderr,
            unit="s",
            unit_scale=False,
            bar_format="{desc:>16} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            leave=False,
            delay=delay,
        )
        self._done = 0.0

    def __call__(self, name: str):
        offset = self.controllers.index(name) * self.duration
        self.bar.set_description_str(name, refresh=False)
        stride = max(self.duration / 200.0, 1e-12)
        last = [0.0]

        def update(t: float) -> None:
            if t - last[0] >= stride:
                last[0] = t
                self._advance(offset + t)

        return update

    def _advance(self, position: float) -> None:
        if position > self._done:
            self.bar.update(position - self._done)
            self._done = position

    def stage(self, what: str, fraction: float) -> None:
        """Mark the writing stage ``what`` as reached, ``fraction`` of the way through it."""
        self.bar.set_description_str(what, refresh=False)
        self._advance(self.duration * len(self.controllers) + fraction * self.writing)

    def close(self) -> None:
        self.bar.close()


def describe_run(robot: Robot, scenario: Scenario, steps: int, controllers: Sequence[str]) -> str:
    """gvc-sim's header: the robot, the motion, the gains, the conditions and the steps of a run."""
    kd = format_numbers(scenario.kd) if scenario.kd is not None else "each law's default (9; nqv 3 1/s)"
    gains = f"K_D = {kd}, Λ = {format_numbers(scenario.lam)}"
    every = scenario.control_every()
    if every == 0:
        mode = "controller at every RK4 stage"
    elif scenario.control_rate is None:
        mode = "torque held over each step"
    else:
        mode = f"controller at {scenario.control_rate:g} Hz, torque held"
    why = ""
    if scenario.dt < Scenario.dt:
        why = " (smaller than the paper's 0.005 s: RK4 needs it for these gains on this arm's lightest link)"
    record = scenario.recording()
    conditions = scenario.describe_conditions()
    return (
        f"{robot.name} ({_origin(robot)}): {robot.nv} joints; controllers {', '.join(controllers)}\n"
        f"{scenario.describe_motion()}, start offset {format_numbers(scenario.offset)} rad; {gains}\n"
        f"RK4, {steps} steps of {scenario.dt:g} s{why} ({mode}), GVC ordering {scenario.ordering}"
        + (f"; recording every {ordinal(record)} step" if record > 1 else "")
        + (f"\nconditions: {conditions}" if conditions else "")
    )


def ordinal(n: int) -> str:
    """English ordinal of a whole number: 1st, 2nd, 3rd, 4th, 11th, 12th, 13th, 21st, 102nd."""
    suffix = "th" if n % 100 in (11, 12, 13) else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _origin(robot: Robot) -> str:
    return "example-robot-data" if robot.source == robot.name else robot.source


def describe_written(paths: list[Path], out: Path, summary: Path) -> str:
    """The files a run wrote into ``out``, a line each with what it holds and its size."""
    lines = [f"wrote {out}/"]
    for p in paths:
        what = {
            ".csv": f"every recorded quantity of {p.stem}",
            ".json": "configuration and numbers",
            ".html": "3-D replay, opens offline in any browser"
            if p.stem == "animation"
            else "the run in one page: table, metrics, figures, 3-D, configuration",
        }.get(p.suffix, "")
        if p.stem.startswith("figure"):
            what = "the paper's " + p.stem.replace("figure", "Figure ")
        elif p.stem == "comparison":
            what = "‖θ̃‖, ‖θ̃̇‖, K and ‖τ‖ of every controller"
        elif p.stem == "taskspace":
            what = "the frame's path and ‖x_d − x‖ of every controller"
        size = p.stat().st_size if p.is_file() else 0
        lines.append(f"  {_pad(p.name, 22)} {what} ({human_size(size)})")
    lines.append(f"repeat with: gvc-sim --from {shlex.quote(str(summary))}")
    return "\n".join(lines)


def list_controllers() -> str:
    """The ``--list-controllers`` table: name, law and source of every registered controller."""
    rows = describe()
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{name:<{width}}  {law}\n{'':<{width}}  source: {source}" for name, law, source in rows)


def list_trajectories() -> str:
    """The ``--list-trajectories`` table: each kind of motion and what it is."""
    rows = describe_trajectories()
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{kind:<{width}}  {what}" for kind, what in rows)
