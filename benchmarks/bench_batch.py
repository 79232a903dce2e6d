"""Batches of 64, 512 and 4096 paper-scenario variants on 1 and on all cores.

Usage::

    python benchmarks/bench_batch.py [--sizes 64 512 4096] [--duration 10] [--repeats 2]
                                     [--controller pd] [--json batch.json]

Each batch holds variants of the paper scenario flown by one controller: run ``i`` has its own
disturbance seed (spawned from one SeedSequence), a disturbance scale between 0.5 and 1.5 and
a true mass between -10 % and +10 % of the nominal one. To keep the 4096-run case to about a
minute per repeat on a 2-core machine, every run is ``--duration`` s long (default 10 s of
simulated time, 10 000 steps at h = 1 ms) instead of the paper's 100 s; the per-step cost does
not depend on the duration.

Each batch is timed as one :func:`rotorsmc.batch.simulate_batch` call (laying out the
scenarios, the parallel kernel and building the results), metrics only, with ``threads`` = 1,
then 2, 4, ... up to the machine's cores. The figure is vehicle-steps per second: the steps
all runs of the batch really took (a run that diverges stops early) divided by the best wall
time. The scaling is that figure on all cores over the figure on one core.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numba
import numpy as np
from _machine import Timing, common_arguments, start

from rotorsmc import paper_scenario
from rotorsmc.batch import simulate_batch, spawn_seeds
from rotorsmc.scenario import Uncertainty
from rotorsmc.simulation import compile_run

ROOT_SEED = 2024


def variants(controller: str, n: int, duration: float) -> list:
    """``n`` variants of the paper scenario: disturbance scale and true mass vary per run."""
    base = paper_scenario(controller).replace(duration=duration, log_every=0)
    scales = np.linspace(0.5, 1.5, 11)
    masses = np.linspace(-0.1, 0.1, 7)
    out = []
    for i in range(n):
        dist = dataclasses.replace(base.disturbances, scale=float(scales[i % scales.size]))
        out.append(
            base.replace(
                disturbances=dist, uncertainty=Uncertainty(mass=float(masses[i % masses.size]))
            )
        )
    return out


def thread_counts() -> list[int]:
    """1, 2, 4, ... and the machine's thread count."""
    top = numba.config.NUMBA_NUM_THREADS
    out = [1]
    while out[-1] * 2 < top:
        out.append(out[-1] * 2)
    if top > 1:
        out.append(top)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=2)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 512, 4096])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--controller", default="pd", help="pd | ismc | rc | rc-designed")
    args = parser.parse_args(argv)
    report = start("bench_batch", "batched runs of the paper scenario, 1 and all cores")
    threads = thread_counts()
    report.note(
        f"{args.controller}, {args.duration:g} s per run at h = 1 ms; "
        f"thread counts {threads}; best of {args.repeats}"
    )

    # Load (or compile) the parallel kernel before timing anything.
    simulate_batch(variants(args.controller, 2, 0.01), seed=ROOT_SEED)

    for n in args.sizes:
        scs = variants(args.controller, n, args.duration)
        h = scs[0].step
        seeds = spawn_seeds(ROOT_SEED, n)
        start_prep = time.perf_counter()
        for sc, s in zip(scs, seeds, strict=True):
            compile_run(sc, s)
        prep = time.perf_counter() - start_prep
        # Thread counts alternate within each repeat, so that a burst of load on a shared
        # machine does not fall on one thread count only.
        times = {nt: [] for nt in threads}
        results = {}
        for _ in range(max(args.repeats, 1)):
            for nt in threads:
                t0 = time.perf_counter()
                results[nt] = simulate_batch(scs, seed=ROOT_SEED, threads=nt)
                times[nt].append(time.perf_counter() - t0)
        per_thread = {}
        for nt in threads:
            timing, res = Timing(tuple(times[nt])), results[nt]
            steps = int(np.rint(res.t_end / h).sum())
            diverged = sum(s != "completed" for s in res.status)
            rate = steps / timing.best
            per_thread[nt] = rate
            report.add(
                f"batch of {n}, {nt} thread{'s' if nt > 1 else ''}: vehicle-steps per second",
                rate,
                "vehicle-steps/s",
                f"best {timing.best:.2f} s, median {timing.median:.2f} s for {steps} steps"
                + (f"; {diverged} runs diverged" if diverged else ""),
            )
        report.add(
            f"batch of {n}: laying out the scenarios (compile_run)",
            prep,
            "s",
            f"{prep / n * 1e3:.2f} ms per run, inside every timing above",
        )
        if len(threads) > 1:
            top = threads[-1]
            report.add(
                f"batch of {n}: scaling {top} threads / 1 thread",
                per_thread[top] / per_thread[1],
                "x",
            )
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
