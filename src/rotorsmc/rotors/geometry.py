"""Rotor geometry: layouts, presets, effectiveness matrix, rotor failure.

Where the rotors sit, which way they spin and point, and the wrench their thrusts produce: the
matrices the allocator (:mod:`rotorsmc.rotors.allocation`) inverts.

Frames and signs (see :mod:`rotorsmc.conventions`)
----------------------------------------------------
Body frame x forward, y left, z up; rotor thrust ``f_i >= 0`` acts along the unit axis ``a_i``
(``+z_B`` for a flat rotor). Torques are right-handed: ``τφ`` about ``x_B``, ``τθ`` about
``y_B``, ``τψ`` about ``z_B``. Rotor ``i`` at ``r_i`` contributes the force ``f_i a_i`` and the
moment ::

    τ_i = r_i × (f_i a_i) - s_i k_m f_i a_i

where ``k_m`` (``drag_to_thrust``, m) is the ratio of the propeller's drag torque to its thrust
and ``s_i`` (``spins``) is the spin direction:

- ``s_i = +1``: the propeller turns **counter-clockwise seen from above** (angular velocity along
  ``+a_i``). The air drags it clockwise, the motor pushes it back counter-clockwise, and the
  reaction on the airframe is clockwise: ``-k_m f_i`` about ``z_B`` (a negative yaw torque).
- ``s_i = -1``: clockwise seen from above; the airframe receives ``+k_m f_i`` (positive yaw).

So speeding up the clockwise rotors yaws the vehicle counter-clockwise (positive ``τψ``).

Effectiveness matrix
--------------------
For a flat rotor at ``r_i = (l cos α_i, l sin α_i, 0)`` the column of the 4 x n matrix ``B``
that maps thrusts to ``(u_z, τφ, τθ, τψ)`` is ``(1, l sin α_i, -l cos α_i, -s_i k_m)``.
:func:`wrench_matrix` gives all six rows ``(Fx, Fy, Fz, τx, τy, τz)`` (tilted rotors produce
in-plane forces, which the paper's plant, eq 2, has no input for); :func:`effectiveness_matrix`
keeps rows ``Fz, τx, τy, τz``.

Presets, sized for the paper's vehicle (Table 1: m = 3.091 kg, Ixx = 0.5059, Iyy = 0.4119,
Izz = 0.7822 kg m^2)
-----------------------------------------------------------------------------------------
Rotors are numbered counter-clockwise seen from above, rotor 1 first; spins alternate with
rotor 1 clockwise, which is PX4's hexa-X and hexa-+ pattern written in our FLU frame.

- **hexa-X** (:func:`hexa_x`, the default): rotors at ``α = 30°, 90°, ..., 330°`` (no rotor on
  the x axis; rotor 1 front-left).
- **hexa-+** (:func:`hexa_plus`): rotors at ``α = 0°, 60°, ..., 300°`` (rotor 1 on the nose).
- **Arm length** ``l = 0.68 m`` (:data:`DEFAULT_ARM_LENGTH`). The paper gives no lengths, only
  inertias, so the arm is sized from them. The radius of gyration about z is
  ``sqrt(Izz / m) = 0.503 m``: the rotors, the outermost masses, must sit beyond it. A plausible
  mass budget for a 3.1 kg hexarotor with 15-18 inch propellers: six rotor pods (motor, propeller,
  ESC, mount) of 0.26 kg at ``l``, six 0.05 kg carbon arms (uniform rods, ``m l^2 / 3``) and a
  1.23 kg hub with battery and avionics (a disc of radius 0.12 m). Then
  ``Izz = (1.56 + 0.10) l^2 + 0.009 = 0.7822`` gives ``l = 0.68 m``. The same budget puts
  ``Ixx = Iyy ≈ 0.39`` in the rotor plane, below the paper's 0.506 and 0.412; the rest (and the
  paper's nonzero ``Ixz``, and ``Ixx + Iyy > Izz``, which no planar body can have) is mass
  below the rotor plane (battery, payload, landing gear). Adjacent rotors of a hexagon are ``l``
  apart, so propellers up to about 24 inches clear each other.
- **Thrust limit** ``f_max = 10 N`` per rotor (:data:`DEFAULT_MAX_THRUST`), ``f_min = 0``.
  Hover needs ``m g / 6 = 5.05 N`` per rotor, so the thrust-to-weight ratio is
  ``6 * 10 / 30.32 = 1.98``, the usual design margin of about 2 (hover at half thrust).
  At hover the hexa-X can then produce at most ``10.2 N m`` of roll, ``11.8 N m`` of pitch or
  ``0.47 N m`` of yaw torque (each alone, the others zero).
- **Drag-to-thrust ratio** ``k_m = 0.016 m`` (:data:`DEFAULT_DRAG_TO_THRUST`). For a propeller
  ``Q / T = (C_P / (2π C_T)) D``; static coefficients of ``C_T ≈ 0.1, C_P ≈ 0.04`` and
  ``D = 0.38-0.46 m`` give 0.015 to 0.03 m (an engineering estimate, not a measurement of the
  paper's vehicle). We take the low end, which is the conservative choice for yaw authority.
- **Motor time constant** ``τ_m = 0.04 s`` (:data:`DEFAULT_MOTOR_TIME_CONSTANT`; bandwidth
  25 rad/s, 4 Hz). The electromechanical time constant ``J R / K^2`` of a 170 KV, 0.1 Ω motor
  driving an 18 inch propeller (``J ≈ 6e-4 kg m^2``) is about 0.02 s; ESC update and command
  filtering add to it, so we double it (again an estimate: the paper gives no motor data).
  This is the "actuator bandwidth" of the paper's abstract. Thrust rate is unlimited by
  default (``max_thrust_rate = inf``).

Allocation and desaturation are :mod:`rotorsmc.rotors.allocation` (the compiled allocator, motor
lag and failure: :mod:`rotorsmc.compiled.rotors`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotorsmc.conventions import N_ROTORS_MAX
from rotorsmc.errors import ConfigError

__all__ = [
    "DEFAULT_ARM_LENGTH",
    "DEFAULT_DRAG_TO_THRUST",
    "DEFAULT_MAX_THRUST",
    "DEFAULT_MOTOR_TIME_CONSTANT",
    "HEXA_PLUS_ANGLES_DEG",
    "HEXA_SPINS",
    "HEXA_X_ANGLES_DEG",
    "N_ROTORS_MIN",
    "RotorFailure",
    "RotorGeometry",
    "effectiveness_matrix",
    "failed_effectiveness_matrix",
    "from_arms",
    "hexa_plus",
    "hexa_x",
    "wrench_matrix",
]

N_ROTORS_MIN = 4
"""Fewest rotors that can produce all four of (u_z, τφ, τθ, τψ)."""

DEFAULT_ARM_LENGTH = 0.68
"""Arm length of the presets, m (sized from the paper's Izz; see the module docstring)."""
DEFAULT_MAX_THRUST = 10.0
"""Per-rotor thrust limit of the presets, N (thrust-to-weight 1.98 for m = 3.091 kg)."""
DEFAULT_DRAG_TO_THRUST = 0.016
"""Propeller drag-torque-to-thrust ratio k_m of the presets, m."""
DEFAULT_MOTOR_TIME_CONSTANT = 0.04
"""First-order thrust lag of the presets, s (bandwidth 25 rad/s)."""

HEXA_X_ANGLES_DEG = (30.0, 90.0, 150.0, 210.0, 270.0, 330.0)
"""Arm azimuths of the hexa-X, deg, counter-clockwise from x_B seen from above."""
HEXA_PLUS_ANGLES_DEG = (0.0, 60.0, 120.0, 180.0, 240.0, 300.0)
"""Arm azimuths of the hexa-+, deg."""
HEXA_SPINS = (-1, 1, -1, 1, -1, 1)
"""Spin directions of both presets: rotor 1 clockwise (-1), then alternating."""

# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------


def _as_float_tuple_rows(value: object, name: str) -> tuple[tuple[float, float, float], ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be an (n, 3) array of numbers") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ConfigError(name, value, f"must have shape (n, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    return tuple(tuple(float(c) for c in row) for row in arr)


@dataclass(frozen=True, kw_only=True)
class RotorGeometry:
    """Rotor layout and actuator limits of a multirotor; immutable and hashable.

    Parameters
    ----------
    positions
        Rotor hub positions ``r_i`` in the body frame (x forward, y left, z up) relative to the
        centre of mass, shape (n, 3), m; ``4 <= n <= N_ROTORS_MAX``.
    axes
        Unit thrust axes ``a_i``, shape (n, 3); ``(0, 0, 1)`` for a flat rotor.
    spins
        ``+1`` for a rotor turning counter-clockwise seen from above (its reaction yaw torque is
        ``-k_m f``), ``-1`` for clockwise (``+k_m f``); shape (n,).
    drag_to_thrust
        Propeller drag torque per unit thrust ``k_m``, m; > 0.
    max_thrust
        Thrust limit ``f_max`` per rotor, N; a scalar or shape (n,); > ``min_thrust``.
    min_thrust
        Lower thrust limit ``f_min``, N (0: the rotor may stop; an idling ESC has > 0).
    motor_time_constant
        First-order thrust lag ``τ_m``, s; 0 means ideal motors (thrust = command).
    max_thrust_rate
        Limit on ``|ḟ|``, N/s; ``inf`` for none. Must be ``inf`` when ``τ_m = 0``.

    The effectiveness matrix must have rank 4 (all of ``u_z, τφ, τθ, τψ`` producible).
    Sequences are stored as tuples; the ``*_array`` properties give read-only arrays.
    """

    positions: tuple[tuple[float, float, float], ...]
    axes: tuple[tuple[float, float, float], ...]
    spins: tuple[int, ...]
    drag_to_thrust: float = DEFAULT_DRAG_TO_THRUST
    max_thrust: tuple[float, ...] | float = DEFAULT_MAX_THRUST
    min_thrust: float = 0.0
    motor_time_constant: float = DEFAULT_MOTOR_TIME_CONSTANT
    max_thrust_rate: float = math.inf

    def __post_init__(self) -> None:
        positions = _as_float_tuple_rows(self.positions, "positions")
        n = len(positions)
        if not N_ROTORS_MIN <= n <= N_ROTORS_MAX:
            raise ConfigError(
                "positions",
                self.positions,
                f"needs {N_ROTORS_MIN} to {N_ROTORS_MAX} rotors, got {n}",
            )
        axes = _as_float_tuple_rows(self.axes, "axes")
        if len(axes) != n:
            raise ConfigError(
                "axes", self.axes, f"must have one row per rotor ({n}), got {len(axes)}"
            )
        norms = np.linalg.norm(np.array(axes), axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-9):
            raise ConfigError(
                "axes", self.axes, f"rows must be unit vectors, norms {norms.tolist()}"
            )

        spins_arr = np.asarray(self.spins)
        if spins_arr.shape != (n,) or not np.all(np.isin(spins_arr, (-1, 1))):
            raise ConfigError("spins", self.spins, f"must be {n} values, each +1 (CCW) or -1 (CW)")
        spins = tuple(int(s) for s in spins_arr)

        k_m = _positive_finite(self.drag_to_thrust, "drag_to_thrust")

        f_min = float(self.min_thrust)
        if not (math.isfinite(f_min) and f_min >= 0.0):
            raise ConfigError("min_thrust", self.min_thrust, "must be finite and >= 0")
        f_max_arr = np.asarray(self.max_thrust, dtype=float)
        if f_max_arr.ndim == 0:
            f_max_arr = np.full(n, float(f_max_arr))
        if f_max_arr.shape != (n,):
            raise ConfigError("max_thrust", self.max_thrust, f"must be a scalar or {n} values")
        if not np.all(np.isfinite(f_max_arr)) or np.any(f_max_arr <= f_min):
            raise ConfigError(
                "max_thrust", self.max_thrust, f"must be finite and > min_thrust = {f_min}"
            )
        max_thrust = tuple(float(f) for f in f_max_arr)

        tau = float(self.motor_time_constant)
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ConfigError(
                "motor_time_constant", self.motor_time_constant, "must be finite and >= 0"
            )
        rate = float(self.max_thrust_rate)
        if not rate > 0.0:  # also rejects nan
            raise ConfigError("max_thrust_rate", self.max_thrust_rate, "must be > 0 (inf: none)")
        if tau == 0.0 and math.isfinite(rate):
            raise ConfigError(
                "max_thrust_rate",
                self.max_thrust_rate,
                "must be inf with ideal motors (motor_time_constant = 0)",
            )

        for name, value in (
            ("positions", positions),
            ("axes", axes),
            ("spins", spins),
            ("drag_to_thrust", k_m),
            ("max_thrust", max_thrust),
            ("min_thrust", f_min),
            ("motor_time_constant", tau),
            ("max_thrust_rate", rate),
        ):
            object.__setattr__(self, name, value)

        b = effectiveness_matrix(self)
        if np.linalg.matrix_rank(b[:3]) < 3:
            raise ConfigError(
                "positions", positions, "rotors cannot produce independent u_z, τφ and τθ"
            )
        if np.linalg.matrix_rank(b) < 4:
            raise ConfigError(
                "spins", spins, "yaw torque is not independent of u_z, τφ, τθ (mix CW and CCW)"
            )

    @property
    def n_rotors(self) -> int:
        """Number of rotors n."""
        return len(self.positions)

    @property
    def position_array(self) -> np.ndarray:
        """Rotor positions, (n, 3), m, read-only."""
        return _readonly(np.array(self.positions, dtype=float))

    @property
    def axis_array(self) -> np.ndarray:
        """Unit thrust axes, (n, 3), read-only."""
        return _readonly(np.array(self.axes, dtype=float))

    @property
    def spin_array(self) -> np.ndarray:
        """Spin directions, (n,), float ±1, read-only."""
        return _readonly(np.array(self.spins, dtype=float))

    @property
    def max_thrust_array(self) -> np.ndarray:
        """Per-rotor thrust limits f_max, (n,), N, read-only."""
        return _readonly(np.array(self.max_thrust, dtype=float))

    @property
    def has_motor_dynamics(self) -> bool:
        """True when thrust lags its command (``motor_time_constant > 0``)."""
        return self.motor_time_constant > 0.0


def _positive_finite(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a number") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(name, value, "must be finite and > 0")
    return v


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def from_arms(
    angles_deg: object,
    arm_length: object,
    spins: object,
    *,
    tilt_deg: object = 0.0,
    drag_to_thrust: float = DEFAULT_DRAG_TO_THRUST,
    max_thrust: object = DEFAULT_MAX_THRUST,
    min_thrust: float = 0.0,
    motor_time_constant: float = DEFAULT_MOTOR_TIME_CONSTANT,
    max_thrust_rate: float = math.inf,
) -> RotorGeometry:
    """Planar layout from arm azimuths: rotor i at ``(l_i cos α_i, l_i sin α_i, 0)``.

    Parameters
    ----------
    angles_deg
        Arm azimuths ``α_i``, deg, counter-clockwise from x_B seen from above; shape (n,).
    arm_length
        Distance from the centre of mass to each rotor hub, m; scalar or (n,); > 0.
    spins
        +1 counter-clockwise, -1 clockwise seen from above; shape (n,).
    tilt_deg
        Tilt of each thrust axis about its own arm (right-hand rule about the outward arm
        direction ``e_r``), deg; scalar or (n,). The axis is ``cos γ e_z + sin γ (e_r × e_z)``:
        a positive tilt leans it clockwise, seen from above.
    drag_to_thrust, max_thrust, min_thrust, motor_time_constant, max_thrust_rate
        As in :class:`RotorGeometry`.
    """
    alpha = np.deg2rad(np.atleast_1d(np.asarray(angles_deg, dtype=float)))
    if alpha.ndim != 1 or not np.all(np.isfinite(alpha)):
        raise ConfigError("angles_deg", angles_deg, "must be a finite 1-D sequence")
    n = alpha.size
    length = np.asarray(arm_length, dtype=float)
    if length.ndim == 0:
        length = np.full(n, float(length))
    if length.shape != (n,) or not np.all(np.isfinite(length)) or np.any(length <= 0.0):
        raise ConfigError("arm_length", arm_length, f"must be > 0, a scalar or {n} values")
    gamma = np.deg2rad(np.asarray(tilt_deg, dtype=float))
    if gamma.ndim == 0:
        gamma = np.full(n, float(gamma))
    if gamma.shape != (n,) or not np.all(np.isfinite(gamma)):
        raise ConfigError("tilt_deg", tilt_deg, f"must be finite, a scalar or {n} values")
    c, s = np.cos(alpha), np.sin(alpha)
    positions = np.column_stack((length * c, length * s, np.zeros(n)))
    # e_r × e_z = (sin α, -cos α, 0)
    axes = np.column_stack((np.sin(gamma) * s, -np.sin(gamma) * c, np.cos(gamma)))
    return RotorGeometry(
        positions=positions,
        axes=axes,
        spins=spins,
        drag_to_thrust=drag_to_thrust,
        max_thrust=max_thrust,
        min_thrust=min_thrust,
        motor_time_constant=motor_time_constant,
        max_thrust_rate=max_thrust_rate,
    )


def hexa_x(
    arm_length: float = DEFAULT_ARM_LENGTH,
    *,
    drag_to_thrust: float = DEFAULT_DRAG_TO_THRUST,
    max_thrust: object = DEFAULT_MAX_THRUST,
    min_thrust: float = 0.0,
    motor_time_constant: float = DEFAULT_MOTOR_TIME_CONSTANT,
    max_thrust_rate: float = math.inf,
) -> RotorGeometry:
    """Symmetric hexa-X sized for the paper's vehicle (the default rotor layout).

    Rotors at ``α = 30°, 90°, ..., 330°`` (:data:`HEXA_X_ANGLES_DEG`), spins
    :data:`HEXA_SPINS`. Defaults are justified in the module docstring.
    """
    return from_arms(
        HEXA_X_ANGLES_DEG,
        arm_length,
        HEXA_SPINS,
        drag_to_thrust=drag_to_thrust,
        max_thrust=max_thrust,
        min_thrust=min_thrust,
        motor_time_constant=motor_time_constant,
        max_thrust_rate=max_thrust_rate,
    )


def hexa_plus(
    arm_length: float = DEFAULT_ARM_LENGTH,
    *,
    drag_to_thrust: float = DEFAULT_DRAG_TO_THRUST,
    max_thrust: object = DEFAULT_MAX_THRUST,
    min_thrust: float = 0.0,
    motor_time_constant: float = DEFAULT_MOTOR_TIME_CONSTANT,
    max_thrust_rate: float = math.inf,
) -> RotorGeometry:
    """Symmetric hexa-+ : rotors at ``α = 0°, 60°, ..., 300°`` (rotor 1 on the nose)."""
    return from_arms(
        HEXA_PLUS_ANGLES_DEG,
        arm_length,
        HEXA_SPINS,
        drag_to_thrust=drag_to_thrust,
        max_thrust=max_thrust,
        min_thrust=min_thrust,
        motor_time_constant=motor_time_constant,
        max_thrust_rate=max_thrust_rate,
    )


def wrench_matrix(geometry: RotorGeometry) -> np.ndarray:
    """Full 6 x n map from rotor thrusts to the body wrench ``(Fx, Fy, Fz, τx, τy, τz)``.

    Column i is ``(a_i, r_i × a_i - s_i k_m a_i)``, in N and N m per N of thrust.
    """
    r = np.array(geometry.positions, dtype=float)
    a = np.array(geometry.axes, dtype=float)
    s = np.array(geometry.spins, dtype=float)
    moment = np.cross(r, a) - (s * geometry.drag_to_thrust)[:, None] * a
    return np.vstack((a.T, moment.T))


def effectiveness_matrix(geometry: RotorGeometry) -> np.ndarray:
    """The 4 x n effectiveness matrix ``B`` with ``(u_z, τφ, τθ, τψ) = B f``.

    Rows 3-6 of :func:`wrench_matrix`: body-z force and the three body moments. For a flat
    rotor at azimuth α the column is ``(1, l sin α, -l cos α, -s k_m)``.
    """
    return wrench_matrix(geometry)[2:]


def failed_effectiveness_matrix(
    geometry: RotorGeometry, rotor: int, remaining_fraction: float
) -> np.ndarray:
    """``B`` with rotor ``rotor``'s column (0-based) scaled by ``remaining_fraction``.

    This is what an allocator that has been told of the failure uses: its commands ``f`` then
    produce the wrench ``B diag(health) f`` the damaged vehicle really delivers.
    """
    n = geometry.n_rotors
    if isinstance(rotor, bool) or not isinstance(rotor, int | np.integer) or not 0 <= rotor < n:
        raise ConfigError("rotor", rotor, f"must be a rotor index 0..{n - 1}")
    fraction = float(remaining_fraction)
    if not 0.0 <= fraction <= 1.0:
        raise ConfigError("remaining_fraction", remaining_fraction, "must be in [0, 1]")
    b = effectiveness_matrix(geometry)
    b[:, int(rotor)] *= fraction
    return b


@dataclass(frozen=True)
class RotorFailure:
    """One rotor's thrust drops to a fraction of its (lagged) command from a given time.

    Parameters
    ----------
    rotor
        Index of the failed rotor, 0-based (rotor 1 of the docs is index 0).
    time
        Failure time, s; >= 0.
    remaining_fraction
        Thrust the rotor still produces, as a fraction of its motor state; in [0, 1).
    allocator_informed
        Whether the allocator is told (it then allocates with the scaled column from
        ``time`` on); otherwise it keeps allocating for the healthy vehicle.
    """

    rotor: int
    time: float
    remaining_fraction: float = 0.0
    allocator_informed: bool = False

    def __post_init__(self) -> None:
        if (
            isinstance(self.rotor, bool)
            or not isinstance(self.rotor, int | np.integer)
            or not 0 <= self.rotor < N_ROTORS_MAX
        ):
            raise ConfigError("rotor", self.rotor, f"must be an integer in 0..{N_ROTORS_MAX - 1}")
        t = float(self.time)
        if not (math.isfinite(t) and t >= 0.0):
            raise ConfigError("time", self.time, "must be finite and >= 0")
        fraction = float(self.remaining_fraction)
        if not 0.0 <= fraction < 1.0:
            raise ConfigError("remaining_fraction", self.remaining_fraction, "must be in [0, 1)")
        object.__setattr__(self, "rotor", int(self.rotor))
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "remaining_fraction", fraction)
        object.__setattr__(self, "allocator_informed", bool(self.allocator_informed))
