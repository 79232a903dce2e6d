"""The runner: compile a scenario to arrays, advance time in the compiled kernel, return a result.

Only this module advances time. :func:`simulate` runs one scenario; :mod:`rotorsmc.batch` runs
many through the same kernel (:func:`rotorsmc.kernel.run_one`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import kernel
from .conventions import (
    CONTROLLER_OFFSET,
    N_CHANNELS,
    N_CONTROLLER,
    N_PLANT,
    N_STATE,
    ROTOR_OFFSET,
    SIGNAL_NAMES,
    STATE_NAMES,
    SUBSYSTEMS,
    Sig,
)
from .errors import ConfigError
from .integrator import get_integrator
from .metrics import N_ACC, high_pass_alpha, summarize
from .rotor_config import RotorArrays
from .scenario import Scenario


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
    def model(self) -> tuple:
        """The model tuple of the kernel (kernel.MODEL_FIELDS order)."""
        return (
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


def compile_run(
    scenario: Scenario, seed: int | np.random.SeedSequence | None = None
) -> CompiledRun:
    """Lay out ``scenario`` as kernel arrays; ``seed`` overrides the disturbance seed."""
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


def status_message(status: int, k: int, step: float) -> str:
    """One line describing how a run ended."""
    if status == kernel.STATUS_COMPLETED:
        return f"completed at t = {k * step:.6g} s"
    return (
        f"diverged at t = {(k + 1) * step:.6g} s: {kernel.STATUS_REASONS[status]} "
        f"(last finite state kept at t = {k * step:.6g} s)"
    )


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one run. Arrays are sampled at ``time`` (every ``log_every`` steps).

    Attributes
    ----------
    time
        (n,) s.
    states
        (n, 12) plant state in the paper order (conventions.STATE_NAMES, SI units).
    controller_states
        (n, 8): two per subsystem (ISMC: G∫(Ae + Bu0); RC: ∫φ and u).
    rotor_states
        (n, 8) rotor thrusts, N (zeros when rotors are off).
    signals
        (n, Sig.N) every output signal (conventions.SIGNAL_NAMES).
    status
        ``"completed"`` or ``"diverged"``; ``t_end`` the last valid time, s; ``message``.
    metrics
        Metrics over [0, t_end] computed at every step (not from the decimated log).
    """

    scenario: Scenario
    time: np.ndarray
    states: np.ndarray
    controller_states: np.ndarray
    rotor_states: np.ndarray
    signals: np.ndarray
    status: str
    status_code: int
    t_end: float
    message: str
    metrics: dict = field(default_factory=dict)

    @property
    def reference(self) -> np.ndarray:
        """(n, 12) reference state (virtual attitude references for φ and θ)."""
        return self.signals[:, Sig.X_REF : Sig.X_REF + 12]

    @property
    def actions(self) -> np.ndarray:
        """(n, 4) control actions (ū_z m/s², τφ, τθ, τψ N m) before disturbances."""
        return self.signals[:, Sig.UZ_BAR : Sig.UZ_BAR + 4]

    @property
    def inputs(self) -> np.ndarray:
        """(n, 4) applied inputs (u_z N, τφ, τθ, τψ N m)."""
        return self.signals[:, Sig.UZ : Sig.UZ + 4]

    @property
    def disturbances(self) -> np.ndarray:
        """(n, 10) disturbance values per channel (conventions.CHANNELS)."""
        return self.signals[:, Sig.DIST0 : Sig.DIST0 + N_CHANNELS]

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Sliding variables (σ or Φ) and RC adjoint variables per subsystem."""
        d = {}
        for i, s in enumerate(SUBSYSTEMS):
            d[f"surface_{s}"] = self.signals[:, Sig.SURF0 + i]
            d[f"adjoint_{s}"] = self.signals[:, Sig.ADJ0 + i]
        return d

    @property
    def position_error(self) -> np.ndarray:
        """(n, 3) translational error (x, y, z) - reference, m."""
        return self.states[:, [0, 2, 4]] - self.signals[:, [Sig.X_REF, Sig.Y_REF, Sig.Z_REF]]

    def columns(self) -> dict[str, np.ndarray]:
        """Every logged signal by name (time, states, controller states, signals)."""
        cols = {"time": self.time}
        for i, n in enumerate(STATE_NAMES):
            cols[n] = self.states[:, i]
        for i in range(N_CONTROLLER):
            cols[f"controller_state_{SUBSYSTEMS[i // 2]}_{i % 2}"] = self.controller_states[:, i]
        for i, n in enumerate(SIGNAL_NAMES):
            cols[n] = self.signals[:, i]
        return cols

    def summary(self) -> dict:
        """Status, t_end, message and metrics (what ``metrics.json`` holds)."""
        return {
            "scenario": self.scenario.name,
            "controller": getattr(self.scenario.controller, "label", self.scenario.controller.name),
            "status": self.status,
            "t_end": self.t_end,
            "message": self.message,
            "metrics": self.metrics,
        }

    def save(self, path: str | Path) -> Path:
        """Write the time series as a self-describing Parquet file (units in the metadata)."""
        from .io import write_timeseries

        return write_timeseries(self, Path(path))


def simulate(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    log_every: int | None = None,
) -> SimulationResult:
    """Run one closed loop and return its :class:`SimulationResult`.

    ``seed`` overrides the scenario's disturbance seed; ``log_every`` its logging decimation.
    A run that diverges is not an error: its status says when and why, and the data up to
    that point is kept.
    """
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a rotorsmc Scenario")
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
        status=kernel.STATUS_NAMES[status_code],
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
