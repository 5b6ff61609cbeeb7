"""What a run reports: the comparison table, the descriptions gvc-sim prints, and the HTML page.

* :mod:`~gvc_pin.report.table`: the numbers of every controller (:func:`summarize`, also in
  summary.json) and their text table (:func:`format_table`);
* :mod:`~gvc_pin.report.console`: the run's description, the lists of robots, controllers and
  motions, the files written, the progress bar;
* :mod:`~gvc_pin.report.page`: one self-contained ``report.html`` of a run or a study
  (:class:`Report`, :func:`write_report`).
"""

from __future__ import annotations

from .console import Progress, list_controllers, list_robots, list_trajectories, ordinal
from .page import Report, metrics_table, report_html, write_report
from .table import METRIC_ROWS, QUANTITIES, REPORT_TIMES, ROUNDING, best_of, format_table, summarize

__all__ = [
    "METRIC_ROWS",
    "QUANTITIES",
    "REPORT_TIMES",
    "ROUNDING",
    "Progress",
    "Report",
    "best_of",
    "format_table",
    "list_controllers",
    "list_robots",
    "list_trajectories",
    "metrics_table",
    "ordinal",
    "report_html",
    "summarize",
    "write_report",
]
