"""The lock-step loop of B >= 1 runs over a backend (:mod:`gvc_pin.engine.backends`).

Each step k: the law at t_k on the state read through the sensor (continuous: at every RK4
stage; held: every ``every`` steps, its torque and state rate held), the row recorded, one RK4
step (:func:`~gvc_pin.engine.stepper.rk4`), then the backend's divergence check (a single run
raises :class:`~gvc_pin.result.SimulationDiverged`, a batch drops the runs that failed). After
the last step the law is evaluated once more at t_N for the last row.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from .stepper import Stepper, rk4


def run(b, t: np.ndarray, every: int, progress: Callable[[float], None] | None = None, method: Stepper = rk4) -> None:
    """Integrate the backend's runs over the grid ``t`` with ``method`` (a stepper of
    :data:`~gvc_pin.engine.stepper.STEPPERS`; ``every``: 0 = continuous control)."""
    step = functools.partial(_held_step if every else _continuous_step, method=method)
    held = None
    tk = float(t[0])
    try:
        for k in range(len(t) - 1):
            if b.empty:
                return
            tk, tn = float(t[k]), float(t[k + 1])
            held = step(b, k, tk, tn, b.refs.at(k), every, held)
            if progress is not None:
                progress(tn)
        if not b.empty:
            tk = float(t[-1])
            _last_point(b, len(t) - 1, tk, every, held)
    except np.linalg.LinAlgError as exc:  # M not positive definite in a law of a single run
        raise b.diverged(tk, exc) from None


def _continuous_step(b, k: int, tk: float, tn: float, refs, every: int, held, method: Stepper = rk4):
    """The law at every RK4 stage; a controller state is integrated by the same stages."""
    r0, rm, r1 = refs
    q, v, x = b.q, b.v, b.x
    cmd, x1 = b.law(tk, q, v, r0, x)
    tau = b.act(cmd)
    b.record(k, cmd, tau)
    a1 = b.accel(q, v, tau)
    q_new, v_new, x_new = method(b.stage, b.integrate, tk, tn, q, v, a1, (rm, r1), x if b.stateful else None, x1)
    return b.advance(k, tk, tn, q_new, v_new, x_new, None)


def _held_step(b, k: int, tk: float, tn: float, refs, every: int, held, method: Stepper = rk4):
    """Zero-order hold: the law at the step start every ``every`` steps, on the sensor's reading;
    its torque and its state rate ẋ held (x⁺ = x + h ẋ)."""
    r0, rm, r1 = refs
    q, v, x = b.q, b.v, b.x
    if k % every == 0:
        qm, vm = b.read(q, v)
        cmd, xd = b.law(tk, qm, vm, r0, x)
        held = (cmd, b.act(cmd), xd)
    cmd, tau, xd = held
    b.record(k, cmd, tau)
    q_new, v_new, _ = method(b.hold(tau), b.integrate, tk, tn, q, v, b.accel(q, v, tau), (rm, r1))
    return b.advance(k, tk, tn, q_new, v_new, x + (tn - tk) * xd if b.stateful else None, held)


def _last_point(b, k: int, tk: float, every: int, held) -> None:
    """The last row: the law at t_N (when it is due), the runs it failed dropped."""
    if not every or k % every == 0:
        qm, vm = b.read(b.q, b.v)
        cmd, _ = b.law(tk, qm, vm, b.refs.at(k)[0], b.x)
        held = (cmd, b.act(cmd), None)
    cmd, tau, _ = b.finish(k, tk, held)
    b.record(k, cmd, tau)


__all__ = ["run"]
