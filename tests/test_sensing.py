"""The measurement model (rotorsmc.sensing, docs/sensing.md): what the controllers see.

GIVEN a sensor with one option set, WHEN a run logs every step, THEN the logged measurements
show that option exactly (a latency of d steps is the true state d steps back; a quantised
output is a multiple of its step within half a step of the truth; a held sample changes only
at its sample instants) or within a stated confidence interval (noise, bias and bias walk).
The ideal preset is today's behaviour bit for bit; the compiled kernel agrees with the
reference model under every option (tests/test_differential.py draws them).
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

import rotorsmc
from rotorsmc.conventions import N_PLANT, SENSED_SIGNAL_NAMES, STATE_NAMES, S, Sig
from rotorsmc.errors import ConfigError
from rotorsmc.kernel_variants import composition_of
from rotorsmc.scenario import scenario_from_dict
from rotorsmc.sensing import (
    SENSING_PRESETS,
    SENSOR_GROUPS,
    Estimator,
    Sensing,
    Sensor,
    sensing_preset,
)

Z = 4.0  # confidence half-width in standard errors: a false failure ~1e-4 per check


def _scenario(duration=1.0, controller="pd", **sensing):
    base = rotorsmc.paper_scenario(controller).replace(duration=duration, log_every=1)
    return base.replace(sensing=Sensing(**sensing)) if sensing else base


def _sensed(result):
    """(measured, estimated) plant states as logged, (n, 12) each."""
    n0 = result.signals.shape[1] - len(SENSED_SIGNAL_NAMES)
    return result.signals[:, n0 : n0 + N_PLANT], result.signals[:, n0 + N_PLANT :]


@pytest.fixture(scope="module", params=["reference", "compiled"])
def backend(request):
    return request.param


# ----------------------------------------------------------------------------- ideal


def test_the_ideal_preset_is_the_paper_sensing_bit_for_bit():
    sc = _scenario(duration=0.5)
    loaded = scenario_from_dict({"sensing": {"preset": "ideal", "seed": 7}})
    assert loaded.sensing.ideal and Sensing().ideal and sensing_preset("ideal").ideal
    with_ideal = sc.replace(sensing=loaded.sensing)
    assert not composition_of(with_ideal, "specialised").sensing  # no sensing stage compiled
    for backend in ("reference", "compiled"):
        a = rotorsmc.simulate(sc, backend=backend)
        b = rotorsmc.simulate(with_ideal, backend=backend)
        assert np.array_equal(a.states, b.states) and np.array_equal(a.signals, b.signals)
        assert a.metrics == b.metrics
        assert a.signals.shape[1] == Sig.N  # no sensing signals logged


# ----------------------------------------------------------------------------- latency


@pytest.mark.parametrize("delay", [1, 7])
def test_a_latency_of_d_steps_is_the_true_state_d_steps_back(backend, delay):
    h = 0.001
    sensor = {g: Sensor(latency=delay * h) for g in SENSOR_GROUPS}
    r = rotorsmc.simulate(_scenario(**sensor), backend=backend)
    measured, estimated = _sensed(r)
    truth = r.states
    delayed = np.vstack([np.repeat(truth[:1], delay, axis=0), truth[:-delay]])
    assert np.array_equal(measured, delayed)  # exactly: a copy of the held truth
    assert np.array_equal(estimated, measured)  # estimator none
    # The laws read the delayed signal: PD (eq 54) on z and ψ, rebuilt here from the log.
    kp_z, kd_z = rotorsmc.controllers.PAPER_PD_GAINS["z"]
    kp_psi, kd_psi = rotorsmc.controllers.PAPER_PD_GAINS["psi"]
    sig = r.signals
    uz = -(
        kp_z * (delayed[:, S.Z] - sig[:, Sig.Z_REF])
        + kd_z * (delayed[:, S.VZ] - sig[:, Sig.VZ_REF])
    )
    tau_psi = -(
        kp_psi * (delayed[:, S.PSI] - sig[:, Sig.PSI_REF])
        + kd_psi * (delayed[:, S.R] - sig[:, Sig.R_REF])
    )
    tol = 0.0 if backend == "reference" else 1e-12  # the kernel contracts to FMA
    assert np.max(np.abs(sig[:, Sig.UZ_BAR] - uz)) <= tol * max(1.0, np.abs(uz).max())
    assert np.max(np.abs(sig[:, Sig.TAU_PSI_CMD] - tau_psi)) <= tol * max(
        1.0, np.abs(tau_psi).max()
    )


def test_a_latency_rounds_up_to_whole_steps():
    assert Sensor(latency=0.0042).delay_steps(0.001) == 5
    assert Sensor(latency=0.003).delay_steps(0.001) == 3  # 3.0000000000000004 steps in floats
    assert Sensor(latency=0.0).delay_steps(0.001) == 0


# ----------------------------------------------------------------------------- noise, bias


def test_logged_noise_has_the_set_standard_deviation_and_bias(backend):
    sigma, bias = 0.01, (0.02, -0.03, 0.05)
    r = rotorsmc.simulate(
        _scenario(duration=3.0, position=Sensor(noise=sigma, bias=bias)), backend=backend
    )
    measured, _ = _sensed(r)
    for axis, c in enumerate((S.X, S.Y, S.Z)):
        error = measured[:, c] - r.states[:, c]
        n = error.size
        assert abs(error.mean() - bias[axis]) <= Z * sigma / math.sqrt(n)
        # the sample standard deviation: standard error σ / sqrt(2 (n - 1)) for normal draws
        assert abs(error.std(ddof=1) - sigma) <= Z * sigma / math.sqrt(2 * (n - 1))
    # the unmeasured quantities are the truth, held at the step
    assert np.array_equal(measured[:, S.VX], r.states[:, S.VX])


def test_a_bias_walk_has_independent_increments_of_the_set_size(backend):
    walk, rate = 0.2, 100.0
    r = rotorsmc.simulate(
        _scenario(duration=5.0, rate=Sensor(bias_walk=walk, rate=rate)), backend=backend
    )
    measured, _ = _sensed(r)
    steps = round(1.0 / (rate * 0.001))
    samples = np.arange(0, measured.shape[0], steps)
    bias = measured[samples, S.P] - r.states[samples, S.P]
    increments = np.diff(bias)
    n = increments.size
    expected = walk * math.sqrt(1.0 / rate)
    assert abs(bias[0]) <= 1e-15
    assert abs(increments.std(ddof=1) - expected) <= Z * expected / math.sqrt(2 * (n - 1))
    assert abs(increments.mean()) <= Z * expected / math.sqrt(n)


# ----------------------------------------------------------------------------- hold, quantisation


def test_quantisation_and_sample_and_hold_are_exact_in_the_log(backend):
    q, rate = 0.01, 240.0
    r = rotorsmc.simulate(
        _scenario(duration=1.0, attitude=Sensor(quantisation=q, rate=rate)), backend=backend
    )
    measured, _ = _sensed(r)
    h = 0.001
    k = np.arange(measured.shape[0])
    j = np.floor(k * (rate * h) + 1e-9)
    sample_steps = np.r_[True, j[1:] != j[:-1]]  # the first step at or after j / rate
    assert np.array_equal(
        np.flatnonzero(sample_steps), np.ceil(np.arange(j[-1] + 1) / (rate * h) - 1e-9).astype(int)
    )
    for c in (S.PHI, S.THETA, S.PSI):
        m = measured[:, c]
        quanta = m / q
        assert np.all(np.abs(quanta - np.round(quanta)) <= 1e-9)  # multiples of q
        held_truth = r.states[sample_steps, c]
        assert np.all(np.abs(m[sample_steps] - held_truth) <= q / 2 + 1e-12)
        assert np.array_equal(m[sample_steps], q * np.floor(held_truth / q + 0.5))
        # between samples the value is held
        last = np.maximum.accumulate(np.where(sample_steps, k, 0))
        assert np.array_equal(m, m[last])


def test_a_rate_above_the_step_rate_is_one_line():
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({"sensing": {"position": {"rate": 2000.0}}})
    assert err.value.field == "sensing.position.rate"
    assert "1000 Hz" in str(err.value) and "\n" not in str(err.value)


# ----------------------------------------------------------------------------- estimator


def test_the_low_pass_estimator_is_the_exact_discrete_first_order_filter(backend):
    tau, h = 0.02, 0.001
    sensing = dict(
        velocity=Sensor(noise=0.05), estimator=Estimator("low-pass", (0.0, tau, 0.0, 0.0))
    )
    r = rotorsmc.simulate(_scenario(duration=0.5, **sensing), backend=backend)
    measured, estimated = _sensed(r)
    alpha = 1.0 - math.exp(-h / tau)
    expected = np.empty_like(measured[:, S.VX])
    expected[0] = measured[0, S.VX]
    for k in range(1, expected.size):
        expected[k] = expected[k - 1] + alpha * (measured[k, S.VX] - expected[k - 1])
    assert np.max(np.abs(estimated[:, S.VX] - expected)) <= 1e-15
    assert np.array_equal(estimated[:, S.X], measured[:, S.X])  # τ = 0: as measured
    # the filtered noise is smaller by sqrt(α / (2 - α)) (the filter's white-noise gain)
    noise_ratio = np.std(np.diff(estimated[:, S.VX])) / np.std(np.diff(measured[:, S.VX]))
    assert noise_ratio < 0.5


# ----------------------------------------------------------------------------- seeds, presets


def test_the_sensors_draw_from_their_own_stream():
    sensing = Sensing(position=Sensor(noise=0.01), seed=3)
    sc = _scenario(duration=0.3).replace(sensing=sensing)
    a = rotorsmc.simulate(sc, backend="reference")
    b = rotorsmc.simulate(sc, seed=12345, backend="reference")  # another disturbance draw
    c = rotorsmc.simulate(sc.replace(sensing=sensing.replace(seed=4)), backend="reference")
    noise = [(_sensed(r)[0] - r.states)[:, S.X] for r in (a, b, c)]
    assert np.max(np.abs(noise[0] - noise[1])) <= 1e-15  # the same sensor noise
    assert np.max(np.abs(noise[0] - noise[2])) > 1e-3  # another sensor seed: another noise


def test_the_cli_offers_every_preset():
    from rotorsmc.cli import SENSING_PRESET_NAMES

    assert SENSING_PRESET_NAMES == tuple(SENSING_PRESETS)


@pytest.mark.parametrize("name", sorted(SENSING_PRESETS))
def test_every_preset_names_the_source_of_its_numbers(name):
    preset = sensing_preset(name)
    assert preset.label == name
    for group in SENSOR_GROUPS:
        sensor = getattr(preset, group)
        assert sensor.ideal or sensor.source, (name, group)
    assert preset.ideal == (name == "ideal")


def test_a_file_changes_a_preset_sensor_key_by_key():
    sc = scenario_from_dict({"sensing": {"preset": "mocap", "position": {"latency": 0.01}}})
    mocap = sensing_preset("mocap")
    assert sc.sensing.position.latency == 0.01
    assert sc.sensing.position.noise == mocap.position.noise
    assert sc.sensing.attitude == mocap.attitude and sc.sensing.label == "mocap+custom"


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ({"preset": "lab"}, "sensing.preset"),
        ({"position": {"noise": -1.0}}, "sensing.position.noise"),
        ({"attitude": {"noise": [0.1, 0.2]}}, "sensing.attitude.noise"),
        ({"rate": {"latency": "soon"}}, "sensing.rate.latency"),
        ({"estimator": {"kind": "kalman"}}, "sensing.estimator.kind"),
        ({"estimator": {"velocity": -0.1}}, "sensing.estimator.velocity"),
        ({"seed": -1}, "sensing.seed"),
        ({"velocity": {"gain": 1.0}}, "sensing.velocity.gain"),
    ],
)
def test_bad_sensing_is_refused_naming_the_field(table, field):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({"sensing": table})
    assert err.value.field == field


def test_the_cli_flies_a_sensing_preset_and_logs_truth_and_measurement(tmp_path):
    scenario = tmp_path / "mocap.toml"
    scenario.write_text(
        '[simulation]\nduration = 0.2\n\n[reference]\nkind = "hover"\n\n'
        '[sensing]\npreset = "mocap"\n'
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(scenario), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    import pyarrow.parquet as pq

    files = list(out.rglob("*.parquet"))
    assert files, list(out.rglob("*"))
    table = pq.read_table(files[0])
    for name in ("x", "x_measured", "x_estimated", "psi_dot_measured"):
        assert name in table.column_names
    assert table.schema.field("x_measured").metadata[b"unit"] == b"m"
    assert len(STATE_NAMES) == N_PLANT


# ----------------------------------------------------------------------------- sampled control


@pytest.mark.parametrize("controller", ["pd", "ismc", "rc-paper"])
def test_a_digital_controller_holds_its_actions_and_steps_its_states_by_euler(backend, controller):
    """GIVEN sample_period = 5 steps THEN the actions are constant over each period (zero-order
    hold) and the controller's states move linearly within it (their held rates: forward Euler
    over the period), on both backends."""
    n, h = 5, 0.001
    base = rotorsmc.paper_scenario(controller).replace(duration=0.6, log_every=1)
    sc = base.replace(controller=dataclasses.replace(base.controller, sample_period=n * h))
    r = rotorsmc.simulate(sc, backend=backend)
    actions = r.signals[:, Sig.UZ_BAR : Sig.TAU_PSI_CMD + 1]
    k = np.arange(actions.shape[0])
    first = k - k % n  # the sample each step holds
    assert np.array_equal(actions, actions[first])
    assert np.any(actions[n] != actions[0])  # it does sample again
    states = r.controller_states
    if controller != "pd":  # PD has no states
        # x(k) = x(first) + (k - first) h rate: second differences vanish inside a period
        second = states[2:] - 2 * states[1:-1] + states[:-2]
        inside = (k[1:-1] % n) != 0
        scale = np.maximum(np.abs(states).max(axis=0), 1e-12)
        assert np.all(np.abs(second[inside]) <= 1e-9 * scale)
        assert np.any(np.abs(second[~inside]) > 1e-9 * scale)  # the rates change at samples
    continuous = rotorsmc.simulate(base, backend=backend)
    assert not np.array_equal(continuous.signals[:, Sig.UZ_BAR], r.signals[:, Sig.UZ_BAR])


def test_a_sample_period_of_part_of_a_step_is_one_line():
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({"controller": {"kind": "pd", "sample_period": 0.0025}})
    assert err.value.field == "controller.sample_period"
    assert "whole number" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({"controller": {"kind": "ismc", "sample_period": -0.01}})
    assert err.value.field == "controller.sample_period"


def test_the_paper_study_under_a_sensing_preset_sets_it_beside_ideal_sensing(tmp_path):
    out = tmp_path / "study"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "study", "paper", "--sensing", "mocap",
         "--duration", "2", "--controllers", "pd,ismc", "--no-progress", "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "sensing mocap" in proc.stdout
    import json

    study = json.loads((out / "study.json").read_text())
    assert study["settings"]["sensing"] == "mocap"
    assert set(study["ideal_sensing_runs"]) == {"pd", "ismc"}
    assert [c["key"] for c in study["ideal_sensing_claims"]] == [c["key"] for c in study["claims"]]
    sensed, ideal = study["runs"]["pd"]["metrics"], study["ideal_sensing_runs"]["pd"]["metrics"]
    assert sensed["iae"] != ideal["iae"]  # the same disturbances, another view of the state
    ideal_pd = rotorsmc.simulate(
        rotorsmc.paper_scenario("pd").replace(duration=2.0), log_every=0
    ).metrics
    assert math.isclose(
        ideal["iae"], ideal_pd["iae"], rel_tol=1e-12
    )  # the ideal run is the paper's
    for name in ("report.md", "table3.md"):
        assert "Under sensing `mocap`" in (out / name).read_text()


def test_the_shipped_mocap_scenario_flies_a_digital_pd_under_mocap_sensing(tmp_path):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenarios" / "mocap.toml"
    sc = rotorsmc.load_scenario(path)
    assert sc.sensing.label == "mocap+custom" and sc.controller.hold_steps(sc.step) == 2
    assert sc.sensing.estimator.kind == "low-pass"
    assert sc.sensing.attitude == sensing_preset("mocap").attitude
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(path), "--duration", "0.5",
         "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
