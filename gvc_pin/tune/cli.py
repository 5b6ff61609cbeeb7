"""``gvc-tune TUNE.toml``: each controller tuned on its own under the same constraints, budget
and seed; best scenarios, Pareto fronts, the tuned controllers' comparison and figures."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..args import OneLineParser, whole_number
from ..study.execute import default_workers
from ..study.runner import prepare
from ..study.spec import StudyError
from .evaluate import WorkerLost
from .spec import Tune, TuneError, read


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="gvc-tune",
        description="Tune each controller of a TOML file ([base] scenario, [tune] controllers, trials, seed, "
        "objective(s), constraints, [tune.space], optional [tune.robust]) with Optuna, each under the same "
        "constraints, budget and seed; write DIR/trials.csv, best/CONTROLLER.toml, pareto.csv, the tuned "
        "controllers' comparison and figures. Rerun the same command to continue an interrupted tuning.",
    )
    p.add_argument("tune", type=Path, metavar="TUNE.toml", help="the tuning file (see docs/tuning.md)")
    p.add_argument("--out", type=Path, help="the tuning's directory (default results/TUNE, the file's stem)")
    p.add_argument("--workers", type=whole_number(1), help="local worker processes (default: all cores)")
    p.add_argument("--dask", metavar="ADDRESS", help="evaluate on the Dask scheduler at ADDRESS (tcp://HOST:PORT)")
    p.add_argument("--restart", action="store_true", help="discard what DIR holds and start over")
    p.add_argument("--no-plots", action="store_true", help="do not write figures")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png", help="figure format (default png)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors and warnings")
    return p


def nv_of(options: dict) -> int:
    """The joint count of the base scenario (its robot loaded and every option checked)."""
    try:
        robot, _, _ = prepare(dict(options))
    except ValueError as exc:
        raise TuneError(f"[base]: {exc}") from None
    return robot.nv


def check(tune: Tune) -> None:
    """Every controller's runs at the corners of the space (all lows, all highs) under every
    draw, configured as gvc-sim would (nothing simulated): a bad value is one line naming it."""
    for name in tune.controllers:
        space = tune.space_of(name)
        for corner in ({p.name: p.low for p in space}, {p.name: p.high for p in space}):
            for draw in tune.draws:
                options = tune.options(corner, draw, name)
                try:
                    prepare(options)
                except ValueError as exc:
                    where = ", ".join(f"{k} = {v:g}" for k, v in corner.items())
                    raise TuneError(f"{tune.path}: controller {name} at {where}: {exc}") from None


class Bar:
    """Trials done out of all (every controller's), a tqdm bar on a terminal, nothing otherwise."""

    def __init__(self, quiet: bool):
        self.bar, self.quiet = None, quiet

    def __call__(self, done: int, total: int) -> None:
        if self.quiet or not sys.stderr.isatty():
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="trial", file=sys.stderr, dynamic_ncols=True)
        else:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    out = args.out or Path("results") / args.tune.stem

    def say(text: str) -> None:
        if not args.quiet:
            print(f"gvc-tune: {text}", file=sys.stderr, flush=True)

    bar = Bar(args.quiet)
    try:
        if args.dask is not None and args.workers is not None:
            raise TuneError("--workers sets local processes and --dask a cluster; give one of them")
        tune = read(args.tune, nv_of)
        check(tune)
        nv = nv_of(tune.base)
        from .search import run

        workers = args.workers or default_workers()
        outcome = run(tune, nv, out, workers, args.dask, args.restart, progress=bar, log=say)
    except StudyError as exc:  # TuneError too
        bar.close()
        print(f"gvc-tune: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        bar.close()
        print(f"gvc-tune: error: {exc}; check --out and the tuning file", file=sys.stderr)
        return 2
    except WorkerLost as exc:
        bar.close()
        print(f"gvc-tune: error: {exc}; rerun the same command to continue", file=sys.stderr)
        return 1
    bar.close()
    if outcome.interrupted:
        print(
            f"gvc-tune: interrupted; {outcome.computed} trials written, rerun the same command to continue",
            file=sys.stderr,
        )
        return 130
    return report(tune, out, outcome.rows, args)


def report(tune: Tune, out: Path, rows, args) -> int:
    """Write the tables, best scenarios, comparison and figures; print the summary."""
    from .outputs import best, comparison, tidy, write_best, write_tables

    df = tidy(rows, tune)
    written = write_tables(out, df, tune)
    winners = best(df, tune)
    written += write_best(out, tune, winners)
    text, paths = comparison(out, tune, winners, args.format, plots=not args.no_plots)
    written += paths
    if not args.no_plots:
        from .figures import save_tune_figures

        written += save_tune_figures(df, tune, out, args.format)
    if args.quiet:
        return 0
    for name in tune.controllers:
        mine = df[df["controller"] == name]
        feasible = int(mine["feasible"].sum())
        if name in winners:
            row = winners[name]
            values = ", ".join(f"{m} = {float(row[m]):.6g}" for m in tune.objectives)
            gains = ", ".join(f"{p.name} = {float(row[p.name]):.4g}" for p in tune.space_of(name))
            print(
                f"{name}: {len(mine)} trials, {feasible} feasible; best trial {int(row['trial'])}: {values} ({gains})"
            )
        else:
            print(f"{name}: {len(mine)} trials, none feasible")
    if text:
        print()
        print(text)
        print()
    print(f"wrote {out}/")
    for p in written:
        print(f"  {p.relative_to(out)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
