"""Metrics of signals with closed forms (trapezoid rule, so errors are O(h²))."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc.metrics import compute_metrics

H = 1e-3
T_END = 10.0
TIME = np.arange(0.0, T_END + H / 2, H)


def _metrics(error, inputs=None, actions=None):
    n = TIME.size
    inputs = np.zeros((n, 4)) if inputs is None else inputs
    return compute_metrics(TIME, error, inputs, actions)


def test_linear_error_closed_forms():
    e = np.zeros((TIME.size, 3))
    e[:, 0] = TIME  # e_x = t
    m = _metrics(e)
    assert m["iae_x"] == pytest.approx(T_END**2 / 2, rel=1e-12)
    assert m["itae_x"] == pytest.approx(T_END**3 / 3, rel=1e-6)
    assert m["ise_x"] == pytest.approx(T_END**3 / 3, rel=1e-6)
    assert m["itse_x"] == pytest.approx(T_END**4 / 4, rel=1e-6)
    assert m["iae"] == m["iae_x"]


def test_sine_error_and_norm_variant():
    e = np.zeros((TIME.size, 3))
    w = 2 * np.pi  # ten full periods
    e[:, 0] = 3 * np.sin(w * TIME)
    e[:, 1] = 4 * np.sin(w * TIME)
    m = _metrics(e)
    # ∫|a sin| over whole periods = T 2a/π; ∫ a² sin² = a² T / 2
    assert m["iae_x"] == pytest.approx(T_END * 2 * 3 / np.pi, rel=1e-5)
    assert m["ise_y"] == pytest.approx(16 * T_END / 2, rel=1e-6)
    # ‖e‖ = 5|sin|: the norm variant is 5/7 of the per-axis sum
    assert m["iae_norm"] == pytest.approx(T_END * 2 * 5 / np.pi, rel=1e-5)
    assert m["iae"] == pytest.approx(m["iae_x"] + m["iae_y"], rel=1e-14)
    assert m["ise_norm"] == m["ise"]


def test_energy_of_constant_and_sinusoidal_inputs():
    u = np.zeros((TIME.size, 4))
    u[:, 0] = 30.0
    u[:, 1] = 0.5 * np.cos(2 * np.pi * TIME)
    m = _metrics(np.zeros((TIME.size, 3)), inputs=u, actions=0.5 * u)
    assert m["energy_inputs"] == pytest.approx(900 * T_END + 0.25 * T_END / 2, rel=1e-9)
    assert m["energy_actions"] == pytest.approx(0.25 * m["energy_inputs"], rel=1e-12)
    assert m["peak_input_uz"] == 30.0
    assert m["rms_uz_bar"] == pytest.approx(15.0, rel=1e-9)


def test_chattering_index_is_total_variation_per_second():
    a = np.zeros((TIME.size, 4))
    a[:, 1] = 0.7 * np.sin(2 * np.pi * TIME)  # TV over one period = 4 × 0.7
    m = _metrics(np.zeros((TIME.size, 3)), actions=a)
    assert m["chattering_tau_phi"] == pytest.approx(4 * 0.7 * 10 / T_END, rel=1e-5)
    assert m["chattering"] == pytest.approx(m["chattering_tau_phi"])
    # high-frequency power: mean square after a first-order 5 Hz high-pass, whose power gain
    # at f is (f/fc)² / (1 + (f/fc)²)
    fast = np.zeros_like(a)
    fast[:, 2] = 0.7 * np.sin(2 * np.pi * 100 * TIME)
    mf = _metrics(np.zeros((TIME.size, 3)), actions=fast)
    for metric, f in ((m["hf_power_tau_phi"], 1.0), (mf["hf_power_tau_theta"], 100.0)):
        gain = (f / 5.0) ** 2 / (1 + (f / 5.0) ** 2)
        assert metric == pytest.approx(0.7**2 / 2 * gain, rel=0.1)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.01, 100.0), st.integers(0, 2**31))
def test_metric_scaling_laws(scale, seed):
    rng = np.random.default_rng(seed)
    e = rng.normal(size=(TIME.size, 3))
    m1, m2 = _metrics(e), _metrics(scale * e)
    for k in ("iae", "itae", "iae_norm"):
        assert m1[k] >= 0
        assert m2[k] == pytest.approx(scale * m1[k], rel=1e-9)
    for k in ("ise", "itse"):
        assert m2[k] == pytest.approx(scale**2 * m1[k], rel=1e-9)


def test_rejects_nonuniform_grid():
    with pytest.raises(ValueError, match="uniform"):
        compute_metrics(np.array([0.0, 0.1, 0.3]), np.zeros((3, 3)), np.zeros((3, 4)))
