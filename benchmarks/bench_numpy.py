"""The same closed loop written as a plain Python/numpy loop, timed beside rotorsmc.

Usage::

    python benchmarks/bench_numpy.py [--duration 3] [--check-duration 2] [--repeats 3]
                                     [--json numpy.json]

The loop below is what one writes without a compiled kernel: the paper plant of eq 2-3, the PD
law of eq 54 on each subsystem, the feedback linearisation of eq 41, the virtual x/y loops of
eq 47-48 with :class:`rotorsmc.architecture.OuterLoop`'s defaults (the dirty-derivative filters
of θ_ref and φ_ref and the low-passed ū_z that eq 47-48 divide by), the Table 2 reference, the
paper's disturbances read from the very tables :meth:`rotorsmc.disturbance.Disturbances.compile`
draws (so both loops see the same random torques) and Bogacki-Shampine at h = 1 ms. Scalars
use :mod:`math`; the state, the stage derivatives and the Runge-Kutta combination are numpy
arrays. It is written from the equations and the scenario's dataclasses, not from the package's
kernels, and it accumulates only the IAE per axis where rotorsmc accumulates ~30 metrics.

First, fairness: over ``--check-duration`` s the loop's trajectory is compared with
:func:`rotorsmc.simulate` at every step (the largest state difference must stay below 1e-9).
Then the loop is timed over ``--duration`` s of simulated time and its steps per second are
extrapolated (the per-step cost does not depend on t); rotorsmc's steps per second come from
full 100 s runs in the same process. The ratio is rotorsmc's over the loop's.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
from _machine import best_of, common_arguments, start

from rotorsmc import paper_scenario, simulate
from rotorsmc.compiled.layout import (
    COSINE,
    D_CHANNEL,
    D_KIND,
    D_P0,
    D_P1,
    D_P2,
    D_P3,
    D_TABLE_LEN,
    D_TABLE_START,
    RANDOM_HOLD,
    SAWTOOTH,
)
from rotorsmc.integrator import get_integrator

# Closed-loop state of this loop: the 12 plant states (paper order), then the three outer-loop
# filter states (θ_ref, φ_ref and ū_z low-passed).
X, VX, Y, VY, Z, VZ, PHI, P, THETA, Q, PSI, R = range(12)
F_THETA, F_PHI, F_UZ = 12, 13, 14
N = 15
TOLERANCE = 1e-9  # largest state difference accepted against rotorsmc, SI units


class PlainLoop:
    """The paper's PD closed loop as plain Python (one object per run, parameters as floats)."""

    def __init__(self, scenario, seed=None):
        v, p = scenario.vehicle, scenario.plant_vehicle
        self.m_nominal, self.g = v.mass, v.gravity
        self.m, self.gp = p.mass, p.gravity
        self.ixx, self.iyy, self.izz, self.ixz, self.a1 = p.Ixx, p.Iyy, p.Izz, p.Ixz, p.a1
        self.gains = [scenario.controller.gains[s] for s in ("z", "phi", "theta", "psi")]
        arch = scenario.architecture
        self.k1, self.k2, self.k3, self.k4 = arch.k1, arch.k2, arch.k3, arch.k4
        self.max_tilt = math.radians(arch.max_tilt_deg)
        self.min_thrust = arch.min_thrust_accel
        self.tau = arch.filter_time_constant
        self.rate_filtered = arch.angle_rate_reference == "filtered"
        self.thrust_filtered = arch.virtual_thrust == "filtered"
        ref = scenario.reference
        self.b1, self.b2, self.c1, self.w = ref.b1, ref.b2, ref.c1, ref.omega
        rows, table = scenario.disturbances.compile(scenario.duration, scenario.step, seed)
        self.dist_rows = [tuple(r) for r in rows.tolist()]
        self.dist_table = table.tolist()
        self.h = scenario.step
        self.x0 = np.zeros(N)
        self.x0[:12] = scenario.initial_state

    # -- Table 2 (x, ẋ, ẍ, y, ẏ, ÿ, z, ż), ψ_ref = 0 ------------------------------------------
    def reference(self, t):
        b1, b2, c1, w = self.b1, self.b2, self.c1, self.w
        seg = min(max(int(t / (w * math.pi)), 0), 5)
        s, c = math.sin(t / w), math.cos(t / w)
        dc, ddc = -s / w, -c / (w * w)
        if seg <= 1:
            x = (b1 + b2, 0.0, 0.0)
        elif seg == 2:
            x = (b2 + b1 * c, b1 * dc, b1 * ddc)
        elif seg == 3:
            x = (-b1 + b2, 0.0, 0.0)
        elif seg == 4:
            x = (b2 - b1 * c, -b1 * dc, -b1 * ddc)
        else:
            x = (c1 - c1 * c, -c1 * dc, -c1 * ddc)
        if seg in (0, 4):
            y = (c1, 0.0, 0.0)
        elif seg == 1:
            y = (-c1 * c, -c1 * dc, -c1 * ddc)
        elif seg == 2:
            y = (-c1, 0.0, 0.0)
        elif seg == 3:
            y = (c1 * c, c1 * dc, c1 * ddc)
        else:
            y = (b2 * 2.0 - 2.0 * b2 * c, -2.0 * b2 * dc, -2.0 * b2 * ddc)
        if seg == 0:  # logistic take-off
            e = math.exp(-0.9 * (t - 5.0))
            z = ((b1 + b2) / (1.0 + e), (b1 + b2) * 0.9 * e / ((1.0 + e) * (1.0 + e)))
        elif seg == 5:
            z = (c1 - c1 * math.cos(t / w), c1 * math.sin(t / w) / w)
        else:
            z = (b1 + 0.3, 0.0)
        return x, y, z

    # -- eq 49 and the control-signal disturbances, from the compiled rows and tables ----------
    def disturbance(self, t):
        d = [0.0] * 10
        table = self.dist_table
        for row in self.dist_rows:
            kind, ch, a = int(row[D_KIND]), int(row[D_CHANNEL]), row[D_P0]
            if kind == COSINE:
                d[ch] += a * math.cos(row[D_P1] * t + row[D_P2]) + row[D_P3]
            elif kind == SAWTOOTH:
                ph = row[D_P1] * t
                frac = ph - math.floor(ph)
                d[ch] += a * (2.0 * frac - 1.0) if row[D_P2] != 0.0 else a * frac
            elif kind == RANDOM_HOLD:
                n = int(row[D_TABLE_LEN])
                j = min(max(int(math.floor(t * row[D_P1] + 1e-9)), 0), n - 1)
                d[ch] += a * table[int(row[D_TABLE_START]) + j]
            elif kind != 0:
                raise NotImplementedError(f"disturbance kind {kind} is not in the paper scenario")
        return d

    def derivative(self, t, x, initialise=False):
        """dx/dt at time t; with ``initialise`` the filter states are first set (t = 0)."""
        (xr, vxr, axr), (yr, vyr, ayr), (zr, vzr) = self.reference(t)
        d = self.disturbance(t)
        phi, theta, psi = x[PHI], x[THETA], x[PSI]
        cphi, sphi = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        (kpz, kdz), (kpp, kdp), (kpt, kdt), (kps, kds) = self.gains
        g, tau = self.g, self.tau
        # eq 54 on z, then the virtual x/y loops of eq 47-48 on the low-passed ū_z
        uz_bar = -(kpz * (x[Z] - zr) + kdz * (x[VZ] - vzr))
        if initialise:
            x[F_UZ] = uz_bar
        uz_v = x[F_UZ] if self.thrust_filtered else uz_bar
        gu = max(g + uz_v, self.min_thrust)
        ex, evx, ey, evy = x[X] - xr, x[VX] - vxr, x[Y] - yr, x[VY] - vyr
        a8 = (sphi / cphi) * spsi / cth
        theta_ref = math.atan(((-self.k1 * ex - self.k2 * evx + axr) / gu - a8) / cpsi)
        a9 = (sth / cth) * spsi
        phi_ref = math.atan(((self.k3 * ey + self.k4 * evy - ayr) / gu + a9) * cth / cpsi)
        lim = self.max_tilt
        phi_ref = min(max(phi_ref, -lim), lim)
        theta_ref = min(max(theta_ref, -lim), lim)
        if initialise:
            x[F_PHI], x[F_THETA] = phi_ref, theta_ref
        dphi_ref = (phi_ref - x[F_PHI]) / tau
        dtheta_ref = (theta_ref - x[F_THETA]) / tau
        dx = np.empty(N)
        dx[F_UZ] = (uz_bar - x[F_UZ]) / tau
        dx[F_PHI], dx[F_THETA] = dphi_ref, dtheta_ref
        if not self.rate_filtered:
            dphi_ref = dtheta_ref = 0.0
        tau_phi = -(kpp * (phi - phi_ref) + kdp * (x[P] - dphi_ref)) + d[7]
        tau_theta = -(kpt * (theta - theta_ref) + kdt * (x[Q] - dtheta_ref)) + d[8]
        tau_psi = -(kps * psi + kds * x[R]) + d[9]
        # eq 41, then the plant of eq 2-3
        uz = self.m_nominal * (g + (uz_bar + d[6])) / (cphi * cth)
        a = uz / self.m
        ixx, iyy, izz, ixz, a1 = self.ixx, self.iyy, self.izz, self.ixz, self.a1
        dphi, dth, dpsi = x[P], x[Q], x[R]
        a2 = dth * (dpsi * iyy - dphi * ixz - dpsi * izz)
        a3 = dth * (dpsi * ixz + dphi * ixx - dphi * iyy)
        a4 = dphi * (dphi * ixz + dpsi * izz - dpsi * ixx)
        dx[X], dx[Y], dx[Z] = x[VX], x[VY], x[VZ]
        dx[VX] = (cphi * sth * cpsi + sphi * spsi) * a + d[0]
        dx[VY] = (cphi * sth * spsi - sphi * cpsi) * a + d[1]
        dx[VZ] = (cphi * cth * a - self.gp) + d[2]
        dx[PHI], dx[THETA], dx[PSI] = dphi, dth, dpsi
        dx[P] = (izz * (a2 + tau_phi) - ixz * (a3 + tau_psi)) / a1 + d[3]
        dx[Q] = (a4 - dpsi * dpsi * ixz + tau_theta) / iyy + d[4]
        dx[R] = (ixx * (a3 + tau_psi) - ixz * (a2 + tau_phi)) / a1 + d[5]
        return dx, (x[X] - xr, x[Y] - yr, x[Z] - zr)

    def run(self, n_steps, record=False):
        """Integrate ``n_steps`` steps; (IAE per axis, states (n_steps + 1, 12) if record)."""
        a, b, c = get_integrator("bs3").arrays()
        h = self.h
        x = self.x0.copy()
        self.derivative(0.0, x, initialise=True)
        iae = np.zeros(3)
        states = np.empty((n_steps + 1, 12)) if record else None
        k_stage = [None] * b.size
        for k in range(n_steps + 1):
            t = k * h
            k_stage[0], err = self.derivative(t, x)
            weight = 0.5 * h if k in (0, n_steps) else h
            iae += weight * np.abs(err)
            if record:
                states[k] = x[:12]
            if k == n_steps:
                break
            for s in range(1, b.size):
                y = x.copy()
                for q in range(s):
                    y += (h * a[s, q]) * k_stage[q]
                k_stage[s], _ = self.derivative(t + c[s] * h, y)
            incr = np.zeros(N)
            for s in range(b.size):
                incr += b[s] * k_stage[s]
            x = x + h * incr
        return iae, states


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=3)
    parser.add_argument("--duration", type=float, default=3.0, help="simulated s timed")
    parser.add_argument("--check-duration", type=float, default=2.0, help="simulated s checked")
    args = parser.parse_args(argv)
    report = start("bench_numpy", "plain Python/numpy loop of the same closed loop")
    sc = paper_scenario("pd")
    h = sc.step

    # Fairness: the two loops compute the same trajectory.
    short = sc.replace(duration=args.check_duration, log_every=1)
    ours = simulate(short)
    n_check = short.n_steps
    iae, states = PlainLoop(short).run(n_check, record=True)
    worst = float(np.max(np.abs(states - ours.states)))
    worst_iae = float(np.max(np.abs(iae - [ours.metrics[f"iae_{a}"] for a in "xyz"])))
    report.add(
        f"largest state difference over {args.check_duration:g} s",
        worst,
        "",
        f"{n_check} steps, tolerance {TOLERANCE:g}",
    )
    report.add(f"largest IAE difference over {args.check_duration:g} s", worst_iae, "m s")
    if not worst < TOLERANCE:
        print(
            f"the plain loop does not reproduce rotorsmc (difference {worst:.3g})", file=sys.stderr
        )
        report.write(args.json)
        return 1

    # Timing: the plain loop over a short horizon, rotorsmc over the full 100 s run.
    n_timed = round(args.duration / h)
    loop = PlainLoop(sc)
    numpy_t, _ = best_of(lambda: loop.run(n_timed), args.repeats, warmup=0)
    numpy_rate = n_timed / numpy_t.best
    ours_t, res = best_of(lambda: simulate(sc, log_every=0), max(args.repeats, 5))
    ours_rate = round(res.t_end / h) / ours_t.best
    report.add(
        "plain numpy loop: steps per second",
        numpy_rate,
        "steps/s",
        f"{n_timed} steps ({args.duration:g} s simulated), best {numpy_t.best:.2f} s of "
        f"{len(numpy_t)}; a 100 s run would take ~{sc.n_steps / numpy_rate:.0f} s",
    )
    report.add(
        "rotorsmc: steps per second",
        ours_rate,
        "steps/s",
        f"100 s paper run, PD, metrics only, best {ours_t.best * 1e3:.1f} ms of {len(ours_t)}",
    )
    report.add("ratio rotorsmc / plain numpy", ours_rate / numpy_rate, "x", "same process")
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
