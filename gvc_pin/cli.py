"""``gvc-sim ROBOT``: run, compare and report the classical and GVC sliding-mode controllers."""

from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
import time
import unicodedata
import warnings
from collections.abc import Callable, Sequence
from difflib import get_close_matches
from pathlib import Path

import numpy as np
from tqdm import tqdm

from . import __version__
from .controllers import PAPER_CONTROLLERS, controller_class, describe, resolve
from .gvc import ORDERINGS
from .metrics import METRICS, SYMBOLS, metrics
from .results import human_size, read_summary, write_results
from .robot import (
    Robot,
    RobotError,
    check_configuration,
    check_input_file,
    joint_of_velocity,
    list_packaged_robots,
    list_stock_robots,
    load_robot,
)
from .scenario import Scenario, default_scenario, from_coordinates, lightest_mode, run, stable_step, step_limit
from .simulate import MAX_STEPS, SimulationDiverged, SimulationResult, time_grid
from .taskspace import task_frame
from .trajectories import describe as describe_trajectories
from .trajectories import trajectory_class, trajectory_table

REPORT_TIMES = (0.5, 1.0, 1.5, 2.0, 3.0)


class UsageError(ValueError):
    """A bad option: one line naming the option and the fix."""


class OneLineParser(argparse.ArgumentParser):
    """argparse with errors in one line (exit 2, no usage dump); comma lists of negative numbers are values."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # "--goal -2.8,1.0": a comma list starting with a minus sign is a value, not an option
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?[\d.eE+-]*)*$")

    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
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


def _numbers(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma list of numbers") from None
    if not all(math.isfinite(x) for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite")
    return values


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def _nonnegative_numbers(text: str) -> tuple[float, ...]:
    values = _numbers(text)
    if any(x < 0 for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return values


def _pair(text: str) -> tuple[float, float]:
    values = _nonnegative_numbers(text)
    if len(values) > 2:
        raise argparse.ArgumentTypeError(f"{text!r} has {len(values)} values; give one or two numbers >= 0")
    return (values[0], values[1] if len(values) == 2 else 0.0)


def _noise(text: str) -> tuple[float, float]:
    values = _nonnegative_numbers(text)
    if len(values) != 2:
        raise argparse.ArgumentTypeError(
            f"{text!r} has {len(values)} value{'s' * (len(values) != 1)}; give SIGMA_Q,SIGMA_V (e.g. {values[0]:g},0 "
            "for noise on θ alone)"
        )
    return values


def _percent(text: str) -> float:
    (value,) = _nonnegative_numbers(text) if "," not in text else (float("nan"),)
    if not 0 <= value < 100:
        raise argparse.ArgumentTypeError(f"{text!r} must be a percentage in [0, 100)")
    return value


def whole_number(minimum: int):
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


_whole, _seed = whole_number(1), whole_number(0)


def _payload(text: str) -> tuple[float, str | None]:
    mass, _, frame = text.partition("@")
    value = _positive(mass) if mass.strip() not in ("0", "0.0") else 0.0
    if "@" in text and not frame.strip():
        raise argparse.ArgumentTypeError(f"{text!r} names no frame after @; give MASS@FRAME or MASS")
    return value, frame.strip() or None


def _limit(text: str) -> tuple[float, ...] | str:
    if text.strip().lower() == "urdf":
        return "urdf"
    values = _numbers(text)
    if any(x <= 0 for x in values):
        raise argparse.ArgumentTypeError(f"{text!r} must be positive (N m), or urdf")
    return values


def _time_range(text: str) -> tuple[float, float]:
    values = _numbers(text)
    if len(values) != 2 or not values[0] < values[1] or values[0] < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a time range; give T0,T1 in s with 0 <= T0 < T1")
    return values[0], values[1]


def _controllers(text: str) -> tuple[str, ...]:
    try:
        return resolve(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _robot(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty; give a URDF file or a stock robot name (gvc-sim --list-robots)")
    return text


def _out(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty; give an output directory, e.g. --out results")
    return Path(text)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no joint; give JOINT[,JOINT...]")
    return names


def _trajectory(value) -> dict:
    """A ``--trajectory`` value (kind, TOML or CSV file, inline table; a table in a scenario file)."""
    try:
        return trajectory_table(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--trajectory ")) from None


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="gvc-sim",
        description="Track a desired motion (the paper's quintic, or any --trajectory) with the classical (eq. 8) "
        "and GVC (eqs. 9-10) sliding-mode controllers and compare them. Defaults reproduce Section 4 of the paper.",
    )
    p.add_argument(
        "robot",
        nargs="?",
        type=_robot,
        help="URDF file of a fixed-base arm (e.g. robots/yasukawa.urdf) or a stock robot name (e.g. ur5, panda); "
        "optional with --from",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    p.add_argument(
        "--list-robots",
        action="store_true",
        help="list the arms shipped with gvc-pin and the stock robots that load, and exit",
    )
    p.add_argument(
        "--scenario", type=Path, metavar="FILE.toml", help="TOML file of options by their CLI names (CLI wins)"
    )
    p.add_argument("--lock", type=_names, metavar="JOINT[,JOINT...]", help="freeze these joints (e.g. a gripper)")
    p.add_argument("--start", type=_numbers, help="start coordinates, one per joint velocity (rad, m for prismatic)")
    p.add_argument("--goal", type=_numbers, help="goal coordinates, one per joint velocity (rad, m for prismatic)")
    p.add_argument("--t-f", dest="t_f", type=_positive, metavar="S", help="duration of the quintic in s (default 1)")
    p.add_argument(
        "--trajectory",
        type=_trajectory,
        metavar="KIND|FILE",
        help="the desired motion: a kind (its defaults), a TOML file with a top-level kind, a CSV file of samples "
        "(t,q_1,...) or an inline table '{kind = \"sine\", frequency = 1}' (default the quintic; "
        "see --list-trajectories)",
    )
    p.add_argument("--list-trajectories", action="store_true", help="list the kinds of motion, and exit")
    p.add_argument("--frame", metavar="NAME", help="the frame whose position is recorded (default the last frame)")
    p.add_argument(
        "--from",
        dest="from_",
        metavar="SUMMARY",
        type=Path,
        help="repeat the run recorded in DIR/summary.json; options given here override the file's",
    )
    p.add_argument(
        "--controller",
        type=_controllers,
        metavar="NAME[,NAME...]|all",
        help="which controllers to run (default classical,gvc, the paper's; see --list-controllers)",
    )
    p.add_argument("--list-controllers", action="store_true", help="list the controllers, their laws and sources")
    p.add_argument(
        "--kd",
        type=_numbers,
        help="K_D diagonal: one value or one per joint (default 9; nqv's is a rate, default 3 1/s)",
    )
    p.add_argument("--lambda", dest="lam", type=_numbers, help="Λ diagonal: one value or one per joint (default 12)")
    p.add_argument("--dt", type=_positive, help="RK4 step in s (default 0.005, smaller when the arm's gains need it)")
    p.add_argument("--duration", type=_positive, help="simulated time in s (default 3)")
    p.add_argument(
        "--ordering", choices=ORDERINGS, help="GVC factorization ordering (default loduha-ravani, the paper's)"
    )
    p.add_argument(
        "--sampled",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="hold the torque over each RK4 step (default: controller at every stage)",
    )
    c = p.add_argument_group("conditions (plant, actuators, sensors; all off by default)")
    c.add_argument(
        "--payload", type=_payload, metavar="MASS[@FRAME]", help="point mass in kg at a frame (default the last)"
    )
    c.add_argument(
        "--model-error", type=_percent, metavar="PCT", help="perturb the plant's inertias at random by ±PCT %%"
    )
    c.add_argument("--seed", type=_seed, help="seed of --model-error and --noise (default 0)")
    c.add_argument("--plant", metavar="FILE.urdf", help="integrate another URDF of the same arm as the plant")
    c.add_argument("--friction", type=_pair, metavar="VISCOUS[,COULOMB]", help="unmodelled joint friction of the plant")
    c.add_argument(
        "--torque-limit", type=_limit, metavar="LIST|urdf", help="|τ_k| <= limit (N m), or the URDF's effort"
    )
    c.add_argument(
        "--noise", type=_noise, metavar="SIGMA_Q,SIGMA_V", help="Gaussian noise on the θ, θ̇ the controller reads"
    )
    c.add_argument("--control-rate", type=_positive, metavar="HZ", help="run the controller at HZ, zero-order hold")
    c.add_argument(
        "--armature",
        type=_nonnegative_numbers,
        metavar="LIST",
        help="motor armature (reflected rotor inertia, kg m^2), one value or one per joint, in model and plant",
    )
    c.add_argument(
        "--gamma",
        type=_nonnegative_numbers,
        help="adaptation rate γ of the adaptive laws, relative to each body's size (default 0.001)",
    )
    c.add_argument(
        "--switching",
        type=_nonnegative_numbers,
        metavar="K",
        help="switching term K sat(σ/φ) of the sliding laws on their own sliding variable: one K or one per joint "
        "(default off)",
    )
    c.add_argument(
        "--boundary",
        type=_numbers,
        metavar="PHI",
        help="boundary layer φ of the switching term: one value or one per joint (default 0.05)",
    )
    p.add_argument("--record-every", type=_whole, metavar="K", help="record every K-th RK4 step (default: ~5 ms apart)")
    p.add_argument("--record-dt", type=_positive, metavar="T", help="record a step every T seconds (rounded to steps)")
    p.add_argument("--max-steps", type=_whole, help=f"refuse runs of more RK4 steps than this (default {MAX_STEPS})")
    p.add_argument("--out", type=_out, default=Path("results"), help="output directory (default results/)")
    p.add_argument("--bench", action="store_true", help="time the controllers, an RK4 step and raw Pinocchio calls")
    p.add_argument(
        "--bench-batch",
        action="store_true",
        help="time the batched lock-step simulator on a 1000-run gain study of both paper laws against the naive loop",
    )
    p.add_argument(
        "--bench-scaling",
        action="store_true",
        help="time the controllers against nv: the paper's arm, ur5, panda (no fingers) and a 30-link chain",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write the figures")
    p.add_argument(
        "--t-range", type=_time_range, metavar="T0,T1", help="the figures' time panels over [T0, T1] s (default: all)"
    )
    p.add_argument("--show", action="store_true", help="also open the figures in a window (where a display exists)")
    p.add_argument(
        "--format", choices=("png", "pdf", "svg"), default="png", help="file format of the figures (default png)"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors and warnings")
    p.add_argument("--html", action="store_true", help="also write OUT/animation.html, a self-contained 3-D replay")
    p.add_argument(
        "--report",
        action="store_true",
        help="also write OUT/report.html: table, metrics, figures, 3-D replay, configuration, in one offline page",
    )
    p.add_argument("--view", action="store_true", help="replay the run live in meshcat (127.0.0.1) until Ctrl-C")
    p.add_argument("--speed", type=_positive, default=1.0, help="--view replay speed, 1 = real time (default 1)")
    p.add_argument(
        "--host",
        metavar="ADDRESS",
        help="--view listens on ADDRESS (e.g. 0.0.0.0: every interface) instead of 127.0.0.1 (this machine alone)",
    )
    p.add_argument("--view-loops", type=int, default=None, help=argparse.SUPPRESS)  # tests: stop after N replays
    return p


def _gain(values: tuple[float, ...] | None, name: str, n: int) -> float | tuple[float, ...] | None:
    if values is None:
        return None
    if len(values) not in (1, n):
        raise UsageError(f"--{name} has {len(values)} values for {n} joints; give one value or {n}")
    if any(x <= 0 for x in values):
        raise UsageError(f"--{name} must be positive, got {','.join(map(str, values))}")
    return values[0] if len(values) == 1 else values


def _switching(values: tuple[float, ...] | None, n: int) -> float | tuple[float, ...] | None:
    if values is None:
        return None
    if len(values) not in (1, n):
        raise UsageError(f"--switching has {len(values)} values for {n} joints; give one value or {n}")
    return values[0] if len(values) == 1 else values


def _configuration(
    values: tuple[float, ...] | None, name: str, robot: Robot, note: Callable[[str], None] | None = None
) -> tuple[float, ...] | None:
    if values is None:
        return None
    if len(values) != robot.nv:
        raise UsageError(
            f"--{name} has {len(values)} values for the {robot.nv} joint coordinates of {robot.name} "
            f"({', '.join(robot.joint_names)}); give {robot.nv}"
        )
    for warning in check_configuration(robot.model, values, f"--{name}"):
        (note or warn)(warning)
    return tuple(from_coordinates(robot.model, values).tolist())


def configure(
    args: argparse.Namespace,
    robot: Robot,
    base: Scenario | None = None,
    controllers: tuple[str, ...] = PAPER_CONTROLLERS,
    note: Callable[[str], None] | None = None,
) -> Scenario:
    """The scenario of a command line: ``base`` (default: the robot's) with the options given;
    its warnings go to ``note`` (default: a ``gvc-sim: warning:`` line on stderr).

    Without ``--dt`` (and without a recorded run) the step is the paper's 0.005 s, made smaller
    when the arm, the gains and the chosen controllers need it
    (:func:`gvc_pin.scenario.stable_dt`; never for the paper's arm and gains). A ``--dt`` beyond
    the closed loop's RK4 stability limit (:func:`gvc_pin.scenario.stability_limit`) is kept, with a
    warning naming the limit and what sets it."""
    n = robot.nv
    payload = getattr(args, "payload", None)
    record_every = args.record_every
    if args.record_dt is not None and record_every is None:
        record_every = -1  # resolved below, once dt is known
    scenario = (base or default_scenario(robot, controllers)).with_(
        start=_configuration(args.start, "start", robot, note),
        goal=_configuration(args.goal, "goal", robot, note),
        t_f=args.t_f,
        trajectory=args.trajectory,
        frame=args.frame,
        kd=_gain(args.kd, "kd", n),
        lam=_gain(args.lam, "lambda", n),
        dt=args.dt,
        duration=args.duration,
        ordering=args.ordering,
        sampled=args.sampled,
        gamma=None if args.gamma is None else (args.gamma[0] if len(args.gamma) == 1 else args.gamma),
        switching=_switching(args.switching, n),
        boundary=_gain(args.boundary, "boundary", n),
        payload=None if payload is None else payload[0],
        payload_frame=None if payload is None else payload[1],
        model_error=args.model_error,
        seed=args.seed,
        plant=None if args.plant is None else _plant_path(args.plant),
        friction=args.friction,
        torque_limit=None if args.torque_limit is None else _gain_or_word(args.torque_limit, "torque-limit", n),
        noise=args.noise,
        control_rate=args.control_rate,
        max_steps=args.max_steps,
        armature=_armature(args.armature, n),
    )
    if args.dt is None and base is None:
        scenario = scenario.with_(dt=stable_step(robot, scenario, controllers))
    elif args.dt is None and (args.kd is not None or args.lam is not None or args.controller is not None):
        # a recorded run with new gains or controllers: its step, shortened if they need it, never lengthened
        stable = stable_step(robot, scenario.with_(dt=Scenario.dt), controllers)
        scenario = scenario.with_(dt=min(scenario.dt, stable))
    elif args.dt is not None:
        limit, cause = step_limit(robot, scenario, controllers)
        if args.dt > limit:
            (note or warn)(
                f"--dt {args.dt:g} is beyond the RK4 stability limit of this closed loop: stable steps are below "
                f"{limit:.3g} s, set by {cause}; the run may diverge (lower --dt or the gains)"
            )
    if args.dt is not None and args.duration is None and args.dt > scenario.duration:
        raise UsageError(
            f"--dt {args.dt:g} is longer than the duration {scenario.duration:g} s; give --dt <= --duration"
        )
    if args.gamma is not None and not any("gamma" in controller_class(c).options for c in controllers):
        (note or warn)(
            f"--gamma sets the adaptation of the adaptive laws and none of {', '.join(controllers)} adapts; "
            "it has no effect (add --controller adaptive or leave --gamma out)"
        )
    if record_every == -1:
        record_every = max(1, round(args.record_dt / scenario.dt))
    if record_every is not None:
        scenario = scenario.with_(record_every=record_every)
    return scenario


def _armature(values: tuple[float, ...] | None, n: int) -> float | tuple[float, ...] | None:
    if values is None:
        return None
    if len(values) not in (1, n):
        raise UsageError(f"--armature has {len(values)} values for {n} joints; give one value or {n}")
    return values[0] if len(values) == 1 else values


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


def _plant_path(text: str) -> str:
    """The ``--plant`` file as an absolute path (so that ``--from`` finds it from anywhere), or a
    stock robot name as given."""
    path = Path(text)
    return str(path.resolve()) if path.exists() else text


def _gain_or_word(values, name: str, n: int):
    return values if isinstance(values, str) else _gain(values, name, n)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def warn(message: str) -> None:
    """A warning on stderr, one line."""
    print(f"gvc-sim: warning: {message}", file=sys.stderr)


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


def apply_scenario_file(args: argparse.Namespace, parser: argparse.ArgumentParser, given: set[str]) -> None:
    """Fill the options not ``given`` on the command line from ``args.scenario`` (a TOML table
    of CLI option names, e.g. ``kd = 9``, ``lambda = [12, 12, 12]``, ``start = "0,0.5,1"``)."""
    if args.scenario is None:
        return
    path = args.scenario
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    if path.exists() and not path.is_dir():
        try:
            check_input_file(path, "TOML file of options")  # not a device or a FIFO, not huge
        except ValueError as exc:
            raise UsageError(f"--scenario {exc}") from None
    try:
        table = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError(f"--scenario {path}: no such file; give a TOML file of options") from None
    except IsADirectoryError:
        raise UsageError(f"--scenario {path}: is a directory; give a TOML file of options") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--scenario {path}: not valid TOML ({exc}); fix the file") from None
    except (RecursionError, MemoryError) as exc:  # e.g. 100000 nested arrays
        raise UsageError(
            f"--scenario {path}: not readable ({type(exc).__name__}: nested too deep or too large); fix the file"
        ) from None
    skip = ("help", "scenario", "list_robots", "list_trajectories", "bench_scaling", "bench_batch", "view_loops")
    actions = {a.dest: a for a in parser._actions if a.dest not in skip}
    by_name = {next((s[2:] for s in a.option_strings if s.startswith("--")), a.dest): a for a in actions.values()}
    for key, value in table.items():
        action = by_name.get(key.replace("_", "-")) or by_name.get(key)
        if action is None:
            close = get_close_matches(key, list(by_name), n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UsageError(f"--scenario {path}: unknown option {key!r}; {hint}use the CLI option names")
        if action.dest in given:
            continue  # the command line wins
        if isinstance(value, dict):  # an inline table: trajectory = {kind = ..., ...}
            if action.dest != "trajectory":
                raise UsageError(f"--scenario {path}: {key} is a table; give a value (tables are for trajectory)")
            try:
                setattr(args, action.dest, trajectory_table(value, path.resolve().parent))
            except ValueError as exc:
                raise UsageError(f"--scenario {path}: trajectory: {exc}") from None
            continue
        if action.nargs == 0:  # a flag: --sampled, --no-plots, --quiet, ...
            if not isinstance(value, bool):
                raise UsageError(f"--scenario {path}: {key} must be true or false, got {value!r}")
            setattr(args, action.dest, value)
            continue
        text = ",".join(map(str, value)) if isinstance(value, list) else str(value)
        try:
            converted = action.type(text) if action.type else text
        except argparse.ArgumentTypeError as exc:
            raise UsageError(f"--scenario {path}: {key}: {exc}") from None
        if action.choices is not None and converted not in action.choices:
            raise UsageError(f"--scenario {path}: {key} = {value!r}; choose one of {', '.join(action.choices)}")
        setattr(args, action.dest, converted)


def list_robots() -> str:
    """The ``--list-robots`` table: name, joints (nv), URDF file and origin of each robot known
    by name, the ones shipped with gvc-pin first, then the stock robots of example-robot-data."""
    rows = [(r, "gvc-pin") for r in list_packaged_robots()] + [(r, "example-robot-data") for r in list_stock_robots()]
    width = max((len(r.name) for r, _ in rows), default=4)
    files = max((len(Path(r.urdf).name) for r, _ in rows), default=4)
    lines = [f"{'name':<{width}}  nv  {'urdf':<{files}}  from"]
    lines += [f"{r.name:<{width}}  {r.nv:>2}  {Path(r.urdf).name:<{files}}  {origin}" for r, origin in rows]
    return "\n".join(lines)


def summarize(results: dict[str, SimulationResult], scenario: Scenario, t_f: float | None = None) -> dict:
    """The numbers of the comparison table and of summary.json, by controller: ‖θ̃‖, ‖θ̃̇‖ and K
    at the report times (recorded rows nearest to them), the metrics of :mod:`gvc_pin.metrics`
    ("after t_f": ``t_f``, default the scenario's), and the controller's parameters."""
    t_f = scenario.t_f if t_f is None else t_f
    out = {}
    for name, r in results.items():
        times = [t for t in REPORT_TIMES if t <= r.t[-1] + 1e-9]
        if not times or times[-1] < r.t[-1] - 1e-9:
            times.append(float(r.t[-1]))  # always report the end of the run
        row = {
            "label": r.label,
            "at": {
                f"{t:g}": {
                    "e_norm": float(r.e_norm[r.index(t)]),
                    "ev_norm": float(r.ev_norm[r.index(t)]),
                    "kinetic_energy": float(r.kinetic_energy[r.index(t)]),
                }
                for t in times
            },
            "metrics": metrics(r, t_f),
            "max_abs_tau": np.abs(r.tau).max(axis=0).tolist(),
            "status": r.status,
            "params": dict(r.params),
            "wall_time_s": r.wall_time,
        }
        if r.yinv_norm is not None:
            row["min_yinv_norm"] = float(r.yinv_norm.min())
        out[name] = row
    return out


QUANTITIES = (("e_norm", "‖θ̃‖", "rad"), ("ev_norm", "‖θ̃̇‖", "rad/s"), ("kinetic_energy", "K", "J"))
METRIC_ROWS = tuple(
    (key, SYMBOLS[key], METRICS[key][0])
    for key in (
        "e_int",
        "e2_int",
        "e_rms_after_tf",
        "e_max_after_tf",
        "effort",
        "chattering",
        "saturated_fraction",
        "settling_time",
        "x_err_final",
        "x_err_max_after_tf",
        "x_err_rms",
    )
)
"""The second block of the table: metrics of :mod:`gvc_pin.metrics` shown when present."""


def _width(text: str) -> int:
    """Terminal columns of ``text`` (combining marks such as the tilde of θ̃ take none)."""
    return sum(0 if unicodedata.combining(c) else 1 for c in text)


def _pad(text: str, width: int, right: bool = False) -> str:
    fill = " " * max(0, width - _width(text))
    return fill + text if right else text + fill


ROUNDING = 1e-10
"""Values of one quantity closer than this times its scale in the run are equal as far as the
arithmetic can tell (the final error of an exact law is 1e-14 rad of a 0.4 rad error)."""


def best_of(vals: list[float | None], scale: float | None = None) -> float | None:
    """The smallest value when it is smaller than every other by more than rounding
    (:data:`ROUNDING` of ``scale``, by default the largest value), else ``None``: no best."""
    finite = sorted(v for v in vals if v is not None and np.isfinite(v))
    if len(finite) < 2:
        return None
    scale = max(abs(finite[0]), abs(finite[-1])) if scale is None else scale
    return finite[0] if finite[1] - finite[0] > ROUNDING * scale else None


def _cells(vals: list[float | None], fmt: str, scale: float | None = None) -> list[str]:
    """Cells of one row, ``*`` on the best (smallest) value when it is best by more than rounding
    and prints differently (:func:`best_of`)."""
    best = best_of(vals, scale)
    if best is not None and sum(format(v, fmt) == format(best, fmt) for v in vals if v is not None) > 1:
        best = None
    return ["—  " if v is None else format(v, fmt) + (" *" if v == best else "  ") for v in vals]


def format_table(summary: dict) -> str:
    """The comparison table: one column per controller, ``*`` on the smallest (best) value of
    each error, energy and metric row, and the ratio CL/GVC when the paper's two laws both ran."""
    names = list(summary)
    paired = all(p in summary for p in PAPER_CONTROLLERS)
    rows: list[tuple[str, str, list[str], str]] = []  # (t, quantity, cells, ratio)
    scales = {  # a quantity's scale: its largest value in the table
        key: max(abs(v) for n in names for at in summary[n]["at"].values() if np.isfinite(v := at.get(key, 0.0)))
        for key, _, _ in QUANTITIES
    }
    for t in summary[names[0]]["at"]:
        for i, (key, symbol, unit) in enumerate(QUANTITIES):
            vals = [summary[n]["at"].get(t, {}).get(key) for n in names]
            ratio = _ratio(summary, t, key) if paired else ""
            cells = _cells(vals, ".4e", scales[key])
            rows.append((_time(float(t)) if i == 0 else "", f"{symbol} [{unit}]", cells, ratio))
        rows.append(("", "", [], ""))
    for key, symbol, unit in METRIC_ROWS:
        vals = [summary[n].get("metrics", {}).get(key) for n in names]
        if all(v is None for v in vals):
            continue
        fmt = ".3f" if key in ("saturated_fraction", "settling_time") else ".4e"
        rows.append(("", f"{symbol} [{unit}]", _cells(vals, fmt), ""))
    rows.append(("", "", [], ""))
    nv = len(summary[names[0]]["max_abs_tau"])
    for k in range(nv):
        cells = [
            f"{summary[n]['max_abs_tau'][k]:.2f}  " if len(summary[n]["max_abs_tau"]) > k else "—  " for n in names
        ]
        rows.append(("peak" if k == 0 else "", f"|τ_{k + 1}| [N m]", cells, ""))
    if any("min_yinv_norm" in summary[n] for n in names):
        cells = [f"{summary[n]['min_yinv_norm']:.4f}  " if "min_yinv_norm" in summary[n] else "—  " for n in names]
        rows.append(("min", "‖Υ⁻¹‖₂ [-]", cells, ""))

    header = ("t [s]", "quantity", [summary[n].get("label", n) + "  " for n in names], "CL/GVC" if paired else "")
    w_t, w_q = 5, max(_width(r[1]) for r in [*rows, header])
    w_c = [max(_width(r[2][j]) for r in [*rows, header] if r[2]) for j in range(len(names))]

    def line(t: str, q: str, cells: list[str], ratio: str) -> str:
        parts = [_pad(t, w_t, right=True), _pad(q, w_q)]
        parts += [_pad(c, w, right=True) for c, w in zip(cells or [""] * len(names), w_c, strict=True)]
        if paired:
            parts.append(_pad(ratio, 6, right=True))
        return "  ".join(parts).rstrip()

    lines = [line(*header), line("-" * w_t, "-" * w_q, ["-" * w for w in w_c], "-" * 6 if paired else "")]
    lines += [line(*r) for r in rows]
    while lines[-1] == "":
        lines.pop()
    if len(names) > 1:
        lines.append("* the smallest (best) value" + ("; CL/GVC > 1: GVC smaller" if paired else ""))
    return "\n".join(lines)


def _time(t: float) -> str:
    return f"{t:.1f}" if round(t, 1) == t else f"{t:g}"


def _ratio(summary: dict, t: str, key: str) -> str:
    cl, gvc = (summary[p]["at"].get(t, {}).get(key) for p in PAPER_CONTROLLERS)
    return f"{cl / gvc:.2f}" if cl is not None and gvc else "—"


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


def _describe(robot: Robot, scenario: Scenario, steps: int, controllers: Sequence[str]) -> str:
    kd = _fmt(scenario.kd) if scenario.kd is not None else "each law's default (9; nqv 3 1/s)"
    gains = f"K_D = {kd}, Λ = {_fmt(scenario.lam)}"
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
        f"{scenario.describe_motion()}, start offset {_fmt(scenario.offset)} rad; {gains}\n"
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


def _fmt(value: float | tuple[float, ...]) -> str:
    return f"{value:g}" if isinstance(value, int | float) else "(" + ", ".join(f"{x:g}" for x in value) + ")"


def _written(paths: list[Path], out: Path, summary: Path) -> str:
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
    parser = build_parser()
    args = parser.parse_args(list(argv))
    return (args, *_prepare(args, parser, list(argv)))


def _prepare(args, parser, argv) -> tuple[Robot, Scenario, tuple[str, ...]]:
    apply_scenario_file(args, parser, _given(argv))
    if args.speed != 1.0 and not args.view:
        raise UsageError("--speed sets the replay speed of --view; add --view or leave --speed out")
    if args.host is not None and not args.view:
        raise UsageError("--host sets where --view listens; add --view or leave --host out")
    if args.host is not None and not args.host.strip():
        raise UsageError("--host is empty; give an address of this machine, e.g. 0.0.0.0 for every interface")
    if args.record_every is not None and args.record_dt is not None:
        raise UsageError("give --record-every or --record-dt, not both")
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
    lock = args.lock if args.lock is not None or record is None else record.lock
    robot = load_robot(args.robot or record.robot_path(), lock=lock or ())
    if record is not None:
        for warning in record.warnings(check_robot=args.robot is None):
            warn(warning)
    if record is not None and len(record.scenario.start) != robot.nq:
        raise UsageError(
            f"{record.path} is a run of a robot with {len(record.scenario.start)} coordinates and {robot.source} "
            f"has {robot.nq}; leave out ROBOT to use the run's own robot"
        )
    if record is not None:
        recorded_lengths(record.scenario, robot.nv, args, str(record.path))
    if args.controller is not None:
        chosen = args.controller
    else:
        chosen = PAPER_CONTROLLERS if record is None else record.controllers
    if record is not None:  # the recorded start and goal meet the same checks as --start/--goal
        for key, given in (("start", args.start), ("goal", args.goal)):
            if given is None:
                q = np.asarray(getattr(record.scenario, key), dtype=float)
                for warning in check_configuration(robot.model, q, f"the recorded {key} of {record.path}"):
                    warn(warning)
    scenario = configure(args, robot, None if record is None else record.scenario, chosen)
    robot = scenario.on(robot)  # the armature, in the model the controllers and the plant start from
    scenario.conditions(robot.model)  # every condition checked before the run
    motion = scenario.make_trajectory(robot.model)  # and the motion, and its frame
    if scenario.trajectory is not None:
        keys = getattr(trajectory_class(scenario.trajectory["kind"]), "keys", ())
        for option, key in (("--goal", "goal"), ("--t-f", "t_f")):
            if getattr(args, key) is not None and key not in keys:
                warn(f"{option} is not a key of a {scenario.trajectory['kind']} motion; it is not used")
    try:
        task_frame(robot.model, scenario.frame, motion)
    except ValueError as exc:
        raise UsageError(f"--frame: {exc}") from None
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
    return robot, scenario, tuple(chosen)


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
        robot, scenario, chosen = _prepare(args, parser, argv)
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
            print(_describe(robot, scenario, steps, chosen), flush=True)
            if steps * len(chosen) > 50_000:
                seconds = estimate_seconds(robot, scenario, chosen)
                if seconds > 120:
                    print(f"this run will take about {seconds / 60:.0f} min (lengthen --dt or shorten --duration)")
        bar = Progress(scenario.duration, chosen, disable=True if args.quiet else None)
        with np.errstate(all="ignore"):  # a blow-up is reported by SimulationDiverged
            results = run(robot, scenario, chosen, progress=bar)
        summary = summarize(results, scenario, scenario.motion_end(robot.model))
        written = write_outputs(args, argv, robot, scenario, results, summary, bar)
    except (ValueError, SimulationDiverged) as exc:  # RobotError and UsageError are ValueErrors
        if bar is not None:
            bar.close()
        message = str(exc) if isinstance(exc, UsageError | RobotError | SimulationDiverged) else as_options(str(exc))
        print(f"gvc-sim: error: {message}", file=sys.stderr)
        return 2
    except OSError as exc:
        if bar is not None:
            bar.close()
        print(
            f"gvc-sim: error: cannot write to {args.out} ({exc.strerror or exc}); choose another --out", file=sys.stderr
        )
        return 2
    except (RuntimeError, MemoryError) as exc:  # e.g. a figure that cannot be drawn
        if bar is not None:
            bar.close()
        what = _first_line(exc)
        print(
            f"gvc-sim: error: the run's files were not written ({what}); the earlier ones in {args.out} are unchanged",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print("gvc-sim: interrupted", file=sys.stderr)
        return 130
    finally:
        from .figure_workers import discard

        discard()  # the figure process of a run that stopped before its figures
    bar.close()
    if not args.quiet:
        print()
        print(format_table(summary))
        print()
        print(_written(written, args.out, args.out / "summary.json"))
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
        header=_describe(robot, scenario, steps, list(summary)),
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
