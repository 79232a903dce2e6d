"""Conventions shared by every module: units, frames, state order, signal layout.

Units are SI throughout (m, s, kg, N, N m, rad). Angles are radians inside the library;
only user-facing edges use degrees, always with a ``_deg`` suffix.

Frames: the inertial frame is z-up, gravity is ``(0, 0, -GRAVITY)``. The body frame has z_B
along the total rotor thrust. Euler angles are Z-Y-X (yaw ψ, then pitch θ, then roll φ), so the
body-to-inertial rotation is ``R = Rz(ψ) Ry(θ) Rx(φ)`` and ``R e3 = (cφ sθ cψ + sφ sψ,
cφ sθ sψ - sφ cψ, cφ cθ)``, which is the thrust direction of eq 2.

Plant state order (the paper's eq 40-46; docs/paper-notes.md, M1)::

    x̄ = [x, ẋ, y, ẏ, z, ż, φ, φ̇, θ, θ̇, ψ, ψ̇]

The subsystems are the pairs z = (x̄5, x̄6), φ = (x̄7, x̄8), θ = (x̄9, x̄10), ψ = (x̄11, x̄12)
(1-based, as in the paper). Sign rule: tracking errors are ``e = measured - reference`` and
every control law in rotorsmc is written so that a positive gain opposes a positive error.

No module outside this one indexes the state with bare numbers.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

GRAVITY = 9.81
"""Gravitational acceleration, m/s^2 (the paper's Table 1 value)."""


class S(IntEnum):
    """Index of each plant state in the paper order (0-based)."""

    X = 0
    VX = 1
    Y = 2
    VY = 3
    Z = 4
    VZ = 5
    PHI = 6
    P = 7  # roll rate φ̇, rad/s
    THETA = 8
    Q = 9  # pitch rate θ̇, rad/s
    PSI = 10
    R = 11  # yaw rate ψ̇, rad/s


N_PLANT = 12
STATE_NAMES = (
    "x",
    "vx",
    "y",
    "vy",
    "z",
    "vz",
    "phi",
    "phi_dot",
    "theta",
    "theta_dot",
    "psi",
    "psi_dot",
)
STATE_UNITS = ("m", "m/s", "m", "m/s", "m", "m/s", "rad", "rad/s", "rad", "rad/s", "rad", "rad/s")

SUBSYSTEMS = ("z", "phi", "theta", "psi")
"""The four controlled double integrators, in the order of the input vector."""

SUBSYSTEM_POSITION = np.array([S.Z, S.PHI, S.THETA, S.PSI], dtype=np.int64)
"""State index of each subsystem's position-like coordinate; its rate is the next index."""

CONTROL_NAMES = ("uz_bar", "tau_phi", "tau_theta", "tau_psi")
CONTROL_UNITS = ("m/s^2", "N m", "N m", "N m")
INPUT_NAMES = ("uz", "tau_phi", "tau_theta", "tau_psi")
INPUT_UNITS = ("N", "N m", "N m", "N m")

# Disturbance channels: six acceleration rows of eq 2 (ξ) and four control-signal channels.
ACCEL_CHANNELS = ("x", "y", "z", "phi", "theta", "psi")
CONTROL_CHANNELS = ("uz_bar", "tau_phi", "tau_theta", "tau_psi")
CHANNELS = tuple(f"accel_{c}" for c in ACCEL_CHANNELS) + tuple(
    f"control_{c}" for c in CONTROL_CHANNELS
)
N_CHANNELS = len(CHANNELS)
ACCEL_ROW = np.array([S.VX, S.VY, S.VZ, S.P, S.Q, S.R], dtype=np.int64)
"""State row that each acceleration channel adds to."""

# Controller states: two per subsystem (ISMC uses the first, RC uses both: ∫φ and u).
N_CONTROLLER_PER_SUBSYSTEM = 2
N_CONTROLLER = N_CONTROLLER_PER_SUBSYSTEM * len(SUBSYSTEMS)
N_ROTORS_MAX = 8
"""Rotor-thrust states reserved in the closed-loop state (used when motor dynamics are on)."""

N_FILTER = 3
"""Outer-loop filter states: θ_ref and φ_ref dirty-derivative filters, low-passed ū_z."""

CONTROLLER_OFFSET = N_PLANT
FILTER_OFFSET = N_PLANT + N_CONTROLLER
F_THETA_REF, F_PHI_REF, F_UZ_BAR = FILTER_OFFSET, FILTER_OFFSET + 1, FILTER_OFFSET + 2
ROTOR_OFFSET = FILTER_OFFSET + N_FILTER
N_STATE = ROTOR_OFFSET + N_ROTORS_MAX
"""Length of the closed-loop state: plant, controller states, outer-loop filters, rotors."""


class Sig(IntEnum):
    """Layout of the per-sample output signal vector written by the closed-loop kernel."""

    X_REF = 0
    VX_REF = 1
    Y_REF = 2
    VY_REF = 3
    Z_REF = 4
    VZ_REF = 5
    PHI_REF = 6
    P_REF = 7
    THETA_REF = 8
    Q_REF = 9
    PSI_REF = 10
    R_REF = 11
    AX_REF = 12
    AY_REF = 13
    AZ_REF = 14
    UZ_BAR = 15
    TAU_PHI_CMD = 16
    TAU_THETA_CMD = 17
    TAU_PSI_CMD = 18
    UZ = 19
    TAU_PHI = 20
    TAU_THETA = 21
    TAU_PSI = 22
    DIST0 = 23  # N_CHANNELS disturbance values follow
    SURF0 = DIST0 + N_CHANNELS  # one sliding variable per subsystem (σ or Φ; 0 for PD)
    ADJ0 = SURF0 + 4  # adjoint variable φ per subsystem (RC), else 0
    SAT = ADJ0 + 4  # 1 when the allocator saturated at this sample
    F0 = SAT + 1  # N_ROTORS_MAX actual rotor thrusts (0 when rotors are off)
    N = F0 + N_ROTORS_MAX


REFERENCE_STATE_NAMES = tuple(f"{n}_ref" for n in STATE_NAMES)
SIGNAL_NAMES = (
    REFERENCE_STATE_NAMES
    + ("ax_ref", "ay_ref", "az_ref")
    + tuple(f"{c}_cmd" if c != "uz_bar" else c for c in CONTROL_NAMES)
    + INPUT_NAMES
    + tuple(f"dist_{c}" for c in CHANNELS)
    + tuple(f"surface_{s}" for s in SUBSYSTEMS)
    + tuple(f"adjoint_{s}" for s in SUBSYSTEMS)
    + ("saturated",)
    + tuple(f"rotor_thrust_{i + 1}" for i in range(N_ROTORS_MAX))
)


SENSED_SIGNAL_NAMES = tuple(f"{n}_measured" for n in STATE_NAMES) + tuple(
    f"{n}_estimated" for n in STATE_NAMES
)
"""The signals a run with sensing (rotorsmc.sensing) logs after the built-in ones and a
plug-in's diagnostics: each plant state as the sensors deliver it (after the latency), then as
the controllers read it (after the estimator)."""


def wrap_angle(angle: float) -> float:
    """Wrap an angle in rad to [-π, π)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


N_SIGNALS = int(Sig.N)
"""Length of the output signal vector (Sig)."""


ENVELOPE_SUFFIXES = ("_min", "_max", "_mean")
ENVELOPE_SIGNALS = (
    *range(Sig.UZ_BAR, Sig.TAU_PSI + 1),  # control actions and applied inputs
    *range(Sig.SURF0, Sig.SAT),  # sliding and adjoint variables
    *range(Sig.F0, Sig.N),  # rotor thrusts
)
"""Signals whose interval envelope a saved time series keeps (the ones that switch fast; in
memory a result keeps every signal's)."""


def controller_state_block(controller, log_x: np.ndarray) -> np.ndarray:
    """The controller's states in logged closed-loop states ``log_x`` (n, ...): the built-in
    block (two per subsystem), or a plug-in's own states after the built-in layout."""
    if hasattr(controller, "state_count"):
        return log_x[:, N_STATE : N_STATE + controller.state_count()]
    return log_x[:, CONTROLLER_OFFSET : CONTROLLER_OFFSET + N_CONTROLLER]


def plugin_widths(controller, sensed: bool = False) -> tuple[int, int]:
    """(closed-loop state length, signal vector length) of a run flown by ``controller``
    (``sensed``: with the sensing signals)."""
    extra = len(SENSED_SIGNAL_NAMES) if sensed else 0
    if hasattr(controller, "state_count"):
        n_diag = len(controller.diagnostic_names())
        return N_STATE + controller.state_count(), N_SIGNALS + n_diag + extra
    return N_STATE, N_SIGNALS + extra


def log_columns(
    time, states, controller_states, signals, envelope=None, controller=None, sensed=False
) -> dict[str, np.ndarray]:
    """The columns of a run's time series (one layout for results and streamed logs):
    ``time``, the plant states, ``controller_state_<subsystem>_<i>`` (a plug-in ``controller``:
    its state names), the signals (then a plug-in's diagnostics, by name) and, given
    ``envelope = (min, max, mean)``, ``<signal>_min``, ``<signal>_max``, ``<signal>_mean`` for
    the signals of :data:`ENVELOPE_SIGNALS` and a plug-in's diagnostics; ``sensed``: the
    sensing signals (:data:`SENSED_SIGNAL_NAMES`) follow."""
    cols = {"time": time}
    for i, n in enumerate(STATE_NAMES):
        cols[n] = states[:, i]
    plugin = hasattr(controller, "diagnostic_names")
    if plugin:
        for i, n in enumerate(controller.state_names()):
            cols[n] = controller_states[:, i]
    else:
        for i in range(N_CONTROLLER):
            cols[f"controller_state_{SUBSYSTEMS[i // 2]}_{i % 2}"] = controller_states[:, i]
    names = SIGNAL_NAMES + (tuple(controller.diagnostic_names()) if plugin else ())
    n_enveloped = len(names)
    names += SENSED_SIGNAL_NAMES if sensed else ()
    for i, n in enumerate(names):
        cols[n] = signals[:, i]
    if envelope is not None:
        enveloped = (*ENVELOPE_SIGNALS, *range(N_SIGNALS, n_enveloped))
        for suffix, values in zip(ENVELOPE_SUFFIXES, envelope, strict=True):
            for i in enveloped:
                cols[names[i] + suffix] = values[:, i]
    return cols
