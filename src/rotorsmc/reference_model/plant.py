"""The plant, read from the paper: eq 2-3 (Euler-angle Newton-Euler) and eq 1 (rigid body).

Every function takes the vehicle's named parameters and returns accelerations in SI units
(m/s², rad/s²), without the disturbances ξ (the closed loop adds them). State order and signs
are those of docs/conventions.md: z up, Z-Y-X Euler angles, ``u_z`` the total thrust in N along
the body z axis, ``(τφ, τθ, τψ)`` the body torques in N m.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..vehicle import Vehicle


class Attitude(NamedTuple):
    """Euler angles (rad) and their rates (rad/s)."""

    phi: float
    theta: float
    psi: float
    phi_rate: float
    theta_rate: float
    psi_rate: float


class Wrench(NamedTuple):
    """Total thrust u_z (N) and body torques τφ, τθ, τψ (N m)."""

    thrust: float
    tau_phi: float
    tau_theta: float
    tau_psi: float


def thrust_direction(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """Third column of R = Rz(ψ) Ry(θ) Rx(φ): the body z axis in the inertial frame (eq 2)."""
    return (
        math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi),
        math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi),
        math.cos(phi) * math.cos(theta),
    )


def translational_acceleration(
    vehicle: Vehicle, attitude: Attitude, thrust: float
) -> tuple[float, float, float]:
    """(ẍ, ÿ, z̈) of eq 2 in m/s²: ``m V̇ = R e3 u_z - m g e3``."""
    ex, ey, ez = thrust_direction(attitude.phi, attitude.theta, attitude.psi)
    return (
        ex * thrust / vehicle.mass,
        ey * thrust / vehicle.mass,
        ez * thrust / vehicle.mass - vehicle.gravity,
    )


def gyroscopic_terms(vehicle: Vehicle, attitude: Attitude) -> tuple[float, float, float]:
    """(a2, a3, a4) of eq 3, N m (Izx = Ixz)."""
    ixx, iyy, izz, ixz = vehicle.Ixx, vehicle.Iyy, vehicle.Izz, vehicle.Ixz
    p, q, r = attitude.phi_rate, attitude.theta_rate, attitude.psi_rate
    a2 = q * (r * iyy - p * ixz - r * izz)
    a3 = q * (r * ixz + p * ixx - p * iyy)
    a4 = p * (p * ixz + r * izz - r * ixx)
    return a2, a3, a4


def paper_angular_acceleration(
    vehicle: Vehicle, attitude: Attitude, wrench: Wrench
) -> tuple[float, float, float]:
    """(φ̈, θ̈, ψ̈) of eq 2 in rad/s², with a1 = Ixx Izz - Ixz Izx (eq 3)."""
    ixx, iyy, izz, ixz = vehicle.Ixx, vehicle.Iyy, vehicle.Izz, vehicle.Ixz
    a1 = ixx * izz - ixz * ixz
    a2, a3, a4 = gyroscopic_terms(vehicle, attitude)
    r = attitude.psi_rate
    phi_acc = izz / a1 * (a2 + wrench.tau_phi) - ixz / a1 * (a3 + wrench.tau_psi)
    theta_acc = (a4 - r * r * ixz + wrench.tau_theta) / iyy
    psi_acc = ixx / a1 * (a3 + wrench.tau_psi) - ixz / a1 * (a2 + wrench.tau_phi)
    return phi_acc, theta_acc, psi_acc


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """W(η) with ω = W(η) η̇: body rates from Z-Y-X Euler-angle rates."""
    return np.array(
        [
            [1.0, 0.0, -math.sin(theta)],
            [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
            [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)],
        ]
    )


def euler_rate_matrix_derivative(phi: float, theta: float, phi_rate: float, theta_rate: float):
    """dW/dt along the motion (φ̇, θ̇)."""
    sphi, cphi, sth, cth = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array(
        [
            [0.0, 0.0, -cth * theta_rate],
            [0.0, -sphi * phi_rate, cphi * cth * phi_rate - sphi * sth * theta_rate],
            [0.0, -cphi * phi_rate, -sphi * cth * phi_rate - cphi * sth * theta_rate],
        ]
    )


def rigid_body_angular_acceleration(
    vehicle: Vehicle, attitude: Attitude, wrench: Wrench
) -> tuple[float, float, float]:
    """η̈ from eq 1: ``I ω̇ = -ω × I ω + τ`` with ω = W(η) η̇, then η̈ = W⁻¹ (ω̇ - Ẇ η̇)."""
    inertia = vehicle.inertia_matrix
    euler_rates = np.array([attitude.phi_rate, attitude.theta_rate, attitude.psi_rate])
    w = euler_rate_matrix(attitude.phi, attitude.theta)
    omega = w @ euler_rates
    torque = np.array([wrench.tau_phi, wrench.tau_theta, wrench.tau_psi])
    omega_dot = np.linalg.solve(inertia, torque - np.cross(omega, inertia @ omega))
    w_dot = euler_rate_matrix_derivative(
        attitude.phi, attitude.theta, attitude.phi_rate, attitude.theta_rate
    )
    euler_acc = np.linalg.solve(w, omega_dot - w_dot @ euler_rates)
    return float(euler_acc[0]), float(euler_acc[1]), float(euler_acc[2])


ANGULAR_MODELS = {
    "paper": paper_angular_acceleration,
    "rigid_body": rigid_body_angular_acceleration,
}
"""The rotational dynamics of each plant model (``Vehicle.model``)."""


def accelerations(vehicle: Vehicle, attitude: Attitude, wrench: Wrench) -> tuple[float, ...]:
    """(ẍ, ÿ, z̈, φ̈, θ̈, ψ̈) of ``vehicle`` under ``wrench``, SI units, without ξ."""
    angular = ANGULAR_MODELS[vehicle.model]
    return translational_acceleration(vehicle, attitude, wrench.thrust) + angular(
        vehicle, attitude, wrench
    )
