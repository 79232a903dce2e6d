"""``rotorsmc study robustness``: the three sensing sweeps shipped as package data, run end to
end from the command line (in this process, short runs, two seeds), their report's numbers
against the medians of each ``results.parquet``, its claims against ``evaluate_claims`` on
those medians, a rerun that resumes, and bad options as one line."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from rotorsmc.cli import main
from rotorsmc.errors import ConfigError
from rotorsmc.scenario import paper_scenario_path
from rotorsmc.studies.paper.claims import Outcome, evaluate_claims
from rotorsmc.studies.robustness.setup import SWEEP_NAMES, RobustnessOptions, sweep_path
from rotorsmc.studies.sweep.summary import CLAIM_METRICS

ROOT = Path(__file__).resolve().parents[1]
REPLICATES = 2
DURATION = 2.0
ARGS = ["--replicates", str(REPLICATES), "--duration", "2", "--workers", "0", "--no-progress"]
AXES = {
    "sensing_noise": "sensing_noise_scale",
    "latency": "sensing_latency",
    "control_rate": "sample_period",
}
CONTROLLERS = ("pd", "ismc", "rc-paper", "rc-designed")
CELL_METRICS = {
    "median_iae": "iae",
    "median_energy": "energy_inputs",
    "median_chattering": "chattering",
}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The study run once, quickly: 3 sweeps x 4 controllers x 5 levels x 2 seeds of 2 s."""
    out = tmp_path_factory.mktemp("robustness") / "study"
    code = main(["study", "robustness", "--out", str(out), *ARGS])
    assert code == 0
    return out


def _doc(out: Path) -> dict:
    return json.loads((out / "robustness.json").read_text())


def _cells_from_parquet(path: Path, axis: str) -> dict:
    """Per controller and level: runs, diverged and the medians over the completed runs,
    computed here from the results file alone."""
    t = pq.read_table(path).to_pydict()
    status = np.array(t["status"])
    ctrl = np.array(t["controller"])
    level = np.array(t[axis], dtype=float)
    out = {}
    for c in dict.fromkeys(t["controller"]):
        for v in sorted(set(level.tolist())):
            m = (ctrl == c) & (level == v)
            ok = m & (status == "completed")
            cell = {"n": int(m.sum()), "diverged": int((m & ~ok).sum())}
            for key, metric in {**CELL_METRICS, **{k: k for k in CLAIM_METRICS}}.items():
                vals = np.array(t[metric], dtype=float)[ok]
                cell[key] = float(np.median(vals)) if vals.size else math.nan
            out[(c, v)] = cell
    return out


def test_the_shipped_sweeps_are_the_repositorys_files_byte_for_byte():
    """The package's data (what an installed rotorsmc flies) is the repository's files."""
    assert paper_scenario_path().read_bytes() == (ROOT / "scenarios" / "paper.toml").read_bytes()
    for name in SWEEP_NAMES:
        shipped = sweep_path(name)
        assert shipped.read_bytes() == (ROOT / "sweeps" / f"{name}.toml").read_bytes(), name
        assert tomllib.loads(shipped.read_text())["base"] == "paper"
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "data/sweeps/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["rotorsmc"]


def test_the_study_writes_each_sweep_and_a_report_of_them(study):
    doc = _doc(study)
    assert list(doc["sweeps"]) == list(SWEEP_NAMES)
    text = (study / "report.md").read_text()
    for name in SWEEP_NAMES:
        for f in ("results.parquet", "summary.md", "sweep.json", "boxplots.png"):
            assert (study / name / f).is_file(), (name, f)
        s = doc["sweeps"][name]
        assert s["axis"] == AXES[name] and s["runs"] == 4 * 5 * REPLICATES
        assert s["replicates"] == REPLICATES and s["duration_s"] == DURATION
        assert f": `{AXES[name]}`" in text
        assert f"({name}/vs_{AXES[name]}.png)" in text
    assert "## Where the paper's claims hold" in text
    assert f"`{doc['command']}`" in text
    assert doc["command"] == (
        f"rotorsmc study robustness --out {study} --replicates 2 --duration 2"
    )
    # every linked file exists
    for link in [p.split(")")[0] for p in text.split("](")[1:]]:
        assert (study / link).is_file(), link


def test_the_cells_are_the_medians_of_each_results_file(study):
    doc = _doc(study)
    for name in SWEEP_NAMES:
        s = doc["sweeps"][name]
        mine = _cells_from_parquet(study / name / "results.parquet", AXES[name])
        assert len(mine) == 4 * 5
        for c in CONTROLLERS:
            for label, cell in s["cells"][c].items():
                ref = mine[(c, cell["value"])]
                assert cell["value"] == float(label)
                assert (
                    (cell["n"], cell["diverged"])
                    == (ref["n"], ref["diverged"])
                    == (
                        REPLICATES,
                        ref["diverged"],
                    )
                )
                for key in CELL_METRICS:
                    if math.isnan(ref[key]):
                        assert cell[key] is None
                    else:
                        assert cell[key] == pytest.approx(ref[key], rel=1e-12), (name, c, key)


def test_the_claims_are_evaluate_claims_on_those_medians(study):
    doc = _doc(study)
    text = (study / "report.md").read_text()
    for name in SWEEP_NAMES:
        s = doc["sweeps"][name]
        mine = _cells_from_parquet(study / name / "results.parquet", AXES[name])
        for label in s["levels"]:
            outcomes = {}
            for c in CONTROLLERS:
                ref = mine[(c, float(label))]
                if ref["diverged"] * 2 > ref["n"]:
                    outcomes[c] = Outcome("diverged", 0.0, {m: math.nan for m in CLAIM_METRICS})
                else:
                    outcomes[c] = Outcome("completed", DURATION, {m: ref[m] for m in CLAIM_METRICS})
            expected = evaluate_claims(outcomes)
            assert [c["key"] for c in s["claims"]] == [c.key for c in expected]
            for got, want in zip(s["claims"], expected, strict=True):
                assert got["verdicts"][label] == want.verdict, (name, label, want.key)
        for claim in s["claims"]:
            row = next(
                ln
                for ln in text.splitlines()
                if ln.startswith(f"| {claim['statement']} | `{s['axis']}` |")
            )
            held = [x for x in s["levels"] if claim["verdicts"][x] == "holds"]
            where = row.split("|")[3]
            if not held:
                assert "holds at no level" in where
            elif len(held) < len(s["levels"]):
                assert all(x in where for x in held)


def test_a_rerun_skips_every_run_and_writes_the_same_report(study, capsys):
    parts = {p: p.read_bytes() for p in sorted(study.glob("*/parts/*.parquet"))}
    report = (study / "report.md").read_bytes()
    doc = (study / "robustness.json").read_bytes()
    assert main(["study", "robustness", "--out", str(study), *ARGS]) == 0
    out = capsys.readouterr().out
    assert f"{3 * 4 * 5 * REPLICATES} already done, 0 run now" in out
    assert {p: p.read_bytes() for p in sorted(study.glob("*/parts/*.parquet"))} == parts
    assert (study / "report.md").read_bytes() == report
    assert (study / "robustness.json").read_bytes() == doc


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["robustness", "--only", "latency,wind"], "--only = 'wind'"),
        (["robustness", "--replicates", "0"], "--replicates = 0"),
        (["robustness", "--replicates", "two"], "--replicates"),
        (["robustness", "--duration", "-1"], "--duration = -1.0"),
        (["robustness", "--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "--workers = 1"),
        (["robustness", "--controllers", "pd"], "--controllers = 'pd'"),
        (["robustness", "--sensing", "mocap"], "--sensing = 'mocap'"),
        (["paper", "--only", "latency"], "--only = 'latency'"),
        (["paper", "--replicates", "3"], "--replicates = 3"),
    ],
)
def test_bad_options_are_one_line_naming_the_option(tmp_path, capsys, argv, option):
    out = tmp_path / "out"
    try:
        code = main(["study", *argv, "--out", str(out)])
    except SystemExit as exc:  # refused by the parser: its usage line, then its one error line
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert option in err[-1] and "Traceback" not in "\n".join(err), err
    if "two" not in argv:
        assert len(err) == 1 and err[0].startswith("rotorsmc: error: "), err
    assert not out.exists()


def test_the_options_name_the_sweeps_in_order_and_make_the_command():
    o = RobustnessOptions(sweeps="control_rate, sensing_noise", replicates=3)
    assert o.sweeps == ("sensing_noise", "control_rate")
    assert o.command("r") == (
        "rotorsmc study robustness --out r --only sensing_noise,control_rate --replicates 3"
    )
    assert RobustnessOptions().command("r") == "rotorsmc study robustness --out r"
    for bad in ({"sweeps": ""}, {"replicates": True}, {"duration": math.inf}, {"duration": 0}):
        with pytest.raises(ConfigError):
            RobustnessOptions(**bad)
