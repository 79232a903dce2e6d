"""Linear models: the hexarotor linearised, and the RC for a general linear system.

The plant of the RC's analysis is ``ẋ = A x + B u + ξ(t)`` with ``n`` states and ``m < n``
inputs (eq 4)::

    linearize    linearisations of the plant (eq 1-3) and of the closed loop (Section V):
                 linearize (central differences of the reference model) checked against
                 hover_linearization (eq 2-3 by hand)
    rc           the RC of eq 8, 14 and 16 in general form (LinearRC: its matrices, closed
                 loop, disturbance term χ) and its compiled law rc_law, the one implementation
                 of the law, to which the hexarotor kernel's scalar law is pinned by a test
    simulation   a compiled fixed-step simulator of the plant under that RC (simulate_linear,
                 LinearDisturbance, LinearResponse)

:func:`rotorsmc.linearize`, :class:`rotorsmc.Linearization` and
:class:`rotorsmc.OperatingPoint` are exported by the package; linear time-invariant controllers
as plug-ins (PID, LQR, any order) are :mod:`rotorsmc.lti`. This package imports none of its
modules on its own.
"""
