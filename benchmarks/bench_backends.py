"""The reference backend's steps per second per controller, beside the compiled backend's.

Usage::

    python benchmarks/bench_backends.py [--duration 5] [--repeats 3] [--compiled-repeats 10]
                                        [--controllers pd ismc rc-paper rc-designed]
                                        [--json backends.json]

For each controller, the paper scenario (Table 1 hexarotor, Table 2 trajectory, the paper's
disturbances with the zoh reading, Bogacki-Shampine at h = 1 ms), metrics only, cut to
``--duration`` s of simulated time (default 5 s, 5 000 steps: the per-step cost does not depend
on t, and the reference model takes about a second per 5 s on a fast core), is run with
``rotorsmc.simulate(scenario, backend="reference")`` (the readable model, plain Python, best of
``--repeats`` after a warm-up on a 0.1 s run) and with the compiled backend on the same
scenario (best of ``--compiled-repeats`` after a warm-up), in the same process. The compiled
backend's full 100 s paper run is timed too, since at 5 s its fixed cost per call (laying out
the scenario, building the result) is a larger share. ``steps/s`` counts the steps a run really
took (t_end / h: the RC with the paper's gains diverges at ~8.2 s under the zoh disturbances,
so beyond that it stops early). The ratio is compiled over reference, like for like (same
duration). The two backends' IAE is printed as a check that they flew the same run.
"""

from __future__ import annotations

import argparse

from _machine import best_of, common_arguments, start

from rotorsmc import paper_scenario, simulate

CONTROLLERS = ("pd", "ismc", "rc-paper", "rc-designed")
GOAL = 20e3  # steps/s: the plain numpy loop of bench_numpy.py


def steps_of(res, step: float) -> int:
    return round(res.t_end / step)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=3)
    parser.add_argument(
        "--duration", type=float, default=5.0, help="simulated s of the reference runs"
    )
    parser.add_argument("--compiled-repeats", type=int, default=10)
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    args = parser.parse_args(argv)
    report = start("bench_backends", "reference backend against compiled, per controller")
    report.note(
        f"paper scenario cut to {args.duration:g} s, metrics only; reference best of "
        f"{args.repeats}, compiled best of {args.compiled_repeats}"
    )
    for name in args.controllers:
        full = paper_scenario(name).replace(log_every=0)
        sc = full.replace(duration=args.duration)
        h = sc.step
        print(f"{name}: {args.duration:g} s at h = {h * 1e3:g} ms ({sc.n_steps} steps)", flush=True)
        simulate(sc.replace(duration=0.1), backend="reference")  # imports, first-call costs
        ref_t, ref = best_of(lambda sc=sc: simulate(sc, backend="reference"), args.repeats, 0)
        cmp_t, cmp = best_of(lambda sc=sc: simulate(sc), args.compiled_repeats)
        full_t, full_res = best_of(lambda full=full: simulate(full), args.compiled_repeats)
        ref_rate = steps_of(ref, h) / ref_t.best
        cmp_rate = steps_of(cmp, h) / cmp_t.best
        end = "" if ref.status == "completed" else f", {ref.status} at t = {ref.t_end:g} s"
        report.add(
            f"{name}: reference backend, steps per second",
            ref_rate,
            "steps/s",
            f"best {ref_t.best:.3f} s, median {ref_t.median:.3f} s for {steps_of(ref, h)} "
            f"steps{end}; goal >= {GOAL / 1e3:g} k: {'met' if ref_rate >= GOAL else 'not met'}",
        )
        report.add(
            f"{name}: compiled backend, same run, steps per second",
            cmp_rate,
            "steps/s",
            f"best {cmp_t.best * 1e3:.2f} ms, median {cmp_t.median * 1e3:.2f} ms",
        )
        full_end = "" if full_res.status == "completed" else f", {full_res.status}"
        report.add(
            f"{name}: compiled backend, 100 s paper run, steps per second",
            steps_of(full_res, h) / full_t.best,
            "steps/s",
            f"best {full_t.best * 1e3:.2f} ms for {steps_of(full_res, h)} steps{full_end}",
        )
        report.add(f"{name}: ratio compiled / reference (same run)", cmp_rate / ref_rate, "x")
        a, b = ref.metrics["iae"], cmp.metrics["iae"]
        report.note(
            f"{name}: IAE reference {a:.12g}, compiled {b:.12g} "
            f"(relative difference {abs(a - b) / max(abs(b), 1e-300):.1e})"
        )
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
