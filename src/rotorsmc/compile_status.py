"""Will the simulation kernels compile in this process? Told cheaply, without compiling.

A cold first run (an empty or stale cache: a fresh install, a new composition of parts, or an
edit of a compiled source, which :mod:`rotorsmc._numba_cache` stamps into every cached kernel)
compiles the closed loop for ~15 s before the first step. :func:`kernel_status` tells whether
``run_one`` (one run) or ``run_batch`` (batches and sweeps) of the kernel that flies a scenario
(:mod:`rotorsmc.kernel_variants`) is already compiled in this process, will load from numba's
disk cache, or must compile, by reading the dispatcher's cache index (the same file, stamp and
key that numba checks when it loads: the index file of the dispatcher's ``_cache``, its source
stamp, and an entry for this machine's code generator and the function's bytecode whose data
file exists). Reading it takes well under a millisecond; anything unexpected gives
``"unknown"``, and then nothing is said.

:func:`notice_if_compiling` prints the one line before a compile;
:func:`compile_kernels` compiles (or loads) them now, so that a progress display can count the
compile as its own step, and so that the workers of a sweep load what this process compiled
instead of each compiling it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TextIO

from ._numba_cache import dispatcher_state as _state  # ready, cached, compile or unknown

__all__ = [
    "COMPILE_SECONDS",
    "KERNELS",
    "KernelStatus",
    "compile_estimate",
    "compile_kernels",
    "kernel_status",
    "notice_if_compiling",
]

KERNELS = {"single": "run_one", "batch": "run_batch"}
"""The entry points, by what they run: one scenario (``simulate``) or a batch (sweeps,
the study's sensitivity runs). ``run_batch`` calls ``run_one``, so a batch needs both."""

COMPILE_SECONDS = {"run_one": 15.0, "run_batch": 8.0}
"""Seconds a compile of each dispatcher of a kernel specialised to one run takes with an
empty cache on this project's 2-core machine, idle (AMD EPYC, numba 0.68, 2026-12-21,
``benchmarks/bench_compile.py``: the paper's PD kernel 13.7 s, ISMC's 14.7 s, the RC's 16.3 s;
the first batch after it 7.4 s). ``run_one`` (the closed loop, shared
by both entry points) is most of it."""
GENERAL_COMPILE_SECONDS = {"run_one": 45.0, "run_batch": 12.0}
"""The same for the general kernel (every built-in kind; ``ROTORSMC_KERNEL=general``)."""

NOTICE_MIN_SECONDS = 5.0
"""A compile expected to take less than this is not announced."""


@dataclass(frozen=True)
class KernelStatus:
    """What calling an entry point would do in this process.

    Attributes
    ----------
    kernel : str
        ``"single"`` or ``"batch"`` (:data:`KERNELS`).
    state : str
        ``"ready"`` (compiled or loaded in this process already), ``"cached"`` (will load from
        the disk cache), ``"compile"`` (will compile) or ``"unknown"``.
    seconds : float or None
        Estimated compile time, s (0 unless ``"compile"``; None when ``"unknown"``).
    cache_path : str or None
        The folder of the dispatcher's cache files.
    """

    kernel: str
    state: str
    seconds: float | None
    cache_path: str | None


def _default_scenarios():
    from .scenario import paper_scenario

    return [paper_scenario()]


def _kernel_module(scenario=None, kernel_policy: str | None = None):
    """The kernel module that flies ``scenario`` (default: the paper's PD scenario) under
    ``kernel_policy`` (default: ``ROTORSMC_KERNEL``)."""
    from .kernel_variants import kernel_for

    return kernel_for(_default_scenarios()[0] if scenario is None else scenario, kernel_policy)


def _seconds(module, name: str) -> float:
    from .compiled import runner

    return (GENERAL_COMPILE_SECONDS if module is runner else COMPILE_SECONDS)[name]


def _dispatcher(name: str, module=None):
    if module is None:
        module = _kernel_module()
    return getattr(module, name)


def kernel_status(
    kernel: str = "single", scenario=None, kernel_policy: str | None = None
) -> KernelStatus:
    """Whether the entry point ``kernel`` (``"single"`` or ``"batch"``) of the kernel that
    flies ``scenario`` (default: the paper's PD scenario) compiles if called now.

    Cheap (reads the cache's index files, compiles nothing). Conservative: only a cache
    entry that numba would load counts as cached; anything unexpected is ``"unknown"``.
    """
    if kernel not in KERNELS:
        from .errors import ConfigError

        raise ConfigError("kernel", kernel, f"must be one of {list(KERNELS)}")
    module = _kernel_module(scenario, kernel_policy)
    name = KERNELS[kernel]
    entry = _dispatcher(name, module)
    state = _state(entry)
    path = getattr(getattr(entry, "_cache", None), "_cache_path", None)
    if state in ("ready", "cached"):
        return KernelStatus(kernel, state, 0.0, path)
    if state == "unknown":
        return KernelStatus(kernel, state, None, path)
    seconds = _seconds(module, name)
    if name != "run_one":  # a batch also compiles the closed loop, unless that is at hand
        inner = _state(_dispatcher("run_one", module))
        if inner == "unknown":
            return KernelStatus(kernel, "unknown", None, path)
        seconds += 0.0 if inner in ("ready", "cached") else _seconds(module, "run_one")
    return KernelStatus(kernel, state, seconds, path)


def _distinct(scenarios, kernel_policy: str | None = None) -> list:
    """One scenario per distinct kernel of ``scenarios`` (default: the paper's PD)."""
    if scenarios is None:
        return _default_scenarios()
    seen, out = set(), []
    for sc in scenarios:
        key = id(_kernel_module(sc, kernel_policy))
        if key not in seen:
            seen.add(key)
            out.append(sc)
    return out


def compile_estimate(
    kernels: Iterable[str] = ("single",), scenarios=None, kernel_policy: str | None = None
) -> float | None:
    """Seconds of compiling before the entry points ``kernels`` can run the ``scenarios``
    (default: the paper's PD scenario): 0 if none compiles, None if that cannot be told.
    Each kernel's ``run_one`` is counted once: its entry points share it."""
    total = 0.0
    for sc in _distinct(scenarios, kernel_policy):
        module = _kernel_module(sc, kernel_policy)
        closed_loop = False  # whether run_one, which every entry point needs, compiles
        for k in kernels:
            st = kernel_status(k, sc, kernel_policy)
            if st.state == "unknown":
                return None
            if st.state == "compile":
                name = KERNELS[k]
                if name != "run_one":
                    total += _seconds(module, name)
                closed_loop = (
                    closed_loop or name == "run_one" or st.seconds > _seconds(module, name)
                )
        total += _seconds(module, "run_one") if closed_loop else 0.0
    return total


def _rounded(seconds: float) -> int:
    return int(5 * round(seconds / 5)) if seconds >= 10 else int(round(seconds))


def notice_if_compiling(
    stream: TextIO | None = None,
    *,
    kernels: Iterable[str] = ("single",),
    scenarios=None,
    kernel_policy: str | None = None,
) -> bool:
    """Print one line on ``stream`` (default ``sys.stderr``) if running ``kernels`` on the
    ``scenarios`` is going to compile for :data:`NOTICE_MIN_SECONDS` or more; return whether
    it printed.

    ``rotorsmc: compiling the simulation kernels, first run only, about 20 s``
    """
    seconds = compile_estimate(tuple(kernels), scenarios, kernel_policy)
    if seconds is None or seconds < NOTICE_MIN_SECONDS:
        return False
    out = sys.stderr if stream is None else stream
    print(
        f"rotorsmc: compiling the simulation kernels, first run only, about {_rounded(seconds)} s",
        file=out,
        flush=True,
    )
    return True


def compile_kernels(kernels: Iterable[str] = ("single",), scenarios=None) -> float:
    """Compile (or load from the cache) the entry points ``kernels`` of the kernels that fly
    ``scenarios`` (default: the paper's PD scenario) now; return the seconds.

    Runs one step of each scenario through each (``simulate``, ``simulate_batch``): the
    signature of every run of a kernel is the same, so the runs that follow reuse it. A no-op
    when they are ready.
    """
    kernels = tuple(kernels)
    t0 = time.perf_counter()
    ran = False
    for sc in _distinct(scenarios):
        pending = [k for k in kernels if kernel_status(k, sc).state != "ready"]
        if not pending:
            continue
        ran = True
        one_step = sc.replace(duration=sc.step, log_every=0)
        for k in pending:
            if k == "single":
                from .simulation import simulate

                simulate(one_step)
            else:
                from .batch import simulate_batch

                simulate_batch([one_step])
    return time.perf_counter() - t0 if ran else 0.0
