"""The cost of sensing and of a digital controller: the 100 s paper PD run under each.

Usage::

    python benchmarks/bench_sensing.py [--repeats 11] [--json sensing.json]

The paper scenario (``scenarios/paper.toml``, PD, its log every 10th step) flown with ideal
sensing (the paper), the ``mocap`` preset, the ``imu-gnss`` preset, and ideal sensing with a
5 ms digital controller (``[controller] sample_period = 0.005``), each once untimed (the
kernels load or compile), then ``repeats`` times each, interleaved, in one process. Each run is
the whole :func:`rotorsmc.simulate` call: for a sensing run that includes drawing its sensors'
noise (docs/sensing.md). Wall time and process CPU time: on a shared machine the CPU time is
the steadier figure. The issue's bound: mocap <= 1.3 x the ideal run.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

from _machine import common_arguments, start

import rotorsmc
from rotorsmc.scenario import load_scenario
from rotorsmc.sensing import sensing_preset

ROOT = Path(__file__).resolve().parents[1]


def scenarios() -> dict[str, object]:
    base = load_scenario(ROOT / "scenarios" / "paper.toml")
    digital = dataclasses.replace(base.controller, sample_period=0.005)
    return {
        "ideal": base,
        "mocap": base.replace(sensing=sensing_preset("mocap")),
        "imu-gnss": base.replace(sensing=sensing_preset("imu-gnss")),
        "ideal, 5 ms digital PD": base.replace(controller=digital),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=11)
    args = parser.parse_args(argv)
    report = start("bench_sensing", "the 100 s paper PD run under sensing presets")
    cases = scenarios()
    for sc in cases.values():
        rotorsmc.simulate(sc)
    wall = {k: [] for k in cases}
    cpu = {k: [] for k in cases}
    for _ in range(args.repeats):
        for name, sc in cases.items():
            t0, c0 = time.perf_counter(), time.process_time()
            rotorsmc.simulate(sc)
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    for what, table in (("wall", wall), ("CPU", cpu)):
        for name, v in table.items():
            report.add(
                f"{name}: {what} time per run (mean)",
                statistics.mean(v) * 1e3,
                "ms",
                f"{len(v)} runs, median {statistics.median(v) * 1e3:.1f} ms, "
                f"min {min(v) * 1e3:.1f} ms",
            )
        for name in list(cases)[1:]:
            ratio = statistics.mean(table[name]) / statistics.mean(table["ideal"])
            report.add(f"{name} / ideal: {what} time, ratio of means", ratio, "x")
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
