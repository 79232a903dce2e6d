"""The fixed-step explicit Runge-Kutta update (:mod:`rotorsmc.integrator`'s tableaux) on the
closed-loop state: the state at which each stage is evaluated, and the state after the step.

The reference model's stepper is ``rotorsmc.integrator.rk_step``; these are its compiled,
allocation-free form (the differential tests pin them to it through whole runs).
"""

from __future__ import annotations

from numba import njit


# The Runge-Kutta combinations, one loop per stage count (at most MAX_STAGES = 4): a loop
# over the stages inside the loop over the states, both of run-time length, cost ~60-100 ns
# of a ~390 ns step. The sums keep the plain loops' order; FMA contraction may round their
# last bit differently (the paper run's IAE moved by 2e-14).
@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def stage_state(s, x, hta, kst, y, nx):
    """``y = x + Σ_q<s hta[s, q] kst[q]``: the state at which stage ``s`` is evaluated."""
    if s == 0:
        for i in range(nx):
            y[i] = x[i]
    elif s == 1:
        a0 = hta[1, 0]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i]
    elif s == 2:
        a0, a1 = hta[2, 0], hta[2, 1]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i] + a1 * kst[1, i]
    else:
        a0, a1, a2 = hta[3, 0], hta[3, 1], hta[3, 2]
        for i in range(nx):
            y[i] = x[i] + a0 * kst[0, i] + a1 * kst[1, i] + a2 * kst[2, i]


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def step_state(ns, x, h, tb, kst, y, nx):
    """``y = x + h Σ_s tb[s] kst[s]``: the state after one step of ``ns`` stages."""
    b0 = tb[0]
    if ns == 1:
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i])
    elif ns == 2:
        b1 = tb[1]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i])
    elif ns == 3:
        b1, b2 = tb[1], tb[2]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i] + b2 * kst[2, i])
    else:
        b1, b2, b3 = tb[1], tb[2], tb[3]
        for i in range(nx):
            y[i] = x[i] + h * (b0 * kst[0, i] + b1 * kst[1, i] + b2 * kst[2, i] + b3 * kst[3, i])
