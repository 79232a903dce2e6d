"""Subsystem controllers: PD (eq 54), ISMC (eq 55-57) and the robust controller RC (eq 6-14, 51-53).

Each subsystem (z, φ, θ, ψ) is a double integrator ``ẋ = A x + B u + ξ`` with
``A = [[0, 1], [0, 0]]`` and ``B = [0, b]^T`` (docs/paper-notes.md, M3, eq 39), regulated on
the tracking error ``e = [e1, e2] = [x - x_ref, ẋ - ẋ_ref]``. A controller is a frozen
dataclass with a ``kind`` code; :meth:`Controller.to_array` lays its parameters out as one row
per subsystem for the compiled law :func:`controller_law`. Controller states (two per
subsystem) live in the closed-loop state and are integrated with the plant.

Sign convention: every law opposes the error, e.g. PD is ``u = -(k_p e1 + k_d e2)``. The paper
prints eq 54 as ``u = k_p x̄ + k_d ẋ̄``, which with ``e = x - x_ref`` and positive gains is
unstable; the minus sign is the only reading under which its gains stabilise the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .compiled.layout import (
    C_B2,
    C_C1,
    C_C2,
    C_C3,
    C_EPS,
    C_INV,
    C_K1,
    C_K2,
    C_K3,
    C_Q1,
    C_Q2,
    C_R,
    C_RHO,
    C_SW,
    C_T00,
    C_T11,
    I_B,
    I_EPS,
    I_G1,
    I_G2,
    I_RHO,
    I_SW,
    ISMC_KIND,
    N_CTRL_PARAMS,
    P_KD,
    P_KP,
    PD_KIND,
    RC_KIND,
)
from .conventions import SUBSYSTEMS
from .errors import ConfigError
from .validation import number as _num
from .vehicle import Vehicle

CONTROLLER_KINDS = {"pd": PD_KIND, "ismc": ISMC_KIND, "rc": RC_KIND}

SWITCHING = {"sign": 0, "saturation": 1, "tanh": 2}
"""Switching functions: sign (default), sat(s/ε) with a boundary layer ε, tanh(s/ε)."""

LAWS = ("corrected", "printed")
"""RC law variants: eq 14 with the ``+ K2 R`` term restored (default) or as printed."""


PAPER_PD_GAINS = {"z": (2.0, 1.0), "phi": (2.5, 1.0), "theta": (2.5, 1.0), "psi": (2.5, 1.0)}
PAPER_ISMC_G = {"z": (0.15, 0.15), "phi": (0.11, 0.11), "theta": (0.11, 0.11), "psi": (0.11, 0.11)}
PAPER_ISMC_RHO = {"z": 100.0, "phi": 100.0, "theta": 100.0, "psi": 100.0}
PAPER_RC_GAINS = {  # (K1, K2, K3) of eq 51
    "z": (0.03118, 0.02348, 0.0188),
    "phi": (6.236, 2.348, 0.0376),
    "theta": (1.559, 0.2348, 0.0376),
    "psi": (0.3118, 0.2348, 0.188),
}
PAPER_RC_R = {"z": -167.487, "phi": -1.674, "theta": -1.674, "psi": -1.674}  # eq 52
PAPER_RC_RHO = {"z": 7.95455, "phi": 0.0795, "theta": 0.0795, "psi": 0.0795}
PAPER_RC_T = {"z": (-1.0, 100.0), "phi": (-1.0, 1.0), "theta": (-1.0, 1.0), "psi": (-1.0, 1.0)}


def _per_subsystem(name: str, value: object, width: int) -> dict[str, tuple[float, ...]]:
    if not isinstance(value, dict):
        raise ConfigError(name, value, f"must be a table with keys {list(SUBSYSTEMS)}")
    unknown = set(value) - set(SUBSYSTEMS)
    if unknown:
        raise ConfigError(
            f"{name}.{sorted(unknown)[0]}",
            value[sorted(unknown)[0]],
            f"unknown subsystem; valid keys: {list(SUBSYSTEMS)}",
        )
    out = {}
    for s in SUBSYSTEMS:
        if s not in value:
            raise ConfigError(f"{name}.{s}", None, "is missing")
        v = value[s]
        v = (v,) if width == 1 and not isinstance(v, (list, tuple)) else v
        if not isinstance(v, (list, tuple)) or len(v) != width:
            raise ConfigError(f"{name}.{s}", v, f"must be a list of {width} numbers")
        out[s] = tuple(_num(f"{name}.{s}[{i}]", x) for i, x in enumerate(v))
    return out


def _switching(name: str, value: object) -> str:
    if value not in SWITCHING:
        raise ConfigError(name, value, f"must be one of {list(SWITCHING)}")
    return str(value)


class Controller:
    """Interface of a subsystem controller.

    ``sample_period`` (s, a field of every built-in controller): 0 runs the law in continuous
    time, as in the paper; Ts > 0 runs it as a digital controller at t = 0, Ts, 2 Ts, ...:
    everything the controller computes (its actions, its states' and the outer-loop filters'
    rates, eq 41-48 included) is computed from the measurements at the sample and held
    (zero-order hold) until the next. The controller's states therefore advance by forward
    Euler over Ts (docs/sensing.md).
    """

    kind: int
    name: str
    sample_period: float = 0.0

    def hold_steps(self, step: float) -> int:
        """Integration steps between the controller's samples (0: continuous time); refuses a
        period that is not a whole number (>= 1) of steps of ``step`` s."""
        ts = self.sample_period
        if ts == 0.0:
            return 0
        k = round(ts / step)
        if k < 1 or abs(k * step - ts) > 1e-9 * ts:
            raise ConfigError(
                "controller.sample_period", ts,
                f"must be a whole number (>= 1) of integration steps of {step:g} s",
            )  # fmt: skip
        return k

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        """Parameter rows (4, N_CTRL_PARAMS), one per subsystem, for :func:`controller_law`."""
        raise NotImplementedError  # pragma: no cover


def _sample_period(controller: Controller) -> None:
    v = controller.sample_period
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ConfigError("controller.sample_period", v, "must be a number of seconds >= 0")
    object.__setattr__(controller, "sample_period", float(v))


@dataclass(frozen=True)
class PD(Controller):
    """PD law of eq 54, ``u = -(k_p e1 + k_d e2)`` per subsystem.

    ``gains[s] = (k_p, k_d)``: for z in (m/s^2)/m and (m/s^2)/(m/s); for the angles in N m/rad
    and N m s/rad. Paper values: kpz 2, kdz 1, kp = 2.5, kd = 1 for φ, θ, ψ.
    """

    gains: dict = field(default_factory=lambda: dict(PAPER_PD_GAINS))
    sample_period: float = 0.0
    kind = PD_KIND
    name = "pd"

    def __post_init__(self) -> None:
        _sample_period(self)
        g = _per_subsystem("controller.gains", self.gains, 2)
        for s, (kp, kd) in g.items():
            if kp <= 0 or kd <= 0:
                raise ConfigError(f"controller.gains.{s}", [kp, kd], "gains must be > 0")
        object.__setattr__(self, "gains", g)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.gains.items())))

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        p = np.zeros((len(SUBSYSTEMS), N_CTRL_PARAMS))
        for i, s in enumerate(SUBSYSTEMS):
            p[i, P_KP], p[i, P_KD] = self.gains[s]
        return p


@dataclass(frozen=True)
class ISMC(Controller):
    """Integral sliding mode control, eq 55-57, on the error coordinates (docs/paper-notes.md, C2).

    ``σ = G (e - e(0)) - G ∫ (A e + B u0) dτ``, ``u = u0 + u1``, ``u0`` the PD law,
    ``u1 = -(G B)^T ρ sw(σ)``. ``G[s] = (G1, G2)``, ``rho[s]`` (same unit as the input per unit
    of G B). Paper: G = [0.15, 0.15] (z), [0.11, 0.11] (angles), ρ = 100.
    ``switching`` is ``sign`` (paper) or a boundary layer ``saturation``/``tanh`` of width
    ``boundary_layer`` (units of σ).
    """

    pd: PD = field(default_factory=PD)
    G: dict = field(default_factory=lambda: dict(PAPER_ISMC_G))
    rho: dict = field(default_factory=lambda: dict(PAPER_ISMC_RHO))
    switching: str = "sign"
    boundary_layer: float = 0.01
    sample_period: float = 0.0
    kind = ISMC_KIND
    name = "ismc"

    def __post_init__(self) -> None:
        _sample_period(self)
        if not isinstance(self.pd, PD):
            raise ConfigError("controller.pd", self.pd, "must be a PD controller")
        object.__setattr__(self, "G", _per_subsystem("controller.G", self.G, 2))
        rho = {k: v[0] for k, v in _per_subsystem("controller.rho", self.rho, 1).items()}
        for s, r in rho.items():
            if r < 0:
                raise ConfigError(f"controller.rho.{s}", r, "must be >= 0")
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "switching", _switching("controller.switching", self.switching))
        object.__setattr__(
            self,
            "boundary_layer",
            _num("controller.boundary_layer", self.boundary_layer, positive=True),
        )
        for s in SUBSYSTEMS:
            if self.G[s][1] == 0.0:
                raise ConfigError(
                    f"controller.G.{s}", list(self.G[s]), "needs G B != 0, i.e. G2 != 0 (eq 55)"
                )

    def __hash__(self) -> int:
        return hash(
            (
                self.pd,
                tuple(sorted(self.G.items())),
                tuple(sorted(self.rho.items())),
                self.switching,
                self.boundary_layer,
            )
        )

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        p = self.pd.to_array(nominal)
        b = nominal.input_gains
        for i, s in enumerate(SUBSYSTEMS):
            p[i, I_G1], p[i, I_G2] = self.G[s]
            p[i, I_RHO] = self.rho[s]
            p[i, I_B] = b[s]
            p[i, I_SW] = SWITCHING[self.switching]
            p[i, I_EPS] = self.boundary_layer
        return p


@dataclass(frozen=True)
class RCSubsystem:
    """Robust-controller parameters of one subsystem (eq 8, 14, 50-52).

    ``T`` is the diagonal (T11, T22) of the transformation z = T e (eq 50, whose T are
    diagonal; docs/paper-notes.md, C3), ``R`` the adjoint gain (φ = z2 + R z1),
    ``K1, K2, K3`` the PID-surface gains, ``rho`` the switching gain (units of u̇ per unit of
    ℬ2 K3).
    """

    T: tuple[float, float]
    R: float
    K1: float
    K2: float
    K3: float
    rho: float

    def __post_init__(self) -> None:
        t = self.T
        if not isinstance(t, (list, tuple)) or len(t) != 2:
            raise ConfigError("controller.T", t, "must be [T11, T22]")
        object.__setattr__(self, "T", tuple(_num(f"controller.T[{i}]", v) for i, v in enumerate(t)))
        if self.T[0] == 0.0 or self.T[1] == 0.0:
            raise ConfigError("controller.T", list(self.T), "must be invertible")
        object.__setattr__(self, "R", _num("controller.R", self.R))
        for f in ("K1", "K2", "K3"):
            object.__setattr__(self, f, _num(f"controller.{f}", getattr(self, f), positive=True))
        object.__setattr__(self, "rho", _num("controller.rho", self.rho, nonneg=True))


@dataclass(frozen=True)
class RobustController(Controller):
    """The paper's robust controller RC: dynamic SMC with a PID sliding surface (eq 6-14, 51-53).

    Per subsystem, with z = T e, 𝒜 = T A T⁻¹, ℬ = T B (computed, never the printed 𝒜, ℬ):
    adjoint ``φ = z2 + R z1``; surface ``Φ = K1 φ + K2 ∫φ + K3 φ̇`` with ``φ̇`` from the nominal
    model ``Q1 z1 + Q2 z2 + ℬ2 u``; dynamic control ``u(0) = 0``,
    ``u̇ = -(ℬ2 K3)⁻¹ [C1 z1 + C2 z2 + C3 u + ρ sw(Φ)]`` with
    ``C1 = K3 (Q1 𝒜11 + Q2 𝒜21) + K1 Q1 + K2 R`` (``law="corrected"``; ``"printed"`` drops
    ``K2 R`` as eq 14 does), ``C2 = K3 (Q1 𝒜12 + Q2 𝒜22) + K2 + K1 Q2``, ``C3 = (K3 Q2 + K1) ℬ2``.
    """

    subsystems: dict = field(default_factory=dict)
    law: str = "corrected"
    switching: str = "sign"
    boundary_layer: float = 0.01
    preset: str = "custom"
    sample_period: float = 0.0
    kind = RC_KIND
    name = "rc"

    def __post_init__(self) -> None:
        _sample_period(self)
        if not isinstance(self.subsystems, dict) or set(self.subsystems) != set(SUBSYSTEMS):
            raise ConfigError(
                "controller.subsystems", self.subsystems, f"must define each of {list(SUBSYSTEMS)}"
            )
        for s, v in self.subsystems.items():
            if not isinstance(v, RCSubsystem):
                raise ConfigError(f"controller.subsystems.{s}", v, "must be an RCSubsystem")
        if self.law not in LAWS:
            raise ConfigError("controller.law", self.law, f"must be one of {list(LAWS)}")
        object.__setattr__(self, "switching", _switching("controller.switching", self.switching))
        object.__setattr__(
            self,
            "boundary_layer",
            _num("controller.boundary_layer", self.boundary_layer, positive=True),
        )

    def __hash__(self) -> int:
        return hash(
            (tuple(sorted(self.subsystems.items())), self.law, self.switching, self.boundary_layer)
        )

    @classmethod
    def paper(cls, **kwargs) -> RobustController:
        """The paper's preset: R, K1..K3, ρ and T of eq 50-52."""
        subs = {
            s: RCSubsystem(PAPER_RC_T[s], PAPER_RC_R[s], *PAPER_RC_GAINS[s], PAPER_RC_RHO[s])
            for s in SUBSYSTEMS
        }
        return cls(subsystems=subs, preset="paper", **kwargs)

    def linear_blocks(self, subsystem: str, nominal: Vehicle) -> dict[str, float]:
        """𝒜 blocks, ℬ2, Q1, Q2 and C1..C3 of one subsystem (scalars for the 2-state case)."""
        p = self.subsystems[subsystem]
        b = nominal.input_gains[subsystem]
        t1, t2 = p.T
        A = np.array([[0.0, 1.0], [0.0, 0.0]])
        T = np.diag([t1, t2])
        Acal = T @ A @ np.linalg.inv(T)
        B2 = t2 * b
        A11, A12, A21, A22 = Acal[0, 0], Acal[0, 1], Acal[1, 0], Acal[1, 1]
        Q1 = A21 + p.R * A11
        Q2 = A22 + p.R * A12
        C1 = p.K3 * (Q1 * A11 + Q2 * A21) + p.K1 * Q1
        if self.law == "corrected":
            C1 += p.K2 * p.R
        C2 = p.K3 * (Q1 * A12 + Q2 * A22) + p.K2 + p.K1 * Q2
        C3 = (p.K3 * Q2 + p.K1) * B2
        return dict(A11=A11, A12=A12, A21=A21, A22=A22, B2=B2, Q1=Q1, Q2=Q2, C1=C1, C2=C2, C3=C3)

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        out = np.zeros((len(SUBSYSTEMS), N_CTRL_PARAMS))
        for i, s in enumerate(SUBSYSTEMS):
            p = self.subsystems[s]
            k = self.linear_blocks(s, nominal)
            row = out[i]
            row[C_T00], row[C_T11] = p.T
            row[C_R], row[C_Q1], row[C_Q2], row[C_B2] = p.R, k["Q1"], k["Q2"], k["B2"]
            row[C_K1], row[C_K2], row[C_K3], row[C_RHO] = p.K1, p.K2, p.K3, p.rho
            row[C_C1], row[C_C2], row[C_C3] = k["C1"], k["C2"], k["C3"]
            row[C_SW], row[C_EPS] = SWITCHING[self.switching], self.boundary_layer
            row[C_INV] = 1.0 / (k["B2"] * p.K3)
        return out


# Each law: control of subsystem ``i`` and the derivative of its two controller states, from
# the subsystem's parameter row ``cp[i]``, the error (e1, e2), the initial error (e0_1, e0_2;
# ISMC) and the controller states (c1, c2). Returns ``(u, dc1/dt, dc2/dt, sliding variable σ
# or Φ, adjoint φ)``. ``kind`` is unused by the per-law functions: every law has the signature
# of :func:`controller_law`, so a kernel binds one law or the dispatcher by the same name.
