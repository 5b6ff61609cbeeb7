"""``gvc-sim ROBOT``: run, compare and report the classical and GVC sliding-mode controllers."""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import time
import warnings
from collections.abc import Sequence
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np

from .args import OneLineParser, UsageError
from .configure import configure, warn
from .controllers import PAPER_CONTROLLERS
from .report import (  # noqa: F401 - best_of and ordinal: their home is gvc_pin.report, re-exported for users
    Progress,
    best_of,
    format_table,
    list_controllers,
    list_robots,
    list_trajectories,
    ordinal,
    summarize,
)
from .report.console import describe_run, describe_written
from .results import RunRecord, read_summary, write_results
from .robot import (
    Robot,
    RobotError,
    check_configuration,
    joint_of_velocity,
    load_robot,
)
from .scenario import Scenario, lightest_mode, run
from .settings import Role, Setting, SettingError, add_arguments, file_keys, in_file, load_toml, value_of
from .simulate import SimulationDiverged, time_grid
from .taskspace import task_frame
from .trajectories import trajectory_class


def build_parser() -> argparse.ArgumentParser:
    """gvc-sim's parser: every option of :data:`gvc_pin.settings.SETTINGS`."""
    p = OneLineParser(
        prog="gvc-sim",
        description="Track a desired motion (the paper's quintic, or any --trajectory) with the classical (eq. 8) "
        "and GVC (eqs. 9-10) sliding-mode controllers and compare them. Defaults reproduce Section 4 of the paper.",
    )
    return add_arguments(p)


PER_JOINT = {"kd": ("kd", "--kd"), "lam": ("lam", "--lambda"), "torque_limit": ("torque_limit", "--torque-limit")}
"""Scenario fields holding one value or one per joint: the option (attribute, name) that overrides
each; ``offset`` has no option."""


def recorded_lengths(scenario: Scenario, n: int, args: argparse.Namespace, where: str) -> None:
    """A recorded scenario's per-joint fields that the command line does not override: one value
    or ``n`` each, else a UsageError naming the file and the field."""
    for name, (attr, option) in {**PER_JOINT, "offset": ("offset", None)}.items():
        value = getattr(scenario, name)
        if getattr(args, attr, None) is not None or value is None or isinstance(value, int | float | str):
            continue
        if len(value) not in (1, n):
            fix = "fix the file" + (f", or override it with {option}" if option else "")
            raise UsageError(
                f"{where}: scenario.{name} has {len(value)} values for {n} joints; give one value or {n} ({fix})"
            )


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


OPTION_OF = {
    "dt": "--dt",
    "duration": "--duration",
    "max_steps": "--max-steps",
    "kd": "--kd",
    "lambda": "--lambda",
    "torque_limit": "--torque-limit",
    "control_rate": "--control-rate",
    "model_error": "--model-error",
    "record_every": "--record-every",
    "gamma": "--gamma",
    "switching": "--switching",
    "boundary": "--boundary",
    "noise": "--noise",
    "payload": "--payload",
    "sampled": "--sampled",
    "armature": "--armature",
}
"""Library parameter names and the options that set them (for the CLI's messages)."""
_PARAMETER = re.compile(r"(?<![\w-])(" + "|".join(OPTION_OF) + r")(?![\w-])")


def as_options(message: str) -> str:
    """A library message with its parameter names (``dt``, ``kd``) as the options (``--dt``)."""
    return _PARAMETER.sub(lambda m: OPTION_OF[m.group(1)], message)


def _given(argv: Sequence[str]) -> set[str]:
    """The destinations of the options (and ROBOT) given on the command line itself."""
    p = build_parser()
    for action in p._actions:
        action.default = argparse.SUPPRESS
    return set(vars(p.parse_args(argv)))


def apply_scenario_file(args: argparse.Namespace, given: set[str]) -> None:
    """Fill the options not ``given`` on the command line from ``args.scenario``: a TOML table of
    settings (:data:`gvc_pin.settings.SETTINGS`) by their CLI names (``kd = 9``, ``lambda = [12,
    12, 12]``, ``start = "0,0.5,1"``) or their Scenario fields (``lam``, ``t_f``, ``offset``: a
    packaged robot's scenario file), each checked as its option is."""
    if args.scenario is None:
        return
    path = args.scenario
    try:
        table = load_toml(path, "a TOML file of options", error_names=True)
    except ValueError as exc:
        raise UsageError(f"--scenario {exc}") from None
    for key, value in table.items():
        s = in_file(key, FILE_ROLES)
        if s is None:
            close = get_close_matches(key, file_keys(FILE_ROLES), n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UsageError(f"--scenario {path}: unknown option {key!r}; {hint}use the CLI option names")
        if s.name not in given:  # the command line wins
            setattr(args, s.name, _file_value(s, key, value, path))


FILE_ROLES: tuple[Role, ...] = ("run", "output")
"""The settings a ``--scenario`` file may give (not the commands: --list-robots, --bench-batch, ...)."""


def _file_value(s: Setting, key: str, value: Any, path: Path) -> Any:
    """A ``--scenario`` file's value of a setting, or a UsageError in gvc-sim's words."""
    try:
        return value_of(s, value, path.resolve().parent)
    except SettingError as exc:
        if exc.problem == "flag":
            raise UsageError(f"--scenario {path}: {key} must be true or false, got {value!r}") from None
        if exc.problem == "table" and str(exc):
            raise UsageError(f"--scenario {path}: trajectory: {exc}") from None
        if exc.problem == "table":
            raise UsageError(f"--scenario {path}: {key} is a table; give a value (tables are for trajectory)") from None
        if exc.problem == "choice":
            raise UsageError(
                f"--scenario {path}: {key} = {value!r}; choose one of {', '.join(s.choices or ())}"
            ) from None
        raise UsageError(f"--scenario {path}: {key}: {exc}") from None


def estimate_seconds(robot: Robot, scenario: Scenario, controllers: Sequence[str]) -> float:
    """A quick estimate of the run's integration time: 20 steps of each controller, scaled."""
    steps = len(time_grid(scenario.duration, scenario.dt, scenario.max_steps)) - 1
    probe = scenario.with_(duration=min(scenario.duration, 20 * scenario.dt), record_every=1)
    start = time.perf_counter()
    run(robot, probe, tuple(controllers), on_divergence="return")
    return (time.perf_counter() - start) * steps / max(1, round(probe.duration / probe.dt))


def prepare(argv: Sequence[str]) -> tuple[argparse.Namespace, Robot, Scenario, tuple[str, ...]]:
    """Parse a gvc-sim command line into (options, robot, scenario, controllers), as a run of it
    would use them; ``UsageError``/``RobotError`` (ValueErrors) for bad input."""
    args = build_parser().parse_args(list(argv))
    return (args, *_prepare(args, list(argv)))


def _prepare(args: argparse.Namespace, argv: list[str]) -> tuple[Robot, Scenario, tuple[str, ...]]:
    apply_scenario_file(args, _given(argv))
    _check_outputs(args)
    record = _record(args)
    robot = _robot_of(args, record)
    if args.controller is not None:
        chosen = args.controller
    else:
        chosen = PAPER_CONTROLLERS if record is None else record.controllers
    scenario = configure(args, robot, None if record is None else record.scenario, chosen)
    robot = scenario.on(robot)  # the armature, in the model the controllers and the plant start from
    scenario.conditions(robot.model)  # every condition checked before the run
    _check_motion(args, robot, scenario)
    _check_grid(args, robot, scenario)
    return robot, scenario, tuple(chosen)


def _check_outputs(args: argparse.Namespace) -> None:
    """Options that go only with others (--speed and --host with --view; one way to record)."""
    if args.speed != 1.0 and not args.view:
        raise UsageError("--speed sets the replay speed of --view; add --view or leave --speed out")
    if args.host is not None and not args.view:
        raise UsageError("--host sets where --view listens; add --view or leave --host out")
    if args.host is not None and not args.host.strip():
        raise UsageError("--host is empty; give an address of this machine, e.g. 0.0.0.0 for every interface")
    if args.record_every is not None and args.record_dt is not None:
        raise UsageError("give --record-every or --record-dt, not both")


def _record(args: argparse.Namespace) -> RunRecord | None:
    """The run of ``--from`` (None without it), and a ROBOT or a run given."""
    try:
        record = None if args.from_ is None else read_summary(args.from_)
    except ValueError as exc:  # the file's own key names, not options
        raise UsageError(str(exc)) from None
    if args.robot is None and record is None:
        raise UsageError(
            "give a ROBOT (a URDF file, e.g. robots/yasukawa.urdf, or a stock robot name, see "
            "gvc-sim --list-robots) or --from DIR/summary.json"
        )
    if args.robot is not None and not str(args.robot).strip():
        raise UsageError("the ROBOT argument is empty; give a URDF file or a stock robot name")
    return record


def _robot_of(args: argparse.Namespace, record: RunRecord | None) -> Robot:
    """The robot of ROBOT (or of the recorded run), checked against the recorded run."""
    lock = args.lock if args.lock is not None or record is None else record.lock
    robot = load_robot(args.robot or (record.robot_path() if record is not None else ""), lock=lock or ())
    if record is None:
        return robot
    for warning in record.warnings(check_robot=args.robot is None):
        warn(warning)
    if len(record.scenario.start) != robot.nq:
        raise UsageError(
            f"{record.path} is a run of a robot with {len(record.scenario.start)} coordinates and {robot.source} "
            f"has {robot.nq}; leave out ROBOT to use the run's own robot"
        )
    recorded_lengths(record.scenario, robot.nv, args, str(record.path))
    for key, given in (("start", args.start), ("goal", args.goal)):  # the checks of --start/--goal
        if given is None:
            q = np.asarray(getattr(record.scenario, key), dtype=float)
            for warning in check_configuration(robot.model, q, f"the recorded {key} of {record.path}"):
                warn(warning)
    return robot


def _check_motion(args: argparse.Namespace, robot: Robot, scenario: Scenario) -> None:
    """The motion and its frame, built once before the run; options a motion table does not use."""
    motion = scenario.make_trajectory(robot.model)
    if scenario.trajectory is not None:
        keys = getattr(trajectory_class(scenario.trajectory["kind"]), "keys", ())
        for option, key in (("--goal", "goal"), ("--t-f", "t_f")):
            if getattr(args, key) is not None and key not in keys:
                warn(f"{option} is not a key of a {scenario.trajectory['kind']} motion; it is not used")
    try:
        task_frame(robot.model, scenario.frame, motion)
    except ValueError as exc:
        raise UsageError(f"--frame: {exc}") from None


def _check_grid(args: argparse.Namespace, robot: Robot, scenario: Scenario) -> None:
    """The time grid within --max-steps; an automatic step too short says which joint forces it."""
    try:
        time_grid(scenario.duration, scenario.dt, scenario.max_steps)
    except ValueError as exc:
        if args.dt is not None or scenario.dt >= Scenario.dt:
            raise
        lam_min, k = lightest_mode(robot.model, scenario.reference_postures(robot.model))
        joint = joint_of_velocity(robot.model, k)
        raise UsageError(
            f"{as_options(str(exc))}: the automatic RK4 step {scenario.dt:.3g} s is forced by joint {joint!r} "
            f"(its link moves only {lam_min:.3g} kg m^2 against K_D); give --dt, lower --kd, give that link "
            "inertia or armature, or lock it with --lock"
        ) from None


def main(argv: Sequence[str] | None = None) -> int:
    """``gvc-sim``: warnings of the library (``warnings.warn``) are printed as ``gvc-sim: warning:``
    lines after a run that worked."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        code = _main(list(sys.argv[1:] if argv is None else argv))
        if code == 0:
            for w in caught:
                if issubclass(w.category, UserWarning):
                    warn(" ".join(str(w.message).splitlines()))
    return code


def _main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list_robots:
        print(list_robots())
        return 0
    if args.list_controllers:
        print(list_controllers())
        return 0
    if args.list_trajectories:
        print(list_trajectories())
        return 0
    if args.bench_scaling:
        from .bench import bench_scaling
        from .robot import PAPER_ARM_URDF

        print(bench_scaling(str(PAPER_ARM_URDF)))
        return 0
    bar = None
    if not (args.no_plots or args.bench or args.bench_batch):  # matplotlib imported beside the run
        from .figure_workers import prestart

        prestart()
    try:
        robot, scenario, chosen = _prepare(args, argv)
        from .figure_workers import expect

        expect(robot.model.nv, chosen)  # the figure process typesets the run's legends while it waits
        if args.bench:
            from .bench import bench, format_bench

            print(format_bench(robot, bench(robot, scenario, chosen)))
            return 0
        if args.bench_batch:
            from .bench import bench_batched, format_bench_batched

            print(format_bench_batched(robot, bench_batched(robot, scenario)))
            return 0
        steps = len(time_grid(scenario.duration, scenario.dt, scenario.max_steps)) - 1
        if not args.quiet:
            print(describe_run(robot, scenario, steps, chosen), flush=True)
            if steps * len(chosen) > 50_000:
                seconds = estimate_seconds(robot, scenario, chosen)
                if seconds > 120:
                    print(f"this run will take about {seconds / 60:.0f} min (lengthen --dt or shorten --duration)")
        bar = Progress(scenario.duration, chosen, disable=True if args.quiet else None)
        with np.errstate(all="ignore"):  # a blow-up is reported by SimulationDiverged
            results = run(robot, scenario, chosen, progress=bar)
        summary = summarize(results, scenario, scenario.motion_end(robot.model))
        written = write_outputs(args, argv, robot, scenario, results, summary, bar)
    except (ValueError, SimulationDiverged, OSError, RuntimeError, MemoryError, KeyboardInterrupt) as exc:
        if bar is not None:
            bar.close()
        return _failed(exc, args)
    finally:
        from .figure_workers import discard

        discard()  # the figure process of a run that stopped before its figures
    bar.close()
    if not args.quiet:
        print()
        print(format_table(summary))
        print()
        print(describe_written(written, args.out, args.out / "summary.json"))
    if args.show:
        show(args.out, written)
    if args.view:
        from .view import serve

        sys.stdout.flush()
        host = args.host or "127.0.0.1"
        if host != "127.0.0.1":
            who = "anyone who can reach this machine" if host in ("0.0.0.0", "::") else f"anyone who can reach {host}"
            warn(f"--host {host}: the live view is open to {who} on the network (port 7000 or the next free one)")
        serve(robot, results, speed=args.speed, loops=args.view_loops, title=_title(robot, scenario), host=host)
    return 0


def _failed(exc: BaseException, args: argparse.Namespace) -> int:
    """The one line (and exit code) of a run that stopped: bad input or a divergence (2), files
    that could not be written (2), an interruption (130)."""
    if isinstance(exc, ValueError | SimulationDiverged):  # RobotError and UsageError are ValueErrors
        message = str(exc) if isinstance(exc, UsageError | RobotError | SimulationDiverged) else as_options(str(exc))
        print(f"gvc-sim: error: {message}", file=sys.stderr)
        return 2
    if isinstance(exc, OSError):
        print(
            f"gvc-sim: error: cannot write to {args.out} ({exc.strerror or exc}); choose another --out", file=sys.stderr
        )
        return 2
    if isinstance(exc, KeyboardInterrupt):
        print("gvc-sim: interrupted", file=sys.stderr)
        return 130
    what = _first_line(exc)  # e.g. a figure that cannot be drawn
    print(
        f"gvc-sim: error: the run's files were not written ({what}); the earlier ones in {args.out} are unchanged",
        file=sys.stderr,
    )
    return 2


def write_outputs(args, argv, robot, scenario, results, summary, bar) -> list[Path]:
    """Every file of the run, staged in a temporary directory inside ``--out`` and moved into
    place only when all were written (:func:`gvc_pin.results.staged`)."""
    from .results import staged

    with staged(args.out) as tmp:
        pending = None
        if not args.no_plots:  # drawn by worker processes while the CSVs are written
            from .figure_workers import start_figures  # matplotlib is imported only by the workers

            conditions = scenario.describe_conditions()
            pending = start_figures(
                results,
                tmp,
                args.format,
                t_f=scenario.motion_end(robot.model),
                label=robot.name,
                conditions=conditions,
                t_range=args.t_range,
            )
        bar.stage("writing CSVs", 0.0)
        try:
            files = write_results(tmp, robot, scenario, results, summary, command=shlex.join(["gvc-sim", *argv]))
        except BaseException:
            if pending is not None:
                pending.cancel()
            raise
        if pending is not None:
            bar.stage("drawing figures", 0.3)
            files += pending.result()
        page = None
        if args.html or args.report:
            bar.stage("writing 3-D page", 0.8)
            from .view import html

            page = html(robot, results, title=_title(robot, scenario))
            if args.html:
                (tmp / "animation.html").write_text(page, encoding="utf-8")
                files.append(tmp / "animation.html")
        if args.report:
            bar.stage("writing the report", 0.9)
            files.append(write_run_report(tmp, args, robot, scenario, summary, files, page))
        bar.stage("done", 1.0)
    return [args.out / p.name for p in files]


def write_run_report(tmp: Path, args, robot, scenario, summary: dict, files: list[Path], page: str | None) -> Path:
    """``report.html`` of a run: its header, table, metrics, figures, 3-D replay, configuration
    and the command that repeats it (:mod:`gvc_pin.report`)."""
    import json

    from .report import Report, write_report

    steps = len(time_grid(scenario.duration, scenario.dt, scenario.max_steps)) - 1
    doc = json.loads((tmp / "summary.json").read_text(encoding="utf-8"))
    doc.pop("results", None)  # the numbers are in the table and the metrics
    repeat = f"gvc-sim --from {shlex.quote(str(args.out / 'summary.json'))}"
    report = Report(
        title=f"gvc-pin: {robot.name}, {', '.join(summary[n].get('label', n) for n in summary)}",
        header=describe_run(robot, scenario, steps, list(summary)),
        table=format_table(summary),
        command=f"{repeat}\n# the run itself:\n{doc.get('command', '')}",
        metrics={summary[n].get("label", n): summary[n]["metrics"] for n in summary},
        figures=[p for p in files if p.suffix in (".png", ".svg", ".pdf") and p.parent == tmp],
        replay=page,
        configuration=doc,
    )
    return write_report(report, tmp / "report.html")


def _title(robot: Robot, scenario: Scenario) -> str | None:
    """The 3-D view's title when the run has conditions: the robot and the conditions."""
    conditions = scenario.describe_conditions()
    return f"{robot.name}: {conditions}" if conditions else None


def show(out: Path, written: list[Path]) -> None:
    """Open the figures in a window when there is a display, else say where they are."""
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform in ("darwin", "win32")):
        warn(f"--show: no display here; the figures are in {out}/")
        return
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    for p in written:
        if p.suffix == ".png":
            fig = plt.figure(p.stem)
            fig.figimage(mpimg.imread(p), resize=True)
    plt.show()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
