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
from functools import partial
from pathlib import Path

from _machine import add_mean_times, common_arguments, interleaved, start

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
    wall, cpu = interleaved(
        {k: partial(rotorsmc.simulate, sc) for k, sc in cases.items()}, args.repeats
    )
    for what, table in (("wall", wall), ("CPU", cpu)):
        add_mean_times(report, table, what)
        for name in list(cases)[1:]:
            ratio = statistics.mean(table[name]) / statistics.mean(table["ideal"])
            report.add(f"{name} / ideal: {what} time, ratio of means", ratio, "x")
            # the least disturbed run of each: the steadier figure where other work comes
            # and goes (a shared machine's speed can change between runs)
            fastest = min(table[name]) / min(table["ideal"])
            report.add(f"{name} / ideal: {what} time, ratio of minima", fastest, "x")
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
