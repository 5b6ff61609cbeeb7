"""Studies: many gvc-sim runs from one TOML file (``gvc-study``), one tidy table of metrics.

* :mod:`~gvc_pin.study.spec`: the study file -> the runs (grid, zip, random draws);
* :mod:`~gvc_pin.study.runner`: one run in-process -> rows (:func:`run_point`);
* :mod:`~gvc_pin.study.execute`: local processes or a Dask cluster, resumable;
* :mod:`~gvc_pin.study.store`: the study directory and its table (:func:`load`);
* :mod:`~gvc_pin.study.figures`: heatmaps and distributions of the table;
* :mod:`~gvc_pin.study.cli`: the ``gvc-study`` command.
"""

from .runner import run_point
from .spec import Study, StudyError, parse, read
from .store import load

__all__ = ["Study", "StudyError", "load", "parse", "read", "run_point"]
