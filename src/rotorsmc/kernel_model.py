"""The model of one run as the compiled kernel reads it: one named tuple of flat arrays.

It lives in a module of its own so that the kernel and every kernel generated for a plug-in
(:mod:`rotorsmc.kernel_variants`, a copy of :mod:`rotorsmc.kernel`) share one class: numba
types a named tuple by its class, and a copy's own class would make a batch (whose runs'
models are built inside the kernel) compile the closed loop a second time, ~15 s.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class RunModel(NamedTuple):
    """Everything the kernel reads about one run (arrays laid out by the parameter classes).

    Kind codes select the branch of each compiled piece; the arrays are the parameters in the
    layouts of :mod:`rotorsmc.vehicle` (``V_*``), :mod:`rotorsmc.controllers`,
    :mod:`rotorsmc.architecture` (``A_*``), :mod:`rotorsmc.reference`,
    :mod:`rotorsmc.disturbance` (``D_*`` rows and their table) and
    :mod:`rotorsmc.rotor_config` (``R_*`` and the allocator's tables).
    """

    plant_kind: int  # vehicle.PAPER or vehicle.RIGID_BODY
    plant: np.ndarray  # the true vehicle
    nominal: np.ndarray  # the vehicle the controllers know (eq 41, input gains)
    controller_kind: int
    controller: np.ndarray  # (4, N_CTRL_PARAMS): one row per subsystem
    outer_loop: np.ndarray  # architecture.OuterLoop.to_array()
    reference_kind: int
    reference: np.ndarray
    disturbance_rows: np.ndarray  # (terms, N_TERM_COLS)
    disturbance_table: np.ndarray  # random draws of the terms
    rotor: np.ndarray  # rotor_config R_* parameters (rotor[R_ENABLED] == 0: ideal wrench)
    rotor_B: np.ndarray  # (2, 4, n) effectiveness: healthy, and as the allocator is told
    rotor_B_pinv: np.ndarray
    rotor_f_max: np.ndarray
    rotor_partitions: np.ndarray
    rotor_basis_inv: np.ndarray
    rotor_vertex_offsets: np.ndarray
    plugin_sizes: np.ndarray  # int64 (4,): PLUGIN_* sizes of a plug-in's states and diagnostics
    plugin_terms: np.ndarray  # (rows, 3 + m): plug-in disturbance terms (slot, channel, gain, p)
    plugin_reference: np.ndarray  # (m,): a plug-in reference's parameters


MODEL_FIELDS = RunModel._fields
