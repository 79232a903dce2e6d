"""The sliding-surface filter of eq 36-37: PID-surface gains and their roots.

In the sliding phase ``φ(s) = s (K3 s² + K1 s + K2)⁻¹ Φ(s)`` (eq 36-37): the surface gains set
a second-order filter (natural frequency, damping). The paper's heuristic gains are eq 51.
Part of the RC design of Section IV (overview: :mod:`rotorsmc.design`).
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ._matrices import positive as _positive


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
