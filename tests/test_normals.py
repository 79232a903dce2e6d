"""The compiled normal draws are numpy's (rotorsmc.compiled.normals): the same PCG64 states, the
same float32 (sensors) and float64 (Dryden gusts) ziggurat normals, however they are split, the
generator left where numpy leaves it; the fallback to numpy where they would not be."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from rotorsmc.compiled import normals
from rotorsmc.compiled.normals import (
    ST_HIGH,
    ST_INC_HIGH,
    ST_INC_LOW,
    ST_LOW,
    NormalStream,
    _mul_high,
    agrees_with_numpy,
    agrees_with_numpy_double,
    pcg64_state,
    standard_normal_into,
)
from rotorsmc.sensing import channel_draws


@njit(cache=True)
def _high_product(a, b):
    return _mul_high(a, b)


def test_the_compiled_generator_is_in_use_here():
    # WHEN the once-per-process check runs on this machine
    # THEN it holds: every compiled run's sensor draws come from the compiled copy (were it
    # False, runs would still be right, by numpy's generator, but the copy would be untested)
    assert agrees_with_numpy()


@given(st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1))
def test_the_high_half_of_a_product_is_the_integer_one(a, b):
    assert int(_high_product(np.uint64(a), np.uint64(b))) == (a * b) >> 64


@given(st.integers(0, 2**128 - 1), st.integers(0, 40))
def test_a_seed_starts_the_state_numpy_s_pcg64_starts_in(entropy, spawn):
    # GIVEN any seed sequence, a spawned child included (how sensor channels are seeded)
    seed = np.random.SeedSequence(entropy).spawn(spawn + 1)[spawn]
    state = pcg64_state(seed)
    expected = np.random.PCG64(seed).state["state"]
    assert (int(state[ST_HIGH]) << 64 | int(state[ST_LOW])) == expected["state"]
    assert (int(state[ST_INC_HIGH]) << 64 | int(state[ST_INC_LOW])) == expected["inc"]


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**63 - 1),
    st.lists(st.integers(0, 3000), min_size=1, max_size=6),
    st.booleans(),
)
def test_draws_split_any_way_are_numpy_s_bit_for_bit(entropy, counts, as_float64):
    # GIVEN a stream asked for its draws in pieces of any size (odd sizes split a 64-bit
    # output between two calls), into float32 or float64 arrays
    seed = np.random.SeedSequence(entropy)
    stream = NormalStream(seed)
    dtype = np.float64 if as_float64 else np.float32
    got = np.concatenate([stream.fill(np.empty(n, dtype=dtype)) for n in counts])
    # THEN numpy's one call gives the same numbers
    expected = np.random.default_rng(seed).standard_normal(sum(counts), dtype=np.float32)
    np.testing.assert_array_equal(got, expected.astype(dtype))


def test_the_ziggurat_s_rare_branches_give_numpy_s_values():
    # GIVEN enough draws that the base strip's tail (|x| > r = 3.654) and the wedges are taken
    # many times (the tail ~1 in 3800 draws, a wedge ~1 in 100)
    n = 1 << 20
    seed = np.random.SeedSequence(7)
    got = NormalStream(seed).draw(n)
    expected = np.random.default_rng(seed).standard_normal(n, dtype=np.float32)
    # THEN the tail is there, on both sides, and every value is numpy's
    assert (got > 3.6541529).sum() > 50 and (got < -3.6541529).sum() > 50
    np.testing.assert_array_equal(got, expected)
    # AND the stream went on where numpy's generator does
    rng = np.random.default_rng(seed)
    rng.standard_normal(n, dtype=np.float32)
    stream = NormalStream(seed)
    stream.draw(n)
    np.testing.assert_array_equal(stream.draw(5), rng.standard_normal(5, dtype=np.float32))


def test_a_generator_that_disagrees_falls_back_to_numpy(monkeypatch):
    # GIVEN a process where the check failed (another numpy's generator, other tables)
    monkeypatch.setattr(normals, "agrees_with_numpy", lambda: False)
    seed = np.random.SeedSequence(3)
    stream = NormalStream(seed)
    # THEN the stream is numpy's own generator, and gives its numbers
    assert stream._numpy is not None
    got = np.concatenate([stream.draw(3), stream.draw(1000)])
    np.testing.assert_array_equal(
        got, np.random.default_rng(seed).standard_normal(1003, dtype=np.float32)
    )


@pytest.mark.parametrize("count", [1, 2, 999])
def test_the_compiled_tables_hold_the_reference_model_s_draws(count):
    # GIVEN a channel's seed: the reference model draws by numpy (channel_draws)
    seed = np.random.SeedSequence(11).spawn(4)[3]
    reference = channel_draws(seed, count)
    # THEN the compiled layout's stream gives the same float64 table
    np.testing.assert_array_equal(NormalStream(seed).fill(np.empty(count)), reference)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**63 - 1),
    st.lists(st.integers(0, 2000), min_size=1, max_size=5),
    st.integers(0, 3),
)
def test_a_generator_s_double_normals_are_numpy_s_and_it_goes_on_as_numpy_s(
    entropy, counts, float32_words
):
    # GIVEN two generators of one seed, each left mid-way (32-bit words kept by float32 draws)
    ours, numpys = np.random.default_rng(entropy), np.random.default_rng(entropy)
    for g in (ours, numpys):
        g.random(float32_words, dtype=np.float32)
    # WHEN one draws its double-precision normals (shaped as a Dryden term's, a step's five
    # at once) through the compiled copy and the other by numpy
    got = [standard_normal_into(ours, np.empty((n, 5))) for n in counts]
    expected = [numpys.standard_normal((n, 5)) for n in counts]
    # THEN the numbers are the same, and both go on with the same next draws of every kind
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)
    assert ours.random(dtype=np.float32) == numpys.random(dtype=np.float32)
    assert ours.standard_normal() == numpys.standard_normal()


def test_the_double_ziggurat_s_rare_branches_give_numpy_s_values():
    n = 1 << 20
    got = standard_normal_into(np.random.default_rng(9), np.empty(n))
    assert (got > 3.6541528853610088).sum() > 50 and (got < -3.6541528853610088).sum() > 50
    np.testing.assert_array_equal(got, np.random.default_rng(9).standard_normal(n))


def test_another_bit_generator_draws_by_numpy():
    # GIVEN a generator that is not PCG64: numpy draws (its numbers, its state)
    ours, numpys = (np.random.Generator(np.random.Philox(4)) for _ in range(2))
    np.testing.assert_array_equal(
        standard_normal_into(ours, np.empty((7, 5))), numpys.standard_normal((7, 5))
    )
    assert ours.random() == numpys.random()


def test_the_compiled_double_generator_is_in_use_here():
    assert agrees_with_numpy_double()
