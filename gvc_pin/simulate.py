"""Closed-loop simulation: Pinocchio ABA forward dynamics integrated by fixed-step RK4.

:func:`simulate` is the one solver interface (in the spirit of ``scipy.integrate.solve_ivp``):
every option is checked before the integration starts, and it returns a
:class:`~gvc_pin.result.SimulationResult` with every recorded quantity, a status and a message.
On divergence it raises :class:`SimulationDiverged` carrying the partial run up to the failure
(or, with ``on_divergence="return"``, returns that partial run with ``success`` false).

The controller runs either at every RK4 stage (a continuous controller, as in Simulink; the
paper's setting) or at a fixed rate with a zero-order hold (``control_every`` steps per update;
``sampled=True`` is ``control_every=1``). Under a hold it reads θ and θ̇ through the sensor noise
of :class:`Conditions`; its torque is clipped to the torque limits before the plant feels it.
A controller with a state of its own (e.g. adaptive parameter estimates) has that state
integrated with the plant: by the same RK4 stages when continuous, with its rate held when
sampled. The loop is :mod:`gvc_pin.engine` (one run on the :class:`~gvc_pin.engine.backends.Single`
backend); this module checks the options and builds the result.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from .conditions import NOMINAL, Conditions
from .controllers import Controller
from .engine import loop
from .engine.backends import Single
from .engine.checks import Setup, check_runs, plants_of
from .engine.grid import CHUNK, MAX_STEPS, record_rows, time_grid
from .engine.recorder import Recorder, build_result
from .io.csv import CSV_MAGIC
from .plant import Plant
from .result import SimulationDiverged, SimulationResult, read_csv


def simulate(
    plant: pin.Model | Plant,
    controller: Controller,
    q0: np.ndarray,
    v0: np.ndarray | None = None,
    duration: float = 3.0,
    dt: float = 0.005,
    sampled: bool = False,
    progress: Callable[[float], None] | None = None,
    *,
    conditions: Conditions = NOMINAL,
    record_every: int = 1,
    max_steps: int = MAX_STEPS,
    on_divergence: str = "raise",
    diagnostics: bool = True,
) -> SimulationResult:
    """Integrate θ̈ = ABA(θ, θ̇, τ) from (q0, v0) for ``duration`` seconds with fixed-step RK4.

    ``plant`` is what is integrated (a model, or a :class:`~gvc_pin.plant.Plant` with joint
    friction); the controller keeps its own model. The controller runs at every RK4 stage, or,
    with ``sampled=True`` or ``conditions.control_every = k``, once every k steps with its
    torque held. Positions advance with ``pin.integrate``. The joints feel τ − D θ̇ (D =
    ``model.damping``; ABA does not apply it) less the plant's friction. Every
    ``record_every``-th step is recorded (and the last). BLAS runs on one thread, so the numbers
    do not depend on the machine's thread count. Raises :class:`SimulationDiverged` (with the
    partial result) when the state stops being finite or M stops being positive definite, unless
    ``on_divergence="return"``. ``diagnostics=False`` skips the controller's own recorded
    quantities (u, N, ...), which cost more than the run when only its metrics are wanted.
    """
    (plant,) = plants_of(plant, 1)
    if on_divergence not in ("raise", "return"):
        raise ValueError(f"on_divergence must be 'raise' or 'return', got {on_divergence!r}")
    setup = check_runs(
        plant.model, [controller], [conditions], q0, v0, (duration, dt, sampled), record_every, max_steps, single=True
    )
    result, failure = _integrate(plant, controller, setup, progress, diagnostics)
    if failure is None or on_divergence == "return":
        return result
    failure.result = result
    raise failure


def _integrate(
    plant: Plant, controller: Controller, setup: Setup, progress, diagnostics: bool
) -> tuple[SimulationResult, SimulationDiverged | None]:
    """The run on the single backend, on one BLAS thread: its result and its failure (None)."""
    (conditions,) = setup.conditions
    model, limited = plant.model, conditions.torque_limit is not None
    rec = Recorder(setup.rows, 1, model.nq, model.nv, controller.state_size, limited)
    backend = Single(plant, controller, setup.q[0], setup.v[0], conditions, rec, setup.t)
    start = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        failure = None
        try:
            loop.run(backend, setup.t, setup.every, progress, setup.method)
        except SimulationDiverged as exc:
            failure = exc
        except (ValueError, TypeError, RuntimeError, IndexError):  # a law of one's own returning the wrong shape?
            _check_torque_shape(controller, backend, float(setup.t[0]))
            raise
        wall_time = time.perf_counter() - start
        arrays = rec.run(0, limited)
        start_state = (setup.q[0], setup.v[0])
        result = build_result(
            plant, controller, setup.t, setup.rows, arrays, conditions, start_state, wall_time, failure, diagnostics
        )
    return result, failure


def _check_torque_shape(controller: Controller, backend: Single, t0: float) -> None:
    """A torque of one value per joint velocity, or a one-line ``ValueError`` naming the controller
    (a controller of one's own that returns the wrong shape would otherwise fail deep in numpy).
    Called only when the loop has failed: a run that works pays nothing for it."""
    nv = controller.model.nv
    shape = np.shape(controller.evaluate(t0, backend.q, backend.v, backend.x))
    if shape != (nv,):
        raise ValueError(
            f"controller {controller.name!r} returned a torque of shape {shape}, not ({nv},); "
            f"its torque() must return one value per joint velocity ({nv} values)"
        )


__all__ = [
    "CHUNK",
    "CSV_MAGIC",
    "MAX_STEPS",
    "NOMINAL",
    "Conditions",
    "SimulationDiverged",
    "SimulationResult",
    "read_csv",
    "record_rows",
    "simulate",
    "time_grid",
]
