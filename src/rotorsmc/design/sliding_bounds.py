"""Bounds of the sliding-mode analysis (eq 17-29): reach time, reaching gain, ζ̄.

The reach time of the surface (eq 20-25), the disturbance bounds in z coordinates (eq 18),
the unstructured reaching gain ρ of eq 17-20 and the bound ζ̄ of eq 28-29 that drives the
ultimate bound (:func:`rotorsmc.design.ellipsoid_lmi.ultimate_bound`). Part of the RC design of
Section IV (overview: :mod:`rotorsmc.design`).

Also what the simulator's fixed step can realise (:func:`stability_function`,
:func:`stability_radius`, :func:`max_stable_rate`, :func:`chattering_ripple`): the RC design
checks its poles and its chattering against them (:mod:`rotorsmc.design.pipeline`, "Design sanity").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from ..errors import ConfigError
from ..integrator import get_integrator
from ._matrices import gain as _gain
from ._matrices import matrix as _matrix
from ._matrices import nonnegative as _nonnegative
from ._matrices import positive as _positive


def reach_time(Phi0: object, alpha1: float) -> float:
    """Reach time of the sliding surface, ``t_r - t0 = ||Φ(t0)|| / α1`` (eq 20-25).

    With ``V1 = ½ Σ Φ_i²`` and ``V̇1 <= -α1 ||Φ|| = -α1 sqrt(2 V1)`` (eq 20), ``sqrt(V1)``
    falls at rate ``α1/√2`` and reaches zero after ``√2 sqrt(V1(t0)) / α1 = ||Φ(t0)|| / α1``.
    (Eq 14 writes ``V1 = Σ Φ_i²`` without the ½; the ½ is what eq 20-25 use.)

    Parameters
    ----------
    Phi0 : array_like, shape (m,)
        Sliding surface at ``t0`` (eq 8).
    alpha1 : float
        Reaching margin α1 > 0 of eq 19-20, surface units per second.

    Returns
    -------
    float
        Time to reach ``Φ = 0``, s (Euclidean norm of ``Φ(t0)``).
    """
    alpha1 = _positive("alpha1", alpha1)
    Phi0 = np.atleast_1d(np.asarray(Phi0, dtype=float))
    if Phi0.ndim != 1 or not np.all(np.isfinite(Phi0)):
        raise ConfigError("Phi0", Phi0, "must be a finite vector")
    return float(np.linalg.norm(Phi0)) / alpha1


def disturbance_bounds_transformed(T: object, delta1: float, delta2: float) -> tuple[float, float]:
    """Bounds ``δ3 >= ||T ξ||`` and ``δ4 >= ||T ξ̇||`` of eq 18.

    Parameters
    ----------
    T : array_like, shape (n, n)
        Transformation of eq 6 / eq 50.
    delta1, delta2 : float
        ``||ξ|| <= δ1``, ``||ξ̇|| <= δ2`` (Assumption 1, eq 5).

    Returns
    -------
    (delta3, delta4) : tuple of float
        ``δ3 = ||T||₂ δ1``, ``δ4 = ||T||₂ δ2``.

    Notes
    -----
    Eq 18 prints ``|λmax(T)|``. For a non-normal ``T`` the largest eigenvalue does not bound
    ``||T ξ|| / ||ξ||``; the spectral norm (largest singular value) does, and it equals the
    largest absolute eigenvalue for the paper's diagonal ``T``: 100 for ``diag(-1, 100)``
    (whose "λmax" is also 100) and 1 for ``diag(-1, 1)``.
    """
    T = _matrix("T", T)
    delta1 = _nonnegative("delta1", delta1)
    delta2 = _nonnegative("delta2", delta2)
    norm_T = float(np.linalg.norm(T, 2))
    return norm_T * delta1, norm_T * delta2


def reaching_rho(
    K1: object,
    K3: object,
    R: object,
    Q1: object,
    Q2: object,
    alpha1: float,
    delta3: float,
    delta4: float,
) -> np.ndarray:
    """Reaching gain ``ρ_i >= α1 + ||M4|| δ3 + ||M5|| δ4`` of eq 17-20 (docs/paper-notes.md, C8).

    Eq 17 gives ``V̇1 = -Φ^T ρ sign(Φ) + Φ^T χ`` with ``χ = M4 ξ̄ + M5 ξ̄̇``,
    ``M4 = K3 [Q1, Q2] + K1 [R, I_m]`` and ``M5 = K3 [R, I_m]``. Since
    ``|χ_i| <= ||χ|| <= ||M4||₂ δ3 + ||M5||₂ δ4``, choosing every ``ρ_i`` at least that plus α1
    gives ``V̇1 <= -α1 Σ|Φ_i|`` (eq 20). The printed ``ρ_i = α1 + δ1`` of eq 19-20 is garbled.

    Parameters
    ----------
    K1, K3 : array_like
        Surface gains of eq 8: scalars (m = 1), length-m diagonals or m x m matrices.
    R : array_like, shape (m, r)
        Adjoint gain.
    Q1 : array_like, shape (m, r)
        ``Q1`` of eq 14.
    Q2 : array_like, shape (m, m)
        ``Q2`` of eq 14.
    alpha1 : float
        Reaching margin α1 > 0, surface units per second.
    delta3, delta4 : float
        Bounds of eq 18 (see :func:`disturbance_bounds_transformed`).

    Returns
    -------
    ndarray, shape (m,)
        The diagonal of ``ρ``, every entry the same bound.
    """
    R = _matrix("R", R)
    m, r = R.shape
    K1 = _gain("K1", K1, m)
    K3 = _gain("K3", K3, m)
    Q1 = _matrix("Q1", Q1, (m, r))
    Q2 = _matrix("Q2", Q2, (m, m))
    alpha1 = _positive("alpha1", alpha1)
    delta3 = _nonnegative("delta3", delta3)
    delta4 = _nonnegative("delta4", delta4)
    R_I = np.hstack([R, np.eye(m)])
    M4 = K3 @ np.hstack([Q1, Q2]) + K1 @ R_I
    M5 = K3 @ R_I
    rho = alpha1 + np.linalg.norm(M4, 2) * delta3 + np.linalg.norm(M5, 2) * delta4
    return np.full(m, float(rho))


@dataclass(frozen=True)
class ZetaBound:
    """Bound ζ̄ on ``||ζ(t)||`` of eq 29 and the intermediate constants of eq 28.

    Attributes
    ----------
    zeta_bar : float
        ``ζ̄ = δ6 sqrt(λmax(𝒜12^T 𝒜12)) + δ3`` (eq 29), z1 units per second.
    delta6 : float
        Bound on ``||φ(t)||`` after the reaching phase (eq 28), z2 units.
    M1, M2, M3 : float
        Constants of eq 28.
    """

    zeta_bar: float
    delta6: float
    M1: float
    M2: float
    M3: float


def zeta_bound(
    K1: object,
    K2: object,
    K3: object,
    R: object,
    Q1: object,
    Q2: object,
    A12: object,
    delta3: float,
    delta4: float,
    rho: object,
    *,
    m2_form: Literal["printed", "derived"] = "printed",
) -> ZetaBound:
    """ζ̄ of eq 28-29: the disturbance bound that drives the ultimate bound.

    ``δ6 = λmax(K2^-1) {λmax(K1) M1 δ3 + M2}``,
    ``M1 = sqrt(λmax([R I]^T [R I]))``, ``M3 = sqrt(λmax([Q1 Q2]^T [Q1 Q2]))``,
    ``M2 = (M1 δ3 + M3 δ4) λmax(K3) + λmax(ρ)`` (as printed), and
    ``ζ̄ = δ6 sqrt(λmax(𝒜12^T 𝒜12)) + δ3``.

    Parameters
    ----------
    K1, K2, K3 : array_like
        Surface gains (scalar, diagonal vector or m x m), K2 invertible.
    R : array_like, shape (m, r)
        Adjoint gain.
    Q1, Q2 : array_like
        Eq 14, shapes ``(m, r)`` and ``(m, m)``.
    A12 : array_like, shape (r, m)
        ``𝒜12`` of eq 13.
    delta3, delta4 : float
        Bounds of eq 18.
    rho : array_like
        Reaching gain (scalar, diagonal vector or m x m).
    m2_form : {"printed", "derived"}
        ``"printed"`` uses eq 28's ``M1 δ3 + M3 δ4``. Differentiating φ (eq 16), the
        ``[Q1, Q2] ξ̄`` term is bounded by ``M3 δ3`` and the ``[R, I] ξ̄̇`` term by ``M1 δ4``,
        so ``"derived"`` uses ``M3 δ3 + M1 δ4`` (the printed one looks swapped).

    Returns
    -------
    ZetaBound
    """
    R = _matrix("R", R)
    m, r = R.shape
    K1 = _gain("K1", K1, m)
    K2 = _gain("K2", K2, m)
    K3 = _gain("K3", K3, m)
    rho = _gain("rho", rho, m)
    Q1 = _matrix("Q1", Q1, (m, r))
    Q2 = _matrix("Q2", Q2, (m, m))
    A12 = _matrix("A12", A12, (r, m))
    delta3 = _nonnegative("delta3", delta3)
    delta4 = _nonnegative("delta4", delta4)
    if m2_form not in ("printed", "derived"):
        raise ConfigError("m2_form", m2_form, "must be 'printed' or 'derived'")
    if np.linalg.matrix_rank(K2) != m:
        raise ConfigError("K2", K2, "must be invertible")

    def lam_max(M: np.ndarray) -> float:
        return float(np.max(np.linalg.eigvals(M).real))

    M1 = float(np.linalg.norm(np.hstack([R, np.eye(m)]), 2))
    M3 = float(np.linalg.norm(np.hstack([Q1, Q2]), 2))
    if m2_form == "printed":
        M2 = (M1 * delta3 + M3 * delta4) * lam_max(K3) + lam_max(rho)
    else:
        M2 = (M3 * delta3 + M1 * delta4) * lam_max(K3) + lam_max(rho)
    delta6 = lam_max(np.linalg.inv(K2)) * (lam_max(K1) * M1 * delta3 + M2)
    zeta_bar = delta6 * float(np.linalg.norm(A12, 2)) + delta3
    return ZetaBound(zeta_bar=zeta_bar, delta6=delta6, M1=M1, M2=M2, M3=M3)


# --------------------------------------------------------------------------------------------
# Discrete-time realisability: what a fixed step of an explicit Runge-Kutta method can fly
# --------------------------------------------------------------------------------------------

STEP_SAFETY = 0.6
"""Fraction of the integrator's stability radius that ``|λ h|`` of a designed pole may use.

A chosen margin, not a derived one: the design's eigenvalues are those of the nominal linear
subsystem, and the run adds what they leave out (the true plant's input gain and coupling, the
outer loop, the switching term). On the paper's scenario a φ pole at ``|λ h| = 2.5`` (BS3's
limit 2.51) still flies 2 s, one at 10 diverges."""

RIPPLE_FRACTION = 0.25
"""Largest step-scale chattering ripple of ``e1`` or ``e2``, as a fraction of the subsystem's
state scale (a chosen "small against"; see :func:`chattering_ripple`). It refuses what the step
cannot fly well, not what is merely slower: on the paper's scenario a designed z loop whose e2
ripple is 3.5 % of its scale (0.9 m/s) has a 7 % larger IAE over 10 s, one at 35 % a 2.7 times
larger IAE; the default design at h = 10 ms (θ at 13 %) flies 20 s within 1 % of the IAE
at 2 ms."""


def _stability_coefficients(integrator: str) -> tuple[float, ...]:
    """``c_j`` of ``R(z) = Σ c_j z^j`` (``c_0 = 1``, ``c_j = bᵀ A^(j-1) 𝟙``; A is nilpotent)."""
    a, b, _ = get_integrator(integrator).arrays()
    coeffs = [1.0]
    v = np.ones(b.size)
    for _ in range(b.size):
        coeffs.append(float(b @ v))
        v = a @ v
    return tuple(coeffs)


def stability_function(z: object, integrator: str = "bs3") -> np.ndarray | complex:
    """The stability function ``R(z) = 1 + z bᵀ (I - z A)⁻¹ 𝟙`` of the explicit method.

    One step of the method on ``ẏ = λ y`` gives ``y_{k+1} = R(λ h) y_k``; the mode decays iff
    ``|R(λ h)| < 1``. For an explicit tableau ``R`` is the polynomial ``Σ_j bᵀ A^(j-1) 𝟙 z^j``
    (``1 + z`` for Euler; for the s-stage methods of order s <= 4, BS3 and RK4, the Taylor
    polynomial of ``e^z`` of degree s).

    Parameters
    ----------
    z : complex or array_like
        ``λ h``.
    integrator : str
        A name of :func:`rotorsmc.integrator.get_integrator` (``bs3``, ``rk4``, ``euler``).
    """
    c = _stability_coefficients(get_integrator(integrator).name)
    return np.polyval(c[::-1], np.asarray(z, dtype=complex))


@lru_cache(maxsize=256)
def _radius(direction: complex, integrator: str) -> float:
    k = np.linspace(0.0, 8.0, 16001)[1:]
    bad = np.abs(stability_function(k * direction, integrator)) > 1.0 + 1e-12
    if not bad.any():
        return math.inf
    i = int(np.argmax(bad))
    lo, hi = (0.0 if i == 0 else float(k[i - 1])), float(k[i])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if abs(stability_function(mid * direction, integrator)) > 1.0 + 1e-12:
            hi = mid
        else:
            lo = mid
    return lo


def stability_radius(direction: complex = -1.0, integrator: str = "bs3") -> float:
    """How far along ``direction`` the method stays stable: ``sup r`` with ``|R(k u)| <= 1``
    for every ``0 <= k <= r``, ``u = direction / |direction|``.

    On the negative real axis (``direction = -1``): 2 for Euler (``|1 + z| <= 1``), 2.5127 for
    BS3 (``1 + z + z²/2 + z³/6``), 2.7853 for RK4; 0 for a direction with a positive real part,
    and also for Euler on the imaginary axis.
    """
    u = complex(direction)
    if u == 0:
        raise ConfigError("direction", direction, "must be nonzero")
    u /= abs(u)
    name = get_integrator(integrator).name
    return _radius(complex(round(u.real, 12), round(u.imag, 12)), name)


def max_stable_rate(direction: complex, step: float, integrator: str = "bs3") -> float:
    """Largest ``|λ|`` (rad/s) with ``λ`` along ``direction`` that a step ``h`` can integrate:
    ``STEP_SAFETY · stability_radius(direction) / h``."""
    step = _positive("step", step)
    return STEP_SAFETY * stability_radius(direction, integrator) / step


def chattering_ripple(
    band: float, K3: float, step: float, A12: float, R: float, T: object
) -> tuple[float, float]:
    """Step-scale ripple ``(r_e1, r_e2)`` of the error state that a chattering band leaves.

    After the reaching phase ``|Φ| <= Φ_band`` (:func:`rotorsmc.design.pipeline.chattering_band`)
    and Φ flips within the band from step to step. ``Φ = K3 φ̇ + K1 φ + K2 ∫φ``, and over one
    step ``K1 φ + K2 ∫φ`` moves by a fraction ``O(h K1/K3)`` of that, so to first order in h
    the fast part of ``φ̇`` is within ``±Φ_band/K3`` and ``φ`` moves by at most
    ``r_φ = h Φ_band / K3`` in a step. Then ``ż1 = 𝒜11 z1 + 𝒜12 z2`` moves z1 by
    ``r_z1 = h |𝒜12| r_φ`` and ``z2 = φ - R z1`` by ``r_z2 = r_φ + |R| r_z1``; in error
    coordinates ``e = T⁻¹ z``: ``r_e = |T⁻¹| [r_z1, r_z2]``. (The L1 bound ``δ6`` of the design
    is the worst case of a Φ that wanders slowly within the band: much larger, and not what
    the step realises.)

    Parameters
    ----------
    band : float
        ``Φ_band``, surface units.
    K3, step, A12, R : float
        Leading surface gain (s), step (s), ``𝒜12`` and ``R`` of a scalar subsystem.
    T : array_like, shape (2, 2)
        Transformation of eq 50.

    Returns
    -------
    (r_e1, r_e2) : tuple of float
        m and m/s for z, rad and rad/s for the angles.
    """
    T = _matrix("T", T, (2, 2))
    r_phi = step * band / K3
    r_z1 = step * abs(A12) * r_phi
    r_z2 = r_phi + abs(R) * r_z1
    r_e = np.abs(np.linalg.inv(T)) @ np.array([r_z1, r_z2])
    return float(r_e[0]), float(r_e[1])
