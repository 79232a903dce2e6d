"""Users' estimators (docs/sensing.md): the stage between the sensors and the controllers.

``AltitudeObserver`` is a :class:`rotorsmc.plugins.StateEstimator`: a Luenberger observer of
the altitude and climb rate, predicted with the paper's altitude model (eq 1:
z̈ = u_z cos φ cos θ / m - g, with the thrust the plant received at the previous sample) and
corrected by the measured altitude with both observer poles at ``-bandwidth`` rad/s; every
other channel passes as measured. ``PassThrough`` hands the controllers the measurements as
they are (the built-in ``none``). ``PythonLowPass`` is the built-in first-order low-pass of
every channel written as plain Python (reference backend only).

Each is compiled (numba) where it should run on both backends; ``estimate`` is called once per
integration step, after the sensors, with the previous estimate in ``estimate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from rotorsmc.plugins import StateEstimator

Z, VZ, PHI, THETA = 4, 5, 6, 8  # plant-state indices (docs/conventions.md)


@njit(cache=True)
def altitude_observer_start(measured, params, state):
    """Start at the first measured altitude and climb rate (state: ẑ m, ż̂ m/s, last t s)."""
    state[0] = measured[Z]
    state[1] = measured[VZ]
    state[2] = 0.0


@njit(cache=True)
def altitude_observer(t, measured, applied, params, state, estimate):
    """One step of the observer: predict over the time since the last call, then correct
    with the measured altitude (gains 2 ω and ω², forward Euler)."""
    mass, gravity, bandwidth = params[0], params[1], params[2]
    dt = t - state[2]
    state[2] = t
    z, vz = state[0], state[1]
    if dt > 0.0:
        tilt = math.cos(measured[PHI]) * math.cos(measured[THETA])
        acceleration = applied[0] * tilt / mass - gravity
        z, vz = z + dt * vz, vz + dt * acceleration
        innovation = measured[Z] - z
        z += dt * 2.0 * bandwidth * innovation
        vz += dt * bandwidth * bandwidth * innovation
    state[0], state[1] = z, vz
    for i in range(estimate.size):
        estimate[i] = measured[i]
    estimate[Z], estimate[VZ] = z, vz


@dataclass(frozen=True)
class AltitudeObserver(StateEstimator):
    """Altitude observer: ``mass`` kg and ``gravity`` m/s² of the model it predicts with
    (Table 1's nominal vehicle by default), poles at -``bandwidth`` rad/s."""

    mass: float = 3.091
    gravity: float = 9.81
    bandwidth: float = 20.0
    state_count = 3
    estimate = altitude_observer
    start = altitude_observer_start


@njit(cache=True)
def pass_through(t, measured, applied, params, state, estimate):
    for i in range(estimate.size):
        estimate[i] = measured[i]


@dataclass(frozen=True)
class PassThrough(StateEstimator):
    """The measurements as they are (what ``kind = "none"`` does)."""

    estimate = pass_through


def python_low_pass(t, measured, applied, params, state, estimate):
    """x̂ ← x̂ + α (y - x̂), α = params[0] for every channel (the built-in low-pass's form)."""
    alpha = params[0]
    for i in range(len(estimate)):
        estimate[i] = estimate[i] + alpha * (measured[i] - estimate[i])


@dataclass(frozen=True)
class PythonLowPass(StateEstimator):
    """A first-order low-pass of every channel with per-step factor ``alpha`` (plain Python:
    the reference backend only)."""

    alpha: float = 0.1
    estimate = python_low_pass
