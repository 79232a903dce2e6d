"""Disturbances: eq 49 values, the control-signal signals, seeding, composition."""

from __future__ import annotations

import numpy as np
import pytest

import rotorsmc
from rotorsmc import ConfigError
from rotorsmc.conventions import CHANNELS
from rotorsmc.disturbance import (
    BandLimitedNoise,
    Constant,
    Cosine,
    Disturbances,
    Pulse,
    RandomHold,
    Sawtooth,
    paper_disturbances,
)

T = np.linspace(0.0, 20.0, 20001)


def col(name):
    return CHANNELS.index(name)


def test_eq49_values():
    d = paper_disturbances().evaluate(T)
    np.testing.assert_allclose(d[:, col("accel_x")], 0.1 * np.cos(0.1 * T), atol=1e-15)
    np.testing.assert_allclose(d[:, col("accel_y")], 0.1 * np.cos(0.1 * T), atol=1e-15)
    np.testing.assert_allclose(d[:, col("accel_z")], 0.1 * np.cos(3.3 * T), atol=1e-15)
    np.testing.assert_allclose(d[:, col("accel_phi")], 0.05 * np.cos(12.54 * T), atol=1e-15)
    np.testing.assert_allclose(d[:, col("accel_theta")], 0.05 * np.cos(12.54 * T), atol=1e-15)
    np.testing.assert_allclose(d[:, col("accel_psi")], 0.1 * np.cos(0.1 * T), atol=1e-15)


def test_sawtooth_bipolar_and_unipolar():
    bi = Disturbances((Sawtooth("control_uz_bar", 1.2, 1.5),)).evaluate(T)[:, col("control_uz_bar")]
    assert bi.min() == pytest.approx(-1.2, abs=2e-3) and bi.max() == pytest.approx(1.2, abs=2e-3)
    uni = Disturbances((Sawtooth("control_uz_bar", 1.2, 1.5, bipolar=False),)).evaluate(T)
    assert uni[:, col("control_uz_bar")].min() >= 0.0
    # period 1/1.5 s
    t0 = 0.1
    d = Disturbances((Sawtooth("control_uz_bar", 1.2, 1.5),))
    assert d.evaluate(np.array([t0]))[0, 6] == pytest.approx(
        d.evaluate(np.array([t0 + 2 / 1.5]))[0, 6]
    )


def test_random_hold_is_held_bounded_and_seeded():
    d = Disturbances((RandomHold("control_tau_phi", 1.2, 2.0),), seed=7)
    v = d.evaluate(T)[:, col("control_tau_phi")]
    assert np.all(np.abs(v) <= 1.2)
    # constant on each 0.5 s interval, changing between them
    for k in range(10):
        seg = v[(T >= 0.5 * k + 1e-6) & (T < 0.5 * (k + 1) - 1e-6)]
        assert np.ptp(seg) == 0.0
    assert len(np.unique(v)) >= 35
    np.testing.assert_array_equal(v, d.evaluate(T)[:, col("control_tau_phi")])
    other = Disturbances((RandomHold("control_tau_phi", 1.2, 2.0),), seed=8).evaluate(T)
    assert not np.array_equal(v, other[:, col("control_tau_phi")])


def test_band_limited_bound():
    v = Disturbances((BandLimitedNoise("control_tau_theta", 1.2, 2.0),)).evaluate(T)
    assert np.max(np.abs(v)) <= 1.2


def test_terms_compose_by_summation():
    a = Cosine("accel_x", 0.3, 2.0, phase=0.4, offset=0.1)
    b = Constant("accel_x", -0.2)
    c = Pulse("accel_x", 1.0, 5.0, 6.0)
    total = Disturbances((a, b, c)).evaluate(T)[:, 0]
    expected = 0.3 * np.cos(2 * T + 0.4) + 0.1 - 0.2 + ((T >= 5) & (T < 6))
    np.testing.assert_allclose(total, expected, atol=1e-15)
    bounds = Disturbances((a, b, c)).channel_bounds()["accel_x"]
    assert bounds[0] == pytest.approx(0.4 + 0.2 + 1.0)


def test_scale_multiplies_amplitudes():
    base = paper_disturbances().evaluate(T)
    double = paper_disturbances(scale=2.0).evaluate(T)
    np.testing.assert_allclose(double, 2 * base, atol=1e-14)


def test_validation_names_fields():
    with pytest.raises(ConfigError, match="disturbance.channel"):
        Cosine("accel_w", 1.0, 1.0)
    with pytest.raises(ConfigError, match="disturbance.frequency"):
        Sawtooth("control_uz_bar", 1.0, -1.0)
    with pytest.raises(ConfigError, match="disturbances.random_reading"):
        paper_disturbances("white")


def test_same_seed_same_numbers_other_seed_other_numbers(paper):
    sc = paper.replace(duration=5.0)
    a = rotorsmc.simulate(sc, seed=11)
    b = rotorsmc.simulate(sc, seed=11)
    c = rotorsmc.simulate(sc, seed=12)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.signals, b.signals)
    assert a.metrics == b.metrics
    assert not np.array_equal(a.states, c.states)
    assert a.metrics["iae"] != c.metrics["iae"]


def test_term_i_draws_from_child_i_of_the_seed_and_a_seed_can_be_reused():
    d = paper_disturbances("zoh")
    parent = np.random.SeedSequence(2024)
    rows1, table1 = d.compile(10.0, 1e-3, parent)
    rows2, table2 = d.compile(10.0, 1e-3, parent)  # the same object again
    np.testing.assert_array_equal(table1, table2)
    np.testing.assert_array_equal(rows1, rows2)
    # Term i's table is what numpy's i-th spawned child draws (RandomHold.compile's draw).
    children = np.random.SeedSequence(2024).spawn(len(d.terms))
    expected = []
    for i, term in enumerate(d.terms):
        if term.stochastic:
            n = int(np.ceil(10.0 * term.frequency)) + 2
            expected.append(np.random.default_rng(children[i]).uniform(-1.0, 1.0, n))
    np.testing.assert_array_equal(table1, np.concatenate(expected))
