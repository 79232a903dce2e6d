"""The disturbance terms in compiled form: each term's value at a time, their sum per channel,
and the stages of a step at once with the carried phases of the periodic terms.

Reads a run's term rows (``D_*`` of :mod:`rotorsmc.compiled.layout`, laid out by
``Disturbances.to_array``) and its table of drawn or tabulated values; the reference is
:mod:`rotorsmc.reference_model.signals`. A template module of the kernels
(:mod:`rotorsmc.kernel_variants`): a kernel specialised to a run compiles copies of these
functions with the ``*_TERMS`` flags of the kinds its run lacks set False.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..conventions import N_CHANNELS
from .layout import (
    BAND_LIMITED,
    CONSTANT,
    COSINE,
    D_CHANNEL,
    D_KIND,
    D_P0,
    D_P1,
    D_P2,
    D_P3,
    D_TABLE_LEN,
    D_TABLE_START,
    DRYDEN,
    NONE,
    PULSE,
    RANDOM_HOLD,
    SAWTOOTH,
)
from .layout import TERM_TABULATED as TABULATED
from .layout import ZERO as _OUTSIDE_ZERO
from .layout import ZOH as _ZOH
from .signals import segment

# Which term kinds the compiled functions below can meet. Here every kind: the general kernel.
# A kernel specialised to a run (rotorsmc.kernel_variants) compiles copies of these functions
# with the kinds its run does not have set False, and numba prunes those branches before typing.
# Each is tested first in its branch, so that the branch is pruned rather than tested at run time.
COSINE_TERMS = SAWTOOTH_TERMS = RANDOM_HOLD_TERMS = CONSTANT_TERMS = True
PULSE_TERMS = BAND_LIMITED_TERMS = TABULATED_TERMS = DRYDEN_TERMS = True
TERM_FLAGS = {
    COSINE: "COSINE_TERMS",
    SAWTOOTH: "SAWTOOTH_TERMS",
    RANDOM_HOLD: "RANDOM_HOLD_TERMS",
    CONSTANT: "CONSTANT_TERMS",
    PULSE: "PULSE_TERMS",
    BAND_LIMITED: "BAND_LIMITED_TERMS",
    TABULATED: "TABULATED_TERMS",
    DRYDEN: "DRYDEN_TERMS",
}
"""The module flag of each term kind (what a specialised kernel sets)."""


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _hold_index(rate, t):
    """Index (as a float) of the value a hold of ``rate`` Hz shows at time ``t`` (s)."""
    return np.floor(t * rate + 1e-9)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _held_over(rate, t_first, t_last):
    """True if a hold of ``rate`` Hz shows one value from t_first to t_last (s)."""
    return _hold_index(rate, t_first) == _hold_index(rate, t_last)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _tabulated_value(rows, k, table, t, j):
    """Tabulated row k at time t (s) on its segment j (see :func:`segment`)."""
    n = int(rows[k, D_P3])
    s0 = int(rows[k, D_TABLE_START])
    v0 = s0 + n
    a = rows[k, D_P0]
    t_first, t_last = table[s0], table[s0 + n - 1]
    if t < t_first or t > t_last:
        if rows[k, D_P2] == _OUTSIDE_ZERO:
            return 0.0
        return a * (table[v0] if t < t_first else table[v0 + n - 1])
    if t == t_last:
        return a * table[v0 + n - 1]
    if rows[k, D_P1] == _ZOH:
        return a * table[v0 + j]
    t0 = table[s0 + j]
    slope = (table[v0 + j + 1] - table[v0 + j]) / (table[s0 + j + 1] - t0)
    return a * (slope * (t - t0) + table[v0 + j])


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _sample_segment(rows, k, s):
    """(segment j, its first sample's index in the table) of row k of samples (a Dryden
    axis) at ``s`` = t x D_P1: sample j is at t = j / D_P1; the row's table starts at sample
    D_P2 (0 unless the samples slide as a window) and the run has D_P3 of them; beyond the
    last segment the line goes on."""
    n = int(rows[k, D_P3])
    j = int(np.floor(s + 1e-9))
    if j > n - 2:
        j = n - 2
    if j < 0:
        j = 0
    return j, int(rows[k, D_TABLE_START]) + j - int(rows[k, D_P2])


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _sampled_value(rows, k, table, t):
    """Row k of samples at ``D_P1`` Hz (a Dryden axis) at time t (s), linear between them
    (:func:`_sample_segment`)."""
    s = t * rows[k, D_P1]
    j, i = _sample_segment(rows, k, s)
    w0 = table[i]
    return rows[k, D_P0] * (w0 + (s - j) * (table[i + 1] - w0))


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _term_value(kind, rows, k, table, t):
    """Value of the non-cosine term ``k`` at time ``t`` (cosines are handled by the callers)."""
    a = rows[k, D_P0]
    if SAWTOOTH_TERMS and kind == SAWTOOTH:
        ph = rows[k, D_P1] * t
        frac = ph - np.floor(ph)
        return a * (2.0 * frac - 1.0) if rows[k, D_P2] != 0.0 else a * frac
    if RANDOM_HOLD_TERMS and kind == RANDOM_HOLD:
        # Hold index j of the run's D_P3 values, read from a table that starts at hold index
        # D_P2 (0 unless the draws slide as a window, DrawWindows).
        n = int(rows[k, D_P3])
        j = int(_hold_index(rows[k, D_P1], t))
        if j >= n:
            j = n - 1
        if j < 0:
            j = 0
        return a * table[int(rows[k, D_TABLE_START]) + j - int(rows[k, D_P2])]
    if CONSTANT_TERMS and kind == CONSTANT:
        return a
    if PULSE_TERMS and kind == PULSE:
        return a if rows[k, D_P1] <= t < rows[k, D_P2] else 0.0
    if BAND_LIMITED_TERMS and kind == BAND_LIMITED:
        s0 = int(rows[k, D_TABLE_START])
        m = int(rows[k, D_TABLE_LEN]) // 2
        acc = 0.0
        for j in range(m):
            acc += math.cos(table[s0 + 2 * j] * t + table[s0 + 2 * j + 1])
        return a * acc
    if TABULATED_TERMS and kind == TABULATED:
        j = segment(table, int(rows[k, D_TABLE_START]), int(rows[k, D_P3]), t, 0)
        return _tabulated_value(rows, k, table, t, j)
    if DRYDEN_TERMS and kind == DRYDEN:
        return _sampled_value(rows, k, table, t)
    return 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def disturbance_eval(rows, table, t, out, o):
    """Sum of the compiled terms at time ``t`` (s) into ``out[o:o+N_CHANNELS]``, zeroed first."""
    for i in range(N_CHANNELS):
        out[o + i] = 0.0
    # Rows are sorted so that cosines of equal frequency and phase are adjacent; each distinct
    # cosine is evaluated once (the paper's six share three frequencies).
    last_w, last_ph, last_c = math.nan, math.nan, 0.0
    for k in range(rows.shape[0]):
        kind = int(rows[k, D_KIND])
        if kind == NONE:
            continue
        ch = o + int(rows[k, D_CHANNEL])
        if COSINE_TERMS and kind == COSINE:
            w, ph = rows[k, D_P1], rows[k, D_P2]
            if w != last_w or ph != last_ph:
                last_w, last_ph, last_c = w, ph, math.cos(w * t + ph)
            out[ch] += rows[k, D_P0] * last_c + rows[k, D_P3]
        else:
            out[ch] += _term_value(kind, rows, k, table, t)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def carried_slots(rows):
    """Rows of the carried-phase arrays a run needs: one per term row, then one per
    band-limited component (see :func:`stage_rotations`)."""
    m = rows.shape[0]
    for k in range(rows.shape[0]):
        if BAND_LIMITED_TERMS and int(rows[k, D_KIND]) == BAND_LIMITED:
            m += int(rows[k, D_TABLE_LEN]) // 2
    return m


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def stage_rotations(rows, table, offsets, step, trig):
    """``trig[k, s] = (cos ω δ_s, sin ω δ_s)`` for each stage offset δ_s, and
    ``trig[k, len(offsets)]`` the same for one whole step ``step``: slot ``k`` < len(rows)
    is cosine row k's ω, the slots after the rows are the band-limited components' ω in row
    order (``trig`` has :func:`carried_slots` rows)."""
    comp = rows.shape[0]
    for k in range(rows.shape[0]):
        kind = int(rows[k, D_KIND])
        if COSINE_TERMS and kind == COSINE:
            _rotations(rows[k, D_P1], offsets, step, trig, k)
        elif BAND_LIMITED_TERMS and kind == BAND_LIMITED:
            start = int(rows[k, D_TABLE_START])
            for j in range(int(rows[k, D_TABLE_LEN]) // 2):
                _rotations(table[start + 2 * j], offsets, step, trig, comp)
                comp += 1


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _rotations(w, offsets, step, trig, k):
    ns = offsets.size
    for s in range(ns + 1):
        a = w * (offsets[s] if s < ns else step)
        trig[k, s, 0] = math.cos(a)
        trig[k, s, 1] = math.sin(a)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def _carry(w, ph, t, trig, phase, k, ns, anchor):
    """(cos, sin)(w t + ph) from slot k's phase one step earlier (or afresh), stored back."""
    if anchor:
        arg = w * t + ph
        c0, s0 = math.cos(arg), math.sin(arg)
    else:
        cp, sp = phase[k, 0], phase[k, 1]
        cr, sr = trig[k, ns, 0], trig[k, ns, 1]
        c0, s0 = cp * cr - sp * sr, sp * cr + cp * sr
    phase[k, 0], phase[k, 1] = c0, s0
    return c0, s0


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def disturbance_eval_stages(rows, table, t, offsets, trig, phase, anchor, out, o, stride):
    """The terms at every stage time ``t + offsets[s]`` into ``out[o + s*stride + channel]``.

    For the steps of one run, called at consecutive steps. A tabulated row carries the table
    segment of ``t`` in its phase slot, so finding it is O(1) per step. The phase
    ``(cos a, sin a)`` of a cosine, and of each component of band-limited noise, at ``t`` is
    carried in ``phase`` (slots as in :func:`stage_rotations`) from the previous step by one
    rotation of ``ω h`` and evaluated afresh whenever ``anchor`` is true (the stepper anchors every
    :data:`ANCHOR_STEPS` steps, so the rounding a rotation adds cannot grow past ~1e-13);
    the stage values follow from ``cos(a + ω δ) = cos a cos ωδ - sin a sin ωδ``. So a cosine
    costs a few multiplications per step instead of a libm call per stage.
    """
    ns = offsets.size
    for s in range(ns):
        for i in range(N_CHANNELS):
            out[o + s * stride + i] = 0.0
    last_w, last_ph, c0, s0 = math.nan, math.nan, 0.0, 0.0
    t_last = t + offsets[ns - 1]
    comp = rows.shape[0]
    for k in range(rows.shape[0]):
        kind = int(rows[k, D_KIND])
        if kind == NONE:
            continue
        ch = o + int(rows[k, D_CHANNEL])
        if COSINE_TERMS and kind == COSINE:
            w, ph = rows[k, D_P1], rows[k, D_P2]
            if w != last_w or ph != last_ph:  # the first row of a group carries its phase
                c0, s0 = _carry(w, ph, t, trig, phase, k, ns, anchor)
                last_w, last_ph = w, ph
            a, off = rows[k, D_P0], rows[k, D_P3]
            for s in range(ns):
                out[ch + s * stride] += a * (c0 * trig[k, s, 0] - s0 * trig[k, s, 1]) + off
        elif BAND_LIMITED_TERMS and kind == BAND_LIMITED:
            # Per-stage sums in registers (at most MAX_STAGES = 4 stages).
            start = int(rows[k, D_TABLE_START])
            acc0 = acc1 = acc2 = acc3 = 0.0
            for j in range(int(rows[k, D_TABLE_LEN]) // 2):
                c, sn = _carry(table[start + 2 * j], table[start + 2 * j + 1], t, trig, phase,
                               comp, ns, anchor)  # fmt: skip
                acc0 += c * trig[comp, 0, 0] - sn * trig[comp, 0, 1]
                if ns > 1:
                    acc1 += c * trig[comp, 1, 0] - sn * trig[comp, 1, 1]
                if ns > 2:
                    acc2 += c * trig[comp, 2, 0] - sn * trig[comp, 2, 1]
                if ns > 3:
                    acc3 += c * trig[comp, 3, 0] - sn * trig[comp, 3, 1]
                comp += 1
            a = rows[k, D_P0]
            out[ch] += a * acc0
            if ns > 1:
                out[ch + stride] += a * acc1
            if ns > 2:
                out[ch + 2 * stride] += a * acc2
            if ns > 3:
                out[ch + 3 * stride] += a * acc3
        elif TABULATED_TERMS and kind == TABULATED:
            # The segment of t is carried in the row's phase slot: the stages advance with t.
            s0, n = int(rows[k, D_TABLE_START]), int(rows[k, D_P3])
            j = segment(table, s0, n, t, int(phase[k, 0]))
            phase[k, 0] = j
            for s in range(ns):
                ts = t + offsets[s]
                out[ch + s * stride] += _tabulated_value(
                    rows, k, table, ts, segment(table, s0, n, ts, j)
                )
        elif DRYDEN_TERMS and kind == DRYDEN:
            # One sample per step: every stage of the step is on the segment of t (the last,
            # at t + h, at its end), so its two samples are read once.
            rate = rows[k, D_P1]
            j, i = _sample_segment(rows, k, t * rate)
            a, w0 = rows[k, D_P0], table[i]
            dw = table[i + 1] - w0
            for s in range(ns):
                out[ch + s * stride] += a * (w0 + ((t + offsets[s]) * rate - j) * dw)
        elif RANDOM_HOLD_TERMS and kind == RANDOM_HOLD and _held_over(rows[k, D_P1], t, t_last):
            # One value for every stage (the usual case: a hold outlasts a step).
            v = _term_value(kind, rows, k, table, t)
            for s in range(ns):
                out[ch + s * stride] += v
        else:
            for s in range(ns):
                out[ch + s * stride] += _term_value(kind, rows, k, table, t + offsets[s])


@njit(cache=True)
def _eval_many(rows, table, ts, out):
    flat = out.reshape(-1)
    for i in range(ts.size):
        disturbance_eval(rows, table, ts[i], flat, i * N_CHANNELS)
