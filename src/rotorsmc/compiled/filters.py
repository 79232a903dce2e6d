"""Discrete linear filters run step by step (the samplers of stochastic signals, such as
:mod:`rotorsmc.dryden`'s forming filters): compiled, outside the kernel's template."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def propagate(a_d, chol, c, blocks, x, noise, offset, out):
    """``out[:, k] = offset + c x_k`` with ``x_{k+1} = a_d x_k + chol noise[k]``, from ``x``
    (updated in place to the state after the last step: a later call goes on where this one
    stopped); ``out`` (outputs, steps).

    The system is block-diagonal: output i and its states are ``blocks[i, 0] ..
    blocks[i, 1]`` (exclusive, one or two states), and only a block's entries of ``a_d``,
    ``chol`` and ``c`` are read. Plain arithmetic without fast-math: each step's is the same
    whatever the number of steps, so drawing in pieces gives the values of one call bit for
    bit."""
    for i in range(blocks.shape[0]):
        lo, hi = blocks[i, 0], blocks[i, 1]
        if hi - lo == 1:
            a, g, ci, off = a_d[lo, lo], chol[lo, lo], c[i, lo], offset[i]
            x0 = x[lo]
            for k in range(out.shape[1]):
                out[i, k] = off + ci * x0
                x0 = a * x0 + g * noise[k, lo]
            x[lo] = x0
        elif hi - lo == 2:
            m = lo + 1
            a00, a01, a10, a11 = a_d[lo, lo], a_d[lo, m], a_d[m, lo], a_d[m, m]
            g00, g01, g10, g11 = chol[lo, lo], chol[lo, m], chol[m, lo], chol[m, m]
            c0, c1, off = c[i, lo], c[i, m], offset[i]
            x0, x1 = x[lo], x[m]
            for k in range(out.shape[1]):
                out[i, k] = off + (c0 * x0 + c1 * x1)
                n0, n1 = noise[k, lo], noise[k, m]
                y0 = ((a00 * x0 + a01 * x1) + g00 * n0) + g01 * n1
                x1 = ((a10 * x0 + a11 * x1) + g10 * n0) + g11 * n1
                x0 = y0
            x[lo], x[m] = x0, x1
        else:
            raise ValueError("propagate: a block holds one or two states")
