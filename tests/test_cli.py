"""The command line: simulate end to end, and bad input as one clear line with no traceback."""

from __future__ import annotations

import json
import os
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
    # At least one wrong type and one out-of-range value per section (docs/scenarios.md); the
    # field is named by its path as written in the file.
    ('name = "paper"', "name = 3", "name = 3: must be a string"),
    ('name = "paper"', 'name = "paper"\ncolour = "red"', "colour = 'red': unknown key; valid keys"),
    ('integrator = "bs3"', "integrator = 3", "simulation.integrator = 3: must be a string"),
    ('integrator = "bs3"', 'integrator = "rk45"', "simulation.integrator = 'rk45': must be one of"),
    ("log_every = 10", "log_every = 2.5", "simulation.log_every = 2.5: must be an integer"),
    ("log_every = 10", "log_every = -1", "simulation.log_every = -1: must be >= 0"),
    ("Izz = 0.7822", "Izz = [0.7822]", "vehicle.Izz = [0.7822]: must be a number"),
    ("gravity = 9.81", "gravity = 0.0", "vehicle.gravity = 0.0: must be > 0 m/s^2"),
    ('model = "paper"', 'model = "quadric"', "vehicle.model = 'quadric': must be one of"),
    (
        "[controller]",
        "[uncertainty]\nmass = -1.0\n\n[controller]",
        "uncertainty.mass = -1.0: must be > -1",
    ),
    (
        "[controller]",
        '[uncertainty]\ninertia = "big"\n\n[controller]',
        "uncertainty.inertia = 'big'",
    ),
    ("\nz = 0.02\n", '\nz = "low"\n', "initial_state.z = 'low': must be a number"),
    ("\nz = 0.02\n", "\nz = nan\n", "initial_state.z = nan: must be a finite number"),
    (
        "z_transition = 0.0",
        'z_transition = "smooth"',
        "reference.z_transition = 'smooth': must be a",
    ),
    ("z_transition = 0.0", "z_transition = -1.0", "reference.z_transition = -1.0: must be >= 0 s"),
    (
        "z_transition = 0.0",
        "z_transition = 0.0\nradius = 2.0",
        "reference.radius = 2.0: unknown key",
    ),
    (
        'kind = "pd"',
        'kind = "pd"\ngains = [2.0, 1.0]',
        "controller.gains = [2.0, 1.0]: must be a table",
    ),
    (
        'kind = "pd"',
        'kind = "pd"\ngains = { z = [2.0, -1.0], phi = [2.5, 1.0], theta = [2.5, 1.0], '
        "psi = [2.5, 1.0] }",
        "controller.gains.z = [2.0, -1.0]: gains must be > 0",
    ),
    (
        'kind = "pd"',
        'kind = "ismc"\nswitching = "relay"',
        "controller.switching = 'relay': must be one of",
    ),
    ('kind = "pd"', 'kind = "ismc"\nboundary_layer = "wide"', "controller.boundary_layer = 'wide'"),
    (
        'kind = "pd"',
        'kind = "rc"\npreset = "tuned"',
        "controller.preset = 'tuned': must be 'paper' or",
    ),
    (
        'kind = "pd"',
        'kind = "rc"\n\n[controller.subsystems.phi]\nK1 = -1.0',
        "controller.subsystems.phi.K1 = -1.0: must be > 0",
    ),
    (
        'kind = "pd"',
        'kind = "rc"\n\n[controller.subsystems.phi]\nT = "diag"',
        "controller.subsystems.phi.T = 'diag': must be a list of numbers",
    ),
    ("k1 = 0.64", "k1 = 0.0", "architecture.k1 = 0.0: must be > 0"),
    ("k2 = 1.6", 'k2 = "fast"', "architecture.k2 = 'fast': must be a number"),
    ("k1 = 0.64", 'k1 = 0.64\nvirtual_thrust = "raw"', "architecture.virtual_thrust = 'raw'"),
    ("scale = 1.0", "scale = -1.0", "disturbances.scale = -1.0: must be >= 0"),
    ("seed = 0", "seed = 1.5", "disturbances.seed = 1.5: must be an integer"),
    (
        "bipolar_sawtooth = true",
        'bipolar_sawtooth = "yes"',
        "disturbances.bipolar_sawtooth = 'yes'",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "pulse"\nchannel = "accel_x"\nvalue = 1.0'
        "\nstart = 5.0\nstop = 2.0",
        "disturbances.terms[0].stop = 2.0: must be >= start",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "constant"\nchannel = "accel_w"\nvalue = 1.0',
        "disturbances.terms[0].channel = 'accel_w': must be one of",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "cosine"\nchannel = "accel_z"'
        '\namplitude = "big"\nangular_frequency = 1.0',
        "disturbances.terms[0].amplitude = 'big': must be a number",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "gusts"',
        "disturbances.terms[0].type",
    ),
    ("seed = 0", "seed = 0\n\n[rotors]\nlayout = 6", "rotors.layout = 6: must be a string"),
    ("seed = 0", "seed = 0\n\n[rotors]\nmax_thrust = -1.0", "rotors.max_thrust = -1.0: must be"),
    ("seed = 0", "seed = 0\n\n[rotors.failure]\nrotor = 9", "rotors.failure.rotor = 9: must be an"),
    ("seed = 0", 'seed = 0\n\n[rotors.failure]\nrotor = "first"', "rotors.failure.rotor = 'first'"),
    (
        "seed = 0",
        "seed = 0\n\n[rotors.failure]\nrotor = 1\ntime = -1.0",
        "rotors.failure.time = -1.0: must be finite and >= 0",
    ),
    # Allocations that scale with a parameter: refused up front with the estimate.
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "random_hold"\nchannel = "accel_x"'
        "\namplitude = 1.0\nfrequency = 1e12",
        "disturbances.terms[0].frequency = 1000000000000.0: would allocate about",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "band_limited"\nchannel = "accel_x"'
        "\namplitude = 1.0\ncomponents = 10000000000",
        "disturbances.terms[0].components = 10000000000: would allocate about 640 GB",
    ),
    ("seed = 0", "seed = 0\n\n[design]\ndamping = -0.5", "design.damping = -0.5: must be > 0"),
    (
        "seed = 0",
        "seed = 0\n\n[design]\nreaching_bound = 19",
        "design.reaching_bound = 19: must be a",
    ),
    # More of every section, and of every disturbance term type (issue 19's battery).
    (
        "step = 0.001",
        "step = 0.0",
        "simulation.step = 0.0: must be > 0 s",
    ),
    (
        "step = 0.001",
        "step = -0.001",
        "simulation.step = -0.001: must be > 0 s",
    ),
    (
        "duration = 2.0",
        "duration = 2.0005",
        "simulation.duration = 2.0005: must be a whole number of",
    ),
    (
        "log_every = 10",
        "log_every = -1",
        "simulation.log_every = -1: must be >= 0",
    ),
    (
        "Ixx = 0.5059",
        "Ixx = -0.5",
        "vehicle.inertia = [[-0.5, 0.0, -0.091], [0.0, 0.4119, 0.0], [-0.091, 0",
    ),
    (
        "Izz = 0.7822",
        'Izz = "big"',
        "vehicle.Izz = 'big': must be a number",
    ),
    (
        "mass = 3.091",
        "mass = 0.0",
        "vehicle.mass = 0.0: must be > 0 kg",
    ),
    (
        "x = 4.0",
        'x = "far"',
        "initial_state.x = 'far': must be a number",
    ),
    (
        "step = 0.001",
        'step = "fine"',
        "simulation.step = 'fine': must be a number",
    ),
    (
        "mass = 3.091",
        "mass = inf",
        "vehicle.mass = inf: must be finite",
    ),
    (
        "gravity = 9.81",
        "gravity = -9.81",
        "vehicle.gravity = -9.81: must be > 0 m/s^2",
    ),
    (
        "x = 4.0",
        "x = 4.0\nomega_x = 1.0",
        "initial_state.omega_x = 1.0: unknown key; valid keys: x, vx,",
    ),
    (
        'kind = "paper"\nz_transition',
        'kind = "hover"\nposition = [0.0, 1.0]\nyaw',
        "reference.position = [0.0, 1.0]: must be a list of 3",
    ),
    (
        'kind = "paper"\nz_transition',
        'kind = "step"\nstart = [0.0, 0.0, 0.0]\nend = [1.0, 1.0, 1.0]\ntime = "soon"\nyaw',
        "reference.time = 'soon': must be a number",
    ),
    (
        'kind = "paper"\nz_transition',
        'kind = "circle"\nradius = -1.0\nyaw',
        "reference.radius = -1.0: must be >= 0 m",
    ),
    (
        'kind = "paper"\nz_transition',
        'kind = "lissajous"\namplitude_x = "wide"\nyaw',
        "reference.amplitude_x = 'wide': must be a number",
    ),
    (
        'kind = "paper"\nz_transition',
        'kind = "tabulated"\nfile = "nothere.csv"\ntime_unit',
        "reference.time_unit = 0.0: must be a string",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "pd"\n'
        "gains = { z = [2.0, -1.0], phi = [2.5, 1.0], theta = [2.5, 1.0], psi"
        " = [2.5, 1.0] }",
        "controller.gains.z = [2.0, -1.0]: gains must be > 0",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "ismc"\nrho = { z = -1.0, phi = 1.0, theta = 1.0, psi = 1.0 }',
        "controller.rho.z = -1.0: must be >= 0",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "ismc"\n'
        "G = { z = [0.1, 0.0], phi = [0.1, 0.1], theta = [0.1, 0.1], psi = [0.1, 0.1] }",
        "controller.G.z = [0.1, 0.0]: needs G B != 0, i.e.",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "rc"\n[controller.subsystems.z]\nK1 = -1.0',
        "controller.subsystems.z.K1 = -1.0: must be > 0",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "rc"\n[controller.subsystems.roll]\nK1 = 1.0',
        "controller.subsystems.roll = {'K1': 1.0}: unknown subsystem; valid keys: ['z',",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "rc"\nlaw = "guessed"',
        "controller.law = 'guessed': must be one of ['corrected', 'printed']",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "mpc"',
        "controller.kind = 'mpc': unknown controller; valid: ['pd', 'ismc', 'rc',",
    ),
    (
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "plugin"\npath = "nothere.py"\nname = "X"',
        "controller.path = '<tmp>/nothere.py': no such plug-in file",
    ),
    (
        "k1 = 0.64",
        "k1 = -0.64",
        "architecture.k1 = -0.64: must be > 0",
    ),
    (
        "k3 = 0.64",
        'k3 = "soft"',
        "architecture.k3 = 'soft': must be a number",
    ),
    (
        'preset = "paper"',
        'preset = "storm"',
        "disturbances.preset = 'storm': must be 'paper' or 'none'",
    ),
    (
        "seed = 0",
        "seed = -3",
        "disturbances.seed = -3: must be >= 0",
    ),
    (
        "seed = 0",
        'seed = "lucky"',
        "disturbances.seed = 'lucky': must be an integer",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "random_hold"\n'
        'channel = "accel_x"\namplitude = 1.0\nfrequency = -2.0',
        "disturbances.terms[0].frequency = -2.0: must be > 0",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "band_limited"\n'
        'channel = "accel_x"\namplitude = 1.0\ncomponents = 0',
        "disturbances.terms[0].components = 0: must be an int >= 1",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "band_limited"\n'
        'channel = "accel_x"\namplitude = 1.0\ncutoff = -1.0',
        "disturbances.terms[0].cutoff = -1.0: must be > 0",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "sawtooth"\nchannel = "accel_x"\n'
        'amplitude = 1.0\nfrequency = "fast"',
        "disturbances.terms[0].frequency = 'fast': must be a number",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "cosine"\nchannel = "accel_z"\n'
        'amplitude = 1.0\nangular_frequency = 1.0\nunit = "furlong"',
        "disturbances.terms[0].unit = 'furlong': on channel accel_z must be one",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "pulse"\nchannel = "accel_x"\n'
        'value = 1.0\nstart = "now"\nstop = 2.0',
        "disturbances.terms[0].start = 'now': must be a number",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "constant"\nchannel = "accel_x"',
        "disturbances.terms[0].value = None: is missing",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "tabulated"\nchannel = "accel_x"\n'
        'file = "nothere.csv"\ncolumn = "v"',
        "disturbances.terms[0].file = '<tmp>/nothere.csv': cannot be read (No such file",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "tabulated"\nchannel = "accel_x"\n'
        'file = "wind.txt"\ncolumn = "v"',
        "disturbances.terms[0].file = '<tmp>/wind.txt': must end in one of ['.csv',",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "constant"\nchannel = "accel_x"\n'
        'value = 1.0\ncolour = "red"',
        "disturbances.terms[0].colour = 'red': unknown key; valid keys: type, channel,",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[[disturbances.terms]]\ntype = "plugin"\nchannel = "accel_x"\n'
        'path = "nothere.py"\nname = "Gust"',
        "disturbances.terms[0].path = '<tmp>/nothere.py': no such plug-in file",
    ),
    (
        "seed = 0",
        'seed = 0\n\n[rotors]\nlayout = "octo"',
        "rotors.layout = 'octo': must be one of ['hexa_x', 'hexa_plus',",
    ),
    (
        "seed = 0",
        "seed = 0\n\n[rotors]\nmotor_time_constant = -0.02",
        "rotors.motor_time_constant = -0.02: must be finite and >= 0",
    ),
    (
        "seed = 0",
        "seed = 0\n\n[rotors.failure]\nrotor = 1\nremaining_fraction = 1.5",
        "rotors.failure.remaining_fraction = 1.5: must be in [0, 1)",
    ),
    (
        "seed = 0",
        "seed = 0\n\n[design]\nnatural_frequency = -6.0",
        "design.natural_frequency = -6.0: must be > 0",
    ),
    (
        "seed = 0",
        "seed = 0\n\n[design]\ncolour = 1",
        "design.colour = 1: unknown key; valid keys: pole_bound, natural_frequency,",
    ),
    (
        "seed = 0",
        "seed = 0\n\n[weather]\nwind = 1",
        "weather = {'wind': 1}: unknown key; valid keys: name,",
    ),
]


@pytest.mark.parametrize(("old", "new", "needle"), BAD, ids=[b[2].split(" ")[0] for b in BAD])
def test_bad_input_gives_one_line_naming_field_and_value(tmp_path, capsys, old, new, needle):
    text = _short()
    assert old in text
    scen = _write(tmp_path, text.replace(old, new, 1))
    out = tmp_path / "o"
    out.mkdir()
    (out / "metrics.json").write_text('{"an": "earlier result"}')
    code = main(["simulate", str(scen), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle.replace("<tmp>", str(tmp_path)) in lines[0], lines[0]
    assert "Traceback" not in err
    # nothing earlier is lost, and no temporary folder is left beside --out
    assert [p.name for p in out.iterdir()] == ["metrics.json"]
    assert (out / "metrics.json").read_text() == '{"an": "earlier result"}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "scenario.toml"]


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


FILE_FAULTS = [
    ("simulate", "directory", "cannot be read (Is a directory)"),
    ("simulate", "malformed", "is not valid TOML"),
    ("simulate", "missing", "cannot be read (No such file or directory)"),
    ("design", "malformed", "is not valid TOML"),
    ("sweep", "malformed", "is not valid TOML"),
    ("sweep", "missing", "cannot be read"),
    ("simulate", "latin1", "is not UTF-8 text: it looks like Latin-1 or Windows-1252"),
    ("simulate", "utf16", "is not UTF-8 text: it looks like UTF-16 (it starts with a UTF-16"),
    ("simulate", "utf16-no-bom", "is not UTF-8 text: it looks like UTF-16 without a byte-order"),
    ("design", "latin1", "byte 0xf6 on line 1; save it as UTF-8"),
    ("sweep", "latin1", "is not UTF-8 text: it looks like Latin-1"),
    ("sweep", "utf16", "is not UTF-8 text: it looks like UTF-16"),
]
ENCODED = {
    "latin1": ("# Größe in kg\n", "latin-1"),
    "utf16": ("# Größe in kg\n", "utf-16"),
    "utf16-no-bom": ("# Größe in kg\n", "utf-16-le"),
}


@pytest.mark.parametrize(("command", "fault", "needle"), FILE_FAULTS)
def test_an_unreadable_input_file_is_one_line(tmp_path, capsys, command, fault, needle):
    path = tmp_path / "input.toml"
    if fault == "directory":
        path.mkdir()
    elif fault == "malformed":
        path.write_text('name = "x"\n[simulation\nstep = 1\n')
    elif fault in ENCODED:
        comment, encoding = ENCODED[fault]
        path.write_bytes((comment + 'name = "x"\n').encode(encoding))
    out = tmp_path / "out"
    assert main([command, str(path), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and str(path) in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["study", "paper", "--duration", "-1"],
        ["study", "paper", "--controllers", "pd,xyz"],
        ["simulate", str(paper_scenario_path()), "--duration", "-5"],
    ],
)
def test_bad_study_and_simulate_options_are_one_line_before_any_work(tmp_path, capsys, argv):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rotorsmc: error: "), lines
    assert not out.exists()


@pytest.mark.parametrize("encoding", ["latin-1", "utf-16"])
def test_a_table_that_is_not_utf8_is_one_line_naming_file_and_encoding(tmp_path, capsys, encoding):
    # GIVEN a recorded wind in Latin-1 or UTF-16 (a comment with non-ASCII letters)
    table = tmp_path / "wind.csv"
    table.write_bytes("# Böe in m/s², Größe\nt,v\n0,0\n1,1\n".encode(encoding))
    text = _short() + (
        "\n[[disturbances.terms]]\ntype = 'tabulated'\nchannel = 'accel_x'\n"
        "file = 'wind.csv'\ncolumn = 'v'\n"
    )
    scen = _write(tmp_path, text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text('{"an": "earlier result"}')
    # WHEN it is flown, THEN one line names the field, the file and the encoding found
    assert main(["simulate", str(scen), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("rotorsmc: error: disturbances.terms[") and str(table) in lines[0]
    found = "Latin-1" if encoding == "latin-1" else "UTF-16"
    assert f"is not UTF-8 text: it looks like {found}" in lines[0], lines[0]
    # AND nothing earlier is lost
    assert (out / "metrics.json").read_text() == '{"an": "earlier result"}'


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_a_run_that_diverges_at_the_first_step_writes_its_result(tmp_path, backend):
    # GIVEN gains that make the first step overflow
    huge = ", ".join(f"{s} = [1e300, 1e300]" for s in ("z", "phi", "theta", "psi"))
    pd = '[controller]\nkind = "pd"'
    text = _short().replace(pd, f"{pd}\ngains = {{ {huge} }}")
    scen = _write(tmp_path, text)
    out = tmp_path / "out"
    # WHEN it is flown from the command line (a process of its own: its stderr as a user's)
    captured = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(scen), "--out", str(out),
         "--backend", backend],
        capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"),
    )  # fmt: skip
    # THEN it is a diverged result at the first step, written with its quick look, and the
    # only lines are the report's (no numpy warnings, no traceback)
    assert captured.returncode == 3, captured.stderr
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "diverged" and data["t_end"] == 0.0  # the last finite state
    assert (out / "timeseries.parquet").exists() and (out / "quicklook.png").stat().st_size > 0
    assert "diverged at t = 0.001 s" in captured.stdout
    err = [
        ln for ln in captured.stderr.splitlines() if "compiling the simulation kernels" not in ln
    ]
    assert err == [], captured.stderr
