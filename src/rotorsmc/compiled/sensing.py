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
    N_SENSING_PARAMS,
    SAMPLE_TOLERANCE,
    SC_ALPHA,
    SC_BIAS,
    SC_DELAY,
    SC_NOISE,
    SC_NOISE_AT,
    SC_PERIOD,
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

# The sensing memory: per channel its current bias; per sensor the index of its newest sample,
# the step of its next one, the index of the sample the controllers have and the step the next
# arrives; then the ring of the last SE_RING samples (rows of SENSED_CHANNELS, sample j in row
# j % SE_RING); then a user's estimator's state (SE_ESTIMATOR_STATES).
M_BIAS = 0
M_SAMPLE = M_BIAS + SENSED_CHANNELS
M_NEXT_SAMPLE = M_SAMPLE + 4
M_ARRIVED = M_NEXT_SAMPLE + 4
M_NEXT_ARRIVAL = M_ARRIVED + 4
M_SAMPLE_ROW = M_NEXT_ARRIVAL + 4  # the ring rows of the newest and of the arrived sample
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
        value = q * math.floor(value / q + 0.5)
    return value


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _first_step(j, rate, period):
    """The first step k with ⌊k · rate + tol⌋ >= j: where sample j is taken (``period``:
    1 / rate, the estimate that the two loops correct to the rule's exact step)."""
    if rate == 1.0:
        return j
    if j <= 0:
        return 0
    k = int(math.ceil((j - SAMPLE_TOLERANCE) * period))
    while math.floor(k * rate + SAMPLE_TOLERANCE) < j:
        k += 1
    while k > 0 and math.floor((k - 1) * rate + SAMPLE_TOLERANCE) >= j:
        k -= 1
    return k


@njit(cache=True, error_model="numpy", _nrt=False)
def sense(k, x, params, draws, mem, ws, measured, estimated):
    """Step k's sensing from the true state ``x``: the measurement each channel delivers now
    into ``ws[measured + c]``, the estimate the controllers read into ``ws[estimated + c]``
    (both kept there between the steps that change them).

    The measurement at step k is sample J(max(k - d, 0)), J(k) = ⌊k · rate · h⌋: a sensor's
    three channels share its sample instants and latency d, so a sensor keeps the steps of its
    next sample and of its next arrival (a sample d steps after it is taken) and works only at
    those steps (and every step for a low-pass estimate). Samples in flight wait in a ring; a
    sensor without latency delivers its sample as it takes it.
    Returns whether the estimated angles changed (their trigonometry is then recomputed)."""
    ring = max(int(params[SE_RING]), 1)
    angles_changed = k == 0
    for g in range(N_GROUPS):
        first_channel = g % 2 + 6 * (g // 2)
        head = SE_CHANNELS + first_channel * N_SC
        rate, period = params[head + SC_RATE], params[head + SC_PERIOD]
        delay = int(params[head + SC_DELAY])
        taken = k == 0 or k >= mem[M_NEXT_SAMPLE + g]
        if taken:
            j = 0 if k == 0 else int(mem[M_SAMPLE + g]) + 1
            mem[M_SAMPLE + g] = j
            mem[M_NEXT_SAMPLE + g] = _first_step(j + 1, rate, period)
            if delay == 0:  # it arrives now: no ring (a gyroscope's every step)
                for a in range(3):
                    c = first_channel + 2 * a
                    ws[measured + c] = _sample(c, j, k == 0, x, params, draws, mem)
            else:
                # sample j's row, j % ring, advanced by one row per sample (no integer division)
                slot = 0 if k == 0 else int(mem[M_SAMPLE_ROW + g]) + 1
                if slot == ring:
                    slot = 0
                mem[M_SAMPLE_ROW + g] = slot
                row = M_RING + slot * SENSED_CHANNELS
                for a in range(3):
                    c = first_channel + 2 * a
                    mem[row + c] = _sample(c, j, k == 0, x, params, draws, mem)
        arrived = taken
        if delay > 0:
            arrived = k == 0 or k >= mem[M_NEXT_ARRIVAL + g]
            if arrived:
                j = 0 if k == 0 else int(mem[M_ARRIVED + g]) + 1
                mem[M_ARRIVED + g] = j
                mem[M_NEXT_ARRIVAL + g] = _first_step(j + 1, rate, period) + delay
                slot = 0 if k == 0 else int(mem[M_ARRIVED_ROW + g]) + 1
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
                if k == 0:
                    ws[estimated + c] = ws[measured + c]
                else:
                    e = ws[estimated + c]
                    ws[estimated + c] = e + alpha * (ws[measured + c] - e)
    return angles_changed
