"""The runner: lay a scenario out as arrays, advance time in the compiled kernel, return a result.

:func:`simulate` runs one scenario on a backend: ``"compiled"`` (default, the numba kernel
:func:`rotorsmc.kernel.run_one`) or ``"reference"`` (the readable model of
:mod:`rotorsmc.reference_model`, the source of truth the kernel is tested against).
:mod:`rotorsmc.batch` runs many scenarios through the same kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel
from .controllers import ISMC, PD, RobustController
from .conventions import (
    CONTROLLER_OFFSET,
    N_CONTROLLER,
    N_PLANT,
    N_STATE,
    ROTOR_OFFSET,
    Sig,
)
from .disturbance import TERM_TYPES
from .errors import ConfigError
from .integrator import get_integrator
from .metrics import N_ACC, high_pass_alpha, summarize
from .reference import REFERENCES
from .reference_model.runner import simulate_reference
from .results import STATUS_NAMES, SimulationResult, status_message
from .rotor_config import RotorArrays
from .scenario import Scenario
from .vehicle import PLANT_MODELS

BACKENDS = ("compiled", "reference")
"""Where a run is computed: the compiled kernel or the readable reference model."""


@dataclass(frozen=True)
class CompiledRun:
    """The flat arrays one run hands to the kernel (see kernel.run_one)."""

    x0: np.ndarray
    plant_kind: int
    vp: np.ndarray
    vm: np.ndarray
    ctrl_kind: int
    cp: np.ndarray
    arch: np.ndarray
    ref_kind: int
    rp: np.ndarray
    drows: np.ndarray
    dtable: np.ndarray
    rotors: RotorArrays

    @property
    def model(self) -> kernel.RunModel:
        """The kernel's named model of this run."""
        return kernel.RunModel(
            self.plant_kind,
            self.vp,
            self.vm,
            self.ctrl_kind,
            self.cp,
            self.arch,
            self.ref_kind,
            self.rp,
            self.drows,
            self.dtable,
            *self.rotors.as_tuple(),
        )


KERNEL_CONTROLLERS = (PD, ISMC, RobustController)
"""The controller classes whose parameters the compiled kernel's laws read."""
KERNEL_REFERENCES = tuple(sorted(set(REFERENCES.values()), key=lambda c: c.__name__))
KERNEL_TERMS = tuple(TERM_TYPES.values())


def _known(kind: str, value: object, known: tuple[type, ...]) -> None:
    """Refuse a part of a class the kernel was not written for (a subclass included: its
    parameters would be read with the layout of its parent's kind code)."""
    if type(value) not in known:
        raise ConfigError(
            kind,
            type(value).__name__,
            f"is not a {kind.split('.')[0].rstrip('s')} the compiled kernel knows; "
            f"known: {', '.join(c.__name__ for c in known)}",
        )


def check_compilable(scenario: Scenario) -> None:
    """Raise ConfigError (one line, naming the part) if the kernel cannot fly ``scenario``."""
    _known("controller", scenario.controller, KERNEL_CONTROLLERS)
    _known("reference", scenario.reference, KERNEL_REFERENCES)
    for i, term in enumerate(scenario.disturbances.terms):
        _known(f"disturbances.terms[{i}]", term, KERNEL_TERMS)
    for vehicle in (scenario.vehicle, scenario.plant_vehicle):
        if vehicle.model not in PLANT_MODELS:
            raise ConfigError("vehicle.model", vehicle.model, f"must be one of {PLANT_MODELS}")


def compile_run(
    scenario: Scenario, seed: int | np.random.SeedSequence | None = None
) -> CompiledRun:
    """Lay out ``scenario`` as kernel arrays; ``seed`` overrides the disturbance seed.

    Refuses (ConfigError) a controller, reference or disturbance term the kernel does not know.
    """
    check_compilable(scenario)
    x0 = np.zeros(N_STATE)
    x0[:N_PLANT] = scenario.initial_state
    plant = scenario.plant_vehicle
    drows, dtable = scenario.disturbances.compile(scenario.duration, scenario.step, seed)
    if scenario.rotors is not None:
        rotors = scenario.rotors.to_arrays(scenario.vehicle)
        n_rot = scenario.rotors.geometry.n_rotors
        x0[ROTOR_OFFSET : ROTOR_OFFSET + n_rot] = scenario.rotors.initial_thrusts(
            scenario.vehicle, scenario.initial_state
        )
    else:
        rotors = RotorArrays.empty()
    return CompiledRun(
        x0=x0,
        plant_kind=plant.kind,
        vp=np.array(plant.to_array()),
        vm=np.array(scenario.vehicle.to_array()),
        ctrl_kind=scenario.controller.kind,
        cp=scenario.controller.to_array(scenario.vehicle),
        arch=scenario.architecture.to_array(),
        ref_kind=scenario.reference.kind,
        rp=scenario.reference.to_array(),
        drows=drows,
        dtable=dtable,
        rotors=rotors,
    )


def simulate(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    log_every: int | None = None,
    backend: str = "compiled",
) -> SimulationResult:
    """Run one closed loop and return its :class:`SimulationResult`.

    ``seed`` overrides the scenario's disturbance seed; ``log_every`` its logging decimation;
    ``backend`` is ``"compiled"`` (fast) or ``"reference"`` (the readable model, same
    numbers to rounding, ~100 x slower). A run that diverges is not an error: its status
    says when and why, and the data up to that point is kept.
    """
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a rotorsmc Scenario")
    if backend not in BACKENDS:
        raise ConfigError("backend", backend, f"must be one of {list(BACKENDS)}")
    if log_every is not None and int(log_every) < 0:
        raise ConfigError("log_every", log_every, "must be >= 0")
    if backend == "reference":
        return simulate_reference(scenario, seed=seed, log_every=log_every)
    tab = get_integrator(scenario.integrator)
    ta, tb, tc = tab.arrays()
    le = scenario.log_every if log_every is None else int(log_every)
    if le < 0:
        raise ConfigError("log_every", le, "must be >= 0")
    n = scenario.n_steps
    h = scenario.step
    run = compile_run(scenario, seed)
    n_log = (n // le + 2) if le > 0 else 1
    log_t = np.zeros(n_log)
    log_x = np.zeros((n_log, N_STATE))
    log_sig = np.zeros((n_log, Sig.N))
    acc = np.zeros(N_ACC)
    out = np.zeros(3, dtype=np.int64)
    kernel.run_single(
        run.x0,
        h,
        n,
        (ta, tb, tc),
        run.model,
        le,
        high_pass_alpha(h),
        (log_t, log_x, log_sig),
        acc,
        out,
    )
    status_code, k_end, j = int(out[0]), int(out[1]), int(out[2])
    t_end = k_end * h
    n_rot = int(run.rotors.rot[1]) if run.rotors.rot[0] else 0
    metrics = summarize(acc, t_end, n_rot)
    return SimulationResult(
        scenario=scenario,
        time=log_t[:j],
        states=log_x[:j, :N_PLANT],
        controller_states=log_x[:j, CONTROLLER_OFFSET : CONTROLLER_OFFSET + N_CONTROLLER],
        rotor_states=log_x[:j, ROTOR_OFFSET:],
        signals=log_sig[:j],
        status=STATUS_NAMES[status_code],
        status_code=status_code,
        t_end=t_end,
        message=status_message(status_code, k_end, h),
        metrics=metrics,
    )


def closed_loop_derivative(scenario: Scenario, seed: int | None = None):
    """``(f, x0)``: ``f(t, x) -> dx/dt`` of the closed loop and its initial state, prepared as
    the simulator prepares them (for scipy's solve_ivp in tests)."""
    run = compile_run(scenario, seed)
    model = run.model
    x0, ws = kernel.initialise(run.x0, model)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        return kernel.rhs_only(float(t), np.ascontiguousarray(x, dtype=float), model, ws)

    return f, x0
