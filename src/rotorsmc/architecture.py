"""The control architecture of Section V: thrust feedback linearisation and the x/y loops.

* Eq 41: ``u_z = m (g + ū_z) / (cos φ cos θ)`` turns altitude into ``z̈ = ū_z``.
* Eq 47-48: virtual PD loops ``ë_x = -k1 e_x - k2 ė_x``, ``ë_y = -k3 e_y - k4 ė_y`` give the
  attitude references θ_ref and φ_ref from ẍ_ref, ÿ_ref and the current ū_z.

The paper does not give ``k1..k4``. The defaults (k1 = k3 = 0.64 s⁻², k2 = k4 = 1.6 s⁻¹:
ωn = 0.8 rad/s, ζ = 1) keep the outer loop about three times slower than the slowest inner
attitude loop under the paper's PD gains (φ: ωn = sqrt(2.5 Izz/a1) = 2.25 rad/s), the usual
time-scale separation of cascaded multirotor control, and critically damped so that the
Table 2 segment changes cause no overshoot (docs/paper-notes.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .compiled.layout import (
    A_FILTER_TAU,
    A_INV_FILTER_TAU,
    A_K1,
    A_K2,
    A_K3,
    A_K4,
    A_MAX_TILT,
    A_MIN_THRUST,
    A_POS_BOUND,
    A_RATE_FILTERED,
    A_THRUST_FILTERED,
    N_ARCH_PARAMS,
)
from .errors import ConfigError

ANGLE_RATE_REFERENCES = ("filtered", "zero")
VIRTUAL_THRUSTS = ("filtered", "action")


@dataclass(frozen=True)
class OuterLoop:
    """Outer-loop and feedback-linearisation settings.

    Parameters
    ----------
    k1, k2
        x-loop gains of eq 47, s⁻² and s⁻¹.
    k3, k4
        y-loop gains of eq 48, s⁻² and s⁻¹.
    max_tilt_deg
        Clamp of |θ_ref| and |φ_ref|, degrees. The paper has none; 45° never binds in its study.
    min_thrust_accel
        Lower bound on ``g + ū_z`` used in eq 47-48, m/s², guarding the division.
    position_bound
        A run whose |x|, |y| or |z| exceeds this (m) is stopped as diverged.
    angle_rate_reference
        The rate of the virtual attitude references, which the paper does not give.
        ``"filtered"`` (default): a dirty derivative ``s/(τ s + 1)`` of θ_ref and φ_ref, so the
        angle errors ``e = [φ - φ_ref, φ̇ - φ̇_ref]`` satisfy ``ė1 = e2`` as the error models
        of ISMC (eq 55) and RC (eq 13-16) assume. ``"zero"``: ``φ̇_ref = 0``.
    filter_time_constant
        τ of the derivative filter and of the ū_z low-pass, s (default 0.02 s: 50 rad/s, an
        order of magnitude above the attitude loops).
    virtual_thrust
        The ū_z that eq 47-48 divide by. ``"filtered"`` (default): ū_z low-passed with τ, so a
        switching ū_z (ISMC's u1 = ±ρ G B) does not make the attitude references switch at
        the integration rate. ``"action"``: the instantaneous ū_z, as printed.
    """

    k1: float = 0.64
    k2: float = 1.6
    k3: float = 0.64
    k4: float = 1.6
    max_tilt_deg: float = 45.0
    min_thrust_accel: float = 0.5
    position_bound: float = 1000.0
    angle_rate_reference: str = "filtered"
    filter_time_constant: float = 0.02
    virtual_thrust: str = "filtered"

    def __post_init__(self) -> None:
        for f in (
            "k1",
            "k2",
            "k3",
            "k4",
            "max_tilt_deg",
            "min_thrust_accel",
            "position_bound",
            "filter_time_constant",
        ):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"architecture.{f}", v, "must be a finite number")
            if v <= 0:
                raise ConfigError(f"architecture.{f}", v, "must be > 0")
            object.__setattr__(self, f, float(v))
        if self.max_tilt_deg >= 90.0:
            raise ConfigError("architecture.max_tilt_deg", self.max_tilt_deg, "must be < 90")
        if self.angle_rate_reference not in ANGLE_RATE_REFERENCES:
            raise ConfigError(
                "architecture.angle_rate_reference",
                self.angle_rate_reference,
                f"must be one of {list(ANGLE_RATE_REFERENCES)}",
            )
        if self.virtual_thrust not in VIRTUAL_THRUSTS:
            raise ConfigError(
                "architecture.virtual_thrust",
                self.virtual_thrust,
                f"must be one of {list(VIRTUAL_THRUSTS)}",
            )

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_ARCH_PARAMS)
        p[A_K1], p[A_K2], p[A_K3], p[A_K4] = self.k1, self.k2, self.k3, self.k4
        p[A_MAX_TILT] = math.radians(self.max_tilt_deg)
        p[A_MIN_THRUST] = self.min_thrust_accel
        p[A_POS_BOUND] = self.position_bound
        p[A_RATE_FILTERED] = float(self.angle_rate_reference == "filtered")
        p[A_FILTER_TAU] = self.filter_time_constant
        p[A_INV_FILTER_TAU] = 1.0 / self.filter_time_constant
        p[A_THRUST_FILTERED] = float(self.virtual_thrust == "filtered")
        return p
