"""The paper's Figures 2-4 for any run: four panels each, from simulation results only.

Each ``figureN(gvc, classical)`` takes the GVC and the classical :class:`SimulationResult` (either
may be ``None``) and returns a :class:`matplotlib.figure.Figure` with a 2x2 grid of axes, in the
order of the paper's captions (a, b, c, d), so it can be restyled in a notebook::

    fig = plots.figure2(results["gvc"], results["classical"], t_f=1.0)
    fig.axes[3].set_ylim(1e-4, 1)

Figures are made with ``Figure`` objects directly (no pyplot, no display, Agg canvas), so they
work headless and leave no global state. :func:`save_figures` writes all three.

Line styles follow the paper: joint k has colour Ck in every panel; the classical controller
(CL) is dashed, the GVC one solid. The end of the motion t_f is a dotted vertical line.
Artists that are not data carry a ``gid``: ``"t_f"`` (the t_f marks), ``"one"`` (the line 1 of
4(a)), ``"zero"``, ``"legend"`` (legend-only entries) and ``"missing"`` (the note in a panel whose
controller was not run). On log axes, values <= 0 (K and ‖θ̃̇‖ at rest, t = 0) are NaN, not drawn.

Not imported by ``import gvc_pin`` (matplotlib takes a while to import): ``from gvc_pin import plots``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter
from scipy.integrate import cumulative_trapezoid

from .simulate import SimulationResult

FORMATS = ("png", "pdf", "svg")
FIGSIZE = (12.0, 9.0)
"""Inches; at DPI this is 1440 x 1080 pixels."""
DPI = 120
GRID = {"left": 0.065, "right": 0.985, "bottom": 0.06, "top": 0.915, "wspace": 0.2, "hspace": 0.3}
"""Fixed margins (a layout engine would triple the drawing time; set one to restyle freely)."""
GVC_STYLE = {"color": "C0", "linestyle": "-", "linewidth": 1.8}
CL_STYLE = {"color": "C3", "linestyle": "--", "linewidth": 1.8}
TF_STYLE = {"color": "0.45", "linestyle": ":", "linewidth": 1.2}


# --- helpers --------------------------------------------------------------------------------


def _new_figure(title: str) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, gridspec_kw=GRID).ravel().tolist()
    fig.suptitle(title, fontsize=14, y=0.985)
    return fig, axes


def _color(k: int) -> str:
    return f"C{k % 10}"


def _positive(y: np.ndarray) -> np.ndarray:
    """y with the non-positive values as NaN (not drawn on a log axis, same length)."""
    y = np.asarray(y, dtype=float)
    return np.where(y > 0, y, np.nan)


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


def _mark_t_f(ax: Axes, t_f: float | None) -> None:
    if t_f is None:
        return
    ax.axvline(t_f, **TF_STYLE, gid="t_f")
    ax.text(t_f, 0.98, r" $t_f$", transform=ax.get_xaxis_transform(), va="top", ha="left", color="0.3")


def _time_axes(ax: Axes, title: str, ylabel: str, t_f: float | None, log: bool = False) -> None:
    ax.set_title(title, fontsize=11)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(NullFormatter())  # decades only: labels stay short
    ax.grid(True, which="major", alpha=0.3)
    _mark_t_f(ax, t_f)


def _missing(ax: Axes, title: str, what: str) -> None:
    """An empty panel with a note saying which run it needs."""
    ax.set_title(title, fontsize=11)
    ax.text(0.5, 0.5, f"no {what} run\n(run gvc-sim with --controller both)", transform=ax.transAxes)
    ax.texts[-1].set(ha="center", va="center", color="0.4", gid="missing")
    ax.set_xticks([])
    ax.set_yticks([])


def _legend(ax: Axes, n: int = 1) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, ncol=max(1, min(4, (n + 3) // 4)), loc="best", framealpha=0.85)


def _joint_series(
    ax: Axes, t: np.ndarray, y: np.ndarray, symbol: str, style: dict | None = None, label: bool = True
) -> None:
    """One line per joint k of ``y`` (rows = steps), colour Ck, labelled ``symbol.format(k=k)`` (mathtext)."""
    for k in range(y.shape[1]):
        ax.plot(t, y[:, k], color=_color(k), label=f"${symbol.format(k=k + 1)}$" if label else None, **(style or {}))


def _both(
    ax: Axes, gvc: SimulationResult | None, classical: SimulationResult | None, field: str, symbol: str, log: bool
) -> None:
    """A scalar series of both controllers: GVC solid, CL dashed."""
    for r, style, name in ((gvc, GVC_STYLE, "GVC"), (classical, CL_STYLE, "CL")):
        if r is not None:
            y = getattr(r, field)
            ax.plot(r.t, _positive(y) if log else y, label=f"{symbol}, {name}", **style)
    _legend(ax)


def _first(*results: SimulationResult | None) -> SimulationResult:
    for r in results:
        if r is not None:
            return r
    raise ValueError("give at least one result (gvc or classical)")


def _title(number: int, what: str, label: str | None) -> str:
    return f"Figure {number}: {what}" + (f" ({label})" if label else "")


# --- the figures ----------------------------------------------------------------------------


def figure2(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
) -> Figure:
    """Figure 2: (a) desired trajectories θ_d,k and velocities θ̇_d,k; (b) joint position errors
    θ̃_k of the GVC controller; (c) the same for the classical (CL) one; (d) ‖θ̃‖ of both, log scale.

    ``t_f`` (end of the motion) defaults to :func:`infer_t_f`; ``label`` is added to the title.
    """
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    fig, (a, b, c, d) = _new_figure(_title(2, "trajectories and joint position errors", label))
    n = ref.v_des.shape[1]
    theta_d, theta_label = ref.q_des, r"\theta_{{d,{k}}}"
    if ref.q_des.shape[1] != n:  # continuous joints (cos, sin): show the joint angle travelled instead
        theta_d = cumulative_trapezoid(ref.v_des, ref.t, axis=0, initial=0.0)
        theta_label = r"\theta_{{d,{k}}} - \theta_{{d,{k}}}(0)"

    _time_axes(
        a,
        "(a) desired trajectories (solid) and joint velocities (dashed)",
        r"$\theta_d$ [rad], "
        r"$\dot\theta_d$ [rad/s]",
        t_f,
    )
    _joint_series(a, ref.t, theta_d, theta_label)
    _joint_series(a, ref.t, ref.v_des, r"\dot\theta_{{d,{k}}}", {"linestyle": "--"})
    _legend(a, 2 * n)

    for ax, r, name, what in (
        (b, gvc, "(b) joint position errors, GVC", "GVC"),
        (c, classical, "(c) joint position errors, CL", "classical"),
    ):
        if r is None:
            _missing(ax, name, what)
            continue
        _time_axes(ax, name, r"$\tilde\theta_k = \theta_{d,k} - \theta_k$ [rad]", t_f)
        _joint_series(ax, r.t, r.e, r"\tilde\theta_{{{k}}}")
        ax.axhline(0.0, color="0.6", linewidth=0.8, gid="zero")
        _legend(ax, n)
    if gvc is not None and classical is not None:
        b.sharey(c)

    _time_axes(
        d, r"(d) joint position error norms $\|\tilde\theta\|$ (log scale)", r"$\|\tilde\theta\|$ [rad]", t_f, log=True
    )
    _both(d, gvc, classical, "e_norm", r"$\|\tilde\theta\|$", log=True)
    return fig


def figure3(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
) -> Figure:
    """Figure 3: (a) ‖θ̃̇‖ of both controllers, log scale; (b) joint torques τ_k, GVC (solid) and
    CL (dashed, thin); (c) quasi-velocities u_k = (Υ⁻¹ θ̇)_k of the GVC run (eq. 3) with its joint
    velocities θ̇_k dotted; (d) the elements N_k of N = Υᵀ M Υ (eq. 4)."""
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    fig, (a, b, c, d) = _new_figure(_title(3, "velocity errors, torques, quasi-velocities and N", label))
    n = ref.tau.shape[1]

    _time_axes(
        a,
        r"(a) joint velocity error norms $\|\dot{\tilde\theta}\|$ (log scale)",
        r"$\|\dot{\tilde\theta}\|$ [rad/s]",
        t_f,
        log=True,
    )
    _both(a, gvc, classical, "ev_norm", r"$\|\dot{\tilde\theta}\|$", log=True)

    which = {(True, True): "GVC (solid) and CL (dashed, thin)", (True, False): "GVC", (False, True): "CL"}
    _time_axes(b, f"(b) joint torques, {which[gvc is not None, classical is not None]}", r"$\tau_k$ [N m]", t_f)
    if gvc is not None:
        _joint_series(b, gvc.t, gvc.tau, r"\tau_{{{k}}}", {"linewidth": 1.6})
    if classical is not None:
        style = {"linestyle": "--", "linewidth": 0.9} if gvc is not None else {"linestyle": "--"}
        _joint_series(b, classical.t, classical.tau, r"\tau_{{{k}}}^{{CL}}", style, label=gvc is None)
    if gvc is not None and classical is not None:
        b.plot([], [], color="0.3", linewidth=1.6, label="GVC", gid="legend")
        b.plot([], [], color="0.3", linestyle="--", linewidth=0.9, label="CL", gid="legend")
    _legend(b, n + 2)

    if gvc is None or gvc.u is None:
        _missing(c, "(c) quasi-velocities u, GVC", "GVC")
        _missing(d, "(d) elements of N, GVC", "GVC")
        return fig
    _time_axes(
        c,
        r"(c) quasi-velocities $u_k$ (solid), joint velocities $\dot\theta_k$ (dotted), GVC",
        r"$u_k$, $\dot\theta_k$ [rad/s]",
        t_f,
    )
    _joint_series(c, gvc.t, gvc.u, "u_{{{k}}}", {"linewidth": 1.8})
    _joint_series(c, gvc.t, gvc.v, r"\dot\theta_{{{k}}}", {"linestyle": ":", "linewidth": 1.4})
    _legend(c, 2 * n)

    _time_axes(d, r"(d) elements $N_k$ of $N = \Upsilon^T M \Upsilon$, GVC", r"$N_k$ [kg m$^2$]", t_f)
    _joint_series(d, gvc.t, gvc.N, "N_{{{k}}}")
    _legend(d, n)
    return fig


def figure4(
    gvc: SimulationResult | None,
    classical: SimulationResult | None = None,
    t_f: float | None = None,
    label: str | None = None,
) -> Figure:
    """Figure 4: (a) ‖Υ⁻¹‖₂ of the GVC run with the line 1 (Remark 3); (b) phase curves per joint,
    CL joint velocity v_k (dashed) and GVC quasi-velocity u_k (solid) against θ̃_k, the state at
    t_f marked; (c) kinetic energy ½ N_k u_k² of each quasi-velocity and the total K (eq. 7), GVC;
    (d) total kinetic energy of both controllers, log scale."""
    ref = _first(gvc, classical)
    t_f = _end_of_motion(ref, t_f)
    fig, (a, b, c, d) = _new_figure(_title(4, "transformation norm, phase curves and kinetic energy", label))
    n = ref.e.shape[1]  # velocity coordinates: nq > nv with continuous joints
    has_gvc = gvc is not None and gvc.u is not None

    if has_gvc:
        _time_axes(a, r"(a) Euclidean norm $\|\Upsilon^{-1}\|_2$, GVC", r"$\|\Upsilon^{-1}\|_2$ [-]", t_f)
        a.plot(gvc.t, gvc.yinv_norm, label=r"$\|\Upsilon^{-1}\|_2$", **GVC_STYLE)
        a.axhline(1.0, color="k", linewidth=1.0, linestyle="-.", label="1", gid="one")
        a.set_ylim(bottom=min(0.9, float(np.nanmin(gvc.yinv_norm)) - 0.05))
        _legend(a)
    else:
        _missing(a, r"(a) Euclidean norm $\|\Upsilon^{-1}\|_2$, GVC", "GVC")

    b.set_title(r"(b) phase curves: $u_k$ of GVC (solid), $v_k = \dot\theta_k$ of CL (dashed)", fontsize=11)
    b.set_xlabel(r"joint position error $\tilde\theta_k$ [rad]")
    b.set_ylabel(r"$u_k$, $v_k$ [rad/s]")
    b.grid(True, alpha=0.3)
    for r, y_name, style, sym in ((gvc, "u", "-", "u"), (classical, "v", "--", "v")):
        y = None if r is None else getattr(r, y_name)
        if y is None:
            continue
        i_f = None if t_f is None else r.index(t_f)
        for k in range(n):
            b.plot(r.e[:, k], y[:, k], color=_color(k), linestyle=style, linewidth=1.5, label=f"${sym}_{{{k + 1}}}$")
            if i_f is not None:
                b.plot(r.e[i_f, k], y[i_f, k], "o", color=_color(k), markersize=4, gid="t_f")
    if t_f is not None:
        b.plot([], [], "o", color="0.3", markersize=4, label=r"at $t_f$", gid="legend")
    _legend(b, 2 * n)

    if has_gvc:
        _time_axes(
            c,
            r"(c) kinetic energy $\frac{1}{2}N_k u_k^2$ of each quasi-velocity and total $K$, GVC",
            "kinetic energy [J]",
            t_f,
        )
        _joint_series(c, gvc.t, gvc.quasi_kinetic_energy, r"\frac{{1}}{{2}}N_{{{k}}}u_{{{k}}}^2")
        c.plot(gvc.t, gvc.quasi_kinetic_energy.sum(axis=1), color="k", linewidth=2.2, label="$K$", gid="total")
        _legend(c, n + 1)
    else:
        _missing(c, r"(c) kinetic energy $\frac{1}{2}N_k u_k^2$, GVC", "GVC")

    _time_axes(d, "(d) kinetic energy of the manipulator (log scale)", "K [J]", t_f, log=True)
    _both(d, gvc, classical, "kinetic_energy", "$K$", log=True)
    return fig


FIGURES = {"figure2": figure2, "figure3": figure3, "figure4": figure4}


def figures(
    results: Mapping[str, SimulationResult], t_f: float | None = None, label: str | None = None
) -> dict[str, Figure]:
    """Figures 2-4 of the results of :func:`gvc_pin.scenario.run` (keys ``gvc``/``classical``)."""
    gvc, classical = results.get("gvc"), results.get("classical")
    if gvc is None and classical is None:
        raise ValueError(f"no gvc or classical result to plot (got {', '.join(results) or 'none'})")
    return {name: make(gvc, classical, t_f=t_f, label=label) for name, make in FIGURES.items()}


def save_figures(
    results: Mapping[str, SimulationResult],
    out_dir: str | Path,
    fmt: str = "png",
    t_f: float | None = None,
    label: str | None = None,
    dpi: int = DPI,
) -> list[Path]:
    """Write ``figure2``-``figure4`` as ``out_dir/figureN.<fmt>``; returns the paths."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; choose one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures(results, t_f=t_f, label=label).items():
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=dpi, format=fmt)
        paths.append(path)
    return paths


__all__ = ["FORMATS", "figure2", "figure3", "figure4", "figures", "infer_t_f", "save_figures"]
