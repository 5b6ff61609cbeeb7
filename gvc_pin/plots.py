"""The paper's Figures 2-4 and a comparison of any number of controllers, from simulation results only.

Each ``figureN(gvc, classical)`` takes the GVC and the classical :class:`SimulationResult`
(positional, the paper's pair; either may be ``None``) and returns a
:class:`matplotlib.figure.Figure` with a 2x2 grid of axes, in the order of the paper's captions
(a, b, c, d), so it can be restyled in a notebook::

    fig = plots.figure2(results["gvc"], results["classical"], t_f=1.0)
    fig.axes[3].set_ylim(1e-4, 1)

Every figure function also takes ``fig``, an empty figure of :func:`blank` to draw into
(default: a new one), so a process can make its figures' panels and ticks before the results
come; the figure is the same, pixel for pixel.

:func:`comparison` draws ‖θ̃‖, ‖θ̃̇‖, K and ‖τ‖ of every controller of a run. :func:`figures`
makes the comparison always and Figures 2-4 when the run has both of the paper's controllers;
:func:`save_figures` writes them. Figures are made with ``Figure`` objects directly (no pyplot, no
display, Agg canvas), so they work headless and leave no global state.

What is drawn is the truth of the run, readable at any size:

- Joint k has the same colour in every panel, distinct for any number of joints
  (:func:`joint_colors`); the classical controller (CL) is dashed, the GVC one solid; a
  controller's label and colour come from :func:`gvc_pin.controllers.style`.
- Figures 2(b) and 2(c) share one y-range holding both controllers' errors.
- Legends sit outside the axes (right of each panel, in columns when long) and never cover data;
  the constrained layout keeps every label inside the figure.
- Time series of long runs are drawn from at most :data:`MAX_POINTS` points each, with the peaks
  kept (:func:`decimate`), phase curves with their shape kept (:func:`decimate_path`).
- Titles name the run (``label``) and its conditions (``conditions``, by default the results'
  ``params["conditions"]``); torque panels show the per-joint torque limits
  (``params["torque_limit"]``) as horizontal lines.

Artists that are not data carry a ``gid``: ``"t_f"`` (the t_f marks), ``"one"`` (the line 1 of
4(a)), ``"zero"``, ``"limit"`` (torque limits), ``"legend"`` (legend-only entries) and ``"missing"``
(the note in a panel whose controller was not run). On log axes, values <= 0 (K and ‖θ̃̇‖ at rest,
t = 0) are NaN, not drawn.

Not imported by ``import gvc_pin`` (matplotlib takes a while to import): ``from gvc_pin import plots``.
"""

from __future__ import annotations

import functools
import math
import re
import textwrap
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib
import numpy as np
from matplotlib import colormaps, rc_context, rcParams
from matplotlib.axes import Axes
from matplotlib.axis import Axis
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cbook import is_math_text
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.lines import Line2D
from matplotlib.text import Text
from matplotlib.ticker import AutoLocator, FuncFormatter, MaxNLocator, NullLocator
from matplotlib.transforms import Bbox
from PIL import Image
from PIL.PngImagePlugin import PngInfo

from .controllers import PAPER_CONTROLLERS, style
from .figureset import PAPER_FIGURES, figure_names
from .result import SimulationResult

FORMATS = ("png", "pdf", "svg")
FIGSIZE = (12.0, 9.0)
"""Inches; at DPI this is 1200 x 900 pixels."""
DPI = 100
"""matplotlib's own default. A PNG's cost (drawing and encoding) grows with its pixels: at 120
dpi the five figures of the paper run took a fifth more CPU. Vector formats (``--format svg``,
``pdf``) are for print."""
MAX_POINTS = 4000
"""At most this many points are drawn per curve (:func:`decimate`); shorter series are drawn whole."""
LEGEND_ROWS = 16
"""Legend entries per column; longer legends get more columns."""
TITLE_WIDTH = 110
"""Characters per line of a figure title; longer titles wrap."""
GVC_LINE: dict[str, Any] = {"linestyle": "-", "linewidth": 1.8}
CL_LINE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.8}
TF_STYLE: dict[str, Any] = {"color": "0.45", "linestyle": ":", "linewidth": 1.2}
LIMIT_STYLE: dict[str, Any] = {"linestyle": "-.", "linewidth": 0.9, "alpha": 0.8}
MINOR_DECADES = 2.0
"""Log axes spanning more decades than this have no minor ticks (unlabelled there; a third of the drawing)."""
DASHES = ("-", "--", "-.", ":")
"""Line styles of the controllers in the comparison, in run order: curves that coincide stay visible."""
TITLE_SIZE = 11
"""Points of a panel's title."""
LEGEND_SIZE = 8
"""Points of a legend's entries."""
FORMULAS_KEPT = 256
"""Typeset formulas the figure process keeps (:func:`keep_formulas`; matplotlib keeps 50)."""
TIME_LABEL = "time t [s]"
TF_MARK = r" $t_f$"
"""The label of the t_f line in every time panel."""


class Panel(NamedTuple):
    """What one panel shows, as its title and axis labels say (mathtext between ``$``)."""

    title: str
    ylabel: str
    xlabel: str = TIME_LABEL


PANELS: dict[str, tuple[Panel, Panel, Panel, Panel]] = {
    "figure2": (
        Panel(
            "(a) the desired motion: positions (solid) and velocities (dashed)",
            r"$\theta_d$ [rad], $\dot\theta_d$ [rad/s]",
        ),
        Panel("(b) joint position errors, GVC", r"$\tilde\theta_k = \theta_{d,k} - \theta_k$ [rad]"),
        Panel("(c) joint position errors, CL", r"$\tilde\theta_k = \theta_{d,k} - \theta_k$ [rad]"),
        Panel(r"(d) joint position error norms $\|\tilde\theta\|$ (log scale)", r"$\|\tilde\theta\|$ [rad]"),
    ),
    "figure3": (
        Panel(
            r"(a) joint velocity error norms $\|\dot{\tilde\theta}\|$ (log scale)", r"$\|\dot{\tilde\theta}\|$ [rad/s]"
        ),
        Panel("(b) joint torques", r"$\tau_k$ [N m]"),  # and which controllers' (figure3)
        Panel(
            r"(c) quasi-velocities $u_k$ (solid), joint velocities $\dot\theta_k$ (dotted), GVC",
            r"$u_k$, $\dot\theta_k$ [rad/s]",
        ),
        Panel(r"(d) elements $N_k$ of $N = \Upsilon^T M \Upsilon$, GVC", r"$N_k$ [kg m$^2$]"),
    ),
    "figure4": (
        Panel(r"(a) Euclidean norm $\|\Upsilon^{-1}\|_2$, GVC", r"$\|\Upsilon^{-1}\|_2$ [-]"),
        Panel(
            r"(b) phase curves: $u_k$ of GVC (solid), $v_k = \dot\theta_k$ of CL (dashed)",
            r"$u_k$, $v_k$ [rad/s]",
            r"joint position error $\tilde\theta_k$ [rad]",
        ),
        Panel(
            r"(c) kinetic energy $\frac{1}{2}N_k u_k^2$ of each quasi-velocity and total $K$, GVC", "kinetic energy [J]"
        ),
        Panel("(d) kinetic energy of the manipulator (log scale)", "K [J]"),
    ),
    "comparison": (
        Panel(r"(a) joint position error norms $\|\tilde\theta\|$ (log scale)", r"$\|\tilde\theta\|$ [rad]"),
        Panel(
            r"(b) joint velocity error norms $\|\dot{\tilde\theta}\|$ (log scale)", r"$\|\dot{\tilde\theta}\|$ [rad/s]"
        ),
        Panel("(c) kinetic energy of the manipulator (log scale)", "K [J]"),
        Panel(r"(d) joint torque norm $\|\tau\|$", r"$\|\tau\|$ [N m]"),
    ),
    "taskspace": (
        Panel("(a) from above", "y [m]", "x [m]"),
        Panel("(b) from the side", "z [m]", "x [m]"),
        Panel("(c) from the front", "z [m]", "y [m]"),
        Panel(r"(d) task-space error $\|x_d - x\|$ (log scale)", r"$\|x_d - x\|$ [m]"),
    ),
}
"""The panels (a)-(d) of each figure (:func:`gvc_pin.figureset.figure_names`), in order: the
texts that do not depend on the run, so a process can typeset them before the results come
(:func:`typeset_ahead`)."""

JOINT_SYMBOLS: dict[str, str] = {
    "q_des": r"\theta_{{d,{k}}}",
    "q_travelled": r"\theta_{{d,{k}}} - \theta_{{d,{k}}}(0)",
    "v_des": r"\dot\theta_{{d,{k}}}",
    "e": r"\tilde\theta_{{{k}}}",
    "tau": r"\tau_{{{k}}}",
    "tau_cl": r"\tau_{{{k}}}^{{CL}}",
    "u": "u_{{{k}}}",
    "v": r"\dot\theta_{{{k}}}",
    "v_cl": "v_{{{k}}}",
    "N": "N_{{{k}}}",
    "quasi_kinetic_energy": r"\frac{{1}}{{2}}N_{{{k}}}u_{{{k}}}^2",
}
"""The mathtext symbol of joint ``{k}`` of each recorded series (a field of
:class:`SimulationResult`; ``q_travelled``: the angle travelled of a continuous joint, ``tau_cl``
and ``v_cl``: the classical run's, where both are shown), as the legends write them."""

NORMS: dict[str, str] = {
    "e_norm": r"$\|\tilde\theta\|$",
    "ev_norm": r"$\|\dot{\tilde\theta}\|$",
    "kinetic_energy": "$K$",
}
"""The symbol of each norm the paper's figures show for both controllers, "symbol, label"."""


ENTRIES: dict[str, str] = {
    "torque_limit": r"$\pm$ torque limit",
    "torque_norm_limit": r"$\|L\|$, torque limits",
    "yinv_norm": r"$\|\Upsilon^{-1}\|_2$",
    "one": "1",
    "at_t_f": r"at $t_f$",
    "total_K": "$K$",
    "desired": r"desired $x_d$",
}
"""The legend entries that are the same in every run, by what they mark."""


class Legend(NamedTuple):
    """The legend entries of a figure that its run decides only through its number of joints and
    its controllers: one entry per joint k of each of :data:`JOINT_SYMBOLS` ``joints``, one for any
    joint (k written as k) of each of ``any_joint``, one per controller of each of :data:`NORMS`
    ``norms`` ("symbol, label"), the controllers' labels, and the :data:`ENTRIES` ``entries``."""

    joints: tuple[str, ...] = ()
    any_joint: tuple[str, ...] = ()
    norms: tuple[str, ...] = ()
    entries: tuple[str, ...] = ()


LEGENDS: dict[str, Legend] = {
    "figure2": Legend(joints=("q_des", "e"), any_joint=("v_des",), norms=("e_norm",)),
    "figure3": Legend(joints=("tau", "u", "N"), any_joint=("v",), norms=("ev_norm",), entries=("torque_limit",)),
    "figure4": Legend(
        joints=("u", "quasi_kinetic_energy"),
        any_joint=("v_cl",),
        norms=("kinetic_energy",),
        entries=("yinv_norm", "one", "at_t_f", "total_K"),
    ),
    "comparison": Legend(entries=("torque_norm_limit",)),
    "taskspace": Legend(entries=("desired",)),
}
"""The legends of each figure of a run with both of the paper's controllers, as far as they are known
before the results come (:func:`typeset_ahead`): the figure functions draw their entries from
:data:`JOINT_SYMBOLS`, :data:`NORMS` and :data:`ENTRIES`."""


def joint_entry(key: str, k: int | str) -> str:
    """The legend entry of :data:`JOINT_SYMBOLS` ``key`` for joint ``k`` (1, 2, ...; "k" for any
    joint), e.g. ``$\\tau_{2}$``."""
    return f"${JOINT_SYMBOLS[key].format(k=k)}$"


# --- data ---------------------------------------------------------------------------------------


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: at most ``max_points`` samples of ``y(t)`` that keep its peaks.

    The steps are cut into equal buckets; of each bucket the first, the last and, for every
    column of ``y`` (1-D: one series; 2-D: rows = steps, columns = series sharing the kept
    times), the samples of its minimum and maximum are kept, in time order. So the extrema of
    the result are those of the full series (NaN ignored), and a line through the kept samples
    covers the same band as one through all of them. A series of at most ``max_points`` samples
    is returned as it is.
    """
    t, y = np.asarray(t), np.asarray(y)
    n = len(t)
    if y.shape[0] != n:
        raise ValueError(f"y has {y.shape[0]} samples for {n} times; give one row per time")
    if n <= max_points:
        return t, y
    cols = y.reshape(n, -1)
    per_bucket = 2 + 2 * cols.shape[1]
    if max_points < per_bucket:
        raise ValueError(f"max_points = {max_points} keeps no bucket of {cols.shape[1]} series; give >= {per_bucket}")
    size = math.ceil(n / (max_points // per_bucket))
    buckets = math.ceil(n / size)
    pad = np.concatenate([cols, np.repeat(cols[-1:], buckets * size - n, axis=0)]).reshape(buckets, size, -1)
    nan = np.isnan(pad)
    start = np.arange(buckets)[:, None] * size
    keep = [start, np.minimum(start + size - 1, n - 1)]
    keep.append(start + np.argmin(np.where(nan, np.inf, pad), axis=1))
    keep.append(start + np.argmax(np.where(nan, -np.inf, pad), axis=1))
    rows = np.unique(np.minimum(np.concatenate([k.ravel() for k in keep]), n - 1))  # padding = last sample
    return t[rows], y[rows]


def decimate_path(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Rows of at most ``max_points`` samples of the plane curve (x, y) that keep its shape: the
    curve's length (in units of each coordinate's range) is cut into ``max_points // 2`` equal
    pieces, and the first and last sample of each piece are kept, in order. Unlike time buckets
    (:func:`decimate`), this keeps a phase curve's loops even when it is traced in a short part
    of a long run. A curve of at most ``max_points`` samples keeps every row."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = len(x)
    if n <= max_points:
        return np.arange(n)
    if max_points < 2:
        raise ValueError(f"max_points = {max_points} keeps no piece of the curve; give >= 2")
    span = [np.nanmax(c) - np.nanmin(c) if np.any(np.isfinite(c)) else 0.0 for c in (x, y)]
    steps = np.hypot(*(np.diff(c) / (r if r > 0 else 1.0) for c, r in zip((x, y), span, strict=True)))
    s = np.concatenate([[0.0], np.cumsum(np.nan_to_num(steps))])
    pieces = max_points // 2
    piece = np.minimum((s / (s[-1] or 1.0) * pieces).astype(int), pieces - 1)
    first = np.flatnonzero(np.diff(piece, prepend=-1))
    last = np.flatnonzero(np.diff(piece, append=pieces))
    return np.union1d(first, last)


def _positive(y: np.ndarray) -> np.ndarray:
    """y with the non-positive values as NaN (not drawn on a log axis, same length)."""
    y = np.asarray(y, dtype=float)
    return np.where(y > 0, y, np.nan)


def joint_colors(n: int) -> list[str]:
    """n distinct colours, joint k -> entry k: matplotlib's ten (C0-C9), then the light tints of
    tab20 (20 in all), beyond that n evenly spaced hues of the turbo colormap."""
    if n <= 20:
        tab20 = colormaps["tab20"]
        return [to_hex(tab20(i)) for i in (*range(0, 20, 2), *range(1, 20, 2))][:n]
    return [to_hex(c) for c in colormaps["turbo"](np.linspace(0.03, 0.97, n))]


def infer_t_f(result: SimulationResult) -> float | None:
    """The end of the motion: the first recorded time after the last nonzero desired velocity
    (``None`` when the desired motion never stops within the run)."""
    moving = np.flatnonzero(np.any(result.v_des != 0, axis=1))
    if moving.size == 0 or moving[-1] == len(result.t) - 1:
        return None  # no motion, or still moving at the end of the run
    return float(result.t[moving[-1] + 1])


def _end_of_motion(result: SimulationResult, t_f: float | None) -> float | None:
    """t_f as given (or inferred), or ``None`` when the run ends before it: nothing to mark."""
    t_f = infer_t_f(result) if t_f is None else float(t_f)
    return t_f if t_f is not None and t_f <= result.t[-1] + 1e-12 else None


def _params(result: SimulationResult | None) -> dict:
    return (getattr(result, "params", {}) or {}) if result is not None else {}


def torque_limit(results: Sequence[SimulationResult | None], n: int) -> np.ndarray | None:
    """The per-joint torque limits |τ_k| <= L_k of the first result whose ``params`` have
    ``torque_limit`` (one value for all joints or one per joint), or ``None``."""
    for r in results:
        limit = _params(r).get("torque_limit")
        if limit is not None:
            limit = np.asarray(limit, dtype=float)  # None entries (unlimited joints) become NaN: not drawn
            if limit.size not in (1, n):
                raise ValueError(f"params torque_limit has {limit.size} values for {n} joints; give one or {n}")
            return np.broadcast_to(limit.ravel(), (n,)) if limit.size == n else np.full(n, limit.item())
    return None


def _conditions(conditions: str | None, *results: SimulationResult | None) -> str | None:
    """The conditions as given, or those recorded in the first result's ``params``."""
    if conditions is not None:
        return conditions or None
    return next((_params(r)["conditions"] for r in results if _params(r).get("conditions")), None)


# --- drawing helpers ----------------------------------------------------------------------------


_UNIT = re.compile(r"(?<=[\d)]) (?=(?:N m|kg m\^?2|kg|rad/s|rad|m/s|Hz|ms|s|m|N|%)(?![\w/]))|(?<=N) (?=m\b)")
"""A space that a title never breaks at: between a number and its unit, and inside N m."""


def _title(what: str, label: str | None, conditions: str | None) -> str:
    """The figure's title, wrapped at :data:`TITLE_WIDTH` characters but never inside a
    quantity ("300 N m" stays on one line: its spaces do not break while wrapping)."""
    title = what + (f" ({label})" if label else "") + (f" — {conditions}" if conditions else "")
    lines = textwrap.wrap(_UNIT.sub("\u00a0", title), TITLE_WIDTH, break_on_hyphens=False)
    return "\n".join(lines).replace("\u00a0", " ")  # no-break spaces only while wrapping


_ACCENTS = {"\u0302": r"\hat", "\u0303": r"\tilde", "\u0307": r"\dot", "\u0308": r"\ddot"}
_ACCENTED = re.compile("(\\w)([\u0302\u0303\u0307\u0308]+)")


def math_label(text: str) -> str:
    """``text`` for a figure: every letter with combining accents (θ̃, θ̃̇, τ̇, in the order they
    are written) as mathtext, ``$\\dot{\\tilde{θ}}$``, and the rest as it is. The metrics' symbols
    are written in Unicode for the terminal and the report; matplotlib (below 3.11) draws a
    combining accent beside its letter, not over it, so a plain θ̃ would read as θ."""

    def accented(m: re.Match) -> str:
        out = m.group(1)
        for mark in m.group(2):
            out = f"{_ACCENTS[mark]}{{{out}}}"
        return f"${out}$"

    return _ACCENTED.sub(accented, text)


BLANK_TICKS = 10
"""Major ticks :func:`blank` makes on each axis (a linear axis has at most 7 with :func:`_finish`'s
locator, a log axis up to 10)."""


def blank() -> Figure:
    """An empty figure as every figure of this module starts: :data:`FIGSIZE` at :data:`DPI`,
    an Agg canvas and its renderer, a 2x2 grid of panels, each axis with :data:`BLANK_TICKS`
    major ticks already made. ``figure2(..., fig=blank())`` draws exactly what ``figure2(...)``
    draws; a process that waits for results makes one beforehand (ticks and panels are a
    quarter of a figure's cost), and each worker it forks draws into its own copy
    (:mod:`gvc_pin.figure_workers`)."""
    layout = ConstrainedLayoutEngine(w_pad=0.04, h_pad=0.04, wspace=0.02, hspace=0.04)
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout=layout)
    FigureCanvasAgg(fig).get_renderer()
    fig.subplots(2, 2)
    for ax in fig.axes:
        ax.xaxis.get_major_ticks(BLANK_TICKS)
        ax.yaxis.get_major_ticks(BLANK_TICKS)
    return fig


def _is_blank(fig: Figure) -> bool:
    return (
        len(fig.axes) == 4
        and not fig.texts
        and isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
        and all(not ax.lines and not ax.texts and not ax.get_title() and ax.get_legend() is None for ax in fig.axes)
    )


def _new_figure(title: str, fig: Figure | None = None) -> tuple[Figure, list[Axes]]:
    """A new figure (:func:`blank`), or ``fig`` when it is one, titled."""
    if fig is None:
        fig = blank()
    elif not _is_blank(fig):
        raise ValueError("fig must be an empty figure of plots.blank(); draw each figure into its own")
    fig.suptitle(title, fontsize=14)
    return fig, list(fig.axes)


def _mark_t_f(ax: Axes, t_f: float | None) -> None:
    if t_f is None:
        return
    ax.axvline(t_f, **TF_STYLE, gid="t_f")
    ax.text(t_f, 0.98, TF_MARK, transform=ax.get_xaxis_transform(), va="top", ha="left", color="0.3")


def _time_axes(ax: Axes, panel: Panel, t_f: float | None, log: bool = False) -> None:
    ax.set_gid("time")  # a panel over time: --t-range sets its x range (:func:`set_time_range`)
    _texts(ax, panel)
    if log:
        ax.set_yscale("log")
    ax.grid(True, which="major", alpha=0.3)
    _mark_t_f(ax, t_f)


def _texts(ax: Axes, panel: Panel) -> None:
    """The title and axis labels of a panel, as :func:`typeset_ahead` typesets them."""
    ax.set_title(panel.title, fontsize=TITLE_SIZE)
    ax.set_xlabel(panel.xlabel)
    ax.set_ylabel(panel.ylabel)


def _missing(ax: Axes, title: str, what: str) -> None:
    """An empty panel with a note saying which run it needs."""
    ax.set_title(title, fontsize=TITLE_SIZE)
    ax.text(0.5, 0.5, f"no {what} run\n(run gvc-sim with the paper's controllers)", transform=ax.transAxes)
    ax.texts[-1].set(ha="center", va="center", color="0.4", gid="missing")
    ax.set_xticks([])
    ax.set_yticks([])


def _legend(ax: Axes, handles: list | None = None) -> None:
    """The legend outside the axes, right of it, in columns of at most LEGEND_ROWS entries."""
    if handles is None:
        handles = [h for h, label in zip(*ax.get_legend_handles_labels(), strict=True) if label]
    if handles:
        ax.legend(
            handles=handles,
            fontsize=LEGEND_SIZE,
            ncol=math.ceil(len(handles) / LEGEND_ROWS),
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            borderaxespad=0.0,
            columnspacing=1.0,
            handlelength=2.2,
        )


def _proxy(ax: Axes, label: str, **style) -> Line2D:
    """A legend-only entry (no data): e.g. which line style is which series."""
    (proxy,) = ax.plot([], [], color="0.3", label=label, gid="legend", **style)
    return proxy


def _series(ax: Axes, t: np.ndarray, y: np.ndarray, **style) -> Line2D:
    """One curve y(t), decimated."""
    (line,) = ax.plot(*decimate(t, y), **style)
    return line


def _joint_series(
    ax: Axes, t: np.ndarray, y: np.ndarray, symbol: str, style: dict | None = None, label: bool = True
) -> list[Line2D]:
    """One line per joint k of ``y`` (rows = steps), in its joint colour, labelled
    :func:`joint_entry` of ``symbol`` (a key of :data:`JOINT_SYMBOLS`)."""
    colors = joint_colors(y.shape[1])
    return [
        _series(ax, t, y[:, k], color=colors[k], label=joint_entry(symbol, k + 1) if label else None, **(style or {}))
        for k in range(y.shape[1])
    ]


def _limits(ax: Axes, limit: np.ndarray | None, colors: list[str]) -> list[Line2D]:
    """±L_k of each joint as horizontal lines in the joint's colour, with one legend entry."""
    if limit is None:
        return []
    for k, value in enumerate(limit):
        if np.isfinite(value):
            for sign in (1.0, -1.0):
                ax.axhline(sign * value, color=colors[k], **LIMIT_STYLE, gid="limit")
    return [_proxy(ax, ENTRIES["torque_limit"], **LIMIT_STYLE)]


def _look(r: SimulationResult, paper_index: int) -> dict:
    """Label, colour and line style of one of the paper's pair (index 0: GVC, solid; 1: CL, dashed)."""
    s = style(r.controller, paper_index)
    return {"label": s.label, "color": s.color, **(GVC_LINE, CL_LINE)[paper_index]}


def _both(ax: Axes, gvc: SimulationResult | None, classical: SimulationResult | None, field: str, log: bool) -> None:
    """A scalar series of both controllers (a norm of :data:`NORMS`): GVC solid, CL dashed, each in its colour."""
    for index, r in enumerate((gvc, classical)):
        if r is not None:
            y, look = getattr(r, field), _look(r, index)
            _series(ax, r.t, _positive(y) if log else y, **{**look, "label": f"{NORMS[field]}, {look['label']}"})
    _legend(ax)


def _first(*results: SimulationResult | None) -> SimulationResult:
    for r in results:
        if r is not None:
            return r
    raise ValueError("give at least one result (gvc or classical)")


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def power_of_ten(x: float, pos: int | None = None) -> str:
    """A log axis's tick label at a power of ten as plain text, 10⁻³ (no mathtext to typeset),
    and nothing between the powers."""
    if not x > 0:
        return ""
    e = math.log10(x)
    return "10" + str(round(e)).translate(_SUPERSCRIPT) if abs(e - round(e)) < 1e-9 else ""


def _finish(fig: Figure) -> Figure:
    """The cheap ticks of a drawn figure: linear axes have at most five tick intervals (ticks
    are most of a draw), and log axes spanning more than :data:`MINOR_DECADES` decades keep
    their major ticks only, labelled as plain text (:func:`power_of_ten`)."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "linear" and isinstance(axis.get_major_locator(), AutoLocator):
                axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
        if ax.get_yscale() == "log":
            lo, hi = ax.get_ylim()
            if lo > 0 and hi / lo > 10**MINOR_DECADES:
                ax.yaxis.set_minor_locator(NullLocator())
                ax.yaxis.set_major_formatter(FuncFormatter(power_of_ten))
    return fig


# --- the paper's figures ------------------------------------------------------------------------


def figure2(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Figure 2: (a) desired trajectories θ_d,k and velocities θ̇_d,k; (b) joint position errors
    θ̃_k of the GVC controller; (c) the same for the classical (CL) one, on the y-range of (b);
    (d) ‖θ̃‖ of both, log scale.

    ``t_f`` (end of the motion) defaults to :func:`infer_t_f`; ``label`` and ``conditions`` are
    added to the title.
    """
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    title = _title("Figure 2: trajectories and joint position errors", label, _conditions(conditions, gvc, classical))
    fig, (a, b, c, d) = _new_figure(title, fig)
    n = ref.v_des.shape[1]
    theta_d, theta_label = ref.q_des, "q_des"
    if ref.q_des.shape[1] != n:  # continuous joints (cos, sin): show the joint angle travelled instead
        from scipy.integrate import cumulative_trapezoid  # here: scipy.integrate takes 0.4 s to import

        theta_d = cumulative_trapezoid(ref.v_des, ref.t, axis=0, initial=0.0)
        theta_label = "q_travelled"

    pa, pb, pc, pd = PANELS["figure2"]
    _time_axes(a, pa, t_f)
    solid = _joint_series(a, ref.t, theta_d, theta_label)
    _joint_series(a, ref.t, ref.v_des, "v_des", {"linestyle": "--"})
    _legend(a, [*solid, _proxy(a, joint_entry("v_des", "k"), linestyle="--")])

    if gvc is not None and classical is not None:
        b.sharey(c)  # before drawing: the shared autoscale holds both controllers' errors
    for ax, r, panel, what in ((b, gvc, pb, "GVC"), (c, classical, pc, "classical")):
        if r is None:
            _missing(ax, panel.title, what)
            continue
        _time_axes(ax, panel, t_f)
        _joint_series(ax, r.t, r.e, "e")
        ax.axhline(0.0, color="0.6", linewidth=0.8, gid="zero")
        _legend(ax)

    _time_axes(d, pd, t_f, log=True)
    _both(d, gvc, classical, "e_norm", log=True)
    return _finish(fig)


def figure3(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Figure 3: (a) ‖θ̃̇‖ of both controllers, log scale; (b) joint torques τ_k, GVC (solid) and
    CL (dashed, thin), with the torque limits ±L_k when the run has them; (c) quasi-velocities
    u_k = (Υ⁻¹ θ̇)_k of the GVC run (eq. 3) with its joint velocities θ̇_k dotted; (d) the
    elements N_k of N = Υᵀ M Υ (eq. 4)."""
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    what = "Figure 3: velocity errors, torques, quasi-velocities and N"
    fig, (a, b, c, d) = _new_figure(_title(what, label, _conditions(conditions, gvc, classical)), fig)
    n = ref.tau.shape[1]
    colors = joint_colors(n)

    pa, pb, pc, pd = PANELS["figure3"]
    _time_axes(a, pa, t_f, log=True)
    _both(a, gvc, classical, "ev_norm", log=True)

    which = {(True, True): "GVC (solid) and CL (dashed, thin)", (True, False): "GVC", (False, True): "CL"}
    _time_axes(b, pb._replace(title=f"{pb.title}, {which[gvc is not None, classical is not None]}"), t_f)
    handles = []
    if gvc is not None:
        handles += _joint_series(b, gvc.t, gvc.tau, "tau", {"linewidth": 1.6})
    if classical is not None:
        style_cl = {"linestyle": "--", "linewidth": 0.9} if gvc is not None else {"linestyle": "--"}
        lines = _joint_series(b, classical.t, classical.tau, "tau_cl", style_cl, label=gvc is None)
        if gvc is None:
            handles += lines
    if gvc is not None and classical is not None:
        handles += [
            _proxy(b, _look(gvc, 0)["label"], linewidth=1.6),
            _proxy(b, _look(classical, 1)["label"], linestyle="--", linewidth=0.9),
        ]
    handles += _limits(b, torque_limit((gvc, classical), n), colors)
    _legend(b, handles)

    if gvc is None or gvc.u is None:
        _missing(c, "(c) quasi-velocities u, GVC", "GVC")
        _missing(d, "(d) elements of N, GVC", "GVC")
        return _finish(fig)
    _time_axes(c, pc, t_f)
    solid = _joint_series(c, gvc.t, gvc.u, "u", {"linewidth": 1.8})
    _joint_series(c, gvc.t, gvc.v, "v", {"linestyle": ":", "linewidth": 1.4})
    _legend(c, [*solid, _proxy(c, joint_entry("v", "k"), linestyle=":", linewidth=1.4)])

    _time_axes(d, pd, t_f)
    _joint_series(d, gvc.t, gvc.N, "N")
    _legend(d)
    return _finish(fig)


def figure4(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Figure 4: (a) ‖Υ⁻¹‖₂ of the GVC run with the line 1 (Remark 3); (b) phase curves per joint,
    CL joint velocity v_k (dashed) and GVC quasi-velocity u_k (solid) against θ̃_k, the state at
    t_f marked; (c) kinetic energy ½ N_k u_k² of each quasi-velocity and the total K (eq. 7), GVC;
    (d) total kinetic energy of both controllers, log scale."""
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    what = "Figure 4: transformation norm, phase curves and kinetic energy"
    fig, (a, b, c, d) = _new_figure(_title(what, label, _conditions(conditions, gvc, classical)), fig)
    n = ref.e.shape[1]  # velocity coordinates: nq > nv with continuous joints
    colors = joint_colors(n)
    has_gvc = gvc is not None and gvc.u is not None

    pa, pb, pc, pd = PANELS["figure4"]
    if gvc is not None and has_gvc:
        _time_axes(a, pa, t_f)
        _series(a, gvc.t, gvc.yinv_norm, **{**_look(gvc, 0), "label": ENTRIES["yinv_norm"]})
        a.axhline(1.0, color="k", linewidth=1.0, linestyle="-.", label=ENTRIES["one"], gid="one")
        a.set_ylim(bottom=min(0.9, float(np.nanmin(gvc.yinv_norm)) - 0.05))
        _legend(a)
    else:
        _missing(a, pa.title, "GVC")

    _texts(b, pb)
    b.grid(True, alpha=0.3)
    b.xaxis.set_major_locator(MaxNLocator(nbins=6))  # errors print long (-0.175): fewer ticks, none overlap
    handles: list[Line2D] = []
    for r, y_name, line_style, sym in ((gvc, "u", "-", "u"), (classical, "v", "--", "v_cl")):
        if r is None or (y := getattr(r, y_name)) is None:
            continue
        i_f = None if t_f is None else r.index(t_f)
        lines: list[Line2D] = []
        for k in range(n):
            rows = decimate_path(r.e[:, k], y[:, k])
            lines += b.plot(
                r.e[rows, k],
                y[rows, k],
                color=colors[k],
                linestyle=line_style,
                linewidth=1.5,
                label=joint_entry(sym, k + 1),
            )
            if i_f is not None:
                b.plot(r.e[i_f, k], y[i_f, k], "o", color=colors[k], markersize=4, gid="t_f")
        handles += lines if not handles else [_proxy(b, joint_entry(sym, "k"), linestyle=line_style, linewidth=1.5)]
    if t_f is not None:
        handles.append(b.plot([], [], "o", color="0.3", markersize=4, label=ENTRIES["at_t_f"], gid="legend")[0])
    _legend(b, handles)

    if gvc is not None and has_gvc:
        _time_axes(c, pc, t_f)
        _joint_series(c, gvc.t, gvc.quasi_kinetic_energy, "quasi_kinetic_energy")
        total = gvc.quasi_kinetic_energy.sum(axis=1)
        _series(c, gvc.t, total, color="k", linewidth=2.2, label=ENTRIES["total_K"], gid="total")
        _legend(c)
    else:
        _missing(c, r"(c) kinetic energy $\frac{1}{2}N_k u_k^2$, GVC", "GVC")

    _time_axes(d, pd, t_f, log=True)
    _both(d, gvc, classical, "kinetic_energy", log=True)
    return _finish(fig)


# --- any number of controllers ------------------------------------------------------------------


def comparison(
    results: Mapping[str, SimulationResult],
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Every controller of a run: (a) ‖θ̃‖, (b) ‖θ̃̇‖ and (c) the kinetic energy K (eq. 7), log
    scales, and (d) the torque norm ‖τ‖, each controller in its colour and label of
    :func:`gvc_pin.controllers.style` and a line style of :data:`DASHES`. With torque
    limits |τ_k| <= L_k, (d) shows ‖L‖, the largest ‖τ‖ they allow."""
    if not results:
        raise ValueError("no results to plot; run at least one controller")
    runs = list(results.values())
    t_f = _end_of_motion(runs[0], t_f)
    what = f"Comparison of {len(runs)} controller{'s' if len(runs) > 1 else ''}: errors, kinetic energy and torque"
    fig, (a, b, c, d) = _new_figure(_title(what, label, _conditions(conditions, *runs)), fig)
    pa, pb, pc, pd = PANELS["comparison"]
    panels = ((a, "e_norm", pa), (b, "ev_norm", pb), (c, "kinetic_energy", pc))
    for ax, _, panel in panels:
        _time_axes(ax, panel, t_f, log=True)
    _time_axes(d, pd, t_f)
    for index, (name, r) in enumerate(results.items()):
        s = style(name, index)
        line = {"color": s.color, "label": s.label, "linewidth": 1.6, "linestyle": DASHES[index % len(DASHES)]}
        for ax, field, _ in panels:
            _series(ax, r.t, _positive(getattr(r, field)), **line)
        _series(d, r.t, np.linalg.norm(r.tau, axis=1), **line)
    limit = torque_limit(runs, runs[0].tau.shape[1])
    if limit is not None and np.all(np.isfinite(limit)):
        d.axhline(
            float(np.linalg.norm(limit)), color="0.3", **LIMIT_STYLE, gid="limit", label=ENTRIES["torque_norm_limit"]
        )
    for ax in (a, b, c, d):
        _legend(ax)
    return _finish(fig)


def taskspace(
    results: Mapping[str, SimulationResult],
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """The task-space frame of every controller of a run (results with ``x`` and ``x_des``, see
    :mod:`gvc_pin.taskspace`): its desired path (black) and each controller's, seen from above
    (a, x-y), the side (b, x-z) and the front (c, y-z), and (d) ‖x_d − x‖ over time, log scale."""
    runs = [r for r in results.values() if r.x is not None and r.x_des is not None]
    if not runs:
        raise ValueError("no task-space positions to plot; give results of gvc_pin.scenario.run")
    ref = runs[0]
    x_des = ref.x_des
    assert x_des is not None  # runs holds the results with a task-space path only
    t_f = _end_of_motion(ref, t_f)
    what = f"Task space: the path of frame {ref.frame!r} and its error" if ref.frame else "Task space"
    fig, (a, b, c, d) = _new_figure(_title(what, label, _conditions(conditions, *runs)), fig)
    pa, pb, pc, pd = PANELS["taskspace"]
    views = ((a, 0, 1, pa), (b, 0, 2, pb), (c, 1, 2, pc))
    for ax, i, j, panel in views:
        _texts(ax, panel)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        keep = decimate_path(x_des[:, i], x_des[:, j])
        ax.plot(x_des[keep, i], x_des[keep, j], color="black", linewidth=2.4, label=ENTRIES["desired"])
    _time_axes(d, pd, t_f, log=True)
    for index, (name, r) in enumerate(results.items()):
        if r.x is None:
            continue
        s = style(name, index)
        line: dict[str, Any] = {"color": s.color, "label": s.label, "linewidth": 1.4}
        line["linestyle"] = DASHES[index % len(DASHES)]
        for ax, i, j, _ in views:
            keep = decimate_path(r.x[:, i], r.x[:, j])
            ax.plot(r.x[keep, i], r.x[keep, j], **line)
        _series(d, r.t, _positive(np.linalg.norm(r.x_des - r.x, axis=1)), **line)
    for ax in (a, b, c, d):
        _legend(ax)
    return _finish(fig)


FIGURES = {"figure2": figure2, "figure3": figure3, "figure4": figure4}


def figures(
    results: Mapping[str, SimulationResult],
    t_f: float | None = None,
    label: str | None = None,
    conditions: str | None = None,
    names: Sequence[str] | None = None,
    t_range: tuple[float, float] | None = None,
    blanks: Sequence[Figure] = (),
) -> dict[str, Figure]:
    """The figures of the results of :func:`gvc_pin.scenario.run`: Figures 2-4 when both of the
    paper's controllers (:data:`gvc_pin.controllers.PAPER_CONTROLLERS`) were run, always the
    :func:`comparison` of every controller, and the :func:`taskspace` figure when the results
    carry their frame's positions (only those in ``names`` when given). The first figures are
    drawn into ``blanks`` (figures of :func:`blank`, one each, in order), the others into new ones."""
    if not results:
        raise ValueError("no results to plot; run at least one controller")
    if label is None:  # the robot's name, also for results read back from files
        label = next((r.robot for r in results.values() if getattr(r, "robot", "")), None)
    classical_name, gvc_name = PAPER_CONTROLLERS  # the paper's pair: (classical law eq. 8, GVC law eq. 10)
    wanted = figure_names(results) if names is None else [n for n in figure_names(results) if n in names]
    out = {}
    for i, name in enumerate(wanted):
        kw: dict[str, Any] = {"t_f": t_f, "label": label, "conditions": conditions}
        kw["fig"] = blanks[i] if i < len(blanks) else None
        if name == "comparison":
            out[name] = comparison(results, **kw)
        elif name == "taskspace":
            out[name] = taskspace(results, **kw)
        else:
            out[name] = FIGURES[name](results[gvc_name], results[classical_name], **kw)
        if t_range is not None:
            set_time_range(out[name], t_range)
    return out


def set_time_range(fig: Figure, t_range: tuple[float, float]) -> Figure:
    """Show the time panels of ``fig`` over [t0, t1] only (``--t-range``): a long run's motion
    fills the panel instead of a sliver of it. Each panel's y range is fitted to what it shows."""
    t0, t1 = map(float, t_range)
    if not t0 < t1:
        raise ValueError(f"t_range must be (t0, t1) with t0 < t1, got {t_range}")
    for ax in fig.axes:
        if ax.get_gid() != "time":
            continue
        ax.set_xlim(t0, t1)
        shown = [
            y[(x >= t0) & (x <= t1)]
            for line in ax.get_lines()
            if line.get_gid() is None and len(x := np.asarray(line.get_xdata(), dtype=float)) > 1
            for y in [np.asarray(line.get_ydata(), dtype=float)]
        ]
        values = np.concatenate(shown) if shown else np.array([])
        values = values[np.isfinite(values) & ((values > 0) if ax.get_yscale() == "log" else True)]
        if values.size and ax.get_shared_y_axes().get_siblings(ax) == [ax]:
            lo, hi = float(values.min()), float(values.max())
            if ax.get_yscale() == "log":
                ax.set_ylim(lo / 1.5, hi * 1.5)
            elif hi > lo:
                pad = 0.05 * (hi - lo)
                ax.set_ylim(lo - pad, hi + pad)
    return fig


def save_figures(
    results: Mapping[str, SimulationResult],
    out_dir: str | Path,
    fmt: str = "png",
    t_f: float | None = None,
    label: str | None = None,
    dpi: int = DPI,
    conditions: str | None = None,
    names: Sequence[str] | None = None,
    t_range: tuple[float, float] | None = None,
    blanks: Sequence[Figure] = (),
) -> list[Path]:
    """Write the :func:`figures` as ``out_dir/<name>.<fmt>`` (``figure2``-``figure4`` when the
    paper's pair was run, ``comparison`` always), or only those in ``names``; returns the paths.
    Each figure is made (the first ones into ``blanks``, see :func:`figures`), written
    (:func:`write_figure`) and let go before the next."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; choose one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    wanted = figure_names(results) if names is None else [n for n in figure_names(results) if n in names]
    for i, name in enumerate(wanted):
        kw: dict[str, Any] = {"t_f": t_f, "label": label, "conditions": conditions, "t_range": t_range}
        (fig,) = figures(results, names=(name,), blanks=blanks[i : i + 1], **kw).values()
        paths.append(write_figure(fig, out / f"{name}.{fmt}", fmt, dpi))
    return paths


PAD = 0.04
"""Inches of free space around each panel with its texts, and the figure's edge (:func:`place`)."""


def place(fig: Figure) -> bool:
    """Lay out a grid of panels (``fig.subplots``) and its title in one measurement of their
    texts, as the constrained layout does in two: each panel's extent with its ticks, labels,
    title and outside legend (``get_tightbbox``) gives the margins of its row and column, and
    equal panels fill the rest, :data:`PAD` apart. Returns False (nothing changed) for figures
    that are not such a grid, or whose texts leave no room for the panels."""
    specs = [ax.get_subplotspec() for ax in fig.axes]
    if not specs or any(spec is None for spec in specs):
        return False
    grids = {spec.get_gridspec() for spec in specs if spec is not None}
    cells = [(spec.rowspan, spec.colspan) for spec in specs if spec is not None]
    if len(grids) != 1 or any(len(rows) != 1 or len(cols) != 1 for rows, cols in cells):
        return False
    nrows, ncols = next(iter(grids)).get_geometry()
    at = [(rows.start, cols.start) for rows, cols in cells]
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]  # an Agg canvas (_new_figure)
    width, height, pad = fig.bbox.width, fig.bbox.height, PAD * fig.dpi
    left, right, top, bottom = np.zeros(ncols), np.zeros(ncols), np.zeros(nrows), np.zeros(nrows)
    held = [ax for ax in fig.axes if _hold_title(ax)]
    lift: dict[Axes, float] = {}
    with _ticks_once(fig):
        for ax, (r, c) in zip(fig.axes, at, strict=True):
            box, outer = ax.get_window_extent(renderer), ax.get_tightbbox(renderer, bbox_extra_artists=_unclipped(ax))
            if outer is None:
                continue
            lift[ax] = _title_lift(ax, renderer) if ax in held else 0.0
            if lift[ax]:
                outer = Bbox.union([outer, ax.title.get_window_extent(renderer).translated(0.0, lift[ax])])
            left[c], right[c] = max(left[c], box.x0 - outer.x0), max(right[c], outer.x1 - box.x1)
            top[r], bottom[r] = max(top[r], outer.y1 - box.y1), max(bottom[r], box.y0 - outer.y0)
    title = next((t for t in fig.texts if fig.get_suptitle() and t.get_text() == fig.get_suptitle()), None)
    head = pad
    if title is not None:
        title.set(y=1.0 - pad / height, verticalalignment="top")
        head += title.get_window_extent(renderer).height + pad
    gap = 2 * pad
    w = (width - 2 * pad - left.sum() - right.sum() - gap * (ncols - 1)) / ncols
    h = (height - head - pad - top.sum() - bottom.sum() - gap * (nrows - 1)) / nrows
    if w < 0.2 * width / ncols or h < 0.2 * height / nrows:
        for ax in held:  # left to the layout engine: matplotlib places the titles again
            ax._autotitlepos = True  # type: ignore[attr-defined]
        return False
    x0 = pad + np.concatenate([[0.0], np.cumsum(left + w + right + gap)[:-1]]) + left
    y1 = height - head - np.concatenate([[0.0], np.cumsum(top + h + bottom + gap)[:-1]]) - top
    _drop_layout_engine(fig)
    for ax, (r, c) in zip(fig.axes, at, strict=True):
        ax.set_position((x0[c] / width, (y1[r] - h) / height, w / width, h / height))
        if lift.get(ax):
            ax.title.set_y(1.0 + lift[ax] / h)
    return True


@contextmanager
def _ticks_once(fig: Figure) -> Iterator[None]:
    """While ``fig`` is measured or drawn, each axis works out its ticks, and the extents of
    their labels, once for as long as its view limits and its panel's place stay as they are.
    matplotlib's ``Axis._update_ticks`` (locator, formatter, every tick's position and text) is
    otherwise run again for each spine's extent (its tick marks) and for the axis label's
    position, five times an axis in a measurement and three times in a draw, and the labels'
    extents twice in each: about a sixth of a figure's cost. Limits or a panel that move in
    between (a layout engine's passes, a caller's change) are seen, and the ticks worked out
    again. Within another ``_ticks_once`` of the same figure it leaves the axes to that one."""
    axes = [
        (ax, axis)
        for ax in fig.axes
        for axis in ax._axis_map.values()  # type: ignore[attr-defined]
        if "_update_ticks" not in vars(axis)  # not already kept by an enclosing _ticks_once
    ]
    for ax, axis in axes:
        state = functools.partial(_tick_state, ax, axis)
        ticks = _while_same(axis._update_ticks, state)
        boxes = _while_same(axis._get_ticklabel_bboxes, state)
        axis._update_ticks, axis._get_ticklabel_bboxes = ticks, boxes
    try:
        yield
    finally:
        for _, axis in axes:
            del axis._update_ticks, axis._get_ticklabel_bboxes


def _tick_state(ax: Axes, axis: Axis) -> tuple:
    """What an axis's ticks and their labels' extents depend on: its view limits and its panel's
    place in the figure (its length and where it is)."""
    return (*axis.get_view_interval(), *ax.bbox.bounds)


def _while_same(compute: Callable[..., Any], state: Callable[[], tuple]) -> Callable[..., Any]:
    """``compute`` called again only when its arguments (by identity) or ``state()`` change."""
    last: list = [None, None]

    def call(*args):
        key = (state(), *map(id, args))
        if last[0] != key:
            last[0], last[1] = key, compute(*args)
        return last[1]

    return call


def _unclipped(ax: Axes) -> list:
    """The artists of ``ax`` that can reach outside it (legends, texts): not those clipped to the
    panel (the data lines), whose extents need not be measured. matplotlib's own list keeps them:
    it compares their clip box with the panel's exactly, and the two differ by rounding."""
    panel = ax.bbox.extents

    def clipped(a) -> bool:
        box = a.get_clip_box() if a.get_clip_on() else None
        return box is not None and bool(np.allclose(box.extents, panel))

    return [a for a in ax.get_default_bbox_extra_artists() if not clipped(a)]


def _hold_title(ax: Axes) -> bool:
    """Keep the title of a panel at the panel's top while :func:`place` measures it, and place it
    afterwards (:func:`_title_lift`): matplotlib's own placement measures the y axis a second
    time (for its offset text) in every measurement and draw, an eighth of a figure's cost.
    Only a title matplotlib places (not one given a ``y``) of a panel with nothing above it (no
    top ticks or label, no twin or child panels); panels keep their sizes afterwards, so it
    stays where :func:`_title_lift` puts it."""
    top = ax.xaxis.get_ticks_position() in ("top", "unknown") or ax.xaxis.get_label_position() == "top"
    alone = not ax.child_axes and ax._twinned_axes.get_siblings(ax) == [ax]  # type: ignore[attr-defined]
    side_titles = ax._left_title.get_text() or ax._right_title.get_text()  # type: ignore[attr-defined]
    if top or not alone or side_titles or not getattr(ax, "_autotitlepos", None):
        return False
    ax._autotitlepos = False  # type: ignore[attr-defined]  # what set_title(y=...) sets, without resetting the title's style
    ax.title.set_y(1.0)
    return True


def _title_lift(ax: Axes, renderer) -> float:
    """Pixels that matplotlib raises a held title (:func:`_hold_title`) above the top of its
    panel (``Axes._update_title_position``, done here once from the y axis just measured): clear
    of the axis's offset text (e.g. "1e-5") where the two would overlap, else 0. The title and
    the offset text sit a fixed number of points above the panel, so the lift in pixels holds
    for the panel's final size; the title is left at the top (y = 1)."""
    title, offset = ax.title, ax.yaxis.offsetText
    if not title.get_text() or not offset.get_text():
        return 0.0
    bb, box = offset.get_tightbbox(renderer), title.get_tightbbox(renderer)
    if bb is None or box is None or Bbox.intersection(box, bb) is None:
        return 0.0
    top = bb.ymax
    if title.get_window_extent(renderer).ymin >= top:
        return 0.0
    x = title.get_position()[0]
    title.set_position((x, ax.transAxes.inverted().transform((0, top))[1]))
    if title.get_window_extent(renderer).ymin < top:  # as matplotlib: once more, from where it landed
        y = ax.transAxes.inverted().transform((0.0, 2 * top - title.get_window_extent(renderer).ymin))[1]
        title.set_position((x, y))
    lifted = (title.get_position()[1] - 1.0) * ax.bbox.height
    title.set_position((x, 1.0))
    return float(lifted)


def _drop_layout_engine(fig: Figure) -> None:
    """No layout engine at all, not even the placeholder that ``"none"`` leaves: ``savefig``
    lays out a figure with an engine in one rendering-free draw before the one it writes,
    which costs as much CPU as the layout itself."""
    with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)


def write_figure(fig: Figure, path: Path, fmt: str = "png", dpi: float | None = None) -> Path:
    """Write ``fig`` to ``path``, drawn once: a grid of panels laid out by :func:`place` (one
    measurement of the texts), any other figure by its layout engine, once; then the engine is
    removed (:func:`_drop_layout_engine`), so ``savefig`` draws the figure once, not twice.
    Ticks are worked out once a draw (:func:`_ticks_once`); PNGs are written by
    :func:`write_png`."""
    if dpi is not None and dpi != fig.dpi:
        fig.set_dpi(dpi)
    engine = fig.get_layout_engine()
    if engine is not None and not (isinstance(engine, ConstrainedLayoutEngine) and place(fig)):
        engine.execute(fig)
        _drop_layout_engine(fig)
    with _ticks_once(fig):
        if fmt == "png":
            write_png(fig, path)
        else:
            fig.savefig(path, format=fmt)
    return path


def write_png(fig: Figure, path: Path) -> None:
    """Draw ``fig`` with Agg and write it as PNG, as ``savefig`` does (its metadata and
    resolution), compressed lightly (zlib level 1: a fifth of the encoding time for files about
    a third larger) and without the alpha channel when every pixel is opaque (as every figure
    of this package is): Pillow filters and compresses a quarter fewer bytes, a third of the
    encoding time."""
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    image = Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
    if rgba[..., 3].min() == 255:
        image = image.convert("RGB")  # Pillow's own: a third of the time of a copy from numpy's strided view
    info = PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    image.save(path, format="png", compress_level=1, dpi=(fig.dpi, fig.dpi), pnginfo=info)


def legend_texts(joints: int, controllers: Sequence[str]) -> set[str]:
    """The legend entries of :data:`LEGENDS` that the figures of a run of ``controllers`` (names,
    in run order) on an arm of ``joints`` velocity coordinates show: Figures 2-4 only when the run
    has both of the paper's controllers (then with their labels), the comparison and the
    task-space figure with every controller's label."""
    labels = [style(name, index).label for index, name in enumerate(controllers)]
    paper = [style(name).label for name in PAPER_CONTROLLERS if name in controllers]
    texts: set[str] = set()
    for name in (*figure_names(dict.fromkeys(controllers)), "taskspace"):
        legend, shown = LEGENDS[name], paper if name in PAPER_FIGURES else labels
        texts |= {joint_entry(key, k) for key in legend.joints for k in range(1, joints + 1)}
        texts |= {f"{NORMS[key]}, {label}" for key in legend.norms for label in shown}
        texts |= {joint_entry(key, "k") for key in legend.any_joint} | {ENTRIES[key] for key in legend.entries}
        texts |= set(shown)
    return texts


def typeset_ahead(
    fig: Figure, stop: Callable[[], bool] = lambda: False, joints: int = 0, controllers: Sequence[str] = ()
) -> int:
    """Typeset every title and axis label of :data:`PANELS` (and the t_f mark) with the renderer
    of ``fig``, a :func:`blank`, as the figures' own texts are typeset, and keep them there: a
    figure drawn into ``fig``, or into a forked copy of it, finds them typeset (matplotlib keeps
    a renderer's text extents and its last formulas, see :func:`keep_formulas`) and its fonts
    loaded. Given the run's number of ``joints`` and its ``controllers``, also the legend entries
    its figures will show (:func:`legend_texts`). The process of
    :func:`gvc_pin.figure_workers.prestart` does this while it waits for the results, formulas
    first (they cost most); it stops as soon as ``stop()`` is true (the results came). Returns
    how many texts it typeset."""
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]  # an Agg canvas (blank)
    sizes = {"title": TITLE_SIZE, "xlabel": rcParams["axes.labelsize"], "ylabel": rcParams["axes.labelsize"]}
    texts = {(TF_MARK, rcParams["font.size"])}
    texts |= {(text, sizes[role]) for panels in PANELS.values() for p in panels for role, text in p._asdict().items()}
    if joints:
        texts |= {(text, LEGEND_SIZE) for text in legend_texts(joints, controllers)}
    done = 0
    for text, size in sorted(texts, key=lambda ts: (not is_math_text(ts[0]), str(ts))):
        if stop():
            break
        Text(0.0, 0.0, text, fontsize=size, figure=fig).get_window_extent(renderer)
        done += 1
    return done


def keep_formulas(size: int = FORMULAS_KEPT) -> None:
    """Let matplotlib keep the last ``size`` formulas it typeset in this process (its own cache
    of them keeps 50, and forgets what it held when this changes it). The figure process of
    :mod:`gvc_pin.figure_workers` calls this before :func:`typeset_ahead`: the paper run's
    figures show 55 formulas."""
    from matplotlib.mathtext import MathTextParser

    cached = MathTextParser._parse_cached  # type: ignore[attr-defined]  # matplotlib's lru_cache of parsed formulas
    if hasattr(cached, "__wrapped__") and cached.cache_parameters().get("maxsize") != size:
        MathTextParser._parse_cached = functools.lru_cache(size)(cached.__wrapped__)  # type: ignore[attr-defined]


__all__ = [
    "ENTRIES",
    "FORMATS",
    "JOINT_SYMBOLS",
    "LEGENDS",
    "MAX_POINTS",
    "NORMS",
    "PANELS",
    "Legend",
    "Panel",
    "blank",
    "comparison",
    "decimate",
    "decimate_path",
    "figure2",
    "figure3",
    "figure4",
    "figure_names",
    "figures",
    "infer_t_f",
    "joint_colors",
    "joint_entry",
    "keep_formulas",
    "legend_texts",
    "math_label",
    "place",
    "save_figures",
    "set_time_range",
    "taskspace",
    "torque_limit",
    "typeset_ahead",
    "write_figure",
    "write_png",
]
