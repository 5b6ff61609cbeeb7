"""Which figures a run has, by name: known without drawing them (and without matplotlib), so the
command's own process and the figure workers (:mod:`gvc_pin.figure_workers`) agree with
:mod:`gvc_pin.plots` on what is drawn."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .controllers import PAPER_CONTROLLERS

PAPER_FIGURES = ("figure2", "figure3", "figure4")
"""The paper's Figures 2-4, drawn when both of its controllers ran."""
FIGURE_NAMES = (*PAPER_FIGURES, "comparison", "taskspace")
"""Every figure a run can have, in the order :func:`figure_names` gives them."""


def figure_names(results: Mapping[str, Any]) -> list[str]:
    """The names of the figures :func:`gvc_pin.plots.figures` makes of these results, in order:
    Figures 2-4 when both of the paper's controllers ran, the comparison always, the task-space
    figure when the results carry their frame's positions."""
    paired = all(name in results for name in PAPER_CONTROLLERS)
    task = any(getattr(r, "x", None) is not None for r in results.values())
    drawn = {*(PAPER_FIGURES if paired else ()), "comparison", *(("taskspace",) if task else ())}
    return [name for name in FIGURE_NAMES if name in drawn]


__all__ = ["FIGURE_NAMES", "PAPER_FIGURES", "figure_names"]
