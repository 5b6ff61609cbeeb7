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
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import FuncFormatter, NullLocator

from ..controllers import PAPER_CONTROLLERS, style
from ..metrics import METRICS, SYMBOLS
from ..plots import math_label, power_of_ten
from .spec import Study

DPI = 120
MAX_ANNOTATED = 12
"""Heatmap cells carry their value when both axes have at most this many values."""
MAX_ANNOTATIONS = 120
"""The controllers' panels carry their cells' values only when that makes at most this many
numbers in the figure (the ratio panel does whenever it is small enough): hundreds of numbers
are unreadable and most of the drawing time."""
MAX_TICK_LABELS = 8
"""At most this many labelled ticks per heatmap axis (every k-th value beyond): labels never run together."""
HATCH = {"diverged": "///", "refused": "xx", "no run": ".."}
"""How a heatmap cell without a value is drawn, by why it has none."""
OPTION_AXES = {
    "kd": ("$K_D$", "N m s/rad"),
    "lambda": ("Λ", "1/s"),
    "dt": ("RK4 step h", "s"),
    "duration": ("duration T", "s"),
    "payload": ("payload", "kg"),
    "model-error": ("model error", "%"),
    "friction": ("friction", "N m s/rad"),
    "torque-limit": ("torque limit", "N m"),
    "control-rate": ("control rate", "Hz"),
    "gamma": ("γ", "-"),
    "offset": ("start offset", "rad"),
}
"""Axis labels of the gvc-sim options a study varies: symbol and unit (others show their name)."""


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
    """A metric's symbol and unit as a figure draws them, e.g. ‖θ̃(T)‖ [rad] (:func:`gvc_pin.plots.math_label`)."""
    unit = METRICS.get(metric, ("", metric))[0]
    symbol = SYMBOLS.get(metric, metric)
    return math_label(f"{symbol} [{unit}]" if unit and unit != "-" else symbol)


def kd_unit(controller: str) -> str:
    """The unit of a controller's K_D (1/s for a law whose K_D is a rate)."""
    from ..controllers import controller_class

    try:
        return controller_class(controller).kd_unit
    except ValueError:  # a table of a controller not registered here
        return OPTION_AXES["kd"][1]


def axis_label(option: str, controller: str | None = None) -> str:
    """The axis label of a varied option: symbol and unit (``$K_D$ [N m s/rad]``; nqv's K_D in 1/s)."""
    symbol, unit = OPTION_AXES.get(option, (option, ""))
    if option == "kd" and controller is not None:
        unit = kd_unit(controller)
    return f"{symbol} [{unit}]" if unit else symbol


def _tick_positions(n: int) -> range:
    """The labelled positions of an axis of n values: every k-th, at most :data:`MAX_TICK_LABELS`."""
    return range(0, n, -(-n // MAX_TICK_LABELS))


def default_ratio(df: pd.DataFrame) -> tuple[str, str] | None:
    names = controllers_of(df)
    return PAPER_CONTROLLERS if all(n in names for n in PAPER_CONTROLLERS) else None


def _norm(values: np.ndarray) -> Normalize:
    v = values[np.isfinite(values)]
    if v.size and np.all(v > 0) and v.max() / v.min() > 100:
        return LogNorm(v.min(), v.max())
    return Normalize(*(v.min(), v.max()) if v.size else (0, 1))


def _panel(
    ax,
    grid: pd.DataFrame,
    title: str,
    norm: Normalize,
    cmap="viridis",
    controller: str | None = None,
    why=None,
    annotate: bool = True,
):
    """One heatmap panel: the image, ticks thinned to fit, symbols and units on the axes, the
    values in the cells when few, and the cells without a value hatched by ``why`` (a grid of
    :data:`HATCH` keys). Returns the image (for the colourbar)."""
    values = grid.to_numpy(dtype=float)
    image = ax.imshow(values, origin="lower", aspect="auto", cmap=cmap, norm=norm, interpolation="nearest")
    xs, ys = _tick_positions(grid.shape[1]), _tick_positions(grid.shape[0])
    ax.set_xticks(list(xs), [_tick(grid.columns[j]) for j in xs])
    ax.set_yticks(list(ys), [_tick(grid.index[i]) for i in ys])
    ax.set_xlabel(axis_label(grid.columns.name, controller))
    ax.set_ylabel(axis_label(grid.index.name, controller))
    ax.set_title(title)
    if annotate and max(grid.shape) <= MAX_ANNOTATED:
        for i, j in zip(*np.nonzero(np.isfinite(values)), strict=True):
            level = float(norm(values[i, j]))
            dark = level < 0.6 if cmap == "viridis" else not 0.25 < level < 0.75  # text readable on its cell
            ax.text(j, i, f"{values[i, j]:.3g}", ha="center", va="center", color="w" if dark else "k", fontsize=8)
    for i, j in zip(*np.nonzero(~np.isfinite(values)), strict=True):
        kind = "no run" if why is None else why[i][j]
        cell = Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch=HATCH[kind], edgecolor="0.45", linewidth=0)
        cell.set_gid(kind)
        ax.add_patch(cell)
    return image


def _why(df: pd.DataFrame, grid: pd.DataFrame, x: str, y: str, controllers: list[str]) -> list[list[str]]:
    """Why each cell of ``grid`` has no value: a run there diverged, was refused, or none ran."""
    rows = df[df["controller"].isin(controllers) | (df["controller"] == "")]
    cells = [rows[y], rows[x]]
    diverged = (rows["status"] == "diverged").groupby(cells).any().to_dict()  # vectorized: no set per cell
    refused = (rows["status"] == "refused").groupby(cells).any().to_dict()
    return [
        [
            "diverged" if diverged.get((yv, xv)) else "refused" if refused.get((yv, xv)) else "no run"
            for xv in grid.columns
        ]
        for yv in grid.index
    ]


def _hatch_legend(fig: Figure, axes) -> None:
    """A legend naming the hatched cells (only the kinds drawn), below the panels."""
    kinds = [k for k in HATCH if any(p.get_gid() == k for ax in axes for p in ax.patches)]
    if kinds:
        handles = [Patch(fill=False, hatch=HATCH[k], edgecolor="0.45", label=_WHY[k]) for k in kinds]
        fig.legend(handles=handles, loc="lower center", ncols=len(handles), fontsize=9, frameon=False)


_WHY = {
    "diverged": "diverged: no value (the closed loop blew up)",
    "refused": "refused by gvc-sim: no value",
    "no run": "no run here",
}


def _tick(value) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def _grid(df: pd.DataFrame, metric: str, x: str, y: str, controller: str) -> pd.DataFrame:
    rows = df[df["controller"] == controller]
    return rows.pivot_table(index=y, columns=x, values=metric, aggfunc="median", dropna=False)


MAX_COLUMNS = 4
"""Heatmap panels per row (more controllers wrap onto further rows)."""


PANEL = (3.3, 2.7)
"""Inches of a heatmap panel's image (width, height)."""
CHAR = 0.085
"""Inches of one character of a tick label (10 pt): the heatmaps lay themselves out from it."""


def _heatmap_layout(rows: int, cols: int, ylabels: list[str], ratio: bool, legend: bool):
    """(figure size, rectangle of every panel cell in figure fractions, colourbar rectangle,
    ratio colourbar rectangle) of a heatmap grid, from the widest y tick label: a fixed layout,
    computed, not searched (constrained layout measured every text twice, half the time)."""
    left = 0.55 + CHAR * max((len(t) for t in ylabels), default=2)  # y ticks and label
    bottom, top, gap_y = 0.6, 0.4, 0.25  # x ticks and label; title
    bar = 1.05  # a colourbar with its label
    cell_w, cell_h = left + PANEL[0] + 0.2, bottom + PANEL[1] + top + gap_y
    head, foot = 0.45, 0.45 if legend else 0.1
    width, height = cols * cell_w + bar + 0.2, rows * cell_h + head + foot

    def rect(x0, y0, w, h):
        return (x0 / width, y0 / height, w / width, h / height)

    cells = []
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        y0 = height - head - (r + 1) * cell_h + bottom + gap_y
        cells.append(rect(c * cell_w + left, y0, PANEL[0], PANEL[1]))
    if ratio:  # the ratio panel keeps room for its own colourbar
        x0, y0 = cells[-1][0] * width, cells[-1][1] * height
        cells[-1] = rect(x0, y0, PANEL[0] - bar, PANEL[1])
        ratio_bar = rect(x0 + PANEL[0] - bar + 0.15, y0, 0.15, PANEL[1])
    else:
        ratio_bar = None
    rows_used = rows - 1 if ratio and rows > 1 and cols > 1 else rows
    y_low = height - head - rows_used * cell_h + bottom + gap_y
    shared_bar = rect(cols * cell_w + 0.15, y_low, 0.18, height - head - top - y_low)
    return (width, height), cells, shared_bar, ratio_bar


def heatmaps(df: pd.DataFrame, metric: str, x: str, y: str, ratio: tuple[str, str] | None = None) -> Figure:
    """``metric`` over the axes ``x`` (columns) and ``y`` (rows), a panel per controller on one
    colour scale (one colourbar), and a panel of metric(A) / metric(B) for ``ratio`` = (A, B)
    with its own, last. Cells without a value are hatched, and the legend says why (diverged,
    refused, no run)."""
    names = controllers_of(df)
    grids = [_grid(df, metric, x, y, n) for n in names]
    panels = len(names) + (ratio is not None)
    cols = min(panels, MAX_COLUMNS)
    rows = -(-panels // cols)
    ylabels = [_tick(v) for g in grids for v in g.index]
    hatched = any(not np.isfinite(g.to_numpy(dtype=float)).all() for g in grids)
    size, cells, shared_bar, ratio_bar = _heatmap_layout(rows, cols, ylabels, ratio is not None, hatched)
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = [fig.add_axes(cells[k]) for k in range(len(names))]
    if ratio is not None:
        axes.append(fig.add_axes(cells[-1]))
    norm = _norm(np.concatenate([g.to_numpy(dtype=float).ravel() for g in grids]))
    image = None
    annotate = sum(g.size for g in grids) <= MAX_ANNOTATIONS
    for k, (ax, name, grid) in enumerate(zip(axes, names, grids, strict=False)):
        why = _why(df, grid, x, y, [name])
        image = _panel(ax, grid, style(name, k).label, norm, controller=name, why=why, annotate=annotate)
    if image is not None:
        bar = fig.colorbar(image, cax=fig.add_axes(shared_bar), label=_label(metric))
        if isinstance(norm, LogNorm) and norm.vmin and norm.vmax and norm.vmax / norm.vmin > 100:
            bar.ax.yaxis.set_major_formatter(FuncFormatter(power_of_ten))  # plain text, no mathtext to typeset
            bar.ax.yaxis.set_minor_locator(NullLocator())
    if ratio is not None:
        a, b = (_grid(df, metric, x, y, n) for n in ratio)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = a / b
        r = r.replace([np.inf, -np.inf], np.nan)
        labels = [style(n, names.index(n) if n in names else 0).label for n in ratio]
        v = r.to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        v = v[v > 0]
        span = max(v.max(), 1 / v.min()) if v.size else None  # log scale symmetric about 1
        centred = LogNorm(1 / span, span) if span and span > 1 else Normalize(0.5, 1.5)
        title = f"{labels[0]} / {labels[1]}"
        why = _why(df, r, x, y, list(ratio))
        image = _panel(axes[-1], r, title, centred, cmap="coolwarm", controller=ratio[0], why=why)
        fig.colorbar(image, cax=fig.add_axes(ratio_bar), label="ratio (1: equal)")
    _hatch_legend(fig, axes)
    fig.suptitle(math_label(METRICS.get(metric, ("", metric))[1]), y=1 - 0.12 / size[1], va="top")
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
    ok = df[df[metric].notna()]
    runs = ok["run"].nunique() if "run" in ok.columns else max((len(d) for d in data), default=0)
    ax.set_title(math_label(f"{METRICS.get(metric, ('', metric))[1]} ({runs} runs, {len(names)} controllers)"))
    return fig


def by_axis(df: pd.DataFrame, metric: str, x: str) -> Figure:
    """``metric`` against the values of axis ``x`` (median over everything else), a line per
    controller. Over K_D, the laws whose K_D is a rate (nqv, 1/s) get a panel and axis of their
    own: a rate and a torque gain share no axis."""
    names = controllers_of(df)
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(kd_unit(name) if x == "kd" else "", []).append(name)
    fig = _figure(max(5.0, 0.5 * df[x].nunique() + 2) * len(groups), 4.0)
    axes = fig.subplots(1, len(groups), squeeze=False).ravel()
    order = list(dict.fromkeys(df[x]))
    values = df[metric].to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    log = values.size and np.all(values > 0) and values.max() / values.min() > 100
    for ax, members in zip(axes, groups.values(), strict=True):
        for name in members:
            s = df[df["controller"] == name].groupby(x, sort=False)[metric].median().reindex(order)
            st = style(name, names.index(name))
            ax.plot(range(len(order)), s.to_numpy(dtype=float), "o-", color=st.color, label=st.label)
        ticks = _tick_positions(len(order))
        ax.set_xticks(list(ticks), [_tick(order[i]) for i in ticks], rotation=45, ha="right")
        if log:
            ax.set_yscale("log")
        ax.set_xlabel(axis_label(x, members[0]))
        ax.set_ylabel(_label(metric))
        ax.legend()
    return fig


def study_figures(
    df: pd.DataFrame, study: Study, ratio: tuple[str, str] | None = None, metrics: list[str] | None = None
) -> dict[str, Figure]:
    """The figures that fit a study, by file stem: heatmaps when exactly two grid or zip axes
    vary, a metric per axis when one does, distributions when it has random draws (of every
    varying metric, or of ``metrics``). A ``ratio`` naming a controller the table lacks is a
    ``ValueError``."""
    fixed = [a for a in study.axes if a not in study.random]
    if ratio is not None and not all(n in controllers_of(df) for n in ratio):
        missing = ", ".join(n for n in ratio if n not in controllers_of(df))
        raise ValueError(f"ratio {ratio}: {missing} did not run; give two of {', '.join(controllers_of(df))}")
    ratio = ratio or default_ratio(df)
    out = {}
    for name, kind, metric in _planned(study, metric_columns(df) if metrics is None else metrics):
        if kind == "heatmap":
            out[name] = heatmaps(df, metric, fixed[1], fixed[0], ratio)
        elif kind == "by":
            out[name] = by_axis(df, metric, fixed[0])
        else:
            out[name] = distributions(df, metric)
    return out


def save_study_figures(
    df: pd.DataFrame,
    study: Study,
    out: str | Path,
    fmt: str = "png",
    ratio: tuple[str, str] | None = None,
) -> list[Path]:
    """Write :func:`study_figures` to ``out/figures/NAME.fmt``, the metrics dealt out to one
    forked process per usable core; returns the paths."""
    from ..figure_workers import start_in_workers

    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    metrics = metric_columns(df)
    groups = [(df, study, folder, fmt, ratio, [metric]) for metric in metrics]
    done = {p for paths in start_in_workers(_save_metrics, groups).result() for p in paths}
    order = [folder / f"{name}.{fmt}" for name, _, _ in _planned(study, metrics)]
    return [p for p in order if p in done]


def _planned(study: Study, metrics: list[str]) -> list[tuple[str, str, str]]:
    """(file stem, kind, metric) of every figure :func:`study_figures` makes, in order."""
    fixed = [a for a in study.axes if a not in study.random]
    out = []
    for metric in metrics:
        if len(fixed) == 2:
            out.append((f"heatmap_{metric}", "heatmap", metric))
        elif len(fixed) == 1:
            out.append((f"{metric}_by_{fixed[0]}", "by", metric))
        if study.draws or len(fixed) > 2:
            out.append((f"distribution_{metric}", "distribution", metric))
    return out


def _save_metrics(df, study, folder: Path, fmt: str, ratio, metrics: list[str]) -> list[Path]:
    """One worker's share of :func:`save_study_figures`."""
    from ..plots import write_figure

    return [
        write_figure(fig, folder / f"{name}.{fmt}", fmt)
        for name, fig in study_figures(df, study, ratio, metrics).items()
    ]


__all__ = ["by_axis", "distributions", "heatmaps", "save_study_figures", "study_figures"]
