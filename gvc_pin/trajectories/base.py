"""What every motion shares: the :data:`Trajectory` protocol, vectorized sampling, the
:class:`Motion` base class of the built-in kinds and the checks of a kind's table.

A trajectory is any callable ``t -> (θ_d (nq), θ̇_d (nv), θ̈_d (nv))``; one with a ``sample(times)``
method giving the same numbers for many times at once (one row per time) is sampled vectorized
by the simulators. A :class:`Motion` computes everything in ``sample`` and answers a single call
with the row of a one-element sample, so the two agree to the last bit by construction.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from ..robot import joint_of_velocity

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""A desired motion: t -> (θ_d (nq), θ̇_d (nv), θ̈_d (nv))."""

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]


def sample(trajectory: Trajectory, times: np.ndarray) -> Samples:
    """(θ_d, θ̇_d, θ̈_d) at many times, one row per time: vectorized when the trajectory has a
    ``sample`` method, else one call per time."""
    if hasattr(trajectory, "sample"):
        return trajectory.sample(times)
    rows = [trajectory(float(t)) for t in times]
    q, qd, qdd = (np.array([r[i] for r in rows]) for i in range(3))
    return q, qd, qdd


class Motion:
    """Base of the built-in kinds: ``sample(times)`` is the motion, ``__call__(t)`` its row.

    A subclass registered with :func:`~gvc_pin.trajectories.register_trajectory` has ``kind``
    (set by the decorator), ``keys`` (those its table accepts besides ``kind``), a classmethod
    ``from_spec(spec, model)``, ``sample`` and ``spec()``; ``t_f`` is the time the motion ends
    (held after it), or for a periodic motion the time after which its tracking is judged (the
    metrics "after t_f").
    """

    kind: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    t_f: float = 0.0

    def sample(self, times: np.ndarray) -> Samples:
        raise NotImplementedError

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, v, a = self.sample(np.array([float(t)]))
        return q[0], v[0], a[0]

    def spec(self) -> dict[str, Any]:
        """The motion's table (``kind`` and every key, defaults filled in), as summary.json keeps it."""
        raise NotImplementedError


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes: how summary.json recognizes a trajectory file again."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- checks of a table --------------------------------------------------------------------------


def check_keys(kind: str, spec: Mapping[str, Any], keys: Sequence[str]) -> None:
    """``ValueError`` naming an unknown key of a ``kind`` table and the known ones."""
    unknown = sorted(set(map(str, spec)) - {"kind", *keys})
    if unknown:
        raise ValueError(f"trajectory {kind}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(keys))}")


def number(kind: str, key: str, value: Any, positive: bool = False, minimum: float | None = None) -> float:
    """A finite number (booleans are not numbers), positive or at least ``minimum`` if asked."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"trajectory {kind}: {key} must be a number, got {value!r:.60}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"trajectory {kind}: {key} must be finite, got {value!r}")
    if positive and not x > 0:
        raise ValueError(f"trajectory {kind}: {key} must be positive, got {value!r}")
    if minimum is not None and x < minimum:
        raise ValueError(f"trajectory {kind}: {key} must be >= {minimum:g}, got {value!r}")
    return x


def _finite_array(kind: str, key: str, value: Any) -> np.ndarray:
    if isinstance(value, bool | str) or value is None:
        raise ValueError(f"trajectory {kind}: {key} must be a number or a list of numbers, got {value!r:.60}")
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"trajectory {kind}: {key} must be a number or a list of numbers (rows of equal length), got {value!r:.60}"
        ) from None
    if _has_bool(value):
        raise ValueError(f"trajectory {kind}: {key} holds true/false; give numbers")
    bad = np.argwhere(~np.isfinite(x))
    if bad.size:
        where = ", ".join(map(str, bad[0]))
        raise ValueError(f"trajectory {kind}: {key}[{where}] is {x[tuple(bad[0])]}; give finite numbers")
    return x


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, list | tuple):
        return any(_has_bool(v) for v in value)
    return False


def per_joint(kind: str, key: str, value: Any, model: pin.Model, positive: bool = False) -> np.ndarray:
    """One value per joint coordinate (nv) from a scalar or a list of nv numbers."""
    x = _finite_array(kind, key, value)
    if x.ndim == 0:
        x = np.full(model.nv, float(x))
    if x.shape != (model.nv,):
        raise ValueError(
            f"trajectory {kind}: {key} has {x.size} values for {model.nv} joints; give one number or {model.nv}"
        )
    if positive and np.any(~(x > 0)):
        j = int(np.argmax(~(x > 0)))
        raise ValueError(
            f"trajectory {kind}: {key} must be positive, joint {joint_of_velocity(model, j)!r} has {x[j]:g}"
        )
    return x


def vector(kind: str, key: str, value: Any, size: int) -> np.ndarray:
    """A list of exactly ``size`` finite numbers."""
    x = _finite_array(kind, key, value)
    if x.shape != (size,):
        raise ValueError(f"trajectory {kind}: {key} must be a list of {size} numbers, got {value!r:.60}")
    return x


def matrix(kind: str, key: str, value: Any, columns: int | None, what: str = "joint") -> np.ndarray:
    """Rows of finite numbers, ``columns`` per row (one per ``what``) when given."""
    if not isinstance(value, list | tuple | np.ndarray) or len(value) == 0:
        raise ValueError(f"trajectory {kind}: {key} must be a list of rows of numbers, got {value!r:.60}")
    for i, row in enumerate(value):
        if not isinstance(row, list | tuple | np.ndarray):
            raise ValueError(f"trajectory {kind}: {key} row {i} must be a list of numbers, got {row!r:.60}")
        if columns is not None and len(row) != columns:
            raise ValueError(f"trajectory {kind}: {key} row {i} has {len(row)} values; give {columns}, one per {what}")
    widths = {len(r) for r in value}
    if len(widths) > 1:
        raise ValueError(f"trajectory {kind}: {key} rows have different lengths ({sorted(widths)}); give equal rows")
    return _finite_array(kind, key, value)


def times_of(kind: str, value: Any, key: str = "times", first_zero: bool = True) -> np.ndarray:
    """Strictly increasing finite times (s), the first 0 when ``first_zero``."""
    t = _finite_array(kind, key, value)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"trajectory {kind}: {key} must be a list of at least two times in s, got {value!r:.60}")
    if first_zero and t[0] != 0:
        raise ValueError(f"trajectory {kind}: {key} must start at 0, got {t[0]:g}; shift the times")
    steps = np.diff(t)
    if np.any(~(steps > 0)):
        i = int(np.argmax(~(steps > 0))) + 1
        raise ValueError(f"trajectory {kind}: {key} must increase strictly; {key}[{i}] = {t[i]:g} follows {t[i - 1]:g}")
    return t


# --- coordinates and configurations -------------------------------------------------------------


def euclidean(model: pin.Model) -> bool:
    """Whether configurations are the joint coordinates themselves (no continuous joints)."""
    return model.nq == model.nv


def coordinates(kind: str, key: str, value: Any, model: pin.Model) -> np.ndarray:
    """Joint coordinates (nv: rad, m for prismatic) from a list of nv values, or of nq values (a
    configuration, for an arm with continuous joints) mapped back by ``pin.difference`` from the
    neutral configuration."""
    x = _finite_array(kind, key, value)
    if x.shape == (model.nv,):
        return x
    if x.shape == (model.nq,):
        return pin.difference(model, pin.neutral(model), x)
    raise ValueError(f"trajectory {kind}: {key} has {x.size} values for {model.nv} joint coordinates; give {model.nv}")


def configurations(model: pin.Model | None, X: np.ndarray) -> np.ndarray:
    """The configurations (rows of nq) of joint coordinates X (rows of nv): X itself on a
    Euclidean arm, else ``pin.integrate`` from the neutral configuration row by row."""
    if model is None or euclidean(model):
        return X
    q0 = pin.neutral(model)
    return np.array([pin.integrate(model, q0, x) for x in X]).reshape(len(X), model.nq)


def limit_violation(model: pin.Model, X: np.ndarray, margin: float = 1e-9) -> tuple[int, int] | None:
    """(row, velocity index) of the first coordinate of X (rows of nv coordinates) outside the
    joint limits of a revolute or prismatic joint, or ``None``."""
    for j in model.joints[1:]:
        if j.nq != 1 or j.nv != 1:
            continue
        lo, hi = float(model.lowerPositionLimit[j.idx_q]), float(model.upperPositionLimit[j.idx_q])
        col = X[:, j.idx_v]
        bad = np.flatnonzero((col < lo - margin) | (col > hi + margin))
        if bad.size:
            return int(bad[0]), j.idx_v
    return None


def check_limits(kind: str, model: pin.Model, X: np.ndarray, where: Callable[[int], str]) -> None:
    """``ValueError`` naming the joint, its value and limits and ``where(row)`` (a row, a key, a
    time) when a coordinate of X leaves its joint's limits."""
    found = limit_violation(model, X)
    if found is None:
        return
    row, k = found
    jid = next(j for j in range(1, model.njoints) if model.idx_vs[j] == k)
    lo, hi = model.lowerPositionLimit[model.idx_qs[jid]], model.upperPositionLimit[model.idx_qs[jid]]
    raise ValueError(
        f"trajectory {kind}: {where(row)} joint {model.names[jid]!r} = {X[row, k]:.6g} is outside its limits "
        f"[{lo:.6g}, {hi:.6g}]; keep the motion inside them"
    )
