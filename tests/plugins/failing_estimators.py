"""A compiled estimator that passes the measurements through, and raises after ``fail_at`` s
(tests/test_sensing.py): one kernel for the identity check and the failed-run check."""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from rotorsmc.plugins import StateEstimator


@njit(cache=True)
def _through_until(t, measured, applied, params, state, estimate):
    if t > params[0]:
        raise ValueError("the estimator lost its fix")
    for i in range(estimate.size):
        estimate[i] = measured[i]


@dataclass(frozen=True)
class ThroughUntil(StateEstimator):
    """The measurements as they are until ``fail_at`` s, then a ValueError."""

    fail_at: float = math.inf
    estimate = _through_until
