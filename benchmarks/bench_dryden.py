"""The cost of a Dryden turbulence term: the 100 s paper PD run with and without one.

Usage::

    python benchmarks/bench_dryden.py [--repeats 11] [--json dryden.json]

The paper scenario (``scenarios/paper.toml``, PD, its log every 10th step) and the same with
the light Dryden term of ``scenarios/dryden.toml`` added to its disturbances (drag 0.1 1/s,
10 m, a 5 m/s mean wind along x), each flown once untimed (the kernels load or compile), then
``repeats`` times each, interleaved, in one process. Each run is the whole
:func:`rotorsmc.simulate` call: for the Dryden run that includes drawing its 100 002 x 3 gust
samples (5 normals and the 5-state recursion per step, docs/dryden.md) window by window.
Wall time and process CPU time: on a shared machine the CPU time is the steadier figure.
"""

from __future__ import annotations

import argparse
import statistics
from functools import partial
from pathlib import Path

from _machine import add_mean_times, common_arguments, interleaved, start

import rotorsmc
from rotorsmc.disturbance import Disturbances, Dryden
from rotorsmc.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def scenarios() -> tuple[object, object]:
    """(the paper PD scenario, the same with a light Dryden term added)."""
    base = load_scenario(ROOT / "scenarios" / "paper.toml")
    d = base.disturbances
    term = Dryden(0.1, "light", 10.0, mean_wind=(5.0, 0.0, 0.0))
    terms = Disturbances((*d.terms, term), d.scale, d.seed, d.label, preset_terms=d.preset_terms)
    return base, base.replace(disturbances=terms)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=11)
    args = parser.parse_args(argv)
    report = start("bench_dryden", "the 100 s paper PD run with and without a Dryden term")
    cases = dict(zip(("paper", "paper + dryden"), scenarios(), strict=True))
    wall, cpu = interleaved(
        {k: partial(rotorsmc.simulate, sc) for k, sc in cases.items()}, args.repeats
    )
    for what, table in (("wall", wall), ("CPU", cpu)):
        add_mean_times(report, table, what)
        ratio = statistics.mean(table["paper + dryden"]) / statistics.mean(table["paper"])
        report.add(f"with / without dryden: {what} time, ratio of means", ratio, "x")
        fastest = min(table["paper + dryden"]) / min(table["paper"])  # the least disturbed
        report.add(f"with / without dryden: {what} time, ratio of minima", fastest, "x")
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
