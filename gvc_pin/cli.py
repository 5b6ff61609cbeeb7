"""``gvc-sim ROBOT``: run, compare and report the classical and GVC sliding-mode controllers."""

from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
import time
import unicodedata
from collections.abc import Sequence
from difflib import get_close_matches
from pathlib import Path

import numpy as np

from .gvc import ORDERINGS
from .results import read_summary, write_results
from .robot import Robot, check_configuration, check_input_file, list_stock_robots, load_robot
from .scenario import CONTROLLERS, Scenario, default_scenario, from_coordinates, run, stable_dt
from .simulate import SimulationDiverged, SimulationResult

REPORT_TIMES = (0.5, 1.0, 1.5, 2.0, 3.0)


class UsageError(ValueError):
    """A bad option: one line naming the option and the fix."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # "--goal -2.8,1.0": a comma list starting with a minus sign is a value, not an option
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+-]*(,[-+]?[\d.eE+-]*)*$")

    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        self.exit(2, f"{self.prog}: error: {message}; see {self.prog} --help\n")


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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="gvc-sim",
        description="Track a quintic joint trajectory with the classical (eq. 8) and GVC (eqs. 9-10) "
        "sliding-mode controllers and compare them. Defaults reproduce Section 4 of the paper.",
    )
    p.add_argument(
        "robot",
        nargs="?",
        type=_robot,
        help="URDF file of a fixed-base arm (e.g. robots/yasukawa.urdf) or a stock robot name (e.g. ur5, panda); "
        "optional with --from",
    )
    p.add_argument("--list-robots", action="store_true", help="list the stock fixed-base robots that load, and exit")
    p.add_argument(
        "--scenario", type=Path, metavar="FILE.toml", help="TOML file of options by their CLI names (CLI wins)"
    )
    p.add_argument("--lock", type=_names, metavar="JOINT[,JOINT...]", help="freeze these joints (e.g. a gripper)")
    p.add_argument("--start", type=_numbers, help="start coordinates, one per joint velocity (rad, m for prismatic)")
    p.add_argument("--goal", type=_numbers, help="goal coordinates, one per joint velocity (rad, m for prismatic)")
    p.add_argument(
        "--from",
        dest="from_",
        metavar="SUMMARY",
        type=Path,
        help="repeat the run recorded in DIR/summary.json; options given here override the file's",
    )
    p.add_argument("--controller", choices=(*CONTROLLERS, "both"), help="which controller(s) to run (default both)")
    p.add_argument("--kd", type=_numbers, help="K_D diagonal: one value or one per joint (default 9)")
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
    p.add_argument("--out", type=_out, default=Path("results"), help="output directory (default results/)")
    p.add_argument("--bench", action="store_true", help="time the controllers, an RK4 step and raw Pinocchio calls")
    p.add_argument(
        "--bench-scaling",
        action="store_true",
        help="time the controllers against nv: the paper's arm, ur5, panda (no fingers) and a 30-link chain",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write figure2-4")
    p.add_argument(
        "--format", choices=("png", "pdf", "svg"), default="png", help="file format of the figures (default png)"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors and warnings")
    p.add_argument("--html", action="store_true", help="also write OUT/animation.html, a self-contained 3-D replay")
    p.add_argument("--view", action="store_true", help="replay the run live in meshcat (127.0.0.1) until Ctrl-C")
    p.add_argument("--speed", type=_positive, default=1.0, help="--view replay speed, 1 = real time (default 1)")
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


def _configuration(values: tuple[float, ...] | None, name: str, robot: Robot) -> tuple[float, ...] | None:
    if values is None:
        return None
    if len(values) != robot.nv:
        raise UsageError(
            f"--{name} has {len(values)} values for the {robot.nv} joint coordinates of {robot.name} "
            f"({', '.join(robot.joint_names)}); give {robot.nv}"
        )
    for warning in check_configuration(robot.model, values, f"--{name}"):
        print(f"gvc-sim: warning: {warning}", file=sys.stderr)
    return tuple(from_coordinates(robot.model, values).tolist())


def configure(args: argparse.Namespace, robot: Robot, base: Scenario | None = None) -> Scenario:
    """The scenario of a command line: ``base`` (default: the robot's) with the options given.

    Without ``--dt`` (and without a recorded run) the step is the paper's 0.005 s, made smaller
    when the arm and the gains need it (:func:`gvc_pin.scenario.stable_dt`; never for the
    paper's arm and gains)."""
    n = robot.nv
    scenario = (base or default_scenario(robot)).with_(
        start=_configuration(args.start, "start", robot),
        goal=_configuration(args.goal, "goal", robot),
        kd=_gain(args.kd, "kd", n),
        lam=_gain(args.lam, "lambda", n),
        dt=args.dt,
        duration=args.duration,
        ordering=args.ordering,
        sampled=args.sampled,
    )
    if args.dt is None and (base is None or args.kd is not None):
        scenario = scenario.with_(dt=stable_dt(robot.model, (scenario.start, scenario.goal), scenario.kd))
    return scenario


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
    skip = ("help", "scenario", "list_robots", "bench_scaling", "view_loops")  # not run settings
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
    """The ``--list-robots`` table: name, joints (nv) and URDF file of each stock robot."""
    rows = list_stock_robots()
    width = max((len(r.name) for r in rows), default=4)
    lines = [f"{'name':<{width}}  nv  urdf"]
    lines += [f"{r.name:<{width}}  {r.nv:>2}  {Path(r.urdf).name}" for r in rows]
    return "\n".join(lines)


def summarize(results: dict[str, SimulationResult], scenario: Scenario) -> dict:
    """The numbers of the comparison table, by controller."""
    out = {}
    for name, r in results.items():
        times = [t for t in REPORT_TIMES if t <= r.t[-1] + 1e-9]
        if not times or times[-1] < r.t[-1] - 1e-9:
            times.append(float(r.t[-1]))  # always report the end of the run
        row = {
            "at": {
                f"{t:g}": {
                    "e_norm": float(r.e_norm[r.index(t)]),
                    "ev_norm": float(r.ev_norm[r.index(t)]),
                    "kinetic_energy": float(r.kinetic_energy[r.index(t)]),
                }
                for t in times
            },
            "max_abs_tau": np.abs(r.tau).max(axis=0).tolist(),
            "wall_time_s": r.wall_time,
        }
        if r.yinv_norm is not None:
            row["min_yinv_norm"] = float(r.yinv_norm.min())
        out[name] = row
    return out


LABELS = {"classical": "CL (eq. 8)", "gvc": "GVC (eq. 10)"}
QUANTITIES = (("e_norm", "‖θ̃‖", "rad"), ("ev_norm", "‖θ̃̇‖", "rad/s"), ("kinetic_energy", "K", "J"))


def _width(text: str) -> int:
    """Terminal columns of ``text`` (combining marks such as the tilde of θ̃ take none)."""
    return sum(0 if unicodedata.combining(c) else 1 for c in text)


def _pad(text: str, width: int, right: bool = False) -> str:
    fill = " " * max(0, width - _width(text))
    return fill + text if right else text + fill


def format_table(summary: dict) -> str:
    """The comparison table: one column per controller, ``*`` on the smaller (better) value of
    each error and energy row, and the ratio CL/GVC when both ran."""
    names = list(summary)
    both = set(names) == set(CONTROLLERS)
    rows: list[tuple[str, str, list[str], str]] = []  # (t, quantity, cells, ratio)
    for t in summary[names[0]]["at"]:
        for i, (key, symbol, unit) in enumerate(QUANTITIES):
            vals = [summary[n]["at"][t][key] for n in names]
            best = int(np.argmin(vals)) if len(vals) > 1 and len(set(vals)) > 1 else -1
            cells = [f"{v:.4e}" + (" *" if j == best else "  ") for j, v in enumerate(vals)]
            ratio = _ratio(summary, t, key) if both else ""
            rows.append((_time(float(t)) if i == 0 else "", f"{symbol} [{unit}]", cells, ratio))
        rows.append(("", "", [], ""))
    nv = len(summary[names[0]]["max_abs_tau"])
    for k in range(nv):
        cells = [f"{summary[n]['max_abs_tau'][k]:.2f}  " for n in names]
        rows.append(("peak" if k == 0 else "", f"|τ_{k + 1}| [N m]", cells, ""))
    if any("min_yinv_norm" in summary[n] for n in names):
        cells = [f"{summary[n]['min_yinv_norm']:.4f}  " if "min_yinv_norm" in summary[n] else "—  " for n in names]
        rows.append(("min", "‖Υ⁻¹‖₂ [-]", cells, ""))

    header = ("t [s]", "quantity", [LABELS.get(n, n) + "  " for n in names], "CL/GVC" if both else "")
    w_t, w_q = 5, max(_width(r[1]) for r in [*rows, header])
    w_c = [max(_width(r[2][j]) for r in [*rows, header] if r[2]) for j in range(len(names))]

    def line(t: str, q: str, cells: list[str], ratio: str) -> str:
        parts = [_pad(t, w_t, right=True), _pad(q, w_q)]
        parts += [_pad(c, w, right=True) for c, w in zip(cells or [""] * len(names), w_c, strict=True)]
        if both:
            parts.append(_pad(ratio, 6, right=True))
        return "  ".join(parts).rstrip()

    lines = [line(*header), line("-" * w_t, "-" * w_q, ["-" * w for w in w_c], "-" * 6 if both else "")]
    lines += [line(*r) for r in rows]
    if len(names) > 1:
        lines.append("* the smaller (better) value" + ("; CL/GVC > 1: GVC smaller" if both else ""))
    return "\n".join(lines)


def _time(t: float) -> str:
    return f"{t:.1f}" if round(t, 1) == t else f"{t:g}"


def _ratio(summary: dict, t: str, key: str) -> str:
    cl, gvc = summary["classical"]["at"][t][key], summary["gvc"]["at"][t][key]
    return f"{cl / gvc:.2f}" if gvc > 0 else "—"


class ProgressBar:
    """A one-line progress bar on an interactive terminal for runs that take more than about a
    second; nothing at all on a pipe or a file. ``bar(name)`` is the per-controller callback
    factory :func:`gvc_pin.scenario.run` takes; :meth:`close` erases the line."""

    def __init__(
        self, duration: float, controllers: Sequence[str], stream=None, min_total: float = 1.0, first: float = 0.2
    ):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.duration, self.controllers = duration, list(controllers)
        self.min_total = min_total
        self.start = time.perf_counter()
        self._next = self.start + first  # first look after ``first`` s, then redraw every 0.1 s
        self.drawn = False

    def __call__(self, name: str):
        offset = self.controllers.index(name) * self.duration
        total = self.duration * len(self.controllers)

        def update(t: float) -> None:
            now = time.perf_counter()
            if not self.enabled or now < self._next:
                return
            self._next = now + 0.1
            done = (offset + t) / total
            elapsed = now - self.start
            if not self.drawn and (done <= 0 or elapsed / done < self.min_total):
                return  # the whole run will be quick: no bar
            filled = int(30 * done)
            eta = elapsed / done - elapsed if done > 0 else 0.0
            self.stream.write(
                f"\r{name:>9} [{'#' * filled}{'.' * (30 - filled)}] {100 * done:3.0f}%  "
                f"t = {t:5.2f}/{self.duration:g} s  eta {eta:4.1f} s "
            )
            self.stream.flush()
            self.drawn = True

        return update

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\r" + " " * 78 + "\r")
            self.stream.flush()
            self.drawn = False


def _describe(robot: Robot, scenario: Scenario, steps: int) -> str:
    gains = f"K_D = {_fmt(scenario.kd)}, Λ = {_fmt(scenario.lam)}"
    mode = "torque held over each step" if scenario.sampled else "controller at every RK4 stage"
    return (
        f"{robot.name} ({_origin(robot)}): {robot.nv} joints; quintic in t_f = {scenario.t_f:g} s, start offset "
        f"{_fmt(scenario.offset)} rad; {gains}\nRK4, {steps} steps of {scenario.dt:g} s ({mode}), "
        f"GVC ordering {scenario.ordering}"
    )


def _origin(robot: Robot) -> str:
    return "example-robot-data" if robot.source == robot.name else robot.source


def _fmt(value: float | tuple[float, ...]) -> str:
    return f"{value:g}" if isinstance(value, int | float) else "(" + ", ".join(f"{x:g}" for x in value) + ")"


def _written(paths: list[Path], out: Path, summary: Path) -> str:
    lines = [f"wrote {out}/"]
    for p in paths:
        what = {
            ".csv": "every quantity at every step",
            ".json": "configuration and numbers",
            ".html": "3-D replay of both controllers, opens offline in any browser",
        }.get(p.suffix, "the paper's " + p.stem.replace("figure", "Figure ") if p.stem.startswith("figure") else "")
        lines.append(f"  {_pad(p.name, 14)} {what}")
    lines.append(f"repeat with: gvc-sim --from {shlex.quote(str(summary))}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list_robots:
        print(list_robots())
        return 0
    if args.bench_scaling:
        from .bench import bench_scaling

        paper_arm = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"
        print(bench_scaling(str(paper_arm) if paper_arm.is_file() else None))
        return 0
    bar = None
    try:
        apply_scenario_file(args, parser, _given(argv))
        if args.speed != 1.0 and not args.view:
            raise UsageError("--speed sets the replay speed of --view; add --view or leave --speed out")
        record = None if args.from_ is None else read_summary(args.from_)
        if args.robot is None and record is None:
            raise UsageError(
                "give a ROBOT (a URDF file, e.g. robots/yasukawa.urdf, or a stock robot name, see "
                "gvc-sim --list-robots) or --from DIR/summary.json"
            )
        lock = args.lock if args.lock is not None or record is None else record.lock
        robot = load_robot(args.robot or record.robot_path(), lock=lock or ())
        if record is not None:
            for warning in record.warnings(check_robot=args.robot is None):
                print(f"gvc-sim: warning: {warning}", file=sys.stderr)
        if record is not None and len(record.scenario.start) != robot.nq:
            raise UsageError(
                f"{record.path} is a run of a robot with {len(record.scenario.start)} coordinates and {robot.source} "
                f"has {robot.nq}; leave out ROBOT to use the run's own robot"
            )
        scenario = configure(args, robot, None if record is None else record.scenario)
        if args.bench:
            from .bench import bench, format_bench

            print(format_bench(robot, bench(robot, scenario)))
            return 0
        if args.controller is not None:
            chosen = CONTROLLERS if args.controller == "both" else (args.controller,)
        else:
            chosen = CONTROLLERS if record is None else record.controllers
        bar = None if args.quiet else ProgressBar(scenario.duration, chosen)
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by SimulationDiverged
            results = run(robot, scenario, chosen, progress=bar)
    except (ValueError, SimulationDiverged) as exc:  # RobotError and UsageError are ValueErrors
        if bar is not None:
            bar.close()
        print(f"gvc-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print("gvc-sim: interrupted", file=sys.stderr)
        return 130
    if bar is not None:
        bar.close()
    summary = summarize(results, scenario)
    try:
        written = write_results(args.out, robot, scenario, results, summary, command=shlex.join(["gvc-sim", *argv]))
        if not args.no_plots:
            from .plots import save_figures  # matplotlib is imported only when figures are made

            written += save_figures(results, args.out, args.format, t_f=scenario.t_f, label=robot.name)
        if args.html:
            from .view import write_html

            written.append(write_html(robot, results, args.out / "animation.html"))
    except OSError as exc:
        print(
            f"gvc-sim: error: cannot write to {args.out} ({exc.strerror or exc}); choose another --out", file=sys.stderr
        )
        return 2
    for warning in robot.warnings:  # after a run that worked: a failure gets its one line alone
        print(f"gvc-sim: warning: {warning}", file=sys.stderr)
    if not args.quiet:
        print(_describe(robot, scenario, len(results[chosen[0]].t) - 1))
        print()
        print(format_table(summary))
        print()
        print(_written(written, args.out, next(p for p in written if p.suffix == ".json")))
    if args.view:
        from .view import serve

        sys.stdout.flush()
        serve(robot, results, speed=args.speed, loops=args.view_loops)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
