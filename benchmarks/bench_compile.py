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
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from _machine import common_arguments, start

CHILD = r"""
import json, time
t0 = time.perf_counter()
import rotorsmc
from rotorsmc import paper_scenario, simulate
from rotorsmc.batch import simulate_batch
t_import = time.perf_counter() - t0
def timed(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t
out = {"import": t_import}
scs = {}
out["load_scenario"] = timed(lambda: scs.update(pd=paper_scenario("pd")))
scs["ismc"] = paper_scenario("ismc")
scs["rc"] = paper_scenario("rc")
out["first_run"] = timed(lambda: simulate(scs["pd"], log_every=0))
out["second_run"] = timed(lambda: simulate(scs["pd"], log_every=0))
out["first_run_ismc"] = timed(lambda: simulate(scs["ismc"], log_every=0))
out["first_run_rc"] = timed(lambda: simulate(scs["rc"], log_every=0))
short = [scs["pd"].replace(duration=1.0, log_every=0)] * 2
out["first_batch"] = timed(lambda: simulate_batch(short, seed=0))
out["second_batch"] = timed(lambda: simulate_batch(short, seed=0))
print("RESULT " + json.dumps(out))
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
}


def child(cache_dir: str | None) -> dict:
    """Run :data:`CHILD` in a fresh interpreter; its timings plus the process wall time."""
    env = dict(os.environ)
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=3)
    args = parser.parse_args(argv)
    report = start("bench_compile", "first call in a fresh process, cold and warm numba cache")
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
    best = min(warm_runs, key=lambda w: w["first_run"])
    report.add(
        "warm cache: load time of the single-run kernel",
        best["first_run"] - best["second_run"],
        "s",
    )
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
