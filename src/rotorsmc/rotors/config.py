"""Scenario-level rotor configuration: geometry, allocator priority, failure, and kernel arrays.

``[rotors]`` in a scenario file switches rotor-level realism on (beyond the paper; see
docs/paper-notes.md, "Beyond the paper"). It is off by default, so the paper's study applies
the wrench directly (ideal actuators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled.layout import (
    N_ROTOR_PARAMS,
    R_ENABLED,
    R_F_MIN,
    R_FAIL_TIME,
    R_FAILED,
    R_FRACTION,
    R_INFORMED,
    R_MAX_RATE,
    R_MOTOR,
    R_N,
    R_NB0,
    R_NB1,
    R_PRIORITY,
    R_TAU,
)
from ..errors import ConfigError
from ..validation import number as _num
from ..validation import respelled
from .allocation import Allocator, Priority
from .geometry import (
    DEFAULT_ARM_LENGTH,
    DEFAULT_DRAG_TO_THRUST,
    DEFAULT_MAX_THRUST,
    DEFAULT_MOTOR_TIME_CONSTANT,
    HEXA_SPINS,
    RotorFailure,
    RotorGeometry,
    from_arms,
    hexa_plus,
    hexa_x,
)

LAYOUTS = ("hexa_x", "hexa_plus", "custom")
PRIORITIES = {"thrust": Priority.THRUST, "attitude": Priority.ATTITUDE}


@dataclass(frozen=True)
class RotorConfig:
    """Rotors between the controller's wrench and the plant.

    Parameters
    ----------
    geometry
        Rotor layout, limits and motor lag (:class:`rotorsmc.rotors.geometry.RotorGeometry`).
    priority
        Desaturation order once the wrench is unreachable: ``"thrust"`` (keep u_z, give up
        yaw, then roll/pitch) or ``"attitude"`` (PX4's: give up yaw, then u_z).
    failure
        Optional :class:`rotorsmc.rotors.geometry.RotorFailure` (0-based rotor index).
    ideal
        True for the ideal-actuator path through the rotor machinery: the wrench is applied as
        commanded (used to show the new path leaves the paper's numbers unchanged).
    """

    geometry: RotorGeometry
    priority: str = "thrust"
    failure: RotorFailure | None = None
    ideal: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.geometry, RotorGeometry):
            raise ConfigError("rotors.geometry", self.geometry, "must be a RotorGeometry")
        if self.priority not in PRIORITIES:
            raise ConfigError(
                "rotors.priority", self.priority, f"must be one of {list(PRIORITIES)}"
            )
        if self.failure is not None:
            if not isinstance(self.failure, RotorFailure):
                raise ConfigError("rotors.failure", self.failure, "must be a RotorFailure")
            if self.failure.rotor >= self.geometry.n_rotors:
                raise ConfigError(
                    "rotors.failure.rotor",
                    self.failure.rotor + 1,
                    f"must be in 1..{self.geometry.n_rotors}",
                )

    def allocators(self) -> tuple[Allocator, Allocator]:
        """(healthy allocator, allocator used after a failure it is told of)."""
        pri = PRIORITIES[self.priority]
        healthy = Allocator(self.geometry, priority=pri)
        if self.failure is not None and self.failure.allocator_informed:
            return healthy, Allocator(self.geometry, priority=pri, informed_of=self.failure)
        return healthy, healthy

    def to_arrays(self, vehicle) -> RotorArrays:
        """Kernel arrays (exact sizes; a batch pads them)."""
        del vehicle  # the geometry carries everything; kept for a uniform interface
        a0, a1 = self.allocators()
        g = self.geometry
        n = g.n_rotors
        rot = np.zeros(N_ROTOR_PARAMS)
        rot[R_ENABLED] = 1.0
        rot[R_N] = n
        rot[R_TAU] = g.motor_time_constant
        rot[R_MAX_RATE] = g.max_thrust_rate if math.isfinite(g.max_thrust_rate) else 1e300
        rot[R_MOTOR] = float(g.has_motor_dynamics and not self.ideal)
        rot[R_FAILED] = -1.0
        if self.failure is not None:
            rot[R_FAILED] = self.failure.rotor
            rot[R_FAIL_TIME] = self.failure.time
            rot[R_FRACTION] = self.failure.remaining_fraction
            rot[R_INFORMED] = float(self.failure.allocator_informed)
        rot[R_PRIORITY] = int(PRIORITIES[self.priority])
        rot[R_F_MIN] = g.min_thrust
        if self.ideal:
            rot[R_ENABLED] = 2.0  # the rotor path, with the wrench passed through unchanged
        allocs = (a0, a1)
        nb = [a.partitions.shape[0] for a in allocs]
        rot[R_NB0], rot[R_NB1] = nb
        npat = allocs[0].vertex_offsets.shape[1]
        arrays = RotorArrays.empty(2, n, max(nb), npat)
        for k, a in enumerate(allocs):
            arrays.B[k, :, :n] = a.effectiveness
            arrays.B_pinv[k, :n, :] = a.pseudo_inverse
            arrays.f_max[k, :n] = g.max_thrust_array
            arrays.partitions[k, : nb[k], :n] = a.partitions
            arrays.basis_inv[k, : nb[k]] = a.basis_inv
            arrays.vertex_offsets[k, : nb[k], :npat] = a.vertex_offsets
        arrays.rot[:] = rot
        return arrays

    def initial_thrusts(self, vehicle, initial_state) -> np.ndarray:
        """Motor states at t = 0: the allocation of the hover wrench (m g, 0, 0, 0)."""
        thrusts, _ = self.allocators()[0].allocate(np.array([vehicle.hover_thrust, 0, 0, 0.0]))
        return thrusts


@dataclass
class RotorArrays:
    """The arrays one run hands to the rotor stage of the kernel (index 0: healthy allocator,
    1: the allocator told of a failure)."""

    rot: np.ndarray
    B: np.ndarray  # (2, 4, n)
    B_pinv: np.ndarray  # (2, n, 4)
    f_max: np.ndarray  # (2, n)
    partitions: np.ndarray  # (2, nb, n) int64
    basis_inv: np.ndarray  # (2, nb, 4, 4)
    vertex_offsets: np.ndarray  # (2, nb, patterns, 4)

    @classmethod
    def empty(cls, k: int = 2, n: int = 1, nb: int = 1, patterns: int = 1) -> RotorArrays:
        return cls(
            rot=np.zeros(N_ROTOR_PARAMS),
            B=np.zeros((k, 4, n)),
            B_pinv=np.zeros((k, n, 4)),
            f_max=np.zeros((k, n)),
            partitions=np.zeros((k, nb, n), dtype=np.int64),
            basis_inv=np.zeros((k, nb, 4, 4)),
            vertex_offsets=np.zeros((k, nb, patterns, 4)),
        )

    def as_tuple(self) -> tuple:
        """The arrays in the order of the rotor stage's arguments (and of RunModel's rotor
        fields, :meth:`model_fields`)."""
        return tuple(getattr(self, a) for a in MODEL_FIELDS.values())

    def model_fields(self) -> dict[str, np.ndarray]:
        """The arrays under their names in :class:`rotorsmc.compiled.run_model.RunModel`."""
        return {field: getattr(self, a) for field, a in MODEL_FIELDS.items()}


MODEL_FIELDS = {
    "rotor": "rot",
    "rotor_B": "B",
    "rotor_B_pinv": "B_pinv",
    "rotor_f_max": "f_max",
    "rotor_partitions": "partitions",
    "rotor_basis_inv": "basis_inv",
    "rotor_vertex_offsets": "vertex_offsets",
}
"""RunModel field -> RotorArrays attribute, in the rotor stage's argument order."""


_ROTOR_KEYS = (
    "enabled",
    "layout",
    "arm_length",
    "angles_deg",
    "spins",
    "tilt_deg",
    "max_thrust",
    "min_thrust",
    "drag_to_thrust",
    "motor_time_constant",
    "max_thrust_rate",
    "priority",
    "ideal",
    "failure",
)
_FAILURE_KEYS = ("rotor", "time", "remaining_fraction", "allocator_informed")
_GEOMETRY_FILE_KEYS = {"positions": "angles_deg", "axes": "tilt_deg"}
"""The file key a derived RotorGeometry field comes from (with layout = "custom")."""


def _in_file(exc: ConfigError, section: str, table: dict) -> ConfigError:
    """A RotorGeometry or RotorFailure error (which names the bare field, ``max_thrust``)
    named by its path in the file (``rotors.max_thrust``, ``rotors.failure.time``); a
    derived field is named by the key it comes from, with that key's value."""
    key = _GEOMETRY_FILE_KEYS.get(exc.field)
    if key is not None and key in table:
        return ConfigError(f"{section}.{key}", table[key], exc.reason)
    return respelled(exc, section)


def rotor_config_from_dict(table: dict) -> RotorConfig | None:
    """``[rotors]`` of a scenario file -> :class:`RotorConfig` (None when not enabled).

    ``failure.rotor`` is 1-based in files (rotor 1 = the first rotor of the layout).
    """
    if not isinstance(table, dict):
        raise ConfigError("rotors", table, "must be a table")
    for k in table:
        if k not in _ROTOR_KEYS:
            raise ConfigError(
                f"rotors.{k}", table[k], f"unknown key; valid keys: {', '.join(_ROTOR_KEYS)}"
            )
    enabled = table.get("enabled", True)
    if not isinstance(enabled, bool):
        raise ConfigError("rotors.enabled", enabled, "must be true or false")
    if not enabled:
        return None
    layout = table.get("layout", "hexa_x")
    if layout not in LAYOUTS:
        raise ConfigError("rotors.layout", layout, f"must be one of {list(LAYOUTS)}")
    kw = {
        "drag_to_thrust": _num(
            "rotors.drag_to_thrust", table.get("drag_to_thrust", DEFAULT_DRAG_TO_THRUST)
        ),
        "max_thrust": _num("rotors.max_thrust", table.get("max_thrust", DEFAULT_MAX_THRUST)),
        "min_thrust": _num("rotors.min_thrust", table.get("min_thrust", 0.0)),
        "motor_time_constant": _num(
            "rotors.motor_time_constant",
            table.get("motor_time_constant", DEFAULT_MOTOR_TIME_CONSTANT),
        ),
    }
    if "max_thrust_rate" in table:
        kw["max_thrust_rate"] = _num("rotors.max_thrust_rate", table["max_thrust_rate"])
    arm = _num("rotors.arm_length", table.get("arm_length", DEFAULT_ARM_LENGTH))
    try:
        if layout == "hexa_x":
            geometry = hexa_x(arm, **kw)
        elif layout == "hexa_plus":
            geometry = hexa_plus(arm, **kw)
        else:
            if "angles_deg" not in table:
                raise ConfigError("rotors.angles_deg", None, "is required for layout = 'custom'")
            spins = table.get("spins", list(HEXA_SPINS))
            geometry = from_arms(
                table["angles_deg"],
                arm,
                spins,
                tilt_deg=_num("rotors.tilt_deg", table.get("tilt_deg", 0.0)),
                **kw,
            )
    except ConfigError as exc:
        raise _in_file(exc, "rotors", table) from None
    failure = None
    if "failure" in table:
        f = table["failure"]
        if not isinstance(f, dict):
            raise ConfigError("rotors.failure", f, "must be a table")
        for k in f:
            if k not in _FAILURE_KEYS:
                raise ConfigError(
                    f"rotors.failure.{k}",
                    f[k],
                    f"unknown key; valid keys: {', '.join(_FAILURE_KEYS)}",
                )
        rotor = f.get("rotor")
        if (
            isinstance(rotor, bool)
            or not isinstance(rotor, int)
            or not 1 <= rotor <= geometry.n_rotors
        ):
            raise ConfigError(
                "rotors.failure.rotor", rotor, f"must be an integer in 1..{geometry.n_rotors}"
            )
        informed = f.get("allocator_informed", False)
        if not isinstance(informed, bool):
            raise ConfigError(
                "rotors.failure.allocator_informed", informed, "must be true or false"
            )
        try:
            failure = RotorFailure(
                rotor - 1,
                _num("rotors.failure.time", f.get("time", 0.0)),
                _num("rotors.failure.remaining_fraction", f.get("remaining_fraction", 0.0)),
                informed,
            )
        except ConfigError as exc:
            raise _in_file(exc, "rotors.failure", f) from None
    ideal = table.get("ideal", False)
    if not isinstance(ideal, bool):
        raise ConfigError("rotors.ideal", ideal, "must be true or false")
    return RotorConfig(
        geometry, priority=table.get("priority", "thrust"), failure=failure, ideal=ideal
    )


def realistic_rotors(failure: RotorFailure | None = None) -> RotorConfig:
    """The hexa-X preset with limits and motor lag (``study --actuators realistic``)."""
    return RotorConfig(hexa_x(), failure=failure)
