"""Attractive-ellipsoid design of the robust controller (RC), general in dimension.

Section IV of the paper (eq 6-38) and the numbers of Section V.B (eq 50-53), one module per
part::

    regular_form         the regular-form transformation z = T x (eq 6, eq 50), the blocks of
                         eq 13 and the matrices Q1, Q2 of eq 14
    ellipsoid_lmi        the matrix inequality of eq 30 in its convex (congruent) form, numpy
                         checks of it and of the original bilinear form, the cvxpy/Clarabel
                         design that minimises the ultimate bound of eq 38 with a line search
                         over α2, the ultimate bound (eq 31-34), the paper's printed solution
                         (eq 52)
    sliding_bounds       the reach time, the bound ζ̄ of eq 28-29, the reaching gain ρ of
                         eq 17-20, the disturbance bounds of eq 18; what the fixed step realises
    surface_filter       the sliding-surface filter of eq 36-37 (gains from a natural frequency
                         and damping, roots)
    _matrices            checked conversions of user matrices (shared with rotorsmc.linear)

The RC designed for a scenario (``rotorsmc design``, the ``rc-designed`` preset)::

    options              DesignOptions: every choice the paper leaves open ([design] table)
    pipeline             design_rc / designed_rc: the four subsystems designed, checked
    report               design.json and its text table
    preset               registers rc-designed without importing the pipeline (scipy)

What the design promises a flight, and whether a flight keeps it (``rotorsmc verify``)::

    certificate          the certificate of an RC: reach time, ζ̄, the envelope, the bound
    certificate_signals  z1, its level, the surface and ζ along a flight
    certificate_verdict  the verdict of a certificate on a flight, per subsystem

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

This package imports none of its modules on its own: ``import rotorsmc`` loads only
:mod:`rotorsmc.design.preset`, and the pipeline (scipy.linalg; cvxpy when a design is solved)
is imported when it is first asked for.
"""
