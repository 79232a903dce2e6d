"""Batch simulation: run i of a batch is, bit for bit, the same run done alone.

GIVEN a batch of paper-scenario variants (PD, ISMC and RC, several disturbance readings and
scales, one run that diverges) WHEN it runs through :func:`rotorsmc.batch.simulate_batch`
THEN run ``i`` equals :func:`rotorsmc.simulate` of scenario ``i`` with the seed
``spawn_seeds(root, n)[i]``: status, end time, message, every metric and (with logging) every
logged sample, compared with ``==``, not a tolerance. Seeds are spawned from one SeedSequence
(Gymnasium practice), so the same root gives the same numbers and another root other numbers.
The thread count changes nothing. Simulated durations are short (<= 3 s); nothing is timed.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc import ConfigError, paper_scenario, simulate
from rotorsmc.batch import BatchResult, simulate_batch, spawn_seeds
from rotorsmc.disturbance import paper_disturbances

DURATION = 3.0  # s: long enough for the RC at disturbance scale 6 to diverge (at ~0.5 s)
ROOT_SEED = 20240917
DIVERGING = 6  # index of the run that diverges in the mixed batch


@pytest.fixture(scope="module")
def bases() -> dict:
    """The paper scenario per controller, shortened, metrics only."""
    return {
        c: paper_scenario(c).replace(duration=DURATION, log_every=0) for c in ("pd", "ismc", "rc")
    }


@pytest.fixture(scope="module")
def mixed(bases) -> list:
    """Mixed controllers, disturbance readings and scales; run DIVERGING diverges."""
    spec = [
        ("pd", "zoh", 1.0),
        ("pd", "band_limited", 0.5),
        ("ismc", "zoh", 1.0),
        ("ismc", "per_step", 2.0),
        ("rc", "zoh", 1.0),
        ("rc", "band_limited", 1.5),
        ("rc", "zoh", 6.0),  # ±7.2 N m random torques against ρ_h = 0.0795: |θ| -> π/2
        ("pd", "zoh", 0.0),
    ]
    return [
        bases[c].replace(disturbances=paper_disturbances(reading, scale=scale))
        for c, reading, scale in spec
    ]


def assert_metrics_identical(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), (k, a[k], b[k])


def assert_run_identical(batch: BatchResult, i: int, alone) -> None:
    """Run ``i`` of ``batch`` has exactly the outcome of the single run ``alone``."""
    assert batch.status[i] == alone.status
    assert int(batch.status_code[i]) == alone.status_code
    assert float(batch.t_end[i]) == alone.t_end
    assert batch.messages[i] == alone.message
    assert_metrics_identical(batch.metrics[i], alone.metrics)


def assert_batches_identical(a: BatchResult, b: BatchResult) -> None:
    assert a.status == b.status
    assert np.array_equal(a.status_code, b.status_code)
    assert np.array_equal(a.t_end, b.t_end)
    assert a.messages == b.messages
    for ma, mb in zip(a.metrics, b.metrics, strict=True):
        assert_metrics_identical(ma, mb)
    for name in ("time", "states", "signals", "n_logged"):
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if va is not None:
            assert np.array_equal(va, vb), name


@pytest.fixture(scope="module")
def mixed_batch(mixed) -> BatchResult:
    return simulate_batch(mixed, seed=ROOT_SEED)


def test_mixed_batch_has_completed_and_diverged_runs(mixed, mixed_batch):
    assert len(mixed_batch) == len(mixed)
    assert mixed_batch.status[DIVERGING] == "diverged"
    assert 0.0 < mixed_batch.t_end[DIVERGING] < DURATION
    completed = [i for i in range(len(mixed)) if i != DIVERGING]
    assert all(mixed_batch.status[i] == "completed" for i in completed)
    assert np.all(mixed_batch.t_end[completed] == DURATION)
    # No traces were asked for.
    assert mixed_batch.states is None and mixed_batch.time is None


def test_run_i_equals_the_same_run_alone(mixed, mixed_batch):
    seeds = spawn_seeds(ROOT_SEED, len(mixed))
    for i, sc in enumerate(mixed):
        assert_run_identical(mixed_batch, i, simulate(sc, seed=seeds[i], log_every=0))


def test_logged_traces_equal_the_same_run_alone(mixed):
    # 7 does not divide the 3000 steps, so the final sample is an extra, off-grid entry.
    log_every = 7
    batch = simulate_batch(mixed, seed=ROOT_SEED, log_every=log_every)
    seeds = spawn_seeds(ROOT_SEED, len(mixed))
    n_grid = round(DURATION / mixed[0].step) // log_every + 2
    assert batch.states.shape == (len(mixed), n_grid, 12)
    assert batch.signals.shape[:2] == (len(mixed), n_grid)
    assert batch.time.shape == (n_grid,)
    for i, sc in enumerate(mixed):
        alone = simulate(sc, seed=seeds[i], log_every=log_every)
        assert_run_identical(batch, i, alone)
        n = int(batch.n_logged[i])
        assert n == alone.time.size
        assert np.array_equal(batch.states[i, :n], alone.states)
        assert np.array_equal(batch.signals[i, :n], alone.signals)
        # Entries past a run's own samples are zeros (a diverged run logs fewer).
        assert not np.any(batch.states[i, n:])
        assert not np.any(batch.signals[i, n:])
        if alone.status == "completed":
            assert n == n_grid
            assert np.array_equal(batch.time, alone.time)
        else:
            # Up to its last grid sample, the diverged run shares the batch's time axis.
            assert np.array_equal(batch.time[: n - 1], alone.time[: n - 1])
    assert int(batch.n_logged[DIVERGING]) < n_grid


def test_same_root_seed_gives_identical_batches(mixed, mixed_batch):
    assert_batches_identical(mixed_batch, simulate_batch(mixed, seed=ROOT_SEED))


def test_explicit_seeds_equal_spawned_seeds(mixed, mixed_batch):
    again = simulate_batch(mixed, seeds=spawn_seeds(ROOT_SEED, len(mixed)))
    assert_batches_identical(mixed_batch, again)


def test_spawn_seeds_accepts_a_seed_sequence():
    a = spawn_seeds(7, 3)
    b = spawn_seeds(np.random.SeedSequence(7), 3)
    assert [s.generate_state(4).tolist() for s in a] == [s.generate_state(4).tolist() for s in b]
    assert len({tuple(s.generate_state(4)) for s in a}) == 3


def test_different_root_seeds_give_different_random_disturbances(mixed, mixed_batch):
    other = simulate_batch(mixed, seed=ROOT_SEED + 1)
    for i, sc in enumerate(mixed):
        stochastic = sc.disturbances.scale > 0.0
        same = other.metrics[i]["iae"] == mixed_batch.metrics[i]["iae"]
        # Every run but the undisturbed one draws its random torques from its own child seed.
        assert same != stochastic, i


def test_identical_scenarios_in_one_batch_get_independent_seeds(bases):
    sc = bases["pd"]
    batch = simulate_batch([sc] * 4, seed=ROOT_SEED)
    assert len(set(batch.metric("iae").tolist())) == 4


def test_without_a_seed_each_scenario_keeps_its_own(bases):
    scs = [bases["pd"].replace(disturbances=paper_disturbances("zoh", seed=s)) for s in (0, 0, 5)]
    batch = simulate_batch(scs)
    for i, sc in enumerate(scs):
        assert_run_identical(batch, i, simulate(sc, log_every=0))
    iae = batch.metric("iae")
    assert iae[0] == iae[1] != iae[2]


def test_thread_count_changes_nothing(mixed, mixed_batch):
    one = simulate_batch(mixed, seed=ROOT_SEED, threads=1)
    every = simulate_batch(mixed, seed=ROOT_SEED, threads=numba.config.NUMBA_NUM_THREADS)
    assert_batches_identical(one, mixed_batch)
    assert_batches_identical(every, mixed_batch)
    # The caller's thread setting is restored.
    assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS


def test_records_and_metric_views(mixed, mixed_batch):
    records = mixed_batch.records()
    assert len(records) == len(mixed)
    assert records[DIVERGING]["status"] == "diverged"
    assert records[0]["iae"] == mixed_batch.metrics[0]["iae"]
    assert np.array_equal(mixed_batch.metric("itae"), [m["itae"] for m in mixed_batch.metrics])


@settings(max_examples=8, deadline=None)
@given(
    controllers=st.lists(st.sampled_from(["pd", "ismc", "rc"]), min_size=1, max_size=4),
    scales=st.lists(st.floats(0.0, 3.0), min_size=4, max_size=4),
    root=st.integers(0, 2**32 - 1),
)
def test_property_batch_runs_equal_single_runs(bases, controllers, scales, root):
    scs = [
        bases[c].replace(duration=1.0, disturbances=paper_disturbances("zoh", scale=scales[i]))
        for i, c in enumerate(controllers)
    ]
    batch = simulate_batch(scs, seed=root)
    seeds = spawn_seeds(root, len(scs))
    for i, sc in enumerate(scs):
        assert_run_identical(batch, i, simulate(sc, seed=seeds[i], log_every=0))


# ----------------------------------------------------------------------------- validation


def test_empty_batch_is_rejected():
    with pytest.raises(ConfigError) as info:
        simulate_batch([])
    assert info.value.field == "scenarios"


@pytest.mark.parametrize(
    ("field", "value"), [("step", 0.002), ("duration", 2.0), ("integrator", "rk4")]
)
def test_mismatched_timing_is_rejected(bases, field, value):
    odd = bases["pd"].replace(**{field: value})
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"], bases["ismc"], odd])
    assert info.value.field == f"scenarios[2].{field}"
    assert info.value.value == value


def test_non_scenario_entry_is_rejected(bases):
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"], "pd"])
    assert info.value.field == "scenarios[1]"


def test_seed_and_seeds_together_are_rejected(bases):
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"]], seed=1, seeds=[1])
    assert info.value.field == "seed"


def test_wrong_number_of_seeds_is_rejected(bases):
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"], bases["pd"]], seeds=[1, 2, 3])
    assert info.value.field == "seeds"


def test_negative_log_every_is_rejected(bases):
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"]], log_every=-1)
    assert info.value.field == "log_every"


@pytest.mark.parametrize("threads", [0, numba.config.NUMBA_NUM_THREADS + 1])
def test_thread_count_out_of_range_is_rejected(bases, threads):
    with pytest.raises(ConfigError) as info:
        simulate_batch([bases["pd"]], threads=threads)
    assert info.value.field == "threads"


def test_a_reference_batch_gives_the_compiled_batch():
    from rotorsmc.batch import simulate_batch
    from rotorsmc.scenario import paper_scenario

    scenarios = [paper_scenario(c).replace(duration=1.0) for c in ("pd", "ismc", "rc-paper")]
    a = simulate_batch(scenarios, seed=3, log_every=10)
    b = simulate_batch(scenarios, seed=3, log_every=10, backend="reference")
    assert a.status == b.status
    np.testing.assert_array_equal(a.n_logged, b.n_logged)
    np.testing.assert_allclose(b.states, a.states, rtol=1e-9, atol=1e-12)
    for ma, mb in zip(a.metrics, b.metrics, strict=True):
        for k, v in ma.items():
            assert mb[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


def test_a_batch_stacks_every_field_of_a_run_model_and_the_kernel_takes_each_run_back():
    """The one description of a run's arrays is RunModel: a batch stacks each of its fields
    (zero-padded to the largest run), and the kernel's per-run view gives every run's own
    arrays back, field by field (a field left out or out of order fails here)."""
    from rotorsmc.batch import _stack
    from rotorsmc.compiled.run_model import RunModel, model_at
    from rotorsmc.rotors.config import realistic_rotors
    from rotorsmc.simulation import compile_run

    base = paper_scenario("ismc").replace(duration=1.0)
    runs = [compile_run(base), compile_run(base.replace(rotors=realistic_rotors()))]
    x0, models = _stack(runs)
    for b, run in enumerate(runs):
        view = model_at.py_func(models, b)
        assert type(view) is RunModel
        for name in RunModel._fields:
            own = np.asarray(getattr(run.model, name))
            got = np.asarray(getattr(view, name))
            assert got.dtype == own.dtype, name
            np.testing.assert_array_equal(got[tuple(slice(0, n) for n in own.shape)], own)
        np.testing.assert_array_equal(x0[b, : run.x0.size], run.x0)


def test_a_small_batch_whose_parallel_entry_point_would_compile_flies_on_one_thread(monkeypatch):
    """GIVEN a kernel whose parallel entry point is not compiled (its ~8-12 s compile) THEN a
    small batch flies through the single runs' code, with the same numbers, and a large one
    (or one that asks for threads) still compiles and uses it."""
    from rotorsmc import _numba_cache, batch
    from rotorsmc.compiled import runner as kernel

    scs = [paper_scenario("pd").replace(duration=0.5)] * 2
    parallel = simulate_batch(scs, seeds=[1, 2])  # the entry point compiled (or loaded) here
    calls = []
    real = kernel.run_batch

    def counting(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(kernel, "run_batch", counting)
    monkeypatch.setattr(_numba_cache, "dispatcher_state", lambda dispatcher: "compile")
    small = simulate_batch(scs, seeds=[1, 2])
    assert calls == [] and small.metrics == parallel.metrics
    monkeypatch.setattr(batch, "SERIAL_FIRST_BATCH_STEPS", 10)
    assert simulate_batch(scs, seeds=[1, 2]).metrics == parallel.metrics and calls == [1]
    monkeypatch.setattr(batch, "SERIAL_FIRST_BATCH_STEPS", 10**12)
    simulate_batch(scs, seeds=[1, 2], threads=2)
    assert calls == [1, 1]
