"""What a tuning writes in its directory, from the table of trials:

```
DIR/trials.parquet, trials.csv   a row per trial: controller, trial, the searched values, the metrics, feasible, status
DIR/pareto.csv                   several objectives: the feasible nondominated trials of each controller
DIR/best/CONTROLLER.toml         the best feasible trial as a gvc-sim scenario (gvc-sim --scenario FILE)
DIR/comparison/                  the tuned controllers side by side: table.txt, summary.json, CSVs, figures
DIR/figures/                     best objective against trial; the Pareto fronts in one plot
```
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .spec import Tune

FIRST = ("controller", "trial")
LAST = ("feasible", "status", "message")


def tidy(rows: pd.DataFrame, tune: Tune) -> pd.DataFrame:
    """The trials in a fixed layout: controller, trial, the searched values, the metrics,
    feasible, status, message; controllers in the file's order, then by trial number."""
    df = rows.copy()
    params = [p.name for p in tune.space]
    metrics = [c for c in df.columns if c not in {*FIRST, *LAST, *params}]
    df = df[[*FIRST, *params, *metrics, *LAST]]
    df["order"] = df["controller"].map({c: i for i, c in enumerate(tune.controllers)})
    df = df.sort_values(["order", "trial"], kind="stable").drop(columns="order").reset_index(drop=True)
    df["trial"] = df["trial"].astype("int64")
    df["feasible"] = df["feasible"].astype(bool)
    df["message"] = df["message"].fillna("").astype(str)
    return df


def nondominated(values: np.ndarray) -> np.ndarray:
    """A mask of the rows of ``values`` [n, k] (all minimized) that no other row dominates (another
    row no worse in every objective and better in one)."""
    keep = np.ones(len(values), dtype=bool)
    for i, v in enumerate(values):
        no_worse = np.all(values <= v, axis=1)
        better = np.any(values < v, axis=1)
        if np.any(no_worse & better):
            keep[i] = False
    return keep


def eligible(df: pd.DataFrame, tune: Tune) -> pd.DataFrame:
    """The trials that may be reported: ran, feasible, every objective finite."""
    ok = df["feasible"] & (df["status"] == "ok")
    for m in tune.objectives:
        ok &= np.isfinite(df[m].astype(float))
    return df[ok]


def best(df: pd.DataFrame, tune: Tune) -> dict[str, pd.Series]:
    """Each controller's best feasible trial: least objective (several objectives: least first
    objective among the nondominated ones), the earliest on a tie; none if no trial is feasible."""
    out = {}
    good = eligible(df, tune)
    for name in tune.controllers:
        mine = good[good["controller"] == name]
        if len(mine):
            out[name] = mine.sort_values([tune.objectives[0], "trial"], kind="stable").iloc[0]
    return out


def pareto(df: pd.DataFrame, tune: Tune) -> pd.DataFrame:
    """The feasible nondominated trials of each controller (same columns as the trials); a point
    found twice (NSGA-II may repeat one) is listed once, as its earliest trial."""
    parts = []
    good = eligible(df, tune)
    for name in tune.controllers:
        mine = good[good["controller"] == name]
        if len(mine):
            front = mine[nondominated(mine[list(tune.objectives)].to_numpy(dtype=float))]
            front = front.sort_values("trial").drop_duplicates(subset=list(tune.objectives), keep="first")
            parts.append(front.sort_values(list(tune.objectives), kind="stable"))
    return pd.concat(parts, ignore_index=True) if parts else df.iloc[:0]


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            raise ValueError(f"{value!r} cannot be written to TOML")
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ValueError(f"{value!r} cannot be written to TOML")


def to_toml(options: dict[str, Any], comments: Sequence[str] = ()) -> str:
    """A gvc-sim scenario file of ``options`` (CLI names; floats in their shortest exact form)."""
    lines = [f"# {c}" for c in comments]
    lines += [f"{key} = {_toml_value(value)}" for key, value in options.items()]
    return "\n".join(lines) + "\n"


def trial_params(row: pd.Series, tune: Tune) -> dict[str, float]:
    """The searched values of a trial (those its controller takes)."""
    space = tune.space_of(str(row["controller"]))
    return {p.name: (int(row[p.name]) if p.integer else float(row[p.name])) for p in space}


def best_options(tune: Tune, row: pd.Series) -> dict[str, Any]:
    """The gvc-sim options of a trial at the base conditions, the robot file made absolute (the
    scenario file then runs from any directory)."""
    options = tune.options(trial_params(row, tune), dict(tune.base), str(row["controller"]))
    robot = options.get("robot")
    if isinstance(robot, str) and Path(robot).is_file():
        options["robot"] = str(Path(robot).resolve())
    return {"robot": options.pop("robot"), **options} if "robot" in options else options


def write_best(out: Path, tune: Tune, winners: dict[str, pd.Series]) -> list[Path]:
    """DIR/best/CONTROLLER.toml for each controller with a feasible trial."""
    folder = out / "best"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, row in winners.items():
        objective = ", ".join(f"{m} = {float(row[m])!r}" for m in tune.objectives)
        comments = [f"gvc-tune {tune.path.name}: controller {name}, trial {int(row['trial'])}: {objective}"]
        if tune.robust:
            comments.append(
                f"the objective is the {tune.aggregate} over {len(tune.draws)} drawn conditions; this file runs the "
                "base conditions"
            )
        comments.append(f"reproduce with: gvc-sim --scenario {folder / f'{name}.toml'}")
        path = folder / f"{name}.toml"
        path.write_text(to_toml(best_options(tune, row), comments), encoding="utf-8")
        paths.append(path)
    return paths


def write_tables(out: Path, df: pd.DataFrame, tune: Tune) -> list[Path]:
    paths = [out / "trials.parquet", out / "trials.csv"]
    df.to_parquet(paths[0], index=False)
    df.to_csv(paths[1], index=False)
    if tune.pareto:
        paths.append(out / "pareto.csv")
        pareto(df, tune).to_csv(paths[-1], index=False)
    return paths


def comparison(out: Path, tune: Tune, winners: dict[str, pd.Series], fmt: str = "png", plots: bool = True):
    """The tuned controllers side by side: each best scenario run as gvc-sim runs it, the
    comparison table (:func:`gvc_pin.report.format_table`) in DIR/comparison/table.txt, the numbers
    in summary.json, each run's CSV and the figures. Returns (table text, written paths)."""
    from ..report import format_table, summarize
    from ..scenario import run
    from ..study.runner import prepare

    folder = out / "comparison"
    folder.mkdir(parents=True, exist_ok=True)
    results, summary, paths = {}, {}, []
    scenario = robot = None
    for name, row in winners.items():
        robot, scenario, _ = prepare(best_options(tune, row))
        with np.errstate(all="ignore"):
            result = run(robot, scenario, (name,), on_divergence="return")[name]
        results[name] = result
        summary.update(summarize({name: result}, scenario))
        paths.append(result.to_csv(folder / f"{name}.csv"))
    if not results or robot is None or scenario is None:
        return "", []
    text = format_table(summary)
    (folder / "table.txt").write_text(text + "\n", encoding="utf-8")
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n", encoding="utf-8")
    paths += [folder / "table.txt", folder / "summary.json"]
    if plots:
        from ..figure_workers import start_figures  # drawn in worker processes, one per core

        conditions = "tuned gains" + (f", {scenario.describe_conditions()}" if scenario.describe_conditions() else "")
        kw: dict[str, Any] = {"t_f": scenario.t_f, "label": robot.name, "conditions": conditions}
        paths += start_figures(results, folder, fmt, prestarted=False, **kw).result()
    return text, paths


__all__ = ["best", "best_options", "comparison", "nondominated", "pareto", "tidy", "to_toml", "write_best"]
