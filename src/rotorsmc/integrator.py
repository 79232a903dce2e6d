"""Fixed-step explicit Runge-Kutta methods, defined purely by their Butcher tableaux.

The tableau is data (a frozen, self-checking dataclass); the one stepping loop that uses it
lives in :mod:`rotorsmc.simulation`, so a new method is a new tableau, not new code.
The default is Bogacki-Shampine, the third-order method of scipy's ``RK23`` and Simulink's
``ode3`` (the paper integrates with it at h = 0.001 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method: ``a`` (s x s, strictly lower), ``b`` (s,), ``c`` (s,).

    ``order`` is the classical order of accuracy, checked by the tests (global error ~ h^order).
    """

    name: str
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    order: int

    def __post_init__(self) -> None:
        a = np.asarray(self.a, dtype=float)
        s = len(self.b)
        if a.shape != (s, s) or len(self.c) != s:
            raise ConfigError(f"tableau {self.name}", a.shape, "a must be s x s with s = len(b)")
        if np.any(np.triu(a) != 0.0):
            raise ConfigError(f"tableau {self.name}", self.a, "must be explicit (a strictly lower)")
        if not np.allclose(a.sum(axis=1), self.c, atol=1e-14):
            raise ConfigError(f"tableau {self.name}", self.c, "c must equal the row sums of a")
        if abs(sum(self.b) - 1.0) > 1e-14:
            raise ConfigError(f"tableau {self.name}", self.b, "weights b must sum to 1")
        if s > 4:
            raise ConfigError(f"tableau {self.name}", s, "at most 4 stages (MAX_STAGES)")

    @property
    def stages(self) -> int:
        return len(self.b)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, c) as float arrays for the compiled stepper."""
        return (
            np.asarray(self.a, dtype=float),
            np.asarray(self.b, dtype=float),
            np.asarray(self.c, dtype=float),
        )


BOGACKI_SHAMPINE = ButcherTableau(
    name="bs3",
    a=((0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, 0.75, 0.0)),
    b=(2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0),
    c=(0.0, 0.5, 0.75),
    order=3,
)
"""Bogacki-Shampine 3(2), third-order solution only (its embedded error estimate, which
needs the FSAL fourth stage, is not used at a fixed step)."""

RK4 = ButcherTableau(
    name="rk4",
    a=((0.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0), (0.0, 0.5, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    c=(0.0, 0.5, 0.5, 1.0),
    order=4,
)
"""The classical fourth-order Runge-Kutta method."""

EULER = ButcherTableau(name="euler", a=((0.0,),), b=(1.0,), c=(0.0,), order=1)
"""Forward Euler."""

INTEGRATORS = {t.name: t for t in (BOGACKI_SHAMPINE, RK4, EULER)}
INTEGRATOR_ALIASES = {"bogacki_shampine": "bs3", "ode3": "bs3", "rk23": "bs3"}


def get_integrator(name: str) -> ButcherTableau:
    """The tableau called ``name``: ``bs3``, ``rk4``, ``euler`` (``ode3``, ``rk23`` alias bs3)."""
    key = INTEGRATOR_ALIASES.get(name, name)
    if key not in INTEGRATORS:
        raise ConfigError("simulation.integrator", name, f"must be one of {sorted(INTEGRATORS)}")
    return INTEGRATORS[key]
