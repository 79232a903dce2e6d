"""The runner: lay a scenario out as arrays, advance time in the compiled kernel, return a result.

:func:`simulate` runs one scenario on a backend: ``"compiled"`` (default, the numba kernel
:func:`rotorsmc.compiled.runner.run_one`) or ``"reference"`` (the readable model of
:mod:`rotorsmc.reference_model`, the source of truth the kernel is tested against).
:mod:`rotorsmc.batch` runs many scenarios through the same kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from .compiled import runner
from .compiled.run_model import (
    N_COUNTERS,
    O_FINISHED,
    O_LOG_BASE,
    O_LOGGED,
    O_STATUS,
    O_STEP,
    RunModel,
    Windows,
    run_model,
    signal_size,
    state_size,
)
from .controllers import ISMC, PD, RobustController
from .conventions import (
    N_PLANT,
    N_STATE,
    ROTOR_OFFSET,
    Sig,
    controller_state_block,
)
from .disturbance import TERM_TYPES
from .errors import ConfigError
from .integrator import get_integrator
from .kernel_variants import kernel_for
from .metrics import N_ACC, high_pass_alpha, summarize
from .plugins import PluginTerm, ReferenceSignal, is_plugin, plugin_parts
from .reference import REFERENCES
from .reference_model.runner import (
    failed_at_start,
    initial_state,
    plugin_failure,
    simulate_reference,
)
from .results import (
    STATUS_FAILED,
    STATUS_INTERRUPTED,
    STATUS_NAMES,
    SimulationResult,
    status_message,
)
from .rotors.config import R_ENABLED, R_N
from .scenario import Scenario
from .vehicle import PLANT_MODELS

BACKENDS = ("compiled", "reference")
"""Where a run is computed: the compiled kernel or the readable reference model."""


@dataclass(frozen=True)
class CompiledRun:
    """One run laid out for the kernel: its initial state, its :class:`RunModel` (the one
    description of the arrays a kernel reads; a batch stacks its fields), the kernel that flies
    it and the windows of its random draws."""

    x0: np.ndarray
    model: RunModel
    kernel_module: ModuleType = runner  # what flies it (a kernel made for its parts)
    draw_windows: Windows | None = None  # random draws that slide as the run advances

    @property
    def n_state(self) -> int:
        return int(state_size.py_func(self.model.plugin_sizes))

    @property
    def n_signals(self) -> int:
        return int(signal_size.py_func(self.model.plugin_sizes))

    @property
    def n_rotors(self) -> int:
        """Rotors the run models (0: the ideal wrench)."""
        rot = self.model.rotor
        return int(rot[R_N]) if rot[R_ENABLED] else 0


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


def check_compilable(scenario: Scenario, module: ModuleType | None = None) -> ModuleType:
    """The kernel module that flies ``scenario`` (``module`` if given: a kernel made for
    several scenarios, :func:`rotorsmc.kernel_variants.kernels_for`); ConfigError (one line,
    naming the part) if no kernel can."""
    if not is_plugin(scenario.controller):
        _known("controller", scenario.controller, KERNEL_CONTROLLERS)
    if not isinstance(scenario.reference, ReferenceSignal):
        _known("reference", scenario.reference, KERNEL_REFERENCES)
    for i, term in enumerate(scenario.disturbances.terms):
        if not isinstance(term, PluginTerm):
            _known(f"disturbances.terms[{i}]", term, KERNEL_TERMS)
    for vehicle in (scenario.vehicle, scenario.plant_vehicle):
        if vehicle.model not in PLANT_MODELS:
            raise ConfigError("vehicle.model", vehicle.model, f"must be one of {PLANT_MODELS}")
    if module is not None:
        return module
    return kernel_for(scenario)  # refuses a plug-in of plain Python


def compile_run(
    scenario: Scenario,
    seed: int | np.random.SeedSequence | None = None,
    kernel_module: ModuleType | None = None,
    window_steps: int | None = None,
) -> CompiledRun:
    """Lay out ``scenario`` for the kernel (:func:`rotorsmc.compiled.run_model.run_model`);
    ``seed`` overrides the disturbance seed; ``kernel_module`` is the kernel to fly it (default:
    the one made for its composition); ``window_steps``: the run is advanced at most that many
    steps per call, and its random draws are laid out as windows that ``draw_windows.cover``
    slides before each call (memory bounded for any duration, the same values).

    Refuses (ConfigError) a controller, reference or disturbance term the kernel does not know.
    """
    module = check_compilable(scenario, kernel_module)
    model, windows = run_model(scenario, seed, window_steps)
    return CompiledRun(
        x0=initial_state(scenario),  # the reference model's: one definition of the start
        model=model,
        kernel_module=module,
        draw_windows=windows,
    )


CHUNK_STEPS = 1 << 19
"""Steps per call of the compiled runner (~0.15-0.2 s of a paper run): between chunks Python
regains control (Ctrl-C, progress, streaming the log)."""
DRAW_WINDOW_STEPS = 1 << 16
"""Most steps per call of a run whose random draws slide as windows (their memory: ~0.5 MB
per random term, whatever the duration; :meth:`Disturbances.compile_windowed`)."""
DEFAULT_LOG_BUDGET = 1 << 30
"""Bytes a run's in-memory log may take (1 GiB): beyond it :func:`simulate` refuses, unless
the log streams to a file (``stream_to``)."""
PREVIEW_SAMPLES = 200_000
"""Most logged samples a streamed run keeps in memory (every m-th one) for plots."""
BYTES_PER_SAMPLE = 8 * (1 + N_STATE + 4 * Sig.N)
"""One logged sample: time, closed-loop state, signals and their min, max and mean."""


def log_bytes(n_steps: int, log_every: int) -> int:
    """Memory (bytes) of the log of a run of ``n_steps`` steps logged every ``log_every``."""
    return 0 if log_every == 0 else (n_steps // log_every + 2) * BYTES_PER_SAMPLE


class _Interrupts:
    """Ctrl-C sets a flag the runner reads between chunks (only in the main thread; elsewhere
    the default handling stays)."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = None

    def __enter__(self) -> _Interrupts:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.getsignal(signal.SIGINT)
            if self._previous is signal.default_int_handler:
                signal.signal(signal.SIGINT, self._handle)
            else:
                self._previous = None
        return self

    def _handle(self, signum, frame) -> None:
        if self.requested:  # a second Ctrl-C while the first is being honoured
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            import signal

            signal.signal(signal.SIGINT, self._previous)


def simulate(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    log_every: int | None = None,
    backend: str = "compiled",
    log_budget: int = DEFAULT_LOG_BUDGET,
    stream_to: str | Path | None = None,
    progress: Callable[[float, float], None] | None = None,
    chunk_steps: int = CHUNK_STEPS,
    kernel_module: ModuleType | None = None,
) -> SimulationResult:
    """Run one closed loop and return its :class:`SimulationResult`.

    Parameters
    ----------
    seed, log_every
        Override the scenario's disturbance seed and logging decimation.
    backend
        ``"compiled"`` (fast) or ``"reference"`` (the readable model: the same numbers to
        rounding, ~250 x slower).
    log_budget
        Bytes the in-memory log may take (default 1 GiB). A run whose log would not fit is
        refused with one line giving the estimate, unless ``stream_to`` is given.
    stream_to
        A Parquet file: the log is written there chunk by chunk as the run advances (the
        result then holds at most :data:`PREVIEW_SAMPLES` of it, evenly spaced).
    progress
        Called as ``progress(t_done, t_total)`` (s) after each chunk.
    chunk_steps
        Steps per call of the compiled runner.
    kernel_module
        The compiled kernel to fly it (default: the one made for the scenario's parts;
        :func:`rotorsmc.kernel_variants.kernels_for` makes one for several scenarios).

    A run that diverges is not an error: its status says when and why, and the data up to
    that point is kept. Ctrl-C during a compiled run ends it at the next chunk (well under a
    second): the result is the run up to there, with status ``"interrupted"``.
    """
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a rotorsmc Scenario")
    if backend not in BACKENDS:
        raise ConfigError("backend", backend, f"must be one of {list(BACKENDS)}")
    if log_every is not None and (isinstance(log_every, bool) or int(log_every) < 0):
        raise ConfigError("log_every", log_every, "must be an integer >= 0")
    if int(chunk_steps) < 1:
        raise ConfigError("chunk_steps", chunk_steps, "must be >= 1")
    le = scenario.log_every if log_every is None else int(log_every)
    n = scenario.n_steps
    if stream_to is None and log_bytes(n, le) > log_budget:
        raise ConfigError(
            "simulation.log_every",
            le,
            f"a {scenario.duration:g} s run logged every {le} steps needs "
            f"{log_bytes(n, le) / 1e9:.3g} GB of log, over the {log_budget / 1e9:.3g} GB "
            "budget; log less often, shorten the run, raise log_budget or stream the log to "
            "a file (stream_to)",
        )
    if backend == "reference":
        if stream_to is not None:
            raise ConfigError("stream_to", str(stream_to), "needs the compiled backend")
        return simulate_reference(scenario, seed=seed, log_every=log_every)
    return _CompiledRunner(
        scenario, seed, le, stream_to, progress, int(chunk_steps), kernel_module
    ).run()


def _copied(arrays):
    """A copy of nested tuples of arrays (a run's scratch and counters)."""
    if isinstance(arrays, tuple):
        return tuple(_copied(a) for a in arrays)
    return arrays.copy()


def _restore(arrays, saved) -> None:
    """Write ``saved`` (:func:`_copied`) back into ``arrays`` in place."""
    if isinstance(arrays, tuple):
        for a, b in zip(arrays, saved, strict=True):
            _restore(a, b)
    else:
        arrays[...] = saved


class _CompiledRunner:
    """One compiled run advanced chunk by chunk, its log gathered or streamed."""

    def __init__(
        self, scenario, seed, log_every, stream_to, progress, chunk_steps, kernel_module=None
    ) -> None:
        self.scenario, self.le, self.progress = scenario, log_every, progress
        self.n, self.h = scenario.n_steps, scenario.step
        self.chunk = chunk_steps
        windowed = min(chunk_steps, DRAW_WINDOW_STEPS)
        self.run_arrays = compile_run(scenario, seed, kernel_module, window_steps=windowed)
        if self.run_arrays.draw_windows is not None:
            self.chunk = windowed  # each call reads within the windows' span
        self.tableau = get_integrator(scenario.integrator).arrays()
        # Without streaming the log buffers hold the whole run (the log budget bounds them):
        # the kernel writes each chunk after the last, and the result holds the buffers
        # themselves (copying each chunk and joining them cost more than the loop, at
        # log_every = 10). A streamed log reuses one chunk's buffers.
        self.whole = stream_to is None
        span = self.n if self.whole else min(self.chunk, self.n)
        n_buf = (span // log_every + 2) if log_every > 0 else 1
        n_env = n_buf if log_every > 1 else 1  # at log_every = 1 the envelope is the sample
        self.logs = (
            np.zeros(n_buf),
            np.zeros((n_buf, self.run_arrays.n_state)),
            np.zeros((n_buf, self.run_arrays.n_signals)),
            np.zeros((n_env, self.run_arrays.n_signals)),
            np.zeros((n_env, self.run_arrays.n_signals)),
            np.zeros((n_env, self.run_arrays.n_signals)),
        )
        self.acc = np.zeros(N_ACC)
        self.counters = np.zeros(N_COUNTERS, dtype=np.int64)
        self.kernel = self.run_arrays.kernel_module
        # make_scratch's Python body: its numpy allocations need no compile (~1.5 s cold);
        # the batch kernel compiles it for its threads.
        model = self.run_arrays.model
        self.scratch = self.kernel.make_scratch.py_func(
            len(self.tableau[1]), model.disturbance_rows, model.plugin_sizes, model.sensing
        )
        self.parts: list[tuple[np.ndarray, ...]] = []
        self.writer = None
        self.stride = 1
        if stream_to is not None:
            from .io import TimeseriesWriter

            n_total = self.n // log_every + 2 if log_every > 0 else 1
            self.stride = max(1, -(-n_total // PREVIEW_SAMPLES))
            self.writer = TimeseriesWriter(Path(stream_to), scenario)
        self.kept = 0  # logged samples seen so far (for the preview stride)
        # A kernel with a user's compiled part records the step it is in: a part that
        # raises is a failed run up to the step before, as on the reference backend.
        self.guarded = not plugin_parts(scenario).empty
        self.failure = ""

    def _call(self, n: int, k_stop: int) -> None:
        self.counters[O_LOG_BASE] = self.kept if self.whole else 0
        windows = self.run_arrays.draw_windows
        if windows is not None:
            k = int(self.counters[O_STEP])
            windows.cover(k * self.h, (max(k, k_stop) + 1) * self.h)
        # run_one itself: a wrapper entry point would re-optimise its code (~2.5 s of compile)
        self.kernel.run_one(
            self.run_arrays.x0,
            self.h,
            n,
            k_stop,
            self.tableau,
            self.run_arrays.model,
            self.le,
            high_pass_alpha(self.h),
            self.logs,
            self.acc,
            self.counters,
            self.scratch,
        )
        j = int(self.counters[O_LOGGED])
        if j == 0:
            return
        if self.whole:
            self.kept += j
            return
        j_env = j if self.le > 1 else 0
        # The buffers are reused by the next chunk: keep a copy.
        chunk = tuple(
            a[:m].copy() for a, m in zip(self.logs, (j, j, j, j_env, j_env, j_env), strict=True)
        )
        if self.writer is not None:
            self.writer.write(chunk)
            first = (-self.kept) % self.stride
            kept = np.arange(first, j, self.stride)
            t, x, sig = (a[kept] for a in chunk[:3])
            lo, hi, mean = chunk[3:]  # empty at log_every = 1 (the envelope is the sample)
            if j_env and kept.size:
                # A kept sample's envelope covers the stride of samples it stands for
                # (within this chunk): min, max and mean over them.
                starts = np.maximum(kept - self.stride + 1, 0)
                last = kept[-1] + 1
                lo = np.minimum.reduceat(chunk[3][:last], starts, axis=0)
                hi = np.maximum.reduceat(chunk[4][:last], starts, axis=0)
                counts = np.diff(np.append(starts, last))[:, None]
                mean = np.add.reduceat(chunk[5][:last], starts, axis=0) / counts
            chunk = (t, x, sig, lo, hi, mean)
        self.kept += j
        self.parts.append(chunk)

    def _advance(self, n: int, k_stop: int) -> None:
        """:meth:`_call`; where a user's compiled part raises in it, the run ends as a failed
        one at the last whole step before (the chunk replayed from its start up to there)."""
        if not self.guarded:
            self._call(n, k_stop)
            return
        saved = _copied((self.scratch, self.acc, self.counters))
        try:
            self._call(n, k_stop)
        except Exception as exc:  # noqa: BLE001 - a user's compiled part that raised
            failure = plugin_failure(exc)
            if failure is None:
                raise  # rotorsmc's own error: not a run's outcome
            k_fail = int(self.counters[O_STEP])  # the step it raised in
            _restore((self.scratch, self.acc, self.counters), saved)
            self.failure = failure
            if k_fail > 0:
                try:
                    self._call(n, k_fail - 1)  # the steps before it again (the same numbers)
                    self._call(k_fail - 1, 0)  # then end there: its sample closes the log
                    return
                except Exception:  # noqa: BLE001 - it raised elsewhere the second time
                    # (it draws random numbers or keeps state of its own)
                    _restore((self.scratch, self.acc, self.counters), saved)
            k0 = int(self.counters[O_STEP])
            if k0 == 0:  # nothing flown: as on the reference backend, a bad part
                raise failed_at_start(self.scenario, failure) from None
            # End at the chunk's start, as it was; its last sample keeps a whole step's weight
            # in the metrics.
            self.counters[O_STEP] = k0 - 1
            self.counters[O_FINISHED] = 1

    def run(self) -> SimulationResult:
        interrupted = False
        try:
            # The first step alone, outside the Ctrl-C flag: a cold first call compiles the
            # kernels (Python code that a plain KeyboardInterrupt stops at once).
            self._advance(self.n, min(1, self.n))
            with _Interrupts() as interrupts:
                while not self.counters[O_FINISHED]:
                    k = int(self.counters[O_STEP])
                    self._advance(self.n, min(k + self.chunk, self.n))
                    if self.progress is not None:
                        self.progress(int(self.counters[O_STEP]) * self.h, self.n * self.h)
                    if interrupts.requested and not self.counters[O_FINISHED]:
                        interrupted = True
                        # End the run at the step reached: its sample closes the log and the
                        # trapezoid (a run of that many steps).
                        self._call(int(self.counters[O_STEP]), 0)
            return self._result(interrupted)
        finally:
            if self.writer is not None:
                self.writer.abandon()

    def _result(self, interrupted: bool) -> SimulationResult:
        code = STATUS_INTERRUPTED if interrupted else int(self.counters[O_STATUS])
        if self.failure:
            code = STATUS_FAILED
        k_end = int(self.counters[O_STEP])
        metrics = summarize(self.acc, k_end * self.h, self.run_arrays.n_rotors)
        if self.whole:
            m = self.kept
            m_env = m if self.le > 1 else 0
            log_t, log_x, log_sig, log_min, log_max, log_mean = (
                a[:k] for a, k in zip(self.logs, (m, m, m, m_env, m_env, m_env), strict=True)
            )
        elif len(self.parts) == 1:
            log_t, log_x, log_sig, log_min, log_max, log_mean = self.parts[0]
        elif self.parts:
            log_t, log_x, log_sig, log_min, log_max, log_mean = (
                np.concatenate(arrays) for arrays in zip(*self.parts, strict=True)
            )
        else:
            log_t, log_x, log_sig, log_min, log_max, log_mean = (a[:0] for a in self.logs)
        result = SimulationResult(
            scenario=self.scenario,
            time=log_t,
            states=log_x[:, :N_PLANT],
            controller_states=controller_state_block(self.scenario.controller, log_x),
            rotor_states=log_x[:, ROTOR_OFFSET:N_STATE],
            signals=log_sig,
            status=STATUS_NAMES[code],
            status_code=code,
            t_end=k_end * self.h,
            message=status_message(code, k_end, self.h, self.failure),
            metrics=metrics,
            signal_min=log_min if self.le > 1 else None,
            signal_max=log_max if self.le > 1 else None,
            signal_mean=log_mean if self.le > 1 else None,
            log_file=None if self.writer is None else self.writer.path,
            log_stride=self.stride,
        )
        if self.writer is not None:
            self.writer.close(result)
            self.writer = None
        return result


def closed_loop_derivative(scenario: Scenario, seed: int | None = None):
    """``(f, x0)``: ``f(t, x) -> dx/dt`` of the closed loop and its initial state, prepared as
    the simulator prepares them (for scipy's solve_ivp in tests)."""
    run = compile_run(scenario, seed)
    model = run.model
    x0, ws = run.kernel_module.initialise(run.x0, model)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        return run.kernel_module.rhs_only(float(t), np.ascontiguousarray(x, dtype=float), model, ws)

    return f, x0
