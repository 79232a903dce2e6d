"""Subsystem control laws: PD (eq 54), ISMC (eq 55-57) and the robust controller RC (eq 6-14).

Each subsystem (z, φ, θ, ψ) is the double integrator ``ė1 = e2``, ``ė2 = b u + ξ`` on the
tracking error ``e = (e1, e2) = (x - x_ref, ẋ - ẋ_ref)`` with the input gain ``b`` of
:func:`input_gain`. A law maps the error, the error at t = 0 and its own two states to a
:class:`LawOutput`. Every law opposes a positive error (docs/paper-notes.md, eq 54).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..controllers import ISMC, PD, Controller, RobustController
from ..errors import ConfigError
from ..vehicle import Vehicle


class LawOutput(NamedTuple):
    """What a subsystem law gives at one instant.

    ``control`` is ū_z in m/s² for z, a torque in N m for the angles; ``state_rates`` the
    derivatives of the law's two states; ``surface`` its sliding variable (σ or Φ, 0 for PD);
    ``adjoint`` the RC's adjoint variable φ (else 0).
    """

    control: float
    state_rates: tuple[float, ...]
    surface: float
    adjoint: float
    diagnostics: tuple[float, ...] = ()  # a plug-in's, in the order of its names


def input_gain(vehicle: Vehicle, subsystem: str) -> float:
    """b of the subsystem's double integrator (eq 2; docs/paper-notes.md, eq 39).

    ``b_z = 1`` (ū_z is an acceleration), ``b_φ = Izz/a1``, ``b_θ = 1/Iyy``, ``b_ψ = Ixx/a1``.
    """
    a1 = vehicle.Ixx * vehicle.Izz - vehicle.Ixz * vehicle.Ixz
    return {
        "z": 1.0,
        "phi": vehicle.Izz / a1,
        "theta": 1.0 / vehicle.Iyy,
        "psi": vehicle.Ixx / a1,
    }[subsystem]


def sign(s: float) -> float:
    """sign(s) with sign(0) = 0 and sign(NaN) = 0."""
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


def switching(function: str, s: float, boundary_layer: float) -> float:
    """The switching function: ``sign`` (the paper), ``saturation`` sat(s/ε) or ``tanh``."""
    if function == "sign":
        return sign(s)
    if function == "saturation":
        return max(-1.0, min(1.0, s / boundary_layer))
    if function == "tanh":
        return math.tanh(s / boundary_layer)
    raise ConfigError("controller.switching", function, "unknown switching function")


@dataclass(frozen=True)
class PDLaw:
    """Eq 54 with the sign that stabilises: ``u = -(k_p e1 + k_d e2)``."""

    kp: float
    kd: float

    def __call__(self, error, initial_error, states) -> LawOutput:
        return LawOutput(-(self.kp * error[0] + self.kd * error[1]), (0.0, 0.0), 0.0, 0.0)


@dataclass(frozen=True)
class ISMCLaw:
    """Eq 55-57 on the error coordinates, A = [[0, 1], [0, 0]], B = [0, b]ᵀ.

    ``σ = G (e - e(0)) - G ∫(A e + B u0) dτ``; the law's first state is that integral's
    G-image ``c = G ∫(A e + B u0)``, so ``ċ = G1 e2 + G2 b u0``. ``u = u0 + u1`` with u0 the
    PD law and ``u1 = -(G B)ᵀ ρ sw(σ) = -G2 b ρ sw(σ)``.
    """

    nominal: PDLaw
    G: tuple[float, float]
    rho: float
    b: float
    switching: str
    boundary_layer: float

    def __call__(self, error, initial_error, states) -> LawOutput:
        u0 = self.nominal(error, initial_error, states).control
        g1, g2 = self.G
        sigma = g1 * (error[0] - initial_error[0]) + g2 * (error[1] - initial_error[1]) - states[0]
        u1 = -(g2 * self.b) * self.rho * switching(self.switching, sigma, self.boundary_layer)
        integrand = g1 * error[1] + g2 * self.b * u0
        return LawOutput(u0 + u1, (integrand, 0.0), sigma, 0.0)


@dataclass(frozen=True)
class RCLaw:
    """The dynamic sliding-mode law of eq 8 and 14 (corrected, or as printed) for one subsystem.

    With ``z = T e``, ``𝒜 = T A T⁻¹``, ``ℬ = T B`` (eq 7, computed, never the printed ones):
    adjoint ``φ = z2 + R z1``; its rate from the nominal model ``φ̇ = Q1 z1 + Q2 z2 + ℬ2 u``
    with ``Q1 = 𝒜21 + R 𝒜11``, ``Q2 = 𝒜22 + R 𝒜12``; surface ``Φ = K1 φ + K2 ∫φ + K3 φ̇``;
    the control u is a state with ``u̇ = -(ℬ2 K3)⁻¹ (C1 z1 + C2 z2 + C3 u + ρ sw(Φ))`` (eq 14).
    The law's states are ``(∫φ, u)``.
    """

    T: list  # 2 x 2, rows
    A: list  # 𝒜 = T A T⁻¹, 2 x 2
    B: list  # ℬ = T B, 2
    R: float
    K1: float
    K2: float
    K3: float
    rho: float
    law: str
    switching: str
    boundary_layer: float
    Q1: float = field(init=False)  # 𝒜21 + R 𝒜11
    Q2: float = field(init=False)  # 𝒜22 + R 𝒜12
    C: tuple[float, float, float] = field(init=False)  # (C1, C2, C3) of eq 14

    def __post_init__(self) -> None:
        # Q1, Q2 and eq 14's coefficients depend on the gains only: computed once.
        q1 = self.A[1][0] + self.R * self.A[0][0]
        q2 = self.A[1][1] + self.R * self.A[0][1]
        object.__setattr__(self, "Q1", q1)
        object.__setattr__(self, "Q2", q2)
        object.__setattr__(self, "C", self.eq14_coefficients())

    def eq14_coefficients(self) -> tuple[float, float, float]:
        """(C1, C2, C3) of eq 14: C1 = K3 (Q1 𝒜11 + Q2 𝒜21) + K1 Q1 (+ K2 R, corrected),
        C2 = K3 (Q1 𝒜12 + Q2 𝒜22) + K2 + K1 Q2, C3 = K3 Q2 ℬ2 + K1 ℬ2."""
        a, b2, q1, q2 = self.A, self.B[1], self.Q1, self.Q2
        c1 = self.K3 * (q1 * a[0][0] + q2 * a[1][0]) + self.K1 * q1
        if self.law == "corrected":
            c1 += self.K2 * self.R  # the term eq 14 drops (docs/paper-notes.md, eq 14)
        c2 = self.K3 * (q1 * a[0][1] + q2 * a[1][1]) + self.K2 + self.K1 * q2
        c3 = self.K3 * q2 * b2 + self.K1 * b2
        return c1, c2, c3

    def __call__(self, error, initial_error, states) -> LawOutput:
        z1 = self.T[0][0] * error[0] + self.T[0][1] * error[1]
        z2 = self.T[1][0] * error[0] + self.T[1][1] * error[1]
        adjoint_integral, u = states
        adjoint = z2 + self.R * z1
        adjoint_rate = self.Q1 * z1 + self.Q2 * z2 + self.B[1] * u
        surface = self.K1 * adjoint + self.K2 * adjoint_integral + self.K3 * adjoint_rate
        c1, c2, c3 = self.C
        sw = switching(self.switching, surface, self.boundary_layer)
        u_rate = -(c1 * z1 + c2 * z2 + c3 * u + self.rho * sw) / (self.B[1] * self.K3)
        return LawOutput(u, (adjoint, u_rate), surface, adjoint)


def pd_laws(controller: PD) -> dict:
    return {s: PDLaw(*controller.gains[s]) for s in controller.gains}


def ismc_laws(controller: ISMC, nominal: Vehicle) -> dict:
    return {
        s: ISMCLaw(
            PDLaw(*controller.pd.gains[s]),
            controller.G[s],
            controller.rho[s],
            input_gain(nominal, s),
            controller.switching,
            controller.boundary_layer,
        )
        for s in controller.G
    }


def rc_laws(controller: RobustController, nominal: Vehicle) -> dict:
    laws = {}
    for s, p in controller.subsystems.items():
        T = np.diag(p.T)
        A = T @ np.array([[0.0, 1.0], [0.0, 0.0]]) @ np.linalg.inv(T)
        B = T @ np.array([0.0, input_gain(nominal, s)])
        laws[s] = RCLaw(
            T.tolist(), A.tolist(), B.tolist(), p.R, p.K1, p.K2, p.K3, p.rho,
            controller.law, controller.switching, controller.boundary_layer,
        )  # fmt: skip
    return laws


LAW_BUILDERS = {
    PD: lambda c, nominal: pd_laws(c),
    ISMC: ismc_laws,
    RobustController: rc_laws,
}
"""The subsystem laws of each controller class the reference model knows."""


def subsystem_laws(controller: Controller, nominal: Vehicle) -> dict:
    """One law per subsystem (z, φ, θ, ψ) for ``controller`` and the nominal vehicle."""
    build = LAW_BUILDERS.get(type(controller))
    if build is None:
        known = ", ".join(c.__name__ for c in LAW_BUILDERS)
        raise ConfigError(
            "controller",
            type(controller).__name__,
            f"is not a controller rotorsmc knows; known: {known}",
        )
    return build(controller, nominal)


class _PluginFunctions:
    """A plug-in's parameters (row ``index`` of its parameter array), sizes and functions as
    plain Python: a numba function runs as its ``py_func``, so the reference backend never
    needs the compiler."""

    def __init__(self, controller, nominal: Vehicle, index: int) -> None:
        from ..plugins import _python_function

        def python(fn):
            return None if fn is None else _python_function(fn)

        self.index = index
        self.params = np.asarray(controller.to_array(nominal)[index], dtype=float)
        self.n_states = int(controller.n_states)
        self.n_diagnostics = len(controller.diagnostics)
        self._law = python(controller.law_function())
        self._start = python(controller.start_function())
        self._update = python(controller.update_function())


class PluginSubsystemLaw(_PluginFunctions):
    """A plug-in's law for one subsystem (rotorsmc.plugins), run as plain Python: a numba
    function runs as its ``py_func``, so the reference backend never needs the compiler.

    ``start(error, state)`` sets the law's states at t = 0; ``(t, error, state)`` gives its
    :class:`LawOutput` (no surface or adjoint: the plug-in's own diagnostics instead)."""

    def start(self, error, state: np.ndarray) -> None:
        if self._start is not None:
            self._start(np.array(error, dtype=float), self.params.copy(), self.index, state)

    def update(self, t: float, error, state: np.ndarray) -> None:
        """A sampled plug-in's update of its states at a sample instant (in place)."""
        if self._update is not None:
            self._update(t, np.array(error, dtype=float), state, self.params.copy(), self.index)

    def __call__(self, t: float, error, state) -> LawOutput:
        rates = np.zeros(self.n_states)
        diagnostics = np.zeros(self.n_diagnostics)
        control = self._law(
            t,
            np.array(error, dtype=float),
            np.array(state, dtype=float),
            self.params.copy(),
            self.index,
            rates,
            diagnostics,
        )
        return LawOutput(float(control), tuple(rates.tolist()), 0.0, 0.0,
                         tuple(diagnostics.tolist()))  # fmt: skip


class PluginFullStateLaw(_PluginFunctions):
    """A plug-in's full-state law (rotorsmc.plugins) run as plain Python."""

    def __init__(self, controller, nominal: Vehicle) -> None:
        super().__init__(controller, nominal, 0)  # one parameter row

    def start(self, plant_state, reference, state: np.ndarray) -> None:
        if self._start is not None:
            self._start(np.array(plant_state), np.array(reference), self.params.copy(), state)

    def update(self, t: float, plant_state, reference, state: np.ndarray) -> None:
        """A sampled plug-in's update of its states at a sample instant (in place)."""
        if self._update is not None:
            self._update(t, np.array(plant_state), np.array(reference), self.params.copy(), state)

    def __call__(self, t, plant_state, reference, state):
        """(actions (ū_z, τφ, τθ, τψ), state rates, diagnostics)."""
        rates = np.zeros(self.n_states)
        diagnostics = np.zeros(self.n_diagnostics)
        action = np.zeros(4)
        self._law(
            t,
            np.array(plant_state, dtype=float),
            np.array(reference, dtype=float),
            self.params.copy(),
            np.array(state, dtype=float),
            rates,
            diagnostics,
            action,
        )
        return tuple(action.tolist()), tuple(rates.tolist()), tuple(diagnostics.tolist())
