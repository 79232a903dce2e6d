"""A super-twisting sliding-mode controller per subsystem, compiled (docs/extending.md).

On the sliding variable ``s = ė + λ e`` of each subsystem (ṡ = λ ė + b u + ξ), the
super-twisting algorithm (a second-order sliding mode: continuous control, finite-time
convergence of s and ṡ) is

    u = (1/b) (-λ ė - k1 |s|^(1/2) sign(s) + v),    v̇ = -k2 sign(s),

with b the subsystem's nominal input gain. Its one state per subsystem is v; its diagnostic
is s. Gains are accelerations (m/s² or rad/s² per unit of s): k1 for the square-root term, k2
for the integral term, λ the surface's slope (1/s).

Fly it: ``rotorsmc study paper --controllers pd,ismc,examples/super_twisting.py:SuperTwisting``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rotorsmc import SubsystemController


@njit(cache=True, error_model="numpy")
def super_twisting_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """params = (λ, k1, k2, b); state = (v,); diagnostics = (s,)."""
    lam, k1, k2, b = params[0], params[1], params[2], params[3]
    s = error[1] + lam * error[0]
    sign_s = (1.0 if s > 0.0 else 0.0) - (1.0 if s < 0.0 else 0.0)
    state_rate[0] = -k2 * sign_s
    diagnostics[0] = s
    return (-lam * error[1] - k1 * math.sqrt(abs(s)) * sign_s + state[0]) / b


@dataclass(frozen=True)
class SuperTwisting(SubsystemController):
    """Super-twisting control of z, φ, θ, ψ (gains per subsystem)."""

    lam: dict = field(default_factory=lambda: {"z": 1.5, "phi": 8.0, "theta": 8.0, "psi": 4.0})
    k1: dict = field(default_factory=lambda: {"z": 3.0, "phi": 12.0, "theta": 12.0, "psi": 8.0})
    k2: dict = field(default_factory=lambda: {"z": 2.0, "phi": 20.0, "theta": 20.0, "psi": 10.0})
    n_states = 1
    diagnostics = ("s",)
    law = super_twisting_law

    def parameter_rows(self, nominal):
        rows = super().parameter_rows(nominal)
        b = np.array([[nominal.input_gains[s]] for s in ("z", "phi", "theta", "psi")])
        return np.hstack([rows, b])
