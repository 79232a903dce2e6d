"""``rotorsmc verify`` and the certificate on the hexarotor: the designed RC's certificate
repeats design.json, holds on the paper flight where a halved one breaks, the two backends
give the same certificate signals, the paper RC is checked up to its divergence, and the
command's Monte Carlo resumes; bad input is one line and exit code 2."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.conventions import SUBSYSTEMS
from rotorsmc.design.certificate import certificates_from_design, flight_certificates
from rotorsmc.design.certificate_signals import flight_signals
from rotorsmc.design.pipeline import design_rc
from rotorsmc.scenario import paper_scenario_path
from rotorsmc.studies.verify.flight import check_result, verify_flight

PAPER = str(paper_scenario_path())


@pytest.fixture(scope="module")
def designed():
    sc = rotorsmc.load_scenario(PAPER)
    design = design_rc(sc)
    return sc, design, certificates_from_design(sc, design)


def test_designed_certificate_repeats_the_design(designed):
    sc, design, certs = designed
    report = design.report()
    for s in SUBSYSTEMS:
        c, d = certs[s], report[s]
        assert c.ultimate_bound == pytest.approx(d["ultimate_bound"], rel=1e-12)
        assert c.reach_time == pytest.approx(d["reach_time"], rel=1e-12)
        assert c.zeta_bar == pytest.approx(d["zeta_bar"], rel=1e-12)
        assert c.chattering_band == pytest.approx(d["chattering_band"], rel=1e-12)
        assert c.alpha1 == pytest.approx(d["alpha1"], rel=1e-9)
        jumps = [j["reach_time"] for j in d["reference_jumps"]]
        assert [j.reach_time for j in c.jumps] == pytest.approx(jumps, rel=1e-9)


def test_designed_rc_holds_where_a_halved_bound_breaks(designed):
    """GIVEN the designed RC on the paper scenario (20 s: the start and the first z step)
    THEN its certificate holds in every subsystem, the z bound with some margin (its
    conservatism c), and the same certificate with its bound scaled below 1/c is reported
    broken for z on the same flight. (Halved, it still holds here: c > 2 away from the z
    step; the halved bound breaks on the double integrator, test_certificate.py.)"""
    sc, design, certs = designed
    v = verify_flight(sc.replace(controller=design.controller, duration=20.0), certificates=certs)
    assert v.result.status == "completed"
    for s in SUBSYSTEMS:
        d = v.verdicts[s]
        assert d.assumption.held, d.summary
        assert d.bound.status == "held", d.summary
        assert d.reached_on_time, d.summary
    z = v.verdicts["z"]
    assert [p.start for p in z.reach] == pytest.approx([0.0, 15.708])
    assert 1.1 < z.bound.conservatism < 3.0
    halved = {**certs, "z": certs["z"].with_bound_scaled(0.25)}
    w = check_result(v.result, halved)
    assert w.verdicts["z"].assumption.held
    assert w.verdicts["z"].bound.status == "broken"
    assert w.verdicts["z"].bound.worst_ratio > 1.0
    assert w.verdicts["phi"].bound.status == "held"


def test_compiled_and_reference_give_the_same_certificate_signals(designed):
    sc, design, certs = designed
    short = sc.replace(controller=design.controller, duration=0.4)
    a = flight_signals(rotorsmc.simulate(short, log_every=1), certs)
    b = flight_signals(rotorsmc.simulate(short, log_every=1, backend="reference"), certs)
    for s in SUBSYSTEMS:
        for name in ("z1", "level", "surface", "adjoint", "zeta", "zeta_sup"):
            x, y = getattr(a[s], name), getattr(b[s], name)
            scale = max(float(np.max(np.abs(y))), 1e-12)
            assert np.max(np.abs(x - y)) <= 1e-8 * scale, (s, name)


def test_paper_rc_is_checked_up_to_its_divergence():
    sc = rotorsmc.load_scenario(PAPER).with_controller("rc-paper").replace(duration=10.0)
    v = verify_flight(sc)
    assert v.result.status == "diverged"
    assert v.result.t_end == pytest.approx(8.223)
    for s in SUBSYSTEMS:
        d = v.verdicts[s]
        assert not d.reaching_certified  # the paper's ρ is below χ̄ (C7)
        assert d.t_end == pytest.approx(8.223)
        assert d.bound.status != "broken", d.summary
    assert not v.verdicts["theta"].assumption.held
    assert "reaching not certified" in v.verdicts["theta"].summary


def test_a_controller_without_certificate_is_refused():
    with pytest.raises(rotorsmc.ConfigError, match="has no certificate"):
        flight_certificates(rotorsmc.load_scenario(PAPER).with_controller("pd"))


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        (["--scales", "1,-2"], "--scales"),
        (["--scales", "1,x"], "--scales"),
        (["--scales", "1,1"], "--scales"),
        (["--seeds", "-1"], "--seeds"),
        (["--log-every", "0"], "--log-every"),
        (["--controller", "pd"], "controller"),
        (["--controller", "nope"], "controller"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, field):
    code = main(["verify", PAPER, "--out", str(tmp_path / "o"), "--duration", "1", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert field in err
    assert not (tmp_path / "o" / "verify.json").exists()


def test_verify_command_writes_and_resumes(tmp_path, capsys):
    out = tmp_path / "v"
    args = ["verify", PAPER, "--out", str(out), "--controller", "rc-designed"]
    args += ["--duration", "2", "--seeds", "2", "--scales", "1,4", "--workers", "0"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "4 flights (4 now, 0 found done" in text
    for f in ("verify.md", "verify.json", "verify.parquet", "signals.parquet"):
        assert (out / f).is_file()
    assert (out / "certificate_levels.png").is_file() and (out / "monte_carlo.png").is_file()
    data = json.loads((out / "verify.json").read_text())
    assert data["controller"] == "rc-designed"
    assert set(data["flight"]["subsystems"]) == set(SUBSYSTEMS)
    rows = pq.read_table(out / "verify.parquet").to_pylist()
    assert [r["run_id"] for r in rows][0] == "flight" and len(rows) == 5
    big = [r for r in rows if r["scale"] == 4.0]
    assert all(not r["assumption_held"] for r in big)  # 4x the design's disturbances
    assert not any(r["bound_broken"] for r in rows)
    sig = pq.read_table(out / "signals.parquet")
    assert {"time", "z_level", "phi_zeta_sup", "theta_surface"} <= set(sig.column_names)
    # A rerun flies nothing again and writes the same table.
    assert main(args) == 0
    assert "4 flights (0 now, 4 found done" in capsys.readouterr().out
    again = pq.read_table(out / "verify.parquet").to_pylist()
    assert json.dumps(again, default=str) == json.dumps(rows, default=str)  # NaN-aware
    # Another controller on the same folder is refused, not mixed in.
    bad = [*args[:5], "rc-paper", *args[6:]]
    assert main(bad) == 2
    assert "another scenario, controller" in capsys.readouterr().err


def test_monte_carlo_on_a_local_dask_cluster(tmp_path, capsys):
    out = tmp_path / "d"
    args = ["verify", PAPER, "--out", str(out), "--controller", "rc-paper"]
    args += ["--duration", "1", "--seeds", "2", "--scales", "0.5", "--workers", "2"]
    assert main(args) == 0
    assert "local Dask cluster" in capsys.readouterr().out
    rows = pq.read_table(out / "verify.parquet").to_pylist()
    assert len(rows) == 3 and all(math.isfinite(r["t_end"]) for r in rows)


USER_SCENARIO = """
name = "my-hexa"
[simulation]
duration = 6.0
step = 0.001
log_every = 5
[vehicle]
mass = 2.2
Ixx = 0.35
Iyy = 0.30
Izz = 0.60
Ixz = -0.05
[initial_state]
x = 4.0
y = 2.0
z = 0.1
phi = 0.1
[controller]
kind = "rc"
preset = "designed"
[design]
pole_bound = { z = 2.5, phi = 3.0, theta = 3.0, psi = 2.0 }
natural_frequency = 7.0
[disturbances]
preset = "paper"
scale = 0.5
seed = 3
"""


def test_a_users_design_is_designed_then_verified(tmp_path, capsys):
    """GIVEN a scenario with a user's vehicle, disturbances and [design] options, designed by
    `rotorsmc design` THEN `rotorsmc verify` checks that design's certificate on its flight."""
    path = tmp_path / "mine.toml"
    path.write_text(USER_SCENARIO)
    assert main(["design", str(path), "--out", str(tmp_path / "d")]) == 0
    design = json.loads((tmp_path / "d" / "design.json").read_text())
    assert "flight check of the certificate" in capsys.readouterr().out
    assert set(design["flight_check"]["subsystems"]) == set(SUBSYSTEMS)
    assert main(["verify", str(path), "--out", str(tmp_path / "v"), "--seeds", "0"]) == 0
    data = json.loads((tmp_path / "v" / "verify.json").read_text())
    assert data["scenario"] == "my-hexa" and data["controller"] == "rc-designed"
    for s in SUBSYSTEMS:
        cert = data["flight"]["subsystems"][s]["certificate"]
        verdict = data["flight"]["subsystems"][s]["verdict"]
        assert cert["ultimate_bound"] == pytest.approx(design[s]["ultimate_bound"], rel=1e-12)
        assert verdict["bound"]["status"] == "held", verdict["summary"]
        assert verdict["reached_on_time"], verdict["summary"]
    assert data["monte_carlo"] is None


def test_the_monte_carlo_key_covers_every_parameter_of_the_scenario(designed):
    """A scenario changed in Python (no file to hash) gets another key: its parts are never
    resumed as the old scenario's."""
    from rotorsmc.studies.verify.monte_carlo import fingerprint

    sc, certificates = designed[0], designed[2]
    heavier = sc.replace(vehicle=dataclasses.replace(sc.vehicle, mass=sc.vehicle.mass * 1.1))
    assert fingerprint(sc, "rc-designed", certificates, 10) == fingerprint(
        sc, "rc-designed", certificates, 10
    )
    assert fingerprint(heavier, "rc-designed", certificates, 10) != fingerprint(
        sc, "rc-designed", certificates, 10
    )
