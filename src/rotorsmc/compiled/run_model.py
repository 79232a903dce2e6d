"""One run as the compiled kernel reads it: :class:`RunModel`, every offset of the run's own
arrays, and :func:`run_model`, the one function from a :class:`~rotorsmc.scenario.Scenario` to
a RunModel.

The parameter arrays inside a RunModel are laid out by :mod:`rotorsmc.compiled.layout` (the
offsets the parameter classes share with the compiled code); what is laid out here is the run
itself: the plug-in sizes, the kernel's workspace ``ws`` (``W_*``, and the per-stage time block
``T_*``), the run's counters between chunks (``O_*``) and the indices of the disturbance
channels, wrench and accelerations inside the workspace. A batch stacks a RunModel's fields
along a leading run axis (``batch._stack``, generic over :data:`MODEL_FIELDS`) and the kernel
takes each run back with :func:`model_at`.

The class lives here, outside the kernel's template modules, so that every kernel made for a
composition (:mod:`rotorsmc.kernel_variants`, copies of the template's functions) shares one
class: numba types a named tuple by its class, and a copy's own class would make a batch
compile the closed loop a second time (~15 s).

:func:`run_model` reads the parameter classes through their ``to_array`` methods; the few
package modules it needs besides are imported inside it, so this module's import closure (what
the kernel's cache key hashes) stays the compiled code.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..conventions import CHANNELS, N_CHANNELS, N_CONTROLLER, N_FILTER, N_SIGNALS, N_STATE
from .layout import MAX_STAGES, N_REF_OUT, SENSED_CHANNELS, W_ROTOR_SCRATCH


class RunModel(NamedTuple):
    """Everything the kernel reads about one run (arrays laid out by :mod:`.layout`).

    Kind codes select the branch of a dispatcher in the general kernel; a kernel made for one
    composition binds each role's function and ignores its code.
    """

    plant_kind: int  # layout.PAPER or layout.RIGID_BODY
    plant: np.ndarray  # the true vehicle (V_*)
    nominal: np.ndarray  # the vehicle the controllers know (eq 41, input gains)
    controller_kind: int  # layout.*_KIND
    controller: np.ndarray  # (4, N_CTRL_PARAMS): one row per subsystem
    outer_loop: np.ndarray  # architecture.OuterLoop.to_array() (A_*)
    reference_kind: int
    reference: np.ndarray
    disturbance_rows: np.ndarray  # (terms, N_TERM_COLS)
    disturbance_table: np.ndarray  # random draws and tabulated samples of the terms
    rotor: np.ndarray  # R_* parameters (rotor[R_ENABLED] == 0: the ideal wrench)
    rotor_B: np.ndarray  # (2, 4, n) effectiveness: healthy, and as the allocator is told
    rotor_B_pinv: np.ndarray
    rotor_f_max: np.ndarray
    rotor_partitions: np.ndarray
    rotor_basis_inv: np.ndarray
    rotor_vertex_offsets: np.ndarray
    plugin_sizes: np.ndarray  # int64 (N_PLUGIN_SIZES,): PLUGIN_* below
    plugin_terms: np.ndarray  # (rows, 3 + m): plug-in disturbance terms (slot, channel, gain, p)
    plugin_reference: np.ndarray  # (m,): a plug-in reference's parameters
    sensing: np.ndarray  # layout.SE_* / SC_*: the sensors and the estimator (all 0: ideal)
    sensing_draws: np.ndarray  # the sensors' random draws (rotorsmc.sensing.Sensing.compile)


MODEL_FIELDS = RunModel._fields

# ----------------------------------------------------------------------------- plug-in sizes
# RunModel.plugin_sizes: a plug-in's states and diagnostics per subsystem (subsystem laws; for
# a full-state law the totals), and their totals, which follow the built-in state and signals.
# PLUGIN_SAMPLE_STEPS: steps between a sampled plug-in's updates (0: continuous time).
# SENSED_SIGNALS: the measured and estimated plant states logged after them (0: ideal sensing).
# HOLD_STEPS: steps between a built-in digital controller's samples (0: continuous time).
(PLUGIN_STATES, PLUGIN_DIAGNOSTICS, PLUGIN_TOTAL_STATES, PLUGIN_TOTAL_DIAGNOSTICS,
 PLUGIN_SAMPLE_STEPS, SENSED_SIGNALS, HOLD_STEPS, N_PLUGIN_SIZES) = range(8)  # fmt: skip
NO_PLUGIN = np.zeros(N_PLUGIN_SIZES, dtype=np.int64)

# Which laws the closed loop runs (closed_loop.CONTROLLER_HOOK): the built-in ones, a plug-in's
# law per subsystem, or a plug-in's full-state law.
BUILTIN_LAWS, SUBSYSTEM_PLUGIN, FULL_STATE_PLUGIN = range(3)

# ----------------------------------------------------------------------------- workspace
W_E0 = 0  # initial errors, 2 per subsystem (ISMC)
W_INIT = 8  # 1 while the initial errors are being recorded (the start-up pass)
W_TIME = 9  # per stage: the reference (N_REF_OUT, R_* order) then the disturbances (N_CHANNELS)
T_REFERENCE = 0  # offsets inside one stage's time block
T_DISTURBANCE = N_REF_OUT
TIME_BLOCK = T_DISTURBANCE + N_CHANNELS
W_ACC = W_TIME + MAX_STAGES * TIME_BLOCK  # plant accelerations (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈)
W_DST = W_ACC + 6
W_DIAG = W_DST + 2
W_WRENCH = W_DIAG + 2  # applied (u_z, τφ, τθ, τψ) after the rotors
W_ROTOR = W_WRENCH + 4
W_ERROR = W_ROTOR + W_ROTOR_SCRATCH  # a plug-in law's error (e, ė) of one subsystem
W_ACTION = W_ERROR + 2  # a full-state plug-in's actions (ū_z, τφ, τθ, τψ)
W_SAMPLE = W_ACTION + 4  # 1 during a sample pass: a sampled plug-in updates its states
W_TORQUE = W_SAMPLE + 1  # the three attitude laws' torques (τφ, τθ, τψ)
W_MEASURED = W_TORQUE + 3  # the plant state as the sensors deliver it this step (sensing on)
W_ESTIMATE = W_MEASURED + SENSED_CHANNELS  # as the controllers read it (after the estimator)
W_ESTIMATE_TRIG = W_ESTIMATE + SENSED_CHANNELS  # sin, cos of the estimated φ, θ, ψ
W_HOLD = W_ESTIMATE_TRIG + 6  # 1 between a digital controller's samples
# What a digital controller's last sample computed: its actions (4), the virtual references
# and their rates (4), the rates of the controller and filter states (N_CONTROLLER +
# N_FILTER) and the sliding and adjoint variables (8).
W_HELD = W_HOLD + 1
H_ACTIONS, H_REFERENCES, H_RATES = 0, 4, 8
H_SURFACES = H_RATES + N_CONTROLLER + N_FILTER
N_HELD = H_SURFACES + 8
N_WORK = W_HELD + N_HELD

# Disturbance channels inside a time block (conventions.CHANNELS order).
(CH_ACCEL_X, CH_ACCEL_Y, CH_ACCEL_Z, CH_ACCEL_PHI, CH_ACCEL_THETA, CH_ACCEL_PSI,
 CH_UZ_BAR, CH_TAU_PHI, CH_TAU_THETA, CH_TAU_PSI) = range(N_CHANNELS)  # fmt: skip
# Wrench components (W_WRENCH + ...) and accelerations (W_ACC + ...).
U_THRUST, U_TAU_PHI, U_TAU_THETA, U_TAU_PSI = range(4)
ACC_X, ACC_Y, ACC_Z, ACC_PHI, ACC_THETA, ACC_PSI = range(6)

# ----------------------------------------------------------------------------- counters
# Counters of a run that advances in chunks (``out`` of runner.run_one, int64).
O_STATUS = 0  # STATUS_* (STATUS_COMPLETED while running)
O_STEP = 1  # the step k whose sample comes next (the last valid step once finished)
O_LOGGED = 2  # samples logged by the last call (the log buffers restart at 0 each call)
O_UNTIL_LOG = 3  # steps until the next logged sample
O_UNTIL_ANCHOR = 4  # steps until the carried phases are evaluated afresh
O_STARTED = 5  # 1 once the start-up pass has run
O_FINISHED = 6  # 1 once the run has ended (completed or diverged)
O_ENV_COUNT = 7  # samples in the current envelope interval
O_LOG_BASE = 8  # where this call's first logged sample goes in the log buffers (set by caller)
N_COUNTERS = 9


@njit(cache=True, inline="always")
def state_size(plugin_sizes):
    """Length of the closed-loop state: the built-in layout, then a plug-in's states."""
    return N_STATE + plugin_sizes[PLUGIN_TOTAL_STATES]


@njit(cache=True, inline="always")
def signal_size(plugin_sizes):
    """Length of the signal vector: the built-in signals, a plug-in's diagnostics, then the
    measured and estimated plant states (sensing on)."""
    return N_SIGNALS + plugin_sizes[PLUGIN_TOTAL_DIAGNOSTICS] + plugin_sizes[SENSED_SIGNALS]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def model_at(models, b):
    """Run ``b``'s RunModel from a RunModel of per-run arrays stacked along axis 0 (numba needs
    the fields written out; a test pins this list to :data:`MODEL_FIELDS`)."""
    return RunModel(
        models.plant_kind[b],
        models.plant[b],
        models.nominal[b],
        models.controller_kind[b],
        models.controller[b],
        models.outer_loop[b],
        models.reference_kind[b],
        models.reference[b],
        models.disturbance_rows[b],
        models.disturbance_table[b],
        models.rotor[b],
        models.rotor_B[b],
        models.rotor_B_pinv[b],
        models.rotor_f_max[b],
        models.rotor_partitions[b],
        models.rotor_basis_inv[b],
        models.rotor_vertex_offsets[b],
        models.plugin_sizes[b],
        models.plugin_terms[b],
        models.plugin_reference[b],
        models.sensing[b],
        models.sensing_draws[b],
    )


# ----------------------------------------------------------------------------- from a scenario


class Windows(NamedTuple):
    """The sliding draws of a run: the disturbances' (``DrawWindows``) and the sensors'
    (``sensing.SensorWindows``), each covered before a span of steps."""

    parts: tuple

    def cover(self, t_first: float, t_last: float) -> None:
        for part in self.parts:
            part.cover(t_first, t_last)


def run_model(scenario, seed=None, window_steps: int | None = None):
    """(RunModel, draw windows) of ``scenario``: its parameter arrays, its disturbances and
    sensor draws laid out for the whole run (``seed`` overrides the disturbance seed; with
    ``window_steps`` the random draws are windows that slide as the run advances,
    :class:`Windows`, else None) and its plug-ins' sizes and rows. The kernel that flies it is
    chosen elsewhere (``kernel_variants.kernel_for``)."""
    from ..plugins import ReferenceSignal
    from ..rotors.config import RotorArrays

    plant = scenario.plant_vehicle
    rows, table, windows = scenario.disturbances.compile_windowed(
        scenario.duration, scenario.step, seed, plant=plant, window_steps=window_steps
    )
    if scenario.rotors is not None:
        rotors = scenario.rotors.to_arrays(scenario.vehicle)
    else:
        rotors = RotorArrays.empty()
    reference = scenario.reference
    sensing, sensing_draws, sensor_windows = scenario.sensing.compile_windowed(
        scenario.duration, scenario.step, window_steps=window_steps
    )
    parts = tuple(w for w in (windows, sensor_windows) if w is not None)
    windows = Windows(parts) if parts else None
    sizes = plugin_sizes(scenario.controller, scenario.step)
    if not scenario.sensing.ideal:
        sizes[SENSED_SIGNALS] = 2 * SENSED_CHANNELS
    sizes[HOLD_STEPS] = scenario.controller.hold_steps(scenario.step)  # 0 for a plug-in
    model = RunModel(
        plant_kind=plant.kind,
        plant=np.array(plant.to_array()),
        nominal=np.array(scenario.vehicle.to_array()),
        controller_kind=scenario.controller.kind,
        controller=scenario.controller.to_array(scenario.vehicle),
        outer_loop=scenario.architecture.to_array(),
        reference_kind=reference.kind,
        reference=reference.to_array(),
        disturbance_rows=rows,
        disturbance_table=table,
        **rotors.model_fields(),
        plugin_sizes=sizes,
        plugin_terms=plugin_term_rows(scenario, plant),
        plugin_reference=(
            reference.parameters() if isinstance(reference, ReferenceSignal) else np.zeros(1)
        ),
        sensing=sensing,
        sensing_draws=sensing_draws,
    )
    return model, windows


def plugin_sizes(controller, step: float) -> np.ndarray:
    """RunModel.plugin_sizes of ``controller`` at integration step ``step`` s (zeros for the
    built-in laws)."""
    from ..plugins import is_plugin

    sizes = NO_PLUGIN.copy()
    if is_plugin(controller):
        sizes[PLUGIN_STATES] = int(controller.n_states)
        sizes[PLUGIN_DIAGNOSTICS] = len(controller.diagnostics)
        sizes[PLUGIN_TOTAL_STATES] = controller.state_count()
        sizes[PLUGIN_TOTAL_DIAGNOSTICS] = len(controller.diagnostic_names())
        sizes[PLUGIN_SAMPLE_STEPS] = controller.sample_steps(step)
    return sizes


def plugin_term_rows(scenario, plant) -> np.ndarray:
    """RunModel.plugin_terms: one row (slot, channel, gain, params...) per channel a plug-in
    disturbance term reaches (its unit converted by the true vehicle, like the built-in
    terms); slot is the signal class's index in the kernel's plug-in parts."""
    from ..disturbance import unit_gains
    from ..plugins import PluginTerm, plugin_parts

    terms = [t for t in scenario.disturbances.terms if isinstance(t, PluginTerm)]
    if not terms:
        return np.zeros((1, 4))
    slots = plugin_parts(scenario).terms
    rows = []
    for t in terms:
        params = t.signal.parameters()
        for channel, gain in unit_gains(t.channel, t.unit, plant):
            head = [slots.index(type(t.signal)), CHANNELS.index(channel)]
            rows.append(np.concatenate([head, [scenario.disturbances.scale * gain], params]))
    width = max(r.size for r in rows)
    out = np.zeros((len(rows), width))
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out
