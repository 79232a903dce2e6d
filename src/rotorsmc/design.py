"""Attractive-ellipsoid design of the robust controller (RC), general in dimension.

This module owns Section IV of the paper (eq 6-38) and the numbers of Section V.B (eq 50-53):

* the regular-form transformation ``z = T x`` (eq 6, eq 50) and the blocks of eq 13;
* the matrices ``Q1``, ``Q2`` of eq 14;
* the matrix inequality of eq 30 in its convex (congruent) form, a numpy checker for it and for
  the original bilinear form, and a cvxpy/Clarabel design that minimises the ultimate bound of
  eq 38 with a line search over α2;
* the ultimate bound, the reach time, the bound ζ̄ of eq 28-29, the reaching gain ρ of
  eq 17-20 and the disturbance bounds of eq 18;
* the sliding-surface filter of eq 36-37 (gains from a natural frequency and damping, roots).

Readings of the paper used here (docs/paper-notes.md, D1, D2, D5, C3; the docstrings give detail):

1. Eq 30 is bilinear in ``P`` and ``R``. Under the congruence ``diag(X, I)`` with ``X = P^-1``
   and ``Y = R X`` it becomes the LMI ``[[He(A11 X - A12 Y) + α2 X, I], [I, -ε I]] ⪯ 0``,
   ``X ≻ 0``, with ``He(M) = M + M^T``. The paper's printed ``(X, Y)`` of eq 52 satisfy this LMI
   and do *not* satisfy eq 30 read with ``P = X``.
2. ``A5`` of eq 30 is ``P (A11 - A12 R) + (A11 - A12 R)^T P``; the printed ``R A12`` has the
   wrong shape for ``m != n - m`` (and is the same number in the scalar case).
3. The ultimate bound is ``b = ζ̄ sqrt(λmax(ε X) / α2)`` with ``β = ε ζ̄²`` (eq 31-34);
   the printed ``β = ε(δ + δ3)`` and ``b = sqrt(β/α2) λmax(P^-1)`` are errata.
4. The printed ``𝒜_z`` and ``𝒜_h`` (Section V.B) are swapped and the printed ``ℬ`` are not
   ``T B``: everything here is computed from ``T``.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, NamedTuple

import cvxpy as cp
import numpy as np
import scipy.linalg

from rotorsmc.errors import ConfigError, DesignError

# --------------------------------------------------------------------------------------------
# The paper's numbers (eq 50-52)
# --------------------------------------------------------------------------------------------

PAPER_ALPHA2 = 0.35
"""Decay rate α2 of eq 52, 1/s (printed there as "α1 = 0.35"; eq 30 only has α2)."""

PAPER_EPSILON = 2.9e-5
"""Weight ε of eq 30 and 52 (the LMI's ``-ε I`` block)."""

PAPER_X = 1.319e4
"""Printed ``X`` of eq 52, the same for φ, θ, ψ and z."""

PAPER_Y_ANGLES = -2.209e4
"""Printed ``Y`` of eq 52 for φ, θ and ψ."""

PAPER_Y_Z = -2.209e6
"""Printed ``Y_z`` of eq 52 for altitude."""

PAPER_R_ANGLES = -1.674
"""Printed ``R`` of eq 52 for φ, θ and ψ (``Y/X`` = -1.67475 to the printed digits)."""

PAPER_R_Z = -167.487
"""Printed ``R_z`` of eq 52 for altitude (``Y_z/X_z`` = -167.475 to the printed digits)."""

PAPER_SUBSYSTEMS = ("z", "phi", "theta", "psi")

DEFAULT_MARGIN = 1e-6
"""Strictness margin of the design LMI in the balanced variables (see :func:`design_lmi`)."""

DEFAULT_CHECK_TOL = 1e-9
"""Largest eigenvalue accepted as non-positive by :func:`check_lmi` (absolute)."""

_ACCEPTED_STATUSES = ("optimal", "optimal_inaccurate")


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _matrix(name: str, value: object, shape: tuple[int | None, int | None] | None = None):
    """Return ``value`` as a finite 2-D float array; a scalar becomes a 1x1 matrix."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real matrix") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ConfigError(name, value, f"must be a 2-D matrix (or a scalar), got ndim {arr.ndim}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    if shape is not None:
        for axis, want in enumerate(shape):
            if want is not None and arr.shape[axis] != want:
                raise ConfigError(name, value, f"must have shape {shape}, got {arr.shape}")
    return arr


def _positive(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real number") from exc
    if not (math.isfinite(x) and x > 0.0):
        raise ConfigError(name, value, "must be finite and > 0")
    return x


def _nonnegative(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real number") from exc
    if not (math.isfinite(x) and x >= 0.0):
        raise ConfigError(name, value, "must be finite and >= 0")
    return x


def _symmetric(name: str, value: object, size: int | None = None) -> np.ndarray:
    arr = _matrix(name, value, (size, size))
    if arr.shape[0] != arr.shape[1]:
        raise ConfigError(name, value, f"must be square, got shape {arr.shape}")
    scale = max(1.0, float(np.max(np.abs(arr))))
    if np.max(np.abs(arr - arr.T)) > 1e-10 * scale:
        raise ConfigError(name, value, "must be symmetric")
    return 0.5 * (arr + arr.T)


def _gain(name: str, value: object, m: int) -> np.ndarray:
    """A gain as an ``m x m`` matrix: a scalar or length-m vector is a diagonal matrix."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.ndim == 1:
        if arr.shape[0] != m:
            raise ConfigError(name, value, f"must have {m} diagonal entries, got {arr.shape[0]}")
        arr = np.diag(arr)
    return _matrix(name, arr, (m, m))


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.result_type(arr, float))
    arr.setflags(write=False)
    return arr


def _he(M: np.ndarray) -> np.ndarray:
    """``He(M) = M + M^T``."""
    return M + M.T


def _lambda_max_sym(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


# --------------------------------------------------------------------------------------------
# Transformation (eq 6, eq 50) and the blocks of eq 13
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# The matrix inequality of eq 30: convex form, bilinear form, numpy checks
# --------------------------------------------------------------------------------------------


def _lmi_operands(A11, A12, X, Y):
    A11 = _matrix("A11", A11)
    r = A11.shape[0]
    if A11.shape != (r, r):
        raise ConfigError("A11", A11, f"must be square, got shape {A11.shape}")
    A12 = _matrix("A12", A12, (r, None))
    m = A12.shape[1]
    X = _symmetric("X", X, r)
    Y = _matrix("Y", Y, (m, r))
    return A11, A12, X, Y


def lmi_matrix(
    A11: object, A12: object, X: object, Y: object, alpha2: float, epsilon: float
) -> np.ndarray:
    """The convex form of eq 30: ``[[He(𝒜11 X - 𝒜12 Y) + α2 X, I], [I, -ε I]]``.

    Parameters
    ----------
    A11 : array_like, shape (r, r)
        ``𝒜11`` of eq 13, ``r = n - m``.
    A12 : array_like, shape (r, m)
        ``𝒜12`` of eq 13.
    X : array_like, shape (r, r)
        Symmetric, ``X = P^-1`` (inverse of the Lyapunov matrix of ``V2 = z1^T P z1``).
    Y : array_like, shape (m, r)
        ``Y = R X``.
    alpha2 : float
        Decay rate α2 > 0 of eq 30-31, 1/s.
    epsilon : float
        Weight ε > 0 of eq 30.

    Returns
    -------
    ndarray, shape (2r, 2r)
        Symmetric. It is the congruence ``diag(X, I) W diag(X, I)`` of eq 30's ``W`` with
        ``P = X^-1`` and ``R = Y X^-1``; congruence keeps the inertia, so it is ``⪯ 0`` exactly
        when ``W`` is.
    """
    A11, A12, X, Y = _lmi_operands(A11, A12, X, Y)
    alpha2 = _positive("alpha2", alpha2)
    epsilon = _positive("epsilon", epsilon)
    r = A11.shape[0]
    eye = np.eye(r)
    top_left = _he(A11 @ X - A12 @ Y) + alpha2 * X
    W = np.block([[top_left, eye], [eye, -epsilon * eye]])
    return 0.5 * (W + W.T)


def bilinear_lmi_matrix(
    A11: object, A12: object, P: object, R: object, alpha2: float, epsilon: float
) -> np.ndarray:
    """Eq 30 as printed: ``W = [[A5 + α2 P, P], [P, -ε I]]``, ``A5 = He(P (𝒜11 - 𝒜12 R))``.

    Parameters
    ----------
    A11, A12 : array_like
        Blocks of eq 13, shapes ``(r, r)``, ``(r, m)``.
    P : array_like, shape (r, r)
        Symmetric Lyapunov matrix of ``V2 = z1^T P z1``.
    R : array_like, shape (m, r)
        Adjoint-variable gain (eq 8).
    alpha2, epsilon : float
        As in :func:`lmi_matrix`.

    Returns
    -------
    ndarray, shape (2r, 2r)
        Symmetric ``W``. (The printed ``P(𝒜11 - R 𝒜12)`` has the wrong shape unless
        ``m = r``; the transpose term of eq 30 fixes the reading ``𝒜11 - 𝒜12 R``.)
    """
    A11, A12, P, R = _lmi_operands(A11, A12, P, R)
    alpha2 = _positive("alpha2", alpha2)
    epsilon = _positive("epsilon", epsilon)
    r = A11.shape[0]
    A5 = _he(P @ (A11 - A12 @ R))
    W = np.block([[A5 + alpha2 * P, P], [P, -epsilon * np.eye(r)]])
    return 0.5 * (W + W.T)


@dataclass(frozen=True, eq=False)
class LmiCheck:
    """Numpy verdict on a matrix inequality of eq 30.

    Attributes
    ----------
    feasible : bool
        ``max_eigenvalue <= tol`` and ``x_min_eigenvalue > 0``.
    max_eigenvalue : float
        Largest eigenvalue of the block matrix (≤ 0 means ``⪯ 0``).
    eigenvalues : ndarray
        All eigenvalues of the block matrix, ascending.
    x_min_eigenvalue : float
        Smallest eigenvalue of ``X`` (or of ``P`` for the bilinear form); must be > 0.
    tol : float
        Tolerance used for ``max_eigenvalue``.
    """

    feasible: bool
    max_eigenvalue: float
    eigenvalues: np.ndarray
    x_min_eigenvalue: float
    tol: float


def _verdict(W: np.ndarray, X: np.ndarray, tol: float) -> LmiCheck:
    tol = _nonnegative("tol", tol)
    eig = np.linalg.eigvalsh(W)
    x_min = float(np.linalg.eigvalsh(X)[0])
    max_eig = float(eig[-1])
    return LmiCheck(
        feasible=bool(max_eig <= tol and x_min > 0.0),
        max_eigenvalue=max_eig,
        eigenvalues=_frozen(eig),
        x_min_eigenvalue=x_min,
        tol=tol,
    )


def check_lmi(
    A11: object,
    A12: object,
    X: object,
    Y: object,
    alpha2: float,
    epsilon: float,
    tol: float = DEFAULT_CHECK_TOL,
) -> LmiCheck:
    """Check the convex form of eq 30 (``X = P^-1``, ``Y = R X``) with numpy eigenvalues.

    Parameters
    ----------
    A11, A12, X, Y, alpha2, epsilon
        As in :func:`lmi_matrix`.
    tol : float, optional
        Largest eigenvalue still counted as non-positive (absolute; the default 1e-9 is about
        1e4 rounding errors of ``eigvalsh`` on a matrix of norm 1e3 and well below the
        paper point's largest eigenvalue, -3.7e-6).

    Returns
    -------
    LmiCheck
        Independent of cvxpy. For the paper's point (``𝒜11 = 0``, ``𝒜12 = -1``, α2 = 0.35,
        ε = 2.9e-5, X = 1.319e4, Y = -2.209e4) the eigenvalues are about ``-3.96e4`` and
        ``-3.7e-6``: feasible.
    """
    A11, A12, X, Y = _lmi_operands(A11, A12, X, Y)
    return _verdict(lmi_matrix(A11, A12, X, Y, alpha2, epsilon), X, tol)


def check_bilinear(
    A11: object,
    A12: object,
    P: object,
    R: object,
    alpha2: float,
    epsilon: float,
    tol: float = DEFAULT_CHECK_TOL,
) -> LmiCheck:
    """Check eq 30 as printed (bilinear in ``P`` and ``R``) with numpy eigenvalues.

    Use it to test a reading of eq 52: ``P = X`` (the printed X taken as the Lyapunov
    matrix) fails for the paper's numbers (eigenvalues about -4.35e4 and +4.0e3), while
    ``P = X^-1`` passes, as it must since it is congruent to :func:`check_lmi`.

    Parameters
    ----------
    A11, A12, P, R, alpha2, epsilon
        As in :func:`bilinear_lmi_matrix`.
    tol : float, optional
        As in :func:`check_lmi`.

    Returns
    -------
    LmiCheck
        ``x_min_eigenvalue`` is the smallest eigenvalue of ``P``.
    """
    A11, A12, P, R = _lmi_operands(A11, A12, P, R)
    return _verdict(bilinear_lmi_matrix(A11, A12, P, R, alpha2, epsilon), P, tol)


# --------------------------------------------------------------------------------------------
# Ultimate bound, reach time, bounds of eq 17-29
# --------------------------------------------------------------------------------------------


def ultimate_bound(X: object, epsilon: float, alpha2: float, zeta_bar: float) -> float:
    """Ultimate bound on ``||z1||`` of Proposition 3, corrected (eq 31-34; docs/paper-notes.md, D5).

    From eq 33 with ``W ⪯ 0``: ``V̇2 <= -α2 V2 + ε ||ζ||²``, so ``β = ε ζ̄²`` and
    ``limsup z1^T P z1 <= ε ζ̄² / α2``; the ellipsoid lies in the ball of radius

    ``b = ζ̄ sqrt(λmax(ε X) / α2)``,  ``X = P^-1``.

    Parameters
    ----------
    X : array_like, shape (r, r)
        ``X = P^-1``, symmetric positive definite.
    epsilon : float
        ε of eq 30.
    alpha2 : float
        α2 of eq 30, 1/s.
    zeta_bar : float
        Bound on ``||ζ(t)||`` of eq 29 (see :func:`zeta_bound`), in z1 units per second.

    Returns
    -------
    float
        ``b``, in the units of ``z1``. The printed ``β = ε(δ + δ3)`` and
        ``b = sqrt(β/α2) λmax(P^-1)`` of eq 31-32 are errata.
    """
    X = _symmetric("X", X)
    epsilon = _positive("epsilon", epsilon)
    alpha2 = _positive("alpha2", alpha2)
    zeta_bar = _nonnegative("zeta_bar", zeta_bar)
    lam = float(np.linalg.eigvalsh(X)[-1])
    if lam <= 0.0:
        raise ConfigError("X", X, "must be positive definite")
    return zeta_bar * math.sqrt(epsilon * lam / alpha2)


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
# The design (eq 30, eq 38) with cvxpy and Clarabel
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LmiDesign:
    """Solution of the attractive-ellipsoid design (eq 30 in convex form, eq 38).

    Attributes
    ----------
    X : ndarray, shape (r, r)
        ``X = P^-1``, symmetric positive definite.
    Y : ndarray, shape (m, r)
        ``Y = R X``.
    R : ndarray, shape (m, r)
        Adjoint gain ``R = Y X^-1`` (eq 8), used in ``φ = z2 + R z1``.
    P : ndarray, shape (r, r)
        Lyapunov matrix of ``V2 = z1^T P z1`` (Proposition 3).
    alpha2 : float
        Chosen decay rate α2, 1/s.
    epsilon : float
        ε of eq 30 (fixed during the solve, see :func:`design_lmi`).
    status : str
        cvxpy status of the chosen solve ("optimal" or "optimal_inaccurate").
    lmi_max_eigenvalue : float
        Largest eigenvalue of :func:`lmi_matrix` at ``(X, Y)``, by numpy (≤ tol).
    solve_time_s : float
        Wall time of the whole design (problem build and every solve of the α2 search), s.
    objective : float
        ``λmax(ε X) / α2``: the squared ultimate bound per unit ``ζ̄²`` (eq 38, corrected).
    closed_loop_eigenvalues : ndarray, shape (r,)
        Eigenvalues of ``𝒜11 - 𝒜12 R`` (the z1 dynamics of eq 29), 1/s.
    pole_bound : float or None
        The bound ``Re λ >= -pole_bound`` imposed on them, 1/s, if any.
    R_fixed : bool
        Whether ``R`` was fixed (only ``X`` optimised).
    alpha2_trace : ndarray, shape (k, 2)
        Every α2 tried and its objective (``inf`` where infeasible or rejected).
    """

    X: np.ndarray
    Y: np.ndarray
    R: np.ndarray
    P: np.ndarray
    alpha2: float
    epsilon: float
    status: str
    lmi_max_eigenvalue: float
    solve_time_s: float
    objective: float
    closed_loop_eigenvalues: np.ndarray
    pole_bound: float | None
    R_fixed: bool
    alpha2_trace: np.ndarray

    def ultimate_bound(self, zeta_bar: float) -> float:
        """``b = ζ̄ sqrt(λmax(ε X) / α2)`` for this design (see :func:`ultimate_bound`)."""
        return ultimate_bound(self.X, self.epsilon, self.alpha2, zeta_bar)


class _DesignProblem:
    """The SDP of one design, built once with α2 as a cvxpy parameter (DPP, re-solved fast).

    Variables are the balanced ``X̃ = ε X`` and ``Ỹ = ε Y``: the congruence
    ``diag(√ε I, I/√ε)`` maps ``[[M(X), I], [I, -ε I]]`` to ``[[M(X̃), I], [I, -I]]``, so the
    solve is well scaled whatever ε is, and ``λmax(ε X) = λmax(X̃)``.
    """

    def __init__(self, A11, A12, R_fixed, pole_bound, margin):
        r = A11.shape[0]
        m = A12.shape[1]
        eye = np.eye(r)
        self.alpha2 = cp.Parameter(nonneg=True)
        self.Xs = cp.Variable((r, r), symmetric=True)
        self.Ys = cp.Variable((m, r)) if R_fixed is None else R_fixed @ self.Xs
        self.t = cp.Variable()
        M = A11 @ self.Xs - A12 @ self.Ys
        he = M + M.T
        block = cp.bmat([[he + self.alpha2 * self.Xs, eye], [eye, -eye]])
        constraints = [
            0.5 * (block + block.T) << -margin * np.eye(2 * r),
            self.Xs >> 0,
            self.Xs << self.t * eye,
        ]
        if pole_bound is not None:
            region = he + 2.0 * pole_bound * self.Xs
            constraints.append(0.5 * (region + region.T) >> 0)
        self.problem = cp.Problem(cp.Minimize(self.t), constraints)

    def solve(self, alpha2: float, solver: str) -> tuple[str, np.ndarray | None, np.ndarray | None]:
        self.alpha2.value = alpha2
        try:
            with warnings.catch_warnings():
                # "Solution may be inaccurate": the status says so and numpy re-checks it
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=solver)
        except cp.error.SolverError as exc:
            return f"solver_error: {exc}", None, None
        status = str(self.problem.status)
        if status not in _ACCEPTED_STATUSES or self.Xs.value is None:
            return status, None, None
        Ys = self.Ys.value
        return status, np.array(self.Xs.value, dtype=float), np.array(Ys, dtype=float)


def _default_alpha2_grid(A11, A12, R_fixed, pole_bound) -> np.ndarray:
    """α2 grid inside ``(0, 2 rate)``: the LMI forces ``Re λ(𝒜11 - 𝒜12 R) < -α2/2``."""
    if pole_bound is not None:
        rate = pole_bound
    else:
        rate = -float(np.max(np.linalg.eigvals(A11 - A12 @ R_fixed).real))
        if rate <= 0.0:
            rate = 1.0  # R does not stabilise z1: every α2 is infeasible; let the solver say so
    return rate * np.arange(1, 10) / 5.0


def design_lmi(
    A11: object,
    A12: object,
    *,
    alpha2: float | None = None,
    alpha2_grid: object | None = None,
    epsilon: float | None = None,
    R_fixed: object | None = None,
    pole_bound: float | None = None,
    solver: str = "CLARABEL",
    refine_alpha2: bool = True,
    margin: float = DEFAULT_MARGIN,
    check_tol: float = DEFAULT_CHECK_TOL,
) -> LmiDesign:
    """Design ``R`` (and ``P``) by the attractive-ellipsoid method, eq 30 and eq 38.

    For each α2 the problem is the SDP

    ``min t  s.t.  [[He(𝒜11 X - 𝒜12 Y) + α2 X, I], [I, -ε I]] ⪯ 0,  X ≻ 0,  ε X ⪯ t I``

    (plus the pole bound below), whose value ``t/α2 = λmax(ε X)/α2`` is the squared ultimate
    bound per unit ``ζ̄²``; the α2 with the smallest value is kept.

    Parameters
    ----------
    A11 : array_like, shape (r, r)
        ``𝒜11`` of eq 13 (``r = n - m``; a scalar for the paper's subsystems).
    A12 : array_like, shape (r, m)
        ``𝒜12`` of eq 13.
    alpha2 : float, optional
        Solve at this α2 only (1/s). Exclusive with ``alpha2_grid``.
    alpha2_grid : array_like, optional
        α2 values to search (1/s). Default: ``rate · (0.2, 0.4, ..., 1.8)`` with
        ``rate = pole_bound`` or, with ``R_fixed``, the decay rate of ``𝒜11 - 𝒜12 R`` (the LMI
        needs ``Re λ < -α2/2``, so larger α2 are infeasible).
    epsilon : float, optional
        ε of eq 30, default the paper's 2.9e-5. The feasible set depends only on ``ε X``
        (scaling X by c is the same as scaling ε by c), so ε is a gauge: it is held fixed and
        ``X`` is optimised; the ultimate bound and ``R`` do not depend on it, ``X`` scales as
        ``1/ε``. The default makes ``X`` comparable with the paper's 1.319e4.
    R_fixed : array_like, shape (m, r), optional
        Fix ``R``; then ``Y = R X`` and only ``X`` is free (eq 38 for a given R).
    pole_bound : float, optional
        Require every eigenvalue of ``𝒜11 - 𝒜12 R`` to have real part ``>= -pole_bound``
        (1/s), through the LMI-region constraint ``He(𝒜11 X - 𝒜12 Y) + 2 pole_bound X ⪰ 0``
        with the same ``X``. Needed when ``R`` is free: otherwise eq 38 is unbounded
        (``R → -∞``, the bound tends to zero with infinite gain). The stability LMI forces
        ``Re λ < -α2/2``, so ``pole_bound <= α2/2`` is infeasible.
    solver : str
        cvxpy solver name (default Clarabel).
    refine_alpha2 : bool
        After a grid search, refine α2 by golden-section search between the best point's
        neighbours (10 more solves). Ignored when ``alpha2`` is given.
    margin : float
        The balanced LMI is solved as ``⪯ -margin I``, so the point is strictly feasible
        despite solver tolerances (and X, the objective, grow by a relative ~2 margin).
    check_tol : float
        Tolerance of the numpy acceptance check (:func:`check_lmi`) of each solution.

    Returns
    -------
    LmiDesign

    Raises
    ------
    ConfigError
        On bad input: shapes, ``alpha2 <= 0`` (eq 30 needs α2 > 0), ``alpha2`` and
        ``alpha2_grid`` both given, or neither ``R_fixed`` nor ``pole_bound`` given.
    DesignError
        If no α2 gives a solution that the solver reports optimal and numpy confirms; the
        message carries the solver status (e.g. "infeasible").

    Notes
    -----
    The solve uses balanced variables ``X̃ = ε X``, ``Ỹ = ε Y`` (an exact congruence), then
    returns ``X = X̃/ε``, ``Y = Ỹ/ε``, ``R = Y X^-1``, ``P = X^-1``. For the paper's scalar
    subsystems with a pole bound ``h`` the optimum is ``R = h/𝒜12`` (pole at ``-h``), ``α2 = h``
    and ``objective = 1/h²``.
    """
    start = time.perf_counter()
    A11 = _matrix("A11", A11)
    r = A11.shape[0]
    if A11.shape != (r, r):
        raise ConfigError("A11", A11, f"must be square, got shape {A11.shape}")
    A12 = _matrix("A12", A12, (r, None))
    m = A12.shape[1]
    epsilon = PAPER_EPSILON if epsilon is None else _positive("epsilon", epsilon)
    if pole_bound is not None:
        pole_bound = _positive("pole_bound", pole_bound)
    if R_fixed is not None:
        R_fixed = _matrix("R_fixed", R_fixed, (m, r))
    elif pole_bound is None:
        raise ConfigError(
            "pole_bound",
            None,
            "with R free eq 38 is unbounded (R -> -inf); give pole_bound or R_fixed",
        )
    margin = _nonnegative("margin", margin)
    if alpha2 is not None and alpha2_grid is not None:
        raise ConfigError("alpha2_grid", alpha2_grid, "give alpha2 or alpha2_grid, not both")
    if alpha2 is not None:
        grid = np.array([_positive("alpha2", alpha2)])
        refine_alpha2 = False
    elif alpha2_grid is not None:
        grid = np.atleast_1d(np.asarray(alpha2_grid, dtype=float))
        if grid.ndim != 1 or grid.size == 0:
            raise ConfigError("alpha2_grid", alpha2_grid, "must be a non-empty 1-D sequence")
        for value in grid:
            _positive("alpha2_grid", value)
        grid = np.unique(grid)
    else:
        grid = _default_alpha2_grid(A11, A12, R_fixed, pole_bound)

    sdp = _DesignProblem(A11, A12, R_fixed, pole_bound, margin)
    trace: list[tuple[float, float]] = []
    best: dict[str, object] | None = None
    statuses: list[str] = []

    def evaluate(a2: float) -> float:
        nonlocal best
        status, Xs, Ys = sdp.solve(a2, solver)
        statuses.append(status)
        value = math.inf
        if Xs is not None:
            X = 0.5 * (Xs + Xs.T) / epsilon
            Y = Ys / epsilon
            check = check_lmi(A11, A12, X, Y, a2, epsilon, tol=check_tol)
            if check.feasible:
                value = _lambda_max_sym(Xs) / a2
                if best is None or value < best["objective"]:
                    best = dict(X=X, Y=Y, alpha2=a2, status=status, check=check, objective=value)
            else:
                statuses[-1] = (
                    f"{status} (rejected: numpy max eigenvalue {check.max_eigenvalue:.3g})"
                )
        trace.append((a2, value))
        return value

    values = [evaluate(float(a2)) for a2 in grid]
    if refine_alpha2 and grid.size >= 2 and best is not None:
        k = int(np.argmin(values))
        lo = grid[max(k - 1, 0)]
        hi = grid[min(k + 1, grid.size - 1)]
        _golden_section(evaluate, float(lo), float(hi), iterations=10)

    if best is None:
        last = ", ".join(sorted(set(statuses))) if statuses else "not solved"
        raise DesignError(
            f"attractive-ellipsoid LMI (eq 30) has no accepted solution for any of "
            f"{len(statuses)} alpha2 values in [{grid.min():.4g}, {grid.max():.4g}]",
            status=last,
        )
    X = best["X"]
    Y = best["Y"]
    R = R_fixed if R_fixed is not None else np.linalg.solve(X, Y.T).T  # R = Y X^-1, X = X^T
    P = np.linalg.inv(X)
    P = 0.5 * (P + P.T)
    trace_arr = np.array(sorted(trace), dtype=float).reshape(-1, 2)
    return LmiDesign(
        X=_frozen(X),
        Y=_frozen(Y),
        R=_frozen(R),
        P=_frozen(P),
        alpha2=float(best["alpha2"]),
        epsilon=epsilon,
        status=str(best["status"]),
        lmi_max_eigenvalue=best["check"].max_eigenvalue,
        solve_time_s=time.perf_counter() - start,
        objective=float(best["objective"]),
        closed_loop_eigenvalues=_frozen(np.linalg.eigvals(A11 - A12 @ R)),
        pole_bound=pole_bound,
        R_fixed=R_fixed is not None,
        alpha2_trace=_frozen(trace_arr),
    )


def _golden_section(f, lo: float, hi: float, iterations: int) -> None:
    """Golden-section minimisation of ``f`` on ``[lo, hi]``; ``f`` records its own best."""
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    c = hi - inv_phi * (hi - lo)
    d = lo + inv_phi * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(iterations - 2):
        if fc <= fd:
            hi, d, fd = d, c, fc
            c = hi - inv_phi * (hi - lo)
            fc = f(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + inv_phi * (hi - lo)
            fd = f(d)


def optimal_X_for_fixed_R(
    A11: object,
    A12: object,
    R: object,
    alpha2: float = PAPER_ALPHA2,
    epsilon: float = PAPER_EPSILON,
    *,
    solver: str = "CLARABEL",
) -> LmiDesign:
    """Optimum of eq 38 over ``X`` with ``R`` and α2 fixed (``Y = R X``).

    Parameters
    ----------
    A11, A12 : array_like
        Blocks of eq 13.
    R : array_like, shape (m, r)
        Fixed adjoint gain, e.g. the paper's ``R = -1.674``.
    alpha2, epsilon : float
        Fixed α2 and ε (default the paper's 0.35 and 2.9e-5).
    solver : str
        cvxpy solver.

    Returns
    -------
    LmiDesign
        With ``R_fixed = True``.

    Notes
    -----
    Why the paper's ``X = 1.319e4`` is not this optimum. For the paper's subsystems ``r = m = 1``
    and ``𝒜11 = 0``, so with ``R`` fixed the closed-loop z1 rate is ``a = 𝒜11 - 𝒜12 R``
    (``-1.674`` for the angles, ``-1.67487`` for z) and, by the Schur complement on the
    ``-ε`` block, the 2x2 LMI is the scalar condition ``(2a + α2) X + 1/ε <= 0``. It is
    feasible iff ``α2 < -2a``, and then exactly for ``X >= X_min = 1/(ε(-2a - α2))``
    (:func:`scalar_fixed_R_X_min`): a half-line. Eq 38 minimises ``λmax(ε X)/α2``, so its
    optimum is the end point ``X_min = 1/(2.9e-5 · 2.998) = 1.1502e4`` for the angles, and the
    ultimate bound per unit ζ̄ there is ``sqrt(ε X_min/α2) = 0.976`` against ``1.045`` at the
    printed ``X = 1.319e4``: the printed point is feasible (interior), 14.7 % above the end
    point. The paper does not say which objective YALMIP was given; an interior point is what
    a feasibility solve (no objective) returns, which would explain it, but that cannot be
    confirmed from the text.
    """
    return design_lmi(A11, A12, alpha2=alpha2, epsilon=epsilon, R_fixed=R, solver=solver)


def scalar_fixed_R_X_min(a11: float, a12: float, r: float, alpha2: float, epsilon: float) -> float:
    """Closed-form end point of the feasible set of eq 30 (convex form) in the scalar case.

    With ``n - m = m = 1`` and ``R = r`` fixed, the LMI
    ``[[2(a11 - a12 r) X + α2 X, 1], [1, -ε]] ⪯ 0`` holds iff ``(2a + α2) X + 1/ε <= 0`` with
    ``a = a11 - a12 r`` (Schur complement), i.e. iff ``X >= 1/(ε(-2a - α2))``.

    Parameters
    ----------
    a11, a12, r : float
        Scalars ``𝒜11``, ``𝒜12`` and ``R``.
    alpha2, epsilon : float
        α2 > 0 and ε > 0.

    Returns
    -------
    float
        The smallest feasible ``X`` (the optimum of eq 38 for this R and α2), or ``inf`` when
        ``α2 >= -2a`` (no X is feasible).
    """
    alpha2 = _positive("alpha2", alpha2)
    epsilon = _positive("epsilon", epsilon)
    a = float(a11) - float(a12) * float(r)
    gap = -2.0 * a - alpha2
    return math.inf if gap <= 0.0 else 1.0 / (epsilon * gap)


# --------------------------------------------------------------------------------------------
# The sliding-surface filter (eq 36-37)
# --------------------------------------------------------------------------------------------


class SurfaceGains(NamedTuple):
    """Gains of the PID surface ``Φ = K1 φ + K2 ∫φ + K3 φ̇`` (eq 8, eq 51), one actuator."""

    K1: float
    K2: float
    K3: float


PAPER_SURFACE_GAINS = MappingProxyType(
    {
        "z": SurfaceGains(K1=0.03118, K2=0.02348, K3=0.0188),
        "phi": SurfaceGains(K1=6.236, K2=2.348, K3=0.0376),
        "theta": SurfaceGains(K1=1.559, K2=0.2348, K3=0.0376),
        "psi": SurfaceGains(K1=0.3118, K2=0.2348, K3=0.188),
    }
)
"""The paper's heuristic surface gains of eq 51, per subsystem (read-only)."""


def surface_gains(natural_frequency: float, damping: float, K3: float = 1.0) -> SurfaceGains:
    """Surface gains giving ``K3 s² + K1 s + K2`` a chosen natural frequency and damping.

    Eq 36-37: ``φ(s) = s (K3 s² + K1 s + K2)^-1 Φ(s)``, so the surface is a second-order
    filter with ``ωn = sqrt(K2/K3)`` and ``ζ = K1 / (2 sqrt(K2 K3))``.

    Parameters
    ----------
    natural_frequency : float
        ωn > 0, rad/s.
    damping : float
        ζ > 0 (dimensionless).
    K3 : float
        Leading coefficient > 0 (scales the surface).

    Returns
    -------
    SurfaceGains
        ``K1 = 2 ζ ωn K3``, ``K2 = ωn² K3``, ``K3``.
    """
    wn = _positive("natural_frequency", natural_frequency)
    zeta = _positive("damping", damping)
    K3 = _positive("K3", K3)
    return SurfaceGains(K1=2.0 * zeta * wn * K3, K2=wn * wn * K3, K3=K3)


def surface_roots(K1: float, K2: float, K3: float) -> np.ndarray:
    """Roots of the characteristic polynomial ``K3 s² + K1 s + K2`` of eq 37 (one actuator).

    Parameters
    ----------
    K1, K2, K3 : float
        Surface gains, ``K3 != 0``.

    Returns
    -------
    ndarray, shape (2,)
        Roots, rad/s (complex dtype). The paper's gains give: z and ψ ``-0.829 ± 0.749j``;
        φ ``-165.47, -0.377``; θ ``-41.31, -0.151``: all Hurwitz.
    """
    K3 = float(K3)
    if not math.isfinite(K3) or K3 == 0.0:
        raise ConfigError("K3", K3, "must be finite and non-zero")
    coeffs = np.array([K3, float(K1), float(K2)])
    if not np.all(np.isfinite(coeffs)):
        raise ConfigError("K1, K2", (K1, K2), "must be finite")
    return np.roots(coeffs).astype(complex)


def is_hurwitz(roots: object) -> bool:
    """Whether every root (or eigenvalue) has a strictly negative real part.

    Parameters
    ----------
    roots : array_like
        Roots of a polynomial or eigenvalues of a matrix (e.g. ``np.linalg.eigvals(M)``).

    Returns
    -------
    bool
    """
    values = np.atleast_1d(np.asarray(roots))
    if values.size == 0:
        raise ConfigError("roots", roots, "must not be empty")
    return bool(np.all(np.real(values) < 0.0))
