"""Dryden turbulence: the MIL-F-8785C forming filters, discretised exactly at the step.

The gust velocity along each axis is white noise through a forming filter whose output has the
Dryden power spectral density (MIL-F-8785C, section 3.7.2; the same filters as MIL-HDBK-1797):

* longitudinal: ``H_u(s) = σ_u sqrt(2 L_u / (π V)) / (1 + (L_u/V) s)``,
  ``Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²)``;
* lateral and vertical: ``H_v(s) = σ_v sqrt(L_v / (π V)) (1 + sqrt(3) (L_v/V) s) /
  (1 + (L_v/V) s)²``, ``Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω/V)²) / (1 + (L_v ω/V)²)²``;

``Φ`` one-sided in ω (rad/s), so that ``∫_0^∞ Φ dω = σ²``; ``V`` (m/s) is the speed at which
the frozen turbulence field is carried past the vehicle (the mean wind for a hovering
multirotor). Low-altitude intensities and scale lengths (h < 1000 ft, in feet in the standard,
converted here): ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``, ``σ_w = 0.1 W20``,
``σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4``, ``W20`` the wind speed at 20 ft (light
turbulence 15 kt, moderate 30 kt, severe 45 kt).

Each filter is written as a state-space system driven by a Wiener process of intensity π (the
white noise of unit spectral density that gives ``Φ = |H(jω)|²``) and discretised exactly at
the step ``h``: ``x_{k+1} = A_d x_k + w_k`` with ``A_d = e^{A h}`` and ``w_k ~ N(0, Q_d)``,
``Q_d = ∫_0^h e^{A s} B π Bᵀ e^{Aᵀ s} ds`` (Van Loan's method); the state starts from the
stationary distribution, so the gusts are stationary from t = 0. Sampled at h, the sequence has
the continuous PSD aliased at the sampling rate, which below a tenth of the Nyquist frequency is
the Dryden PSD to well under 1 % (tests/test_dryden.py checks it within 10 % per octave band).

This module holds the model and its sampler; a gust becomes a force by :func:`drag_force`
(linear drag on the gust velocity). It is the groundwork of a ``dryden`` disturbance term.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .compiled.filters import propagate
from .compiled.normals import standard_normal_into
from .errors import ConfigError
from .validation import number

FT = 0.3048
"""Metres per foot (the standard's formulas are in feet)."""
KNOT = 0.514444
"""Metres per second per knot."""
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
"""Wind speed at 20 ft of each low-altitude turbulence level of MIL-F-8785C (knots)."""
AXES = ("u", "v", "w")
"""Longitudinal, lateral and vertical gust components."""


def low_altitude(altitude: float, level: str = "light") -> tuple[tuple[float, ...], ...]:
    """``(intensities σ_u, σ_v, σ_w in m/s, scale lengths L_u, L_v, L_w in m)`` of MIL-F-8785C's
    low-altitude model at ``altitude`` (m; the standard's formulas hold from 10 ft to
    1000 ft, and the altitude is clipped to that range as the standard's users do)."""
    if level not in W20_KNOTS:
        raise ConfigError("dryden.level", level, f"must be one of {list(W20_KNOTS)}")
    h = min(max(float(altitude) / FT, 10.0), 1000.0)  # ft
    base = 0.177 + 0.000823 * h
    length_uv = h / base**1.2 * FT
    sigma_w = 0.1 * W20_KNOTS[level] * KNOT
    sigma_uv = sigma_w / base**0.4
    return (sigma_uv, sigma_uv, sigma_w), (length_uv, length_uv, h * FT)


@dataclass(frozen=True)
class DrydenTurbulence:
    """Dryden gusts along u, v, w (m/s).

    ``intensities`` σ (m/s) and ``scale_lengths`` L (m) per axis; ``speed`` V (m/s, > 0) the
    speed at which the turbulence is carried past the vehicle. :meth:`low_altitude` fills σ and
    L from the standard.
    """

    intensities: tuple[float, float, float]
    scale_lengths: tuple[float, float, float]
    speed: float

    def __post_init__(self) -> None:
        for name, rule in (
            ("intensities", {"nonneg": True}),
            ("scale_lengths", {"positive": True}),
        ):
            values = tuple(getattr(self, name))
            if len(values) != 3:
                raise ConfigError(f"dryden.{name}", values, "must be 3 numbers (u, v, w)")
            checked = tuple(number(f"dryden.{name}", v, **rule) for v in values)
            object.__setattr__(self, name, checked)
        object.__setattr__(self, "speed", number("dryden.speed", self.speed, positive=True))

    @classmethod
    def low_altitude(cls, altitude: float, speed: float, level: str = "light") -> DrydenTurbulence:
        """The standard's low-altitude σ and L at ``altitude`` (m), carried past at ``speed``."""
        sigma, length = low_altitude(altitude, level)
        return cls(sigma, length, speed)

    def psd(self, axis: str, omega: np.ndarray) -> np.ndarray:
        """The Dryden PSD ``Φ(ω)`` of ``axis`` ((m/s)² per rad/s, one-sided), ω in rad/s."""
        i = AXES.index(axis)
        sigma, length, v = self.intensities[i], self.scale_lengths[i], self.speed
        x = (length * np.asarray(omega, dtype=float) / v) ** 2
        if axis == "u":
            return sigma**2 * (2.0 * length / (math.pi * v)) / (1.0 + x)
        return sigma**2 * (length / (math.pi * v)) * (1.0 + 3.0 * x) / (1.0 + x) ** 2

    def filter(self, axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` of the forming filter of ``axis``: ``ẋ = A x + B ν``, gust ``C x``."""
        i = AXES.index(axis)
        sigma, length, v = self.intensities[i], self.scale_lengths[i], self.speed
        tau = length / v
        if axis == "u":
            gain = sigma * math.sqrt(2.0 * length / (math.pi * v))
            return np.array([[-1.0 / tau]]), np.array([[gain / tau]]), np.array([[1.0]])
        gain = sigma * math.sqrt(length / (math.pi * v))
        a = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
        c = (gain / tau**2) * np.array([[1.0, math.sqrt(3.0) * tau]])
        return a, np.array([[0.0], [1.0]]), c

    def discretised(self, axis: str, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_d, Q_d, C)``: the exact discretisation at ``step`` (s) of the forming filter
        driven by white noise of unit spectral density (Van Loan's method)."""
        from scipy.linalg import expm

        a, b, c = self.filter(axis)
        n = a.shape[0]
        q = math.pi * (b @ b.T)
        van_loan = np.zeros((2 * n, 2 * n))
        van_loan[:n, :n] = -a
        van_loan[:n, n:] = q
        van_loan[n:, n:] = a.T
        e = expm(van_loan * step)
        a_d = e[n:, n:].T
        q_d = a_d @ e[:n, n:]
        return a_d, 0.5 * (q_d + q_d.T), c

    def stationary_covariance(self, axis: str) -> np.ndarray:
        """The forming filter's stationary state covariance ``P``: ``A P + P Aᵀ + π B Bᵀ = 0``."""
        from scipy.linalg import solve_continuous_lyapunov

        a, b, _ = self.filter(axis)
        return solve_continuous_lyapunov(a, -math.pi * (b @ b.T))

    def sampler(self, step: float, rng: np.random.Generator) -> DrydenSampler:
        """The three filters discretised at ``step`` (s), started from their stationary
        distribution with draws of ``rng``: :meth:`DrydenSampler.draw` gives the gusts at
        t = 0, step, 2 step, ... in order, any number at a time."""
        a_d, chol, c, p = _stacked(self, number("dryden.step", step, positive=True))
        state = p @ rng.standard_normal(N_STATES)
        return DrydenSampler(a_d, chol, c, state, rng)

    def sample(self, n: int, step: float, rng: np.random.Generator) -> np.ndarray:
        """``n`` gust velocities (n, 3) in m/s at t = 0, step, ..., stationary from the start."""
        if int(n) < 1:
            raise ConfigError("dryden.samples", n, "must be >= 1")
        return self.sampler(step, rng).draw(int(n))


N_STATES = 5
"""States of the three forming filters together: u one, v two, w two."""
STATE_SLICES = ((0, 1), (1, 3), (3, 5))
"""Each axis's states in the stacked state vector."""
BLOCKS = np.array(STATE_SLICES, dtype=np.int64)


@dataclass
class DrydenSampler:
    """The forming filters of u, v, w stacked (block-diagonal ``a_d``, ``chol`` with
    ``chol cholᵀ = Q_d``, rows of ``c`` the gusts), their current ``state`` and the generator
    ``rng`` they draw from: one run's gusts, drawn in order.

    Each step takes :data:`N_STATES` standard normals from ``rng`` (the whole step's at once,
    in state order), so ``draw(n)`` then ``draw(m)`` gives the ``n + m`` gusts of one
    ``draw(n + m)`` bit for bit: a run's gusts can be drawn window by window.
    """

    a_d: np.ndarray
    chol: np.ndarray
    c: np.ndarray
    state: np.ndarray
    rng: np.random.Generator

    def draw(self, n: int) -> np.ndarray:
        """The next ``n`` gusts (n, 3) in m/s; the state advances by n steps."""
        return self.draw_axes(n).T

    def draw_axes(self, n: int, offset: np.ndarray | None = None) -> np.ndarray:
        """The next ``n`` gusts plus ``offset`` (3 values, m/s; default 0) as (3, n), one row
        per axis: the same numbers as :meth:`draw`, laid out as a term's table holds them."""
        out = np.empty((3, int(n)))
        if n > 0:
            # numpy's normals of rng (the same numbers), drawn by compiled code: ~2.7 x faster
            noise = standard_normal_into(self.rng, np.empty((int(n), N_STATES)))
            offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
            propagate(self.a_d, self.chol, self.c, BLOCKS, self.state, noise, offset, out)
        return out


@functools.lru_cache(maxsize=64)
def _stacked(model: DrydenTurbulence, step: float) -> tuple[np.ndarray, ...]:
    """``(A_d, chol, C, P_factor)`` of the three filters of ``model`` stacked at ``step`` s
    (block-diagonal; ``chol cholᵀ = Q_d``, ``P_factor P_factorᵀ = P``): a pure function of
    σ, L, V and h, computed once for the runs of a batch (read-only arrays)."""
    a_d, chol, p = (np.zeros((N_STATES, N_STATES)) for _ in range(3))
    c = np.zeros((3, N_STATES))
    for i, axis in enumerate(AXES):
        s = slice(*STATE_SLICES[i])
        a_i, q_i, c_i = model.discretised(axis, step)
        a_d[s, s], chol[s, s], c[i, s] = a_i, _cholesky(q_i), c_i[0]
        p[s, s] = _cholesky(model.stationary_covariance(axis))
    for m in (a_d, chol, c, p):
        m.flags.writeable = False
    return a_d, chol, c, p


def drag_force(gust: np.ndarray, drag_coefficient: float) -> np.ndarray:
    """The force (N) of gust velocities ``gust`` (m/s) on the vehicle: linear drag
    ``F = k_d v_gust`` with ``drag_coefficient`` k_d (N s/m), the gust seen by a vehicle at rest
    in the mean air (its own velocity's drag is the plant's, not the disturbance's)."""
    k_d = number("dryden.drag_coefficient", drag_coefficient, nonneg=True)
    return k_d * np.asarray(gust, dtype=float)


def _cholesky(cov: np.ndarray) -> np.ndarray:
    """A lower factor L with ``L Lᵀ = cov`` for a positive semi-definite ``cov`` (eigen
    decomposition: Q_d of a nearly deterministic step is singular to rounding)."""
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    return v * np.sqrt(np.clip(w, 0.0, None))
