"""The paper's PD (eq 54) and ISMC (eq 55-57) re-written as plug-ins (docs/extending.md).

They give the built-in controllers' numbers on ``scenarios/paper.toml`` (the test suite checks
it to 1e-9), which makes them a template for a law of one's own: ``UserPD`` and ``UserISMC``
are compiled (numba), ``PrototypePD`` is the same PD in plain Python (reference backend only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rotorsmc import SubsystemController

PAPER_KP = {"z": 2.0, "phi": 2.5, "theta": 2.5, "psi": 2.5}
PAPER_KD = {"z": 1.0, "phi": 1.0, "theta": 1.0, "psi": 1.0}


@njit(cache=True)
def pd_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """u = -(k_p e + k_d ė): params = (k_p, k_d)."""
    return -(params[0] * error[0] + params[1] * error[1])


@dataclass(frozen=True)
class UserPD(SubsystemController):
    """PD of eq 54 (k_p, k_d per subsystem; N m/rad and N m s/rad for the angles)."""

    kp: dict = field(default_factory=lambda: dict(PAPER_KP))
    kd: dict = field(default_factory=lambda: dict(PAPER_KD))
    law = pd_law


def prototype_pd_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """The PD law as plain Python: what one writes first, on the reference backend."""
    kp, kd = params[0], params[1]
    return -(kp * error[0] + kd * error[1])


@dataclass(frozen=True)
class PrototypePD(UserPD):
    """UserPD with a plain Python law (reference backend only)."""

    law = prototype_pd_law


@njit(cache=True)
def ismc_start(error, params, subsystem, state):
    """Record the initial error e(0) of eq 55 in states 1 and 2."""
    state[0] = 0.0
    state[1] = error[0]
    state[2] = error[1]


@njit(cache=True)
def ismc_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """Eq 55-57: σ = G (e - e(0)) - c with ċ = G (A e + B u0), u = u0 - (G B) ρ sign(σ).

    params = (k_p, k_d, G1, G2, ρ, b); states (c, e1(0), e2(0)); diagnostic σ."""
    kp, kd, g1, g2, rho, b = params[0], params[1], params[2], params[3], params[4], params[5]
    u0 = -(kp * error[0] + kd * error[1])
    sigma = g1 * (error[0] - state[1]) + g2 * (error[1] - state[2]) - state[0]
    sw = (1.0 if sigma > 0.0 else 0.0) - (1.0 if sigma < 0.0 else 0.0)
    state_rate[0] = g1 * error[1] + g2 * b * u0
    state_rate[1] = 0.0
    state_rate[2] = 0.0
    diagnostics[0] = sigma
    return u0 - g2 * b * rho * sw


@dataclass(frozen=True)
class UserISMC(SubsystemController):
    """ISMC of eq 55-57 with the paper's gains; b, the subsystem's input gain, comes from the
    nominal vehicle (parameter_rows)."""

    kp: dict = field(default_factory=lambda: dict(PAPER_KP))
    kd: dict = field(default_factory=lambda: dict(PAPER_KD))
    G: dict = field(
        default_factory=lambda: {
            "z": (0.15, 0.15), "phi": (0.11, 0.11), "theta": (0.11, 0.11), "psi": (0.11, 0.11)
        }
    )  # fmt: skip
    rho: float = 100.0
    n_states = 3
    diagnostics = ("sigma",)
    law = ismc_law
    start = ismc_start

    def parameter_rows(self, nominal):
        rows = super().parameter_rows(nominal)
        b = np.array([[nominal.input_gains[s]] for s in ("z", "phi", "theta", "psi")])
        return np.hstack([rows, b])
