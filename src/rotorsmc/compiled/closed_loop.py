"""The closed loop's right-hand side (Section V): the paper's cascade of subsystem laws, or a
plug-in's full-state law, then the feedback-linearised thrust, the rotor stage and the plant.

A *template* (:mod:`rotorsmc.kernel_variants`): every part is called through a module-level
name, its hook (``builtin_law``, ``plant_accelerations``, ``ROTORS``, the plug-in hooks below).
As imported, the hooks hold the general kernel's parts (every built-in kind, selected by the
run's kind codes, no plug-in); a kernel for one composition is these functions made again over
a copy of this module's globals with each hook bound to the run's part, so numba inlines the
one law the run uses. :func:`closed_loop_rhs` mirrors
:func:`rotorsmc.reference_model.closed_loop.closed_loop_rhs` (the differential tests pin it).

Closed-loop state (conventions): plant [0:12], controller states [12:20] (two per subsystem),
outer-loop filters [20:23], rotor thrusts [23:31] (motor dynamics, when enabled), then a
plug-in controller's own states [31:31 + n] (none for the built-in laws).
"""

from __future__ import annotations

from numba import njit

from ..conventions import (
    CONTROLLER_OFFSET,
    F_PHI_REF,
    F_THETA_REF,
    F_UZ_BAR,
    N_CHANNELS,
    N_CONTROLLER,
    N_FILTER,
    N_PLANT,
    N_SIGNALS,
    N_STATE,
    S,
    Sig,
)
from .laws import controller_law
from .layout import (
    A_INV_FILTER_TAU,
    A_RATE_FILTERED,
    A_THRUST_FILTERED,
    N_REF_OUT,
    R_AX,
    R_AY,
    R_AZ,
    R_DPSI,
    R_ENABLED,
    R_PSI,
    R_VX,
    R_VY,
    R_VZ,
    R_X,
    R_Y,
    R_Z,
    SE_ENABLED,
    V_G,
    V_MASS,
)
from .outer_loop import feedback_linearised_thrust, virtual_attitude_references
from .plant import plant_accel
from .rotors import rotor_stage
from .run_model import (
    ACC_PHI,
    ACC_PSI,
    ACC_THETA,
    ACC_X,
    ACC_Y,
    ACC_Z,
    BUILTIN_LAWS,
    CH_ACCEL_PHI,
    CH_ACCEL_PSI,
    CH_ACCEL_THETA,
    CH_ACCEL_X,
    CH_ACCEL_Y,
    CH_ACCEL_Z,
    CH_TAU_PHI,
    CH_TAU_PSI,
    CH_TAU_THETA,
    CH_UZ_BAR,
    FULL_STATE_PLUGIN,
    H_ACTIONS,
    H_RATES,
    H_REFERENCES,
    H_SURFACES,
    HOLD_STEPS,
    PLUGIN_DIAGNOSTICS,
    PLUGIN_STATES,
    PLUGIN_TOTAL_DIAGNOSTICS,
    PLUGIN_TOTAL_STATES,
    SENSED_SIGNALS,
    SUBSYSTEM_PLUGIN,
    T_DISTURBANCE,
    T_REFERENCE,
    U_TAU_PHI,
    U_TAU_PSI,
    U_TAU_THETA,
    U_THRUST,
    W_ACC,
    W_ACTION,
    W_E0,
    W_ERROR,
    W_ESTIMATE,
    W_ESTIMATE_TRIG,
    W_HELD,
    W_HOLD,
    W_INIT,
    W_MEASURED,
    W_ROTOR,
    W_SAMPLE,
    W_TORQUE,
    W_WRENCH,
)
from .trig import sincos


@njit(cache=True)
def _no_subsystem_law(t, error, state, params, subsystem, state_rate, diagnostics):
    return 0.0


@njit(cache=True)
def _no_subsystem_start(error, params, subsystem, state):
    return None


@njit(cache=True)
def _no_full_state_law(t, plant_state, reference, params, state, state_rate, diagnostics, action):
    return None


@njit(cache=True)
def _no_full_state_start(plant_state, reference, params, state):
    return None


@njit(cache=True)
def _no_subsystem_update(t, error, state, params, subsystem):
    return None


@njit(cache=True)
def _no_full_state_update(t, plant_state, reference, params, state):
    return None


# >>> hooks: the parts a kernel binds. Here the general kernel's (every built-in kind, selected
# by the run's kind codes, and no plug-in); rotorsmc.kernel_variants compiles copies of this
# module's functions with these names bound to one run's parts.
builtin_law = controller_law  # a built-in law (laws.pd_law, ...) or the dispatcher
plant_accelerations = plant_accel  # plant.paper_plant_accel, ... or the dispatcher
ROTORS = True  # the rotor stage is compiled in (it runs when model.rotor[R_ENABLED] != 0)
SENSING = True  # the controllers may read the sensors' estimate (model.sensing[SE_ENABLED])
HOLD = True  # a built-in digital controller may hold its outputs (plugin_sizes[HOLD_STEPS])
CONTROLLER_HOOK = BUILTIN_LAWS
subsystem_law = _no_subsystem_law
subsystem_start = _no_subsystem_start
full_state_law = _no_full_state_law
full_state_start = _no_full_state_start
subsystem_update = _no_subsystem_update
full_state_update = _no_full_state_update
# <<< hooks

SIG_SURF0 = int(Sig.SURF0)
# The plant state's indices as ints: the laws read the seen state from a tuple (below).
I_X, I_VX, I_Y, I_VY, I_Z, I_VZ = (int(S.X), int(S.VX), int(S.Y), int(S.VY), int(S.Z), int(S.VZ))
I_PHI, I_P, I_THETA, I_Q, I_PSI, I_R = (
    int(S.PHI), int(S.P), int(S.THETA), int(S.Q), int(S.PSI), int(S.R)
)  # fmt: skip
SIG_ADJ0 = int(Sig.ADJ0)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _subsystem(t, model, i, e1, e2, x, ws, dx, row, sig):
    """Run controller ``i`` on error (e1, e2); store its state derivative and diagnostics."""
    cp = model.controller
    if CONTROLLER_HOOK == SUBSYSTEM_PLUGIN:
        sizes = model.plugin_sizes
        n, nd = sizes[PLUGIN_STATES], sizes[PLUGIN_DIAGNOSTICS]
        c = N_STATE + n * i
        d = N_SIGNALS + nd * i
        ws[W_ERROR] = e1
        ws[W_ERROR + 1] = e2
        error = ws[W_ERROR : W_ERROR + 2]
        if ws[W_INIT] != 0.0:
            subsystem_start(error, cp[i], i, x[c : c + n])
        if ws[W_SAMPLE] != 0.0:
            subsystem_update(t, error, x[c : c + n], cp[i], i)
        return subsystem_law(t, error, x[c : c + n], cp[i], i, dx[row, c : c + n], sig[d : d + nd])
    kind = model.controller_kind
    if ws[W_INIT] != 0.0:
        ws[W_E0 + 2 * i] = e1
        ws[W_E0 + 2 * i + 1] = e2
    c = CONTROLLER_OFFSET + 2 * i
    u, d1, d2, surf, adj = builtin_law(
        kind, cp, i, e1, e2, ws[W_E0 + 2 * i], ws[W_E0 + 2 * i + 1], x[c], x[c + 1]
    )
    dx[row, c] = d1
    dx[row, c + 1] = d2
    sig[SIG_SURF0 + i] = surf
    sig[SIG_ADJ0 + i] = adj
    return u


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _cascade(t, x, xs, model, ws, rf, dx, row, sig, g, cphi, sphi, cth, sth, cpsi, spsi):
    """The paper's loops (Section V): ū_z from the z law, the virtual attitude references of
    eq 47-48 with their filtered rates, then the φ, θ, ψ laws, on the plant state as the
    controllers see it (``xs``: the true state ``x`` or the sensors' estimate; the trig is
    of its angles). Returns the four actions, the virtual references and the rates the angle
    errors use."""
    arch = model.outer_loop
    phi, theta, psi = xs[I_PHI], xs[I_THETA], xs[I_PSI]
    # Altitude first: ū_z feeds the virtual x/y loops (eq 47-48).
    uz_bar = _subsystem(
        t, model, 0, xs[I_Z] - ws[rf + R_Z], xs[I_VZ] - ws[rf + R_VZ], x, ws, dx, row, sig
    )
    ex, evx = xs[I_X] - ws[rf + R_X], xs[I_VX] - ws[rf + R_VX]
    ey, evy = xs[I_Y] - ws[rf + R_Y], xs[I_VY] - ws[rf + R_VY]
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
    # The three attitude laws through one inlined copy of the law (a loop, not three copies).
    e1s = (phi - phi_ref, theta - theta_ref, psi - ws[rf + R_PSI])
    e2s = (xs[I_P] - dphi_ref, xs[I_Q] - dtheta_ref, xs[I_R] - ws[rf + R_DPSI])
    for k in range(3):
        ws[W_TORQUE + k] = _subsystem(t, model, k + 1, e1s[k], e2s[k], x, ws, dx, row, sig)
    tau_phi, tau_theta, tau_psi = ws[W_TORQUE], ws[W_TORQUE + 1], ws[W_TORQUE + 2]

    return uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref, dtheta_ref


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _full_state(t, x, seen, model, ws, rf, dx, row, sig):
    """A plug-in's full-state law: the plant state as seen (``seen``: x[:12] or the estimate)
    and the reference in, (ū_z, τφ, τθ, τψ) out; the outer-loop filters stay where they are
    and the virtual references read 0."""
    sizes = model.plugin_sizes
    n, nd = sizes[PLUGIN_TOTAL_STATES], sizes[PLUGIN_TOTAL_DIAGNOSTICS]
    params = model.controller[0]
    reference = ws[rf : rf + N_REF_OUT]
    state = x[N_STATE : N_STATE + n]
    if ws[W_INIT] != 0.0:
        full_state_start(seen, reference, params, state)
    if ws[W_SAMPLE] != 0.0:
        full_state_update(t, seen, reference, params, state)
    action = ws[W_ACTION : W_ACTION + 4]
    full_state_law(
        t,
        seen,
        reference,
        params,
        state,
        dx[row, N_STATE : N_STATE + n],
        sig[N_SIGNALS : N_SIGNALS + nd],
        action,
    )
    return action[0], action[1], action[2], action[3], 0.0, 0.0, 0.0, 0.0


N_HELD_RATES = N_CONTROLLER + N_FILTER  # the controller's states, then the outer-loop filters


@njit(cache=True, error_model="numpy", _nrt=False)
def _hold(ws, dx, sig, uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref,
          dtheta_ref):  # fmt: skip
    """Keep what a digital controller's sample computed (the sample's first stage, row 0)."""
    o = W_HELD
    ws[o + H_ACTIONS] = uz_bar
    ws[o + H_ACTIONS + 1] = tau_phi
    ws[o + H_ACTIONS + 2] = tau_theta
    ws[o + H_ACTIONS + 3] = tau_psi
    ws[o + H_REFERENCES] = phi_ref
    ws[o + H_REFERENCES + 1] = theta_ref
    ws[o + H_REFERENCES + 2] = dphi_ref
    ws[o + H_REFERENCES + 3] = dtheta_ref
    for i in range(N_HELD_RATES):
        ws[o + H_RATES + i] = dx[0, CONTROLLER_OFFSET + i]
    for i in range(8):
        ws[o + H_SURFACES + i] = sig[SIG_SURF0 + i]


@njit(cache=True, error_model="numpy", _nrt=False)
def _held(ws, dx, row, sig):
    """What the last sample computed, for a stage between samples: its rates into ``dx[row]``,
    its sliding and adjoint variables into the sample's signals; returns the actions and the
    virtual references."""
    o = W_HELD
    for i in range(N_HELD_RATES):
        dx[row, CONTROLLER_OFFSET + i] = ws[o + H_RATES + i]
    if row == 0:
        for i in range(8):
            sig[SIG_SURF0 + i] = ws[o + H_SURFACES + i]
    return (
        ws[o + H_ACTIONS], ws[o + H_ACTIONS + 1], ws[o + H_ACTIONS + 2], ws[o + H_ACTIONS + 3],
        ws[o + H_REFERENCES], ws[o + H_REFERENCES + 1], ws[o + H_REFERENCES + 2],
        ws[o + H_REFERENCES + 3],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def closed_loop_rhs(t, x, model, ws, toff, dx, row, sig):
    """dx/dt of the closed loop at time t (s) into ``dx[row]``; also writes the signals ``sig``.

    ``model`` is the run's tuple (module docstring): ``vp`` is the true vehicle (the plant),
    ``vm`` the nominal one the controllers use (eq 41, input gains). The reference and the
    disturbances at ``t`` are read from ``ws[toff:toff + TIME_BLOCK]`` (written for all the
    stages of a step at once by ``runner.run_one``, or by ``runner.time_signals``). Scratch values
    live at fixed offsets of ``ws``: array views would cost reference counting here.
    """
    vm = model.nominal
    g = vm[V_G]
    phi, theta, psi = x[S.PHI], x[S.THETA], x[S.PSI]
    sphi, cphi = sincos(phi)
    sth, cth = sincos(theta)
    spsi, cpsi = sincos(psi)
    rf = toff + T_REFERENCE
    ds = toff + T_DISTURBANCE
    # What the controllers see: the true state, or (sensing on) the estimate of this step, read
    # as a tuple of values (a view of ws would alias ws, which the laws write: every read would
    # go back to memory). A kernel without the sensing stage has only the first copy of the
    # cascade (the paper's runs: the code they always had).
    cphi_s, sphi_s, cth_s, sth_s, cpsi_s, spsi_s = cphi, sphi, cth, sth, cpsi, spsi
    sensing = False
    if SENSING:
        if model.sensing[SE_ENABLED] != 0.0:
            sensing = True
            et = W_ESTIMATE_TRIG  # computed once per step (runner.sensed_trig)
            sphi_s, cphi_s = ws[et], ws[et + 1]
            sth_s, cth_s = ws[et + 2], ws[et + 3]
            spsi_s, cpsi_s = ws[et + 4], ws[et + 5]

    if CONTROLLER_HOOK == FULL_STATE_PLUGIN:
        seen = ws[W_ESTIMATE : W_ESTIMATE + N_PLANT] if sensing else x[:N_PLANT]
        uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref, dtheta_ref = _full_state(
            t, x, seen, model, ws, rf, dx, row, sig
        )
    elif HOLD and ws[W_HOLD] != 0.0:
        # between a digital controller's samples: what its last sample computed
        uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref, dtheta_ref = _held(
            ws, dx, row, sig
        )
    else:
        if sensing:
            e = W_ESTIMATE
            xs = (
                ws[e],
                ws[e + 1],
                ws[e + 2],
                ws[e + 3],
                ws[e + 4],
                ws[e + 5],
                ws[e + 6],
                ws[e + 7],
                ws[e + 8],
                ws[e + 9],
                ws[e + 10],
                ws[e + 11],
            )
            uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref, dtheta_ref = (
                _cascade(
                    t,
                    x,
                    xs,
                    model,
                    ws,
                    rf,
                    dx,
                    row,
                    sig,
                    g,
                    cphi_s,
                    sphi_s,
                    cth_s,
                    sth_s,
                    cpsi_s,
                    spsi_s,
                )
            )
        else:
            uz_bar, tau_phi, tau_theta, tau_psi, phi_ref, theta_ref, dphi_ref, dtheta_ref = (
                _cascade(t, x, x, model, ws, rf, dx, row, sig, g, cphi, sphi, cth, sth, cpsi, spsi)
            )
        if HOLD and row == 0 and model.plugin_sizes[HOLD_STEPS] > 0:  # a sample: hold it
            _hold(
                ws,
                dx,
                sig,
                uz_bar,
                tau_phi,
                tau_theta,
                tau_psi,
                phi_ref,
                theta_ref,
                dphi_ref,
                dtheta_ref,
            )
    # fmt: skip

    # Disturbances on the control signals enter before the feedback linearisation (eq 41, on
    # the attitude the controllers see).
    wr = W_WRENCH
    ws[wr + U_THRUST] = feedback_linearised_thrust(
        vm[V_MASS], g, uz_bar + ws[ds + CH_UZ_BAR], cphi_s, cth_s
    )
    ws[wr + U_TAU_PHI] = tau_phi + ws[ds + CH_TAU_PHI]
    ws[wr + U_TAU_THETA] = tau_theta + ws[ds + CH_TAU_THETA]
    ws[wr + U_TAU_PSI] = tau_psi + ws[ds + CH_TAU_PSI]
    sat = 0.0
    if ROTORS and model.rotor[R_ENABLED] != 0.0:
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
    plant_accelerations(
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
    if SENSING:
        if sensing:  # the measured, then the estimated plant states, after the diagnostics
            o = N_SIGNALS + model.plugin_sizes[PLUGIN_TOTAL_DIAGNOSTICS]
            for c in range(model.plugin_sizes[SENSED_SIGNALS]):
                sig[o + c] = ws[W_MEASURED + c]


# The same function, not inlined, for ``runner.rhs_only`` (scipy reference solutions, tests): it
# compiles only when they use it; runs go through the stepper's single inlined copy.
closed_loop_rhs_call = njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)(
    closed_loop_rhs.py_func
)
