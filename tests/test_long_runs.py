"""Long runs: bounded memory, a streamed log, and Ctrl-C that keeps what is complete."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.io import read_timeseries
from rotorsmc.scenario import paper_scenario_path
from rotorsmc.simulation import BYTES_PER_SAMPLE, log_bytes


def test_chunked_runs_give_the_numbers_of_one_call():
    sc = rotorsmc.paper_scenario("ismc").replace(duration=5.0, log_every=7)
    whole = rotorsmc.simulate(sc, chunk_steps=10**9)
    for chunk in (1, 333, 4096):
        part = rotorsmc.simulate(sc, chunk_steps=chunk)
        assert part.metrics == whole.metrics
        np.testing.assert_array_equal(part.time, whole.time)
        np.testing.assert_array_equal(part.states, whole.states)
        np.testing.assert_array_equal(part.signals, whole.signals)
        np.testing.assert_array_equal(part.signal_min, whole.signal_min)
        np.testing.assert_array_equal(part.signal_mean, whole.signal_mean)


def _random_holds(reading_rate: float | None):
    """Eq 49's cosines, per-step (None) or held random torques, and one random body torque
    that reaches two channels (φ̈ and ψ̈ through Ixz: one table read by two rows)."""
    from rotorsmc.disturbance import Disturbances, RandomHold, eq49_cosines

    terms = [
        *eq49_cosines(),
        *(RandomHold(ch, 1.2, reading_rate) for ch in ("control_tau_phi", "control_tau_theta")),
        RandomHold("accel_phi", 0.3, reading_rate, unit="N m"),
    ]
    return Disturbances(tuple(terms), seed=11)


@pytest.mark.parametrize("rate", [None, 37.0], ids=["per_step", "held_37Hz"])
def test_random_draws_laid_out_window_by_window_give_the_numbers_of_one_table(rate):
    # GIVEN a run whose random holds outnumber a chunk of steps (so they slide as windows)
    sc = rotorsmc.paper_scenario("ismc").replace(
        duration=3.0, log_every=1, disturbances=_random_holds(rate)
    )
    whole = rotorsmc.simulate(sc, chunk_steps=10**9)
    for chunk in (1, 250, 999):
        run = rotorsmc.simulation.compile_run(sc, window_steps=chunk)
        assert run.draw_windows is not None and run.model.disturbance_table.size < 3 * 3002
        part = rotorsmc.simulate(sc, chunk_steps=chunk)
        # THEN the same numbers, bit for bit
        assert part.metrics == whole.metrics
        np.testing.assert_array_equal(part.states, whole.states)
        np.testing.assert_array_equal(part.signals, whole.signals)


def test_random_draws_of_a_run_take_memory_bounded_by_its_chunk_not_its_duration():
    from rotorsmc.disturbance import paper_disturbances
    from rotorsmc.simulation import compile_run

    sc = rotorsmc.paper_scenario("pd").replace(disturbances=paper_disturbances("per_step"))
    sizes = {
        d: compile_run(sc.replace(duration=d), window_steps=10_000).model.disturbance_table.size
        for d in (20.0, 2000.0, 2e5)
    }
    # a window of 10 000 steps and a few spare values per torque, whatever the duration
    assert len(set(sizes.values())) == 1 and sizes[2e5] < 3 * 10_100
    assert compile_run(sc.replace(duration=20.0)).model.disturbance_table.size == 3 * 20_002
    # and simulate lays a day-long run out with windows of DRAW_WINDOW_STEPS (not run here)
    from rotorsmc.simulation import CHUNK_STEPS, DRAW_WINDOW_STEPS, _CompiledRunner

    runner = _CompiledRunner(sc.replace(duration=86_400.0), None, 0, None, None, CHUNK_STEPS)
    assert runner.chunk == DRAW_WINDOW_STEPS
    assert runner.run_arrays.model.disturbance_table.size < 3 * (DRAW_WINDOW_STEPS + 100)


@settings(max_examples=60, deadline=None)
@given(
    rate=st.sampled_from([1.0, 7.3, 1000.0, 2500.0]),
    spans=st.lists(st.integers(0, 700), min_size=1, max_size=12),
)
def test_a_sliding_window_reads_the_values_of_the_whole_draw(rate, spans):
    # GIVEN a hold of `rate` Hz in a 3 s run at h = 1 ms advanced by spans of steps
    from rotorsmc.compiled.disturbances import _term_value
    from rotorsmc.compiled.layout import RANDOM_HOLD
    from rotorsmc.disturbance import Disturbances, RandomHold

    h, duration = 1e-3, 3.0
    d = Disturbances((RandomHold("accel_x", 1.0, rate),), seed=3)
    rows_full, table_full = d.compile(duration, h)
    rows, table, windows = d.compile_windowed(duration, h, window_steps=700)
    k = 0
    for span in spans:
        stop = min(k + span, 3000)
        if windows is not None:  # None: the whole draw fits in one window
            windows.cover(k * h, (stop + 1) * h)
        # THEN every stage time of the span reads the value the whole table holds
        for step in range(k, stop + 1):
            for c in (0.0, 0.5, 0.75, 1.0):
                t = (step + c) * h
                assert _term_value(RANDOM_HOLD, rows, 0, table, t) == _term_value(
                    RANDOM_HOLD, rows_full, 0, table_full, t
                )
        k = stop


def _dryden_and_holds():
    """Eq 49's cosines, Dryden gusts on accel_x/y/z (three rows on three blocks of one
    table) and a per-step random torque."""
    from rotorsmc.disturbance import Disturbances, Dryden, RandomHold, eq49_cosines

    terms = [
        *eq49_cosines(),
        Dryden(0.3, "moderate", 10.0, mean_wind=(4.0, 1.0, 0.0)),
        RandomHold("control_tau_phi", 1.2, None),
    ]
    return Disturbances(tuple(terms), seed=13)


def test_dryden_gusts_laid_out_window_by_window_give_the_numbers_of_one_table():
    # GIVEN a run whose Dryden samples (one per step and axis) outnumber a chunk of steps
    sc = rotorsmc.paper_scenario("ismc").replace(
        duration=3.0, log_every=1, disturbances=_dryden_and_holds()
    )
    whole = rotorsmc.simulate(sc, chunk_steps=10**9)
    for chunk in (1, 250, 999):
        run = rotorsmc.simulation.compile_run(sc, window_steps=chunk)
        assert run.draw_windows is not None and run.model.disturbance_table.size < 4 * 3002
        part = rotorsmc.simulate(sc, chunk_steps=chunk)
        # THEN the same numbers, bit for bit: the filter state and the generator go on from
        # window to window
        assert part.metrics == whole.metrics
        np.testing.assert_array_equal(part.states, whole.states)
        np.testing.assert_array_equal(part.signals, whole.signals)


def test_dryden_samples_take_memory_bounded_by_the_chunk_not_the_duration():
    from rotorsmc.simulation import compile_run

    sc = rotorsmc.paper_scenario("pd").replace(disturbances=_dryden_and_holds())
    sizes = {
        d: compile_run(sc.replace(duration=d), window_steps=10_000).model.disturbance_table.size
        for d in (20.0, 2000.0, 2e5)
    }
    assert len(set(sizes.values())) == 1 and sizes[2e5] < 4 * 10_100


@settings(max_examples=40, deadline=None)
@given(spans=st.lists(st.integers(0, 700), min_size=1, max_size=12))
def test_a_sliding_dryden_window_reads_the_values_of_the_whole_draw(spans):
    # GIVEN Dryden gusts in a 3 s run at h = 1 ms advanced by spans of steps
    from rotorsmc.compiled.disturbances import _term_value
    from rotorsmc.compiled.layout import DRYDEN
    from rotorsmc.disturbance import Disturbances, Dryden

    h, duration = 1e-3, 3.0
    d = Disturbances((Dryden(0.5, "severe", 30.0, speed=8.0),), seed=4)
    rows_full, table_full = d.compile(duration, h)
    rows, table, windows = d.compile_windowed(duration, h, window_steps=700)
    assert windows is not None
    k = 0
    for span in spans:
        stop = min(k + span, 3000)
        windows.cover(k * h, (stop + 1) * h)
        # THEN every stage time of the span reads, on each axis, the value the whole table holds
        for step in range(k, stop + 1):
            for c in (0.0, 0.5, 0.75, 1.0):
                t = (step + c) * h
                for axis in range(3):
                    assert _term_value(DRYDEN, rows, axis, table, t) == _term_value(
                        DRYDEN, rows_full, axis, table_full, t
                    )
        k = stop


def _noisy_sensing():
    """Every sensor option that draws (noise and bias walk at 1 kHz, 240 Hz, 37.3 Hz) with
    latencies: windows of several rates, lags and offsets."""
    from rotorsmc.sensing import sensing_preset

    mocap = sensing_preset("mocap", seed=5)
    walk = dataclasses.replace(mocap.velocity, bias_walk=0.01, rate=37.3, latency=0.003)
    gyro = dataclasses.replace(mocap.rate, bias_walk=1e-4)
    return mocap.replace(velocity=walk, rate=gyro)


def test_sensor_draws_laid_out_window_by_window_give_the_numbers_of_one_table():
    # GIVEN a run whose sensors draw more than a chunk of steps reads (so they slide)
    sc = rotorsmc.paper_scenario("pd").replace(duration=3.0, log_every=1, sensing=_noisy_sensing())
    whole = rotorsmc.simulate(sc, chunk_steps=10**9)
    assert rotorsmc.simulation.compile_run(sc).draw_windows is None
    for chunk in (1, 250, 999):
        run = rotorsmc.simulation.compile_run(sc, window_steps=chunk)
        assert run.draw_windows is not None and run.model.sensing_draws.size < 20 * (chunk + 9)
        part = rotorsmc.simulate(sc, chunk_steps=chunk)
        # THEN the same numbers, bit for bit
        assert part.metrics == whole.metrics
        np.testing.assert_array_equal(part.states, whole.states)
        np.testing.assert_array_equal(part.signals, whole.signals)


def test_sensor_draws_take_memory_bounded_by_the_chunk_not_the_duration():
    from rotorsmc.simulation import compile_run

    sc = rotorsmc.paper_scenario("pd").replace(sensing=_noisy_sensing())
    sizes = {
        d: compile_run(sc.replace(duration=d), window_steps=10_000).model.sensing_draws.size
        for d in (20.0, 2000.0, 2e5)
    }
    # per draw block (18: noise on 12 channels, a walk on 6) one chunk's samples and a few
    # spare, whatever the duration: what a whole 10 000-step run holds, and 8 per block
    one_chunk = compile_run(sc.replace(duration=10.0)).model.sensing_draws.size
    assert len(set(sizes.values())) == 1 and sizes[2e5] <= one_chunk + 18 * 8
    assert compile_run(sc.replace(duration=20.0)).model.sensing_draws.size > 1.9 * one_chunk


@settings(max_examples=40, deadline=None)
@given(spans=st.lists(st.integers(0, 700), min_size=1, max_size=12))
def test_a_sliding_sensor_window_reads_the_draws_of_the_whole_table(spans):
    # GIVEN the sensors' parameters and draws for a whole 3 s run and as windows of 700 steps
    h, duration = 1e-3, 3.0
    sensing = _noisy_sensing()
    params_full, draws_full = sensing.compile(duration, h)
    params, draws, windows = sensing.compile_windowed(duration, h, window_steps=700)
    assert windows is not None
    k = 0
    for span in spans:
        stop = min(k + span, 3000)
        windows.cover(k * h, (stop + 1) * h)
        # THEN every draw a sample of the span reads (offset + index) is the whole table's
        for w in windows.windows:
            lo = max(0, math.floor(k * w.rate + 1e-9) - w.lag)
            hi = min(w.total, math.floor(stop * w.rate + 1e-9) + 1)
            for j in range(lo, hi):
                assert draws[int(params[w.at]) + j] == draws_full[int(params_full[w.at]) + j]
        k = stop


def test_a_diverging_run_in_chunks_stops_at_the_same_step():
    sc = rotorsmc.paper_scenario("rc-paper").replace(duration=20.0)
    a = rotorsmc.simulate(sc, chunk_steps=10**9)
    b = rotorsmc.simulate(sc, chunk_steps=1000)
    assert (a.status, a.t_end, a.message) == (b.status, b.t_end, b.message)
    assert a.metrics == b.metrics


def test_a_log_over_the_budget_is_refused_with_the_estimate():
    sc = rotorsmc.paper_scenario().replace(duration=1e9, log_every=10)
    need = log_bytes(sc.n_steps, 10)
    assert need == (sc.n_steps // 10 + 2) * BYTES_PER_SAMPLE
    with pytest.raises(ValueError, match="GB of log, over the") as err:
        rotorsmc.simulate(sc)
    assert "\n" not in str(err.value) and str(err.value).startswith("simulation.log_every = 10")


def test_the_envelope_shows_the_switching_a_decimated_log_aliases():
    sc = rotorsmc.paper_scenario("ismc").replace(duration=40.0, log_every=10)
    r = rotorsmc.simulate(sc)
    every = rotorsmc.simulate(sc, log_every=1)
    uz = rotorsmc.conventions.Sig.UZ_BAR
    # GIVEN ISMC's ±ρ G B switching of ū_z, WHEN logged every 10th step, THEN each interval's
    # min and max are those of the 10 steps it covers (the samples alone alias to one side).
    for j in (100, 1000, 3000):
        steps = every.signals[10 * (j - 1) + 1 : 10 * j + 1, uz]
        assert r.signal_min[j, uz] == pytest.approx(steps.min(), rel=1e-12)
        assert r.signal_max[j, uz] == pytest.approx(steps.max(), rel=1e-12)
        assert r.signal_mean[j, uz] == pytest.approx(steps.mean(), rel=1e-12)
    late = slice(1000, None)
    spans = (r.signal_max[late, uz] > 7.0) & (r.signal_min[late, uz] < -7.0)
    assert spans.mean() > 0.9  # almost every interval switches both ways
    one_sided = (r.signals[late, uz] > 0).mean()
    assert 0.05 < one_sided < 0.95


def test_the_reference_backend_logs_the_same_envelope():
    sc = rotorsmc.paper_scenario("ismc").replace(duration=1.0, log_every=10)
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    for name in ("signal_min", "signal_max", "signal_mean"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-9, atol=1e-9)


def test_a_streamed_log_equals_the_in_memory_one(tmp_path):
    sc = rotorsmc.paper_scenario("pd").replace(duration=30.0, log_every=3)
    memory = rotorsmc.simulate(sc)
    streamed = rotorsmc.simulate(sc, stream_to=tmp_path / "ts.parquet", chunk_steps=4000)
    assert streamed.log_file == tmp_path / "ts.parquet"
    assert streamed.metrics == memory.metrics
    cols, meta = read_timeseries(tmp_path / "ts.parquet")
    expected = memory.columns()
    assert set(cols) == set(expected)
    for name, values in expected.items():
        np.testing.assert_array_equal(cols[name], values, err_msg=name)
    assert meta["status"] == "completed"
    assert list(tmp_path.iterdir()) == [tmp_path / "ts.parquet"]  # no temporary left


def test_the_cli_streams_a_log_over_its_budget(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["simulate", str(paper_scenario_path()), "--out", str(out), "--duration", "20"]
    assert main([*args, "--log-every", "1", "--log-budget", "0.001"]) == 0
    cols, meta = read_timeseries(out / "timeseries.parquet")
    assert cols["time"].size == 20_001 and meta["t_end"] == 20.0
    assert (out / "quicklook.png").exists()


def _start(args, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen(
        [sys.executable, "-m", "rotorsmc", *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_ctrl_c_ends_a_long_simulate_within_a_second_and_keeps_the_run(tmp_path):
    # warm the kernel cache in this process's files first (a cold compile is not the test)
    rotorsmc.simulate(rotorsmc.paper_scenario().replace(duration=1.0))
    out = tmp_path / "long"
    proc = _start(
        ["simulate", str(paper_scenario_path()), "--out", str(out), "--duration", "20000",
         "--log-every", "100"],
        tmp_path,
    )  # fmt: skip
    # wait until the run is well under way: its log streams into the temporary folder that
    # replaces --out at the end (a fixed sleep could land in the start-up, before the first
    # chunk, where Ctrl-C stops the command without a result)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        logs = [p for p in tmp_path.glob(".long.tmp-*/*timeseries.parquet*") if p.is_file()]
        if logs and max(p.stat().st_size for p in logs) > 1_000_000:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    # the process returns once it has written the partial run; the run itself stops at the
    # next chunk (~0.2 s); writing the files takes the rest
    assert proc.returncode == 130, stderr
    assert time.perf_counter() - sent < 10.0
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "interrupted" and 0 < data["t_end"] < 20000
    cols, meta = read_timeseries(out / "timeseries.parquet")
    assert meta["status"] == "interrupted"
    assert cols["time"][-1] == pytest.approx(data["t_end"])
    assert "interrupted at t =" in stdout


def test_a_streamed_preview_keeps_the_envelope_of_the_samples_it_stands_for(tmp_path, monkeypatch):
    from rotorsmc import simulation

    monkeypatch.setattr(simulation, "PREVIEW_SAMPLES", 1000)
    sc = rotorsmc.paper_scenario("ismc").replace(duration=20.0, log_every=2)
    preview = rotorsmc.simulate(sc, stream_to=tmp_path / "t.parquet", chunk_steps=5000)
    full = rotorsmc.simulate(sc)
    s = preview.log_stride
    assert s > 1 and preview.time.size <= 1000
    uz = rotorsmc.conventions.Sig.UZ_BAR
    for k in (10, 333, 700):
        i = int(np.searchsorted(full.time, preview.time[k]))
        window = slice(max(i - s + 1, 0), i + 1)
        if int(np.searchsorted(full.time, preview.time[k - 1])) < window.start:
            continue  # a window cut by a chunk boundary covers less
        assert preview.signal_min[k, uz] == full.signal_min[window, uz].min()
        assert preview.signal_max[k, uz] == full.signal_max[window, uz].max()
