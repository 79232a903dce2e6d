"""Time a verified flight against an unverified one (target: <= 1.2 x).

Usage::

    python benchmarks/bench_verify.py [--repeats 20] [--json PATH]

The designed RC on the paper scenario (100 s, h = 1 ms, logged every 10 steps as the file
says), once compiled. *Unverified*: :func:`rotorsmc.simulate`. *Verified*:
:func:`rotorsmc.studies.verify.flight.verify_flight` with the certificates given (computed
once per design, as the Monte Carlo does): the same flight, then the certificate signals and
the verdicts of the four subsystems. Also the check alone on an every-step log (``log_every =
1``), for scale. The certificates' own cost (the design, the LMI) is paid once per design, not
per flight, and is timed by bench_design.py.
"""

from __future__ import annotations

import argparse

from _machine import best_of, common_arguments, start

import rotorsmc
from rotorsmc.design.certificate import certificates_from_design
from rotorsmc.design.pipeline import design_rc
from rotorsmc.studies.verify.flight import check_result, verify_flight


def main() -> None:
    args = common_arguments(argparse.ArgumentParser(description=__doc__), 20).parse_args()
    report = start("verify", "a verified flight against an unverified one")
    sc = rotorsmc.load_scenario(rotorsmc.scenario.paper_scenario_path())
    design = design_rc(sc)
    certs = certificates_from_design(sc, design)
    flown = sc.replace(controller=design.controller)
    plain, _ = best_of(lambda: rotorsmc.simulate(flown), args.repeats, warmup=2)
    checked, v = best_of(lambda: verify_flight(flown, certificates=certs), args.repeats, warmup=1)
    report.add("unverified flight", plain.best * 1e3, "ms", str(plain))
    report.add("verified flight", checked.best * 1e3, "ms", str(checked))
    report.add("ratio", checked.best / plain.best, "x", "best of each; target <= 1.2")
    report.add("ratio (medians)", checked.median / plain.median, "x")
    every = rotorsmc.simulate(flown, log_every=1)
    alone, _ = best_of(lambda: check_result(every, certs), args.repeats, warmup=1)
    report.add("check of an every-step log", alone.best * 1e3, "ms", str(alone))
    report.note("; ".join(f"{s}: {d.summary}" for s, d in v.verdicts.items()))
    report.write(args.json)


if __name__ == "__main__":
    main()
