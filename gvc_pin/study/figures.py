"""Figures of a study's table: heatmaps over two varied axes, distributions over random draws.

Each function takes the table (:func:`gvc_pin.study.load`) and returns a
:class:`matplotlib.figure.Figure` (no pyplot, Agg canvas), to restyle or save:

* :func:`heatmaps`: one panel per controller of a metric over two axes (the median over any
  other varied option or random draw), and a panel of the ratio metric(A) / metric(B) of two
  controllers (default the paper's pair, :data:`gvc_pin.controllers.PAPER_CONTROLLERS`);
* :func:`distributions`: a box plot per controller of a metric over all the runs;
* :func:`by_axis`: a metric against one varied axis (e.g. the robot), a line per controller.

:func:`save_study_figures` picks the figures that fit the study and writes them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from ..controllers import PAPER_CONTROLLERS, style
from ..metrics import METRICS
from .spec import Study

DPI = 120
MAX_ANNOTATED = 12
"""Heatmap cells carry their value when both axes have at most this many values."""


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def controllers_of(df: pd.DataFrame) -> list[str]:
    """The controllers of a table, in run order."""
    return [c for c in dict.fromkeys(df["controller"]) if c]


def metric_columns(df: pd.DataFrame) -> list[str]:
    """The scalar metrics of a table that vary (not all NaN, not one constant value)."""
    out = []
    for name in METRICS:
        if name in df.columns and df[name].notna().any() and df[name].nunique(dropna=True) > 1:
            out.append(name)
    return out


def _label(metric: str) -> str:
    unit = METRICS.get(metric, ("", metric))[0]
    return f"{metric} [{unit}]" if unit and unit != "-" else metric


def default_ratio(df: pd.DataFrame) -> tuple[str, str] | None:
    names = controllers_of(df)
    return PAPER_CONTROLLERS if all(n in names for n in PAPER_CONTROLLERS) else None


def _norm(values: np.ndarray) -> Normalize:
    v = values[np.isfinite(values)]
    if v.size and np.all(v > 0) and v.max() / v.min() > 100:
        return LogNorm(v.min(), v.max())
    return Normalize(*(v.min(), v.max()) if v.size else (0, 1))


def _panel(fig: Figure, ax, grid: pd.DataFrame, title: str, label: str, norm: Normalize | None = None, cmap="viridis"):
    values = grid.to_numpy(dtype=float)
    norm = norm or _norm(values)
    image = ax.imshow(values, origin="lower", aspect="auto", cmap=cmap, norm=norm)
    ax.set_xticks(range(grid.shape[1]), [_tick(x) for x in grid.columns])
    ax.set_yticks(range(grid.shape[0]), [_tick(y) for y in grid.index])
    ax.set_xlabel(grid.columns.name)
    ax.set_ylabel(grid.index.name)
    ax.set_title(title)
    if max(grid.shape) <= MAX_ANNOTATED:
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                if np.isfinite(values[i, j]):
                    level = float(norm(values[i, j]))
                    dark = level < 0.6 if cmap == "viridis" else not 0.25 < level < 0.75  # text readable on its cell
                    color = "w" if dark else "k"
                    ax.text(j, i, f"{values[i, j]:.3g}", ha="center", va="center", color=color, fontsize=8)
    fig.colorbar(image, ax=ax, label=label)


def _tick(value) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def _grid(df: pd.DataFrame, metric: str, x: str, y: str, controller: str) -> pd.DataFrame:
    rows = df[df["controller"] == controller]
    return rows.pivot_table(index=y, columns=x, values=metric, aggfunc="median", dropna=False)


MAX_COLUMNS = 4
"""Heatmap panels per row (more controllers wrap onto further rows)."""


def heatmaps(df: pd.DataFrame, metric: str, x: str, y: str, ratio: tuple[str, str] | None = None) -> Figure:
    """``metric`` over the axes ``x`` (columns) and ``y`` (rows), a panel per controller (one
    colour scale for all), and a panel of metric(A) / metric(B) for ``ratio`` = (A, B)."""
    names = controllers_of(df)
    grids = [_grid(df, metric, x, y, n) for n in names]
    panels = len(names) + (ratio is not None)
    cols = min(panels, MAX_COLUMNS)
    rows = -(-panels // cols)
    fig = _figure(4.2 * cols + 0.5, 3.8 * rows)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[panels:]:
        ax.set_visible(False)
    axes = axes[:panels]
    norm = _norm(np.concatenate([g.to_numpy(dtype=float).ravel() for g in grids]))
    for k, (ax, name, grid) in enumerate(zip(axes, names, grids, strict=False)):
        _panel(fig, ax, grid, style(name, k).label, _label(metric), norm)
    if ratio is not None:
        a, b = (_grid(df, metric, x, y, n) for n in ratio)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = a / b
        r = r.replace([np.inf, -np.inf], np.nan)
        labels = [style(n, names.index(n) if n in names else 0).label for n in ratio]
        v = r.to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        v = v[v > 0]
        span = (
            max(v.max(), 1 / v.min()) if v.size else None
        )  # log scale symmetric about 1: a ratio and its inverse alike
        centred = LogNorm(1 / span, span) if span and span > 1 else None
        title = f"{labels[0]} / {labels[1]}"
        _panel(fig, axes[-1], r, title, f"ratio of {metric} (1: equal)", centred, cmap="coolwarm")
    fig.suptitle(METRICS.get(metric, ("", metric))[1])
    return fig


def distributions(df: pd.DataFrame, metric: str) -> Figure:
    """A box plot per controller of ``metric`` over every run that ended ``ok``."""
    names = controllers_of(df)
    fig = _figure(1.6 * len(names) + 2.5, 4.0)
    ax = fig.subplots()
    data = [df.loc[(df["controller"] == n) & df[metric].notna(), metric].to_numpy(dtype=float) for n in names]
    box = ax.boxplot(data, patch_artist=True, showfliers=True)
    for k, (patch, name) in enumerate(zip(box["boxes"], names, strict=True)):
        patch.set_facecolor(style(name, k).color)
        patch.set_alpha(0.6)
    ax.set_xticks(range(1, len(names) + 1), [style(n, k).label for k, n in enumerate(names)])
    values = np.concatenate(data) if data else np.array([])
    if values.size and np.all(values > 0) and values.max() / values.min() > 100:
        ax.set_yscale("log")
    ax.set_ylabel(_label(metric))
    ax.set_title(f"{METRICS.get(metric, ('', metric))[1]} ({sum(len(d) for d in data)} runs)")
    return fig


def by_axis(df: pd.DataFrame, metric: str, x: str) -> Figure:
    """``metric`` against the values of axis ``x`` (median over everything else), a line per
    controller."""
    names = controllers_of(df)
    fig = _figure(max(5.0, 0.5 * df[x].nunique() + 2), 4.0)
    ax = fig.subplots()
    order = list(dict.fromkeys(df[x]))
    for k, name in enumerate(names):
        s = df[df["controller"] == name].groupby(x, sort=False)[metric].median().reindex(order)
        st = style(name, k)
        ax.plot(range(len(order)), s.to_numpy(dtype=float), "o-", color=st.color, label=st.label)
    ax.set_xticks(range(len(order)), [_tick(v) for v in order], rotation=45, ha="right")
    values = df[metric].to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    if values.size and np.all(values > 0) and values.max() / values.min() > 100:
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(_label(metric))
    ax.legend()
    return fig


def study_figures(df: pd.DataFrame, study: Study, ratio: tuple[str, str] | None = None) -> dict[str, Figure]:
    """The figures that fit a study, by file stem: heatmaps when exactly two grid or zip axes
    vary, a metric per axis when one does, distributions when it has random draws."""
    fixed = [a for a in study.axes if a not in study.random]
    ratio = ratio or default_ratio(df)
    if ratio is not None and not all(n in controllers_of(df) for n in ratio):
        ratio = None  # a pair that did not run: no ratio panel
    out = {}
    for metric in metric_columns(df):
        if len(fixed) == 2:
            out[f"heatmap_{metric}"] = heatmaps(df, metric, fixed[1], fixed[0], ratio)
        elif len(fixed) == 1:
            out[f"{metric}_by_{fixed[0]}"] = by_axis(df, metric, fixed[0])
        if study.draws or len(fixed) > 2:
            out[f"distribution_{metric}"] = distributions(df, metric)
    return out


def save_study_figures(
    df: pd.DataFrame, study: Study, out: str | Path, fmt: str = "png", ratio: tuple[str, str] | None = None
) -> list[Path]:
    """Write :func:`study_figures` to ``out/figures/NAME.fmt``; returns the paths."""
    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in study_figures(df, study, ratio).items():
        path = folder / f"{name}.{fmt}"
        fig.savefig(path, format=fmt)
        paths.append(path)
    return paths


__all__ = ["by_axis", "distributions", "heatmaps", "save_study_figures", "study_figures"]
