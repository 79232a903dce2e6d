"""The robust controller RC for a general linear system, and a compiled simulator for it.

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
and ``m``; the hexarotor kernel's scalar law :func:`rotorsmc.controllers.controller_law` is
pinned to it by a test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numba import njit

from .controllers import LAWS, SWITCHING, RCSubsystem, RobustController, switch
from .design import (
    Q_matrices,
    TransformedSystem,
    split_system,
    surface_roots,
    transformation_matrix,
)
from .errors import ConfigError
from .integrator import BOGACKI_SHAMPINE, ButcherTableau
from .vehicle import Vehicle

DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])
"""``A`` of every hexarotor subsystem (the ``A_i`` after eq 46; docs/paper-notes.md, M3)."""


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


def _float_array(name: str, value: object) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be real numbers") from exc


def _finite_matrix(name: str, value: object, ndim: int) -> np.ndarray:
    arr = _float_array(name, value)
    if arr.ndim != ndim:
        raise ConfigError(name, value, f"must be {ndim}-dimensional, got ndim {arr.ndim}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    return arr


def _diagonal(name: str, value: object, m: int, *, positive: bool) -> np.ndarray:
    """A length-m diagonal from a scalar or a sequence."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, f"must be a number or {m} numbers") from exc
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ConfigError(name, value, f"must be a number or {m} numbers (one per input)")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    if positive and np.any(arr <= 0.0):
        raise ConfigError(name, value, "every entry must be > 0")
    if not positive and np.any(arr < 0.0):
        raise ConfigError(name, value, "every entry must be >= 0")
    return arr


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
            Transformation; default :func:`rotorsmc.design.transformation_matrix` (eq 6,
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


# ---------------------------------------------------------------------------- disturbances


@dataclass(frozen=True, eq=False)
class LinearDisturbance:
    """``ξ(t) = E w(t)`` with ``w_j(t) = c_j + a_j cos(ω_j t + p_j) + H[⌊t f⌋, j]``.

    A closed description (no callables) that the compiled simulator evaluates at every stage:
    constants, cosines and a zero-order-hold table (piecewise-constant values that jump every
    ``1/hold_frequency`` s, like the paper's random torques; they violate the rate bound of
    eq 5's Assumption 1).

    Parameters
    ----------
    E : array_like, shape (n, q)
        Input direction of each component, state units per second per unit of w.
    offset, amplitude, angular_frequency, phase : array_like, shape (q,)
        ``c``, ``a`` (units of w), ``ω`` (rad/s) and ``p`` (rad). Defaults 0.
    hold_values : array_like, shape (k, q), optional
        Held values (units of w), one row per hold interval; the last row is held past the end.
    hold_frequency : float
        Rows per second (Hz), > 0 when ``hold_values`` is given.
    """

    E: np.ndarray
    offset: np.ndarray | None = None
    amplitude: np.ndarray | None = None
    angular_frequency: np.ndarray | None = None
    phase: np.ndarray | None = None
    hold_values: np.ndarray | None = None
    hold_frequency: float = 0.0

    def __post_init__(self) -> None:
        E = _finite_matrix("E", self.E, 2)
        q = E.shape[1]
        object.__setattr__(self, "E", _frozen(E))
        for name in ("offset", "amplitude", "angular_frequency", "phase"):
            value = getattr(self, name)
            arr = np.zeros(q) if value is None else np.array(value, dtype=float)
            if arr.ndim == 0:
                arr = np.full(q, float(arr))
            if arr.shape != (q,) or not np.all(np.isfinite(arr)):
                raise ConfigError(name, value, f"must be {q} finite numbers (one per column of E)")
            object.__setattr__(self, name, _frozen(arr))
        if self.hold_values is None:
            object.__setattr__(self, "hold_values", _frozen(np.zeros((1, q))))
            object.__setattr__(self, "hold_frequency", 0.0)
        else:
            H = _finite_matrix("hold_values", self.hold_values, 2)
            if H.shape[1] != q or H.shape[0] < 1:
                raise ConfigError("hold_values", self.hold_values, f"must have shape (k >= 1, {q})")
            f = self.hold_frequency
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not f > 0.0:
                raise ConfigError("hold_frequency", f, "must be > 0 Hz with hold_values")
            object.__setattr__(self, "hold_values", _frozen(H))
            object.__setattr__(self, "hold_frequency", float(f))

    @classmethod
    def matched(cls, B: object, **components) -> LinearDisturbance:
        """A disturbance entering like the input: ``E = B`` (one component per input)."""
        B_arr = np.array(B, dtype=float)
        if B_arr.ndim == 1:
            B_arr = B_arr.reshape(-1, 1)
        return cls(E=B_arr, **components)

    @property
    def q(self) -> int:
        """Number of components of w."""
        return self.E.shape[1]

    def bound(self) -> np.ndarray:
        """``sup_t |w_j(t)|`` bound per component, ``|c| + |a| + max |H|``."""
        return np.abs(self.offset) + np.abs(self.amplitude) + np.max(np.abs(self.hold_values), 0)

    def evaluate(self, t: object) -> np.ndarray:
        """``ξ(t)``, shape (k, n), at times ``t`` in s (numpy; the kernel uses the same rule)."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        w = self.offset + self.amplitude * np.cos(np.outer(ts, self.angular_frequency) + self.phase)
        if self.hold_frequency > 0.0:
            k = np.clip(
                np.floor(ts * self.hold_frequency + 1e-9).astype(int),
                0,
                self.hold_values.shape[0] - 1,
            )
            w = w + self.hold_values[k]
        return w @ self.E.T

    def _kernel_args(self) -> tuple:
        par = np.ascontiguousarray(
            np.column_stack([self.offset, self.amplitude, self.angular_frequency, self.phase])
        )
        return (
            np.ascontiguousarray(self.E),
            par,
            np.ascontiguousarray(self.hold_values),
            self.hold_frequency,
        )


# ---------------------------------------------------------------------------- simulation


@dataclass(frozen=True, eq=False)
class LinearResponse:
    """A run of :func:`simulate_linear`, sampled at every step.

    Attributes
    ----------
    time : ndarray, shape (k,)
        s, ``t = j h``.
    x : ndarray, shape (k, n)
        Plant state.
    integral : ndarray, shape (k, m)
        ``∫φ``.
    u : ndarray, shape (k, m)
        The dynamic control (eq 14).
    Phi : ndarray, shape (k, m)
        Sliding surface Φ (eq 8, with the nominal φ̇).
    phi : ndarray, shape (k, m)
        Adjoint variable φ.
    phi_rate : ndarray, shape (k, m)
        Nominal ``φ̇ = Q1 z1 + Q2 z2 + ℬ2 u``.
    z : ndarray, shape (k, n)
        ``z = T x``.
    """

    time: np.ndarray
    x: np.ndarray
    integral: np.ndarray
    u: np.ndarray
    Phi: np.ndarray
    phi: np.ndarray
    phi_rate: np.ndarray
    z: np.ndarray

    @property
    def states(self) -> np.ndarray:
        """``[x, ∫φ, u]``, shape (k, n + 2m), the layout of :meth:`LinearRC.linear_response`."""
        return np.hstack([self.x, self.integral, self.u])


def simulate_linear(
    rc: LinearRC,
    x0: object,
    duration: float,
    step: float,
    disturbance: LinearDisturbance | None = None,
    *,
    tableau: ButcherTableau = BOGACKI_SHAMPINE,
) -> LinearResponse:
    """Integrate ``ẋ = A x + B u + ξ(t)`` under the RC with a fixed step (default BS3).

    Parameters
    ----------
    rc : LinearRC
        The controller (and the plant ``A``, ``B`` it was built for).
    x0 : array_like, shape (n,)
        Initial plant state; ``∫φ(0) = 0`` and ``u(0) = 0`` (eq 14).
    duration, step : float
        Simulated time and step, s; ``duration`` must be a whole number of steps
        (integer step index, ``t = j h``).
    disturbance : LinearDisturbance, optional
        ``ξ(t)``; ``None`` is no disturbance.
    tableau : ButcherTableau
        Explicit RK method; the switching function is evaluated at every stage.

    Returns
    -------
    LinearResponse
    """
    if not isinstance(rc, LinearRC):
        raise ConfigError("rc", type(rc).__name__, "must be a LinearRC")
    x0 = _finite_matrix("x0", x0, 1)
    if x0.shape != (rc.n,):
        raise ConfigError("x0", x0.tolist(), f"must have {rc.n} entries")
    for name, v in (("duration", duration), ("step", step)):
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not (math.isfinite(v) and v > 0)
        ):
            raise ConfigError(name, v, "must be a finite number of seconds > 0")
    n_steps = round(duration / step)
    if n_steps < 1 or abs(n_steps * step - duration) > 1e-9 * max(duration, 1.0):
        raise ConfigError("duration", duration, f"must be a whole number of steps of {step} s")
    if disturbance is None:
        disturbance = LinearDisturbance(E=np.zeros((rc.n, 1)))
    if not isinstance(disturbance, LinearDisturbance):
        raise ConfigError("disturbance", type(disturbance).__name__, "must be a LinearDisturbance")
    if disturbance.E.shape[0] != rc.n:
        raise ConfigError("disturbance.E", disturbance.E.shape, f"must have {rc.n} rows")
    ta, tb, tc = tableau.arrays()
    s0 = np.concatenate([x0, np.zeros(2 * rc.m)])
    log_s, log_law = run_linear(
        s0,
        float(step),
        n_steps,
        (ta, tb, tc),
        (np.ascontiguousarray(rc.A), np.ascontiguousarray(rc.B)),
        tuple(rc._kernel_args()),
        tuple(disturbance._kernel_args()),
    )
    n, m = rc.n, rc.m
    x = log_s[:, :n]
    return LinearResponse(
        time=np.arange(n_steps + 1) * float(step),
        x=x,
        integral=log_s[:, n : n + m],
        u=log_s[:, n + m :],
        Phi=log_law[:, :m],
        phi=log_law[:, m : 2 * m],
        phi_rate=log_law[:, 2 * m :],
        z=x @ rc.T.T,
    )


# ---------------------------------------------------------------------------- kernels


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


@njit(cache=True, error_model="numpy", _nrt=False)
def _disturbance(E, par, hold, hold_rate, t, w, xi):
    """``ξ(t) = E w(t)`` of :class:`LinearDisturbance` into ``xi`` (scratch ``w``)."""
    q = w.size
    k = 0
    if hold_rate > 0.0:
        k = int(math.floor(t * hold_rate + 1e-9))
        if k >= hold.shape[0]:
            k = hold.shape[0] - 1
        if k < 0:
            k = 0
    for j in range(q):
        v = par[j, 0] + par[j, 1] * math.cos(par[j, 2] * t + par[j, 3])
        if hold_rate > 0.0:
            v += hold[k, j]
        w[j] = v
    for i in range(xi.size):
        acc = 0.0
        for j in range(q):
            acc += E[i, j] * w[j]
        xi[i] = acc


@njit(cache=True, error_model="numpy", _nrt=False)
def _linear_rhs(t, s, plant, law, disturbance, ds, k, scratch):
    """Closed-loop derivative of ``s = [x, ∫φ, u]`` into ``ds[k]`` (and Φ, φ, φ̇ in scratch).

    ``plant = (A, B)``, ``law`` the :func:`rc_law` arguments, ``disturbance = (E, par, hold,
    hold_rate)``, ``scratch = (z, work, w, xi, du, Phi, phi, rate)``.
    """
    A, B = plant
    E, par, hold, hold_rate = disturbance
    sc_z, sc_work, sc_w, sc_xi, du, Phi, phi, rate = scratch
    n, m = B.shape[0], B.shape[1]
    T, R, Q1, Q2, B2, K1, K2, K3, rho, C1, C2, C3, G, sw_kind, eps = law
    rc_law(T, R, Q1, Q2, B2, K1, K2, K3, rho, C1, C2, C3, G, sw_kind, eps, s[:n], s[n : n + m],
           s[n + m :], sc_z, sc_work, du, Phi, phi, rate)  # fmt: skip
    _disturbance(E, par, hold, hold_rate, t, sc_w, sc_xi)
    for i in range(n):
        acc = sc_xi[i]
        for j in range(n):
            acc += A[i, j] * s[j]
        for j in range(m):
            acc += B[i, j] * s[n + m + j]
        ds[k, i] = acc
    for i in range(m):
        ds[k, n + i] = phi[i]
        ds[k, n + m + i] = du[i]


@njit(cache=True)
def run_linear(s0, h, n_steps, tableau, plant, law, disturbance):
    """Fixed-step explicit RK of the linear closed loop; logs ``s`` and ``(Φ, φ, φ̇)`` each step.

    ``tableau = (a, b, c)``; the other tuples as in :func:`_linear_rhs`. Integer step index
    ``t = j h``; returns ``(log_s (n_steps + 1, n + 2m), log_law (n_steps + 1, 3m))``.
    """
    ta, tb, tc = tableau
    B = plant[1]
    m = B.shape[1]
    n = B.shape[0]
    ns = tb.size
    N = n + 2 * m
    q = disturbance[0].shape[1]
    log_s = np.zeros((n_steps + 1, N))
    log_law = np.zeros((n_steps + 1, 3 * m))
    kst = np.zeros((ns, N))
    s = s0.copy()
    y = np.zeros(N)
    scratch = (np.zeros(n), np.zeros(m), np.zeros(q), np.zeros(n), np.zeros(m), np.zeros(m),
               np.zeros(m), np.zeros(m))  # fmt: skip
    Phi, phi, rate = scratch[5], scratch[6], scratch[7]
    for j in range(n_steps + 1):
        t = j * h
        # One call site: stage 0 is the logged sample at t_j.
        for st in range(ns):
            for i in range(N):
                v = s[i]
                for qq in range(st):
                    v += h * ta[st, qq] * kst[qq, i]
                y[i] = v
            _linear_rhs(t + tc[st] * h, y, plant, law, disturbance, kst, st, scratch)
            if st == 0:
                for i in range(N):
                    log_s[j, i] = s[i]
                for i in range(m):
                    log_law[j, i] = Phi[i]
                    log_law[j, m + i] = phi[i]
                    log_law[j, 2 * m + i] = rate[i]
                if j == n_steps:
                    break
        if j == n_steps:
            break
        for i in range(N):
            v = 0.0
            for st in range(ns):
                v += tb[st] * kst[st, i]
            s[i] = s[i] + h * v
    return log_s, log_law
