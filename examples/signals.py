"""A user's disturbance and reference (docs/extending.md): a gust and a figure eight.

``Gust`` is a ``DisturbanceSignal``: ``signal(t, params) -> value`` on the term's channel
(``[[disturbances.terms]] type = "plugin"``). ``FigureEight`` is a ``ReferenceSignal``:
``signal(t, params, out)`` writes the 12 reference values (position, velocity and acceleration
per axis, then yaw and its two derivatives). Both are compiled (numba) so they run on both
backends; ``PythonGust`` is the gust as plain Python (reference backend only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from rotorsmc.plugins import DisturbanceSignal, ReferenceSignal


@njit(cache=True)
def gust_signal(t, params):
    """A 1 - cos gust of ``amplitude`` lasting ``duration`` s from ``start`` s, then calm."""
    amplitude, start, duration = params[0], params[1], params[2]
    if t < start or t > start + duration:
        return 0.0
    return 0.5 * amplitude * (1.0 - math.cos(2.0 * math.pi * (t - start) / duration))


@dataclass(frozen=True)
class Gust(DisturbanceSignal):
    """The 1 - cos gust (amplitude in the term's unit, times in s)."""

    amplitude: float = 1.0
    start: float = 1.0
    duration: float = 2.0
    signal = gust_signal


def python_gust(t, params):
    amplitude, start, duration = params
    if t < start or t > start + duration:
        return 0.0
    return 0.5 * amplitude * (1.0 - math.cos(2.0 * math.pi * (t - start) / duration))


@dataclass(frozen=True)
class PythonGust(Gust):
    """The gust as plain Python (reference backend only)."""

    signal = python_gust


@njit(cache=True)
def figure_eight(t, params, out):
    """x = a sin(ω t), y = a sin(ω t) cos(ω t), z = height, yaw 0 (a figure eight)."""
    a, w, height = params[0], params[1], params[2]
    s, c = math.sin(w * t), math.cos(w * t)
    out[0], out[1], out[2] = a * s, a * w * c, -a * w * w * s
    s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
    out[3], out[4], out[5] = 0.5 * a * s2, a * w * c2, -2.0 * a * w * w * s2
    out[6], out[7], out[8] = height, 0.0, 0.0
    out[9], out[10], out[11] = 0.0, 0.0, 0.0


@dataclass(frozen=True)
class FigureEight(ReferenceSignal):
    """A figure eight of half-width ``a`` m at ``omega`` rad/s, ``height`` m up."""

    a: float = 1.0
    omega: float = 0.3
    height: float = 1.0
    signal = figure_eight
