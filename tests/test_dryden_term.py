"""The ``dryden`` disturbance term: Dryden gusts (tests/test_dryden.py) as accelerations
``drag (mean_wind + gust)`` on accel_x/y/z, read by both backends from one table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.conventions import CHANNELS, Sig
from rotorsmc.disturbance import Disturbances, Dryden, eq49_cosines
from rotorsmc.errors import ConfigError
from rotorsmc.reference_model.signals import disturbance_terms, disturbance_values
from rotorsmc.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
XYZ = [CHANNELS.index(c) for c in ("accel_x", "accel_y", "accel_z")]


def test_the_channels_have_the_drag_times_the_dryden_mean_and_variance():
    # GIVEN moderate turbulence at 10 m carried past at 30 m/s (L_u/V = 2.2 s) in a wind of
    # (4, -2, 0.5) m/s, drag 0.3 1/s, scale 0.5, sampled at h = 0.02 s for 2^19 steps (2.9 h)
    h, n = 0.02, 1 << 19
    term = Dryden(0.3, "moderate", 10.0, speed=30.0, mean_wind=(4.0, -2.0, 0.5))
    d = Disturbances((term,), scale=0.5, seed=5)
    values = d.evaluate(np.arange(n) * h, h)[:, XYZ]
    gain, duration = 0.5 * 0.3, n * h
    for i in range(3):
        sigma = term.model.intensities[i]
        tau = term.model.scale_lengths[i] / term.model.speed
        rel = math.sqrt(2.0 * tau / duration)  # a sample variance's relative standard error
        # THEN each channel's mean is gain x the mean wind and its variance (gain σ)², both
        # within 4 standard errors (the mean's: σ sqrt(2τ/T); the variance's: sqrt(2τ/T))
        assert values[:, i].mean() == pytest.approx(
            gain * term.mean_wind[i], abs=4 * gain * sigma * rel
        )
        assert values[:, i].var() == pytest.approx((gain * sigma) ** 2, rel=4 * rel)
    # AND the other channels are untouched
    assert not np.any(np.delete(d.evaluate(np.arange(100) * h, h), XYZ, axis=1))


def test_x_carries_the_longitudinal_spectrum_y_the_lateral_and_z_the_vertical():
    # GIVEN light turbulence at 30 m carried past at 20 m/s, drag 0.5, 2^19 samples at 20 ms
    from scipy.signal import welch

    h, n = 0.02, 1 << 19
    term = Dryden(0.5, "light", 30.0, speed=20.0)
    values = Disturbances((term,), seed=8).evaluate(np.arange(n) * h, h)[:, XYZ]
    for i, axis in enumerate("uvw"):
        f, pxx = welch(values[:, i], fs=1.0 / h, nperseg=1 << 13)
        measured = pxx / (2.0 * math.pi) / 0.5**2  # per rad/s, in (m/s)²
        # THEN channel i has the PSD of axis i within 10 % in octave bands from 0.2 to 3.2 Hz
        for lo in 0.2 * 2.0 ** np.arange(4):
            band = (f >= lo) & (f < 2.0 * lo)
            expected = term.model.psd(axis, 2.0 * math.pi * f[band]).mean()
            assert measured[band].mean() / expected == pytest.approx(1.0, abs=0.10), (axis, lo)
    # AND in those bands the lateral PSD is ~1.5 x the longitudinal one (same σ and L at low
    # altitude, first- against second-order filter), so x and y are told apart
    w = 2.0 * math.pi * np.array([0.2, 3.2])
    assert np.all(term.model.psd("v", w) / term.model.psd("u", w) > 1.3)


def test_between_samples_the_value_is_linear_and_the_backends_agree():
    h = 1e-3
    d = Disturbances((*eq49_cosines(), Dryden(0.2, mean_wind=(3.0, 0.0, 1.0))), seed=2)
    ref = disturbance_terms(d, 2.0, h)
    rng = np.random.default_rng(0)
    k = rng.integers(0, 1999, 300)
    c = rng.uniform(0.0, 1.0, 300)
    t = (k + c) * h
    comp = d.evaluate(t, h)
    refv = np.array([disturbance_values(ref, s) for s in t])
    np.testing.assert_allclose(comp, refv, rtol=0.0, atol=1e-14)
    # the value at (k + c) h is the line between the samples at k h and (k + 1) h
    at_k = d.evaluate(k * h, h)[:, XYZ]
    at_k1 = d.evaluate((k + 1) * h, h)[:, XYZ]
    dryden_only = comp[:, XYZ] - Disturbances(tuple(eq49_cosines())).evaluate(t, h)[:, XYZ]
    cos_k = Disturbances(tuple(eq49_cosines())).evaluate(k * h, h)[:, XYZ]
    cos_k1 = Disturbances(tuple(eq49_cosines())).evaluate((k + 1) * h, h)[:, XYZ]
    line = (at_k - cos_k) + c[:, None] * ((at_k1 - cos_k1) - (at_k - cos_k))
    np.testing.assert_allclose(dryden_only, line, rtol=0.0, atol=1e-12)


def test_the_same_seed_gives_the_same_gusts_and_another_term_other_ones():
    term = Dryden(0.2, speed=5.0)
    a = Disturbances((term,), seed=9).compile(5.0, 1e-3)[1]
    b = Disturbances((term,), seed=9).compile(5.0, 1e-3)[1]
    np.testing.assert_array_equal(a, b)
    two = Disturbances((term, term), seed=9).compile(5.0, 1e-3)[1]
    np.testing.assert_array_equal(two[: a.size], a)
    assert not np.any(two[: a.size] == two[a.size :])  # term 1 draws from its own child seed


def test_the_logged_disturbance_is_the_terms_value_on_both_backends():
    d = Disturbances((Dryden(0.25, "severe", 20.0, mean_wind=(0.0, 6.0, 0.0)),), seed=1)
    sc = rotorsmc.paper_scenario("pd").replace(duration=1.0, log_every=1, disturbances=d)
    expected = d.evaluate(np.arange(1001) * sc.step, sc.step)
    for backend in ("compiled", "reference"):
        r = rotorsmc.simulate(sc, backend=backend)
        logged = r.signals[:, Sig.DIST0 : Sig.DIST0 + len(CHANNELS)]
        np.testing.assert_allclose(logged, expected[: logged.shape[0]], rtol=0.0, atol=1e-14)


def _term_toml(extra: str) -> str:
    return f'[disturbances]\n[[disturbances.terms]]\ntype = "dryden"\n{extra}'


@pytest.mark.parametrize(
    "extra, message",
    [
        ("drag = -0.1\nspeed = 5.0\n", "disturbances.terms[0].drag = -0.1: must be >= 0"),
        ('drag = 0.1\nspeed = 5.0\nlevel = "violent"\n', "disturbances.terms[0].level = 'violent'"),
        ("drag = 0.1\nspeed = 5.0\naltitude = 0.0\n", "disturbances.terms[0].altitude = 0.0"),
        ("drag = 0.1\nspeed = 0.0\n", "disturbances.terms[0].speed = 0.0: must be > 0"),
        ("drag = 0.1\n", "disturbances.terms[0].speed = None: is needed when mean_wind is 0"),
        ("drag = 0.1\nmean_wind = [1.0, 2.0]\n", "disturbances.terms[0].mean_wind"),
        ('drag = 0.1\nmean_wind = [1.0, "x", 0.0]\n', "disturbances.terms[0].mean_wind[1]"),
        ("speed = 5.0\n", "disturbances.terms[0].drag = None: is missing"),
        ('drag = 0.1\nspeed = 5.0\nchannel = "accel_x"\n', "disturbances.terms[0].channel"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(tmp_path, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text(_term_toml(extra))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_example_flies_from_the_cli_on_both_backends(tmp_path, capsys):
    text = (ROOT / "scenarios" / "dryden.toml").read_text()
    scen = tmp_path / "dryden.toml"
    scen.write_text(text.replace("duration = 100.0", "duration = 2.0"))
    sc = load_scenario(scen)
    (term,) = [t for t in sc.disturbances.terms if isinstance(t, Dryden)]
    assert term.model.speed == 5.0 and term.level == "light"
    numbers = {}
    for backend in ("compiled", "reference"):
        out = tmp_path / backend
        assert main(["simulate", str(scen), "--out", str(out), "--backend", backend]) == 0
        data = json.loads((out / "metrics.json").read_text())
        assert data["status"] == "completed" and data["t_end"] == 2.0
        numbers[backend] = data["metrics"]
    for k, v in numbers["reference"].items():
        assert math.isclose(numbers["compiled"][k], v, rel_tol=1e-9, abs_tol=1e-12), k
    assert "completed" in capsys.readouterr().out


def test_a_whole_table_over_the_memory_budget_is_refused_and_a_window_is_not():
    d = Disturbances((Dryden(0.1, speed=3.0),))
    with pytest.raises(ConfigError) as err:
        d.compile(1e8, 1e-3)  # 3e11 samples
    assert "disturbances.terms[0].level" in str(err.value)
    assert "Dryden gust samples" in str(err.value) and "\n" not in str(err.value)
    rows, table, windows = d.compile_windowed(1e8, 1e-3, window_steps=1000)
    assert windows is not None and table.size == 3 * 1009


def test_the_rc_design_refuses_an_unbounded_dryden_channel_in_one_line():
    from rotorsmc.design.pipeline import design_rc

    sc = load_scenario(ROOT / "scenarios" / "dryden.toml")
    with pytest.raises(ConfigError) as err:
        design_rc(sc)
    text = str(err.value)
    assert text.startswith("disturbances.terms[0] = 'Dryden': has no bound on accel_z")
    assert "\n" not in text
