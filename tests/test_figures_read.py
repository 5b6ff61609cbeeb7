"""Figures that read and never mislead: each check inspects the drawn figure (text extents on
the Agg renderer, artists and their labels), not the code that made it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _study_tables import grid_table
from test_plots import pair

from gvc_pin import plots
from gvc_pin.study.figures import by_axis, distributions, heatmaps


def _boxes(fig, texts):
    renderer = fig.canvas.get_renderer()
    return [t.get_window_extent(renderer) for t in texts if t.get_visible() and t.get_text().strip()]


def _overlapping(boxes, margin=1.0):
    """Pairs of boxes (pixels) that overlap by more than ``margin``."""
    return [
        (a, b)
        for i, a in enumerate(boxes)
        for b in boxes[i + 1 :]
        if min(a.x1, b.x1) - max(a.x0, b.x0) > margin and min(a.y1, b.y1) - max(a.y0, b.y0) > margin
    ]


def _tick_labels_overlap(fig, ax) -> list:
    fig.canvas.draw()
    return _overlapping(_boxes(fig, ax.get_xticklabels())) + _overlapping(_boxes(fig, ax.get_yticklabels()))


# --- heatmaps -----------------------------------------------------------------------------------


def test_heatmap_tick_labels_do_not_overlap_at_40_columns():
    df = grid_table(list(np.geomspace(1, 81, 12)), list(np.linspace(1.0, 40.0, 40)), controllers=("classical", "gvc"))
    fig = heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc"))
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == 3
    for ax in panels:
        assert not _tick_labels_overlap(fig, ax)
        assert 2 <= len([t for t in ax.get_xticklabels() if t.get_text()]) <= 10  # labelled, thinned


def test_diverged_cells_are_hatched_and_named_in_the_legend():
    df = grid_table([1, 9, 81], [3, 12, 48], diverged={(81, 48, "gvc"), (81, 12, "gvc")})
    fig = heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc"))
    gvc = next(ax for ax in fig.axes if ax.get_title() == "GVC (eq. 10)")
    hatched = [p for p in gvc.patches if p.get_gid() == "diverged"]
    assert sorted((p.get_x() + 0.5, p.get_y() + 0.5) for p in hatched) == [(1.0, 2.0), (2.0, 2.0)]  # (Λ, K_D) cells
    assert all(p.get_hatch() for p in hatched)
    ratio = next(ax for ax in fig.axes if "/" in ax.get_title())
    assert len([p for p in ratio.patches if p.get_gid() == "diverged"]) == 2  # no ratio where one diverged
    classical = next(ax for ax in fig.axes if ax.get_title() == "CL (eq. 8)")
    assert not classical.patches
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["diverged: no value (the closed loop blew up)"]


def test_heatmap_axes_carry_symbols_and_units_and_nqv_its_rate():
    df = grid_table([1, 9, 81], [3, 12], controllers=("classical", "gvc", "nqv"))
    fig = heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc"))
    by_title = {ax.get_title(): ax for ax in fig.axes if ax.images}
    for title, ax in by_title.items():
        assert ax.get_xlabel() == "Λ [1/s]"
        assert ax.get_ylabel() == ("$K_D$ [1/s]" if title == "NQV" else "$K_D$ [N m s/rad]")
    (bar,) = [ax for ax in fig.axes if ax.get_ylabel() == r"‖$\tilde{θ}$(T)‖ [rad]"]  # one colourbar: the symbol
    assert not bar.images


def test_no_study_figure_draws_a_combining_accent_outside_mathtext():
    """The metrics' symbols carry combining accents (θ̃, τ̇); matplotlib draws one beside its
    letter, so a figure writes them as mathtext (plots.math_label): every text of every kind of
    study figure, titles, axis and colourbar labels, legends and ticks."""
    import re

    from matplotlib.text import Text

    from gvc_pin.metrics import METRICS

    df = grid_table([1, 9, 81], [3, 12], controllers=("classical", "gvc", "nqv"))
    figures = [heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc")), by_axis(df, "e_final", "kd")]
    figures += [distributions(df, metric) for metric in METRICS if metric in df.columns]
    texts = [t.get_text() for fig in figures for t in fig.findobj(Text)]
    assert any("θ" in text for text in texts)  # the symbols are there, as mathtext
    outside = [re.sub(r"\$[^$]*\$", "", text) for text in texts]
    assert not [t for t in outside if re.search("[\u0300-\u036f]", t)]


def test_a_rate_and_a_torque_gain_share_no_axis():
    df = grid_table([1, 9, 81], [12], controllers=("classical", "gvc", "nqv"))
    fig = by_axis(df, "e_final", "kd")
    labels = {ax.get_xlabel(): [ln.get_label() for ln in ax.get_lines()] for ax in fig.axes}
    assert labels == {"$K_D$ [N m s/rad]": ["CL (eq. 8)", "GVC (eq. 10)"], "$K_D$ [1/s]": ["NQV"]}


def test_colourbar_labels_collide_with_nothing_and_stay_inside():
    df = grid_table([1, 2, 4, 9, 19, 39, 81], [3, 6, 12, 24, 48], diverged={(81, 48, "adaptive")})
    fig = heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc"))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    bars = [ax for ax in fig.axes if not ax.images]
    assert len(bars) == 2  # one for the controllers, one for the ratio
    panels = [ax.get_tightbbox(renderer) for ax in fig.axes if ax.images]
    for bar in bars:
        label = bar.yaxis.label.get_window_extent(renderer)
        assert not _overlapping([label, *panels])[: len(panels)]
        assert not any(_overlapping([label, p]) for p in panels)
        assert 0 <= label.x0 and label.x1 <= fig.bbox.width
    for i, a in enumerate(panels):  # no panel (with its ticks and labels) runs into another
        assert not any(_overlapping([a, b], margin=2.0) for b in panels[i + 1 :])


def test_box_plot_titles_count_runs_not_rows():
    from _study_tables import draws_table

    df = draws_table(40, controllers=("classical", "gvc", "nqv", "computed-torque"))
    assert len(df) == 160
    (ax,) = distributions(df, "e_final").axes
    assert "(40 runs, 4 controllers)" in ax.get_title()


# --- the paper's figures ------------------------------------------------------------------------


def test_titles_do_not_wrap_inside_a_unit():
    """Plain wrapping at 110 characters would break this title between "300 N" and "m"."""
    conditions = "payload 5 kg at tool, friction 0.5 |τ| ≤ 300 N m, noise σ = (0.0005 rad, 0.005 rad/s), at 200 Hz"
    fig = plots.figure2(*pair(3, 0.2, 0.2).values(), conditions=conditions, label="yasukawa")
    lines = fig.get_suptitle().replace("\u00a0", " ").splitlines()
    assert len(lines) > 1
    for quantity in ("5 kg", "300 N m", "0.0005 rad", "0.005 rad/s", "200 Hz"):
        assert any(quantity in line for line in lines), (quantity, lines)


def test_figure4b_ticks_do_not_overlap_with_many_joints():
    """The Panda's nine joints err over [-0.2, 0] rad: labels like -0.175 must not run together."""
    results = {name: dataclasses.replace(r, e=-np.abs(r.e)) for name, r in pair(9, 0.2, 0.2).items()}
    fig = plots.figure4(results["gvc"], results["classical"])
    assert not _tick_labels_overlap(fig, fig.axes[1])


def test_t_range_sets_the_time_range_of_every_time_panel():
    results = pair(2, 0.2, 0.2, steps=6001, duration=60.0)
    for name, fig in plots.figures(results, t_range=(0.0, 2.0)).items():
        for ax in fig.axes:
            if ax.get_xlabel() == "time t [s]":
                assert ax.get_xlim() == (0.0, 2.0), name
        if name == "figure4":
            assert fig.axes[1].get_xlim() != (0.0, 2.0)  # a phase plane has no time axis
    with pytest.raises(ValueError, match="t0 < t1"):
        plots.set_time_range(plots.comparison(results), (2.0, 1.0))


def test_t_range_from_the_command_line(tmp_path, capsys):
    from gvc_pin.cli import main

    from conftest import YASUKAWA

    assert main([str(YASUKAWA), "--duration", "0.2", "--t-range", "0,0.1", "--out", str(tmp_path), "-q"]) == 0
    with pytest.raises(SystemExit) as info:
        main([str(YASUKAWA), "--t-range", "1,0.5"])
    assert info.value.code == 2 and "give T0,T1 in s with 0 <= T0 < T1" in capsys.readouterr().err
