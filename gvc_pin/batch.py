"""Batched lock-step simulation (issue 13): B closed-loop runs that share the plant and the
controllers' model advance together; every RK4 stage is one batched evaluation of the control
law and one batched ABA (``pinocchio.abaInParallel`` on a ``ModelPool``).

:func:`simulate_batch` is law-agnostic: it asks each run's controller class for its batched
form (the class attribute ``batched``, declared by the class itself: see
:mod:`gvc_pin.controllers.batched`) and builds it from the runs' controllers, which may differ
in gains, trajectory and start state; each run has its own :class:`~gvc_pin.simulate.Conditions`
(torque limits, sensor noise and its seed) but all share the control rate. The arithmetic of a
run is that of :func:`gvc_pin.simulate.simulate`: the same loop and RK4 stepper
(:mod:`gvc_pin.engine`, here on the :class:`~gvc_pin.engine.backends.Batched` backend), the same
hold, the same noise stream (``default_rng(seed)``, one ``standard_normal(2 nv)`` per control
update), and each run's :class:`~gvc_pin.result.SimulationResult` built by the same function
(:func:`gvc_pin.engine.recorder.build_result`). A run of a batch therefore equals the run simulated
alone to rounding: abaInParallel works in Pinocchio's WORLD convention where ``pin.aba`` works in
LOCAL, and the batched factorization is numpy's Cholesky where the single law calls LAPACK's
``dpotrf`` through scipy, so they differ by some 1e-13 of each quantity's scale.

A run whose state stops being finite, or whose law fails (M not positive definite: the run's own
controller is asked at that state, and raises the single run's error), drops out with status
``"diverged"`` and the message of :class:`~gvc_pin.simulate.SimulationDiverged` (time, joint);
the others go on unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from .conditions import NOMINAL, Conditions
from .controllers import Controller
from .engine import loop
from .engine.backends import Batched
from .engine.checks import Setup, check_runs, plants_of
from .engine.grid import MAX_STEPS
from .engine.recorder import Recorder, build_result
from .plant import Plant
from .result import SimulationDiverged, SimulationResult

DEFAULT_THREADS = 1
"""Threads of the Pinocchio parallel calls. On the shared 2-core machine two OpenMP threads ran
the 1000-run study 5x slower than one (libgomp's active wait competes with the main thread and
the other processes); ``gvc-sim ROBOT --bench-batch`` times both."""


def batched_form(controller: Controller) -> type | None:
    """The batched law of the controller's class, when that class declares one itself (a
    subclass that changes the law runs alone until it declares its own)."""
    return type(controller).__dict__.get("batched")


def can_batch(controller: Controller) -> bool:
    """Whether the controller's runs can share a batch."""
    return batched_form(controller) is not None and controller.state_size == 0


@dataclass(frozen=True)
class BatchResult:
    """The runs of a batch, in the order given: ``results[i]`` as :func:`~gvc_pin.simulate.simulate`
    returns it with ``on_divergence="return"``, ``failures[i]`` the
    :class:`~gvc_pin.simulate.SimulationDiverged` of a diverged run (None otherwise);
    ``wall_time`` the integration's (without building the results)."""

    results: tuple[SimulationResult, ...]
    failures: tuple[SimulationDiverged | None, ...]
    wall_time: float


def simulate_batch(
    plant: pin.Model | Plant | Sequence[pin.Model | Plant],
    controllers: Sequence[Controller],
    q0: np.ndarray,
    v0: np.ndarray | None = None,
    duration: float = 3.0,
    dt: float = 0.005,
    sampled: bool = False,
    *,
    conditions: Conditions | Sequence[Conditions] = NOMINAL,
    record_every: int = 1,
    max_steps: int = MAX_STEPS,
    num_threads: int = DEFAULT_THREADS,
    mass: str = "crba",
    results: bool = True,
    diagnostics: bool = True,
) -> BatchResult:
    """Integrate B runs in lock step with fixed-step RK4, as :func:`gvc_pin.simulate.simulate`
    integrates one: run i has controller ``controllers[i]`` (all of one class that has a batched
    form, on one model, with one ordering), start state ``q0[i]``, ``v0[i]`` (zeros when None),
    conditions ``conditions[i]`` (or one :class:`~gvc_pin.simulate.Conditions` for all; the
    control rate must be shared) and plant ``plant[i]`` (or one plant for all). Runs of one plant
    advance by one ``abaInParallel`` per RK4 stage; runs whose plants differ (model error,
    payload, friction or another URDF per run: the controllers' nominal model, and so their
    batched law, is still shared) by one ``pin.aba`` per run, the call the single run makes.
    ``num_threads``: threads of the Pinocchio parallel calls;
    ``mass``: how the laws that factor M get it (``"crba"``, one CRBA per run, or ``"rnea"``, its
    columns from batched RNEA). ``results=False`` skips building the results (``results`` is
    then empty; for timing the integration); ``diagnostics=False`` builds them without the
    controllers' own recorded quantities (as :func:`~gvc_pin.simulate.simulate`). Every option is
    checked before the integration starts."""
    B = len(controllers)
    if B == 0:
        raise ValueError("simulate_batch needs at least one controller")
    plants = plants_of(plant, B)
    form = _batched_form(controllers)
    conds = [conditions] * B if isinstance(conditions, Conditions) else list(conditions)
    if len(conds) != B:
        raise ValueError(f"{len(conds)} conditions for {B} runs; give one or {B}")
    setup = check_runs(plants[0].model, controllers, conds, q0, v0, (duration, dt, sampled), record_every, max_steps)
    law = form(controllers, num_threads=num_threads, mass=mass)
    return _integrate(plants, controllers, law, setup, results, diagnostics)


def _batched_form(controllers: Sequence[Controller]) -> type:
    """The one batched law of the runs' controllers, or ``ValueError``."""
    forms = {batched_form(c) for c in controllers}
    if None in forms or any(c.state_size for c in controllers):
        names = sorted({c.name for c in controllers if not can_batch(c)})
        raise ValueError(f"controller(s) {', '.join(names)} have no batched form; simulate them alone")
    if len(forms) != 1:
        raise ValueError("the runs of a batch share one controller; give controllers of one class")
    (form,) = forms
    assert form is not None
    return form


def _integrate(plants, controllers, law, setup: Setup, results: bool, diagnostics: bool) -> BatchResult:
    """The runs on the batched backend, on one BLAS thread, and (with ``results``) their results."""
    B, model = len(controllers), plants[0].model
    limited = any(c.torque_limit is not None for c in setup.conditions)
    rec = Recorder(setup.rows, B, model.nq, model.nv, 0, limited)
    backend = Batched(plants, controllers, law, setup.q, setup.v, setup.conditions, rec, setup.t)
    start = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        loop.run(backend, setup.t, setup.every, method=setup.method)
        wall = time.perf_counter() - start
        runs = range(B) if results else range(0)
        built = tuple(_result(plants, controllers, setup, rec, backend, i, wall / B, diagnostics) for i in runs)
    return BatchResult(built, tuple(backend.failure), wall)


def _result(plants, controllers, setup: Setup, rec: Recorder, backend: Batched, i: int, wall: float, diagnostics: bool):
    cond = setup.conditions[i]
    arrays = rec.run(i, cond.torque_limit is not None)
    start = (setup.q[i], setup.v[i])
    return build_result(
        plants[i], controllers[i], setup.t, setup.rows, arrays, cond, start, wall, backend.failure[i], diagnostics
    )


__all__ = ["DEFAULT_THREADS", "BatchResult", "batched_form", "can_batch", "simulate_batch"]
