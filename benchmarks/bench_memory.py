"""Peak memory of one 100 s, 1 kHz paper run with full logging and with metrics only.

Usage::

    python benchmarks/bench_memory.py [--json memory.json]

Two measurements per logging setting (``log_every`` = 1: every step; 10: the shipped 100 Hz
log; 0: metrics only):

* **tracemalloc** (in this process, after a warm-up run): the peak of the memory Python and
  numpy allocate during one :func:`rotorsmc.simulate` call. The log buffers are numpy arrays
  allocated before the kernel runs, so they are counted; the kernel's own scratch arrays
  (a few kB, allocated by numba) are not.
* **resident set size**, in a fresh subprocess per setting: the growth of the current RSS
  (``/proc/self/statm``, result still held) over one run, after a 1 s warm-up run has loaded
  the kernel, and the process's peak RSS (``getrusage`` maxrss) before and after the run.
  This is what the OS sees, numba's allocations included.

The expected size of a full log is (n + 2) samples x (31 states + 50 signals + time) x 8 B
(~63 MiB for 100 001 samples): the result keeps views of the buffers, so the 31-state buffer
also holds the controller, filter and rotor states.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tracemalloc

from _machine import common_arguments, start

from rotorsmc import paper_scenario, simulate
from rotorsmc.conventions import N_SIGNALS, N_STATE

MIB = 1024.0 * 1024.0

CHILD = r"""
import json, os, resource, sys
from rotorsmc import paper_scenario, simulate
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
sc = paper_scenario("pd")
simulate(sc.replace(duration=1.0), log_every=0)  # load the kernel, touch the code pages
peak0, now0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, rss()
res = simulate(sc, log_every=int(sys.argv[1]))
peak1, now1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, rss()
print("RESULT " + json.dumps({"peak_before": peak0, "peak_after": peak1, "rss_before": now0,
                              "held_growth": now1 - now0, "samples": int(res.time.size)}))
"""


def rss_growth(log_every: int) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(log_every)], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise RuntimeError(f"child process failed:\n{proc.stderr}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT ") :])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=1)
    parser.add_argument("--log-every", type=int, nargs="+", default=[1, 10, 0])
    args = parser.parse_args(argv)
    report = start("bench_memory", "peak memory of one 100 s paper run")
    sc = paper_scenario("pd")
    simulate(sc.replace(duration=1.0), log_every=0)  # warm-up: load the kernel
    for le in args.log_every:
        what = "metrics only" if le == 0 else f"log_every={le}"
        tracemalloc.start()
        res = simulate(sc, log_every=le)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        samples = res.time.size
        expected = (sc.n_steps // le + 2) * (N_STATE + N_SIGNALS + 1) * 8 if le else 0
        report.add(
            f"{what}: tracemalloc peak",
            peak / MIB,
            "MiB",
            f"{samples} samples logged; log buffers {expected / MIB:.1f} MiB",
        )
        del res
        grown = rss_growth(le)
        report.add(
            f"{what}: RSS held by the result (fresh process)",
            grown["held_growth"] / MIB,
            "MiB",
            f"RSS {grown['rss_before'] / MIB:.0f} MiB before the run",
        )
        report.add(
            f"{what}: peak RSS of that process",
            grown["peak_after"] / MIB,
            "MiB",
            f"{grown['peak_before'] / MIB:.0f} MiB before the run: importing and loading "
            "the kernels peak higher than a run",
        )
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
