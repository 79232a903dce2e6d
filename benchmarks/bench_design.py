"""Time the attractive-ellipsoid design of each paper subsystem (target: < 100 ms each).

The target and the latest figures are in docs/performance.md.

Usage::

    python benchmarks/bench_design.py [--repeats 20] [--pole-bound 2.0]

For each of z, φ, θ, ψ the regular form is computed from the paper's ``T`` (eq 50) and
:func:`rotorsmc.design.ellipsoid_lmi.design_lmi` is run ``repeats`` times, each call from
scratch (problem build, the α2 grid and its golden-section refinement: 19 SDP solves with
Clarabel). Two designs
are timed: R free with a pole bound, and R fixed at the paper's value (eq 52). The script prints
the median and the spread of the wall time per call, and the machine it ran on.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from rotorsmc.design.ellipsoid_lmi import PAPER_R_ANGLES, PAPER_R_Z, LmiDesign, design_lmi
from rotorsmc.design.regular_form import PAPER_SUBSYSTEMS, paper_transformation, split_system

INERTIA = {"Ixx": 0.5059, "Iyy": 0.4119, "Izz": 0.7822, "Ixz": -0.0910}  # Table 1, kg m^2
DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])


def input_gain(subsystem: str) -> float:
    """``b`` of ``B = [0, b]^T``, 1/kg m^2 for the angles, 1 for z (docs/paper-notes.md, M3)."""
    a1 = INERTIA["Ixx"] * INERTIA["Izz"] - INERTIA["Ixz"] ** 2
    return {
        "z": 1.0,
        "phi": INERTIA["Izz"] / a1,
        "theta": 1.0 / INERTIA["Iyy"],
        "psi": INERTIA["Ixx"] / a1,
    }[subsystem]


def time_design(repeats: int, **kwargs) -> tuple[list[float], LmiDesign]:
    """Wall times of ``repeats`` fresh design calls, and the last design."""
    times = []
    design = None
    for _ in range(repeats):
        start = time.perf_counter()
        design = design_lmi(**kwargs)
        times.append(time.perf_counter() - start)
    return times, design


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--pole-bound", type=float, default=2.0, help="rad/s")
    args = parser.parse_args()

    print(
        f"machine: {platform.platform()}; {platform.processor() or platform.machine()}; "
        f"{os.cpu_count()} logical CPUs; Python {platform.python_version()}"
    )
    # warm-up: imports, cvxpy and Clarabel first-call costs (not counted)
    design_lmi(0.0, -1.0, pole_bound=args.pole_bound)

    header = f"{'subsystem':>9}  {'design':<22} {'median ms':>9} {'min ms':>7} {'max ms':>7}"
    print(header + "   result")
    for name in PAPER_SUBSYSTEMS:
        ts = split_system(DOUBLE_INTEGRATOR, [0.0, input_gain(name)], paper_transformation(name))
        r_paper = PAPER_R_Z if name == "z" else PAPER_R_ANGLES
        cases = {
            f"pole bound {args.pole_bound:g} rad/s": dict(pole_bound=args.pole_bound),
            "R fixed (paper)": dict(R_fixed=r_paper),
        }
        for label, extra in cases.items():
            times, d = time_design(args.repeats, A11=ts.A11, A12=ts.A12, **extra)
            ms = [1e3 * t for t in times]
            print(
                f"{name:>9}  {label:<22} {statistics.median(ms):9.1f} {min(ms):7.1f} "
                f"{max(ms):7.1f}   R = {d.R[0, 0]:.6g}, X = {d.X[0, 0]:.6g}, "
                f"alpha2 = {d.alpha2:.4g}, bound/zeta = {d.ultimate_bound(1.0):.4g}"
            )


if __name__ == "__main__":
    main()
