"""The robust controller RC for a general linear system, and a compiled simulator for it.

The plant is ``ẋ = A x + B u + ξ(t)`` with ``n`` states and ``m < n`` inputs (eq 4). This module
re-exports the public names of the two modules that hold it, so
``from rotorsmc.linear import LinearRC, simulate_linear`` keeps working:

* :mod:`rotorsmc.linear_rc`: the RC of eq 8, 14 and 16 in general form (:class:`LinearRC`: its
  matrices, closed loop, disturbance term χ and the compiled law :func:`rc_law`, the one
  implementation of the law, to which the hexarotor kernel's scalar law is pinned by a test);
* :mod:`rotorsmc.linear_sim`: a compiled fixed-step simulator of the plant under that RC
  (:func:`simulate_linear`, :class:`LinearDisturbance`, :class:`LinearResponse`).
"""

from __future__ import annotations

from .linear_rc import DOUBLE_INTEGRATOR, DOUBLE_INTEGRATOR_INPUT, LinearRC, rc_law
from .linear_sim import LinearDisturbance, LinearResponse, run_linear, simulate_linear

__all__ = [
    "DOUBLE_INTEGRATOR",
    "DOUBLE_INTEGRATOR_INPUT",
    "LinearDisturbance",
    "LinearRC",
    "LinearResponse",
    "rc_law",
    "run_linear",
    "simulate_linear",
]
