"""The compiled fixed-step driver: one run in chunks (:func:`run_one`), many in parallel
(:func:`run_batch`), and the entry points the tests and scipy references use.

Mirrors :mod:`rotorsmc.reference_model.runner`: ``t_k = k h``; each step evaluates the time-only
signals of its stages (:func:`step_signals`), then the stages of the closed loop
(:mod:`.closed_loop`, through :mod:`.stepper`); the first stage at ``(t_k, x_k)`` is the step's
sample, whose metrics (:mod:`.metrics`) and log (:mod:`.logging`) are taken by
:func:`take_sample`; after the step the divergence test (:func:`diverged`) runs on the new
state. At k = 0 a start-up pass comes first (:func:`start`, then the right-hand side with
``ws[W_INIT]`` set), recording the initial errors and the filter states.

Everything is a module-level ``@njit(cache=True)`` function of flat arrays (the run's
:class:`~rotorsmc.compiled.run_model.RunModel`, the workspace ``ws`` and the counters ``out``
laid out by :mod:`.run_model`), so a new process loads the machine code from numba's disk
cache. A template like :mod:`.closed_loop`: the reference and the plug-in signals are called
through the hooks below, bound per composition by :mod:`rotorsmc.kernel_variants`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..conventions import N_STATE, ROTOR_OFFSET, S, Sig
from .closed_loop import CONTROLLER_HOOK, HOLD, SENSING, closed_loop_rhs, closed_loop_rhs_call
from .disturbances import carried_slots, disturbance_eval, disturbance_eval_stages, stage_rotations
from .layout import (
    A_POS_BOUND,
    ANCHOR_STEPS,
    N_ACC,
    N_REF_OUT,
    R_ENABLED,
    R_N,
    SE_ENABLED,
    SE_ESTIMATOR_STATES,
    SENSED_CHANNELS,
    STATUS_ATTITUDE,
    STATUS_COMPLETED,
    STATUS_NONFINITE,
    STATUS_POSITION,
)
from .logging import envelope, log_sample
from .metrics import sample_metrics, weighted_integrands
from .run_model import (
    BUILTIN_LAWS,
    HOLD_STEPS,
    N_COUNTERS,
    N_WORK,
    O_ENV_COUNT,
    O_FINISHED,
    O_LOG_BASE,
    O_LOGGED,
    O_STARTED,
    O_STATUS,
    O_STEP,
    O_UNTIL_ANCHOR,
    O_UNTIL_LOG,
    PLUGIN_SAMPLE_STEPS,
    T_DISTURBANCE,
    T_REFERENCE,
    TIME_BLOCK,
    W_ESTIMATE,
    W_ESTIMATE_TRIG,
    W_HOLD,
    W_INIT,
    W_MEASURED,
    W_SAMPLE,
    W_TIME,
    model_at,
    signal_size,
    state_size,
)
from .sensing import estimator_params, estimator_state_at, memory_size, sense
from .signals import reference_eval, reference_eval_stages, stage_rotation
from .stepper import stage_state, step_state
from .trig import sincos

HALF_PI = 0.5 * math.pi
OPTIONS = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}, "_nrt": False}
"""The hot path's compile options: numpy's error model (no exception checks on division),
FMA contraction only, no reference counting (nothing in it allocates)."""


@njit(cache=True)
def _no_plugin_reference(t, params, out):
    return None


@njit(cache=True)
def _no_plugin_disturbances(t, rows, out, o):
    return None


@njit(cache=True)
def _no_plugin_estimate(t, measured, applied, params, state, estimate):
    return None


@njit(cache=True)
def _no_plugin_estimator_start(measured, params, state):
    return None


# >>> hooks: the time-only parts a kernel binds (the general kernel's here: every reference
# kind by the run's kind code, no plug-in). CONTROLLER_HOOK (imported) is bound here too.
reference_function = reference_eval  # the reference at one time: signals.*_eval
REFERENCE_STAGED = True  # the reference evaluates a step's stages at once:
reference_stages = reference_eval_stages  # signals.*_eval_stages (else stage by stage)
reference_rotation = stage_rotation  # what the reference carries between steps
REFERENCE_HOOK = 0  # 1: a plug-in reference writes the reference
plugin_reference = _no_plugin_reference
DISTURBANCE_HOOK = 0  # 1: plug-in disturbance terms add to the channels
plugin_disturbances = _no_plugin_disturbances
ESTIMATOR_HOOK = 0  # 1: a user's estimator (plugins.StateEstimator) follows the sensors
plugin_estimate = _no_plugin_estimate
plugin_estimator_start = _no_plugin_estimator_start
# <<< hooks


@njit(**OPTIONS, inline="always")
def diverged(x, nx, pos_bound):
    """The divergence test of a step's new state: STATUS_NONFINITE, STATUS_ATTITUDE (|φ| or
    |θ| >= π/2), STATUS_POSITION (a coordinate beyond ``pos_bound`` m) or STATUS_COMPLETED."""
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


@njit(**OPTIONS, inline="always")
def sensed_trig(ws):
    """sin and cos of the estimated angles, once per step (the controllers' trigonometry)."""
    for i, a in enumerate((S.PHI, S.THETA, S.PSI)):
        s, c = sincos(ws[W_ESTIMATE + a])
        ws[W_ESTIMATE_TRIG + 2 * i] = s
        ws[W_ESTIMATE_TRIG + 2 * i + 1] = c


@njit(**OPTIONS, inline="always")
def user_estimate(k, t, params, mem, ws, sig):
    """A user's estimator at step k (time ``t``): from the measurements and the previous
    sample's applied wrench it overwrites the estimate (the sensing stage left the previous
    one there); its state lives at the end of the sensing memory ``mem``."""
    at = estimator_state_at(params)
    state = mem[at : at + int(params[SE_ESTIMATOR_STATES])]
    user = estimator_params(params)
    measured = ws[W_MEASURED : W_MEASURED + SENSED_CHANNELS]
    if k == 0:
        plugin_estimator_start(measured, user, state)
    plugin_estimate(t, measured, sig[Sig.UZ : Sig.UZ + 4], user, state,
                    ws[W_ESTIMATE : W_ESTIMATE + SENSED_CHANNELS])  # fmt: skip


@njit(**OPTIONS)
def time_signals(t, model, ws):
    """The reference and disturbances at one time ``t`` into the first time block of ``ws``."""
    if REFERENCE_HOOK != 0:
        o = W_TIME + T_REFERENCE
        for i in range(N_REF_OUT):
            ws[o + i] = 0.0
        plugin_reference(t, model.plugin_reference, ws[o : o + N_REF_OUT])
    else:
        reference_function(model.reference_kind, model.reference, t, ws, W_TIME + T_REFERENCE)
    disturbance_eval(model.disturbance_rows, model.disturbance_table, t, ws, W_TIME + T_DISTURBANCE)
    if DISTURBANCE_HOOK != 0:
        plugin_disturbances(t, model.plugin_terms, ws, W_TIME + T_DISTURBANCE)


@njit(**OPTIONS, inline="always")
def step_signals(model, t, offsets, ns, ref_trig, dist_trig, phase, anchor, ws):
    """The time-only signals (reference, disturbances) of every stage of the step at ``t``
    into the stages' time blocks of ``ws``, sharing their trigonometry; ``anchor``: the carried
    phases are evaluated afresh (every ANCHOR_STEPS steps, bounding their rounding drift)."""
    if REFERENCE_HOOK != 0:
        for s in range(ns):
            o = W_TIME + s * TIME_BLOCK + T_REFERENCE
            for i in range(N_REF_OUT):
                ws[o + i] = 0.0
            plugin_reference(t + offsets[s], model.plugin_reference, ws[o : o + N_REF_OUT])
    elif REFERENCE_STAGED:
        reference_stages(
            model.reference_kind, model.reference, t, offsets, ref_trig, phase[-1], anchor, ws,
            W_TIME + T_REFERENCE, TIME_BLOCK,
        )  # fmt: skip
    else:
        for s in range(ns):
            reference_function(
                model.reference_kind,
                model.reference,
                t + offsets[s],
                ws,
                W_TIME + s * TIME_BLOCK + T_REFERENCE,
            )
    disturbance_eval_stages(
        model.disturbance_rows, model.disturbance_table, t, offsets, dist_trig, phase, anchor, ws,
        W_TIME + T_DISTURBANCE, TIME_BLOCK,
    )  # fmt: skip
    if DISTURBANCE_HOOK != 0:
        for s in range(ns):
            o = W_TIME + s * TIME_BLOCK + T_DISTURBANCE
            plugin_disturbances(t + offsets[s], model.plugin_terms, ws, o)


@njit(**OPTIONS, inline="always")
def start(x0, x, ws, acc, out):
    """The start-up of a run (its first call): the initial state, a clean workspace with the
    start-up pass requested, zero metrics and counters."""
    for i in range(x.size):
        x[i] = x0[i]
    for i in range(N_WORK):
        ws[i] = 0.0
    for i in range(N_ACC):
        acc[i] = 0.0
    ws[W_INIT] = 1.0  # the start-up pass at k = 0 (run_one) clears it
    out[O_STEP] = 0
    out[O_UNTIL_LOG] = 0
    out[O_UNTIL_ANCHOR] = 0
    out[O_ENV_COUNT] = 0
    out[O_STARTED] = 1


@njit(**OPTIONS, inline="always")
def take_sample(
    acc, k, n, h, t, x, sig, hp_alpha, n_rot, log_every, logs, j, env, count, until_log
):
    """The sample of step k: its metrics (the first one carries half a step: trapezoid), and
    every ``log_every``-th one (and the last, k = n) logged with the envelope of the signals
    since the previous one. Returns (next log index, envelope count, steps until the next
    logged sample, whether this sample was logged)."""
    sample_metrics(acc, k, t, x, sig, hp_alpha, n_rot, 0.5 * h if k == 0 else h)
    logged = False
    if log_every > 0:
        if log_every > 1:
            envelope(env, sig, count)
        count += 1
        if until_log == 0 or k == n:
            log_sample(logs, j, t, x, sig, env, count if log_every > 1 else 0)
            j += 1
            count = 0
            logged = True
        if until_log == 0:
            until_log = log_every
        until_log -= 1
    return j, count, until_log, logged


@njit(**OPTIONS)
def run_one(x0, h, n, k_stop, tableau, model, log_every, hp_alpha, logs, acc, out, scratch):
    """Integrate one closed loop for ``n`` fixed steps of ``h`` s with ``tableau = (a, b, c)``,
    in chunks: a call advances from step ``out[O_STEP]`` and returns before the sample of step
    ``k_stop`` (or at the end of the run), so the caller regains control between chunks.

    Metrics accumulate into ``acc`` (layout.N_ACC) at every step; every ``log_every``-th
    sample (0: none) and the last one go to ``logs = (log_t, log_x, log_sig, log_min,
    log_max, log_mean)``, from index ``out[O_LOG_BASE]`` in each call (0: buffers reused by
    every chunk; the samples logged so far: buffers for the whole run), with the min, max and
    mean of every signal since the previous logged sample. ``out`` holds the run's counters
    (``run_model.O_*``; all zero before the first call); ``scratch`` (:func:`make_scratch`)
    carries the state between calls. This function allocates nothing, so it runs without
    numba's reference counting.
    """
    ta, tb, tc = tableau
    kst, x, y, sig, stage_sig, ws, offsets, ref_trig, dist_trig, hta, phase, env, sensed = scratch
    ns = tb.size
    for s in range(ns):
        offsets[s] = tc[s] * h
        for q in range(ns):
            hta[s, q] = h * ta[s, q]
    reference_rotation(model.reference_kind, model.reference, offsets, h, ref_trig)
    stage_rotations(model.disturbance_rows, model.disturbance_table, offsets, h, dist_trig)
    rot = model.rotor
    n_rot = int(rot[R_N]) if rot[R_ENABLED] != 0.0 else 0
    # Rotor states are integrated only when the rotor model is on (or a plug-in's follow them).
    nx = x.size if n_rot > 0 or x.size > N_STATE else ROTOR_OFFSET
    pos_bound = model.outer_loop[A_POS_BOUND]
    sample_steps = model.plugin_sizes[PLUGIN_SAMPLE_STEPS]
    hold_steps = model.plugin_sizes[HOLD_STEPS]  # a built-in digital controller's period
    base = out[O_LOG_BASE]
    j = base
    out[O_LOGGED] = 0
    if out[O_FINISHED] != 0:
        return
    if out[O_STARTED] == 0:
        start(x0, x, ws, acc, out)
    status = STATUS_COMPLETED
    k = out[O_STEP]
    until_log = out[O_UNTIL_LOG]  # steps until the next logged sample (not k % log_every)
    until_anchor = out[O_UNTIL_ANCHOR]  # steps until the carried phases are recomputed
    count = out[O_ENV_COUNT]
    finished = True
    logged = False
    while True:
        if k == k_stop and k < n:
            finished = False
            break
        if (
            CONTROLLER_HOOK != BUILTIN_LAWS
            or REFERENCE_HOOK != 0
            or DISTURBANCE_HOOK != 0
            or ESTIMATOR_HOOK != 0
        ):
            # A user's compiled part may raise: the step it raised in is then known
            # (simulation._CompiledRunner replays the chunk up to the step before it).
            out[O_STEP] = k
        t = k * h
        anchor = until_anchor == 0
        until_anchor = ANCHOR_STEPS - 1 if anchor else until_anchor - 1
        step_signals(model, t, offsets, ns, ref_trig, dist_trig, phase, anchor, ws)
        if SENSING:
            if model.sensing[SE_ENABLED] != 0.0:  # what the controllers read over this step
                changed = sense(k, x, model.sensing, model.sensing_draws, sensed, ws,
                                W_MEASURED, W_ESTIMATE)  # fmt: skip
                if ESTIMATOR_HOOK != 0:
                    user_estimate(k, t, model.sensing, sensed, ws, sig)
                    changed = True
                if changed:
                    sensed_trig(ws)  # the estimated angles changed
        # One call site for the right-hand side (it is inlined): stage 0 is the sample at t_k.
        # At k = 0 a start-up pass (s = -1) comes first: with ws[W_INIT] set, the right-hand
        # side records the initial errors and sets the filter states (in y, then in x). Going
        # through this call site rather than a second compiled copy saves ~8 s of compile.
        # A sampled plug-in's sample instants get the same pass, with ws[W_SAMPLE] set.
        sampling = sample_steps > 0 and k % sample_steps == 0
        if sampling:
            ws[W_SAMPLE] = 1.0
        for s in range(-1 if k == 0 or sampling else 0, ns):
            st = s if s > 0 else 0
            if HOLD and hold_steps > 0:  # it computes at its samples' first stage, else holds
                ws[W_HOLD] = 0.0 if s <= 0 and k % hold_steps == 0 else 1.0
            stage_state(st, x, hta, kst, y, nx)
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
                ws[W_SAMPLE] = 0.0
            elif s == 0:
                j, count, until_log, logged = take_sample(
                    acc, k, n, h, t, x, sig, hp_alpha, n_rot, log_every, logs, j, env, count,
                    until_log,
                )  # fmt: skip
                if k == n:
                    break
        if k == n:
            break
        step_state(ns, x, h, tb, kst, y, nx)
        status = diverged(y, nx, pos_bound)
        if status != STATUS_COMPLETED:
            if log_every > 0 and not logged:
                log_sample(logs, j, t, x, sig, env, count if log_every > 1 else 0)
                j += 1
            break
        for i in range(nx):
            x[i] = y[i]
        k += 1
    out[O_STEP] = k
    out[O_LOGGED] = j - base
    out[O_UNTIL_LOG] = until_log
    out[O_UNTIL_ANCHOR] = until_anchor
    out[O_ENV_COUNT] = count
    if finished:
        # Trapezoid: the last sample carries half a step.
        weighted_integrands(acc, -0.5 * h, k * h, x, sig)
        out[O_STATUS] = status
        out[O_FINISHED] = 1


@njit(cache=True)
def make_scratch(stages, rows, plugin_sizes, sensing):
    """What :func:`run_one` carries between calls: stage slopes, state, signals, workspace,
    stage offsets and rotations, carried phases, the signal envelope (min and max rows, sum:
    :func:`.logging.envelope`) and the sensing memory (``sensing``: the run's sensing
    parameters)."""
    # Carried phases: the disturbances' slots (disturbances.carried_slots), then the reference's.
    slots = carried_slots(rows)
    nx, nsig = state_size(plugin_sizes), signal_size(plugin_sizes)
    return (
        np.zeros((stages, nx)),
        np.zeros(nx),
        np.zeros(nx),
        np.zeros(nsig),
        np.zeros(nsig),
        np.zeros(N_WORK),
        np.zeros(stages),
        np.zeros((stages + 1, 3)),
        np.zeros((slots, stages + 1, 2)),
        np.zeros((stages, stages)),
        np.zeros((slots + 1, 2)),
        (np.zeros((2, nsig)), np.zeros((2, nsig)), np.zeros(nsig)),
        np.zeros(memory_size(sensing)),
    )


@njit(cache=True, parallel=True)
def run_batch(x0, h, n, tableau, models, log_every, hp_alpha, logs, acc, out):
    """Many whole runs in parallel over the leading axis of every per-run array in ``models``
    (and of ``x0``, each log array, ``acc`` and ``out``)."""
    log_t, log_x, log_sig, log_min, log_max, log_mean = logs
    for b in prange(x0.shape[0]):
        model = model_at(models, b)
        scratch = make_scratch(
            tableau[1].size, models.disturbance_rows[b], model.plugin_sizes, model.sensing
        )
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
    scratch = make_scratch(1, model.disturbance_rows, model.plugin_sizes, model.sensing)
    nx, nsig = state_size(model.plugin_sizes), signal_size(model.plugin_sizes)
    logs = (
        np.zeros(1),
        np.zeros((1, nx)),
        np.zeros((1, nsig)),
        np.zeros((1, nsig)),
        np.zeros((1, nsig)),
        np.zeros((1, nsig)),
    )
    acc, out = np.zeros(N_ACC), np.zeros(N_COUNTERS, dtype=np.int64)
    # Zero steps and no logging as int64 variables: integer literals would make numba compile
    # a second specialisation of run_one (~17 s) instead of reusing the one of the runs.
    zero = out[O_STATUS]
    run_one(x0, 1.0, zero, zero, tableau, model, zero, 0.0, logs, acc, out, scratch)
    return scratch[1].copy(), scratch[5].copy()


@njit(cache=True)
def rhs_and_signals(t, x, model, ws):
    """(dx/dt, signals) as new arrays at time t (tests and scipy references; not the hot path).

    The reference and disturbances are evaluated directly at t (no carried phases)."""
    dx = np.zeros((1, x.size))
    sig = np.zeros(signal_size(model.plugin_sizes))
    w = ws.copy()
    time_signals(t, model, w)
    closed_loop_rhs_call(t, x, model, w, W_TIME, dx, 0, sig)
    return dx[0], sig


@njit(cache=True)
def rhs_only(t, x, model, ws):
    """dx/dt as a new array (for scipy reference solutions and tests; not the hot path)."""
    return rhs_and_signals(t, x, model, ws)[0]
