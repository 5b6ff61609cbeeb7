"""The two backends of the loop (:func:`gvc_pin.engine.loop.run`), each with the same members:

* ``law(t, q, v, ref, x) -> (τ_cmd, ẋ)``, ``act``, ``accel(q, v, τ)``, ``integrate(q, δ)``,
  ``read(q, v)`` (the sensor), ``stage`` and ``hold(τ)`` (the RK4 stages, continuous and held);
* ``record``, ``advance`` (the divergence check after a step), ``finish`` (before the last row),
  ``diverged`` (a law's ``LinAlgError``), and the live state ``q``, ``v``, ``x``, ``refs``, ``empty``.

:class:`Single` is one run, 1-D states: ``pin.aba`` on its plant and the controller's own law
(``Controller.torque``, or ``torque_and_rate`` with a state of its own). :class:`Batched` is B runs,
[b, ·] states: the batched law (:mod:`gvc_pin.controllers.batched`) and one ``abaInParallel``
per stage when the runs share a plant, else one ``pin.aba`` per live run on its own plant.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from ..conditions import Actuator, Conditions, Sensor
from ..controllers import Controller
from ..plant import Plant
from ..result import SimulationDiverged
from ..robot import joint_of_velocity
from .grid import References
from .recorder import Recorder


def runaway_joint(v_last: np.ndarray) -> int:
    """The velocity index a divergence is named after: the largest |θ̇| at the last finite state.
    Which coordinate overflows first within a step is decided by rounding; which one was running
    away fastest before it is not, so the single and the batched loop (equal to 1e-12, not to the
    bit) name the same joint."""
    return int(np.argmax(np.abs(v_last)))


def failing_pivot(model: pin.Model, q: np.ndarray, v: np.ndarray) -> int:
    """Velocity index of the first vanishing Cholesky pivot of M(q), else that of the fastest joint."""
    _, info = lapack.dpotrf(pin.crba(model, model.createData(), q), lower=0)
    return info - 1 if info > 0 else int(np.argmax(np.abs(v)))


def direct(plant: Plant) -> bool:
    """Whether the joints feel the applied torque itself (no damping, no friction)."""
    return plant.frictionless and not np.any(plant.model.damping != 0)


def plant_accel(plant: Plant):
    """θ̈ = ABA(θ, θ̇, τ − D θ̇ − friction) of one run on ``plant`` (one Data)."""
    model, data, aba = plant.model, plant.model.createData(), pin.aba
    if direct(plant):
        return partial(aba, model, data)
    joint_torque = plant.joint_torque
    return lambda q, v, tau: aba(model, data, q, v, joint_torque(v, tau))


class Single:
    """One run: its controller's law and ``pin.aba`` on its plant, on 1-D states."""

    empty = False

    def __init__(self, plant: Plant, controller: Controller, q, v, conditions: Conditions, recorder: Recorder, t):
        model = plant.model
        self.model, self.controller, self.recorder = model, controller, recorder
        self.q, self.v, self.x = q, v, controller.initial_state()
        self.stateful, self.project = controller.state_size > 0, controller.project
        self.refs = References([controller.trajectory], t)
        self.integrate = partial(pin.integrate, model)
        self.accel = accel = plant_accel(plant)
        self.act = act = Actuator([conditions.torque_limit], model.nv, single=True).act
        on_q = None if model.nq == model.nv else self.integrate
        self.read = Sensor([conditions], model.nv, on_q, True).read if conditions.noisy else _as_is
        self.law, self.stage = _single_law(controller, accel, act)
        self.hold = lambda tau: lambda t, q, v, ref, x: (accel(q, v, tau), None)

    def record(self, k: int, cmd, tau) -> None:
        self.recorder.record(k, 0, self.q, self.v, self.x, cmd, tau)

    def advance(self, k: int, tk: float, tn: float, q, v, x, held):
        v_last, self.q, self.v = self.v, q, v
        if self.stateful:
            self.x = self.project(x)
        if not np.isfinite(v @ v):
            bad = runaway_joint(v_last)
            raise SimulationDiverged(tn, joint_of_velocity(self.model, bad), "the state is no longer finite")
        return held

    def finish(self, k: int, tk: float, held):
        return held

    def diverged(self, tk: float, exc: Exception) -> SimulationDiverged:
        joint = joint_of_velocity(self.model, failing_pivot(self.controller.model, self.q, self.v))
        return SimulationDiverged(tk, joint, str(exc))


def _as_is(q, v):
    return q, v


def _single_law(ctrl: Controller, accel, act):
    """(law, stage) of one controller: ``law`` as the loop calls it at the first stage, ``stage``
    the other continuous stages (the law, the limit, the plant)."""
    ws = ctrl.workspace()
    if ctrl.state_size > 0:
        rate = ctrl.torque_and_rate

        def stage_with_rate(t, q, v, ref, x):
            cmd, xd = rate(ws, t, q, v, ref, x)
            return accel(q, v, act(cmd)), xd

        return (lambda t, q, v, ref, x: rate(ws, t, q, v, ref, x)), stage_with_rate
    torque = ctrl.torque

    def stage(t, q, v, ref, x):
        return accel(q, v, act(torque(ws, t, q, v, ref))), None

    return (lambda t, q, v, ref, x: (torque(ws, t, q, v, ref), None)), stage


class Batched:
    """B runs in lock step: the batched law of their controllers and ABA of their plants, on
    [b, ·] states of the live runs; a run that fails drops out with its failure."""

    def __init__(self, plants, controllers, law, q, v, conditions: Sequence[Conditions], recorder: Recorder, t):
        self.plants, self.controllers, self.law_b, self.recorder = plants, controllers, law, recorder
        self.model, B = plants[0].model, len(controllers)
        self.q, self.v, self.x, self.stateful = q, v, None, False
        self.live, self.live_list, self.empty = np.arange(B), list(range(B)), False
        self.failure: list[SimulationDiverged | None] = [None] * B
        self.failed: dict[int, str] = {}
        self.first: set[int] = set()
        self.runs: list | None = None  # the θ̈ of each run's own plant (plant_accel)
        self.refs = References([c.trajectory for c in controllers], t)
        self.integrate = _batched_integrate(self.model)
        self.actuator = Actuator([c.torque_limit for c in conditions], self.model.nv, single=False)
        on_q = None if self.model.nq == self.model.nv else self.integrate
        self.sensor = Sensor(conditions, self.model.nv, on_q, False) if any(c.noisy for c in conditions) else None
        self.read = self.sensor.read if self.sensor is not None else _as_is
        self.accel = self._shared_accel() if all(p is plants[0] for p in plants) else self._per_run_accel()
        self.act = self.actuator.act
        accel, act, torque = self.accel, self.act, self._torque
        self.stage = lambda t, q, v, ref, x: (accel(q, v, act(torque(t, q, v, ref))), None)
        self.hold = lambda tau: lambda t, q, v, ref, x: (accel(q, v, tau), None)

    def law(self, t: float, q, v, ref, x):
        return self._torque(t, q, v, ref), None

    def _torque(self, t: float, q: np.ndarray, v: np.ndarray, ref) -> np.ndarray:
        """The batched law; a run whose torque is not finite is asked of its own controller,
        whose LinAlgError (M not positive definite) marks the run failed."""
        cmd = self.law_b.torque(q, v, ref)
        if not np.isfinite(cmd.sum()):
            for j in np.flatnonzero(~np.isfinite(cmd).all(axis=1)):
                i = self.live_list[j]
                if i in self.failed:
                    continue
                ctrl = self.controllers[i]
                r = tuple(np.broadcast_to(a, (len(q), *np.shape(a)[-1:]))[j] for a in ref)
                try:
                    cmd[j] = ctrl.torque(ctrl.workspace(), t, q[j], v[j], r)
                except np.linalg.LinAlgError as exc:
                    self.failed[i] = str(exc)
        return cmd

    def _shared_accel(self):
        """One plant for every run: every live run's θ̈ in one ``abaInParallel`` call."""
        plant, threads = self.plants[0], self.law_b.num_threads
        pool, aba, is_direct, nv = pin.ModelPool(plant.model, threads), pin.abaInParallel, direct(plant), plant.model.nv

        def accel(q, v, tau):
            a = np.empty((len(q), nv))  # its own array: an integrator may hold any number of stages
            tau = tau if is_direct else plant.joint_torque(v, tau)
            aba(threads, pool, q.T, v.T, np.ascontiguousarray(tau).T, a.T)
            return a

        return accel

    def _per_run_accel(self):
        """A plant per run: each live run's θ̈ by its own plant (:func:`plant_accel`), as the
        single run computes it."""
        self.runs = self.live_runs = [plant_accel(p) for p in self.plants]
        nv = self.model.nv

        def accel(q, v, tau):
            a = np.empty((len(q), nv))
            for j, (run_accel, qj, vj, tj) in enumerate(zip(self.live_runs, q, v, tau, strict=True)):
                a[j] = run_accel(qj, vj, tj)
            return a

        return accel

    def record(self, k: int, cmd, tau) -> None:
        if self.failed:
            self.first = set(self.failed)
        self.recorder.record(k, self.live, self.q, self.v, None, cmd, tau)

    def advance(self, k: int, tk: float, tn: float, q, v, x, held):
        finite = np.isfinite(np.einsum("bi,bi->b", v, v))
        if self.failed or not finite.all():
            keep = self._drop(k, tk, tn, finite, self.first)
            q, v = q[keep], v[keep]
            held = None if held is None else (held[0][keep], held[1][keep], None)
        self.failed, self.first = {}, set()
        self.q, self.v = q, v
        return held

    def finish(self, k: int, tk: float, held):
        if self.failed:
            keep = self._drop(k, tk, tk, np.ones(len(self.q), dtype=bool), set(self.failed))
            self.q, self.v = self.q[keep], self.v[keep]
            held = (held[0][keep], held[1][keep], None)
        return held

    def diverged(self, tk: float, exc: Exception) -> Exception:
        return exc

    def _drop(self, k: int, tk: float, tn: float, finite: np.ndarray, first: set[int]) -> np.ndarray:
        """Drop the runs that failed in step k (as a single run would have raised): a law failure
        at tk (at the first stage: that step not recorded), a state no longer finite at tn."""
        keep = np.ones(len(self.live), dtype=bool)
        for j, i in enumerate(self.live_list):
            if i in self.failed:
                pivot = failing_pivot(self.controllers[i].model, self.q[j], self.v[j])
                self.failure[i] = SimulationDiverged(tk, joint_of_velocity(self.model, pivot), self.failed[i])
                if i in first:
                    self.recorder.unrecord(i, k)
            elif not finite[j]:
                bad = joint_of_velocity(self.model, runaway_joint(self.v[j]))
                self.failure[i] = SimulationDiverged(tn, bad, "the state is no longer finite")
            else:
                continue
            keep[j] = False
        self._select(keep)
        return keep

    def _select(self, keep: np.ndarray) -> None:
        self.live = self.live[keep]
        self.live_list, self.empty = self.live.tolist(), not len(self.live)
        if self.runs is not None:
            self.live_runs = [self.runs[i] for i in self.live_list]
        for part in (self.law_b, self.refs, self.sensor, self.actuator):
            if part is not None:
                part.select(self.live)


def _batched_integrate(model: pin.Model):
    if model.nq == model.nv:
        return lambda q, dq: q + dq
    return lambda q, dq: np.array([pin.integrate(model, a, b) for a, b in zip(q, dq, strict=True)])


__all__ = ["Batched", "Single", "direct", "failing_pivot", "plant_accel", "runaway_joint"]
