"""Figures of a tuning's trials, each controller in its style (:func:`gvc_pin.controllers.style`):

* :func:`history`: the best feasible objective so far against the trial number (every feasible
  trial as a faint dot beneath it), one line per controller;
* :func:`fronts`: two objectives of every controller's trials, log axes: the Pareto front of
  each (feasible nondominated trials, joined as a staircase) over its dominated feasible trials,
  drawn faint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..controllers import style
from ..metrics import METRICS
from .outputs import eligible, pareto
from .spec import Tune

DPI = 120


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _label(metric: str) -> str:
    base = metric.rsplit("_", 1)[0] if metric.rsplit("_", 1)[-1].isdigit() else metric
    unit = METRICS.get(base, ("", ""))[0]
    return f"{metric} [{unit}]" if unit and unit != "-" else metric


def _positive(values: np.ndarray) -> bool:
    return bool(values.size) and bool(np.all(values > 0))


def history(df: pd.DataFrame, tune: Tune, objective: str | None = None) -> Figure:
    """The least feasible ``objective`` (default the first) found up to each trial, per controller."""
    objective = objective or tune.objectives[0]
    fig = _figure(8.0, 4.2)
    ax = fig.add_subplot()
    good = eligible(df, tune)
    everything = good[objective].to_numpy(dtype=float)
    for i, name in enumerate(tune.controllers):
        st = style(name, i)
        mine = good[good["controller"] == name].sort_values("trial")
        if not len(mine):
            continue
        x, y = mine["trial"].to_numpy() + 1, mine[objective].to_numpy(dtype=float)
        ax.plot(x, y, "o", color=st.color, alpha=0.25, markersize=3)
        ax.step(x, np.minimum.accumulate(y), where="post", color=st.color, label=f"{st.label} (best {y.min():.4g})")
    if _positive(everything):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(_label(objective))
    ax.set_title(f"best feasible {objective} so far ({tune.trials} trials each, seed {tune.seed})", fontsize="medium")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # no feasible trial: no line, no legend (and no warning)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    return fig


def fronts(df: pd.DataFrame, tune: Tune) -> Figure:
    """The first two objectives: every controller's Pareto front over its faint dominated trials."""
    a, b = tune.objectives[:2]
    fig = _figure(8.0, 4.8)
    ax = fig.add_subplot()
    good, front = eligible(df, tune), pareto(df, tune)
    for i, name in enumerate(tune.controllers):
        st = style(name, i)
        mine, best = good[good["controller"] == name], front[front["controller"] == name].sort_values(a)
        ax.plot(mine[a], mine[b], "o", color=st.color, alpha=0.15, markersize=3)
        ax.step(best[a], best[b], where="post", color=st.color, alpha=0.8)
        ax.plot(best[a], best[b], "o", color=st.color, markersize=5, label=f"{st.label} ({len(best)} on the front)")
    if _positive(good[a].to_numpy(dtype=float)):
        ax.set_xscale("log")
    if _positive(good[b].to_numpy(dtype=float)):
        ax.set_yscale("log")
    ax.set_xlabel(_label(a))
    ax.set_ylabel(_label(b))
    ax.set_title(f"Pareto fronts ({tune.trials} trials each; dominated feasible ones faint)", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    return fig


def save_tune_figures(df: pd.DataFrame, tune: Tune, out: Path, fmt: str = "png") -> list[Path]:
    """DIR/figures/history.FMT (history_OBJECTIVE.FMT for each of several) and, for several
    objectives, DIR/figures/pareto.FMT."""
    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    figures = {}
    if tune.pareto:
        figures["pareto"] = fronts(df, tune)
        for m in tune.objectives:
            figures[f"history_{m}"] = history(df, tune, m)
    else:
        figures["history"] = history(df, tune)
    from ..plots import write_figure

    return [write_figure(fig, folder / f"{name}.{fmt}", fmt, DPI) for name, fig in figures.items()]


__all__ = ["fronts", "history", "save_tune_figures"]
