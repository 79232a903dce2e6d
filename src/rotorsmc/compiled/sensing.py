"""The sensors and the estimator in the compiled kernel: once per step, before its stages.

Mirrors :mod:`rotorsmc.reference_model.sensing` (the differential tests pin it): each channel
(a plant state) takes its sample when one is due (bias walk, white noise, quantisation), holds
it, delays it through a ring of the last ``SE_RING`` held values, and the estimator low-passes
it. The parameters are laid out by ``layout.SE_*`` / ``SC_*`` (``rotorsmc.sensing``); the
run's sensing memory (:func:`memory_size`) is carried between chunks in the scratch.

Compiled without FMA contraction, unlike the closed loop: a sample's instant and value are
then the same floating-point operations as the reference model's (quantisation makes the
last bit of a sum visible).
"""

from __future__ import annotations

import math

from numba import njit

from .layout import (
    N_SC,
    SC_ALPHA,
    SC_BIAS,
    SC_DELAY,
    SC_NOISE,
    SC_NOISE_AT,
    SC_QUANT,
    SC_RATE,
    SC_WALK,
    SC_WALK_AT,
    SE_CHANNELS,
    SE_RING,
    SENSED_CHANNELS,
)

TIME_TOLERANCE = 1e-9
"""A sample whose instant falls within this fraction of a step of a step counts as at it."""

# The sensing memory: per channel its held sample, current bias, estimate and sample index,
# then the ring of held values (SE_RING rows of SENSED_CHANNELS).
M_HELD = 0
M_BIAS = M_HELD + SENSED_CHANNELS
M_ESTIMATE = M_BIAS + SENSED_CHANNELS
M_SAMPLE = M_ESTIMATE + SENSED_CHANNELS
M_RING = M_SAMPLE + SENSED_CHANNELS


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def memory_size(params):
    """Length of a run's sensing memory."""
    return M_RING + SENSED_CHANNELS * max(int(params[SE_RING]), 1)


@njit(cache=True, error_model="numpy", _nrt=False)
def sense(k, x, params, draws, mem, ws, measured, estimated):
    """Step k's sensing from the true state ``x``: the measurement each channel delivers now
    into ``ws[measured + c]``, the estimate the controllers read into ``ws[estimated + c]``."""
    ring = max(int(params[SE_RING]), 1)
    slot = k % ring
    for c in range(SENSED_CHANNELS):
        o = SE_CHANNELS + c * N_SC
        j = math.floor(k * params[o + SC_RATE] + TIME_TOLERANCE)
        if k == 0 or j != mem[M_SAMPLE + c]:
            mem[M_SAMPLE + c] = j
            bias = params[o + SC_BIAS] if k == 0 else mem[M_BIAS + c]
            walk_at = int(params[o + SC_WALK_AT])
            if j > 0 and walk_at >= 0:
                bias = bias + params[o + SC_WALK] * draws[walk_at + j - 1]
            mem[M_BIAS + c] = bias
            value = x[c] + bias
            noise_at = int(params[o + SC_NOISE_AT])
            if noise_at >= 0:
                value = value + params[o + SC_NOISE] * draws[noise_at + j]
            q = params[o + SC_QUANT]
            if q > 0.0:
                value = q * math.floor(value / q + 0.5)
            mem[M_HELD + c] = value
        held = mem[M_HELD + c]
        if k == 0:
            for r in range(ring):  # until the first sample arrives, the controllers read it
                mem[M_RING + r * SENSED_CHANNELS + c] = held
        else:
            mem[M_RING + slot * SENSED_CHANNELS + c] = held
        delay = int(params[o + SC_DELAY])
        back = (k - delay) % ring if k >= delay else 0
        m = mem[M_RING + back * SENSED_CHANNELS + c]
        ws[measured + c] = m
        alpha = params[o + SC_ALPHA]
        if k == 0 or alpha == 1.0:
            e = m
        else:
            e = mem[M_ESTIMATE + c] + alpha * (m - mem[M_ESTIMATE + c])
        mem[M_ESTIMATE + c] = e
        ws[estimated + c] = e
