"""Placeholder, replaced by the metrics module of the studies branch."""

from __future__ import annotations

import numpy as np


def metrics(result, t_f: float) -> dict:
    return {"max_abs_tau": np.abs(result.tau).max(axis=0).tolist()}
