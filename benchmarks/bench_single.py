"""One 100 s, 1 kHz run of the paper scenario per controller: wall time and steps per second.

Usage::

    python benchmarks/bench_single.py [--repeats 10] [--json single.json]

For PD, ISMC, the RC with the paper's gains and (when :mod:`rotorsmc.design.pipeline` exists) the
designed RC, the paper scenario (Table 1 vehicle, Table 2 trajectory, the paper's disturbances
with the zoh reading, Bogacki-Shampine at h = 1 ms, 100 000 steps) is run once untimed (numba
loads or compiles the kernel) and then ``repeats`` times. Each run is the whole
:func:`rotorsmc.simulate` call: compiling the scenario to arrays, the kernel (3 right-hand-side
evaluations per step, ~30 metrics accumulated at every step) and building the result.

``log_every=0`` keeps metrics only (the figure of the performance target: < 50 ms per run,
>= 2 M steps/s on one core); ``log_every=1`` logs every step (31 states and 50 signals,
~65 MB), ``log_every=10`` is the shipped scenario's 100 Hz log. The RC with the paper's gains
diverges at ~8.2 s under the zoh disturbances, so it is also timed without disturbances,
where it flies the full 100 s. ``steps/s`` counts the steps a run really took (t_end / h).

Then, PD with metrics only, the parts a user can change that change the cost: the other
readings of the random torques (``per_step``, ``band_limited``), the cosines of eq 49 alone,
no disturbances, and the Euler and RK4 tableaux (1 and 4 right-hand-side evaluations per step
against Bogacki-Shampine's 3: the difference gives the cost of one evaluation).
"""

from __future__ import annotations

import argparse
import importlib.util

from _machine import best_of, common_arguments, start

from rotorsmc import paper_scenario, simulate
from rotorsmc.disturbance import Cosine, Disturbances, paper_disturbances
from rotorsmc.simulation import compile_run


def cases() -> list[tuple[str, object]]:
    """(label, scenario) for every controller that can be built here."""
    out = [(c, paper_scenario(c)) for c in ("pd", "ismc", "rc-paper")]
    out.append(
        ("rc-paper, no disturbances", paper_scenario("rc").replace(disturbances=Disturbances()))
    )
    if importlib.util.find_spec("rotorsmc.design.pipeline") is not None:
        out.append(("rc-designed", paper_scenario("rc-designed")))
    return out


def variants() -> list[tuple[str, object]]:
    """(label, scenario): PD under other disturbance readings and integrators."""
    pd = paper_scenario("pd")
    cosines = tuple(t for t in pd.disturbances.terms if isinstance(t, Cosine))
    return [
        ("pd, random torques per_step", pd.replace(disturbances=paper_disturbances("per_step"))),
        (
            "pd, random torques band_limited",
            pd.replace(disturbances=paper_disturbances("band_limited")),
        ),
        ("pd, the cosines of eq 49 only", pd.replace(disturbances=Disturbances(cosines))),
        ("pd, no disturbances", pd.replace(disturbances=Disturbances())),
        ("pd, Euler (1 evaluation per step)", pd.replace(integrator="euler")),
        ("pd, RK4 (4 evaluations per step)", pd.replace(integrator="rk4")),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=10)
    parser.add_argument(
        "--log-every",
        type=int,
        nargs="+",
        default=[0, 1, 10],
        help="logging decimations to time (0: metrics only)",
    )
    args = parser.parse_args(argv)
    report = start("bench_single", "one 100 s, 1 kHz paper run per controller")
    if importlib.util.find_spec("rotorsmc.design.pipeline") is None:
        report.note("rotorsmc.design.pipeline is missing: rc-designed is not timed")

    for label, sc in cases():
        h = sc.step
        print(f"{label}: {sc.duration:g} s at h = {h * 1e3:g} ms ({sc.n_steps} steps)", flush=True)
        prep, _ = best_of(lambda sc=sc: compile_run(sc), args.repeats)
        report.add(
            f"{label}: scenario to arrays (compile_run)",
            prep.best * 1e3,
            "ms",
            f"best of {len(prep)}, median {prep.median * 1e3:.2f} ms",
        )
        for le in args.log_every:
            timing, res = best_of(lambda sc=sc, le=le: simulate(sc, log_every=le), args.repeats)
            steps = round(res.t_end / h)
            what = "metrics only" if le == 0 else f"log_every={le}"
            end = "" if res.status == "completed" else f", {res.status} at t = {res.t_end:g} s"
            report.add(
                f"{label} ({what}): wall time per run",
                timing.best * 1e3,
                "ms",
                f"best of {len(timing)}, median {timing.median * 1e3:.1f} ms, {steps} steps{end}",
            )
            report.add(
                f"{label} ({what}): steps per second",
                steps / timing.best,
                "steps/s",
                "one core, from the best time",
            )
    print("pd variants, metrics only:", flush=True)
    for label, sc in variants():
        timing, res = best_of(lambda sc=sc: simulate(sc, log_every=0), args.repeats)
        steps = round(res.t_end / sc.step)
        end = "" if res.status == "completed" else f", {res.status} at t = {res.t_end:g} s"
        report.add(
            f"{label}: wall time per run",
            timing.best * 1e3,
            "ms",
            f"best of {len(timing)}, median {timing.median * 1e3:.1f} ms, {steps} steps{end}",
        )
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
