"""The attractive-ellipsoid matrix inequality of eq 30: its forms, checks, solve and bound.

* the convex (congruent) form ``[[He(𝒜11 X - 𝒜12 Y) + α2 X, I], [I, -ε I]] ⪯ 0`` and the
  bilinear form as printed, with numpy checks of both (:func:`check_lmi`,
  :func:`check_bilinear`);
* the design of eq 38 with cvxpy and Clarabel (:func:`design_lmi`, :func:`optimal_X_for_fixed_R`),
  minimising the ultimate bound with a line search over α2; cvxpy is imported when a design is
  solved, not when this module is imported;
* the ultimate bound of Proposition 3, corrected (eq 31-34, :func:`ultimate_bound`);
* the paper's printed solution (eq 52).

Part of the RC design of Section IV (overview and the paper's readings: :mod:`rotorsmc.design`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, DesignError
from ._matrices import frozen as _frozen
from ._matrices import he as _he
from ._matrices import lambda_max_sym as _lambda_max_sym
from ._matrices import matrix as _matrix
from ._matrices import nonnegative as _nonnegative
from ._matrices import positive as _positive
from ._matrices import symmetric as _symmetric

# --------------------------------------------------------------------------------------------
# The paper's numbers (eq 52)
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


DEFAULT_MARGIN = 1e-6
"""Strictness margin of the design LMI in the balanced variables (see :func:`design_lmi`)."""

DEFAULT_CHECK_TOL = 1e-9
"""Largest eigenvalue accepted as non-positive by :func:`check_lmi` (absolute)."""

_ACCEPTED_STATUSES = ("optimal", "optimal_inaccurate")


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
# Ultimate bound (eq 31-34)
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
    solve is well scaled whatever ε is, and ``λmax(ε X) = λmax(X̃)``. cvxpy is imported here,
    so that ``import rotorsmc`` does not pay for it.
    """

    def __init__(self, A11, A12, R_fixed, pole_bound, margin):
        import cvxpy as cp

        self._solver_error = cp.error.SolverError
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
        except self._solver_error as exc:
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
