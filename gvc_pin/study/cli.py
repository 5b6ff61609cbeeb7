"""``gvc-study STUDY.toml``: many gvc-sim runs, one table of metrics, figures of the study."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from ..args import OneLineParser, whole_number
from ..version import __version__
from .execute import CONNECT_TIMEOUT, SURVEY, check, default_workers, estimate, execute, resolution, survey
from .spec import MAX_RUNS, StudyError, bounded, read


def _pair(text: str) -> tuple[str, str]:
    names = tuple(x.strip() for x in text.split(","))
    if len(names) != 2 or not all(names):
        raise argparse.ArgumentTypeError(f"{text!r}: give two controllers, NUMERATOR,DENOMINATOR")
    return names


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="gvc-study",
        description="Run a study: the gvc-sim runs of a TOML file (a [base] scenario and [grid], [zip], "
        "[random] axes), in parallel, into one table DIR/runs.parquet (and .csv) with a row per run and "
        "controller, and figures of it. Rerun the same command to finish an interrupted study.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    p.add_argument("study", type=Path, metavar="STUDY.toml", help="the study file (see docs/studies.md)")
    p.add_argument("--out", type=Path, help="the study's directory (default results/STUDY, the file's stem)")
    p.add_argument("--workers", type=whole_number(1), help="local worker processes (default: all cores)")
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help=f"run on the Dask scheduler at ADDRESS (tcp://HOST:PORT), reached within {CONNECT_TIMEOUT:g} s",
    )
    p.add_argument("--chunk", type=whole_number(1), help="runs per task (default: 4 tasks per worker, at most 50)")
    p.add_argument(
        "--dry-run", action="store_true", help="check every value, print how many runs and how long, and exit"
    )
    p.add_argument(
        "--max-runs",
        type=whole_number(1),
        default=MAX_RUNS,
        help=f"refuse a study of more runs than this (default {MAX_RUNS})",
    )
    p.add_argument("--restart", action="store_true", help="discard what DIR holds and start over")
    p.add_argument("--keep-runs", action="store_true", help="also write each run's CSVs to DIR/runs/RUN/")
    p.add_argument("--no-plots", action="store_true", help="do not write the study's figures")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png", help="figure format (default png)")
    p.add_argument(
        "--ratio",
        type=_pair,
        metavar="A,B",
        help="heatmaps of metric(A) / metric(B) (default: the paper's pair when both ran)",
    )
    p.add_argument(
        "--report", action="store_true", help="also write DIR/report.html: table, metrics, figures, in one offline page"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors and warnings")
    return p


def write_study_report(study, table, out: Path, figures: list[Path], argv: Sequence[str]) -> Path:
    """``DIR/report.html`` of a study: what ran, the medians of every metric by controller with
    their definitions, the figures, the study file and the command (:mod:`gvc_pin.report`)."""
    import shlex

    from ..metrics import METRICS
    from ..report import Report, write_report
    from .figures import controllers_of

    counts = table["status"].value_counts().to_dict()
    status = ", ".join(f"{counts[s]} {s}" for s in ("ok", "diverged", "refused") if s in counts)
    header = f"{study.path}: {len(study.points)} runs, {len(table)} rows (run x controller): {status}"
    columns = [m for m in METRICS if m in table.columns]
    by = table[table["controller"] != ""].groupby("controller", sort=False)[columns].median()
    medians = {name: {m: float(by.loc[name, m]) for m in columns} for name in controllers_of(table)}
    lines = ["median over the runs that ended ok, by controller", by.to_string(float_format=lambda v: f"{v:.4g}")]
    command = shlex.join(["gvc-study", *argv])
    report = Report(
        title=f"gvc-study: {Path(study.path).stem}",
        header=header,
        table="\n".join(lines),
        command=command,
        metrics=medians,
        figures=figures,
        configuration={"study file": str(study.path), "contents": Path(study.path).read_text(encoding="utf-8")},
        notes=[f"The whole table: {out / 'runs.csv'} (and runs.parquet), one row per run and controller."],
    )
    return write_report(report, out / "report.html")


def check_ratio(ratio: tuple[str, str], resolved: dict) -> None:
    """``--ratio A,B`` names two controllers the study runs (``resolved``: what its controller
    values resolve to, :func:`~gvc_pin.study.execute.resolution`), or StudyError naming those it runs."""
    ran = list(dict.fromkeys(name for names in resolved["controllers"].values() for name in names))
    missing = [name for name in ratio if name not in ran]
    if missing:
        raise StudyError(
            f"--ratio {','.join(ratio)}: {' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} not run by "
            f"this study; give two of {', '.join(ran)}"
        )


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _warn(text: str) -> None:
    print(f"gvc-study: warning: {text}", file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """``gvc-study``: every line on stderr is its own (``gvc-study: error:`` or ``warning:``); the
    libraries' warnings are caught and said as warnings naming the run or figure they come from."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # any warning not caught where it arises is no line of ours
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    out = args.out or Path("results") / args.study.stem
    workers = args.workers or default_workers()

    def say(text: str) -> None:
        if not args.quiet:
            print(f"gvc-study: {text}", file=sys.stderr, flush=True)

    try:
        if args.dask is not None and args.workers is not None:
            raise StudyError("--workers sets local processes and --dask a cluster; give one of them")
        study = bounded(read(args.study), args.max_runs)
        runs = len(study.points)
        if args.ratio is not None:
            check_ratio(args.ratio, resolution(study))
        if args.dry_run:
            print(f"{runs} runs", flush=True)  # at once, whatever the study's size
        check(study, warn=_warn)
        if args.dry_run:
            return _dry_run(study, args, workers)
        outcome = execute(
            study,
            out,
            workers=1 if args.dask is None and workers <= 1 else workers,
            dask=args.dask,
            chunk=args.chunk,
            keep_runs=args.keep_runs,
            restart=args.restart,
            quiet=args.quiet,
            log=say,
            warn=_warn,
        )
    except StudyError as exc:
        print(f"gvc-study: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"gvc-study: error: {exc}; check --out and the study file", file=sys.stderr)
        return 2
    if outcome.interrupted:
        print(
            f"gvc-study: interrupted; {outcome.computed} runs written, rerun the same command to finish",
            file=sys.stderr,
        )
        return 130
    if outcome.out is None:
        print(
            f"gvc-study: error: {outcome.lost} chunk(s) lost to failed workers; rerun the same command to finish",
            file=sys.stderr,
        )
        return 1
    written = [out / "runs.parquet", out / "runs.csv"]
    figures = []
    if not args.no_plots:
        figures = _figures(outcome, study, out, args)
        written += figures
    if args.report:
        written.append(
            write_study_report(study, outcome.table, out, figures, list(sys.argv[1:] if argv is None else argv))
        )
    if not args.quiet:
        counts = outcome.counts or {}
        status = ", ".join(f"{counts[s]} {s}" for s in ("ok", "diverged", "refused") if s in counts)
        print(f"{runs} runs, {outcome.rows} rows ({status}); {outcome.computed} computed now")
        print(f"wrote {out}/")
        for p in written:
            print(f"  {p.relative_to(out)}")
        print(f"load with: gvc_pin.study.load({str(out)!r})")
    return 0


FIGURE_ROWS = 2_000_000
"""Figures are drawn from the whole table in memory: not for a table of more rows than this."""


def _figures(outcome, study, out: Path, args) -> list[Path]:
    """The study's figures; matplotlib's warnings said as ``gvc-study: warning: figures:`` lines."""
    if outcome.rows > FIGURE_ROWS:
        _warn(f"figures: not drawn for {outcome.rows} rows (over {FIGURE_ROWS}); draw them from gvc_pin.study.load")
        return []
    from .figures import save_study_figures

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        written = save_study_figures(outcome.table, study, out, args.format, ratio=args.ratio)
    for text in dict.fromkeys(" ".join(str(w.message).split()) for w in caught):
        _warn(f"figures: {text}")
    return written


def _dry_run(study, args, workers: int) -> int:
    runs = len(study.points)
    seen = survey(study)
    looked = seen.looked
    rows = sum(plan.controllers for _, plan in seen.plans) * runs / max(1, looked)
    where = "the Dask cluster's workers" if args.dask else f"{workers} worker{'s' * (workers > 1)}"
    seconds = estimate(seen.plans, runs, 1 if args.dask else workers)
    about = "" if looked == runs else "about "
    print(f"{about}{rows:.0f} rows (run x controller) of the runs that can run; about {_duration(seconds)} on {where}")
    if seen.refused:
        share = f"{seen.refused}" if looked == runs else f"about {seen.refused * runs / looked:.0f}"
        print(f"{share} of the runs cannot run and will be refused rows (the others run); {seen.first}")
    if looked < runs:
        print(f"(from {looked} runs spread over the study; up to {SURVEY} are checked one by one)")
    if args.dask:
        print("(the time is that of one worker; divide by the cluster's worker count)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
