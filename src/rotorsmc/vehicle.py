"""The multirotor plant: parameters (Table 1) and the compiled equations of motion.

Two models share the state layout of :mod:`rotorsmc.conventions`:

* ``"paper"`` (default): eq 2-3 of the paper, the Newton-Euler model written in Euler angles
  with the body rates taken equal to the Euler-angle rates (the paper's assumption for low
  speeds), cross inertia ``Ixz`` kept.
* ``"rigid_body"``: eq 1 with the full inertia tensor, ``I ω̇ = -ω × I ω + τ``, the body rates
  ``ω = W(η) η̇`` of Z-Y-X Euler angles, and the exact kinematics ``η̈ = W⁻¹ (ω̇ - Ẇ η̇)``. It is
  the higher-fidelity truth model; at small angles and rates it agrees with eq 2.

Both have the same translational dynamics, ``m V̇ = R e3 u_z - m g e3`` (eq 1-2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .compiled.layout import (
    N_VEHICLE_PARAMS,
    V_A1,
    V_G,
    V_INV0,
    V_INV_A1,
    V_INV_IYY,
    V_INV_MASS,
    V_IXX,
    V_IXY,
    V_IXZ,
    V_IYY,
    V_IYZ,
    V_IZZ,
    V_MASS,
)
from .compiled.plant import (
    plant_accel,
)
from .conventions import GRAVITY, S
from .errors import ConfigError
from .validation import number

PLANT_MODELS = ("paper", "rigid_body")


@dataclass(frozen=True)
class Vehicle:
    """Rigid multirotor airframe.

    Parameters
    ----------
    mass
        Total mass m, kg (> 0). Table 1: 3.091.
    Ixx, Iyy, Izz
        Principal moments about the body axes, kg m^2. Table 1: 0.5059, 0.4119, 0.7822.
    Ixz
        Product of inertia Ixz = Izx, kg m^2. Table 1: -0.0910.
    Ixy, Iyz
        Other products of inertia, kg m^2. Table 1: 0. Eq 2 assumes them zero, so the
        ``"paper"`` model rejects non-zero values; the ``"rigid_body"`` model accepts them.
    gravity
        g, m/s^2.
    model
        ``"paper"`` (eq 2-3) or ``"rigid_body"`` (eq 1).
    """

    mass: float = 3.091
    Ixx: float = 0.5059
    Iyy: float = 0.4119
    Izz: float = 0.7822
    Ixz: float = -0.0910
    Ixy: float = 0.0
    Iyz: float = 0.0
    gravity: float = GRAVITY
    model: str = "paper"
    _array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("mass", "Ixx", "Iyy", "Izz", "Ixz", "Ixy", "Iyz", "gravity"):
            object.__setattr__(self, name, number(f"vehicle.{name}", getattr(self, name)))
        if self.mass <= 0.0:
            raise ConfigError("vehicle.mass", self.mass, "must be > 0 kg")
        if self.gravity <= 0.0:
            raise ConfigError("vehicle.gravity", self.gravity, "must be > 0 m/s^2")
        if self.model not in PLANT_MODELS:
            raise ConfigError("vehicle.model", self.model, f"must be one of {list(PLANT_MODELS)}")
        eig = np.linalg.eigvalsh(self.inertia_matrix)
        if eig[0] <= 0.0:
            raise ConfigError(
                "vehicle.inertia",
                self.inertia_matrix.tolist(),
                f"must be positive definite (smallest eigenvalue {eig[0]:.6g} kg m^2)",
            )
        if self.model == "paper" and (self.Ixy != 0.0 or self.Iyz != 0.0):
            raise ConfigError(
                "vehicle.Ixy" if self.Ixy != 0.0 else "vehicle.Iyz",
                self.Ixy if self.Ixy != 0.0 else self.Iyz,
                "eq 2 assumes Ixy = Iyz = 0; use model = 'rigid_body' for a full tensor",
            )
        if self.a1 <= 0.0:
            raise ConfigError("vehicle.Ixz", self.Ixz, "gives a1 = Ixx Izz - Ixz^2 <= 0")
        arr = np.zeros(N_VEHICLE_PARAMS)
        arr[[V_MASS, V_G, V_IXX, V_IYY, V_IZZ, V_IXY, V_IXZ, V_IYZ, V_A1]] = (
            self.mass,
            self.gravity,
            self.Ixx,
            self.Iyy,
            self.Izz,
            self.Ixy,
            self.Ixz,
            self.Iyz,
            self.a1,
        )
        arr[V_INV0 : V_INV0 + 9] = np.linalg.inv(self.inertia_matrix).ravel()
        arr[[V_INV_MASS, V_INV_A1, V_INV_IYY]] = 1.0 / self.mass, 1.0 / self.a1, 1.0 / self.Iyy
        arr.setflags(write=False)
        object.__setattr__(self, "_array", arr)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """Inertia tensor about the centre of mass in body axes, kg m^2 (symmetric)."""
        return np.array(
            [
                [self.Ixx, self.Ixy, self.Ixz],
                [self.Ixy, self.Iyy, self.Iyz],
                [self.Ixz, self.Iyz, self.Izz],
            ]
        )

    @property
    def a1(self) -> float:
        """a1 = Ixx Izz - Ixz Izx of eq 3, kg^2 m^4."""
        return self.Ixx * self.Izz - self.Ixz * self.Ixz

    @property
    def hover_thrust(self) -> float:
        """Thrust that balances gravity, m g, N."""
        return self.mass * self.gravity

    @property
    def input_gains(self) -> dict[str, float]:
        """Input gain b of each subsystem's double integrator (from eq 2; docs/paper-notes.md, M3).

        ``b_z = 1`` (ū_z is an acceleration), ``b_φ = Izz/a1``, ``b_θ = 1/Iyy``,
        ``b_ψ = Ixx/a1`` in 1/(kg m^2). Eq 39 prints Izz/a1 for θ and ψ: an erratum.
        """
        return {
            "z": 1.0,
            "phi": self.Izz / self.a1,
            "theta": 1.0 / self.Iyy,
            "psi": self.Ixx / self.a1,
        }

    @property
    def kind(self) -> int:
        return PLANT_MODELS.index(self.model)

    def to_array(self) -> np.ndarray:
        """Flat, read-only parameter array in the layout the kernels expect."""
        return self._array

    def scaled(self, mass_scale: float = 1.0, inertia_scale: float = 1.0) -> Vehicle:
        """A copy with mass and the whole inertia tensor scaled (parametric uncertainty)."""
        return Vehicle(
            mass=self.mass * mass_scale,
            Ixx=self.Ixx * inertia_scale,
            Iyy=self.Iyy * inertia_scale,
            Izz=self.Izz * inertia_scale,
            Ixz=self.Ixz * inertia_scale,
            Ixy=self.Ixy * inertia_scale,
            Iyz=self.Iyz * inertia_scale,
            gravity=self.gravity,
            model=self.model,
        )


# Each plant: accelerations (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈) without ξ into out[o:o+6]; ``x`` is a state in
# the paper order (conventions.S), c*/s* are cos/sin of φ, θ, ψ. ``kind`` is unused by the
# per-model functions: they share :func:`plant_accel`'s signature, so a kernel binds one model
# or the dispatcher by the same name.


def accelerations(vehicle: Vehicle, state: np.ndarray, thrust: float, torques) -> np.ndarray:
    """(ẍ, ÿ, z̈, φ̈, θ̈, ψ̈) of ``vehicle`` at ``state`` (paper order) without ξ; SI units."""
    x = np.ascontiguousarray(state, dtype=float)
    out = np.zeros(6)
    phi, theta, psi = x[S.PHI], x[S.THETA], x[S.PSI]
    plant_accel(
        vehicle.kind,
        vehicle.to_array(),
        x,
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
        float(thrust),
        float(torques[0]),
        float(torques[1]),
        float(torques[2]),
        out,
        0,
    )
    return out
