"""The reference backend's fixed-step driver: the closed loop through a Butcher tableau.

``t_k = k h`` (integer step index); each step evaluates the stages
``k_s = f(t_k + c_s h, x_k + h Σ_q a_sq k_q)`` and advances ``x_{k+1} = x_k + h Σ_s b_s k_s``.
The sample of step k is the first stage (t_k, x_k). After each step the divergence test runs
on the new state; a run that diverges keeps x_k as its last valid state. Metrics integrate the
samples 0..k (:mod:`.metrics`); every ``log_every``-th sample and the last one are logged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..conventions import (
    CONTROLLER_OFFSET,
    N_CHANNELS,
    N_CONTROLLER,
    N_PLANT,
    N_STATE,
    ROTOR_OFFSET,
    SUBSYSTEMS,
    Sig,
)
from ..errors import ConfigError
from ..integrator import get_integrator
from ..plugins import is_plugin
from ..results import STATUS_CODES, STATUS_NAMES, SimulationResult, status_message
from ..scenario import Scenario
from ..sensing import N_SENSING_SIGNALS
from .closed_loop import ClosedLoop, Sample
from .metrics import run_metrics


def signal_vector(sample: Sample) -> np.ndarray:
    """The sample in the layout of :class:`rotorsmc.conventions.Sig` (the logged signals)."""
    sig = np.zeros(Sig.N + len(sample.plugin_diagnostics) + len(sample.sensed))
    ref = sample.reference
    sig[Sig.X_REF], sig[Sig.VX_REF] = ref.position[0], ref.velocity[0]
    sig[Sig.Y_REF], sig[Sig.VY_REF] = ref.position[1], ref.velocity[1]
    sig[Sig.Z_REF], sig[Sig.VZ_REF] = ref.position[2], ref.velocity[2]
    sig[Sig.PHI_REF], sig[Sig.P_REF] = sample.phi_ref, sample.phi_ref_rate
    sig[Sig.THETA_REF], sig[Sig.Q_REF] = sample.theta_ref, sample.theta_ref_rate
    sig[Sig.PSI_REF], sig[Sig.R_REF] = ref.yaw, ref.yaw_rate
    sig[Sig.AX_REF : Sig.AZ_REF + 1] = ref.acceleration
    sig[Sig.UZ_BAR : Sig.UZ_BAR + 4] = sample.actions
    sig[Sig.UZ : Sig.UZ + 4] = sample.applied
    sig[Sig.DIST0 : Sig.DIST0 + N_CHANNELS] = sample.disturbances
    for i, name in enumerate(SUBSYSTEMS):
        sig[Sig.SURF0 + i] = sample.laws[name].surface
        sig[Sig.ADJ0 + i] = sample.laws[name].adjoint
    sig[Sig.SAT] = float(sample.saturated)
    sig[Sig.F0 : Sig.F0 + len(sample.rotor_thrusts)] = sample.rotor_thrusts
    n_diag = len(sample.plugin_diagnostics)
    sig[Sig.N : Sig.N + n_diag] = sample.plugin_diagnostics
    sig[Sig.N + n_diag :] = sample.sensed  # measured, then estimated plant states
    return sig


def initial_state(scenario: Scenario) -> np.ndarray:
    """Plant x̄0, zero controller and filter states, rotor thrusts at their initial values,
    then a plug-in controller's states (zero; its ``start`` sets them at t = 0)."""
    controller = scenario.controller
    x0 = np.zeros(N_STATE + (controller.state_count() if is_plugin(controller) else 0))
    x0[:N_PLANT] = scenario.initial_state
    if scenario.rotors is not None:
        n = scenario.rotors.geometry.n_rotors
        x0[ROTOR_OFFSET : ROTOR_OFFSET + n] = scenario.rotors.initial_thrusts(
            scenario.vehicle, scenario.initial_state
        )
    return x0


def plugin_failure(exc: BaseException) -> str | None:
    """``"ClassName raised ValueError: ..."`` when the innermost frame of ``exc`` that is
    not rotorsmc's (nor numpy's) is a user's code, else None (rotorsmc's own error). numba's
    parallel entry point reports an exception of compiled code as a SystemError caused by it:
    the cause is read."""
    import traceback

    if isinstance(exc, SystemError) and exc.__cause__ is not None:
        exc = exc.__cause__

    package = Path(__file__).resolve().parents[1]
    frames = traceback.extract_tb(exc.__traceback__)
    user = [
        f
        for f in frames
        if not Path(f.filename).resolve().is_relative_to(package)
        and "numpy" not in Path(f.filename).parts
    ]
    if not user:
        return None
    detail = str(exc).splitlines()[0] if str(exc) else ""
    where = f"{Path(user[-1].filename).name}:{user[-1].lineno} ({user[-1].name})"
    return f"{type(exc).__name__} in {where}: {detail}".rstrip(": ")


def failed_at_start(scenario: Scenario, failure: str) -> ConfigError:
    """The one line for a user's part that raised at t = 0 (``failure``: :func:`plugin_failure`'s
    text), naming the part whose function raised: the estimator, the reference, a disturbance
    signal, else the controller."""
    from ..plugins import PluginTerm, ReferenceSignal, StateEstimator

    def raised_in(*functions) -> bool:
        names = {getattr(f, "py_func", f).__name__ for f in functions if f is not None}
        return any(f"({name})" in failure for name in names)

    estimator, reference = scenario.sensing.estimator, scenario.reference
    if isinstance(estimator, StateEstimator) and raised_in(
        estimator.estimate_function(), estimator.start_function()
    ):
        field, label = "sensing.estimator", estimator.label
    elif isinstance(reference, ReferenceSignal) and raised_in(reference.signal_function()):
        field, label = "reference", type(reference).__name__
    else:
        field, label = "controller", scenario.controller.name
        for term in scenario.disturbances.terms:
            if isinstance(term, PluginTerm) and raised_in(term.signal.signal_function()):
                field, label = "disturbance", type(term.signal).__name__
    return ConfigError(field, label, f"{failure} at t = 0 s")


def simulate_reference(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    log_every: int | None = None,
) -> SimulationResult:
    """Run ``scenario`` on the reference model; the same result as the compiled backend.

    Like the kernel (numba's numpy error model) it runs silently: the overflow of a state
    that diverges is the run's status, not numpy RuntimeWarning lines (in simulate, study,
    sweep and audit alike)."""
    with np.errstate(all="ignore"):
        return _simulate_reference(scenario, seed=seed, log_every=log_every)


def _simulate_reference(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    log_every: int | None = None,
) -> SimulationResult:
    tableau = get_integrator(scenario.integrator)
    a, b, c = (np.asarray(v, dtype=float) for v in tableau.arrays())
    stages = tableau.stages
    le = scenario.log_every if log_every is None else int(log_every)
    h, n = scenario.step, scenario.n_steps
    loop = ClosedLoop(scenario, seed)
    x0 = initial_state(scenario)
    try:
        loop.sense(0, x0)
    except Exception as exc:  # noqa: BLE001 - a user's estimator that raised at t = 0
        failure = plugin_failure(exc)
        if failure is None:
            raise
        raise failed_at_start(scenario, failure) from None
    x = loop.start_up(x0)
    nx = loop.integrated_states()

    times, errors, inputs, actions, saturated, thrusts = [], [], [], [], [], []
    log_t, log_x, log_sig, log_min, log_max, log_mean = [], [], [], [], [], []
    envelope = []  # the signal vectors since the last logged sample (log_every > 1)

    def log(t, x, sample):
        signals = signal_vector(sample)
        interval = np.array(envelope) if envelope else signals[None, :]
        log_t.append(t)
        log_x.append(x.copy())
        log_sig.append(signals)
        log_min.append(interval.min(axis=0))
        log_max.append(interval.max(axis=0))
        log_mean.append(interval.mean(axis=0))
        envelope.clear()

    status = "completed"
    failure = ""
    k = 0
    slopes = np.zeros((stages, x.size))
    sample = x_prev = None
    while True:
        t = k * h
        try:
            if k > 0:  # step k's measurements, held over its stages
                loop.sense(k, x, sample.applied)
            if loop.sample_steps and k > 0 and k % loop.sample_steps == 0:
                x = loop.sample(t, x)  # a sampled plug-in's update (at k = 0: in the start-up)
            for s in range(stages):
                # A digital controller (sample_period) computes at its samples' first stage.
                loop.holding = loop.hold_steps > 0 and not (s == 0 and k % loop.hold_steps == 0)
                y = x.copy()
                if s > 0:
                    y[:nx] += h * (a[s, :s] @ slopes[:s, :nx])
                slopes[s], stage_sample = loop.derivative(t + c[s] * h, y)
                if s == 0:
                    step_sample = stage_sample
        except Exception as exc:  # noqa: BLE001 - a user's plug-in that raised is a result
            failure = plugin_failure(exc)
            if failure is None:
                raise  # rotorsmc's own error: not a run's outcome
            if sample is None:  # at t = 0: no step to keep
                raise failed_at_start(scenario, failure) from None
            status = "failed"
            k -= 1  # the last whole step, whose sample is logged below if it was not
            if le > 0 and k % le != 0:
                log(k * h, x_prev, sample)
            break
        sample = step_sample
        position_ref = sample.reference.position
        times.append(t)
        errors.append((x[0] - position_ref[0], x[2] - position_ref[1], x[4] - position_ref[2]))
        inputs.append(sample.applied)
        actions.append(sample.actions)
        saturated.append(sample.saturated)
        thrusts.append(sample.rotor_thrusts)
        if le > 1:
            envelope.append(signal_vector(sample))
        logged = le > 0 and (k % le == 0 or k == n)
        if logged:
            log(t, x, sample)
        if k == n:
            break
        x_next = x.copy()
        x_next[:nx] += h * (b @ slopes[:, :nx])
        reason = loop.diverged(x_next)
        if reason:
            status = reason
            if le > 0 and not logged:
                log(t, x, sample)
            break
        x_prev, x = x, x_next
        k += 1

    code = STATUS_CODES[status]
    t_end = k * h
    metrics = run_metrics(
        np.array(times),
        np.array(errors),
        np.array(inputs),
        np.array(actions),
        np.array(saturated, dtype=float),
        np.array(thrusts).reshape(len(times), loop.n_rotors),
        h,
    )
    states = np.array(log_x).reshape(len(log_t), x.size)
    n_log = len(log_t)
    controller = scenario.controller
    n_signals = Sig.N + (len(controller.diagnostic_names()) if is_plugin(controller) else 0)
    n_signals += 0 if scenario.sensing.ideal else N_SENSING_SIGNALS

    def logged(values):
        return np.array(values).reshape(n_log, n_signals)

    return SimulationResult(
        scenario=scenario,
        time=np.array(log_t),
        states=states[:, :N_PLANT],
        controller_states=(
            states[:, N_STATE:]
            if is_plugin(scenario.controller)
            else states[:, CONTROLLER_OFFSET : CONTROLLER_OFFSET + N_CONTROLLER]
        ),
        rotor_states=states[:, ROTOR_OFFSET:N_STATE],
        signals=logged(log_sig),
        status=STATUS_NAMES[code],
        status_code=code,
        t_end=t_end,
        message=status_message(code, k, h, failure),
        metrics=metrics,
        signal_min=logged(log_min) if le > 1 else None,
        signal_max=logged(log_max) if le > 1 else None,
        signal_mean=logged(log_mean) if le > 1 else None,
    )
