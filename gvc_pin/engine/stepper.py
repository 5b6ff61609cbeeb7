"""Classical fixed-step RK4 on the state (θ, θ̇) and, for a controller with a state of its own,
its state x, written once for every mode of the loop.

Each stage k_i = (θ̇_i, θ̈_i, ẋ_i) comes from ``stage(t, θ, θ̇, ref, x) -> (θ̈, ẋ)``: the law at
the stage (continuous control) or the torque held over the step (zero-order hold); positions
advance on the configuration manifold by ``integrate(θ, δ)`` (``pin.integrate``):

    θ_i = θ ⊕ c_i h θ̇_(i−1),  θ̇_i = θ̇ + c_i h θ̈_(i−1),  x_i = x + c_i h ẋ_(i−1),  c = (½, ½, 1),
    θ⁺ = θ ⊕ h/6 (θ̇₁ + 2θ̇₂ + 2θ̇₃ + θ̇₄),  and alike for θ̇⁺ and x⁺.

The first stage's θ̈₁, ẋ₁ are given: the loop evaluates the law there itself (it records that
torque). ``x`` None: no state integrated by the stages (a stateless law, or a held rate).

:data:`STEPPERS` names the integrators a run may choose (``Conditions.integrator``): another
fixed-step method is one function of :func:`rk4`'s signature, registered there.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

Stage = Callable[..., tuple[np.ndarray, Any]]
"""``stage(t, q, v, ref, x) -> (θ̈, ẋ)``, ẋ None when no state is integrated by the stages."""


def rk4(
    stage: Stage,
    integrate: Callable,
    tk: float,
    tn: float,
    q: np.ndarray,
    v: np.ndarray,
    a1: np.ndarray,
    refs: tuple,
    x: np.ndarray | None = None,
    x1: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """One RK4 step from t_k to t_(k+1) = ``tn``: (θ⁺, θ̇⁺, x⁺) (x⁺ None without ``x``);
    ``refs`` = (reference at t_k + h/2, at t_(k+1))."""
    rm, r1 = refs
    h = tn - tk
    tm = tk + 0.5 * h
    q2, v2 = integrate(q, 0.5 * h * v), v + 0.5 * h * a1
    a2, x2 = stage(tm, q2, v2, rm, None if x is None else x + 0.5 * h * x1)
    q3, v3 = integrate(q, 0.5 * h * v2), v + 0.5 * h * a2
    a3, x3 = stage(tm, q3, v3, rm, None if x is None else x + 0.5 * h * x2)
    q4, v4 = integrate(q, h * v3), v + h * a3
    a4, x4 = stage(tn, q4, v4, r1, None if x is None else x + h * x3)
    q_new = integrate(q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4))
    v_new = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
    return q_new, v_new, None if x is None else x + (h / 6.0) * (x1 + 2.0 * (x2 + x3) + x4)


Stepper = Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray | None]]
"""``step(stage, integrate, t_k, t_(k+1), θ, θ̇, θ̈₁, refs, x, ẋ₁) -> (θ⁺, θ̇⁺, x⁺)``, as :func:`rk4`."""

STEPPERS: dict[str, Stepper] = {"rk4": rk4}
"""The fixed-step integrators by name; the references each gets are those at t_k + h/2 and t_(k+1)."""


def stepper(name: str) -> Stepper:
    """The integrator called ``name``, or ``ValueError`` naming those there are."""
    try:
        return STEPPERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown integrator {name!r}; choose from {', '.join(STEPPERS)}") from None


__all__ = ["STEPPERS", "Stage", "Stepper", "rk4", "stepper"]
