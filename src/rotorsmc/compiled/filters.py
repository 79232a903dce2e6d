"""Discrete linear filters run step by step (the samplers of stochastic signals, such as
:mod:`rotorsmc.dryden`'s forming filters): compiled, outside the kernel's template."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def propagate(a_d, chol, c, x, noise, out):
    """``out[k] = c x_k`` with ``x_{k+1} = a_d x_k + chol noise[k]``, from ``x`` (updated in
    place to the state after the last row: a later call goes on where this one stopped).

    Plain loops without fast-math: each step's arithmetic is the same whatever the number of
    rows, so drawing in pieces gives the values of one call bit for bit."""
    n = a_d.shape[0]
    y = np.zeros(n)
    for k in range(out.shape[0]):
        for i in range(out.shape[1]):
            acc = 0.0
            for j in range(n):
                acc += c[i, j] * x[j]
            out[k, i] = acc
        for r in range(n):
            s = 0.0
            for j in range(n):
                s += a_d[r, j] * x[j]
            for j in range(n):
                s += chol[r, j] * noise[k, j]
            y[r] = s
        for r in range(n):
            x[r] = y[r]
