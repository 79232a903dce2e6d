"""Control allocation for one rotor geometry: :class:`Allocator` and its :class:`Priority`.

:class:`Allocator` precomputes, once per geometry (and per failure it is told of), the matrices
and vertex tables that the compiled allocator :func:`rotorsmc.compiled.rotors.allocate` reads
(``kernel_args``), and wraps it for use from Python (:meth:`Allocator.allocate`). The geometry,
presets and effectiveness matrices are :mod:`rotorsmc.rotors.geometry`.

Allocation and desaturation
---------------------------
The compiled :func:`~rotorsmc.compiled.rotors.allocate` returns the minimum-norm thrusts ``f``
with ``B f = w`` and ``f_min <= f_i <= f_max_i`` whenever such thrusts exist: first the
pseudo-inverse solution ``B⁺ w``; if that leaves the limits, the exact feasibility test below
and a primal active-set step in the null space of ``B``. The command is then reproduced exactly
(not saturated). If no thrusts within the limits produce ``w`` (the command is *unreachable*),
the allocator is saturated and gives up axes in the order of its :class:`Priority`:

- ``Priority.THRUST`` (default): (1) scale the yaw torque down to the largest reachable
  fraction, keeping ``u_z, τφ, τθ`` exactly; (2) if that fails even with zero yaw, set yaw to 0
  and scale the roll/pitch torque vector down (same direction) to the largest reachable
  fraction, keeping ``u_z``; (3) if ``u_z`` alone is unreachable, the nearest reachable
  ``u_z`` with zero torques.
- ``Priority.ATTITUDE`` (PX4's choice: attitude keeps the vehicle upright, thrust costs only
  altitude): (1) as above; (2) zero yaw and the nearest reachable ``u_z`` keeping ``τφ, τθ``
  exactly; (3) the nearest reachable zero-torque ``u_z``, then the largest reachable fraction of
  the roll/pitch torque at that thrust.

"Largest reachable fraction" is exact, not a bisection: every reachable wrench is produced by a
vertex of ``{f : B f = w, f_min <= f <= f_max}``, a vertex is a choice of four basic rotors
(an invertible 4 x 4 block of ``B``) with every other rotor at a limit, and along a line
``w(s) = w_a + s w_b`` each vertex's basic thrusts are affine in ``s``. The allocator
enumerates them (``C(n, 4) 2^(n-4)``: 60 for six rotors) once per stage.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from ..compiled.layout import ALLOCATION_WORK_SIZE
from ..compiled.rotors import allocate
from ..errors import ConfigError
from .geometry import (
    RotorFailure,
    RotorGeometry,
    _readonly,
    effectiveness_matrix,
    failed_effectiveness_matrix,
)

__all__ = ["Allocator", "Priority"]


class Priority(IntEnum):
    """Desaturation order of the allocator; yaw is always given up first.

    ``THRUST``: yaw, then roll/pitch, then thrust. ``ATTITUDE``: yaw, then thrust, then
    roll/pitch (PX4's order).
    """

    THRUST = 0
    ATTITUDE = 1


# --------------------------------------------------------------------------------------------
# Python wrapper
# --------------------------------------------------------------------------------------------


def _vertex_tables(
    b: np.ndarray, f_min: float, f_max: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Partitions of the rotors into 4 basic + (n - 4) bounded ones, with the inverse blocks."""
    n = b.shape[1]
    partitions = []
    inverses = []
    for basis in itertools.combinations(range(n), 4):
        block = b[:, basis]
        if np.linalg.cond(block) > 1e10:
            continue
        partitions.append(list(basis) + [j for j in range(n) if j not in basis])
        inverses.append(np.linalg.inv(block))
    k = n - 4
    n_patterns = 1 << k
    parts = np.array(partitions, dtype=np.int64).reshape(len(partitions), n)
    inv = np.array(inverses, dtype=float).reshape(len(partitions), 4, 4)
    offsets = np.zeros((len(partitions), n_patterns, 4))
    for idx in range(len(partitions)):
        nonbasic = parts[idx, 4:]
        for mask in range(n_patterns):
            f_n = np.array([f_max[j] if (mask >> m) & 1 else f_min for m, j in enumerate(nonbasic)])
            offsets[idx, mask] = inv[idx] @ (b[:, nonbasic] @ f_n) if k else 0.0
    return parts, inv, offsets


@dataclass(frozen=True, eq=False)
class Allocator:
    """Control allocation for one geometry, with its matrices precomputed once.

    Parameters
    ----------
    geometry
        The rotor layout and limits.
    priority
        Desaturation order (:class:`Priority`); yaw is always given up first.
    informed_of
        A rotor failure the allocator has been told of: it allocates with that rotor's column
        scaled by the remaining fraction. ``None`` for the healthy matrix (also the right
        allocator after a failure it is not told of, and before any failure).

    Use :meth:`allocate` from Python; pass ``kernel_args`` to :func:`allocate` in compiled
    code: ``allocate(wrench, *alloc.kernel_args, out, work)``. The arrays are read-only.
    """

    geometry: RotorGeometry
    priority: Priority = Priority.THRUST
    informed_of: RotorFailure | None = None
    effectiveness: np.ndarray = field(init=False, repr=False)
    """The (4, n) matrix allocated against (scaled column if told of a failure)."""
    pseudo_inverse: np.ndarray = field(init=False, repr=False)
    partitions: np.ndarray = field(init=False, repr=False)
    basis_inv: np.ndarray = field(init=False, repr=False)
    vertex_offsets: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.geometry, RotorGeometry):
            raise ConfigError("geometry", self.geometry, "must be a RotorGeometry")
        try:
            priority = Priority(self.priority)
        except ValueError as exc:
            raise ConfigError(
                "priority", self.priority, f"must be one of {[p.name for p in Priority]}"
            ) from exc
        object.__setattr__(self, "priority", priority)
        if self.informed_of is None:
            b = effectiveness_matrix(self.geometry)
        else:
            if not isinstance(self.informed_of, RotorFailure):
                raise ConfigError("informed_of", self.informed_of, "must be a RotorFailure or None")
            if self.informed_of.rotor >= self.geometry.n_rotors:
                raise ConfigError(
                    "informed_of.rotor",
                    self.informed_of.rotor,
                    f"must be < the number of rotors ({self.geometry.n_rotors})",
                )
            b = failed_effectiveness_matrix(
                self.geometry, self.informed_of.rotor, self.informed_of.remaining_fraction
            )
        b = np.ascontiguousarray(b)
        parts, inv, offsets = _vertex_tables(
            b, self.geometry.min_thrust, self.geometry.max_thrust_array
        )
        for name, value in (
            ("effectiveness", b),
            ("pseudo_inverse", np.ascontiguousarray(np.linalg.pinv(b))),
            ("partitions", parts),
            ("basis_inv", inv),
            ("vertex_offsets", offsets),
        ):
            object.__setattr__(self, name, _readonly(value))

    @property
    def kernel_args(self) -> tuple:
        """``(B, B_pinv, f_min, f_max, partitions, basis_inv, vertex_offsets, priority)``."""
        return (
            self.effectiveness,
            self.pseudo_inverse,
            float(self.geometry.min_thrust),
            self.geometry.max_thrust_array,
            self.partitions,
            self.basis_inv,
            self.vertex_offsets,
            int(self.priority),
        )

    def allocate(self, wrench: object) -> tuple[np.ndarray, bool]:
        """Thrust commands (n,), N, for ``(u_z, τφ, τθ, τψ)``, and whether it saturated."""
        w = np.asarray(wrench, dtype=float)
        if w.shape != (4,) or not np.all(np.isfinite(w)):
            raise ConfigError("wrench", wrench, "must be 4 finite numbers (u_z, τφ, τθ, τψ)")
        out = np.empty(self.geometry.n_rotors)
        work = np.empty(ALLOCATION_WORK_SIZE)
        saturated = allocate(w, *self.kernel_args, out, work)
        return out, bool(saturated)
