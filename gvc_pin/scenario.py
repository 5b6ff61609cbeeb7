"""A tracking experiment: trajectory, start state, gains and integrator settings.

:func:`paper_scenario` is Section 4 of the paper; :func:`run` simulates one scenario with
one or both controllers.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from .controllers import GVC, Classical, SlidingModeController
from .gvc import Ordering
from .robot import Robot, is_paper_arm
from .simulate import SimulationResult, simulate
from .trajectory import Quintic

CONTROLLERS = ("classical", "gvc")


@dataclass(frozen=True)
class Scenario:
    """A quintic from ``start`` to ``goal`` in ``t_f`` s, then hold; the arm starts at rest at
    ``start + offset``. Gains are scalars or per-joint lists; ``sampled`` holds the torque over
    each RK4 step instead of evaluating the controller at every stage."""

    start: tuple[float, ...]
    goal: tuple[float, ...]
    t_f: float = 1.0
    duration: float = 3.0
    dt: float = 0.005
    kd: float | tuple[float, ...] = 9.0
    lam: float | tuple[float, ...] = 12.0
    offset: float | tuple[float, ...] = 0.2
    ordering: Ordering = "loduha-ravani"
    sampled: bool = False

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (``None`` values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scenario:
        """The scenario of :meth:`as_dict` (lists back to tuples); missing fields take their defaults."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown scenario field(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}")
        missing = sorted({"start", "goal"} - set(d))
        if missing:
            raise ValueError(f"the scenario lacks {', '.join(missing)}")
        kinds = {"t_f": float, "duration": float, "dt": float, "ordering": str}
        values = {}
        for k, v in d.items():
            if k in ("start", "goal") or (k in ("kd", "lam", "offset") and isinstance(v, list)):
                v = tuple(float(x) for x in v) if isinstance(v, list) else None
                if v is None:
                    raise ValueError(f"{k} must be a list of numbers, got {d[k]!r}")
            elif k in ("kd", "lam", "offset"):
                v = float(v)
            elif k == "sampled":
                if not isinstance(v, bool):
                    raise ValueError(f"sampled must be true or false, got {v!r}")
            else:
                v = kinds[k](v)
            values[k] = v
        return cls(**values)

    def trajectory(self, model: pin.Model | None = None) -> Quintic:
        return Quintic(np.array(self.start), np.array(self.goal), self.t_f, model)

    def initial_state(self, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
        """(q0, v0): at rest at ``start`` displaced by ``offset`` (pin.integrate), clipped to the
        joint limits."""
        q_start = np.array(self.start, dtype=float)
        offset = np.broadcast_to(np.asarray(self.offset, dtype=float), (model.nv,))
        return clip_to_limits(model, pin.integrate(model, q_start, offset)), np.zeros(model.nv)


def _scalar_joints(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """(idx_q, idx_v) of the one-coordinate joints (revolute, prismatic: nq = nv = 1)."""
    joints = [j for j in model.joints[1:] if j.nq == 1 and j.nv == 1]
    return np.array([j.idx_q for j in joints], dtype=int), np.array([j.idx_v for j in joints], dtype=int)


def clip_to_limits(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """``q`` with every revolute and prismatic coordinate clipped to its joint limits."""
    iq, _ = _scalar_joints(model)
    q = np.array(q, dtype=float)
    q[iq] = np.clip(q[iq], model.lowerPositionLimit[iq], model.upperPositionLimit[iq])
    return q


def from_coordinates(model: pin.Model, values) -> np.ndarray:
    """The configuration (size nq) of ``nv`` joint coordinates (rad or m): pin.integrate from the
    neutral configuration, so a revolute or prismatic joint takes the value itself and a
    continuous joint the angle (as cos, sin)."""
    x = np.asarray(values, dtype=float)
    if x.shape != (model.nv,):
        raise ValueError(f"{x.size} values for {model.nv} joint coordinates; give {model.nv}")
    return pin.integrate(model, pin.neutral(model), x)


DEFAULT_STEP = 0.5
"""Size of the default motion: 0.5 rad on every revolute and continuous joint ..."""
DEFAULT_STEP_PRISMATIC = 0.1
"""... and 0.1 m on every prismatic one (see :func:`default_goal`)."""
LIMIT_MARGIN = 0.1
"""The default goal keeps 10 % of each joint's range away from its limits."""


def default_goal(model: pin.Model, q_start: np.ndarray) -> np.ndarray:
    """A goal inside the joint limits: every joint moves DEFAULT_STEP (0.5 rad, or 0.1 m for
    prismatic joints) forward from ``q_start`` if that stays 10 % of its range inside its
    limits, else backward, else to the farther end of the allowed range."""
    step = np.full(model.nv, DEFAULT_STEP)
    for j in model.joints[1:]:
        kind = j.shortname()
        if kind.startswith("JointModelP") and not kind.startswith("JointModelPlanar"):
            step[j.idx_v] = DEFAULT_STEP_PRISMATIC
    iq, iv = _scalar_joints(model)
    lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    span = np.where(np.isfinite(lo) & np.isfinite(hi), hi, 0.0) / 2 - np.where(np.isfinite(lo), lo, 0.0) / 2
    finite = np.isfinite(lo) & np.isfinite(hi) & (span > 0) & (span < 5e9)  # "no limit" is often ±1.8e308
    margin = np.where(finite, 2 * LIMIT_MARGIN * span, 0.0)
    a, b = np.where(finite, lo + margin, -np.inf), np.where(finite, hi - margin, np.inf)
    x, d = np.asarray(q_start, dtype=float)[iq], step[iv]
    forward, backward = x + d <= b, x - d >= a
    farther = np.where(b - x >= x - a, b - x, a - x)
    step[iv] = np.where(forward, d, np.where(backward, -d, farther))
    return pin.integrate(model, np.asarray(q_start, dtype=float), step)


def paper_scenario() -> Scenario:
    """Section 4: θi = (π/3, π, −π/2) to θf = (−2π/3, 0, π/2) in 1 s, start θi + 0.2 rad,
    K_D = 9 I, Λ = 12 I, RK4 with h = 0.005 s, 3 s."""
    return Scenario(start=(np.pi / 3, np.pi, -np.pi / 2), goal=(-2 * np.pi / 3, 0.0, np.pi / 2))


STABLE_STEP = 2.0
"""h · rate kept at or below this (RK4's real stability interval ends at 2.785)."""


def stable_dt(model: pin.Model, configurations, kd: float | tuple[float, ...], dt: float = Scenario.dt) -> float:
    """``dt`` (the paper's 0.005 s), divided by the smallest whole number n for which
    h · max K_D / λ_min(M) ≤ 2 at every given configuration.

    The sliding variable obeys M ṡ = −(K_D + C) s, whose fastest rate is max K_D / λ_min(M) (for
    GVC too: its gain F K_D Fᵀ has rates K_D / N_k and every pivot N_k ≥ λ_min(M)); a light wrist
    without armature makes it too fast for RK4 at 0.005 s (stable only for h · rate < 2.78). The
    joint damping is left out: the controller cancels it at every RK4 stage. The paper's arm
    keeps 0.005 s.
    """
    data = model.createData()
    lam_min = np.inf
    for q in configurations:
        M = pin.crba(model, data, np.asarray(q, dtype=float))
        lam_min = min(lam_min, float(np.linalg.eigvalsh(M)[0]))
    rate = float(np.max(kd)) / lam_min
    return dt / max(1, int(np.ceil(dt * rate / STABLE_STEP - 1e-12)))


def default_scenario(robot: Robot) -> Scenario:
    """The paper's scenario for the paper's arm (recognized by its content, not its name:
    :func:`gvc_pin.robot.is_paper_arm`); for another arm a quintic from its reference
    configuration (SRDF or neutral) to :func:`default_goal` in 1 s, with the paper's gains,
    duration and +0.2 rad start offset (clipped to the joint limits), and the paper's RK4 step
    unless :func:`stable_dt` asks for a smaller one."""
    if is_paper_arm(robot.model):
        return paper_scenario()
    start = clip_to_limits(robot.model, robot.q_reference)
    goal = default_goal(robot.model, start)
    dt = stable_dt(robot.model, (start, goal), Scenario.kd)
    return Scenario(start=tuple(start.tolist()), goal=tuple(goal.tolist()), dt=dt)


def make_controller(name: str, model: pin.Model, scenario: Scenario) -> SlidingModeController:
    """The ``classical`` or ``gvc`` controller of a scenario."""
    trajectory = scenario.trajectory(model)
    kd, lam = np.asarray(scenario.kd, dtype=float), np.asarray(scenario.lam, dtype=float)
    if name == "classical":
        return Classical(model, trajectory, kd, lam)
    if name == "gvc":
        return GVC(model, trajectory, kd, lam, scenario.ordering)
    raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")


def run(
    robot: Robot, scenario: Scenario, controllers: tuple[str, ...] = CONTROLLERS, progress=None
) -> dict[str, SimulationResult]:
    """Simulate ``scenario`` on ``robot`` with each controller; results by controller name."""
    q0, v0 = scenario.initial_state(robot.model)
    results = {}
    for name in controllers:
        controller = make_controller(name, robot.model, scenario)
        results[name] = simulate(
            robot.model,
            controller,
            q0,
            v0,
            scenario.duration,
            scenario.dt,
            scenario.sampled,
            progress=None if progress is None else progress(name),
        )
    return results
