"""A compiled fixed-step simulator of a linear plant under the general RC.

``ẋ = A x + B u + ξ(t)`` flown by a :class:`rotorsmc.linear.rc.LinearRC` (its compiled law
:func:`rotorsmc.linear.rc.rc_law`, evaluated at every stage), with a closed description of the
disturbance (:class:`LinearDisturbance`: constants, cosines and a zero-order-hold table) and a
Butcher tableau (default Bogacki-Shampine). ``u(0) = 0`` and ``∫φ(0) = 0`` (eq 14); the integer
step index gives ``t = j h``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..design._matrices import finite_array as _finite_matrix
from ..design._matrices import frozen_float as _frozen
from ..errors import ConfigError
from ..integrator import BOGACKI_SHAMPINE, ButcherTableau
from .rc import LinearRC, rc_law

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
