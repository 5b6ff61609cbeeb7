"""``gvc-sim ROBOT``: run, compare and report the classical and GVC sliding-mode controllers."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from difflib import get_close_matches
from pathlib import Path

import numpy as np

from .gvc import ORDERINGS
from .robot import Robot, RobotError, list_stock_robots, load_robot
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


def _names(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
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
        help="URDF file of a fixed-base arm (e.g. robots/yasukawa.urdf) or a stock robot name (e.g. ur5, panda)",
    )
    p.add_argument("--list-robots", action="store_true", help="list the stock fixed-base robots that load, and exit")
    p.add_argument(
        "--scenario", type=Path, metavar="FILE.toml", help="TOML file of options by their CLI names (CLI wins)"
    )
    p.add_argument("--lock", type=_names, metavar="JOINT[,JOINT...]", help="freeze these joints (e.g. a gripper)")
    p.add_argument("--start", type=_numbers, help="start coordinates, one per joint velocity (rad, m for prismatic)")
    p.add_argument("--goal", type=_numbers, help="goal coordinates, one per joint velocity (rad, m for prismatic)")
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
        action="store_true",
        default=None,
        help="hold the torque over each RK4 step (default: controller at every stage)",
    )
    p.add_argument("--out", type=Path, help="output directory (default results/)")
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
    return tuple(from_coordinates(robot.model, values).tolist())


def configure(args: argparse.Namespace, robot: Robot) -> Scenario:
    """The scenario of a command line: the robot's default with the options given.

    Without ``--dt`` the step is the paper's 0.005 s, made smaller when the arm and the gains
    need it (:func:`gvc_pin.scenario.stable_dt`; never for the paper's arm and gains)."""
    n = robot.nv
    base = default_scenario(robot)
    scenario = base.with_(
        start=_configuration(args.start, "start", robot),
        goal=_configuration(args.goal, "goal", robot),
        kd=_gain(args.kd, "kd", n),
        lam=_gain(args.lam, "lambda", n),
        dt=args.dt,
        duration=args.duration,
        ordering=args.ordering,
        sampled=args.sampled,
    )
    if args.dt is None:
        scenario = scenario.with_(dt=stable_dt(robot.model, (scenario.start, scenario.goal), scenario.kd))
    return scenario


def apply_scenario_file(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Fill the options not given on the command line from ``args.scenario`` (a TOML table of
    CLI option names, e.g. ``kd = 9``, ``lambda = [12, 12, 12]``, ``start = "0,0.5,1"``)."""
    if args.scenario is None:
        return
    path = args.scenario
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        table = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError(f"--scenario {path}: no such file; give a TOML file of options") from None
    except IsADirectoryError:
        raise UsageError(f"--scenario {path}: is a directory; give a TOML file of options") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--scenario {path}: not valid TOML ({exc}); fix the file") from None
    actions = {a.dest: a for a in parser._actions if a.dest not in ("help", "scenario", "list_robots")}
    by_name = {a.option_strings[0][2:] if a.option_strings else a.dest: a for a in actions.values()}
    for key, value in table.items():
        action = by_name.get(key.replace("_", "-")) or by_name.get(key)
        if action is None:
            close = get_close_matches(key, list(by_name), n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise UsageError(f"--scenario {path}: unknown option {key!r}; {hint}use the CLI option names")
        if getattr(args, action.dest) is not None:
            continue  # the command line wins
        if isinstance(action, argparse._StoreTrueAction):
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
    width = max(len(r.name) for r in rows)
    lines = [f"{'name':<{width}}  nv  urdf"]
    lines += [f"{r.name:<{width}}  {r.nv:>2}  {Path(r.urdf).name}" for r in rows]
    return "\n".join(lines)


def summarize(results: dict[str, SimulationResult], scenario: Scenario) -> dict:
    """The numbers of the comparison table, by controller."""
    out = {}
    for name, r in results.items():
        times = [t for t in REPORT_TIMES if t <= r.t[-1] + 1e-9]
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


def format_table(summary: dict) -> str:
    names = list(summary)
    lines = []
    header = f"{'t [s]':>6} {'quantity':<18}" + "".join(f"{n:>16}" for n in names)
    lines.append(header)
    lines.append("-" * len(header))
    times = list(summary[names[0]]["at"])
    for t in times:
        for key, label in (("e_norm", "‖θ̃‖ [rad]"), ("ev_norm", "‖θ̃̇‖ [rad/s]"), ("kinetic_energy", "K [J]")):
            vals = [summary[n]["at"][t][key] for n in names]
            best = int(np.argmin(vals)) if len(vals) > 1 else -1
            cells = "".join(f"{v:>15.4e}{'*' if i == best else ' '}" for i, v in enumerate(vals))
            lines.append(f"{t:>6} {label:<18}{cells}")
    nv = len(summary[names[0]]["max_abs_tau"])
    for k in range(nv):
        cells = "".join(f"{summary[n]['max_abs_tau'][k]:>15.2f} " for n in names)
        lines.append(f"{'':>6} {f'max|τ_{k + 1}| [N m]':<18}{cells}")
    for n in names:
        if "min_yinv_norm" in summary[n]:
            lines.append(
                f"{'':>6} {'min ‖Υ⁻¹‖₂':<18}"
                + "".join(f"{summary[m].get('min_yinv_norm', float('nan')):>15.4f} " for m in names)
            )
            break
    lines.append("(* the smaller value)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list_robots:
        print(list_robots())
        return 0
    try:
        apply_scenario_file(args, parser)
        if args.robot is None:
            raise UsageError("give a ROBOT: a URDF file or a stock robot name (gvc-sim --list-robots)")
        args.controller = args.controller or "both"
        args.out = args.out or Path("results")
        robot = load_robot(args.robot, lock=args.lock or ())
        for warning in robot.warnings:
            print(f"gvc-sim: warning: {warning}", file=sys.stderr)
        scenario = configure(args, robot)
        chosen = CONTROLLERS if args.controller == "both" else (args.controller,)
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by SimulationDiverged
            results = run(robot, scenario, chosen)
    except (RobotError, UsageError, ValueError, SimulationDiverged) as exc:
        print(f"gvc-sim: error: {exc}", file=sys.stderr)
        return 2
    summary = summarize(results, scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    written = [r.to_csv(args.out / f"{name}.csv") for name, r in results.items()]
    doc = {"robot": robot.source, "scenario": scenario.as_dict(), "controllers": list(results), "results": summary}
    summary_path = args.out / "summary.json"
    summary_path.write_text(json.dumps(doc, indent=2))
    written.append(summary_path)
    print(f"{robot.name}: {robot.nv} joints, {len(results[chosen[0]].t) - 1} RK4 steps of {scenario.dt} s")
    print(format_table(summary))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
