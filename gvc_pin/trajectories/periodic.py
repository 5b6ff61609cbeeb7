"""Periodic motions: ``sine`` (one harmonic per joint) and ``fourier`` (a finite Fourier series,
the excitation of identification experiments, Swevers et al. 1997).

Both are given in joint coordinates around an ``offset`` (default the scenario's start), never
end, and take ``t_f`` (default the scenario's, 1 s) as the time after which their tracking is
judged (the metrics "after t_f": the start offset has died out by then).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from .base import Motion, Samples, check_keys, check_limits, configurations, coordinates, matrix, number, per_joint
from .registry import register_trajectory


def _said(words: str, row: int) -> str:
    """``words`` whatever the row: the ``where`` of :func:`check_limits` for a one-row check."""
    return words


def _offset(kind: str, spec: Mapping[str, Any], model: pin.Model) -> np.ndarray:
    """The ``offset`` of a periodic motion, else the ``start`` (the scenario's)."""
    key = "offset" if "offset" in spec else "start"
    if key not in spec:
        raise ValueError(f"trajectory {kind}: give offset (joint coordinates), or a start")
    return coordinates(kind, key, spec[key], model)


@register_trajectory("sine")
@dataclass(frozen=True, eq=False)
class Sine(Motion):
    """θ_d,k(t) = offset_k + amplitude_k sin(2π frequency_k t + phase_k), one sine per joint.

    Keys: ``offset`` (rad, m; default the scenario's start), ``amplitude`` (default 0.2),
    ``frequency`` (Hz, default 0.5), ``phase`` (rad, default 0): each a number or one per joint;
    ``t_f`` (s) the time after which tracking is judged. θ̇_d = A ω cos(ωt + φ),
    θ̈_d = −A ω² sin(ωt + φ), ω = 2π f.
    """

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    t_f: float = 1.0
    model: pin.Model | None = field(default=None, repr=False)
    keys: ClassVar[tuple[str, ...]] = ("start", "offset", "amplitude", "frequency", "phase", "t_f")
    DEFAULTS: ClassVar[dict[str, float]] = {"amplitude": 0.2, "frequency": 0.5, "phase": 0.0}

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], model: pin.Model) -> Sine:
        check_keys("sine", spec, cls.keys)
        table = {**cls.DEFAULTS, **spec}
        offset = _offset("sine", spec, model)
        amplitude = per_joint("sine", "amplitude", table["amplitude"], model)
        frequency = per_joint("sine", "frequency", table["frequency"], model)
        if np.any(frequency < 0):
            raise ValueError("trajectory sine: frequency must be >= 0 Hz")
        phase = per_joint("sine", "phase", table["phase"], model)
        t_f = number("sine", "t_f", table.get("t_f", 1.0), minimum=0.0)
        for sign, word in ((1, "offset + amplitude:"), (-1, "offset - amplitude:")):
            check_limits("sine", model, (offset + sign * np.abs(amplitude))[None], functools.partial(_said, word))
        return cls(offset, amplitude, frequency, phase, t_f, model)

    def sample(self, times: np.ndarray) -> Samples:
        t = np.asarray(times, dtype=float)[:, None]
        w = 2.0 * np.pi * self.frequency
        arg = w * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        x = self.offset + self.amplitude * s
        return configurations(self.model, x), (self.amplitude * w) * c, -(self.amplitude * w * w) * s

    def spec(self) -> dict[str, Any]:
        return {
            "kind": "sine",
            "offset": self.offset.tolist(),
            "amplitude": self.amplitude.tolist(),
            "frequency": self.frequency.tolist(),
            "phase": self.phase.tolist(),
            "t_f": self.t_f,
        }


@register_trajectory("fourier")
@dataclass(frozen=True, eq=False)
class Fourier(Motion):
    """θ_d,k(t) = offset_k + Σ_l a_kl sin(l ω t) + b_kl cos(l ω t), l = 1..L, ω = 2π frequency.

    Keys: ``offset`` (default the scenario's start), ``frequency`` (Hz, the fundamental, default
    0.2), ``a`` and ``b`` (rad: one row of L harmonics per joint, or one row for every joint;
    either may be left out), ``t_f`` (s) the time after which tracking is judged.
    θ̇_d = Σ l ω (a cos − b sin), θ̈_d = −Σ (l ω)² (a sin + b cos).
    """

    offset: np.ndarray
    frequency: float
    a: np.ndarray
    b: np.ndarray
    t_f: float = 1.0
    model: pin.Model | None = field(default=None, repr=False)
    keys: ClassVar[tuple[str, ...]] = ("start", "offset", "frequency", "a", "b", "t_f")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], model: pin.Model) -> Fourier:
        check_keys("fourier", spec, cls.keys)
        offset = _offset("fourier", spec, model)
        frequency = number("fourier", "frequency", spec.get("frequency", 0.2), positive=True)
        if "a" not in spec and "b" not in spec:
            raise ValueError("trajectory fourier: give a or b, the sine and cosine amplitudes (rad) of each harmonic")
        coeffs: list[np.ndarray | None] = []
        for key in ("a", "b"):
            value = spec.get(key)
            if value is None:
                coeffs.append(None)
                continue
            rows = [value] if value and not isinstance(value[0], list | tuple) else value
            m = matrix("fourier", key, rows, None, "harmonic")
            if m.shape[0] == 1:
                m = np.repeat(m, model.nv, axis=0)
            if m.shape[0] != model.nv:
                raise ValueError(
                    f"trajectory fourier: {key} has {m.shape[0]} rows for {model.nv} joints; give one row per "
                    "joint (or one row for all)"
                )
            coeffs.append(m)
        width = max(c.shape[1] for c in coeffs if c is not None)
        a, b = (np.zeros((model.nv, width)) if c is None else c for c in coeffs)
        if a.shape != b.shape:
            raise ValueError(f"trajectory fourier: a has {a.shape[1]} harmonics and b {b.shape[1]}; give as many")
        motion = cls(offset, frequency, a, b, number("fourier", "t_f", spec.get("t_f", 1.0), minimum=0.0), model)
        period = np.linspace(0.0, 1.0 / frequency, 64 * width + 1)
        x = motion._coordinates(period)[0]
        check_limits("fourier", model, x, lambda row: f"at t = {period[row]:.4g} s")
        return motion

    def _coordinates(self, times: np.ndarray) -> Samples:
        t = np.asarray(times, dtype=float)[:, None, None]
        w = 2.0 * np.pi * self.frequency * np.arange(1, self.a.shape[1] + 1)  # (L,)
        s, c = np.sin(w * t), np.cos(w * t)  # (m, 1, L)
        x = self.offset + np.sum(self.a * s + self.b * c, axis=2)
        v = np.sum(w * (self.a * c - self.b * s), axis=2)
        acc = -np.sum(w * w * (self.a * s + self.b * c), axis=2)
        return x, v, acc

    def sample(self, times: np.ndarray) -> Samples:
        x, v, a = self._coordinates(times)
        return configurations(self.model, x), v, a

    def spec(self) -> dict[str, Any]:
        return {
            "kind": "fourier",
            "offset": self.offset.tolist(),
            "frequency": self.frequency,
            "a": self.a.tolist(),
            "b": self.b.tolist(),
            "t_f": self.t_f,
        }
