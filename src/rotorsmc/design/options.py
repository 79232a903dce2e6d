"""Options of the designed RC: every choice the paper leaves open, as one validated dataclass.

:class:`DesignOptions` is what a scenario file's ``[design]`` table holds and what
:func:`rotorsmc.design.pipeline.design_rc` takes; the reasons for each default are in the
docstring of :mod:`rotorsmc.design.pipeline` and in docs/paper-notes.md (C10, C11, C8). This
module depends on no scenario or simulation code, so :mod:`rotorsmc.scenario` can parse
``[design]`` with it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from ..controllers import LAWS, SWITCHING
from ..conventions import SUBSYSTEMS
from ..errors import ConfigError
from ..validation import number as _checked_number

__all__ = [
    "DEFAULT_ALPHA1_FRACTION",
    "DEFAULT_DAMPING",
    "DEFAULT_K3",
    "DEFAULT_NATURAL_FREQUENCY",
    "DEFAULT_POLE_BOUND",
    "DEFAULT_REACH_TIME_TARGET",
    "REACHING_BOUNDS",
    "DesignOptions",
]

DEFAULT_POLE_BOUND = MappingProxyType({"z": 2.0, "phi": 3.0, "theta": 3.0, "psi": 2.0})
"""Bound on the z1 pole of each subsystem, rad/s (the LMI places it there)."""

DEFAULT_NATURAL_FREQUENCY = MappingProxyType({"z": 6.0, "phi": 8.0, "theta": 8.0, "psi": 6.0})
"""Natural frequency of the surface filter ``K3 s² + K1 s + K2`` (eq 36-37), rad/s."""

DEFAULT_DAMPING = MappingProxyType({s: 0.9 for s in SUBSYSTEMS})
"""Damping ratio of the surface filter."""

DEFAULT_K3 = MappingProxyType({s: 1.0 for s in SUBSYSTEMS})
"""Leading surface gain (a gauge: Φ in units of φ̇), s."""

DEFAULT_REACH_TIME_TARGET = 0.5
"""Reach time (s) that α1 is chosen for, from the initial surface or a reference jump."""

DEFAULT_ALPHA1_FRACTION = 0.25
"""Smallest α1 as a fraction of the disturbance term χ̄ of the reaching condition."""

REACHING_BOUNDS = ("matched", "eq19")
"""How ρ is sized: the matched disturbance term of Φ̇, or eq 19-20's unstructured bound."""


def _number(name: str, value: object, *, positive: bool = True) -> float:
    return _checked_number(name, value, positive=positive, nonneg=not positive)


def _per_subsystem(name: str, value: object, default) -> MappingProxyType:
    """A per-subsystem option: one number for all, or a table overriding some subsystems."""
    out = dict(default) if default is not None else {}
    if isinstance(value, Mapping):
        for s, v in value.items():
            if s not in SUBSYSTEMS:
                raise ConfigError(f"{name}.{s}", v, f"unknown subsystem; valid: {list(SUBSYSTEMS)}")
            out[s] = _number(f"{name}.{s}", v)
    elif value is not None:
        v = _number(name, value)
        out = {s: v for s in SUBSYSTEMS}
    return MappingProxyType(out)


@dataclass(frozen=True)
class DesignOptions:
    """Choices of the designed RC (the reasons are in :mod:`rotorsmc.design.pipeline`).

    Per-subsystem options take one number (all subsystems) or a mapping with some of
    ``z, phi, theta, psi`` (the others keep their defaults).

    Parameters
    ----------
    pole_bound
        Bound on the z1 pole, rad/s (:data:`DEFAULT_POLE_BOUND`). The scenario's step bounds
        it (and the filter's roots): at most 0.6 of the integrator's stability radius over
        the step, 1507 rad/s at 1 ms with BS3 (:mod:`rotorsmc.design.pipeline`, "Design sanity").
    natural_frequency, damping
        Surface filter of eq 36-37: ωn in rad/s, ζ dimensionless.
    K3
        Leading surface gain, s (a gauge).
    alpha2
        Fix the decay rate α2 of eq 30 (1/s) instead of searching it; ``α2 >= 2·pole_bound``
        is infeasible.
    epsilon
        ε of eq 30 (a gauge for X; default the paper's 2.9e-5).
    alpha1
        Fix the reaching margin α1 per subsystem (surface units per second) instead of
        deriving it from ``reach_time_target``.
    reach_time_target
        Reach time that α1 is sized for, s.
    alpha1_fraction
        Lower bound of α1 as a fraction of χ̄.
    disturbance_margin
        Factor (>= 1 is conservative) on every scenario disturbance bound.
    reaching_bound
        ``"matched"`` (default): ``ρ = α1 + χ̄`` with ``χ̄ = |M4 T [0, 1]^T| d̄``, the bound of
        the disturbance term of ``Φ̇`` for a matched ξ (what the implemented law needs);
        ``"eq19"``: eq 19-20 as the paper states it, ``ρ = α1 + ||M4|| δ3 + ||M5|| δ4`` with
        ``δ3 = ||T|| d̄`` and ``δ4 = ||T|| δ2`` from the smooth terms
        (:func:`rotorsmc.design.sliding_bounds.reaching_rho`); far larger for z, where
        ``||T|| = 100``.
    law, switching, boundary_layer
        Of the resulting :class:`~rotorsmc.controllers.RobustController`.
    """

    pole_bound: Mapping[str, float] | float | None = None
    natural_frequency: Mapping[str, float] | float | None = None
    damping: Mapping[str, float] | float | None = None
    K3: Mapping[str, float] | float | None = None
    alpha2: float | None = None
    epsilon: float | None = None
    alpha1: Mapping[str, float] | float | None = None
    reach_time_target: float = DEFAULT_REACH_TIME_TARGET
    alpha1_fraction: float = DEFAULT_ALPHA1_FRACTION
    disturbance_margin: float = 1.0
    reaching_bound: str = "matched"
    law: str = "corrected"
    switching: str = "sign"
    boundary_layer: float = 0.01

    def __post_init__(self) -> None:
        defaults = {
            "pole_bound": DEFAULT_POLE_BOUND,
            "natural_frequency": DEFAULT_NATURAL_FREQUENCY,
            "damping": DEFAULT_DAMPING,
            "K3": DEFAULT_K3,
        }
        for f, default in defaults.items():
            object.__setattr__(self, f, _per_subsystem(f"design.{f}", getattr(self, f), default))
        if self.alpha1 is not None:
            a1 = _per_subsystem("design.alpha1", self.alpha1, None)
            object.__setattr__(self, "alpha1", a1)
        for f in ("alpha2", "epsilon"):
            if getattr(self, f) is not None:
                object.__setattr__(self, f, _number(f"design.{f}", getattr(self, f)))
        for f in ("reach_time_target", "disturbance_margin", "boundary_layer"):
            object.__setattr__(self, f, _number(f"design.{f}", getattr(self, f)))
        object.__setattr__(
            self,
            "alpha1_fraction",
            _number("design.alpha1_fraction", self.alpha1_fraction, positive=False),
        )
        if self.reaching_bound not in REACHING_BOUNDS:
            raise ConfigError(
                "design.reaching_bound",
                self.reaching_bound,
                f"must be one of {list(REACHING_BOUNDS)}",
            )
        if self.law not in LAWS:
            raise ConfigError("design.law", self.law, f"must be one of {list(LAWS)}")
        if self.switching not in SWITCHING:
            raise ConfigError(
                "design.switching", self.switching, f"must be one of {list(SWITCHING)}"
            )

    @classmethod
    def from_dict(cls, table: dict, *, section: str = "design") -> DesignOptions:
        """Options from a TOML table (e.g. a scenario's ``[design]``); unknown keys are errors."""
        if not isinstance(table, dict):
            raise ConfigError(section, table, "must be a table")
        names = [f.name for f in dataclasses.fields(cls)]
        for k in table:
            if k not in names:
                raise ConfigError(
                    f"{section}.{k}", table[k], f"unknown key; valid keys: {', '.join(names)}"
                )
        return cls(**table)

    def as_dict(self) -> dict:
        """Plain-dict form (for the report)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = dict(v) if isinstance(v, Mapping) else v
        return out
