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

import numpy as np
from numba import njit

from .layout import (
    N_SC,
    N_SENSING_PARAMS,
    SAMPLE_TOLERANCE,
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
    SE_ESTIMATOR_PARAMS,
    SE_ESTIMATOR_STATES,
    SE_RING,
    SENSED_CHANNELS,
)

# The sensing memory: per channel its current bias; per sensor the index of its newest sample
# and of the sample the controllers have (as floats: they are compared with ⌊k · rate⌋), and
# the ring rows of the two; then the ring of the last SE_RING samples (rows of
# SENSED_CHANNELS, sample j in row j % SE_RING); then a user's estimator's state
# (SE_ESTIMATOR_STATES).
M_BIAS = 0
M_SAMPLE = M_BIAS + SENSED_CHANNELS
M_ARRIVED = M_SAMPLE + 4
M_SAMPLE_ROW = M_ARRIVED + 4  # the ring rows of the newest and of the arrived sample
M_ARRIVED_ROW = M_SAMPLE_ROW + 4
M_RING = M_ARRIVED_ROW + 4


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def estimator_state_at(params):
    """Where a user's estimator's state starts in the sensing memory."""
    return M_RING + SENSED_CHANNELS * max(int(params[SE_RING]), 1)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def memory_size(params):
    """Length of a run's sensing memory."""
    return estimator_state_at(params) + int(params[SE_ESTIMATOR_STATES])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def estimator_params(params):
    """A user's estimator's parameters: what follows the channels in the sensing array."""
    return params[N_SENSING_PARAMS : N_SENSING_PARAMS + int(params[SE_ESTIMATOR_PARAMS])]


N_GROUPS = 4
ATTITUDE_GROUP = 2
"""The sensors (position, velocity, attitude, rate: sensing.GROUP_STATES); sensor g's channels
(plant states) are g % 2 + 6 (g // 2) + 2 a for its axes a = 0, 1, 2, and share its sample
instants and latency."""


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _sample(c, j, first, x, params, draws, mem):
    """Channel c's sample j from the true state: bias walk, noise, quantisation."""
    o = SE_CHANNELS + c * N_SC
    bias = params[o + SC_BIAS] if first else mem[M_BIAS + c]
    # A channel draws only where its σ is set; the offsets may be negative (a sliding window's
    # start in the table minus its first draw's index: sensing.ChannelWindow).
    walk = params[o + SC_WALK]
    if j > 0 and walk > 0.0:
        bias = bias + walk * draws[int(params[o + SC_WALK_AT]) + j - 1]
    mem[M_BIAS + c] = bias
    value = x[c] + bias
    noise = params[o + SC_NOISE]
    if noise > 0.0:
        value = value + noise * draws[int(params[o + SC_NOISE_AT]) + j]
    q = params[o + SC_QUANT]
    if q > 0.0:
        value = q * np.floor(value / q + 0.5)  # a float: no round trip through an integer
    return value


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _sample_index(k, rate):
    """J(k) = ⌊k · rate + tol⌋, the newest sample at step k >= 0, as a float (``np.floor``
    stays in floating point; the reference model's ``math.floor`` of the same sum); a
    sensor that samples every step has J(k) = k."""
    if rate == 1.0:
        return float(k)
    return np.floor(k * rate + SAMPLE_TOLERANCE)


@njit(cache=True, error_model="numpy", _nrt=False)
def sense(k, x, params, draws, mem, ws, measured, estimated):
    """Step k's sensing from the true state ``x``: the measurement each channel delivers now
    into ``ws[measured + c]``, the estimate the controllers read into ``ws[estimated + c]``
    (both kept there between the steps that change them).

    The measurement at step k is sample J(max(k - d, 0)), J(k) = ⌊k · rate · h⌋: a sensor's
    three channels share its sample instants and latency d. A sensor takes a sample where
    J(k) moves on (by one: a sensor samples at most once a step) and delivers one where
    J(k - d) does; samples in flight wait in a ring; a sensor without latency delivers its
    sample as it takes it. Returns whether the estimated angles changed (their trigonometry
    is then recomputed)."""
    ring = max(int(params[SE_RING]), 1)
    start = k == 0
    angles_changed = start
    for g in range(N_GROUPS):
        first_channel = g % 2 + 6 * (g // 2)
        head = SE_CHANNELS + first_channel * N_SC
        rate = params[head + SC_RATE]
        delay = int(params[head + SC_DELAY])
        newest = 0.0 if start else _sample_index(k, rate)
        taken = start or newest > mem[M_SAMPLE + g]
        if taken:
            mem[M_SAMPLE + g] = newest
            j = int(newest)
            if delay == 0:  # it arrives now: no ring (a gyroscope's every step)
                for a in range(3):
                    c = first_channel + 2 * a
                    ws[measured + c] = _sample(c, j, start, x, params, draws, mem)
            else:
                # sample j's row, j % ring, advanced by one row per sample (no integer division)
                slot = 0 if start else int(mem[M_SAMPLE_ROW + g]) + 1
                if slot == ring:
                    slot = 0
                mem[M_SAMPLE_ROW + g] = slot
                row = M_RING + slot * SENSED_CHANNELS
                for a in range(3):
                    c = first_channel + 2 * a
                    mem[row + c] = _sample(c, j, start, x, params, draws, mem)
        arrived = taken
        if delay > 0:
            delivered = 0.0 if k <= delay else _sample_index(k - delay, rate)
            arrived = start or delivered > mem[M_ARRIVED + g]
            if arrived:
                mem[M_ARRIVED + g] = delivered
                slot = 0 if start else int(mem[M_ARRIVED_ROW + g]) + 1
                if slot == ring:
                    slot = 0
                mem[M_ARRIVED_ROW + g] = slot
                row = M_RING + slot * SENSED_CHANNELS
                for a in range(3):
                    c = first_channel + 2 * a
                    ws[measured + c] = mem[row + c]
        alpha = params[head + SC_ALPHA]
        if g == ATTITUDE_GROUP and (arrived or alpha != 1.0):
            angles_changed = True
        if alpha == 1.0:
            if arrived:
                for a in range(3):
                    c = first_channel + 2 * a
                    ws[estimated + c] = ws[measured + c]
        else:
            for a in range(3):
                c = first_channel + 2 * a
                if start:
                    ws[estimated + c] = ws[measured + c]
                else:
                    e = ws[estimated + c]
                    ws[estimated + c] = e + alpha * (ws[measured + c] - e)
    return angles_changed
