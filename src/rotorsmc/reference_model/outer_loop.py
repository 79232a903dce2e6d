"""The control architecture of Section V: eq 41 and the virtual x/y loops of eq 47-48.

Readings the paper leaves open are the named fields of :class:`rotorsmc.architecture.OuterLoop`
(docs/paper-notes.md, "Outer loop"): the gains k1..k4, the tilt clamp, the floor on
``g + ū_z``, the derivative filter that gives the rates of the virtual references, and which
``ū_z`` eq 47-48 divide by.
"""

from __future__ import annotations

import math

from ..architecture import OuterLoop


def feedback_linearised_thrust(
    mass: float, gravity: float, uz_bar: float, phi: float, theta: float
) -> float:
    """Eq 41: ``u_z = m (g + ū_z) / (cos φ cos θ)``, N (nominal mass and gravity)."""
    return mass * (gravity + uz_bar) / (math.cos(phi) * math.cos(theta))


def clamp(value: float, limit: float) -> float:
    """``value`` limited to [-limit, limit]."""
    return max(-limit, min(limit, value))


def virtual_pitch_reference(
    loop: OuterLoop,
    thrust_accel: float,
    x_error: float,
    x_rate_error: float,
    x_ref_accel: float,
    phi: float,
    theta: float,
    psi: float,
) -> float:
    """θ_ref of eq 47, rad: ``atan(((-k1 e_x - k2 ė_x + ẍ_ref)/(g + ū_z) - a8) / cos ψ)`` with
    ``a8 = tan φ sin ψ / cos θ``, clamped to ±max_tilt. ``thrust_accel`` is ``g + ū_z``."""
    a8 = math.tan(phi) * math.sin(psi) / math.cos(theta)
    wanted = -loop.k1 * x_error - loop.k2 * x_rate_error + x_ref_accel
    theta_ref = math.atan((wanted / thrust_accel - a8) / math.cos(psi))
    return clamp(theta_ref, math.radians(loop.max_tilt_deg))


def virtual_roll_reference(
    loop: OuterLoop,
    thrust_accel: float,
    y_error: float,
    y_rate_error: float,
    y_ref_accel: float,
    theta: float,
    psi: float,
) -> float:
    """φ_ref of eq 48, rad: ``atan(((k3 e_y + k4 ė_y - ÿ_ref)/(g + ū_z) + a9) cos θ / cos ψ)``
    with ``a9 = tan θ sin ψ``, clamped to ±max_tilt."""
    a9 = math.tan(theta) * math.sin(psi)
    wanted = loop.k3 * y_error + loop.k4 * y_rate_error - y_ref_accel
    phi_ref = math.atan((wanted / thrust_accel + a9) * math.cos(theta) / math.cos(psi))
    return clamp(phi_ref, math.radians(loop.max_tilt_deg))


def thrust_acceleration(loop: OuterLoop, gravity: float, uz_bar: float) -> float:
    """``g + ū_z`` as eq 47-48 divide by it, m/s², never below ``min_thrust_accel``."""
    return max(gravity + uz_bar, loop.min_thrust_accel)


def first_order_rate(target: float, filtered: float, time_constant: float) -> float:
    """d/dt of a first-order low-pass ``τ ẏ = u - y``: also the dirty derivative
    ``s/(τ s + 1)`` of ``u`` when ``filtered`` is the low-passed u."""
    return (target - filtered) / time_constant
