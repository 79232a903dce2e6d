"""The kernel's inlined sin/cos and atan agree with libm to within 2 ulp."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from rotorsmc.compiled.trig import REDUCTION_LIMIT, atan, sincos


@njit
def _sincos_many(xs, out):
    for i in range(xs.size):
        out[i, 0], out[i, 1] = sincos(xs[i])


@njit
def _atan_many(xs, out):
    for i in range(xs.size):
        out[i] = atan(xs[i])


def test_sincos_within_2_ulp_of_libm_across_ranges():
    rng = np.random.default_rng(0)
    for half_width in (0.8, 1.6, 10.0, 1e3, REDUCTION_LIMIT):
        xs = rng.uniform(-half_width, half_width, 200_000)
        out = np.empty((xs.size, 2))
        _sincos_many(xs, out)
        # absolute error against the value's own ulp near 1, or 2^-52 ulp near 0
        for col, ref in ((0, np.sin(xs)), (1, np.cos(xs))):
            err = np.abs(out[:, col] - ref)
            tol = 2.0 * np.maximum(np.spacing(np.abs(ref)), np.spacing(0.5))
            assert np.all(err <= tol), (half_width, col, err.max())


def test_atan_within_2_ulp_of_libm():
    rng = np.random.default_rng(1)
    edges = np.array([0.0, -0.0, 0.4375, 0.6875, 1.1875, 2.4375, 1e30, -1e30])
    xs = np.concatenate([rng.uniform(-3, 3, 200_000), rng.standard_cauchy(100_000) * 1e3, edges])
    out = np.empty(xs.size)
    _atan_many(xs, out)
    ref = np.arctan(xs)
    assert np.all(np.abs(out - ref) <= 2.0 * np.spacing(np.abs(ref)) + 1e-300)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_pythagoras_and_libm_agreement(x):
    s, c = sincos.py_func(x)
    assert abs(s * s + c * c - 1.0) <= 4e-16
    assert abs(s - math.sin(x)) <= 4.5e-16 and abs(c - math.cos(x)) <= 4.5e-16
    assert abs(atan.py_func(x) - math.atan(x)) <= 4.5e-16


def test_non_finite_inputs_follow_libm():
    out = np.empty((3, 2))
    _sincos_many(np.array([np.nan, np.inf, 1e300]), out)
    assert np.isnan(out[0]).all() and np.isnan(out[1]).all()
    assert out[2, 0] == math.sin(1e300)
    a = np.empty(2)
    _atan_many(np.array([np.inf, np.nan]), a)
    assert a[0] == math.pi / 2 and np.isnan(a[1])
