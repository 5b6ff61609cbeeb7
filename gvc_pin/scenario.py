"""A tracking experiment: trajectory, start state, gains, integrator settings and conditions.

:func:`paper_scenario` is Section 4 of the paper; :func:`run` simulates one scenario with any
number of controllers. Beside the paper's settings a :class:`Scenario` holds the real-world
conditions of a run: the plant's differences from the controllers' model (payload, model
error, another URDF, friction), the actuators' torque limits, sensor noise and a control rate.
Each is off by default, and a scenario with all of them off is the nominal run, bit for bit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from difflib import get_close_matches
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from . import plant as plants
from .controllers import PAPER_CONTROLLERS, Controller, make_controller
from .gvc import Ordering
from .result import SimulationResult
from .robot import PACKAGED, Robot, is_paper_arm, joint_of_velocity
from .settings import check_field
from .simulate import MAX_STEPS, Conditions, simulate
from .taskspace import task_frame, with_task_space
from .trajectories import Quintic, Trajectory, make_trajectory, sample

RECORD_DT = 0.005
"""Default spacing of the recorded steps (the paper's step): every round(0.005 / dt)-th step."""

Gain = float | tuple[float, ...]


def _known_fields(d: dict[str, Any]) -> None:
    """ValueError for a key that is no field of :class:`Scenario`, naming it and the close matches."""
    names = [f.name for f in fields(Scenario)]
    for key in map(str, d):
        if key not in names:
            close = get_close_matches(key, names, n=3, cutoff=0.5) or get_close_matches(key.lower(), names, n=3)
            hint = f"did you mean {' or '.join(close)}? " if close else ""
            raise ValueError(f"unknown scenario field {key!r}; {hint}known: {', '.join(sorted(names))}")


@dataclass(frozen=True)
class Scenario:
    """A quintic from ``start`` to ``goal`` in ``t_f`` s, then hold; the arm starts at rest at
    ``start + offset``. Gains are scalars or per-joint lists (``kd = None``: each controller's
    default); ``sampled`` holds the torque over each RK4 step instead of evaluating the
    controller at every stage.

    Conditions (all off by default): ``payload`` kg at ``payload_frame`` (default the last
    frame), ``model_error`` % random perturbation of the plant's inertias (``model_error_seed``,
    default ``seed``), ``plant``
    (another URDF of the same arm as the plant), ``friction`` (viscous, Coulomb: each one value
    for every joint or one per joint),
    ``torque_limit`` (N m, per joint, or ``"urdf"`` for the URDF's effort limits), ``noise``
    (σ_θ, σ_θ̇ on what the controller reads, ``noise_seed``, default ``seed``) and ``control_rate`` (Hz, zero-order
    hold). ``armature`` (kg m², per joint; ``None``: the URDF's) is the motors' reflected
    inertia, in the controllers' model and the plant alike (:meth:`on`). ``gamma`` is the
    adaptive laws' Γ; ``switching`` (K) and ``boundary`` (φ) the sliding laws' switching term
    K sat(σ/φ) (off without K). ``record_every`` keeps every k-th RK4 step
    (default: the step nearest the paper's 5 ms).

    ``trajectory`` is the table of another motion (a top-level ``kind`` and that kind's keys, see
    :mod:`gvc_pin.trajectories`); ``None`` is the quintic from ``start`` to ``goal`` in ``t_f``.
    With a table the arm starts at rest at θ_d(0) + ``offset``, and ``start``, ``goal`` and
    ``t_f`` fill the keys of the kind that the table leaves out. ``frame`` is the frame whose
    position is recorded in task space (default the last frame).
    """

    start: tuple[float, ...]
    goal: tuple[float, ...]
    t_f: float = 1.0
    duration: float = 3.0
    dt: float = 0.005
    kd: Gain | None = None
    lam: Gain = 12.0
    offset: Gain = 0.2
    ordering: Ordering = "loduha-ravani"
    sampled: bool = False
    gamma: Gain | None = None
    switching: Gain | None = None
    boundary: Gain | None = None
    payload: float = 0.0
    payload_frame: str | None = None
    model_error: float = 0.0
    seed: int = 0
    plant: str | None = None
    friction: tuple[Gain, Gain] = (0.0, 0.0)
    torque_limit: Gain | str | None = None
    noise: tuple[float, float] = (0.0, 0.0)
    control_rate: float | None = None
    record_every: int | None = None
    max_steps: int = MAX_STEPS
    armature: Gain | None = None
    trajectory: dict[str, Any] | None = None
    frame: str | None = None
    model_error_seed: int | None = None
    noise_seed: int | None = None

    _motions: ClassVar[dict[int, tuple[pin.Model, Trajectory]]]  # set per instance (the memo below), no field

    def __post_init__(self) -> None:
        object.__setattr__(self, "_motions", {})  # make_trajectory's memo: id(model) -> (model, motion)

    def __getstate__(self) -> dict[str, Any]:
        """The fields (a pickled scenario builds its motion again where it is unpickled)."""
        return {**self.__dict__, "_motions": {}}

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (``None`` values are ignored); an unknown field is a
        ValueError naming it and the close matches."""
        _known_fields(changes)
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        """The fields as plain lists and numbers (``trajectory`` and ``frame`` only when set, so a
        run of the paper's quintic records what it always has)."""
        d = asdict(self)
        for key in OPTIONAL_FIELDS:
            if d[key] is None:
                del d[key]
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scenario:
        """The scenario of :meth:`as_dict` (lists back to tuples), every field type-checked
        (booleans are not numbers); missing fields take their defaults."""
        if not isinstance(d, dict):
            raise ValueError(f"the scenario must be a table of fields, got {type(d).__name__}")
        _known_fields(d)
        missing = sorted({"start", "goal"} - set(d))
        if missing:
            raise ValueError(f"the scenario lacks {', '.join(missing)}")
        values = {k: check_field(k, v) for k, v in d.items()}
        n = len(values["start"])
        if len(values["goal"]) != n:
            raise ValueError(f"start has {n} values and goal {len(values['goal'])}; give the same number")
        return cls(**values)

    def on(self, robot: Robot) -> Robot:
        """``robot`` with this scenario's armature in its model (a copy; the robot itself when
        the scenario sets none), so that the controllers, the plant and the stable step all see
        it. Idempotent."""
        if self.armature is None:
            return robot
        values = np.asarray(self.armature, dtype=float).ravel()
        if values.size not in (1, robot.nv):
            raise ValueError(f"armature has {values.size} values for {robot.nv} joints; give one value or {robot.nv}")
        armature = np.broadcast_to(values, (robot.nv,))
        if np.array_equal(robot.model.armature, armature):
            return robot
        model = pin.Model(robot.model)
        model.armature = np.array(armature)
        return replace(robot, model=model)

    def make_trajectory(self, model: pin.Model | None = None) -> Trajectory:
        """The desired motion: the quintic from ``start`` to ``goal`` in ``t_f`` (``trajectory``
        None; ``model`` optional for it), else the motion of the ``trajectory`` table on ``model``
        (built once per model and kept: the same object every call)."""
        if self.trajectory is None:
            return Quintic(np.array(self.start), np.array(self.goal), self.t_f, model)
        if model is None:
            raise ValueError("a trajectory table needs the robot's model; give make_trajectory(model)")
        known = self._motions.get(id(model))
        if known is None:  # built once per model (inverse kinematics takes a while)
            defaults = {"start": list(self.start), "goal": list(self.goal), "t_f": self.t_f}
            known = self._motions[id(model)] = (model, make_trajectory(self.trajectory, model, defaults))
        return known[1]

    def motion_end(self, model: pin.Model, trajectory: Trajectory | None = None) -> float:
        """The t_f of the metrics "after t_f": the scenario's for the quintic, else the motion's
        own (when it ends, its end; a periodic motion's ``t_f``)."""
        if self.trajectory is None:
            return self.t_f
        traj = self.make_trajectory(model) if trajectory is None else trajectory
        return float(getattr(traj, "t_f", self.t_f))

    def reference_postures(self, model: pin.Model, samples: int = 64) -> np.ndarray:
        """Configurations the motion passes (rows): start and goal for the quintic, else
        ``samples`` of θ_d evenly over the run (for the stable RK4 step)."""
        if self.trajectory is None:
            return np.array([self.start, self.goal], dtype=float)
        return sample(self.make_trajectory(model), np.linspace(0.0, self.duration, samples))[0]

    def initial_state(self, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
        """(q0, v0): at rest at ``start`` (with a ``trajectory`` table: at θ_d(0)) displaced by
        ``offset`` (pin.integrate), clipped to the joint limits."""
        if self.trajectory is None:
            q_start = np.array(self.start, dtype=float)
        else:
            q_start = np.array(self.make_trajectory(model)(0.0)[0], dtype=float)
        offset = np.asarray(self.offset, dtype=float).ravel()
        if offset.size not in (1, model.nv):
            raise ValueError(f"offset has {offset.size} values for {model.nv} joints; give one value or {model.nv}")
        offset = np.broadcast_to(offset, (model.nv,))
        return clip_to_limits(model, pin.integrate(model, q_start, offset)), np.zeros(model.nv)

    # --- conditions ---------------------------------------------------------------------

    def make_plant(self, robot: Robot, load=None) -> plants.Plant:
        """The plant this scenario integrates: the robot's model with the conditions' changes
        (another URDF first, then model error, payload, friction). ``load`` loads ``plant``
        (default :func:`gvc_pin.robot.load_robot`)."""
        robot = self.on(robot)
        p = plants.nominal(robot.model)
        if self.plant:
            if load is None:
                from .robot import load_robot as load
            other = self.on(load(self.plant, lock=robot.locked))
            p = plants.from_model(robot.model, other.model, self.plant)
        if self.model_error > 0:
            p = plants.perturbed(p, self.model_error, self.plant_seed)
        if self.payload > 0:
            p = plants.with_payload(p, self.payload, self.payload_frame)
        if self.has_friction():
            p = plants.with_friction(p, self.friction[0], self.friction[1])
        return p

    def has_friction(self) -> bool:
        """Whether the plant has friction (a viscous or Coulomb level, of any joint, above 0)."""
        return any(np.any(np.asarray(x, dtype=float) != 0) for x in self.friction)

    def torque_limits(self, model: pin.Model) -> np.ndarray | None:
        """|τ_k| ≤ limit_k: as given, or the URDF's effort limits for ``"urdf"``."""
        if self.torque_limit is None:
            return None
        if self.torque_limit == "urdf":
            limit = np.array(model.effortLimit, dtype=float)
            bad = [i for i, x in enumerate(limit) if not (np.isfinite(x) and 0 < x < 1e30)]
            if bad:
                from .robot import joint_of_velocity

                names = ", ".join(dict.fromkeys(joint_of_velocity(model, i) for i in bad))
                raise ValueError(
                    f"torque_limit = urdf: the URDF gives no effort limit for joint(s) {names}; "
                    "give the limits as numbers"
                )
            return limit
        limit = np.array(self.torque_limit, dtype=float).ravel()
        if limit.size == 1:
            limit = np.full(model.nv, limit[0])
        if limit.shape != (model.nv,):
            raise ValueError(
                f"torque_limit has {limit.size} values for {model.nv} joints; give one value or {model.nv}"
            )
        return limit

    def control_every(self) -> int:
        """RK4 steps per control update: 0 (every stage), 1 (``sampled``), or 1/(rate dt)."""
        if self.control_rate is None:
            return 1 if self.sampled else 0
        steps = 1.0 / (self.control_rate * self.dt)
        k = round(steps)
        if k < 1 or abs(steps - k) > 1e-6 * steps:
            raise ValueError(
                f"control_rate {self.control_rate:g} Hz: its period {1 / self.control_rate:g} s is not a whole "
                f"number of RK4 steps of dt = {self.dt:g} s; choose the step rate {1 / self.dt:g} Hz divided by a "
                f"whole number, e.g. {1 / self.dt / max(k, 1):g} Hz"
            )
        return k

    def conditions(self, model: pin.Model) -> Conditions:
        every = self.control_every()
        if any(self.noise) and not every:
            raise ValueError(
                "noise needs a control rate: a noisy law evaluated at every RK4 stage is meaningless; "
                "give control_rate (or sampled)"
            )
        return Conditions(self.torque_limits(model), self.noise[0], self.noise[1], self.sensor_seed, every)

    @property
    def plant_seed(self) -> int:
        """The seed of the plant's model error: ``model_error_seed``, else ``seed``."""
        return self.seed if self.model_error_seed is None else self.model_error_seed

    @property
    def sensor_seed(self) -> int:
        """The seed of the sensor noise: ``noise_seed``, else ``seed``."""
        return self.seed if self.noise_seed is None else self.noise_seed

    def recording(self) -> int:
        """Every how many RK4 steps a row is recorded."""
        return self.record_every or max(1, round(RECORD_DT / self.dt))

    @property
    def task_space_in_files(self) -> bool:
        """Whether the run's CSVs carry the frame's positions: with a trajectory table or a frame
        (the paper's default run writes the columns it always has)."""
        return self.trajectory is not None or self.frame is not None

    def describe_motion(self) -> str:
        """The desired motion in a few words: ``quintic in t_f = 1 s`` or its kind (and file)."""
        if self.trajectory is None:
            return f"quintic in t_f = {self.t_f:g} s"
        where = f" from {self.trajectory['file']}" if isinstance(self.trajectory.get("file"), str) else ""
        return f"trajectory {self.trajectory['kind']}{where}"

    def describe_conditions(self) -> str:
        """The conditions in a few words, "" when there are none (for titles and headers)."""
        parts = []
        if self.plant:
            parts.append(f"plant {self.plant}")
        if self.model_error:
            parts.append(f"model error ±{self.model_error:g} % (seed {self.plant_seed})")
        if self.payload:
            parts.append(f"payload {self.payload:g} kg" + (f" at {self.payload_frame}" if self.payload_frame else ""))
        if self.has_friction():
            viscous, coulomb = (format_numbers(f) for f in self.friction)
            parts.append(f"friction {viscous} N m s/rad, {coulomb} N m")
        if self.torque_limit is not None:
            lim = self.torque_limit
            parts.append("|τ| ≤ URDF effort" if isinstance(lim, str) else f"|τ| ≤ {format_numbers(lim)} N m")
        if any(self.noise):
            parts.append(f"noise {self.noise[0]:g} rad, {self.noise[1]:g} rad/s (seed {self.sensor_seed})")
        if self.control_rate:
            parts.append(f"control at {self.control_rate:g} Hz")
        if self.armature is not None:
            parts.append(f"armature {format_numbers(self.armature)} kg m^2")
        return ", ".join(parts)


OPTIONAL_FIELDS = ("trajectory", "frame", "model_error_seed", "noise_seed")
"""Fields :meth:`Scenario.as_dict` leaves out when unset (summary.json files of older runs lack them)."""


def format_numbers(value: float | tuple[float, ...]) -> str:
    """One number, or several in parentheses, as the run's header and conditions print them."""
    return f"{value:g}" if isinstance(value, int | float) else "(" + ", ".join(f"{x:g}" for x in value) + ")"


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
    K_D = 9 I (the default K_D of the paper's two laws), Λ = 12 I, RK4 with h = 0.005 s, 3 s."""
    return Scenario(start=(np.pi / 3, np.pi, -np.pi / 2), goal=(-2 * np.pi / 3, 0.0, np.pi / 2))


STABLE_STEP = 2.0
"""h · rate kept at or below this (RK4's real stability interval ends at 2.785)."""


def stable_dt(
    model: pin.Model, configurations, controllers: tuple[Controller, ...] | float, dt: float = Scenario.dt
) -> float:
    """``dt`` (the paper's 0.005 s), divided by the smallest whole number n for which
    h · rate ≤ 2 for every controller at every given configuration.

    A controller's rate is :meth:`~gvc_pin.controllers.Controller.fastest_rate` at λ_min(M):
    the sliding variable obeys M ṡ = −(K_D + C) s, whose fastest rate is max K_D / λ_min(M)
    (for GVC too: its gain F K_D Fᵀ has rates K_D / N_k and every pivot N_k ≥ λ_min(M)); a light
    wrist without armature makes it too fast for RK4 at 0.005 s (stable only for h · rate < 2.78).
    A number instead of controllers is a K_D. The joint damping is left out: the controllers
    cancel it at every RK4 stage. The paper's arm keeps 0.005 s.
    """
    lam_min, _ = lightest_mode(model, configurations)
    if isinstance(controllers, tuple):
        rate = max(c.fastest_rate(lam_min) for c in controllers)
    else:
        rate = float(np.max(controllers)) / lam_min
    n = np.ceil(min(dt * rate / STABLE_STEP, 1e300) - 1e-12) if np.isfinite(rate) else 1e300
    return dt / max(1.0, float(n))


RK4_LIMIT = 2.785
"""RK4 is stable on ẋ = −r x for h · r up to 2.7853 (the real end of its stability region)."""


def stability_limit(model: pin.Model, configurations, controllers: tuple[Controller, ...]) -> tuple[float, str]:
    """(the largest stable RK4 step of the closed loop, its cause in words).

    The closed loop's fastest real mode, over the controllers and the given configurations, is
    the :meth:`~gvc_pin.controllers.Controller.fastest_rate` r at λ_min(M); RK4 is stable for
    h · r < :data:`RK4_LIMIT`. The cause names the controller and the term: Λ, K_D as a rate, or
    K_D / λ_min(M) with the joint that dominates the lightest motion."""
    lam_min, k = lightest_mode(model, configurations)
    rate, c = max(((c.fastest_rate(lam_min), c) for c in controllers), key=lambda pair: pair[0])
    kd, lam = float(c.K_D.max()), float(c.Lambda.max())
    if np.isclose(rate, lam):
        cause = f"Λ = {lam:g} 1/s of {c.name}"
    elif np.isclose(rate, kd):
        cause = f"K_D = {kd:g} 1/s of {c.name} (a rate)"
    else:
        joint = joint_of_velocity(model, k)
        cause = (
            f"K_D / λ_min(M) = {kd:g} / {lam_min:.3g} = {rate:.3g} 1/s of {c.name} "
            f"(λ_min(M): the lightest motion, mostly joint {joint!r})"
        )
    return RK4_LIMIT / rate, cause


def lightest_mode(model: pin.Model, configurations) -> tuple[float, int]:
    """(λ_min(M), the velocity index that dominates its eigenvector), the smallest over the
    configurations: the motion with the least inertia, which sets the stable RK4 step."""
    data = model.createData()
    best = (np.inf, 0)
    for q in configurations:
        w, V = np.linalg.eigh(pin.crba(model, data, np.asarray(q, dtype=float)))
        if w[0] < best[0]:
            best = (float(w[0]), int(np.argmax(np.abs(V[:, 0]))))
    return best


def packaged_scenario(robot: Robot) -> Scenario | None:
    """The published scenario shipped beside a packaged arm's URDF (``gvc_pin/robots/NAME.toml``:
    the fields of :class:`Scenario`, as summary.json records them), or ``None`` for any other
    robot (and for a packaged one with locked joints, whose coordinates differ)."""
    if robot.locked or not str(robot.source).endswith(".urdf"):
        return None
    path = Path(robot.source).resolve().with_suffix(".toml")
    if path.parent != PACKAGED.resolve() or not path.is_file():
        return None
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return Scenario.from_dict(tomllib.loads(path.read_text(encoding="utf-8")))


def default_scenario(robot: Robot, controllers: tuple[str, ...] = PAPER_CONTROLLERS) -> Scenario:
    """The paper's scenario for the paper's arm (recognized by its content, not its name:
    :func:`gvc_pin.robot.is_paper_arm`); a benchmark arm's published one
    (:func:`packaged_scenario`) with the RK4 step of :func:`stable_dt`; for another arm a quintic
    from its reference configuration (SRDF or neutral) to :func:`default_goal` in 1 s, with the paper's gains,
    duration and +0.2 rad start offset (clipped to the joint limits), and the paper's RK4 step
    unless :func:`stable_dt` asks for a smaller one for ``controllers``."""
    if is_paper_arm(robot.model):
        return paper_scenario()
    packaged = packaged_scenario(robot)
    if packaged is not None:
        return packaged.with_(dt=stable_step(robot, packaged, controllers))
    start = clip_to_limits(robot.model, robot.q_reference)
    goal = default_goal(robot.model, start)
    base = Scenario(start=tuple(start.tolist()), goal=tuple(goal.tolist()))
    return base.with_(dt=stable_step(robot, base, controllers))


def stable_step(robot: Robot, scenario: Scenario, controllers: tuple[str, ...]) -> float:
    """The RK4 step :func:`stable_dt` gives for these controllers at the start and the goal."""
    robot = scenario.on(robot)
    built = tuple(controllers_of(robot.model, scenario, controllers).values())
    return stable_dt(robot.model, scenario.reference_postures(robot.model), built)


def step_limit(robot: Robot, scenario: Scenario, controllers: tuple[str, ...]) -> tuple[float, str]:
    """:func:`stability_limit` of these controllers at the scenario's start and goal."""
    robot = scenario.on(robot)
    built = tuple(controllers_of(robot.model, scenario, controllers).values())
    return stability_limit(robot.model, (scenario.start, scenario.goal), built)


def controllers_of(model: pin.Model, scenario: Scenario, names: tuple[str, ...]) -> dict[str, Controller]:
    """The named controllers of a scenario, on ``model``."""
    trajectory = scenario.make_trajectory(model)
    settings = {
        "kd": scenario.kd,
        "lam": scenario.lam,
        "ordering": scenario.ordering,
        "gamma": scenario.gamma,
        "switching": scenario.switching,
        "boundary": scenario.boundary,
    }
    return {name: make_controller(name, model, trajectory, **settings) for name in names}


def run(
    robot: Robot,
    scenario: Scenario,
    controllers: tuple[str, ...] = PAPER_CONTROLLERS,
    progress=None,
    on_divergence: str = "raise",
    diagnostics: bool = True,
) -> dict[str, SimulationResult]:
    """Simulate ``scenario`` on ``robot`` with each controller; results by controller name.

    ``progress(name)`` (optional) returns the per-step callback of controller ``name``."""
    robot = scenario.on(robot)
    q0, v0 = scenario.initial_state(robot.model)
    plant = scenario.make_plant(robot)
    conditions = scenario.conditions(robot.model)
    results = {}
    built = controllers_of(robot.model, scenario, tuple(controllers))
    frame = task_frame(robot.model, scenario.frame, next(iter(built.values())).trajectory if built else None)
    for name, controller in built.items():
        result = replace(
            simulate(
                plant,
                controller,
                q0,
                v0,
                scenario.duration,
                scenario.dt,
                progress=None if progress is None else progress(name),
                conditions=conditions,
                record_every=scenario.recording(),
                max_steps=scenario.max_steps,
                on_divergence=on_divergence,
                diagnostics=diagnostics,
            ),
            robot=robot.name,
        )
        results[name] = with_task_space(result, robot.model, frame)
    return results
