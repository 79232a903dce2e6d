"""Attractive-ellipsoid design of the robust controller (RC), general in dimension.

This module is the overview of Section IV of the paper (eq 6-38) and the numbers of Section V.B
(eq 50-53); it re-exports the public names of the modules that hold each part, so
``from rotorsmc.design import design_lmi`` keeps working:

* :mod:`rotorsmc.regular_form`: the regular-form transformation ``z = T x`` (eq 6, eq 50), the
  blocks of eq 13 and the matrices ``Q1``, ``Q2`` of eq 14;
* :mod:`rotorsmc.ellipsoid_lmi`: the matrix inequality of eq 30 in its convex (congruent) form,
  a numpy checker for it and for the original bilinear form, the cvxpy/Clarabel design that
  minimises the ultimate bound of eq 38 with a line search over α2, the ultimate bound
  (eq 31-34) and the paper's printed solution (eq 52);
* :mod:`rotorsmc.sliding_bounds`: the reach time, the bound ζ̄ of eq 28-29, the reaching gain ρ
  of eq 17-20 and the disturbance bounds of eq 18;
* :mod:`rotorsmc.surface_filter`: the sliding-surface filter of eq 36-37 (gains from a natural
  frequency and damping, roots).

Readings of the paper used by these modules (docs/paper-notes.md, D1, D2, D5, C3; the
docstrings give detail):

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

from .ellipsoid_lmi import (
    DEFAULT_CHECK_TOL,
    DEFAULT_MARGIN,
    PAPER_ALPHA2,
    PAPER_EPSILON,
    PAPER_R_ANGLES,
    PAPER_R_Z,
    PAPER_X,
    PAPER_Y_ANGLES,
    PAPER_Y_Z,
    LmiCheck,
    LmiDesign,
    bilinear_lmi_matrix,
    check_bilinear,
    check_lmi,
    design_lmi,
    lmi_matrix,
    optimal_X_for_fixed_R,
    scalar_fixed_R_X_min,
    ultimate_bound,
)
from .regular_form import (
    PAPER_SUBSYSTEMS,
    Q_matrices,
    QMatrices,
    TransformedSystem,
    paper_transformation,
    split_system,
    transformation_matrix,
)
from .sliding_bounds import (
    ZetaBound,
    disturbance_bounds_transformed,
    reach_time,
    reaching_rho,
    zeta_bound,
)
from .surface_filter import (
    PAPER_SURFACE_GAINS,
    SurfaceGains,
    is_hurwitz,
    surface_gains,
    surface_roots,
)

__all__ = [
    "DEFAULT_CHECK_TOL",
    "DEFAULT_MARGIN",
    "PAPER_ALPHA2",
    "PAPER_EPSILON",
    "PAPER_R_ANGLES",
    "PAPER_R_Z",
    "PAPER_SUBSYSTEMS",
    "PAPER_SURFACE_GAINS",
    "PAPER_X",
    "PAPER_Y_ANGLES",
    "PAPER_Y_Z",
    "LmiCheck",
    "LmiDesign",
    "QMatrices",
    "Q_matrices",
    "SurfaceGains",
    "TransformedSystem",
    "ZetaBound",
    "bilinear_lmi_matrix",
    "check_bilinear",
    "check_lmi",
    "design_lmi",
    "disturbance_bounds_transformed",
    "is_hurwitz",
    "lmi_matrix",
    "optimal_X_for_fixed_R",
    "paper_transformation",
    "reach_time",
    "reaching_rho",
    "scalar_fixed_R_X_min",
    "split_system",
    "surface_gains",
    "surface_roots",
    "transformation_matrix",
    "ultimate_bound",
    "zeta_bound",
]
