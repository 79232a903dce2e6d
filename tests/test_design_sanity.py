"""Design sanity: a designed RC the scenario's step cannot realise is refused with one line.

The bounds (rotorsmc.design.pipeline, "Design sanity"): every pole within STEP_SAFETY of the
explicit integrator's stability radius at the step, the step-scale chattering ripple within
RIPPLE_FRACTION of the state scale, and a short closed-loop run before ``rotorsmc design``
reports success.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.controllers import RobustController
from rotorsmc.design.options import DesignOptions
from rotorsmc.design.pipeline import (
    CLOSED_LOOP_CHECK_DURATION,
    check_options_against_step,
    closed_loop_check,
    design_rc,
    state_scale,
)
from rotorsmc.design.report import format_report
from rotorsmc.design.sliding_bounds import (
    RIPPLE_FRACTION,
    STEP_SAFETY,
    chattering_ripple,
    max_stable_rate,
    stability_function,
    stability_radius,
)
from rotorsmc.errors import ConfigError, DesignError

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def checked(paper):
    """The default design of the paper's scenario, with its closed-loop check."""
    return design_rc(paper, check_closed_loop=True)


# --------------------------------------------------------------------------------------------
# The integrator's stability region
# --------------------------------------------------------------------------------------------


def test_stability_function_is_the_taylor_polynomial_for_bs3_and_rk4():
    z = np.array([-0.3, -1.7 + 0.4j, 0.2j, -2.5])
    taylor = {
        "euler": 1 + z,
        "bs3": 1 + z + z**2 / 2 + z**3 / 6,
        "rk4": 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24,
    }
    for name, expected in taylor.items():
        np.testing.assert_allclose(stability_function(z, name), expected, rtol=1e-14)


@pytest.mark.parametrize(
    ("integrator", "real", "imaginary"),
    [
        ("euler", 2.0, 0.0),
        ("bs3", 2.5127453266, math.sqrt(3.0)),
        ("rk4", 2.7852935634, 2 * math.sqrt(2)),
    ],
)
def test_stability_radius_on_the_axes(integrator, real, imaginary):
    """GIVEN the method's R(z) THEN the real-axis limit is 2 (Euler), 2.5127 (BS3), 2.7853
    (RK4) and the imaginary-axis one 0, √3, 2√2 (the known values)."""
    assert stability_radius(-1.0, integrator) == pytest.approx(real, abs=1e-8)
    assert stability_radius(1j, integrator) == pytest.approx(imaginary, abs=1e-5)
    assert stability_radius(1.0, integrator) == pytest.approx(0.0, abs=1e-5)
    assert max_stable_rate(-1.0, 1e-3, integrator) == pytest.approx(STEP_SAFETY * real / 1e-3)


# --------------------------------------------------------------------------------------------
# Poles beyond the step
# --------------------------------------------------------------------------------------------


def test_an_absurd_pole_bound_is_refused_with_one_line_by_the_design_cli(tmp_path, capsys):
    """GIVEN a scenario file whose [design] table asks for a 1e12 rad/s φ pole (today:
    R = -1e12, ρ = 4e12, and a run that diverges at the first step)
    THEN ``rotorsmc design`` exits 2 with one line naming the option, the limit of the step
    and the largest value to choose, and writes nothing."""
    text = (REPO / "scenarios" / "paper.toml").read_text()
    path = tmp_path / "absurd.toml"
    path.write_text(text + "\n[design.pole_bound]\nphi = 1e12\n")
    assert main(["design", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith("rotorsmc: error: design.pole_bound.phi = 1e+12: ")
    assert "a step of 0.001 s" in err and "|λ h| <= 1.51 for bs3" in err
    assert "choose at most 1507 rad/s" in err
    assert not (tmp_path / "out" / "design.json").exists()


@pytest.mark.parametrize(
    ("step", "integrator", "limit"),
    [(1e-3, "bs3", 1507.6), (2e-3, "rk4", 835.6), (1e-3, "euler", 1200.0)],
)
def test_the_pole_bound_limit_follows_step_and_integrator(paper, step, integrator, limit):
    scenario = paper.replace(step=step, integrator=integrator)
    check_options_against_step(scenario, DesignOptions(pole_bound={"theta": 0.99 * limit}))
    with pytest.raises(ConfigError) as exc:
        check_options_against_step(scenario, DesignOptions(pole_bound={"theta": 1.01 * limit}))
    assert exc.value.field == "design.pole_bound.theta"
    assert f"choose at most {math.floor(limit)} rad/s" in str(exc.value)


def test_a_surface_filter_beyond_the_step_is_refused(paper):
    """The filter roots ωn(-0.9 ± 0.436j) lie along a direction where BS3's radius is 2.367."""
    limit = STEP_SAFETY * stability_radius(complex(-0.9, math.sqrt(1 - 0.81)), "bs3") / 1e-3
    check_options_against_step(paper, DesignOptions(natural_frequency={"psi": 0.99 * limit}))
    with pytest.raises(ConfigError, match=r"design\.natural_frequency\.psi = 1500: .*"):
        check_options_against_step(paper, DesignOptions(natural_frequency={"psi": 1500.0}))
    assert limit == pytest.approx(1420.1, abs=0.1)


# --------------------------------------------------------------------------------------------
# Chattering beyond the state scale
# --------------------------------------------------------------------------------------------


def test_chattering_ripple_hand_computed():
    """r_φ = h Φ_band/K3 = 1e-3 · 10/2 = 5e-3; r_z1 = h |𝒜12| r_φ = 1e-3 · 0.01 · 5e-3;
    r_z2 = r_φ + |R| r_z1; e = |T⁻¹| r_z with T = diag(-1, 100)."""
    r1, r2 = chattering_ripple(10.0, 2.0, 1e-3, -0.01, -200.0, [[-1.0, 0.0], [0.0, 100.0]])
    rz1 = 1e-3 * 0.01 * 5e-3
    assert r1 == pytest.approx(rz1, rel=1e-12)
    assert r2 == pytest.approx((5e-3 + 200.0 * rz1) / 100.0, rel=1e-12)


def test_state_scale_of_the_paper_scenario(paper):
    """z: the 0.2 m reference steps; e2 the reference's 0.9 m/s top speed (over 2/s x 0.2 m)."""
    s1, s2 = state_scale(paper, "z", (-0.024, -0.039), 2.0)
    assert s1 == pytest.approx(0.2, abs=1e-3)
    assert s2 == pytest.approx(0.9, abs=1e-6)
    s1, s2 = state_scale(paper, "phi", (0.0485, 0.0), 3.0)
    assert (s1, s2) == pytest.approx((0.0485, 3 * 0.0485))
    assert state_scale(paper, "theta", (0.0, 0.0), 3.0) == pytest.approx((0.01, 0.03))


@pytest.mark.parametrize(
    ("options", "field", "advice"),
    [
        ({"alpha1": {"phi": 1e6}}, "design.alpha1.phi", "choose at most"),
        ({"reach_time_target": 1e-5}, "design.reach_time_target", "choose at least"),
        ({"disturbance_margin": 1e4}, "design.switching", "design.boundary_layer >="),
        (
            {"disturbance_margin": 1e4, "switching": "saturation"},
            "design.boundary_layer",
            "thinner than the step resolves",
        ),
    ],
)
def test_a_rho_that_chatters_beyond_the_state_scale_names_the_option(paper, options, field, advice):
    with pytest.raises(ConfigError) as exc:
        design_rc(paper, **options)
    text = str(exc.value)
    assert exc.value.field == field and "\n" not in text
    assert "chattering band" in text and "state scale" in text and advice in text


def test_the_suggested_alpha1_is_accepted(paper):
    with pytest.raises(ConfigError) as exc:
        design_rc(paper, alpha1={"theta": 1e6})
    suggested = float(str(exc.value).rsplit("choose at most ", 1)[1])
    d = design_rc(paper, alpha1={"theta": 0.99 * suggested}).subsystems["theta"]
    check = d.step_check
    assert check["ripple_e2"] <= RIPPLE_FRACTION * check["state_scale_e2"]
    assert check["ripple_e2"] == pytest.approx(
        0.99 * RIPPLE_FRACTION * check["state_scale_e2"], rel=0.02
    )


# --------------------------------------------------------------------------------------------
# The default design and the closed-loop check
# --------------------------------------------------------------------------------------------


def test_the_default_design_passes_the_step_checks_with_a_wide_margin(checked):
    report = checked.report()
    for s, d in checked.subsystems.items():
        c = d.step_check
        assert c["pole_times_step"] <= 0.01 * STEP_SAFETY * c["stability_radius"]
        assert c["largest_eigenvalue_times_step"] <= 0.01
        assert c["ripple_e1"] <= 1e-3 * c["state_scale_e1"]
        assert c["ripple_e2"] <= 2e-3 * c["state_scale_e2"]
        assert abs(d.rc.R[0, 0]) <= c["max_abs_R"]
        assert report[s]["step_check"] == pytest.approx(c)
    assert checked.subsystems["z"].step_check["max_abs_R"] == pytest.approx(150764.7, abs=0.1)


def test_the_default_design_passes_the_closed_loop_check(checked):
    check = checked.closed_loop_check
    assert check["passed"] and check["status"] == "completed"
    assert check["duration_s"] == CLOSED_LOOP_CHECK_DURATION == 2.0
    assert check["t_end"] == pytest.approx(2.0)
    assert checked.report()["closed_loop_check"] == check
    text = format_report(checked.report())
    assert "closed-loop check: the first 2 s of 'paper' with this RC completed at t = 2 s" in text
    assert "step check (h = 0.001 s, bs3): largest |λ h| 0.008 of 1.51 allowed" in text
    assert "closed_loop_check" not in design_rc(rotorsmc.paper_scenario()).report()


def test_closed_loop_check_reports_a_diverging_controller(paper):
    """The paper's printed RC diverges at t ≈ 8.2 s on its own scenario."""
    check = closed_loop_check(paper, RobustController.paper(), duration=10.0)
    assert not check["passed"] and check["status"] == "diverged"
    assert 7.0 < check["t_end"] < 10.0 and check["message"].startswith("diverged at t = ")


def test_a_failed_closed_loop_check_refuses_the_design(paper, monkeypatch):
    from rotorsmc.design import pipeline

    def diverged(scenario, controller, duration):
        return {"duration_s": 2.0, "status": "diverged", "passed": False, "t_end": 0.5,
                "message": "diverged at t = 0.501 s: non-finite state", "iae": 0.0}  # fmt: skip

    monkeypatch.setattr(pipeline, "closed_loop_check", diverged)
    with pytest.raises(DesignError) as exc:
        design_rc(paper, check_closed_loop=True)
    text = str(exc.value)
    assert "\n" not in text and "closed-loop check" in text
    assert "first 2 s diverged at t = 0.501 s" in text


def test_the_papers_numbers_stay(checked):
    """The designed RC on scenarios/paper.toml: IAE 20.5128 over 100 s (README table)."""
    result = rotorsmc.simulate(rotorsmc.paper_scenario("rc-designed"))
    assert result.status == "completed"
    assert result.metrics["iae"] == pytest.approx(20.5128, abs=5e-5)
    assert rotorsmc.paper_scenario("rc-designed").controller == checked.controller
