"""The robust controller RC for a general linear system (eq 8, 14, 16) and its compiled law.

The plant is ``ẋ = A x + B u + ξ(t)`` with ``n`` states and ``m < n`` inputs (eq 4). With
``z = T x`` (eq 6, or any ``T`` that puts the input in the last ``m`` rows, e.g. eq 50),
``𝒜 = T A T⁻¹``, ``ℬ = T B`` and the blocks of eq 13, the RC is (eq 8, 14, 16):

* adjoint variable ``φ = z2 + R z1`` (m), ``R`` of size ``m x (n - m)``;
* its rate from the nominal model, ``φ̇ = Q1 z1 + Q2 z2 + ℬ2 u`` with ``Q1 = 𝒜21 + R 𝒜11`` and
  ``Q2 = 𝒜22 + R 𝒜12`` (φ̇ is not measured; docs/paper-notes.md, C5, eq 16);
* PID surface ``Φ = K1 φ + K2 ∫φ + K3 φ̇`` (eq 8), ``K1, K2, K3`` diagonal;
* dynamic control, ``u(0) = 0`` and (eq 14, with the ``+ K2 R`` erratum fixed)
  ``u̇ = -(K3 ℬ2)⁻¹ [C1 z1 + C2 z2 + C3 u + ρ sw(Φ)]``,
  ``C1 = K3 (Q1 𝒜11 + Q2 𝒜21) + K1 Q1 + K2 R``, ``C2 = K3 (Q1 𝒜12 + Q2 𝒜22) + K2 + K1 Q2``,
  ``C3 = (K3 Q2 + K1) ℬ2``. ``law="printed"`` drops ``K2 R`` as eq 14 and eq 53 print it.

Why ``+ K2 R``: differentiating eq 8 along eq 13 gives
``Φ̇ = C1 z1 + C2 z2 + C3 u + K3 ℬ2 u̇ + M4 ξ̄`` with the corrected ``C1``, because
``K2 φ = K2 z2 + K2 R z1``; eq 14 keeps the ``K2 z2`` part and loses the ``K2 R z1`` part. With
the corrected law and ``ρ = 0`` the surface is conserved (``Φ̇ = 0``) and the closed loop in the
state ``[x, ∫φ, u]`` has the eigenvalues of ``𝒜11 - 𝒜12 R`` (the z1 poles), the roots of
``K3 s² + K1 s + K2`` (eq 37) and ``m`` zeros (Φ itself); with the printed law the z1 poles are
replaced by zeros (``Φ̇ = K2 R z1``), so z1 does not converge (for a double integrator a
constant position error is then an equilibrium). With switching, the printed law's missing term
acts like a disturbance ``K2 R z1`` on ``Φ̇``: a ρ large enough to absorb it hides the erratum
(the designed RC flies the paper's scenario the same with either law), a small one does not (the
paper's ρ_h = 0.0795 diverges sooner with the printed law).

Because φ̇ is taken from the nominal model, the disturbance enters ``Φ̇`` only through
``χ = M4 ξ̄``, ``M4 = K3 [Q1, Q2] + K1 [R, I_m]``, ``ξ̄ = T ξ``: the ``M5 ξ̄̇`` term of eq 17
belongs to a surface built on the true φ̇ (eq 16) and is absent here, so the reaching condition
``ρ_i >= α1 + |χ_i|`` needs no bound on ``ξ̇`` (see :meth:`LinearRC.chi_bound`).

There is one implementation of the law: the compiled :func:`rc_law` here is general in ``n``
and ``m``; the hexarotor kernel's scalar law :func:`rotorsmc.compiled.laws.controller_law` is
pinned to it by a test.

A compiled simulator of the plant under this RC is :mod:`rotorsmc.linear.simulation`
(:func:`~rotorsmc.linear.simulation.simulate_linear`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numba import njit

from ..compiled.laws import switch
from ..controllers import LAWS, SWITCHING, RCSubsystem, RobustController
from ..design._matrices import diagonal as _diagonal
from ..design._matrices import finite_array as _finite_matrix
from ..design._matrices import float_array as _float_array
from ..design._matrices import frozen_float as _frozen
from ..design.regular_form import Q_matrices, TransformedSystem, split_system, transformation_matrix
from ..design.surface_filter import surface_roots
from ..errors import ConfigError
from ..vehicle import Vehicle

DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])
"""``A`` of every hexarotor subsystem (the ``A_i`` after eq 46; docs/paper-notes.md, M3)."""

DOUBLE_INTEGRATOR_INPUT = np.array([[0.0], [1.0]])
"""Input direction of :data:`DOUBLE_INTEGRATOR` per unit input gain: the acceleration row, where
a matched disturbance enters (``ξ = [0, d]`` in error coordinates)."""


@dataclass(frozen=True, eq=False)
class LinearRC:
    """The RC of eq 8, 14 and 16 for ``ẋ = A x + B u + ξ`` (n states, m inputs).

    Build it with :meth:`build` (which accepts scalars and computes ``T`` by eq 6 when it is
    not given) or :meth:`for_subsystem` (one hexarotor subsystem of a
    :class:`~rotorsmc.controllers.RobustController`).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix, 1/s.
    B : ndarray, shape (n, m)
        Input matrix, state units per second per input unit.
    T : ndarray, shape (n, n)
        Transformation ``z = T x`` with ``T B = [0; ℬ2]`` (eq 6, eq 7, eq 13).
    R : ndarray, shape (m, n - m)
        Adjoint gain of ``φ = z2 + R z1`` (eq 8), z2 units per z1 unit.
    K1, K2, K3 : ndarray, shape (m,)
        Diagonals of the surface gains (eq 8), > 0: ``K1`` per unit of φ, ``K2`` per unit of
        ``∫φ`` (1/s), ``K3`` per unit of ``φ̇`` (s); the surface Φ has the units of ``K1 φ``.
    rho : ndarray, shape (m,)
        Switching gains ``ρ_i >= 0`` (eq 14), surface units per second.
    law : {"corrected", "printed"}
        Eq 14 with ``+ K2 R`` restored (default) or as printed.
    switching : {"sign", "saturation", "tanh"}
        ``sw`` of eq 14: ``sign`` (the paper), ``sat(Φ/ε)`` or ``tanh(Φ/ε)``.
    boundary_layer : float
        ε of the boundary layer, surface units (> 0; unused by ``sign``).

    Attributes
    ----------
    system : TransformedSystem
        ``𝒜``, ``ℬ`` and the blocks of eq 13.
    Q1, Q2 : ndarray
        Eq 14, shapes ``(m, n - m)`` and ``(m, m)``.
    C1, C2, C3 : ndarray
        Coefficients of ``z1``, ``z2`` and ``u`` in eq 14, shapes ``(m, n - m)``, ``(m, m)``,
        ``(m, m)``.
    gain : ndarray, shape (m, m)
        ``(K3 ℬ2)⁻¹``, the factor in front of eq 14's bracket.
    """

    A: np.ndarray
    B: np.ndarray
    T: np.ndarray
    R: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    K3: np.ndarray
    rho: np.ndarray
    law: str = "corrected"
    switching: str = "sign"
    boundary_layer: float = 0.01
    system: TransformedSystem = field(init=False, repr=False)
    Q1: np.ndarray = field(init=False, repr=False)
    Q2: np.ndarray = field(init=False, repr=False)
    C1: np.ndarray = field(init=False, repr=False)
    C2: np.ndarray = field(init=False, repr=False)
    C3: np.ndarray = field(init=False, repr=False)
    gain: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        A = _finite_matrix("A", self.A, 2)
        B = _finite_matrix("B", self.B, 2)
        n, m = B.shape
        if A.shape != (n, n):
            raise ConfigError("A", self.A, f"must have shape ({n}, {n}) to match B {B.shape}")
        if not 0 < m < n:
            raise ConfigError("B", self.B, f"must have 0 < m < n columns, got m = {m}, n = {n}")
        ts = split_system(A, B, self.T)
        r = n - m
        R = _finite_matrix("R", self.R, 2)
        if R.shape != (m, r):
            raise ConfigError("R", self.R, f"must have shape ({m}, {r})")
        K1 = _diagonal("K1", self.K1, m, positive=True)
        K2 = _diagonal("K2", self.K2, m, positive=True)
        K3 = _diagonal("K3", self.K3, m, positive=True)
        rho = _diagonal("rho", self.rho, m, positive=False)
        if self.law not in LAWS:
            raise ConfigError("law", self.law, f"must be one of {list(LAWS)}")
        if self.switching not in SWITCHING:
            raise ConfigError("switching", self.switching, f"must be one of {list(SWITCHING)}")
        eps = self.boundary_layer
        if isinstance(eps, bool) or not isinstance(eps, (int, float, np.floating)):
            raise ConfigError("boundary_layer", eps, "must be a number")
        if not (math.isfinite(eps) and eps > 0.0):
            raise ConfigError("boundary_layer", eps, "must be finite and > 0")
        # Eq 14: Q1, Q2 and the bracket's coefficients, K's as diagonal matrices.
        D1, D2, D3 = np.diag(K1), np.diag(K2), np.diag(K3)
        Q1, Q2 = Q_matrices(ts, R)
        C1 = D3 @ (Q1 @ ts.A11 + Q2 @ ts.A21) + D1 @ Q1
        if self.law == "corrected":
            C1 = C1 + D2 @ R
        C2 = D3 @ (Q1 @ ts.A12 + Q2 @ ts.A22) + D2 + D1 @ Q2
        C3 = (D3 @ Q2 + D1) @ ts.B2
        gain = np.linalg.inv(D3 @ ts.B2)
        for name, value in (
            ("A", A),
            ("B", B),
            ("T", ts.T),
            ("R", R),
            ("K1", K1),
            ("K2", K2),
            ("K3", K3),
            ("rho", rho),
            ("Q1", Q1),
            ("Q2", Q2),
            ("C1", C1),
            ("C2", C2),
            ("C3", C3),
            ("gain", gain),
        ):
            object.__setattr__(self, name, _frozen(value))
        object.__setattr__(self, "system", ts)
        object.__setattr__(self, "boundary_layer", float(eps))

    # ------------------------------------------------------------------------ constructors

    @classmethod
    def build(
        cls,
        A: object,
        B: object,
        *,
        T: object | None = None,
        R: object,
        K1: object,
        K2: object,
        K3: object,
        rho: object = 0.0,
        law: str = "corrected",
        switching: str = "sign",
        boundary_layer: float = 0.01,
    ) -> LinearRC:
        """The RC for ``(A, B)``; scalars are broadcast, ``T`` defaults to eq 6.

        Parameters
        ----------
        A : array_like, shape (n, n)
            State matrix.
        B : array_like, shape (n, m) or (n,)
            Input matrix (1-D: one input).
        T : array_like, shape (n, n), optional
            Transformation; default
            :func:`rotorsmc.design.regular_form.transformation_matrix` (eq 6,
            ``T = [N_B  B]^T`` with the sign that makes ``𝒜12`` negative).
        R : array_like, shape (m, n - m), or a scalar when ``m = n - m = 1``
            Adjoint gain (eq 8).
        K1, K2, K3 : float or array_like, shape (m,)
            Diagonals of the surface gains (eq 8, eq 51).
        rho : float or array_like, shape (m,)
            Switching gains (eq 14); 0 gives the linear closed loop.
        law, switching, boundary_layer
            As in the class.

        Returns
        -------
        LinearRC
        """
        A_arr = _float_array("A", A)
        B_arr = _float_array("B", B)
        if B_arr.ndim == 1:
            B_arr = B_arr.reshape(-1, 1)
        if T is None:
            T = transformation_matrix(A_arr, B_arr)
        n, m = B_arr.shape if B_arr.ndim == 2 else (0, 0)
        R_arr = _float_array("R", R)
        if R_arr.ndim == 0 and m == 1 and n - m == 1:
            R_arr = R_arr.reshape(1, 1)
        elif R_arr.ndim == 1 and m == 1:
            R_arr = R_arr.reshape(1, -1)
        return cls(
            A=A_arr,
            B=B_arr,
            T=_float_array("T", T),
            R=R_arr,
            K1=K1,
            K2=K2,
            K3=K3,
            rho=rho,
            law=law,
            switching=switching,
            boundary_layer=boundary_layer,
        )

    @classmethod
    def for_subsystem(
        cls, controller: RobustController, subsystem: str, vehicle: Vehicle
    ) -> LinearRC:
        """One hexarotor subsystem of ``controller`` as a general linear RC (n = 2, m = 1).

        ``A = [[0, 1], [0, 0]]``, ``B = [0, b]^T`` with ``b`` from ``vehicle.input_gains``,
        ``T = diag(T11, T22)`` of the subsystem (eq 50); the law, switching and boundary
        layer are the controller's.
        """
        if not isinstance(controller, RobustController):
            raise ConfigError("controller", controller, "must be a RobustController")
        if subsystem not in controller.subsystems:
            raise ConfigError(
                "subsystem", subsystem, f"must be one of {list(controller.subsystems)}"
            )
        p = controller.subsystems[subsystem]
        b = vehicle.input_gains[subsystem]
        return cls.build(
            DOUBLE_INTEGRATOR,
            [[0.0], [b]],
            T=np.diag(p.T),
            R=p.R,
            K1=p.K1,
            K2=p.K2,
            K3=p.K3,
            rho=p.rho,
            law=controller.law,
            switching=controller.switching,
            boundary_layer=controller.boundary_layer,
        )

    def to_subsystem(self) -> RCSubsystem:
        """The hexarotor form (2 states, 1 input, diagonal T) of this controller."""
        if self.n != 2 or self.m != 1 or self.T[0, 1] != 0.0 or self.T[1, 0] != 0.0:
            raise ConfigError(
                "T",
                self.T.tolist(),
                "only a 2-state, 1-input RC with diagonal T maps to RCSubsystem",
            )
        return RCSubsystem(
            T=(float(self.T[0, 0]), float(self.T[1, 1])),
            R=float(self.R[0, 0]),
            K1=float(self.K1[0]),
            K2=float(self.K2[0]),
            K3=float(self.K3[0]),
            rho=float(self.rho[0]),
        )

    # ------------------------------------------------------------------------ properties

    @property
    def n(self) -> int:
        """Number of states."""
        return self.B.shape[0]

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    @property
    def r(self) -> int:
        """Dimension of z1, ``n - m``."""
        return self.n - self.m

    @property
    def M4(self) -> np.ndarray:
        """``M4 = K3 [Q1, Q2] + K1 [R, I_m]`` (eq 17): ``χ = M4 ξ̄`` enters ``Φ̇``."""
        R_I = np.hstack([self.R, np.eye(self.m)])
        return np.diag(self.K3) @ np.hstack([self.Q1, self.Q2]) + np.diag(self.K1) @ R_I

    @property
    def M5(self) -> np.ndarray:
        """``M5 = K3 [R, I_m]`` (eq 17): the ``ξ̄̇`` term of a surface on the *true* φ̇.

        With φ̇ from the nominal model (as here) this term does not enter ``Φ̇``; it is kept
        for comparison with eq 17-20 as printed.
        """
        return np.diag(self.K3) @ np.hstack([self.R, np.eye(self.m)])

    def z1_poles(self) -> np.ndarray:
        """Eigenvalues of ``𝒜11 - 𝒜12 R`` (the z1 dynamics of eq 29), 1/s."""
        ts = self.system
        return np.linalg.eigvals(ts.A11 - ts.A12 @ self.R).astype(complex)

    def surface_roots(self) -> np.ndarray:
        """Roots of ``K3,i s² + K1,i s + K2,i`` (eq 37), shape (m, 2), rad/s."""
        return np.array([surface_roots(self.K1[i], self.K2[i], self.K3[i]) for i in range(self.m)])

    def closed_loop_matrix(self) -> np.ndarray:
        """The linear closed loop for ``ρ = 0``, state ``[x, ∫φ, u]``, shape (n + 2m, n + 2m).

        ``ẋ = A x + B u``, ``d∫φ/dt = φ = [R, I] T x``,
        ``u̇ = -(K3 ℬ2)⁻¹ (C1 T1 x + C2 T2 x + C3 u)`` with ``T1``, ``T2`` the first ``n - m``
        and last ``m`` rows of ``T``.
        """
        n, m, r = self.n, self.m, self.r
        T1, T2 = self.T[:r], self.T[r:]
        Acl = np.zeros((n + 2 * m, n + 2 * m))
        Acl[:n, :n] = self.A
        Acl[:n, n + m :] = self.B
        Acl[n : n + m, :n] = self.R @ T1 + T2
        Acl[n + m :, :n] = -self.gain @ (self.C1 @ T1 + self.C2 @ T2)
        Acl[n + m :, n + m :] = -self.gain @ self.C3
        return Acl

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of :meth:`closed_loop_matrix`, sorted by real part, 1/s."""
        eig = np.linalg.eigvals(self.closed_loop_matrix()).astype(complex)
        return eig[np.lexsort((eig.imag, eig.real))]

    def linear_response(self, x0: object, t: object) -> np.ndarray:
        """``[x, ∫φ, u](t) = expm(A_cl t) [x0, 0, 0]``: the exact response for ``ρ = 0``, ξ = 0.

        Parameters
        ----------
        x0 : array_like, shape (n,)
            Initial plant state (``∫φ(0) = 0``, ``u(0) = 0`` as eq 14 requires).
        t : array_like, shape (k,)
            Times, s.

        Returns
        -------
        ndarray, shape (k, n + 2m)
        """
        x0 = _finite_matrix("x0", x0, 1)
        if x0.shape != (self.n,):
            raise ConfigError("x0", x0.tolist(), f"must have {self.n} entries")
        s0 = np.concatenate([x0, np.zeros(2 * self.m)])
        Acl = self.closed_loop_matrix()
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        return np.array([scipy.linalg.expm(Acl * tk) @ s0 for tk in ts])

    def chi_bound(self, E: object, w_bound: object) -> np.ndarray:
        """Per-input bound on ``|χ_i|``, ``χ = M4 T ξ``, for ``ξ = E w`` with ``|w_j| <= w̄_j``.

        The disturbance enters ``Φ̇`` only as ``χ = M4 ξ̄`` (see the module notes), so the
        reaching condition of eq 19-20 holds channel by channel when
        ``ρ_i >= α1 + Σ_j |(M4 T E)_ij| w̄_j``. For a matched disturbance (``E`` a column of
        ``B``'s direction) this is much smaller than eq 19's ``||M4|| δ3`` with
        ``δ3 = ||T|| δ1`` (eq 18), which ignores where ξ enters.

        Parameters
        ----------
        E : array_like, shape (n, q)
            Where each disturbance component enters ``ẋ``.
        w_bound : array_like, shape (q,)
            Bounds on ``|w_j|`` (any jumps allowed: no rate bound is needed).

        Returns
        -------
        ndarray, shape (m,)
            Bounds on ``|χ_i|``, surface units per second.
        """
        E = _finite_matrix("E", E, 2)
        if E.shape[0] != self.n:
            raise ConfigError("E", E.tolist(), f"must have {self.n} rows")
        wb = _diagonal("w_bound", w_bound, E.shape[1], positive=False)
        return np.abs(self.M4 @ self.T @ E) @ wb

    def law_terms(self, x: object, integral: object, u: object) -> tuple[np.ndarray, ...]:
        """``(u̇, Φ, φ, φ̇)`` of eq 14, 8 and 16 at one point (the compiled :func:`rc_law`).

        Parameters
        ----------
        x : array_like, shape (n,)
            Plant state (for the hexarotor: the error ``e``).
        integral : array_like, shape (m,)
            ``∫φ``.
        u : array_like, shape (m,)
            The dynamic control.
        """
        x = np.ascontiguousarray(x, dtype=float).reshape(self.n)
        integral = np.ascontiguousarray(integral, dtype=float).reshape(self.m)
        u = np.ascontiguousarray(u, dtype=float).reshape(self.m)
        du, Phi, phi, rate = (np.zeros(self.m) for _ in range(4))
        rc_law(
            *self._kernel_args(),
            x,
            integral,
            u,
            np.zeros(self.n),
            np.zeros(self.m),
            du,
            Phi,
            phi,
            rate,
        )
        return du, Phi, phi, rate

    def _kernel_args(self) -> tuple:
        ts = self.system
        return (
            np.ascontiguousarray(self.T),
            np.ascontiguousarray(self.R),
            np.ascontiguousarray(self.Q1),
            np.ascontiguousarray(self.Q2),
            np.ascontiguousarray(ts.B2),
            self.K1.copy(),
            self.K2.copy(),
            self.K3.copy(),
            self.rho.copy(),
            np.ascontiguousarray(self.C1),
            np.ascontiguousarray(self.C2),
            np.ascontiguousarray(self.C3),
            np.ascontiguousarray(self.gain),
            SWITCHING[self.switching],
            self.boundary_layer,
        )


# ---------------------------------------------------------------------------- the law


@njit(cache=True, error_model="numpy", _nrt=False)
def rc_law(
    T,
    R,
    Q1,
    Q2,
    B2,
    K1,
    K2,
    K3,
    rho,
    C1,
    C2,
    C3,
    G,
    sw_kind,
    eps,
    x,
    integral,
    u,
    z,
    work,
    du,
    Phi,
    phi,
    phi_rate,
):
    """Eq 8, 14 and 16 for a general RC: writes ``u̇``, Φ, φ and the nominal φ̇.

    ``z = T x`` (scratch ``z``, n), ``φ = z2 + R z1``, ``φ̇ = Q1 z1 + Q2 z2 + ℬ2 u``,
    ``Φ = K1 φ + K2 ∫φ + K3 φ̇``, ``u̇ = -G (C1 z1 + C2 z2 + C3 u + ρ sw(Φ))`` with
    ``G = (K3 ℬ2)⁻¹``; ``work`` is scratch of length m. No allocation.
    """
    n = x.size
    m = u.size
    r = n - m
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += T[i, j] * x[j]
        z[i] = acc
    for i in range(m):
        a = z[r + i]
        d = 0.0
        for j in range(r):
            a += R[i, j] * z[j]
            d += Q1[i, j] * z[j]
        for j in range(m):
            d += Q2[i, j] * z[r + j] + B2[i, j] * u[j]
        phi[i] = a
        phi_rate[i] = d
        Phi[i] = K1[i] * a + K2[i] * integral[i] + K3[i] * d
    for i in range(m):
        v = rho[i] * switch(sw_kind, Phi[i], eps)
        for j in range(r):
            v += C1[i, j] * z[j]
        for j in range(m):
            v += C2[i, j] * z[r + j] + C3[i, j] * u[j]
        work[i] = v
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += G[i, j] * work[j]
        du[i] = -acc
