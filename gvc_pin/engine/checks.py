"""Every option of a run or a batch checked once, before the integration starts."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..conditions import Conditions, control_every, torque_limit
from ..controllers import Controller
from ..plant import Plant
from .grid import record_rows, time_grid
from .stepper import Stepper, stepper


@dataclass(frozen=True)
class Setup:
    """What the checks found: the time grid, the recorded rows, the shared control rate, the
    start states ([B, nq], [B, nv]), each run's conditions with its rate and limit resolved and
    the integrator they share."""

    t: np.ndarray
    rows: np.ndarray
    every: int
    q: np.ndarray
    v: np.ndarray
    conditions: tuple[Conditions, ...]
    method: Stepper


def plants_of(plant, B: int) -> tuple[Plant, ...]:
    """One plant per run: a single model or plant for all, or a sequence of B plants (model error,
    payload, friction or another URDF drawn per run), each of the same joints as the first."""
    if isinstance(plant, pin.Model | Plant):
        one = plant if isinstance(plant, Plant) else Plant(plant)
        return (one,) * B
    plants = tuple(p if isinstance(p, Plant) else Plant(p) for p in plant)
    if len(plants) != B:
        raise ValueError(f"{len(plants)} plants for {B} runs; give one or {B}")
    first = plants[0].model
    for p in plants[1:]:
        if (p.model.nq, p.model.nv, list(p.model.names)) != (first.nq, first.nv, list(first.names)):
            raise ValueError("the plants of a batch have other joints than the first; give plants of one arm")
    return plants


def start_states(q0, v0, B: int, nq: int, nv: int, single: bool) -> tuple[np.ndarray, np.ndarray]:
    """(q0, v0) as [B, nq], [B, nv] (v0 zeros when None), or ``ValueError`` giving the shapes."""
    q = np.array(q0, dtype=float, ndmin=2)
    v = np.zeros((B, nv)) if v0 is None else np.array(v0, dtype=float, ndmin=2)
    if q.shape != (B, nq) or v.shape != (B, nv):
        if single:
            raise ValueError(f"q0 needs {nq} values and v0 {nv}; got {q.size} and {v.size}")
        raise ValueError(f"q0 needs [{B}, {nq}] values and v0 [{B}, {nv}]; got {list(q.shape)} and {list(v.shape)}")
    return q, v


def integrator(conditions: Sequence[Conditions]) -> Stepper:
    """The integrator the runs share, or ``ValueError`` when they differ or it is unknown."""
    names = {c.integrator for c in conditions}
    if len(names) != 1:
        raise ValueError("the runs of a batch share one integrator; batch runs of one integrator")
    return stepper(names.pop())


def check_runs(
    model: pin.Model,
    controllers: Sequence[Controller],
    conditions: Sequence[Conditions],
    q0,
    v0,
    timing: tuple[float, float, bool],
    record_every: int,
    max_steps: int,
    single: bool = False,
) -> Setup:
    """Check the runs' options (``timing`` = (duration, dt, sampled)) in the order the messages
    have always come: recording, control rate, time grid, start states, models, torque limits."""
    duration, dt, sampled = timing
    if not (isinstance(record_every, int | np.integer) and record_every >= 1):
        raise ValueError(f"record_every must be a whole number >= 1, got {record_every!r}")
    every = control_every(conditions, sampled)
    method = integrator(conditions)
    t = time_grid(duration, dt, max_steps)
    q, v = start_states(q0, v0, len(controllers), model.nq, model.nv, single)
    for c in controllers:
        if c.model.nv != model.nv:
            raise ValueError(f"the controller's model has {c.model.nv} joints and the plant {model.nv}")
    resolved = tuple(
        dataclasses.replace(c, torque_limit=torque_limit(c, model.nv), control_every=every) for c in conditions
    )
    return Setup(t, record_rows(len(t), record_every), every, q, v, resolved, method)


__all__ = ["Setup", "check_runs", "plants_of", "start_states"]
