"""The reproduction audit: it recovers a planted reading, reports one outside its space as not
reproducible, resumes after SIGINT and SIGKILL evaluating every candidate once, writes a
best.toml that flies its numbers, and refuses bad input with one line.

Reduced throughout: 10 s (5 s for the subprocess tests) of the paper scenario, 3 seeds, a
space of two discrete simulated choices, two continuous ones and the scoring choice.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from rotorsmc.batch import simulate_batch
from rotorsmc.cli import main
from rotorsmc.scenario import load_scenario, paper_scenario
from rotorsmc.studies.audit.report import audit_blocks, find_audit
from rotorsmc.studies.audit.run import (
    PARTS_DIR,
    AuditOptions,
    audit_base,
    reading_table,
    run_audit,
)
from rotorsmc.studies.audit.score import CELLS, paper_table, table_score
from rotorsmc.studies.audit.space import (
    CHOICE_NAMES,
    load_space_file,
    make_space,
    parse_choice_items,
    reading_scenario,
)

DURATION = 10.0
SEEDS = 3

FIXED = {
    "outer_zeta": 1.0,
    "filter_tau": 0.02,
    "angle_rate_reference": "filtered",
    "virtual_thrust": "filtered",
    "ixz_sign": "negative",
    "rc_law": "corrected",
    "initial_state_order": "grouped",
    "plant": "paper",
}
REDUCED = {
    "random_torque": ["zoh", "band_limited"],
    "sawtooth": ["bipolar_rising", "unipolar_rising"],
    "outer_wn": [0.5, 1.5],
    "random_rate_hz": [1.0, 5.0],
    **FIXED,
}
PLANTED = {
    "random_torque": "band_limited",
    "random_rate_hz": 3.0,
    "sawtooth": "unipolar_rising",
    "outer_wn": 1.1,
    **FIXED,
    "error_total": "norm",
}
"""A non-default reading inside REDUCED (every searched choice off the project's reading)."""

CONTINUOUS_TOLERANCE = 0.02
"""A planted continuous value is recovered within 2 % (the score's ripple from the seeds'
draws makes the optimum flat to about this)."""


@pytest.fixture(scope="module")
def planted_audit(tmp_path_factory):
    out = tmp_path_factory.mktemp("planted") / "audit"
    table = reading_table(PLANTED, seeds=SEEDS, duration=DURATION)
    options = AuditOptions(
        budget=120,
        seeds=SEEDS,
        duration=DURATION,
        space=make_space(REDUCED),
        target=table,
        target_name="a planted table",
    )
    return run_audit(out, options, workers=0, progress=False), table


def test_the_project_reading_flies_the_paper_scenario_bit_for_bit():
    base = audit_base(5.0)
    default = make_space().default_reading()
    ours = simulate_batch(
        [reading_scenario(base, default, c) for c in ("pd", "ismc", "rc")], seeds=[0, 0, 0]
    )
    paper = simulate_batch(
        [paper_scenario(c).replace(duration=5.0) for c in ("pd", "ismc", "rc-paper")],
        seeds=[0, 0, 0],
    )
    assert ours.metrics == paper.metrics


def test_a_planted_reading_is_recovered(planted_audit):
    res, table = planted_audit
    best = res.best
    assert best.completed and res.reproduced
    for name in ("random_torque", "sawtooth", "error_total"):
        assert best.reading[name] == PLANTED[name], name
    for name in ("random_rate_hz", "outer_wn"):
        assert best.reading[name] == pytest.approx(PLANTED[name], rel=CONTINUOUS_TOLERANCE)
    assert best.score < 0.01
    assert res.runs_executed == len(res.candidates) * 3 * SEEDS  # each candidate once
    md = (res.out / "audit.md").read_text()
    assert "**Reproduced within a factor" in md
    # every reading and seed is a row with every choice, the cells and the status
    t = pq.read_table(res.out / "audit.parquet")
    assert t.num_rows == len(res.candidates) * 2 * SEEDS  # x2: the two error totals
    assert set(CHOICE_NAMES) <= set(t.column_names)
    assert {"pd_iae", "rc_itse", "status", "reading_score", "ismc_energy_torques"} <= set(
        t.column_names
    )
    doc = json.loads((res.out / "audit.json").read_text())
    assert doc["reproduced"] and doc["best"][0]["score"] == pytest.approx(best.score)


def test_best_toml_flies_the_best_reading(planted_audit):
    res, _ = planted_audit
    sc = load_scenario(res.out / "best.toml")
    rows = [
        r
        for r in pq.read_table(res.out / "audit.parquet").to_pylist()
        if r["candidate_id"] == res.best.candidate_id
        and r["error_total"] == res.best.reading["error_total"]
        and r["seed"] == 0
    ]
    (row,) = rows
    got = simulate_batch(
        [sc.with_controller("pd"), sc.with_controller("ismc"), sc.with_controller("rc-paper")],
        seeds=[0, 0, 0],
    )
    for c, m in zip(("pd", "ismc", "rc"), got.metrics, strict=True):
        assert m["ise"] == row[f"{c}_ise"]
        assert m["iae_norm"] == row[f"{c}_iae"]  # the planted reading integrates the norm


def test_the_study_cites_an_audit_in_its_tree(planted_audit):
    res, _ = planted_audit
    found = find_audit(res.out.parent / "study")
    assert found is not None and found[0] == res.out / "audit.json"
    text = " ".join(str(b) for b in audit_blocks(*found, res.out.parent / "study"))
    assert "`../audit`" in text and "Reproduced within a factor" in text


def test_a_reading_outside_the_space_is_not_reproducible(tmp_path):
    outside = {**PLANTED, "random_torque": "per_step", "outer_wn": 2.4, "error_total": "sum"}
    table = reading_table(outside, seeds=SEEDS, duration=DURATION)
    options = AuditOptions(
        budget=30,
        seeds=SEEDS,
        duration=DURATION,
        space=make_space(REDUCED),
        target=table,
        target_name="a planted table",
    )
    res = run_audit(tmp_path / "audit", options, workers=0, progress=False)
    assert not res.reproduced and res.best.worst_factor > 1.25
    assert (
        "**Not reproducible within the explored space**"
        in (tmp_path / "audit" / "audit.md").read_text()
    )


def test_the_score_is_the_mean_log_ratio_over_the_twelve_cells():
    paper = paper_table()
    assert table_score(paper, paper) == 0.0
    twice = {k: 2.0 * v for k, v in paper.items()}
    assert table_score(twice, paper) == pytest.approx(0.30103, abs=1e-5)
    assert len(CELLS) == 12


# ----------------------------------------------------------------------- resume (subprocess)


def _cmd(out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "rotorsmc",
        "audit",
        "paper",
        "--out",
        str(out),
        "--budget",
        "24",
        "--seeds",
        "2",
        "--duration",
        "5",
        "--workers",
        "0",
        "--no-progress",
        *(f"--choices={k}={','.join(map(str, v)) if isinstance(v, list) else v}"
          for k, v in REDUCED.items() if not k.startswith(("outer_wn", "random_rate"))),
        "--choices=outer_wn=0.5:1.5",
        "--choices=random_rate_hz=1:5",
    ]  # fmt: skip


def _parts(out: Path) -> list[Path]:
    return sorted((out / PARTS_DIR).glob("part-*.parquet"))


def _interrupt_after(out: Path, n_parts: int, sig: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen(_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            if len(_parts(out)) >= n_parts:
                break
            time.sleep(0.002)
        proc.send_signal(sig)
    finally:
        stdout, stderr = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _run_ids(out: Path) -> list[str]:
    return [rid for f in _parts(out) for rid in pq.read_table(f).column("run_id").to_pylist()]


def test_an_interrupted_audit_resumes_evaluating_every_candidate_once(tmp_path):
    # GIVEN an audit stopped by SIGINT once two parts exist, then by SIGKILL after two more
    out = tmp_path / "audit"
    first = _interrupt_after(out, 2, signal.SIGINT)
    assert first.returncode == 130, first.stderr.decode()
    assert not (out / "audit.md").exists() and len(_parts(out)) >= 2
    n_first = len(_parts(out))
    second = _interrupt_after(out, n_first + 2, signal.SIGKILL)
    assert second.returncode == -signal.SIGKILL, second.stderr.decode()
    done = len(_run_ids(out))
    # WHEN it is run once more on the same folder
    env = dict(os.environ, MPLBACKEND="Agg")
    third = subprocess.run(_cmd(out), capture_output=True, text=True, env=env, check=True)
    # THEN no run was evaluated twice, the last call ran only what was missing, and the result
    # is the uninterrupted audit's
    ids = _run_ids(out)
    assert len(ids) == len(set(ids))
    n_now = int(third.stdout.split(" runs now, ")[0].rsplit("(", 1)[1])
    n_found = int(third.stdout.split(" runs now, ")[1].split(" found done")[0])
    assert n_found == done and n_now + n_found == len(ids) == 24 * 3 * 2
    subprocess.run(_cmd(tmp_path / "fresh"), capture_output=True, env=env, check=True)
    a = pq.read_table(out / "audit.parquet").drop(["order"])
    b = pq.read_table(tmp_path / "fresh" / "audit.parquet").drop(["order"])
    assert a.column("candidate_id").to_pylist() == b.column("candidate_id").to_pylist()
    assert a.equals(b)


# --------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--choices", "wind=1:2"], "choices = 'wind'"),
        (["--choices", "outer_wn=0.001:1"], "choices.outer_wn"),
        (["--choices", "outer_wn=2:1"], "choices.outer_wn"),
        (["--choices", "random_torque=zoh,gaussian"], "choices.random_torque"),
        (["--choices", "ixz_sign=negative:positive"], "choices.ixz_sign"),
        (["--budget", "0"], "--budget = 0"),
        (["--budget", "-5"], "--budget = -5"),
        (["--budget", "1000000000"], "--budget = 1000000000: would allocate about"),
        (["--seeds", "0"], "--seeds = 0"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, field):
    out = tmp_path / "out"
    assert main(["audit", "paper", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"rotorsmc: error: {field}"), err
    assert not out.exists()


def test_a_space_file_is_checked_like_the_options(tmp_path, capsys):
    space = tmp_path / "space.toml"
    space.write_text("[choices]\nrandom_rate_hz = [0.001, 2.0]\n")
    assert main(["audit", "paper", "--out", str(tmp_path / "o"), "--space", str(space)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "rotorsmc: error: choices.random_rate_hz = [0.001, 2.0]: must lie within [0.01, 500]"
    )
    space.write_text('[choices]\nrandom_torque = ["zoh"]\nsawtooth = "bipolar_falling"\n')
    sp = make_space(load_space_file(space))
    assert sp["random_torque"].values == ("zoh",) and not sp["sawtooth"].searched
    assert parse_choice_items(["outer_wn=0.5:1.5", "plant=paper"]) == {
        "outer_wn": [0.5, 1.5],
        "plant": "paper",
    }


def test_readings_that_fly_the_same_are_one_candidate():
    from rotorsmc.studies.audit.space import candidate_id

    space = make_space()
    a = {**space.default_reading(), "random_torque": "per_step", "random_rate_hz": 7.0}
    b = {**a, "random_rate_hz": 0.5}
    assert candidate_id(space.canonical(a)) == candidate_id(space.canonical(b))
    assert space.canonical(a)["random_rate_hz"] == 2.0
    zoh = {**a, "random_torque": "zoh"}
    assert space.canonical(zoh)["random_rate_hz"] == 7.0


def test_study_paper_flies_best_toml_and_cites_the_audit(planted_audit):
    from rotorsmc.studies.paper.run import run_study

    res, _ = planted_audit
    study = run_study(
        res.out.parent / "study",
        controllers="pd,ismc,rc-paper",
        scenario_path=res.out / "best.toml",
        progress=False,
    )
    rows = {
        (r["candidate_id"], r["error_total"], r["seed"]): r
        for r in pq.read_table(res.out / "audit.parquet").to_pylist()
    }
    row = rows[(res.best.candidate_id, "sum", 0)]  # the axes summed, as the study reports
    for label, c in (("pd", "pd"), ("ismc", "ismc"), ("rc-paper", "rc")):
        assert study.metrics[label]["iae"] == row[f"{c}_iae"]
        assert study.metrics[label]["itse"] == row[f"{c}_itse"]
    report = (res.out.parent / "study" / "report.md").read_text()
    assert "## Reproduction audit" in report and "`../audit`" in report


def test_an_audit_rerun_after_its_base_scenario_changed_is_refused(tmp_path, monkeypatch, capsys):
    # GIVEN a finished (tiny) audit of a copy of the paper scenario
    import rotorsmc.scenario as scenario_module

    copy = tmp_path / "paper.toml"
    copy.write_text(scenario_module.paper_scenario_path().read_text())
    monkeypatch.setattr(scenario_module, "paper_scenario_path", lambda: copy)
    out = tmp_path / "audit"
    args = ["audit", "paper", "--out", str(out), "--budget", "2", "--seeds", "1"]
    args += ["--duration", "1", "--workers", "0", "--no-progress", "--choices=plant=paper"]
    assert main(args) == 0
    parts = {p.name: p.read_bytes() for p in _parts(out)}
    report = (out / "audit.md").read_bytes()
    capsys.readouterr()
    # WHEN the scenario's vehicle changes and the audit is run again on the same folder
    copy.write_text(copy.read_text().replace("mass = 3.091", "mass = 3.5"))
    code = main(args)
    # THEN it is refused in one line, nothing already there lost
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "another audit" in err, err
    assert {p.name: p.read_bytes() for p in _parts(out)} == parts
    assert (out / "audit.md").read_bytes() == report


def test_sigterm_stops_an_audit_like_ctrl_c(tmp_path):
    # GIVEN an audit, WHEN it gets SIGTERM (timeout, Slurm, docker stop) once a part exists
    out = tmp_path / "audit"
    proc = _interrupt_after(out, 1, signal.SIGTERM)
    # THEN it exits 143 with one line, keeps its finished runs, and leaves no temporaries
    err = proc.stderr.decode().strip()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert len(err.splitlines()) == 1 and "interrupted by SIGTERM" in err and "Traceback" not in err
    assert _parts(out) and not (out / "audit.md").exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".audit.")]
