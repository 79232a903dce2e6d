"""The compiled closed loop: one right-hand side and one fixed-step driver for single and batch.

Everything here is a module-level ``@njit(cache=True)`` function of flat arrays, so a new process
loads the machine code from numba's disk cache instead of recompiling. The plant, controller,
reference and disturbance are selected by integer kind codes inside the kernel (see
docs/performance.md for why this composition rather than first-class function arguments).

Closed-loop state (conventions): plant [0:12], controller states [12:20] (two per subsystem),
outer-loop filters [20:23], rotor thrusts [23:31] (motor dynamics, when enabled).

The model of one run travels as one named tuple, :class:`RunModel` (built by
``simulation.CompiledRun.model``); a batch passes a RunModel of arrays stacked along a leading
run axis. The workspace ``ws`` is one float array whose layout is named below (``W_*``, and
the per-stage time block ``T_*``): array views would cost reference counting in the hot loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .architecture import (
    A_INV_FILTER_TAU,
    A_POS_BOUND,
    A_RATE_FILTERED,
    A_THRUST_FILTERED,
    feedback_linearised_thrust,
    virtual_attitude_references,
)
from .controllers import controller_law
from .conventions import (
    CONTROLLER_OFFSET,
    F_PHI_REF,
    F_THETA_REF,
    F_UZ_BAR,
    N_CHANNELS,
    N_SIGNALS,
    N_STATE,
    ROTOR_OFFSET,
    S,
    Sig,
)
from .disturbance import (
    ANCHOR_STEPS,
    carried_slots,
    disturbance_eval,
    disturbance_eval_stages,
    stage_rotations,
)
from .integrator import MAX_STAGES
from .metrics import N_ACC, accumulate_sample, accumulate_weighted
from .reference import (
    R_AX,
    R_AY,
    R_AZ,
    R_DPSI,
    R_PSI,
    R_VX,
    R_VY,
    R_VZ,
    R_X,
    R_Y,
    R_Z,
    reference_eval,
    reference_eval_stages,
    stage_rotation,
)
from .results import (  # noqa: F401 - STATUS_NAMES and STATUS_REASONS: the kernel's codes
    STATUS_ATTITUDE,
    STATUS_COMPLETED,
    STATUS_NAMES,
    STATUS_NONFINITE,
    STATUS_POSITION,
    STATUS_REASONS,
)
from .rotor_kernel import W_ROTOR_SCRATCH, rotor_stage
from .trig import sincos
from .vehicle import V_G, V_MASS, plant_accel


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


MODEL_FIELDS = RunModel._fields

# Workspace layout.
W_E0 = 0  # initial errors, 2 per subsystem (ISMC)
W_INIT = 8  # 1 while the initial errors are being recorded
W_TIME = 9  # per stage: the reference (12, R_* order) then the disturbances (N_CHANNELS)
T_REFERENCE = 0  # offsets inside one stage's time block
T_DISTURBANCE = 12
TIME_BLOCK = T_DISTURBANCE + N_CHANNELS
W_ACC = W_TIME + MAX_STAGES * TIME_BLOCK  # plant accelerations (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈)
W_DST = W_ACC + 6
W_DIAG = W_DST + 2
W_WRENCH = W_DIAG + 2  # applied (u_z, τφ, τθ, τψ) after the rotors
W_ROTOR = W_WRENCH + 4
N_WORK = W_ROTOR + W_ROTOR_SCRATCH

# Disturbance channels inside a time block (conventions.CHANNELS order).
(CH_ACCEL_X, CH_ACCEL_Y, CH_ACCEL_Z, CH_ACCEL_PHI, CH_ACCEL_THETA, CH_ACCEL_PSI,
 CH_UZ_BAR, CH_TAU_PHI, CH_TAU_THETA, CH_TAU_PSI) = range(N_CHANNELS)  # fmt: skip
# Wrench components (W_WRENCH + ...) and accelerations (W_ACC + ...).
U_THRUST, U_TAU_PHI, U_TAU_THETA, U_TAU_PSI = range(4)
ACC_X, ACC_Y, ACC_Z, ACC_PHI, ACC_THETA, ACC_PSI = range(6)

HALF_PI = 0.5 * math.pi
SIG_SURF0 = int(Sig.SURF0)
SIG_ADJ0 = int(Sig.ADJ0)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _subsystem(kind, cp, i, e1, e2, x, ws, dx, row, sig):
    """Run controller ``i`` on error (e1, e2); store its state derivative and diagnostics."""
    if ws[W_INIT] != 0.0:
        ws[W_E0 + 2 * i] = e1
        ws[W_E0 + 2 * i + 1] = e2
    c = CONTROLLER_OFFSET + 2 * i
    u, d1, d2, surf, adj = controller_law(
        kind, cp, i, e1, e2, ws[W_E0 + 2 * i], ws[W_E0 + 2 * i + 1], x[c], x[c + 1]
    )
    dx[row, c] = d1
    dx[row, c + 1] = d2
    sig[SIG_SURF0 + i] = surf
    sig[SIG_ADJ0 + i] = adj
    return u


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def closed_loop_rhs(t, x, model, ws, toff, dx, row, sig):
    """dx/dt of the closed loop at time t (s) into ``dx[row]``; also writes the signals ``sig``.

    ``model`` is the run's tuple (module docstring): ``vp`` is the true vehicle (the plant),
    ``vm`` the nominal one the controllers use (eq 41, input gains). The reference and the
    disturbances at ``t`` are read from ``ws[toff:toff + TIME_BLOCK]`` (written for all the
    stages of a step at once by :func:`run_one`, or by :func:`_time_signals`). Scratch values
    live at fixed offsets of ``ws``: array views would cost reference counting here.
    """
    vm, ctrl_kind, cp, arch = (
        model.nominal,
        model.controller_kind,
        model.controller,
        model.outer_loop,
    )
    g = vm[V_G]
    phi, theta, psi = x[S.PHI], x[S.THETA], x[S.PSI]
    sphi, cphi = sincos(phi)
    sth, cth = sincos(theta)
    spsi, cpsi = sincos(psi)
    rf = toff + T_REFERENCE
    ds = toff + T_DISTURBANCE

    # Altitude first: ū_z feeds the virtual x/y loops (eq 47-48).
    uz_bar = _subsystem(
        ctrl_kind, cp, 0, x[S.Z] - ws[rf + R_Z], x[S.VZ] - ws[rf + R_VZ], x, ws, dx, row, sig
    )
    ex, evx = x[S.X] - ws[rf + R_X], x[S.VX] - ws[rf + R_VX]
    ey, evy = x[S.Y] - ws[rf + R_Y], x[S.VY] - ws[rf + R_VY]
    if ws[W_INIT] != 0.0:
        x[F_UZ_BAR] = uz_bar
    uz_virtual = x[F_UZ_BAR] if arch[A_THRUST_FILTERED] != 0.0 else uz_bar
    inv_tau = arch[A_INV_FILTER_TAU]
    dx[row, F_UZ_BAR] = (uz_bar - x[F_UZ_BAR]) * inv_tau
    phi_ref, theta_ref = virtual_attitude_references(
        arch,
        g,
        uz_virtual,
        ex,
        evx,
        ws[rf + R_AX],
        ey,
        evy,
        ws[rf + R_AY],
        cphi,
        sphi,
        cth,
        sth,
        cpsi,
        spsi,
    )
    # Dirty derivatives of the virtual references (their rates enter the angle errors).
    if ws[W_INIT] != 0.0:
        x[F_PHI_REF] = phi_ref
        x[F_THETA_REF] = theta_ref
    dphi_ref = (phi_ref - x[F_PHI_REF]) * inv_tau
    dtheta_ref = (theta_ref - x[F_THETA_REF]) * inv_tau
    dx[row, F_PHI_REF] = dphi_ref
    dx[row, F_THETA_REF] = dtheta_ref
    if arch[A_RATE_FILTERED] == 0.0:
        dphi_ref = 0.0
        dtheta_ref = 0.0
    tau_phi = _subsystem(ctrl_kind, cp, 1, phi - phi_ref, x[S.P] - dphi_ref, x, ws, dx, row, sig)
    tau_theta = _subsystem(
        ctrl_kind, cp, 2, theta - theta_ref, x[S.Q] - dtheta_ref, x, ws, dx, row, sig
    )
    tau_psi = _subsystem(
        ctrl_kind, cp, 3, psi - ws[rf + R_PSI], x[S.R] - ws[rf + R_DPSI], x, ws, dx, row, sig
    )

    # Disturbances on the control signals enter before the feedback linearisation.
    wr = W_WRENCH
    ws[wr + U_THRUST] = feedback_linearised_thrust(
        vm[V_MASS], g, uz_bar + ws[ds + CH_UZ_BAR], cphi, cth
    )
    ws[wr + U_TAU_PHI] = tau_phi + ws[ds + CH_TAU_PHI]
    ws[wr + U_TAU_THETA] = tau_theta + ws[ds + CH_TAU_THETA]
    ws[wr + U_TAU_PSI] = tau_psi + ws[ds + CH_TAU_PSI]
    sat = 0.0
    if model.rotor[0] != 0.0:
        sat = rotor_stage(
            t,
            x,
            model.rotor,
            model.rotor_B,
            model.rotor_B_pinv,
            model.rotor_f_max,
            model.rotor_partitions,
            model.rotor_basis_inv,
            model.rotor_vertex_offsets,
            ws,
            wr,
            W_ROTOR,
            dx,
            row,
            sig,
        )

    a = W_ACC
    plant_accel(
        model.plant_kind,
        model.plant,
        x,
        cphi,
        sphi,
        cth,
        sth,
        cpsi,
        spsi,
        ws[wr + U_THRUST],
        ws[wr + U_TAU_PHI],
        ws[wr + U_TAU_THETA],
        ws[wr + U_TAU_PSI],
        ws,
        a,
    )
    dx[row, S.X] = x[S.VX]
    dx[row, S.VX] = ws[a + ACC_X] + ws[ds + CH_ACCEL_X]
    dx[row, S.Y] = x[S.VY]
    dx[row, S.VY] = ws[a + ACC_Y] + ws[ds + CH_ACCEL_Y]
    dx[row, S.Z] = x[S.VZ]
    dx[row, S.VZ] = ws[a + ACC_Z] + ws[ds + CH_ACCEL_Z]
    dx[row, S.PHI] = x[S.P]
    dx[row, S.P] = ws[a + ACC_PHI] + ws[ds + CH_ACCEL_PHI]
    dx[row, S.THETA] = x[S.Q]
    dx[row, S.Q] = ws[a + ACC_THETA] + ws[ds + CH_ACCEL_THETA]
    dx[row, S.PSI] = x[S.R]
    dx[row, S.R] = ws[a + ACC_PSI] + ws[ds + CH_ACCEL_PSI]

    if row != 0:
        return  # only the first stage's signals are the step's sample
    sig[Sig.X_REF], sig[Sig.VX_REF] = ws[rf + R_X], ws[rf + R_VX]
    sig[Sig.Y_REF], sig[Sig.VY_REF] = ws[rf + R_Y], ws[rf + R_VY]
    sig[Sig.Z_REF], sig[Sig.VZ_REF] = ws[rf + R_Z], ws[rf + R_VZ]
    sig[Sig.PHI_REF], sig[Sig.P_REF] = phi_ref, dphi_ref
    sig[Sig.THETA_REF], sig[Sig.Q_REF] = theta_ref, dtheta_ref
    sig[Sig.PSI_REF], sig[Sig.R_REF] = ws[rf + R_PSI], ws[rf + R_DPSI]
    sig[Sig.AX_REF], sig[Sig.AY_REF], sig[Sig.AZ_REF] = ws[rf + R_AX], ws[rf + R_AY], ws[rf + R_AZ]
    sig[Sig.UZ_BAR] = uz_bar
    sig[Sig.TAU_PHI_CMD] = tau_phi
    sig[Sig.TAU_THETA_CMD] = tau_theta
    sig[Sig.TAU_PSI_CMD] = tau_psi
    for c in range(4):
        sig[Sig.UZ + c] = ws[wr + c]
    for c in range(N_CHANNELS):
        sig[Sig.DIST0 + c] = ws[ds + c]
    sig[Sig.SAT] = sat


# The same function, not inlined, for :func:`rhs_only` (scipy reference solutions, tests): it
# compiles only when they use it; runs go through the stepper's single inlined copy.
closed_loop_rhs_call = njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)(
    closed_loop_rhs.py_func
)


# The Runge-Kutta combinations, one loop per stage count (at most MAX_STAGES = 4): a loop
# over the stages inside the loop over the states, both of run-time length, cost ~60-100 ns
# of a ~390 ns step. The sums keep the plain loops' order; FMA contraction may round their
# last bit differently (the paper run's IAE moved by 2e-14).
@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _stage_state(s, x, hta, kst, y, nx):
    """``y = x + Σ_q<s hta[s, q] kst[q]``: the state at which stage ``s`` is evaluated."""
    if s == 0:
        for i in range(nx):
            y[i] = x[i]
    elif s == 1:
        a0 = hta[1, 0]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i]
    elif s == 2:
        a0, a1 = hta[2, 0], hta[2, 1]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i] + a1 * kst[1, i]
    else:
        a0, a1, a2 = hta[3, 0], hta[3, 1], hta[3, 2]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i] + a1 * kst[1, i] + a2 * kst[2, i]


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _step_state(ns, x, h, tb, kst, y, nx):
    """``y = x + h Σ_s tb[s] kst[s]``: the state after one step of ``ns`` stages."""
    b0 = tb[0]
    if ns == 1:
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i])
    elif ns == 2:
        b1 = tb[1]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i])
    elif ns == 3:
        b1, b2 = tb[1], tb[2]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i] + b2 * kst[2, i])
    else:
        b1, b2, b3 = tb[1], tb[2], tb[3]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i] + b2 * kst[2, i] + b3 * kst[3, i])


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _diverged(x, nx, pos_bound):
    # One finiteness test of the sum (a NaN or inf anywhere makes it non-finite; the position
    # bound below keeps finite states far from overflowing it). Four partial sums: one chain
    # of nx dependent additions was ~20 ns of a step.
    s0 = s1 = s2 = s3 = 0.0
    for i in range(0, nx - 3, 4):
        s0 += x[i]
        s1 += x[i + 1]
        s2 += x[i + 2]
        s3 += x[i + 3]
    for i in range(nx - nx % 4, nx):
        s0 += x[i]
    if not math.isfinite((s0 + s1) + (s2 + s3)):
        return STATUS_NONFINITE
    if abs(x[S.PHI]) >= HALF_PI or abs(x[S.THETA]) >= HALF_PI:
        return STATUS_ATTITUDE
    if abs(x[S.X]) > pos_bound or abs(x[S.Y]) > pos_bound or abs(x[S.Z]) > pos_bound:
        return STATUS_POSITION
    return STATUS_COMPLETED


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _sample(acc, k, t, x, sig, hp_alpha, n_rot, weight):
    """Metrics of the sample at step k (``weight`` is its trapezoid weight, s)."""
    accumulate_sample(acc, k, sig, Sig.UZ, Sig.UZ_BAR, hp_alpha, Sig.F0, n_rot)
    _integrands(acc, weight, t, x, sig)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _integrands(acc, weight, t, x, sig):
    """``weight`` (s) times the sample's integrands (errors, energies, saturation) into acc."""
    accumulate_weighted(
        acc,
        weight,
        t,
        x[S.X] - sig[Sig.X_REF],
        x[S.Y] - sig[Sig.Y_REF],
        x[S.Z] - sig[Sig.Z_REF],
        sig,
        Sig.UZ,
        Sig.UZ_BAR,
        sig[Sig.SAT],
    )


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def _log(logs, j, t, x, sig, env, count):
    """Logged sample ``j``: time, state, signals, and (``count`` > 0) the min, max and mean of
    every signal over the ``count`` samples since the previous logged one (this one
    included); with ``count`` = 0 (log_every = 1) the envelope is the sample and not stored."""
    log_t, log_x, log_sig, log_min, log_max, log_mean = logs
    log_t[j] = t
    for i in range(x.size):
        log_x[j, i] = x[i]
    for i in range(sig.size):
        log_sig[j, i] = sig[i]
    if count > 0:
        env_min, env_max, env_sum = env
        inv = 1.0 / count
        for i in range(sig.size):
            log_min[j, i] = env_min[i]
            log_max[j, i] = env_max[i]
            log_mean[j, i] = env_sum[i] * inv


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _envelope(env, sig, fresh):
    """Running min, max and sum of every signal between logged samples."""
    env_min, env_max, env_sum = env
    if fresh:
        for i in range(sig.size):
            v = sig[i]
            env_min[i] = v
            env_max[i] = v
            env_sum[i] = v
    else:
        for i in range(sig.size):
            v = sig[i]
            env_min[i] = min(env_min[i], v)
            env_max[i] = max(env_max[i], v)
            env_sum[i] += v


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def _time_signals(t, model, ws):
    """The reference and disturbances at one time ``t`` into the first time block of ``ws``."""
    reference_eval(model.reference_kind, model.reference, t, ws, W_TIME + T_REFERENCE)
    disturbance_eval(model.disturbance_rows, model.disturbance_table, t, ws, W_TIME + T_DISTURBANCE)


# Counters of a run that advances in chunks (``out`` of run_one, int64).
O_STATUS = 0  # STATUS_* (STATUS_COMPLETED while running)
O_STEP = 1  # the step k whose sample comes next (the last valid step once finished)
O_LOGGED = 2  # samples logged by the last call (the log buffers restart at 0 each call)
O_UNTIL_LOG = 3  # steps until the next logged sample
O_UNTIL_ANCHOR = 4  # steps until the carried phases are evaluated afresh
O_STARTED = 5  # 1 once the start-up pass has run
O_FINISHED = 6  # 1 once the run has ended (completed or diverged)
O_ENV_COUNT = 7  # samples in the current envelope interval
N_COUNTERS = 8


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def run_one(x0, h, n, k_stop, tableau, model, log_every, hp_alpha, logs, acc, out, scratch):
    """Integrate one closed loop for ``n`` fixed steps of ``h`` s with ``tableau = (a, b, c)``,
    in chunks: a call advances from step ``out[O_STEP]`` and returns before the sample of step
    ``k_stop`` (or at the end of the run), so the caller regains control between chunks.

    Metrics accumulate into ``acc`` (metrics.N_ACC) at every step; every ``log_every``-th
    sample (0: none) and the last one go to ``logs = (log_t, log_x, log_sig, log_min,
    log_max, log_mean)``, from index 0 in each call, with the min, max and mean of every
    signal since the previous logged sample. ``out`` holds the run's counters (``O_*``; all
    zero before the first call); ``scratch`` (:func:`make_scratch`) carries the state between
    calls. This function allocates nothing, so it runs without numba's reference counting.
    """
    ta, tb, tc = tableau
    kst, x, y, sig, stage_sig, ws, offsets, ref_trig, dist_trig, hta, phase, env = scratch
    ref_kind, rp = model.reference_kind, model.reference
    drows, dtable, rot, arch = (
        model.disturbance_rows,
        model.disturbance_table,
        model.rotor,
        model.outer_loop,
    )
    ns = tb.size
    for s in range(ns):
        offsets[s] = tc[s] * h
        for q in range(ns):
            hta[s, q] = h * ta[s, q]
    stage_rotation(ref_kind, rp, offsets, h, ref_trig)
    stage_rotations(drows, dtable, offsets, h, dist_trig)
    n_rot = int(rot[1]) if rot[0] != 0.0 else 0
    # Rotor states are integrated only when the rotor model is on.
    nx = N_STATE if n_rot > 0 else ROTOR_OFFSET
    pos_bound = arch[A_POS_BOUND]
    j = 0
    out[O_LOGGED] = 0
    if out[O_FINISHED] != 0:
        return
    if out[O_STARTED] == 0:
        for i in range(N_STATE):
            x[i] = x0[i]
        for i in range(N_WORK):
            ws[i] = 0.0
        for i in range(N_ACC):
            acc[i] = 0.0
        ws[W_INIT] = 1.0  # the start-up pass at k = 0 (below) clears it
        out[O_STEP] = 0
        out[O_UNTIL_LOG] = 0
        out[O_UNTIL_ANCHOR] = 0
        out[O_ENV_COUNT] = 0
        out[O_STARTED] = 1
    status = STATUS_COMPLETED
    k = out[O_STEP]
    until_log = out[O_UNTIL_LOG]  # steps until the next logged sample (not k % log_every)
    until_anchor = out[O_UNTIL_ANCHOR]  # steps until the carried phases are recomputed
    count = out[O_ENV_COUNT]
    finished = True
    while True:
        if k == k_stop and k < n:
            finished = False
            break
        t = k * h
        # The time-only signals of every stage of this step, sharing their trigonometry.
        anchor = until_anchor == 0
        until_anchor = ANCHOR_STEPS - 1 if anchor else until_anchor - 1
        reference_eval_stages(
            ref_kind, rp, t, offsets, ref_trig, phase[-1], anchor, ws, W_TIME + T_REFERENCE,
            TIME_BLOCK,
        )  # fmt: skip
        disturbance_eval_stages(
            drows, dtable, t, offsets, dist_trig, phase, anchor, ws, W_TIME + T_DISTURBANCE,
            TIME_BLOCK,
        )  # fmt: skip
        # One call site for the right-hand side (it is inlined): stage 0 is the sample at t_k.
        # At k = 0 a start-up pass (s = -1) comes first: with ws[W_INIT] set, the right-hand
        # side records the initial errors and sets the filter states (in y, then in x). Going
        # through this call site rather than a second compiled copy saves ~8 s of compile.
        for s in range(-1 if k == 0 else 0, ns):
            st = s if s > 0 else 0
            _stage_state(st, x, hta, kst, y, nx)
            closed_loop_rhs(
                t + offsets[st],
                y,
                model,
                ws,
                W_TIME + st * TIME_BLOCK,
                kst,
                st,
                sig if st == 0 else stage_sig,
            )
            if s < 0:
                for i in range(nx):
                    x[i] = y[i]  # x with what the start-up wrote (the filter states)
                ws[W_INIT] = 0.0
            elif s == 0:
                _sample(acc, k, t, x, sig, hp_alpha, n_rot, 0.5 * h if k == 0 else h)
                logged = False
                if log_every > 0:
                    if log_every > 1:
                        _envelope(env, sig, count == 0)
                    count += 1
                    if until_log == 0 or k == n:
                        _log(logs, j, t, x, sig, env, count if log_every > 1 else 0)
                        j += 1
                        count = 0
                        logged = True
                    if until_log == 0:
                        until_log = log_every
                    until_log -= 1
                if k == n:
                    break
        if k == n:
            break
        _step_state(ns, x, h, tb, kst, y, nx)
        status = _diverged(y, nx, pos_bound)
        if status != STATUS_COMPLETED:
            if log_every > 0 and not logged:
                _log(logs, j, t, x, sig, env, count if log_every > 1 else 0)
                j += 1
            break
        for i in range(nx):
            x[i] = y[i]
        k += 1
    out[O_STEP] = k
    out[O_LOGGED] = j
    out[O_UNTIL_LOG] = until_log
    out[O_UNTIL_ANCHOR] = until_anchor
    out[O_ENV_COUNT] = count
    if finished:
        # Trapezoid: the last sample carries half a step.
        _integrands(acc, -0.5 * h, k * h, x, sig)
        out[O_STATUS] = status
        out[O_FINISHED] = 1


@njit(cache=True)
def make_scratch(stages, rows):
    """What :func:`run_one` carries between calls: stage slopes, state, signals, workspace,
    stage offsets and rotations, carried phases, and the signal envelope (min, max, sum)."""
    # Carried phases: the disturbances' slots (disturbance.carried_slots), then the reference's.
    slots = carried_slots(rows)
    return (
        np.zeros((stages, N_STATE)),
        np.zeros(N_STATE),
        np.zeros(N_STATE),
        np.zeros(N_SIGNALS),
        np.zeros(N_SIGNALS),
        np.zeros(N_WORK),
        np.zeros(stages),
        np.zeros((stages + 1, 3)),
        np.zeros((slots, stages + 1, 2)),
        np.zeros((stages, stages)),
        np.zeros((slots + 1, 2)),
        (np.zeros(N_SIGNALS), np.zeros(N_SIGNALS), np.zeros(N_SIGNALS)),
    )


@njit(cache=True)
def run_single(x0, h, n, k_stop, tableau, model, log_every, hp_alpha, logs, acc, out, scratch):
    """One chunk of one run (serial entry point; the same :func:`run_one` as a batch)."""
    run_one(x0, h, n, k_stop, tableau, model, log_every, hp_alpha, logs, acc, out, scratch)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _model_at(models, b):
    """Run ``b``'s RunModel from a RunModel of per-run arrays stacked along axis 0."""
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
    )


@njit(cache=True, parallel=True)
def run_batch(x0, h, n, tableau, models, log_every, hp_alpha, logs, acc, out):
    """Many whole runs in parallel over the leading axis of every per-run array in ``models``
    (and of ``x0``, each log array, ``acc`` and ``out``)."""
    log_t, log_x, log_sig, log_min, log_max, log_mean = logs
    for b in prange(x0.shape[0]):
        model = _model_at(models, b)
        scratch = make_scratch(tableau[1].size, models.disturbance_rows[b])
        run_one(
            x0[b],
            h,
            n,
            n,
            tableau,
            model,
            log_every,
            hp_alpha,
            (log_t[b], log_x[b], log_sig[b], log_min[b], log_max[b], log_mean[b]),
            acc[b],
            out[b],
            scratch,
        )


@njit(cache=True)
def initialise(x0, model):
    """(x, ws): the initial closed-loop state with its filter states set, and the workspace
    holding the initial errors: :func:`run_one`'s own start-up, a run of zero steps."""
    tableau = (np.zeros((1, 1)), np.ones(1), np.zeros(1))  # one stage at t = 0
    scratch = make_scratch(1, model.disturbance_rows)
    logs = (
        np.zeros(1),
        np.zeros((1, N_STATE)),
        np.zeros((1, N_SIGNALS)),
        np.zeros((1, N_SIGNALS)),
        np.zeros((1, N_SIGNALS)),
        np.zeros((1, N_SIGNALS)),
    )
    acc, out = np.zeros(N_ACC), np.zeros(N_COUNTERS, dtype=np.int64)
    # Zero steps and no logging as int64 variables: integer literals would make numba compile
    # a second specialisation of run_one (~17 s) instead of reusing the one of the runs.
    zero = out[0]
    run_one(x0, 1.0, zero, zero, tableau, model, zero, 0.0, logs, acc, out, scratch)
    return scratch[1].copy(), scratch[5].copy()


@njit(cache=True)
def rhs_and_signals(t, x, model, ws):
    """(dx/dt, signals) as new arrays at time t (tests and scipy references; not the hot path).

    The reference and disturbances are evaluated directly at t (no carried phases)."""
    dx = np.zeros((1, N_STATE))
    sig = np.zeros(N_SIGNALS)
    w = ws.copy()
    _time_signals(t, model, w)
    closed_loop_rhs_call(t, x, model, w, W_TIME, dx, 0, sig)
    return dx[0], sig


@njit(cache=True)
def rhs_only(t, x, model, ws):
    """dx/dt as a new array (for scipy reference solutions and tests; not the hot path)."""
    return rhs_and_signals(t, x, model, ws)[0]
