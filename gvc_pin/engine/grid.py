"""The time grid of a run, its recorded rows, and the references sampled on it."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from ..trajectories import sample

MAX_STEPS = 2_000_000
"""At most this many RK4 steps in one run unless ``max_steps`` says otherwise (some 10 minutes)."""
CHUNK = 4096
"""Steps whose reference is sampled at once (vectorized), ahead of the integration."""


def time_grid(duration: float, dt: float, max_steps: int = MAX_STEPS) -> np.ndarray:
    """t_k = k dt up to ``duration`` (the last step shortened to end on it); ``ValueError``
    naming ``dt``, ``duration`` or ``max_steps`` before anything is allocated."""
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration}")
    if dt > duration:
        raise ValueError(f"dt = {dt:g} s is longer than the duration {duration:g} s; give dt <= duration")
    steps = np.ceil(duration / dt - 1e-9)
    if steps > max_steps:
        raise ValueError(
            f"{steps:.3g} RK4 steps (duration {duration:g} s / dt {dt:g} s) exceed max_steps = {max_steps}; "
            "raise max_steps, shorten the duration or lengthen dt"
        )
    n = int(steps)
    return np.minimum(np.arange(n + 1) * dt, duration)


def record_rows(n: int, every: int) -> np.ndarray:
    """Indices of the recorded steps of an n-point grid: every ``every``-th, and the last."""
    rows = np.arange(0, n, every)
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def trajectory_key(trajectory) -> tuple:
    """Trajectories equal by value share their samples (a gain study has one): quintics by their
    ends, other kinds by their table (``spec()``), anything else by identity."""
    try:
        return (type(trajectory), trajectory.q_start.tobytes(), trajectory.q_goal.tobytes(), trajectory.t_f,
                id(trajectory.model))  # fmt: skip
    except AttributeError:
        spec = getattr(trajectory, "spec", None)
        if callable(spec):
            return (type(trajectory), json.dumps(spec(), sort_keys=True, default=str))
        return (id(trajectory),)


class References:
    """(θ_d, θ̇_d, θ̈_d) of the live runs at the grid times and the step midpoints, sampled a
    chunk of steps at a time once per distinct trajectory, then laid out in live-run order (one
    row for all when the runs share one trajectory)."""

    def __init__(self, trajectories: Sequence, t: np.ndarray):
        keys: dict[tuple, int] = {}
        self.index = np.array([keys.setdefault(trajectory_key(tr), len(keys)) for tr in trajectories])
        self.unique: list = [None] * len(keys)
        for tr, u in zip(trajectories, self.index.tolist(), strict=True):
            self.unique[u] = self.unique[u] or tr
        self.t, self.start = t, -1
        self.size = max(16, CHUNK // len(keys)) if len(keys) > 1 else CHUNK
        self.live = self.index

    def select(self, rows: np.ndarray) -> None:
        self.live = self.index[rows]
        if self.start >= 0 and len(self.unique) > 1:
            self._layout()

    def _layout(self) -> None:
        if len(self.unique) == 1:
            self.grid = tuple(x[:, 0] for x in self._grid)
            self.mid = tuple(x[:, 0] for x in self._mid)
        else:
            self.grid = tuple(x[:, self.live] for x in self._grid)
            self.mid = tuple(x[:, self.live] for x in self._mid)

    def _sample(self, k: int) -> None:
        self.start = k
        t = self.t[k : k + self.size + 1]
        mid = t[:-1] + 0.5 * (t[1:] - t[:-1])
        grid = [sample(tr, t) for tr in self.unique]
        half = [sample(tr, mid) if len(mid) else sample(tr, t[:1]) for tr in self.unique]
        self._grid = tuple(np.stack([g[i] for g in grid], axis=1) for i in range(3))  # [len, U, ·]
        self._mid = tuple(np.stack([g[i] for g in half], axis=1) for i in range(3))
        self._layout()

    def at(self, k: int):
        """(reference at t_k, at t_k + h/2, at t_(k+1)), each a tuple of [b, ·] arrays or single
        rows (the last None at the end of the grid)."""
        if self.start < 0 or not self.start <= k < self.start + self.size:
            self._sample(k)
        i = k - self.start
        g, m = self.grid, self.mid
        j = min(i, len(m[0]) - 1)
        return (
            (g[0][i], g[1][i], g[2][i]),
            (m[0][j], m[1][j], m[2][j]),
            (g[0][i + 1], g[1][i + 1], g[2][i + 1]) if i + 1 < len(g[0]) else None,
        )


__all__ = ["CHUNK", "MAX_STEPS", "References", "record_rows", "time_grid", "trajectory_key"]
