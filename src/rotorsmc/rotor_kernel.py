"""Compiled rotor stage of the closed loop: allocation, motor lag and failure (issue 7).

Rotor parameters ``rot`` (flat): [enabled, n_rotors, motor_time_constant, max_rate,
failed_rotor, failure_time, remaining_fraction, allocator_told]; ``rot_mats`` (3, 8, 8) holds
the effectiveness matrix B (4 x n), its pseudo-inverse (n x 4) and the pseudo-inverse the
allocator uses after a failure it is told of.
"""

from __future__ import annotations

from numba import njit

N_ROTOR_PARAMS = 16


@njit(cache=True, _nrt=False)
def rotor_stage(t, x, rot, rot_mats, ws, wr, dx, row, sig):
    """Placeholder until the rotor model is wired in: ideal actuators, no saturation."""
    return 0.0
