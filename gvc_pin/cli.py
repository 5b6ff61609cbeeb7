"""``gvc-sim ROBOT``: run, compare and report the classical and GVC sliding-mode controllers."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .gvc import ORDERINGS
from .robot import Robot, RobotError, load_robot
from .scenario import CONTROLLERS, Scenario, default_scenario, run
from .simulate import SimulationDiverged, SimulationResult

REPORT_TIMES = (0.5, 1.0, 1.5, 2.0, 3.0)


class UsageError(ValueError):
    """A bad option: one line naming the option and the fix."""


class _Parser(argparse.ArgumentParser):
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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="gvc-sim",
        description="Track a quintic joint trajectory with the classical (eq. 8) and GVC (eqs. 9-10) "
        "sliding-mode controllers and compare them. Defaults reproduce Section 4 of the paper.",
    )
    p.add_argument("robot", help="URDF file of a fixed-base arm, e.g. robots/yasukawa.urdf")
    p.add_argument(
        "--controller", choices=(*CONTROLLERS, "both"), default="both", help="which controller(s) to run (default both)"
    )
    p.add_argument("--kd", type=_numbers, help="K_D diagonal: one value or one per joint (default 9)")
    p.add_argument("--lambda", dest="lam", type=_numbers, help="Λ diagonal: one value or one per joint (default 12)")
    p.add_argument("--dt", type=_positive, help="RK4 step in s (default 0.005)")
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
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default results/)")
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


def configure(args: argparse.Namespace, robot: Robot) -> Scenario:
    """The scenario of a command line: the robot's default with the options given."""
    n = robot.nv
    return default_scenario(robot).with_(
        kd=_gain(args.kd, "kd", n),
        lam=_gain(args.lam, "lambda", n),
        dt=args.dt,
        duration=args.duration,
        ordering=args.ordering,
        sampled=args.sampled,
    )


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
    args = build_parser().parse_args(argv)
    try:
        robot = load_robot(args.robot)
        scenario = configure(args, robot)
        chosen = CONTROLLERS if args.controller == "both" else (args.controller,)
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
    if args.html:
        from .view import write_html

        written.append(write_html(robot, results, args.out / "animation.html"))
    print(f"{robot.name}: {robot.nv} joints, {len(results[chosen[0]].t) - 1} RK4 steps of {scenario.dt} s")
    print(format_table(summary))
    print("wrote " + ", ".join(str(p) for p in written))
    if args.view:
        from .view import serve

        sys.stdout.flush()
        serve(robot, results, speed=args.speed, loops=args.view_loops)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
