"""The command line: simulate end to end, and bad input as one clear line with no traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rotorsmc.cli import main
from rotorsmc.scenario import paper_scenario_path

PAPER = paper_scenario_path().read_text()


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scenario.toml"
    p.write_text(text)
    return p


def _short(text: str = PAPER) -> str:
    return text.replace("duration = 100.0", "duration = 2.0")


def test_simulate_writes_metrics_timeseries_and_png(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    out = tmp_path / "out"
    assert main(["simulate", str(scen), "--out", str(out), "--controller", "ismc"]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "completed" and data["t_end"] == 2.0
    assert data["controller"] == "ismc"
    for k in ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions", "chattering"):
        assert data["metrics"][k] > 0
    assert (out / "timeseries.parquet").stat().st_size > 1000
    assert (out / "quicklook.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "completed" in capsys.readouterr().out


BAD = [
    ("mass = 3.091", "mass = -3.0", "vehicle.mass = -3.0"),
    ("Ixz = -0.0910", "Ixz = -0.9", "vehicle.inertia"),
    ("step = 0.001", "step = 0.0", "simulation.step = 0.0"),
    ("step = 0.001", "step = -0.001", "simulation.step = -0.001"),
    ("duration = 2.0", "duration = 2.0005", "simulation.duration = 2.0005"),
    ('kind = "pd"', 'kind = "lqr"', "controller.kind = 'lqr'"),
    ("[vehicle]", "[vehicle]\ncolour = 'red'", "vehicle.colour = 'red': unknown key; valid keys"),
    ("mass = 3.091", 'mass = "heavy"', "vehicle.mass = 'heavy': must be a number"),
    ("duration = 2.0", 'duration = "long"', "simulation.duration = 'long'"),
    ('kind = "paper"', 'kind = "spiral"', "reference.kind = 'spiral'"),
    ('random_reading = "zoh"', 'random_reading = "pink"', "disturbances.random_reading = 'pink'"),
]


@pytest.mark.parametrize(("old", "new", "needle"), BAD, ids=[b[2].split(" ")[0] for b in BAD])
def test_bad_input_gives_one_line_naming_field_and_value(tmp_path, capsys, old, new, needle):
    text = _short()
    assert old in text
    scen = _write(tmp_path, text.replace(old, new, 1))
    code = main(["simulate", str(scen), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0]
    assert "Traceback" not in err


def test_unknown_controller_on_the_command_line(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    assert main(["simulate", str(scen), "--out", str(tmp_path), "--controller", "mpc"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller = 'mpc'" in err


def test_diverging_run_exits_3_and_keeps_results(tmp_path, capsys):
    text = _short().replace("duration = 2.0", "duration = 30.0")
    text = text.replace('[controller]\nkind = "pd"', '[controller]\nkind = "rc"')
    scen = _write(tmp_path, text)
    out = tmp_path / "div"
    assert main(["simulate", str(scen), "--out", str(out)]) == 3
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "diverged" and 0 < data["t_end"] < 30
    assert "diverged at t =" in capsys.readouterr().out
    assert (out / "timeseries.parquet").exists()


def test_console_script_runs_without_traceback(tmp_path):
    scen = _write(tmp_path, _short().replace("mass = 3.091", "mass = -1"))
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(scen), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "rotorsmc: error: vehicle.mass = -1.0: must be > 0 kg"


def test_simulate_on_the_reference_backend_gives_the_compiled_numbers(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    runs = {}
    for backend in ("compiled", "reference"):
        out = tmp_path / backend
        args = ["simulate", str(scen), "--out", str(out), "--controller", "ismc"]
        assert main([*args, "--backend", backend]) == 0
        runs[backend] = json.loads((out / "metrics.json").read_text())
        assert (out / "timeseries.parquet").exists()
    a, b = runs["compiled"]["metrics"], runs["reference"]["metrics"]
    assert set(a) == set(b)
    for k, v in a.items():
        assert b[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


def test_an_unknown_backend_is_refused_by_the_parser(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(scen), "--out", str(tmp_path), "--backend", "gpu"])
    assert exc.value.code == 2
    assert "--backend" in capsys.readouterr().err


def test_version_names_the_package(capsys):
    import rotorsmc

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"rotorsmc {rotorsmc.__version__}"


def test_metrics_only_run_says_what_it_wrote(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    out = tmp_path / "m"
    assert main(["simulate", str(scen), "--out", str(out), "--log-every", "0"]) == 0
    text = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert "timeseries.parquet" not in text and "quicklook.png" not in text
    assert "metrics only" in text


def test_an_out_that_cannot_be_made_names_out(tmp_path, capsys):
    scen = _write(tmp_path, _short())
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    assert main(["simulate", str(scen), "--out", str(blocker / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("rotorsmc: error: --out = ")
    assert blocker.read_text() == "not a folder"
