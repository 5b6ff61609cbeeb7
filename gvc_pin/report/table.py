"""The comparison table of a run: the numbers of every controller (:func:`summarize`, also what
summary.json holds) and their text table (:func:`format_table`), the best value of each row marked."""

from __future__ import annotations

import unicodedata

import numpy as np

from ..controllers import PAPER_CONTROLLERS
from ..metrics import METRICS, SYMBOLS, metrics
from ..result import SimulationResult
from ..scenario import Scenario

REPORT_TIMES = (0.5, 1.0, 1.5, 2.0, 3.0)
"""The times (s) at which the table and summary.json give ‖θ̃‖, ‖θ̃̇‖ and K (and always the end of the run)."""


def summarize(results: dict[str, SimulationResult], scenario: Scenario, t_f: float | None = None) -> dict:
    """The numbers of the comparison table and of summary.json, by controller: ‖θ̃‖, ‖θ̃̇‖ and K
    at the report times (recorded rows nearest to them), the metrics of :mod:`gvc_pin.metrics`
    ("after t_f": ``t_f``, default the scenario's), and the controller's parameters."""
    t_f = scenario.t_f if t_f is None else t_f
    out = {}
    for name, r in results.items():
        times = [t for t in REPORT_TIMES if t <= r.t[-1] + 1e-9]
        if not times or times[-1] < r.t[-1] - 1e-9:
            times.append(float(r.t[-1]))  # always report the end of the run
        row = {
            "label": r.label,
            "at": {
                f"{t:g}": {
                    "e_norm": float(r.e_norm[r.index(t)]),
                    "ev_norm": float(r.ev_norm[r.index(t)]),
                    "kinetic_energy": float(r.kinetic_energy[r.index(t)]),
                }
                for t in times
            },
            "metrics": metrics(r, t_f),
            "max_abs_tau": np.abs(r.tau).max(axis=0).tolist(),
            "status": r.status,
            "params": dict(r.params),
            "wall_time_s": r.wall_time,
        }
        if r.yinv_norm is not None:
            row["min_yinv_norm"] = float(r.yinv_norm.min())
        out[name] = row
    return out


QUANTITIES = (("e_norm", "‖θ̃‖", "rad"), ("ev_norm", "‖θ̃̇‖", "rad/s"), ("kinetic_energy", "K", "J"))
METRIC_ROWS = tuple(
    (key, SYMBOLS[key], METRICS[key][0])
    for key in (
        "e_int",
        "e2_int",
        "e_rms_after_tf",
        "e_max_after_tf",
        "effort",
        "chattering",
        "saturated_fraction",
        "settling_time",
        "x_err_final",
        "x_err_max_after_tf",
        "x_err_rms",
    )
)
"""The second block of the table: metrics of :mod:`gvc_pin.metrics` shown when present."""


def _width(text: str) -> int:
    """Terminal columns of ``text`` (combining marks such as the tilde of θ̃ take none)."""
    return sum(0 if unicodedata.combining(c) else 1 for c in text)


def _pad(text: str, width: int, right: bool = False) -> str:
    fill = " " * max(0, width - _width(text))
    return fill + text if right else text + fill


ROUNDING = 1e-10
"""Values of one quantity closer than this times its scale in the run are equal as far as the
arithmetic can tell (the final error of an exact law is 1e-14 rad of a 0.4 rad error)."""


def best_of(vals: list[float | None], scale: float | None = None) -> float | None:
    """The smallest value when it is smaller than every other by more than rounding
    (:data:`ROUNDING` of ``scale``, by default the largest value), else ``None``: no best."""
    finite = sorted(v for v in vals if v is not None and np.isfinite(v))
    if len(finite) < 2:
        return None
    scale = max(abs(finite[0]), abs(finite[-1])) if scale is None else scale
    return finite[0] if finite[1] - finite[0] > ROUNDING * scale else None


def _cells(vals: list[float | None], fmt: str, scale: float | None = None) -> list[str]:
    """Cells of one row, ``*`` on the best (smallest) value when it is best by more than rounding
    and prints differently (:func:`best_of`)."""
    best = best_of(vals, scale)
    if best is not None and sum(format(v, fmt) == format(best, fmt) for v in vals if v is not None) > 1:
        best = None
    return ["—  " if v is None else format(v, fmt) + (" *" if v == best else "  ") for v in vals]


def format_table(summary: dict) -> str:
    """The comparison table: one column per controller, ``*`` on the smallest (best) value of
    each error, energy and metric row, and the ratio CL/GVC when the paper's two laws both ran."""
    names = list(summary)
    paired = all(p in summary for p in PAPER_CONTROLLERS)
    rows: list[tuple[str, str, list[str], str]] = []  # (t, quantity, cells, ratio)
    scales = {  # a quantity's scale: its largest value in the table
        key: max(abs(v) for n in names for at in summary[n]["at"].values() if np.isfinite(v := at.get(key, 0.0)))
        for key, _, _ in QUANTITIES
    }
    for t in summary[names[0]]["at"]:
        for i, (key, symbol, unit) in enumerate(QUANTITIES):
            vals = [summary[n]["at"].get(t, {}).get(key) for n in names]
            ratio = _ratio(summary, t, key) if paired else ""
            cells = _cells(vals, ".4e", scales[key])
            rows.append((_time(float(t)) if i == 0 else "", f"{symbol} [{unit}]", cells, ratio))
        rows.append(("", "", [], ""))
    for key, symbol, unit in METRIC_ROWS:
        vals = [summary[n].get("metrics", {}).get(key) for n in names]
        if all(v is None for v in vals):
            continue
        fmt = ".3f" if key in ("saturated_fraction", "settling_time") else ".4e"
        rows.append(("", f"{symbol} [{unit}]", _cells(vals, fmt), ""))
    rows.append(("", "", [], ""))
    nv = len(summary[names[0]]["max_abs_tau"])
    for k in range(nv):
        cells = [
            f"{summary[n]['max_abs_tau'][k]:.2f}  " if len(summary[n]["max_abs_tau"]) > k else "—  " for n in names
        ]
        rows.append(("peak" if k == 0 else "", f"|τ_{k + 1}| [N m]", cells, ""))
    if any("min_yinv_norm" in summary[n] for n in names):
        cells = [f"{summary[n]['min_yinv_norm']:.4f}  " if "min_yinv_norm" in summary[n] else "—  " for n in names]
        rows.append(("min", "‖Υ⁻¹‖₂ [-]", cells, ""))

    header = ("t [s]", "quantity", [summary[n].get("label", n) + "  " for n in names], "CL/GVC" if paired else "")
    w_t, w_q = 5, max(_width(r[1]) for r in [*rows, header])
    w_c = [max(_width(r[2][j]) for r in [*rows, header] if r[2]) for j in range(len(names))]

    def line(t: str, q: str, cells: list[str], ratio: str) -> str:
        parts = [_pad(t, w_t, right=True), _pad(q, w_q)]
        parts += [_pad(c, w, right=True) for c, w in zip(cells or [""] * len(names), w_c, strict=True)]
        if paired:
            parts.append(_pad(ratio, 6, right=True))
        return "  ".join(parts).rstrip()

    lines = [line(*header), line("-" * w_t, "-" * w_q, ["-" * w for w in w_c], "-" * 6 if paired else "")]
    lines += [line(*r) for r in rows]
    while lines[-1] == "":
        lines.pop()
    if len(names) > 1:
        lines.append("* the smallest (best) value" + ("; CL/GVC > 1: GVC smaller" if paired else ""))
    return "\n".join(lines)


def _time(t: float) -> str:
    return f"{t:.1f}" if round(t, 1) == t else f"{t:g}"


def _ratio(summary: dict, t: str, key: str) -> str:
    cl, gvc = (summary[p]["at"].get(t, {}).get(key) for p in PAPER_CONTROLLERS)
    return f"{cl / gvc:.2f}" if cl is not None and gvc else "—"
