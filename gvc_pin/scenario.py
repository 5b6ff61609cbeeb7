"""A tracking experiment: trajectory, start state, gains and integrator settings.

:func:`paper_scenario` is Section 4 of the paper; :func:`run` simulates one scenario with
one or both controllers.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from .controllers import GVC, Classical, SlidingModeController
from .gvc import Ordering
from .robot import Robot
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
    extras: dict[str, Any] = field(default_factory=dict, compare=False)

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (``None`` values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("extras")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scenario:
        """The scenario of :meth:`as_dict` (lists back to tuples); missing fields take their defaults."""
        names = {f.name for f in fields(cls)} - {"extras"}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown scenario field(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}")
        missing = sorted({"start", "goal"} - set(d))
        if missing:
            raise ValueError(f"the scenario lacks {', '.join(missing)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

    def trajectory(self, model: pin.Model | None = None) -> Quintic:
        return Quintic(np.array(self.start), np.array(self.goal), self.t_f, model)

    def initial_state(self, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
        """(q0, v0): at rest at ``start`` displaced by ``offset`` (pin.integrate)."""
        q_start = np.array(self.start, dtype=float)
        offset = np.broadcast_to(np.asarray(self.offset, dtype=float), (model.nv,))
        return pin.integrate(model, q_start, offset), np.zeros(model.nv)


def paper_scenario() -> Scenario:
    """Section 4: θi = (π/3, π, −π/2) to θf = (−2π/3, 0, π/2) in 1 s, start θi + 0.2 rad,
    K_D = 9 I, Λ = 12 I, RK4 with h = 0.005 s, 3 s."""
    return Scenario(start=(np.pi / 3, np.pi, -np.pi / 2), goal=(-2 * np.pi / 3, 0.0, np.pi / 2))


def default_scenario(robot: Robot) -> Scenario:
    """The paper's scenario for the paper's arm; for another arm a quintic of 0.5 rad on every
    joint from its reference configuration (clipped to the joint limits)."""
    if robot.name == "yasukawa" and robot.nv == 3:
        return paper_scenario()
    model = robot.model
    start = robot.q_reference.copy()
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    goal = np.clip(start + 0.5, np.where(np.isfinite(lo), lo, -np.inf), np.where(np.isfinite(hi), hi, np.inf))
    return Scenario(start=tuple(start), goal=tuple(goal))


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
