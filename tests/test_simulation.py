"""The runner: equilibria, the paper scenario, divergence, logging, online metrics."""

from __future__ import annotations

import numpy as np
import pytest

import rotorsmc
from rotorsmc.conventions import SIGNAL_NAMES, Sig
from rotorsmc.io import read_timeseries, signal_units
from rotorsmc.metrics import compute_metrics
from rotorsmc.reference import Step


def test_hover_stays_put_for_100_s_and_energy_is_m2g2T(hover_scenario):
    r = rotorsmc.simulate(hover_scenario)
    assert r.status == "completed" and r.t_end == 100.0
    x0 = np.array(hover_scenario.initial_state)
    deviation = np.max(np.abs(r.states - x0))
    print("hover deviation", deviation)
    assert deviation <= 1e-12
    v = hover_scenario.vehicle
    expected = v.mass**2 * v.gravity**2 * 100.0
    assert r.metrics["energy_inputs"] == pytest.approx(expected, rel=1e-9)
    assert r.metrics["energy_actions"] == 0.0
    assert r.metrics["iae"] <= 1e-9


@pytest.mark.parametrize("model", ["paper", "rigid_body"])
def test_hover_equilibrium_for_both_plants(hover_scenario, model):
    sc = hover_scenario.replace(vehicle=rotorsmc.Vehicle(model=model), duration=10.0)
    r = rotorsmc.simulate(sc)
    assert np.max(np.abs(r.states - np.array(sc.initial_state))) <= 1e-12


def test_paper_scenario_pd_completes_100_s(paper):
    r = rotorsmc.simulate(paper, log_every=0)
    assert r.status == "completed"
    assert r.t_end == pytest.approx(100.0)
    for k in ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions"):
        assert np.isfinite(r.metrics[k]) and r.metrics[k] > 0
    # thrust hovers around m g, so the energy on the applied inputs is about (m g)² T
    assert r.metrics["energy_inputs"] == pytest.approx(paper.vehicle.hover_thrust**2 * 100, rel=0.3)


def test_online_metrics_equal_offline_metrics_on_the_full_log(paper):
    sc = paper.replace(duration=5.0)
    r = rotorsmc.simulate(sc, log_every=1)
    offline = compute_metrics(r.time, r.position_error, r.inputs, r.actions)
    for k in (
        "iae",
        "itae",
        "ise",
        "itse",
        "energy_inputs",
        "energy_actions",
        "chattering",
        "iae_norm",
        "hf_power_tau_phi",
    ):
        assert offline[k] == pytest.approx(r.metrics[k], rel=1e-12), k


def test_decimated_log_keeps_endpoints_and_metrics(paper):
    sc = paper.replace(duration=3.0)
    full = rotorsmc.simulate(sc, log_every=1)
    dec = rotorsmc.simulate(sc, log_every=7)
    assert dec.time[0] == 0.0 and dec.time[-1] == pytest.approx(3.0)
    assert dec.metrics == full.metrics
    idx = np.searchsorted(full.time, dec.time[:-1])
    np.testing.assert_array_equal(full.states[idx], dec.states[:-1])
    none = rotorsmc.simulate(sc, log_every=0)
    assert none.time.size == 0 and none.metrics == full.metrics


def test_divergence_is_a_status_with_time_and_data_kept(paper):
    # A huge step of position with max tilt near 90° and slow inner loops drives φ past π/2.
    unstable = rotorsmc.controllers.PD(
        {"z": (2.0, 1.0), "phi": (0.05, 0.01), "theta": (0.05, 0.01), "psi": (2.5, 1.0)}
    )
    sc = paper.replace(
        controller=unstable,
        reference=Step(start=(4.0, 2.0, 0.02), end=(40.0, 2.0, 0.02), time=0.5),
        architecture=rotorsmc.architecture.OuterLoop(max_tilt_deg=89.0),
        duration=30.0,
        log_every=1,
    )
    r = rotorsmc.simulate(sc)
    assert r.status == "diverged"
    assert 0.5 < r.t_end < 30.0
    assert f"{r.t_end + sc.step:.6g}" in r.message and "diverged at t =" in r.message
    assert r.time[-1] == pytest.approx(r.t_end)
    assert np.all(np.isfinite(r.states))
    assert np.isfinite(r.metrics["iae"])


def test_timeseries_file_is_self_describing(paper, tmp_path):
    r = rotorsmc.simulate(paper.replace(duration=1.0))
    path = r.save(tmp_path / "run.parquet")
    cols, meta = read_timeseries(path)
    assert meta["status"] == "completed"
    assert meta["metrics"]["iae"] == pytest.approx(r.metrics["iae"])
    np.testing.assert_array_equal(cols["time"], r.time)
    np.testing.assert_array_equal(cols["z"], r.states[:, 4])
    np.testing.assert_array_equal(cols["uz"], r.signals[:, Sig.UZ])
    import pyarrow.parquet as pq

    schema = pq.read_schema(path)
    assert schema.field("uz").metadata[b"unit"] == b"N"
    assert schema.field("phi").metadata[b"unit"] == b"rad"


def test_every_signal_has_a_unit():
    units = signal_units()
    assert all(units[n] for n in SIGNAL_NAMES)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_divergence_check_sees_a_non_finite_value_in_any_state(bad):
    from rotorsmc.compiled.layout import STATUS_COMPLETED, STATUS_NONFINITE
    from rotorsmc.compiled.runner import diverged as _diverged
    from rotorsmc.conventions import N_STATE, ROTOR_OFFSET

    for nx in (ROTOR_OFFSET, N_STATE):
        x = np.full(N_STATE, 0.1)
        assert _diverged(x, nx, 1000.0) == STATUS_COMPLETED
        for i in range(nx):
            y = x.copy()
            y[i] = bad
            assert _diverged(y, nx, 1000.0) == STATUS_NONFINITE, (nx, i)
        y = x.copy()
        y[nx:] = bad  # beyond the integrated states: not looked at
        assert _diverged(y, nx, 1000.0) == STATUS_COMPLETED


def test_the_reference_model_flies_a_run_that_overflows_without_numpy_warnings():
    """GIVEN gains that overflow at the first step WHEN flown on the reference backend (from
    any command: simulate, a study's or a sweep's batch) THEN no RuntimeWarning: its status
    says it, as the kernel's does."""
    import warnings

    from rotorsmc.batch import simulate_batch
    from rotorsmc.controllers import PD

    huge = {s: (1e300, 1e300) for s in ("z", "phi", "theta", "psi")}
    sc = rotorsmc.paper_scenario("pd").replace(duration=0.5, controller=PD(gains=huge))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        alone = rotorsmc.simulate(sc, backend="reference")
        batch = simulate_batch([sc, sc], backend="reference")
    assert alone.status == "diverged" and batch.status == ("diverged", "diverged")
