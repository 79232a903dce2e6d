"""Bounds of the sliding-mode analysis (eq 17-29): reach time, reaching gain, ζ̄.

The reach time of the surface (eq 20-25), the disturbance bounds in z coordinates (eq 18),
the unstructured reaching gain ρ of eq 17-20 and the bound ζ̄ of eq 28-29 that drives the
ultimate bound (:func:`rotorsmc.ellipsoid_lmi.ultimate_bound`). Part of the RC design of
Section IV (overview: :mod:`rotorsmc.design`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._matrices import gain as _gain
from ._matrices import matrix as _matrix
from ._matrices import nonnegative as _nonnegative
from ._matrices import positive as _positive
from .errors import ConfigError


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
