"""Tests of the RC presets: the designed RC for a scenario, its guarantees, the design CLI.

GIVEN/WHEN/THEN in the docstrings. Run with ``pytest -s`` to see the measured numbers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.controllers import RobustController
from rotorsmc.conventions import SUBSYSTEMS, S, Sig
from rotorsmc.design.ellipsoid_lmi import check_lmi
from rotorsmc.design.options import DEFAULT_POLE_BOUND
from rotorsmc.design.pipeline import (
    chattering_band,
    design_rc,
    design_report,
    designed_rc,
    filter_l1_norm,
    reference_jumps,
    subsystem_disturbance,
)
from rotorsmc.design.sliding_bounds import reaching_rho
from rotorsmc.design.surface_filter import is_hurwitz, surface_roots
from rotorsmc.errors import ConfigError, DesignError
from rotorsmc.linear.simulation import LinearDisturbance, simulate_linear

REPO = Path(__file__).resolve().parents[1]
CONTRACT_KEYS = (
    "R",
    "X",
    "alpha2",
    "epsilon",
    "lmi_max_eigenvalue",
    "surface_roots",
    "ultimate_bound",
    "reach_time",
    "rho",
)
OMEGA_PI = 5.0 * math.pi  # Table 2 segment length, s


@pytest.fixture(scope="module")
def paper():
    return rotorsmc.paper_scenario()


@pytest.fixture(scope="module")
def design(paper):
    return design_rc(paper)


# --------------------------------------------------------------------------------------------
# The design itself
# --------------------------------------------------------------------------------------------


def test_designed_gains_follow_the_stated_rules(design, paper):
    """GIVEN the paper's scenario and the default options
    THEN per subsystem: the LMI point is feasible (numpy check of eq 30), the z1 pole sits at
    -pole_bound (R = -pole_bound T22, since 𝒜12 = -1/T22), the surface roots have the chosen
    ωn and ζ and are Hurwitz, ρ = α1 + χ̄ with χ̄ = |M4 T [0, 1]^T| d̄, and the controller
    carries exactly these numbers with preset 'designed'."""
    ctrl = design.controller
    assert isinstance(ctrl, RobustController) and ctrl.preset == "designed"
    assert ctrl.law == "corrected" and ctrl.switching == "sign"
    for s in SUBSYSTEMS:
        d = design.subsystems[s]
        lmi = d.lmi
        ts = d.rc.system
        assert check_lmi(ts.A11, ts.A12, lmi.X, lmi.Y, lmi.alpha2, lmi.epsilon).feasible
        h = DEFAULT_POLE_BOUND[s]
        np.testing.assert_allclose(d.rc.z1_poles(), [-h], rtol=1e-6)
        np.testing.assert_allclose(lmi.R, [[-h * d.rc.T[1, 1]]], rtol=1e-6)
        roots = d.rc.surface_roots()[0]
        assert is_hurwitz(roots)
        np.testing.assert_allclose(np.abs(roots), d.natural_frequency, rtol=1e-12)
        np.testing.assert_allclose(-roots.real / np.abs(roots), d.damping, rtol=1e-12)
        chi = abs((d.rc.M4 @ d.rc.T)[0, 1]) * d.disturbance.bound
        assert d.chi_bound == pytest.approx(chi, rel=1e-12)
        assert d.rho == pytest.approx(d.alpha1 + d.chi_bound, rel=1e-12)
        # eq 19-20 ignoring where ξ enters is far more conservative (||M4|| ||T|| δ1).
        assert d.rho_eq19 > d.rho
        sub = ctrl.subsystems[s]
        assert (sub.R, sub.K1, sub.K2, sub.K3, sub.rho) == pytest.approx(
            (lmi.R[0, 0], d.rc.K1[0], d.rc.K2[0], d.rc.K3[0], d.rho), rel=1e-12
        )
    assert paper.with_controller("rc-designed").controller == ctrl


def test_disturbance_bounds_of_the_paper_scenario(paper):
    """GIVEN the paper's disturbances (eq 49 and the control-signal terms)
    THEN θ sees 0.05 + 1.2/Iyy rad/s², φ also the ψ torque through Ixz (eq 2: -Ixz/a1), z the
    sawtooth 1.2, the 0.1 cosine and the reference acceleration; the sawtooth and random holds
    are listed as jump terms (no finite rate bound: Assumption 1 of eq 5 fails)."""
    v = paper.vehicle
    theta = subsystem_disturbance(paper, "theta")
    assert theta.bound == pytest.approx(0.05 + 1.2 / v.Iyy, rel=1e-12)
    assert theta.rate_bound_smooth == pytest.approx(0.05 * 12.54, rel=1e-12)
    assert len(theta.jump_terms) == 1 and "control_tau_theta" in theta.jump_terms[0]
    phi = subsystem_disturbance(paper, "phi")
    assert phi.bound == pytest.approx(0.05 + 1.2 * (v.Izz + abs(v.Ixz)) / v.a1, rel=1e-9)
    z = subsystem_disturbance(paper, "z")
    assert z.contributions["control_uz_bar"] == pytest.approx(1.2)
    assert z.contributions["accel_z"] == pytest.approx(0.1)
    # c3 = 4 / (1 + exp(-0.9 (t - 5))): max |c3''| = 4 · 0.81 · (1/(6√3)) ≈ 0.3118 m/s².
    assert z.contributions["reference_acceleration_z"] == pytest.approx(
        4 * 0.81 / (6 * math.sqrt(3)), rel=1e-3
    )
    assert any("Sawtooth" in term for term in z.jump_terms)
    jumps = reference_jumps(paper, "z")
    assert [round(t, 3) for t, _ in jumps] == [round(OMEGA_PI, 3), round(5 * OMEGA_PI, 3)]
    assert [round(dz, 3) for _, dz in jumps] == [-0.2, 0.2]
    doubled = subsystem_disturbance(paper, "theta", margin=2.0)
    assert doubled.bound == pytest.approx(2.0 * theta.bound)


def test_filter_l1_norm_closed_form_matches_numerics():
    """GIVEN K3 s² + K1 s + K2 with ζ in {0.4, 0.9, 2}
    THEN the closed-form ||h||₁ of K3 s/(K3 s² + K1 s + K2) (a series over the extrema) equals
    the total variation of the sampled impulse response g = (e^{s1 t} - e^{s2 t})/(s1 - s2) of
    1/(s² + (K1/K3) s + K2/K3); ζ = 1 gives 2/(e ωn)."""
    wn = 8.0
    for zeta in (0.4, 0.9, 2.0):
        a, b = 2 * zeta * wn, wn * wn
        s1, s2 = np.roots([1.0, a, b]).astype(complex)
        t = np.linspace(0.0, 40.0 / (zeta * wn) + 40.0 / wn, 400_001)
        g = np.real((np.exp(s1 * t) - np.exp(s2 * t)) / (s1 - s2))
        numeric = float(np.sum(np.abs(np.diff(g))))
        assert filter_l1_norm(0.5 * a, 0.5 * b, 0.5) == pytest.approx(numeric, rel=1e-6)
    assert filter_l1_norm(16.0, 64.0, 1.0) == pytest.approx(2.0 / (math.e * 8.0), rel=1e-9)


# --------------------------------------------------------------------------------------------
# What the design guarantees, checked in simulation
# --------------------------------------------------------------------------------------------


def _held_values(seed: int, amplitude: float, n: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-amplitude, amplitude, (n, 1))


@pytest.mark.parametrize("subsystem", ["z", "theta"])
def test_reaching_band_and_ultimate_bound_on_the_linear_channel(design, subsystem, capsys):
    """GIVEN the designed subsystem RC on its own linear channel (double integrator, nominal b)
    with a matched disturbance below its design bound d̄ (a cosine at 12.54 rad/s plus values
    held for 0.5 s, which jump: Assumption 1 fails, the reaching condition does not need it)
    and an initial error ten times the scenario's
    WHEN it is simulated for 10 s at h = 1 ms
    THEN |Φ| falls into the chattering band (19/18) h (ρ + χ̄) no later than the predicted reach time
    |Φ(0)|/α1 and stays there; after the surface filter's transient |φ| <= δ6 and
    |e1| <= the ultimate bound b = ζ̄ sqrt(λmax(εX)/α2)."""
    d = design.subsystems[subsystem]
    rc = d.rc
    d_bar = d.disturbance.bound
    cos_amp = 0.1 * d_bar
    hold = _held_values(7, 0.85 * d_bar, 21)
    dist = LinearDisturbance.matched(
        rc.B / rc.B[1, 0],
        amplitude=cos_amp,
        angular_frequency=12.54,
        hold_values=hold,
        hold_frequency=2.0,
    )
    assert dist.bound()[0] <= d_bar
    x0 = 10.0 * np.array(d.initial_error)
    res = simulate_linear(rc, x0, 10.0, 1e-3, dist)
    Phi0 = abs(res.Phi[0, 0])
    t_reach = Phi0 / d.alpha1
    band = chattering_band("sign", d.rho, d.chi_bound, 1e-3, 0.01, "bs3")
    assert band == pytest.approx(d.chattering_band)
    inside = np.abs(res.Phi[:, 0]) <= band
    first = res.time[np.argmax(inside)]
    after = res.time >= first
    settle = first + 8.0 / min(d.natural_frequency * d.damping, d.pole_bound)
    late = res.time >= settle
    phi_peak = float(np.abs(res.phi[late, 0]).max())
    e1_peak = float(np.abs(res.x[late, 0]).max())
    with capsys.disabled():
        print(
            f"\n[{subsystem} linear channel] reached the band at {first:.3f} s (predicted "
            f"<= {t_reach:.3f} s); max |Phi| after = {np.abs(res.Phi[after, 0]).max():.3g}"
            f" (band {band:.3g}); |phi| <= {phi_peak:.3g} (delta6 {d.delta6:.3g}); "
            f"|e1| <= {e1_peak:.3g} (bound {d.ultimate_bound:.3g})"
        )
    assert first <= t_reach + 1e-3
    assert np.all(inside[after])
    assert phi_peak <= d.delta6
    assert e1_peak <= d.ultimate_bound


def test_designed_rc_on_the_paper_scenario_enters_its_bounds(paper, design, capsys):
    """GIVEN the designed RC on the paper's scenario (20 s, zoh random torques)
    THEN it completes, every surface reaches its band by the predicted reach time, and each
    subsystem's error |e1| stays below its promised ultimate bound
    once the reaching phase is over, outside 2 s after the Table 2 segment edges k ωπ (where
    the references or their accelerations jump and a new reaching phase starts); z and ψ,
    whose references are known, keep |Φ| inside the chattering band after reaching."""
    scenario = paper.replace(duration=20.0, controller=design.controller)
    r = rotorsmc.simulate(scenario, log_every=1)
    assert r.status == "completed"
    t = r.time
    position = {"z": S.Z, "phi": S.PHI, "theta": S.THETA, "psi": S.PSI}
    reference = {"z": Sig.Z_REF, "phi": Sig.PHI_REF, "theta": Sig.THETA_REF, "psi": Sig.PSI_REF}
    quiet = t > max(d.reach_time for d in design.subsystems.values()) + 2.0
    for k in range(1, 6):
        quiet &= ~((t >= k * OMEGA_PI - 1e-9) & (t < k * OMEGA_PI + 2.0))
    lines = []
    for i, s in enumerate(SUBSYSTEMS):
        d = design.subsystems[s]
        e1 = r.states[:, position[s]] - r.signals[:, reference[s]]
        peak = float(np.abs(e1[quiet]).max())
        lines.append(f"{s} {peak:.3g} <= {d.ultimate_bound:.3g}")
        assert peak <= d.ultimate_bound
        Phi = r.signals[:, Sig.SURF0 + i]
        first = t[np.argmax(np.abs(Phi) <= d.chattering_band)]
        lines[-1] += f" (reached at {first:.3f} s <= {d.reach_time:.3f} s)"
        assert first <= d.reach_time
        if s in ("z", "psi"):
            ok = t >= d.reach_time
            for tj, _, dPhi in d.jumps:
                ok &= ~((t >= tj) & (t < tj + abs(dPhi) / d.alpha1 + 1e-3))
            assert np.abs(Phi[ok]).max() <= d.chattering_band
    with capsys.disabled():
        print("\n[paper 20 s, rc-designed] max |e1| vs ultimate bound: " + "; ".join(lines))


def test_the_papers_rho_does_not_satisfy_the_reaching_condition(design):
    """GIVEN the paper's gains under the paper's disturbances
    THEN its ρ is below the disturbance term χ̄ in every subsystem (reaching is not
    guaranteed), while its printed LMI point is feasible and not the optimum of eq 38."""
    report = design.report()
    for s in SUBSYSTEMS:
        p = report[s]["paper"]
        assert p["rho"] < p["chi_bound"]
        assert p["reaching_guaranteed"] is False and p["reach_time"] is None
        assert p["lmi_feasible"] is True
        assert max(p["lmi_eigenvalues"]) < 0.0
        assert p["optimal_X_for_paper_R"] == pytest.approx(1.1502e4, rel=2e-3)
        assert p["optimal_X_for_paper_R"] < p["X"]
        roots = surface_roots(p["K1"], p["K2"], p["K3"])
        np.testing.assert_allclose(
            sorted(r[0] for r in p["surface_roots"]), sorted(roots.real), rtol=1e-12
        )


# --------------------------------------------------------------------------------------------
# Options and errors
# --------------------------------------------------------------------------------------------


def test_options_change_the_design(paper):
    """GIVEN per-subsystem overrides THEN only those subsystems change."""
    ctrl = designed_rc(paper, pole_bound={"theta": 4.0}, natural_frequency=10.0, damping=1.0)
    base = designed_rc(paper)
    assert ctrl.subsystems["theta"].R == pytest.approx(-4.0, rel=1e-6)
    assert ctrl.subsystems["phi"].R == pytest.approx(base.subsystems["phi"].R)
    assert ctrl.subsystems["z"].K2 == pytest.approx(100.0)  # ωn² K3
    assert ctrl.subsystems["z"].K1 == pytest.approx(20.0)  # 2 ζ ωn K3


def test_infeasible_design_raises_design_error_with_the_solver_status(paper):
    """GIVEN α2 fixed at 5/s with a 1 rad/s pole bound (the LMI needs α2 < 2 pole_bound)
    THEN DesignError names the subsystem and carries the solver status."""
    with pytest.raises(DesignError, match="infeasible") as info:
        designed_rc(paper, pole_bound=1.0, alpha2=5.0)
    assert info.value.status == "infeasible"
    assert "subsystem 'z'" in str(info.value)


def test_eq19_reaching_bound_uses_design_reaching_rho(paper, design):
    """GIVEN reaching_bound="eq19" THEN ρ is rotorsmc.design.sliding_bounds.reaching_rho with
    δ3 = ||T|| d̄ and δ4 = ||T|| δ2 (smooth terms), i.e. eq 19-20 as printed (corrected), for
    every subsystem."""
    eq19 = design_rc(paper, reaching_bound="eq19")
    for s in SUBSYSTEMS:
        d, ref = eq19.subsystems[s], design.subsystems[s]
        expected = reaching_rho(
            d.rc.K1, d.rc.K3, d.rc.R, d.rc.Q1, d.rc.Q2, d.alpha1, ref.delta3, ref.delta4
        )[0]
        assert d.rho == pytest.approx(expected, rel=1e-12)
        assert eq19.controller.subsystems[s].rho == pytest.approx(d.rho_eq19, rel=1e-12)
        assert d.rho >= ref.rho


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"pole_bound": {"thet": 2.0}}, "design.pole_bound.thet"),
        ({"damping": -1.0}, "design.damping"),
        ({"switching": "relay"}, "design.switching"),
        ({"reach_time_target": 0.0}, "design.reach_time_target"),
        ({"reaching_bound": "eq20"}, "design.reaching_bound"),
        ({"pole_bounds": 2.0}, "design.pole_bounds"),
    ],
)
def test_bad_options_name_the_field(paper, kwargs, field):
    with pytest.raises(ConfigError) as info:
        designed_rc(paper, **kwargs)
    assert info.value.field == field


# --------------------------------------------------------------------------------------------
# The CLI
# --------------------------------------------------------------------------------------------


def test_design_report_contract_keys(paper, design):
    """GIVEN design_report(scenario) THEN every subsystem has the contract keys with the
    documented types, and it is the report of design_rc(scenario)."""
    report = design_report(paper)
    again = design.report()
    for s in SUBSYSTEMS:  # the only difference: wall time of the solves
        report[s].pop("lmi_solve_time_s")
        again[s].pop("lmi_solve_time_s")
    assert json.dumps(report) == json.dumps(again)
    assert report["scenario"] == "paper"
    for s in SUBSYSTEMS:
        d = report[s]
        for key in CONTRACT_KEYS:
            assert key in d, f"{s}.{key}"
        assert np.array(d["R"]).shape == (1, 1) and np.array(d["X"]).shape == (1, 1)
        assert np.array(d["surface_roots"]).shape == (2, 2)
        assert d["lmi_max_eigenvalue"] <= 0.0
        for key in ("alpha2", "epsilon", "ultimate_bound", "reach_time", "rho"):
            assert isinstance(d[key], float) and d[key] > 0.0
    json.dumps(report)


@pytest.mark.parametrize("with_path", [False, True])
def test_design_cli_writes_design_json(design, tmp_path, capsys, with_path):
    """GIVEN ``rotorsmc design [scenarios/paper.toml] --out DIR``
    THEN exit 0, DIR/design.json holds the contract keys, and stdout has the table."""
    argv = ["design", "--out", str(tmp_path)]
    if with_path:
        argv.insert(1, str(REPO / "scenarios" / "paper.toml"))
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "RC design for scenario 'paper'" in out and "design.json" in out
    report = json.loads((tmp_path / "design.json").read_text())
    expected = design.report()
    for s in SUBSYSTEMS:
        assert all(k in report[s] for k in CONTRACT_KEYS)
        assert report[s]["rho"] == pytest.approx(expected[s]["rho"], rel=1e-9)
        np.testing.assert_allclose(report[s]["R"], expected[s]["R"], rtol=1e-9)
        assert s in out


def test_design_cli_infeasible_exits_2_with_the_solver_status(tmp_path, capsys):
    """GIVEN a scenario file whose [design] table asks for an impossible design
    THEN ``rotorsmc design`` prints one error line with the solver status and exits 2."""
    text = (REPO / "scenarios" / "paper.toml").read_text()
    path = tmp_path / "impossible.toml"
    path.write_text(text + "\n[design]\nalpha2 = 5.0\npole_bound = 1.0\n")
    assert main(["design", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("rotorsmc: error:") and "\n" not in err
    assert "solver status: infeasible" in err
    assert not (tmp_path / "out" / "design.json").exists()


def test_design_cli_rejects_unknown_design_keys(tmp_path, capsys):
    text = (REPO / "scenarios" / "paper.toml").read_text()
    path = tmp_path / "typo.toml"
    path.write_text(text + "\n[design]\npole_bnd = 1.0\n")
    assert main(["design", str(path), "--out", str(tmp_path)]) == 2
    assert "design.pole_bnd" in capsys.readouterr().err


def test_simulate_reads_the_design_table_of_the_scenario_file(tmp_path):
    """One file serves `rotorsmc design` and `rotorsmc simulate --controller rc-designed`."""
    from rotorsmc.scenario import load_scenario, paper_scenario_path

    text = paper_scenario_path().read_text().replace("duration = 100.0", "duration = 1.0")
    text += "\n[design.pole_bound]\ntheta = 4.0\n"
    path = tmp_path / "designed.toml"
    path.write_text(text)
    sc = load_scenario(path)
    assert sc.design is not None
    rc = sc.with_controller("rc-designed").controller
    default = load_scenario(paper_scenario_path()).with_controller("rc-designed").controller
    assert rc.subsystems["theta"].R != default.subsystems["theta"].R
    assert rc.subsystems["phi"].R == default.subsystems["phi"].R
