"""The regular form of a linear system: ``z = T x`` (eq 6, eq 50) and the blocks of eq 13.

``𝒜 = T A T⁻¹``, ``ℬ = T B`` (eq 7) split into ``𝒜11 .. 𝒜22`` and ``ℬ2`` (eq 13), and the
matrices ``Q1``, ``Q2`` of eq 14 for a given adjoint gain ``R``. Part of the RC design of
Section IV (overview: :mod:`rotorsmc.design`); the printed 𝒜 and ℬ of Section V.B are errata
(docs/paper-notes.md, C3), everything here is computed from ``T``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg

from ..errors import ConfigError
from ._matrices import frozen as _frozen
from ._matrices import matrix as _matrix

PAPER_SUBSYSTEMS = ("z", "phi", "theta", "psi")
"""The hexarotor's subsystems, in the paper's order (eq 50)."""


def _largest_entry(v: np.ndarray, rel_tie: float = 1e-9) -> int:
    """Index of the largest-magnitude entry, the first one among near-ties (rounding-proof)."""
    mag = np.abs(v)
    return int(np.flatnonzero(mag >= mag.max() * (1.0 - rel_tie))[0])


def transformation_matrix(A: object, B: object) -> np.ndarray:
    """Regular-form transformation ``T = [N_B  B]^T`` of eq 6, with a deterministic sign.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix of ``ẋ = A x + B u`` (eq 4).
    B : array_like, shape (n, m) or (n,)
        Input matrix, full column rank, ``m < n``. A 1-D array is one input column.

    Returns
    -------
    T : ndarray, shape (n, n)
        Rows ``0 .. n-m-1`` are ``N_B^T`` (so ``z1 = N_B^T x``), rows ``n-m .. n-1`` are ``B^T``
        (``z2 = B^T x``). ``T B = [0; B^T B]``, so the input enters only ``z2`` (eq 13).

    Notes
    -----
    ``N_B`` (n x (n-m); the printed "(n-m) x m" of eq 6 is a typo) is the orthonormal basis of
    the null space of ``B^T`` returned by :func:`scipy.linalg.null_space`. Any sign of each of
    its columns is a valid transformation; the sign only flips the sign of the matching row of
    ``𝒜12`` (and of ``𝒜21``), never ``𝒜11``'s spectrum, so it does not change what ``R`` can
    achieve (``𝒜11 - 𝒜12 R`` is similar under the flip). The rule, chosen to give the paper's
    orientation (``T = diag(-1, ·)`` and ``𝒜12 < 0`` for a double integrator, eq 50):

    * each column ``n_i`` of ``N_B`` is signed so that the largest-magnitude entry of row ``i``
      of ``𝒜12 = N_B^T A B (B^T B)^-1`` is negative (first such entry on ties);
    * if that row of ``𝒜12`` is zero (``z1_i`` is not driven by ``z2``), ``n_i`` is signed so
      that its own largest-magnitude entry is negative.

    For the double integrator ``A = [[0, 1], [0, 0]]``, ``B = [0, b]^T`` this gives
    ``T = diag(-1, b)``, ``𝒜 = [[0, -1/b], [0, 0]]``, ``ℬ = [0, b²]^T``. The paper's eq 50 uses
    ``diag(-1, 1)`` (angles) and ``diag(-1, 100)`` (z) instead, which are not eq 6 literally
    (the ``B^T`` row is rescaled); see :func:`paper_transformation`.
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError("A", A, f"must be square, got shape {A.shape}")
    B_arr = np.array(B, dtype=float)
    if B_arr.ndim == 1:
        B_arr = B_arr.reshape(-1, 1)
    B_arr = _matrix("B", B_arr, (n, None))
    m = B_arr.shape[1]
    if m >= n:
        raise ConfigError("B", B, f"must have fewer columns than rows (m = {m}, n = {n})")
    if np.linalg.matrix_rank(B_arr) != m:
        raise ConfigError("B", B, "must have full column rank")
    N = scipy.linalg.null_space(B_arr.T)  # n x (n-m), orthonormal columns
    A12 = N.T @ A @ B_arr @ np.linalg.inv(B_arr.T @ B_arr)
    row_tol = 1e-12 * max(1.0, float(np.max(np.abs(A)))) * max(1.0, float(np.max(np.abs(B_arr))))
    signs = np.ones(N.shape[1])
    for i in range(N.shape[1]):
        row = A12[i]
        vec = row if np.max(np.abs(row)) > row_tol else N[:, i]
        k = _largest_entry(vec)
        signs[i] = -np.sign(vec[k])
    return np.vstack([(N * signs).T, B_arr.T])


def paper_transformation(subsystem: str) -> np.ndarray:
    """The paper's transformation of eq 50.

    Parameters
    ----------
    subsystem : {"z", "phi", "theta", "psi"}
        Which double integrator.

    Returns
    -------
    T : ndarray, shape (2, 2)
        ``T_z = diag(-1, 100)`` for altitude and ``T_h = diag(-1, 1)`` for φ, θ and ψ.
    """
    if subsystem not in PAPER_SUBSYSTEMS:
        raise ConfigError("subsystem", subsystem, f"must be one of {PAPER_SUBSYSTEMS}")
    return np.diag([-1.0, 100.0]) if subsystem == "z" else np.diag([-1.0, 1.0])


@dataclass(frozen=True, eq=False)
class TransformedSystem:
    """A linear system in the regular form of eq 7 and eq 13.

    Attributes
    ----------
    T : ndarray, shape (n, n)
        The transformation ``z = T x`` (eq 6 / eq 50).
    A_cal : ndarray, shape (n, n)
        ``𝒜 = T A T^-1`` (eq 7).
    B_cal : ndarray, shape (n, m)
        ``ℬ = T B`` (eq 7); its first ``n - m`` rows are zero.
    A11, A12, A21, A22 : ndarray
        Blocks of ``𝒜`` of eq 13, shapes ``(n-m, n-m)``, ``(n-m, m)``, ``(m, n-m)``,
        ``(m, m)``; units 1/s for a time-invariant model in seconds.
    B2 : ndarray, shape (m, m)
        Lower block of ``ℬ`` (eq 13), invertible.
    """

    T: np.ndarray
    A_cal: np.ndarray
    B_cal: np.ndarray
    A11: np.ndarray
    A12: np.ndarray
    A21: np.ndarray
    A22: np.ndarray
    B2: np.ndarray

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A_cal.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B_cal.shape[1]


def split_system(A: object, B: object, T: object, m: int | None = None) -> TransformedSystem:
    """Transform ``(A, B)`` by ``T`` and split it into the blocks of eq 13.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m) or (n,)
        Input matrix (1-D means one input).
    T : array_like, shape (n, n)
        Invertible transformation, e.g. :func:`transformation_matrix` or
        :func:`paper_transformation`.
    m : int, optional
        Number of inputs; defaults to the columns of ``B`` and must agree with them if given.

    Returns
    -------
    TransformedSystem
        ``𝒜 = T A T^-1``, ``ℬ = T B`` and the blocks of eq 13.

    Raises
    ------
    ConfigError
        If the shapes disagree, ``T`` is singular, ``T B`` does not vanish in its first
        ``n - m`` rows (the input would enter ``z1``), or ``ℬ2`` is singular (eq 14 needs
        ``ℬ2^-1``).

    Notes
    -----
    For altitude, ``T = diag(-1, 100)``, ``A = [[0, 1], [0, 0]]``, ``B = [0, 1]^T`` give
    ``𝒜 = [[0, -0.01], [0, 0]]``, ``ℬ = [0, 100]^T``; for the angles, ``T = diag(-1, 1)`` gives
    ``𝒜 = [[0, -1], [0, 0]]``, ``ℬ = [0, b]^T``. The paper prints these two ``𝒜`` swapped and
    ``ℬ_z = [0, 1]^T``, ``ℬ_h = [0, 1e4]^T`` (Section V.B), which are not ``T B``.
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError("A", A, f"must be square, got shape {A.shape}")
    B_arr = np.array(B, dtype=float)
    if B_arr.ndim == 1:
        B_arr = B_arr.reshape(-1, 1)
    B_arr = _matrix("B", B_arr, (n, None))
    if m is None:
        m = B_arr.shape[1]
    if not isinstance(m, int | np.integer) or m != B_arr.shape[1]:
        raise ConfigError("m", m, f"must equal the number of columns of B ({B_arr.shape[1]})")
    if not 0 < m < n:
        raise ConfigError("m", m, f"must satisfy 0 < m < n = {n}")
    T = _matrix("T", T, (n, n))
    if np.linalg.cond(T) > 1e12:
        raise ConfigError("T", T, "must be invertible")
    T_inv = np.linalg.inv(T)
    A_cal = T @ A @ T_inv
    B_cal = T @ B_arr
    r = n - m
    if np.max(np.abs(B_cal[:r]), initial=0.0) > 1e-9 * max(1.0, float(np.max(np.abs(B_cal)))):
        raise ConfigError("T", T, f"T B must vanish in its first n - m = {r} rows (eq 13)")
    B2 = B_cal[r:]
    if np.linalg.matrix_rank(B2) != m:
        raise ConfigError("T", T, "the block B2 of T B must be invertible (eq 14)")
    B_cal = B_cal.copy()
    B_cal[:r] = 0.0
    return TransformedSystem(
        T=_frozen(T),
        A_cal=_frozen(A_cal),
        B_cal=_frozen(B_cal),
        A11=_frozen(A_cal[:r, :r]),
        A12=_frozen(A_cal[:r, r:]),
        A21=_frozen(A_cal[r:, :r]),
        A22=_frozen(A_cal[r:, r:]),
        B2=_frozen(B2),
    )


class QMatrices(NamedTuple):
    """``Q1 = 𝒜21 + R 𝒜11`` (m x (n-m)) and ``Q2 = 𝒜22 + R 𝒜12`` (m x m) of eq 14."""

    Q1: np.ndarray
    Q2: np.ndarray


def Q_matrices(ts: TransformedSystem, R: object) -> QMatrices:
    """The matrices ``Q1``, ``Q2`` of eq 14 (and of ``φ̇`` in eq 16).

    Parameters
    ----------
    ts : TransformedSystem
        The system in regular form.
    R : array_like, shape (m, n-m)
        Gain of the adjoint variable ``φ = z2 + R z1`` (eq 8). A scalar is accepted when
        ``m = n - m = 1``.

    Returns
    -------
    QMatrices
        ``(Q1, Q2)``. For the paper's double integrators ``Q1 = 0`` and ``Q2 = R 𝒜12``:
        1.674 for the angles and 1.67487 for z (printed ``Q_h2 = 1.6748``, ``Q_z2 = 1.6749``).
    """
    r, m = ts.n - ts.m, ts.m
    R = _matrix("R", R, (m, r))
    return QMatrices(Q1=ts.A21 + R @ ts.A11, Q2=ts.A22 + R @ ts.A12)
