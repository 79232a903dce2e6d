"""First-call time of a fresh process: numba's disk cache cold, then warm.

Usage::

    python benchmarks/bench_compile.py [--repeats 3] [--json compile.json]

Every kernel of rotorsmc is a module-level ``@njit(cache=True)`` function, composed by integer
kind codes rather than first-class function arguments, so a new process loads machine code
from numba's disk cache instead of compiling it (see docs/performance.md). This script measures
that, each case in a fresh ``python`` subprocess:

* **cold**: ``NUMBA_CACHE_DIR`` points at an empty temporary folder, so everything compiles;
* **warm**: a second (third, ...) fresh process with the same folder loads the cache.

In each process it times ``import rotorsmc``, loading the paper scenario, the first
:func:`rotorsmc.simulate` (PD, 100 s, metrics only: compile or load, then the 0.1 s run), the
second one (the run alone), the first run of ISMC and of the RC (the same kernel: nothing new
to compile), and the first and second :func:`rotorsmc.batch.simulate_batch` (the parallel
kernel is a separate compiled function). The process's whole wall time, interpreter start
included, is measured from outside.

Why kind codes: ``--composition`` (on by default) also runs a toy closed loop two ways, each
in three fresh processes sharing one empty cache: with the control law selected by an integer
kind code inside the kernel (rotorsmc's composition), and with the law passed to the kernel as
a first-class function argument. It reports the first-call time of each process and how many
cache entries each way left behind: a way that writes new entries in every process is
recompiling in every process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import common_arguments, start

CHILD = r"""
import json, time
t0 = time.perf_counter()
import rotorsmc
from rotorsmc import paper_scenario, simulate
from rotorsmc.batch import simulate_batch
t_import = time.perf_counter() - t0
cpu = {}
def timed(fn, name=None):
    t, c = time.perf_counter(), time.process_time()
    fn()
    if name:
        cpu[name] = time.process_time() - c  # this process's CPU: the compile's own work
    return time.perf_counter() - t
out = {"import": t_import}
scs = {}
out["load_scenario"] = timed(lambda: scs.update(pd=paper_scenario("pd")))
scs["ismc"] = paper_scenario("ismc")
scs["rc"] = paper_scenario("rc")
out["first_run"] = timed(lambda: simulate(scs["pd"], log_every=0), "first_run")
out["second_run"] = timed(lambda: simulate(scs["pd"], log_every=0))
out["first_run_ismc"] = timed(lambda: simulate(scs["ismc"], log_every=0), "first_run_ismc")
out["first_run_rc"] = timed(lambda: simulate(scs["rc"], log_every=0), "first_run_rc")
short = [scs["pd"].replace(duration=1.0, log_every=0)] * 2
out["first_batch"] = timed(lambda: simulate_batch(short, seed=0), "first_batch")
out["second_batch"] = timed(lambda: simulate_batch(short, seed=0))
out.update({f"cpu_{k}": v for k, v in cpu.items()})
print("RESULT " + json.dumps(out))
"""

TOY = r"""
import math
from numba import njit

@njit(cache=True)
def pd_law(e1, e2):
    return -(2.0 * e1 + e2)

@njit(cache=True)
def smc_law(e1, e2):
    s = 0.5 * e1 + e2
    return -(2.0 * e1 + e2) - 0.1 * (1.0 if s > 0.0 else -1.0)

@njit(cache=True)
def law_by_kind(kind, e1, e2):
    if kind == 0:
        return pd_law(e1, e2)
    return smc_law(e1, e2)

@njit(cache=True)
def run_kind(kind, n, h):
    x, v = 1.0, 0.0
    for k in range(n):
        u = law_by_kind(kind, x, v)
        x, v = x + h * v, v + h * (u + 0.01 * math.cos(k * h))
    return x

@njit(cache=True)
def run_function_argument(law, n, h):
    x, v = 1.0, 0.0
    for k in range(n):
        u = law(x, v)
        x, v = x + h * v, v + h * (u + 0.01 * math.cos(k * h))
    return x
"""

TOY_CHILD = r"""
import sys, time
import numba
import toy_composition as toy
t = time.perf_counter()
if sys.argv[1] == "kind":
    toy.run_kind(0, 10, 1e-3), toy.run_kind(1, 10, 1e-3)
else:
    toy.run_function_argument(toy.pd_law, 10, 1e-3)
    toy.run_function_argument(toy.smc_law, 10, 1e-3)
print("RESULT", time.perf_counter() - t)
"""

LABELS = {
    "import": "import rotorsmc",
    "load_scenario": "load the paper scenario",
    "first_run": "first simulate() (PD, 100 s)",
    "second_run": "second simulate() (the run alone)",
    "first_run_ismc": "first ISMC simulate() after PD",
    "first_run_rc": "first RC simulate() after PD",
    "first_batch": "first simulate_batch() (2 runs of 1 s)",
    "second_batch": "second simulate_batch()",
    "process": "whole process (interpreter start to exit)",
    "cpu_first_run": "CPU time of the first simulate() (the compile's work, whatever the load)",
    "cpu_first_run_ismc": "CPU time of the first ISMC simulate()",
    "cpu_first_run_rc": "CPU time of the first RC simulate()",
    "cpu_first_batch": "CPU time of the first simulate_batch()",
}


def sources_stamp() -> float:
    """Latest modification time of rotorsmc's source files (numba's cache is keyed on them)."""
    import rotorsmc

    return max(f.stat().st_mtime for f in Path(rotorsmc.__file__).parent.glob("*.py"))


def child(cache_dir: str | None) -> dict:
    """Run :data:`CHILD` in a fresh interpreter; its timings plus the process wall time."""
    env = dict(os.environ)
    for name in ("ROTORSMC_CACHE_DIR", "ROTORSMC_KERNEL"):  # the defaults: kernels in the cache
        env.pop(name, None)
    if cache_dir is None:
        env.pop("NUMBA_CACHE_DIR", None)
    else:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=False
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"child process failed:\n{proc.stderr}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    out = json.loads(line[len("RESULT ") :])
    out["process"] = wall
    return out


def composition(report, processes: int = 3) -> None:
    """The toy loop with a kind code and with a function argument, in fresh processes."""
    with tempfile.TemporaryDirectory(prefix="rotorsmc-composition-") as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        (src / "toy_composition.py").write_text(TOY)
        cache = Path(tmp) / "cache"
        path = os.pathsep.join(p for p in (str(src), os.environ.get("PYTHONPATH")) if p)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=path)
        for mode, entry in (("kind", "run_kind"), ("function", "run_function_argument")):
            times = []
            for _ in range(processes):
                proc = subprocess.run(
                    [sys.executable, "-c", TOY_CHILD, mode],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                )
                line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
                times.append(float(line.split()[1]))
            entries = len(list(cache.rglob(f"toy_composition.{entry}-*.nbc")))
            label = "kind code" if mode == "kind" else "first-class function argument"
            report.add(
                f"toy loop, {label}: first calls of process 1 .. {processes}",
                times[0],
                "s",
                ", ".join(f"{t:.3f} s" for t in times),
            )
            report.add(
                f"toy loop, {label}: cache entries after {processes} processes",
                entries,
                "",
                f"for 2 laws; {'loaded' if entries <= 2 else 'recompiled'} in later processes",
            )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=3)
    parser.add_argument(
        "--no-composition", action="store_true", help="skip the kind-code vs function-argument toy"
    )
    args = parser.parse_args(argv)
    report = start("bench_compile", "first call in a fresh process, cold and warm numba cache")
    stamp = sources_stamp()
    with tempfile.TemporaryDirectory(prefix="rotorsmc-numba-cache-") as cache:
        print("cold cache (everything compiles):", flush=True)
        cold = child(cache)
        for key, label in LABELS.items():
            report.add(f"cold cache: {label}", cold[key], "s")
        warm_runs = [child(cache) for _ in range(max(args.repeats, 1))]
    print(f"warm cache (best of {len(warm_runs)} fresh processes):", flush=True)
    for key, label in LABELS.items():
        vals = [w[key] for w in warm_runs]
        report.add(
            f"warm cache: {label}", min(vals), "s", f"best of {len(vals)}, worst {max(vals):.3g} s"
        )
    report.note(
        "the first run's time minus the second run's is the compile (cold) or "
        "cache-load (warm) time"
    )
    report.add(
        "cold cache: compile time of the single-run kernel",
        cold["first_run"] - cold["second_run"],
        "s",
    )
    report.add(
        "cold cache: compile time of the batch kernel",
        cold["first_batch"] - cold["second_batch"],
        "s",
    )
    if sources_stamp() != stamp:
        report.note(
            "rotorsmc's source files changed during the measurement, so numba "
            "recompiled in some 'warm' processes: rerun for valid warm figures"
        )
    best = min(warm_runs, key=lambda w: w["first_run"])
    report.add(
        "warm cache: load time of the single-run kernel",
        best["first_run"] - best["second_run"],
        "s",
    )
    if not args.no_composition:
        print("composition (toy loop, 3 fresh processes per way, one shared empty cache):")
        composition(report)
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
