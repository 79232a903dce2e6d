"""A user's estimator (rotorsmc.plugins.StateEstimator, docs/sensing.md) between the sensors and
the controllers, by the route of a user's controller.

GIVEN an estimator that passes the measurements through (or is the built-in low-pass written by
hand), WHEN it flies, THEN the run is the built-in estimator's bit for bit; an observer agrees
on both backends and whatever the chunks; one that raises is a failed run with its time; a file
names it, and the kernel and the resume keys cover it.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rotorsmc
from rotorsmc.conventions import N_PLANT, SENSED_SIGNAL_NAMES, S
from rotorsmc.errors import ConfigError
from rotorsmc.inputs import input_files
from rotorsmc.kernel_variants import composition_of, kernel_key
from rotorsmc.plugins import PluginParts, load_attribute
from rotorsmc.scenario import load_scenario
from rotorsmc.sensing import Estimator, sensing_preset

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "estimators.py"
FAILING = Path(__file__).parent / "plugins" / "failing_estimators.py"


def _estimator(spec: str, **params):
    return load_attribute(spec)(**params)


def _flown(estimator, duration=1.0, **replace):
    """The paper's PD, logged every step, under mocap sensing with ``estimator``."""
    sensing = sensing_preset("mocap").replace(estimator=estimator)
    base = rotorsmc.paper_scenario("pd").replace(duration=duration, log_every=1, **replace)
    return base.replace(sensing=sensing)


def _sensed(result):
    n0 = result.signals.shape[1] - len(SENSED_SIGNAL_NAMES)
    return result.signals[:, n0 : n0 + N_PLANT], result.signals[:, n0 + N_PLANT :]


@pytest.fixture(scope="module", params=["reference", "compiled"])
def backend(request):
    return request.param


def test_a_pass_through_estimator_is_the_none_estimator_bit_for_bit(backend):
    # GIVEN mocap sensing read as it is, by the built-in `none` and by a user's estimator
    through = _flown(_estimator(f"{FAILING}:ThroughUntil"))
    builtin = through.replace(sensing=through.sensing.replace(estimator=Estimator()))
    # WHEN both fly THEN every number is the same: the user's stage replaced the built-in one
    a = rotorsmc.simulate(builtin, backend=backend)
    b = rotorsmc.simulate(through, backend=backend)
    assert a.status == b.status == "completed"
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.signals, b.signals)
    assert a.metrics == b.metrics


def test_a_user_low_pass_is_the_built_in_low_pass_bit_for_bit():
    # GIVEN the built-in low-pass with one τ for every group, and the same filter written as
    # a plain Python estimator with α = 1 - exp(-h/τ)
    tau, h = 0.01, 1e-3
    user = _estimator(f"{EXAMPLES}:PythonLowPass", alpha=-math.expm1(-h / tau))
    mine = _flown(user)
    builtin = mine.replace(
        sensing=mine.sensing.replace(estimator=Estimator("low-pass", (tau,) * 4))
    )
    # WHEN both fly on the reference backend THEN the same numbers
    a = rotorsmc.simulate(builtin, backend="reference")
    b = rotorsmc.simulate(mine, backend="reference")
    np.testing.assert_array_equal(a.signals, b.signals)
    np.testing.assert_array_equal(a.states, b.states)
    # AND the compiled backend refuses plain Python in one line naming the estimator
    with pytest.raises(ConfigError, match=r"sensing.estimator PythonLowPass.estimate.*njit"):
        rotorsmc.simulate(mine)


@pytest.fixture(scope="module")
def observer_runs():
    sc = _flown(_estimator(f"{EXAMPLES}:AltitudeObserver", bandwidth=20.0), duration=2.0)
    return sc, {
        "reference": rotorsmc.simulate(sc, backend="reference"),
        "compiled": rotorsmc.simulate(sc),
        "chunked": rotorsmc.simulate(sc, chunk_steps=97),
    }


def test_an_observer_agrees_on_both_backends_and_whatever_the_chunks(observer_runs):
    _, runs = observer_runs
    ref, comp, chunked = runs["reference"], runs["compiled"], runs["chunked"]
    assert ref.status == comp.status == "completed"
    # The kernel contracts multiply-adds (FMA) in the closed loop: not bit for bit with Python.
    np.testing.assert_allclose(comp.states, ref.states, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(comp.signals, ref.signals, rtol=1e-9, atol=1e-10)
    # Its state (ẑ, ż̂, last t) is carried between chunks: the same numbers in chunks of 97.
    np.testing.assert_array_equal(chunked.states, comp.states)
    np.testing.assert_array_equal(chunked.signals, comp.signals)


def test_the_observer_estimates_the_climb_rate_better_than_the_sensor(observer_runs):
    # GIVEN mocap's velocity (position differences: σ √2 f ≈ 0.07 m/s of noise) and an observer
    # of (z, ż) predicted with the thrust the plant received and corrected by the altitude
    _, runs = observer_runs
    r = runs["compiled"]
    measured, estimated = _sensed(r)
    truth = r.states
    # THEN its climb-rate error is a fraction of the sensor's, and it is unbiased (a wrong
    # sign of the thrust or of gravity makes it drift by metres per second)
    sensor = np.std(measured[:, S.VZ] - truth[:, S.VZ])
    observer = estimated[:, S.VZ] - truth[:, S.VZ]
    assert np.std(observer) < 0.25 * sensor
    assert abs(np.mean(observer)) < 0.01
    # AND the other channels pass as measured
    others = [c for c in range(N_PLANT) if c not in (S.Z, S.VZ)]
    np.testing.assert_array_equal(estimated[:, others], measured[:, others])


def test_an_estimator_that_raises_part_way_is_a_failed_run_with_its_time(backend):
    sc = _flown(_estimator(f"{FAILING}:ThroughUntil", fail_at=0.5))
    r = rotorsmc.simulate(sc, backend=backend)
    assert r.status == "failed"
    assert "ValueError in failing_estimators.py:" in r.message and "lost its fix" in r.message
    assert r.t_end == pytest.approx(0.5) and r.time[-1] == pytest.approx(0.5)
    assert np.isfinite(r.metrics["iae"])


def test_an_estimator_that_raises_at_the_start_is_one_line_naming_it(backend):
    sc = _flown(_estimator(f"{FAILING}:ThroughUntil", fail_at=-1.0))
    with pytest.raises(ConfigError, match=r"^sensing.estimator .*ThroughUntil.*at t = 0 s"):
        rotorsmc.simulate(sc, backend=backend)


def _file(tmp_path, estimator_table: str) -> Path:
    path = tmp_path / "observed.toml"
    path.write_text(
        (ROOT / "scenarios" / "paper.toml").read_text()
        + '\n[sensing]\npreset = "mocap"\n\n[sensing.estimator]\n'
        + estimator_table
    )
    return path


def test_a_scenario_file_names_a_users_estimator(tmp_path):
    path = _file(
        tmp_path,
        f'kind = "plugin"\npath = "{EXAMPLES}"\nname = "AltitudeObserver"\n'
        "params = { bandwidth = 15.0 }\n",
    )
    sc = load_scenario(path)
    assert type(sc.sensing.estimator).__name__ == "AltitudeObserver"
    assert sc.sensing.estimator.bandwidth == 15.0 and not sc.sensing.ideal
    assert sc.sensing.describe()["estimator"] == "plugin"
    # what makes a kernel and a resume key: its class, and its file among the run's inputs
    comp = composition_of(sc, "specialised")
    assert comp.plugins.estimator is type(sc.sensing.estimator)
    assert comp.describe()["estimator"] == ["estimators:AltitudeObserver"]
    without = composition_of(sc.replace(sensing=sensing_preset("mocap")), "specialised")
    assert kernel_key(comp) != kernel_key(without)
    other = PluginParts(estimator=load_attribute(f"{FAILING}:ThroughUntil"))
    assert kernel_key(PluginParts(estimator=comp.plugins.estimator)) != kernel_key(other)
    assert EXAMPLES.resolve() in [p.resolve() for p in input_files(sc)]
    # AND --no-plugins refuses the file before importing it
    with pytest.raises(ConfigError, match=r"^sensing.estimator.path .*--no-plugins"):
        load_scenario(path, allow_plugins=False)


@pytest.mark.parametrize(
    ("table", "reason"),
    [
        ('kind = "kalman"\n', r"^sensing.estimator.kind .*unknown estimator.*plugin"),
        (
            'kind = "plugin"\nname = "AltitudeObserver"\n',
            r"^sensing.estimator.path = None: is missing",
        ),
        (
            f'kind = "plugin"\npath = "{EXAMPLES}"\nname = "AltitudeObserver"\n'
            "params = { bandwith = 1.0 }\n",
            r"^sensing.estimator.params.bandwith .*not a parameter of AltitudeObserver",
        ),
        (
            f'kind = "plugin"\npath = "{EXAMPLES}"\nname = "AltitudeObserver"\nvelocity = 0.1\n',
            r"sensing.estimator.*velocity",
        ),
        (
            f'kind = "plugin"\npath = "{ROOT / "examples" / "signals.py"}"\nname = "Gust"\n',
            r"^sensing.estimator .*subclass rotorsmc.plugins.StateEstimator",
        ),
        (
            f'kind = "plugin"\npath = "{ROOT / "tests" / "plugins" / "bad_plugins.py"}"\n'
            'name = "EstimatorWrongArgs"\n',
            r"^sensing.estimator EstimatorWrongArgs.estimate .*an estimator's estimate takes",
        ),
    ],
)
def test_a_bad_estimator_table_is_one_line_naming_the_field(tmp_path, table, reason):
    with pytest.raises(ConfigError, match=reason):
        load_scenario(_file(tmp_path, table))


def test_the_cli_flies_a_users_estimator_from_a_file(tmp_path):
    path = _file(
        tmp_path,
        f'kind = "plugin"\npath = "{EXAMPLES}"\nname = "AltitudeObserver"\n',
    )
    text = path.read_text().replace("duration = 100.0", "duration = 1.0")
    path.write_text(text)
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(path), "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "estimators.py" in proc.stdout + proc.stderr  # the plug-in file it imported
    assert (out / "metrics.json").is_file()
