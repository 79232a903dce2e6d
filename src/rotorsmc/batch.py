"""Batched simulation: many scenario variants through the same compiled kernel, in parallel.

One implementation serves single and batched runs: :func:`simulate_batch` lays each variant out
with :func:`rotorsmc.simulation.compile_run`, stacks the arrays along a leading axis and calls
:func:`rotorsmc.compiled.runner.run_batch`, which runs :func:`~rotorsmc.compiled.runner.run_one`
(the very function :func:`rotorsmc.simulate` uses) over the runs with numba's ``prange``. Run
``i`` of a batch therefore gives bit for bit the numbers of the same run done alone with the
same seed.

Seeds: with ``seed`` given, run ``i`` draws its disturbances from child ``i`` of
``SeedSequence(seed)`` (:func:`spawn_seeds`); without it, each scenario uses its own
``disturbances.seed``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from . import _numba_cache
from .compiled.run_model import N_COUNTERS, O_LOGGED, O_STATUS, O_STEP, RunModel, model_at
from .conventions import N_PLANT, N_SIGNALS
from .errors import ConfigError
from .integrator import get_integrator
from .kernel_variants import kernels_for
from .metrics import N_ACC, high_pass_alpha, summarize
from .plugins import plugin_parts
from .reference_model.runner import plugin_failure
from .results import STATUS_FAILED, STATUS_NAMES
from .scenario import Scenario
from .simulation import (
    BACKENDS,
    CHUNK_STEPS,
    DEFAULT_LOG_BUDGET,
    CompiledRun,
    _CompiledRunner,
    compile_run,
    log_bytes,
    simulate,
    status_message,
)


def spawn_seeds(seed: int | np.random.SeedSequence, n: int) -> list[np.random.SeedSequence]:
    """``n`` independent child seeds of one root (Gymnasium/numpy practice).

    An int root gives the same children on every call. A ``SeedSequence`` root is numpy's
    stateful object: each call spawns its next ``n`` children, so reuse an int (or the
    returned children) to repeat a batch bit for bit.
    """
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    return root.spawn(n)


@dataclass(frozen=True)
class BatchResult:
    """Per-run outcomes of a batch.

    ``status`` ("completed"/"diverged"), ``t_end`` (s), ``messages`` and ``metrics`` (one dict
    per run, as :attr:`SimulationResult.metrics`). With traces requested: ``time`` (n_log,) s,
    ``states`` (runs, n_log, 12), ``signals`` (runs, n_log, Sig.N) and ``n_logged`` (runs,):
    entries past ``n_logged[i]`` are zeros (a diverged run logs fewer samples).
    """

    status: tuple[str, ...]
    status_code: np.ndarray
    t_end: np.ndarray
    messages: tuple[str, ...]
    metrics: tuple[dict, ...]
    time: np.ndarray | None = None
    states: np.ndarray | None = None
    signals: np.ndarray | None = None
    n_logged: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.status)

    def metric(self, name: str) -> np.ndarray:
        """One metric across the runs."""
        return np.array([m[name] for m in self.metrics])

    def records(self) -> list[dict]:
        """One flat dict per run: status, t_end, message and every metric."""
        return [
            {"status": s, "t_end": float(t), "message": msg, **m}
            for s, t, msg, m in zip(
                self.status, self.t_end, self.messages, self.metrics, strict=True
            )
        ]


def _stack(runs: list[CompiledRun]) -> tuple[np.ndarray, RunModel]:
    """(initial states, the RunModel of every run's fields stacked along a new axis 0): kind
    codes as an int64 array, arrays zero-padded to the largest run's shape (plug-in parameters,
    rotor counts, disturbance rows and tables differ from run to run; the padding is never
    read)."""
    fields = {}
    for name in RunModel._fields:
        values = [getattr(r.model, name) for r in runs]
        if np.ndim(values[0]) == 0:
            fields[name] = np.array(values, dtype=np.int64)
        else:
            fields[name] = _padded([np.asarray(v) for v in values])
    return _padded([r.x0 for r in runs]), RunModel(**fields)


def _padded(arrays: list[np.ndarray]) -> np.ndarray:
    """``arrays`` stacked along a new axis 0, each zero-padded to the largest shape (plug-in
    parameters and states differ in size from run to run)."""
    shape = tuple(max(a.shape[d] for a in arrays) for d in range(arrays[0].ndim))
    out = np.zeros((len(arrays),) + shape, dtype=arrays[0].dtype)
    for i, a in enumerate(arrays):
        out[(i,) + tuple(slice(0, n) for n in a.shape)] = a
    return out


def _reference_batch(scenarios, seeds, log_every: int) -> BatchResult:
    """The batch on the reference model, one run after the other, laid out as the kernel's."""
    results = [
        simulate(sc, seed=None if seeds is None else seeds[i], log_every=log_every,
                 backend="reference")
        for i, sc in enumerate(scenarios)
    ]  # fmt: skip
    common = (
        tuple(r.status for r in results),
        np.array([r.status_code for r in results], dtype=np.int64),
        np.array([r.t_end for r in results]),
        tuple(r.message for r in results),
        tuple(r.metrics for r in results),
    )
    if log_every == 0:
        return BatchResult(*common)
    n_logged = np.array([r.time.size for r in results], dtype=np.int64)
    n_log = scenarios[0].n_steps // log_every + 2
    states = np.zeros((len(results), n_log, N_PLANT))
    signals = np.zeros((len(results), n_log, N_SIGNALS))
    for i, r in enumerate(results):
        states[i, : r.time.size] = r.states
        signals[i, : r.time.size] = r.signals
    longest = results[int(np.argmax(n_logged))].time
    time = np.zeros(n_log)
    time[: longest.size] = longest
    return BatchResult(*common, time, states, signals, n_logged)


@contextlib.contextmanager
def _threads(n: int | None):
    if n is None:
        yield
        return
    if n < 1 or n > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError("threads", n, f"must be in 1..{numba.config.NUMBA_NUM_THREADS}")
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(old)


SERIAL_FIRST_BATCH_STEPS = 20_000_000
"""A batch of at most this many steps in all (runs x steps: ~7 s on one core) whose kernel's
parallel entry point would compile now flies on one thread instead: that compile (~8-12 s)
costs more than the second core saves. The numbers are the same either way (tested)."""


def _fly_group(module, x0, models, h, n, tableau, log_every, g_log, g_acc, g_out, threads):
    """Fly the stacked runs of one kernel: in parallel (``run_batch``), or with ``threads =
    1`` each through ``run_one`` here, the single runs' compiled code (no parallel entry
    point to compile: ~10 s cold), on the same stacked arrays, so the same numbers. A small
    batch whose parallel entry point is not compiled yet (:data:`SERIAL_FIRST_BATCH_STEPS`)
    flies on one thread too."""
    if threads is None and x0.shape[0] * n <= SERIAL_FIRST_BATCH_STEPS:
        if _numba_cache.dispatcher_state(module.run_batch) == "compile":
            threads = 1
    if threads != 1:
        with _threads(threads):
            module.run_batch(x0, h, n, tableau, models, log_every, high_pass_alpha(h), g_log,
                             g_acc, g_out)  # fmt: skip
        return
    stages = tableau[1].size
    for j in range(x0.shape[0]):
        model = model_at.py_func(models, j)
        scratch = module.make_scratch.py_func(
            stages, model.disturbance_rows, model.plugin_sizes, model.sensing
        )
        module.run_one(
            x0[j], h, n, n, tableau, model, log_every, high_pass_alpha(h),
            tuple(a[j] for a in g_log), g_acc[j], g_out[j], scratch,
        )  # fmt: skip


def _fly_guarded(scenario, seed, log_every, module, j, g_log, g_acc, g_out) -> str:
    """Fly run ``j`` of a group alone, through the single runs' guarded runner, into row
    ``j`` of the group's arrays; the failure's message if a user's part raised, else ""."""
    runner = _CompiledRunner(scenario, seed, log_every, None, None, CHUNK_STEPS, module)
    result = runner.run()
    g_acc[j], g_out[j] = runner.acc, runner.counters
    if log_every > 0:
        m = result.time.size
        g_log[0][j, :m] = result.time
        g_log[1][j, :m, :N_PLANT] = result.states  # the part of the state a batch returns
        g_log[2][j, :m, : result.signals.shape[1]] = result.signals
        g_out[j, O_LOGGED] = m
    if result.status != "failed":
        return ""
    g_out[j, O_STATUS] = STATUS_FAILED
    return result.message


def simulate_batch(
    scenarios: Sequence[Scenario],
    *,
    seed: int | np.random.SeedSequence | None = None,
    seeds: Sequence[int | np.random.SeedSequence] | None = None,
    log_every: int = 0,
    threads: int | None = None,
    backend: str = "compiled",
    log_budget: int = DEFAULT_LOG_BUDGET,
    kernels: Sequence | None = None,
    kernel_policy: str | None = None,
) -> BatchResult:
    """Run every scenario (same duration, step and integrator) in parallel.

    ``seed`` spawns one child seed per run; ``seeds`` gives them explicitly; neither keeps each
    scenario's own seed. ``log_every`` > 0 also returns decimated traces. ``threads`` caps the
    numba threads for this call (default: all cores). ``backend="reference"`` runs each
    scenario in turn on the reference model (same results to rounding, slow). A batch whose
    logs would take more than ``log_budget`` bytes is refused (metrics-only batches take
    constant memory per run). ``kernels`` (one kernel module per scenario, from
    :func:`rotorsmc.kernel_variants.kernels_for`) flies the runs in kernels made for more
    scenarios than this batch's (a study's single runs and batches sharing one compile);
    ``kernel_policy`` (``"specialised"`` or ``"general"``, default ``ROTORSMC_KERNEL``) how
    the batch's kernel is made when ``kernels`` is not given.
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ConfigError("scenarios", [], "a batch needs at least one scenario")
    first = scenarios[0]
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ConfigError(f"scenarios[{i}]", type(sc).__name__, "must be a Scenario")
        for f in ("duration", "step", "integrator"):
            if getattr(sc, f) != getattr(first, f):
                raise ConfigError(
                    f"scenarios[{i}].{f}",
                    getattr(sc, f),
                    f"must equal the batch's {getattr(first, f)!r}",
                )
    if seed is not None and seeds is not None:
        raise ConfigError("seed", seed, "give either seed or seeds, not both")
    if seed is not None:
        seeds = spawn_seeds(seed, len(scenarios))
    if seeds is not None and len(seeds) != len(scenarios):
        raise ConfigError("seeds", len(seeds), f"must have one seed per run ({len(scenarios)})")
    if log_every < 0:
        raise ConfigError("log_every", log_every, "must be >= 0")
    if backend not in BACKENDS:
        raise ConfigError("backend", backend, f"must be one of {list(BACKENDS)}")
    if backend == "reference":
        return _reference_batch(scenarios, seeds, log_every)
    # One kernel for the batch's compositions (per set of plug-ins): one compile, not one per
    # composition.
    modules = kernels_for(scenarios, kernel_policy) if kernels is None else list(kernels)
    runs = [
        compile_run(sc, None if seeds is None else seeds[i], modules[i])
        for i, sc in enumerate(scenarios)
    ]
    b = len(runs)
    n = first.n_steps
    h = first.step
    ta, tb, tc = get_integrator(first.integrator).arrays()
    n_log = (n // log_every + 2) if log_every > 0 else 1
    if b * log_bytes(n, log_every) > log_budget:
        raise ConfigError(
            "log_every",
            log_every,
            f"{b} runs of {n} steps logged every {log_every} need "
            f"{b * log_bytes(n, log_every) / 1e9:.3g} GB of log, over the "
            f"{log_budget / 1e9:.3g} GB budget; log less often, run fewer at once or raise "
            "log_budget",
        )
    log_t = np.zeros((b, n_log))
    log_x = np.zeros((b, n_log, N_PLANT))
    log_sig = np.zeros((b, n_log, N_SIGNALS))
    acc = np.zeros((b, N_ACC))
    out = np.zeros((b, N_COUNTERS), dtype=np.int64)
    # Runs flown by the same kernel (the built-in one, or one generated per plug-in) go
    # through it together; the traces keep the built-in signals of every run.
    failures: dict[int, str] = {}  # run -> the message of a user's part that raised
    groups: dict[int, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault(id(r.kernel_module), []).append(i)
    for idx in groups.values():
        group = [runs[i] for i in idx]
        x0, models = _stack(group)
        nx, nsig = x0.shape[1], max(r.n_signals for r in group)
        g_log = (
            np.zeros((len(idx), n_log)),
            np.zeros((len(idx), n_log, nx)),
            np.zeros((len(idx), n_log, nsig)),
            *(np.zeros((len(idx), n_log, nsig)) for _ in range(3)),
        )
        g_acc = np.zeros((len(idx), N_ACC))
        g_out = np.zeros((len(idx), N_COUNTERS), dtype=np.int64)
        module = group[0].kernel_module
        try:
            _fly_group(module, x0, models, h, n, (ta, tb, tc), log_every, g_log, g_acc, g_out,
                       threads)  # fmt: skip
        except Exception as exc:  # noqa: BLE001 - a user's compiled part that raised
            if plugin_parts(scenarios[idx[0]]).empty or plugin_failure(exc) is None:
                raise  # rotorsmc's own error: not a run's outcome
            # Its runs again one by one through the single runs' guarded runner (the same
            # numbers as the batch's): the one that raises is a failed result, the others
            # are flown, and the batch goes on.
            for j, i in enumerate(idx):
                seed_i = None if seeds is None else seeds[i]
                failures_i = _fly_guarded(scenarios[i], seed_i, log_every, module, j, g_log,
                                          g_acc, g_out)  # fmt: skip
                if failures_i:
                    failures[i] = failures_i
        acc[idx], out[idx] = g_acc, g_out
        if log_every > 0:
            log_t[idx] = g_log[0]
            log_x[idx] = g_log[1][:, :, :N_PLANT]
            log_sig[idx] = g_log[2][:, :, :N_SIGNALS]
    codes = out[:, O_STATUS].copy()
    k_end = out[:, O_STEP]
    t_end = k_end * h
    metrics = tuple(summarize(acc[i], float(t_end[i]), runs[i].n_rotors) for i in range(b))
    messages = tuple(
        failures.get(i) or status_message(int(codes[i]), int(k_end[i]), h) for i in range(b)
    )
    status = tuple(STATUS_NAMES[int(c)] for c in codes)
    if log_every > 0:
        n_logged = out[:, O_LOGGED].copy()
        longest = int(np.argmax(n_logged))
        return BatchResult(
            status,
            codes,
            t_end,
            messages,
            metrics,
            log_t[longest],
            log_x,
            log_sig,
            n_logged,
        )
    return BatchResult(status, codes, t_end, messages, metrics)
