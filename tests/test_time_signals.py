"""The stepper's per-stage evaluators (carried phases, shared holds) equal the direct ones.

The kernel evaluates the reference and the disturbances for all stages of a step at once,
carrying the phases of cosines and band-limited components by rotations (re-anchored every
ANCHOR_STEPS steps). Over a few anchors each stage value must equal the direct evaluation at
``t + c_s h`` to rounding: ~1e-13 of the amplitude after 1000 rotations.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from rotorsmc.compiled.disturbances import (
    carried_slots,
    disturbance_eval,
    disturbance_eval_stages,
    stage_rotations,
)
from rotorsmc.compiled.layout import ANCHOR_STEPS, N_REF_OUT
from rotorsmc.compiled.signals import reference_eval, reference_eval_stages, stage_rotation
from rotorsmc.conventions import N_CHANNELS
from rotorsmc.disturbance import (
    BandLimitedNoise,
    Constant,
    Cosine,
    Disturbances,
    Pulse,
    RandomHold,
    Sawtooth,
)
from rotorsmc.integrator import get_integrator
from rotorsmc.reference import Circle, Lissajous, PaperTrajectory, Step

H = 1e-3


@njit(cache=False)
def _disturbance_both(rows, table, h, n, offsets):
    ns = offsets.size
    slots = carried_slots(rows)
    trig = np.zeros((slots, ns + 1, 2))
    phase = np.zeros((slots, 2))
    stage_rotations(rows, table, offsets, h, trig)
    staged = np.zeros((n, ns, N_CHANNELS))
    direct = np.zeros((n, ns, N_CHANNELS))
    flat = np.zeros(ns * N_CHANNELS)
    one = np.zeros(N_CHANNELS)
    until = 0
    for k in range(n):
        anchor = until == 0
        until = ANCHOR_STEPS - 1 if anchor else until - 1
        t = k * h
        disturbance_eval_stages(rows, table, t, offsets, trig, phase, anchor, flat, 0, N_CHANNELS)
        for s in range(ns):
            disturbance_eval(rows, table, k * h + offsets[s], one, 0)
            for c in range(N_CHANNELS):
                staged[k, s, c] = flat[s * N_CHANNELS + c]
                direct[k, s, c] = one[c]
    return staged, direct


@njit(cache=False)
def _reference_both(kind, p, h, n, offsets):
    ns = offsets.size
    trig = np.zeros((ns + 1, 3))
    phase = np.zeros(2)
    stage_rotation(kind, p, offsets, h, trig)
    staged = np.zeros((n, ns, N_REF_OUT))
    direct = np.zeros((n, ns, N_REF_OUT))
    flat = np.zeros(ns * N_REF_OUT)
    one = np.zeros(N_REF_OUT)
    until = 0
    for k in range(n):
        anchor = until == 0
        until = ANCHOR_STEPS - 1 if anchor else until - 1
        reference_eval_stages(kind, p, k * h, offsets, trig, phase, anchor, flat, 0, N_REF_OUT)
        for s in range(ns):
            reference_eval(kind, p, k * h + offsets[s], one, 0)
            for c in range(N_REF_OUT):
                staged[k, s, c] = flat[s * N_REF_OUT + c]
                direct[k, s, c] = one[c]
    return staged, direct


def _offsets(method: str) -> np.ndarray:
    return np.ascontiguousarray(get_integrator(method).arrays()[2] * H)


EVERY_KIND = Disturbances(
    (
        Cosine("accel_x", 0.1, 0.1),
        Cosine("accel_y", 0.1, 0.1),  # shares the evaluation of the one above
        Cosine("accel_z", 0.3, 12.54, phase=0.7, offset=0.05),
        Sawtooth("control_uz_bar", 1.2, 1.5),
        Sawtooth("accel_phi", 0.4, 7.0, bipolar=False),
        RandomHold("control_tau_phi", 1.2, 2.0),
        RandomHold("control_tau_theta", 1.2, None),  # a new value every step
        BandLimitedNoise("control_tau_psi", 1.2, 2.0),
        BandLimitedNoise("accel_theta", 0.5, 40.0, components=7),
        Constant("accel_psi", 0.25),
        Pulse("accel_x", 2.0, 0.3, 0.9),
    ),
    seed=5,
)


@pytest.mark.parametrize("method", ["bs3", "rk4", "euler"])
def test_disturbance_stages_equal_direct_evaluation(method):
    n = 2 * ANCHOR_STEPS + 500  # across two re-anchorings
    rows, table = EVERY_KIND.compile(n * H, H)
    staged, direct = _disturbance_both(rows, table, H, n, _offsets(method))
    assert np.abs(direct).max() > 1.0  # the signals are there
    np.testing.assert_allclose(staged, direct, rtol=0, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    w=st.floats(0.0, 200.0),
    phase=st.floats(-10.0, 10.0),
    cutoff=st.floats(0.1, 50.0),
    seed=st.integers(0, 2**31),
)
def test_carried_phases_track_any_frequency(w, phase, cutoff, seed):
    d = Disturbances(
        (Cosine("accel_x", 1.0, w, phase=phase), BandLimitedNoise("accel_y", 1.0, cutoff, 5)),
        seed=seed,
    )
    n = ANCHOR_STEPS + 200
    rows, table = d.compile(n * H, H)
    staged, direct = _disturbance_both(rows, table, H, n, _offsets("bs3"))
    np.testing.assert_allclose(staged, direct, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "reference",
    [
        PaperTrajectory(),
        PaperTrajectory(z_transition=2.0),
        Step(),
        Circle(),
        Lissajous(),
    ],
    ids=["table2", "table2-smoothed", "step", "circle", "lissajous"],
)
def test_reference_stages_equal_direct_evaluation_over_100_s(reference):
    n = 100_000  # every Table 2 segment
    staged, direct = _reference_both(reference.kind, reference.to_array(), H, n, _offsets("bs3"))
    np.testing.assert_allclose(staged, direct, rtol=0, atol=1e-11)
