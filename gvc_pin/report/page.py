"""One self-contained ``report.html`` of a run or a study, to open offline or send by e-mail.

:func:`report_html` assembles the page from what the run already made: its header, the
comparison table, the metrics with their definitions (:data:`gvc_pin.metrics.METRICS`), the
figures inline (PNG as data URIs, SVG as markup; PDFs are linked beside the page), the 3-D
replay of :func:`gvc_pin.view.html` embedded in an ``<iframe srcdoc>``, the configuration and the
command that repeats it. The page loads nothing from the network: no scripts or styles but its
own, no fonts, no remote images. :func:`write_report` writes it.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..metrics import METRICS, SYMBOLS

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1200px;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; }
pre { background: #f6f8fa; padding: 0.8em; overflow-x: auto; font-size: 0.85em; line-height: 1.3; }
table.metrics { border-collapse: collapse; font-size: 0.9em; }
table.metrics th, table.metrics td { border: 1px solid #ddd; padding: 0.3em 0.6em; text-align: left; }
table.metrics td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1.5em 0; } figure img, figure svg { max-width: 100%; height: auto; border: 1px solid #eee; }
iframe.replay { width: 100%; aspect-ratio: 16 / 9; border: 1px solid #ddd; }
nav a { margin-right: 1em; }
"""


@dataclass(frozen=True)
class Report:
    """What a report shows. ``metrics`` maps a controller's label to its metrics (by the names of
    :data:`gvc_pin.metrics.METRICS`); ``figures`` are files (PNG, SVG inline; others linked);
    ``replay`` is the 3-D page's HTML, ``configuration`` any JSON-able mapping."""

    title: str
    header: str
    table: str
    command: str
    metrics: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    figures: Sequence[Path] = ()
    replay: str | None = None
    configuration: Mapping[str, Any] = field(default_factory=dict)
    notes: Sequence[str] = ()


def _figure(path: Path) -> str:
    name = html.escape(path.stem)
    if path.suffix == ".png":
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        body = f'<img alt="{name}" src="data:image/png;base64,{data}">'
    elif path.suffix == ".svg":
        text = path.read_text(encoding="utf-8")
        body = text[text.find("<svg") :]  # the markup itself, without the XML prolog
    else:
        body = f'<a href="{html.escape(path.name)}">{html.escape(path.name)}</a> (beside this page)'
    return f'<figure id="{name}">{body}<figcaption>{name}</figcaption></figure>'


def _number(value: Any) -> str:
    if isinstance(value, float):
        return "NaN" if value != value else f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_number(v) for v in value)
    return html.escape(str(value))


def metrics_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """The metrics as an HTML table: symbol, unit, definition and one column per controller."""
    names = list(metrics)
    head = "".join(f"<th>{html.escape(n)}</th>" for n in names)
    rows = []
    for key, (unit, meaning) in METRICS.items():
        if not any(key in metrics[n] for n in names):
            continue
        cells = "".join(f'<td class="num">{_number(metrics[n].get(key, ""))}</td>' for n in names)
        symbol = html.escape(SYMBOLS.get(key, key))
        rows.append(
            f"<tr><td>{symbol}<br><code>{key}</code></td><td>{html.escape(unit)}</td>"
            f"<td>{html.escape(meaning)}</td>{cells}</tr>"
        )
    return (
        '<table class="metrics"><thead><tr><th>metric</th><th>unit</th><th>definition</th>'
        f"{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )


def report_html(report: Report) -> str:
    """The page of ``report``, one string of HTML with everything inline."""
    e = html.escape
    sections = [("header", "Run", f"<pre>{e(report.header)}</pre>")]
    sections.append(("table", "Comparison", f"<pre>{e(report.table)}</pre>"))
    if report.metrics:
        note = (
            "<p>Defined once in <code>gvc_pin.metrics</code>, on the recorded steps; integrals by the trapezoid "
            "rule; θ̃ = θ_d ⊖ θ, T the end of the run, t_f the end of the reference motion, τ the applied torque.</p>"
        )
        sections.append(("metrics", "Metrics", note + metrics_table(report.metrics)))
    if report.figures:
        sections.append(("figures", "Figures", "".join(_figure(Path(p)) for p in report.figures)))
    if report.replay is not None:
        replay = (
            "<p>The 3-D replay (Open Controls → Animations → play; drag to orbit). It is embedded whole: "
            "it needs no network either.</p>"
            f'<iframe class="replay" title="3-D replay" srcdoc="{e(report.replay, quote=True)}"></iframe>'
        )
        sections.append(("replay", "3-D replay", replay))
    config = json.dumps(report.configuration, indent=2, ensure_ascii=False, default=str)
    sections.append(("configuration", "Configuration", f"<pre>{e(config)}</pre>"))
    sections.append(("repeat", "Repeat", f"<pre>{e(report.command)}</pre>"))
    nav = "".join(f'<a href="#{key}">{e(title)}</a>' for key, title, _ in sections)
    body = "".join(f'<section id="{key}"><h2>{e(title)}</h2>{content}</section>' for key, title, content in sections)
    notes = "".join(f"<p>{e(n)}</p>" for n in report.notes)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{e(report.title)}</title><style>{STYLE}</style></head>"
        f"<body><h1>{e(report.title)}</h1>{notes}<nav>{nav}</nav>{body}</body></html>\n"
    )


def write_report(report: Report, path: str | Path) -> Path:
    """Write :func:`report_html` to ``path`` (e.g. ``results/report.html``)."""
    path = Path(path)
    path.write_text(report_html(report), encoding="utf-8")
    return path


__all__ = ["Report", "metrics_table", "report_html", "write_report"]
