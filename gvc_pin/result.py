"""The result of one closed-loop run: a small immutable type, apart from the loop that fills it.

A :class:`SimulationResult` holds every recorded array (one row per recorded step), the
controller's own recorded quantities (``recorded``, each a :class:`~gvc_pin.controllers.Recorded`
with name, unit and meaning), and what describes the run: the step, the conditions the controller
met (noise, seed, torque limit, control rate), the start state and the trajectory. It is strict:
an unknown attribute raises ``AttributeError``; the recorded quantities code reads are
properties of known names (``u``, ``N``, ...: ``None`` when the controller does not record them),
the others are in ``recorded``. Files are written and read by :mod:`gvc_pin.io`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import Recorded

if TYPE_CHECKING:
    from .engine.conditions import Conditions


class SimulationDiverged(RuntimeError):
    """The closed loop blew up: the message names the time and the joint; ``result`` is the
    partial run up to the failure."""

    def __init__(self, t: float, joint: str, reason: str, result: SimulationResult | None = None):
        self.t, self.joint, self.reason, self.result = t, joint, reason, result
        super().__init__(
            f"simulation diverged at t = {t:.4g} s in joint {joint!r}: {reason}; "
            "lower --dt or the gains, or check the robot's inertias"
        )


ARRAYS = ("t", "q", "v", "q_des", "v_des", "tau", "tau_cmd", "e", "e_norm", "ev_norm", "kinetic_energy")
"""The arrays every result has, one row per recorded step."""


def _recorded(name: str):
    """A property answering the recorded quantity ``name`` (its values), None when not recorded."""

    def get(self: SimulationResult) -> np.ndarray | None:
        rec = self.recorded.get(name)
        return None if rec is None else rec.values

    return property(get, doc=f"The recorded quantity {name!r} (``recorded[{name!r}].values``), None if not recorded.")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run, every array with one row per recorded step from t = 0.

    ``e`` is θ̃ = θ_d ⊖ θ; ``tau`` the torque the actuators applied at the start of each step and
    ``tau_cmd`` the one the controller commanded (the same array without torque limits).
    ``recorded`` holds the controller's own quantities (u, N, ... for GVC), each a
    :class:`~gvc_pin.controllers.Recorded` with name, unit and meaning; the known ones are also
    properties (``result.u``, ``None`` when the controller does not record it). ``status`` is
    ``"ok"`` or ``"diverged"`` (then the arrays end at the failure and ``message`` says where).
    Arrays are read-only. Rows are every ``record_every``-th RK4 step of ``dt`` (and the last).
    ``x`` and ``x_des`` are the world positions of ``frame`` at θ and θ_d (m; see
    :mod:`gvc_pin.taskspace`), ``None`` until a run attaches them. ``conditions`` (sensor noise
    and its seed, torque limit, control rate as ``control_every``), ``q0``, ``v0`` and
    ``trajectory`` (its table, ``spec()``) say how the run was made (``None`` for a result read
    back from a file that does not record them).
    """

    controller: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    e_norm: np.ndarray
    ev_norm: np.ndarray
    kinetic_energy: np.ndarray
    tau_cmd: np.ndarray | None = None
    recorded: Mapping[str, Recorded] = field(default_factory=dict)
    label: str = ""
    robot: str = ""
    joint_names: tuple[str, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)
    dt: float = 0.0
    sampled: bool = False
    record_every: int = 1
    status: str = "ok"
    message: str = ""
    wall_time: float = field(default=0.0, compare=False)
    x: np.ndarray | None = None
    x_des: np.ndarray | None = None
    frame: str = ""
    conditions: Conditions | None = None
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    trajectory: Mapping[str, Any] | None = None

    u = _recorded("u")
    N = _recorded("N")
    nu = _recorded("nu")
    yinv_norm = _recorded("yinv_norm")
    quasi_kinetic_energy = _recorded("quasi_kinetic_energy")
    nu_kinetic_energy = _recorded("nu_kinetic_energy")
    C_u = _recorded("C_u")
    a_hat = _recorded("a_hat")
    param_error = _recorded("param_error")

    def __post_init__(self) -> None:
        if self.tau_cmd is None:
            object.__setattr__(self, "tau_cmd", self.tau)
        if not self.label:
            object.__setattr__(self, "label", self.controller)
        for name in ARRAYS:
            getattr(self, name).flags.writeable = False
        for r in self.recorded.values():
            r.values.flags.writeable = False
        for name in ("x", "x_des", "q0", "v0"):
            if getattr(self, name) is not None:
                getattr(self, name).flags.writeable = False

    @property
    def success(self) -> bool:
        return self.status == "ok"

    @property
    def limited(self) -> bool:
        """Whether the applied torque differs from the commanded one (a torque limit was reached)."""
        return self.tau_cmd is not self.tau and not np.array_equal(np.asarray(self.tau_cmd), self.tau)

    def index(self, t: float) -> int:
        """Row of the recorded step nearest to time t."""
        return int(np.argmin(np.abs(self.t - t)))

    def columns(self, task_space: bool = True) -> dict[str, np.ndarray]:
        """The table of the result, name -> 1-D array (:func:`gvc_pin.io.csv.columns`)."""
        from .io.csv import columns

        return columns(self, task_space)

    def metadata(self, task_space: bool = True) -> dict[str, Any]:
        """What the CSV's first line records besides the columns (:func:`gvc_pin.io.csv.metadata`)."""
        from .io.csv import metadata

        return metadata(self, task_space)

    def to_csv(self, path: str | Path, task_space: bool = False) -> Path:
        """Write the result as CSV (:func:`gvc_pin.io.csv.write`)."""
        from .io import write

        return write(self, path, "csv", task_space=task_space)

    def to_pandas(self):
        """The CSV columns as a pandas DataFrame indexed by t."""
        import pandas as pd

        return pd.DataFrame(self.columns()).set_index("t")


__all__ = ["ARRAYS", "SimulationDiverged", "SimulationResult"]
