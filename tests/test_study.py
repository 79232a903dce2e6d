"""The paper's study end to end (``rotorsmc study paper``), its files, and their consistency.

One short study (5 s of simulated time) runs once per module through the CLI; the tests then
read what it wrote. The claim rules and the helpers are tested on their own with fixed numbers.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import html
import io
import json
import math
import re

import matplotlib.image as mpimg
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc.cli import main
from rotorsmc.disturbance import RANDOM_READINGS
from rotorsmc.errors import ConfigError
from rotorsmc.io import read_timeseries
from rotorsmc.metrics import PAPER_TABLE3, TABLE3_METRICS, compute_metrics
from rotorsmc.plots import envelope_decimate
from rotorsmc.studies.paper.claims import Outcome, evaluate_claims
from rotorsmc.studies.paper.report import METRICS_CSV_COLUMNS
from rotorsmc.studies.paper.setup import (
    DEFAULT_CONTROLLERS,
    PAPER_ROW,
    random_torque_reading,
    resolve_controllers,
    study_scenario,
    with_disturbance_reading,
)

DURATION = 5.0
CONTRACT_COLUMNS = (
    "controller",
    "status",
    "t_end",
    "iae",
    "itae",
    "ise",
    "itse",
    "energy_inputs",
    "energy_actions",
    "chattering",
)
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# Error criteria recomputed from the 100 Hz log against the 1 kHz online trapezoid: the
# trapezoid error scales with H² |e''| T / 12 plus O(H) at each kink of |e| (sign changes of
# the error); on these runs it is below 2e-5 relative, so 1e-3 leaves a wide margin while
# still catching a wrong column, a wrong axis sum or a shifted time base. Energies are not
# recomputed this way: the ISMC input switches at the integration rate, which a 100 Hz log
# cannot resolve; they are compared exactly with the run files' metadata instead.
LOG_RTOL = 1e-3


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Run ``rotorsmc study paper --duration 5`` once; yield (out dir, exit code, stdout)."""
    out = tmp_path_factory.mktemp("study") / "out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(
            ["study", "paper", "--out", str(out), "--duration", str(DURATION), "--no-progress"]
        )
    return out, code, buf.getvalue()


@pytest.fixture(scope="module")
def csv_rows(study):
    out, _, _ = study
    with open(out / "metrics.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


@pytest.fixture(scope="module")
def study_json(study):
    return json.loads((study[0] / "study.json").read_text())


def test_study_exits_zero_and_writes_every_file(study):
    out, code, stdout = study
    assert code == 0
    expected = (
        ["metrics.csv", "table3.md", "design.json", "study.json", "report.md", "report.html"]
        + [f"figures/{f}.png" for f in FIGURES]
        + [f"runs/{c}.parquet" for c in DEFAULT_CONTROLLERS]
    )
    for rel in expected:
        p = out / rel
        assert p.is_file() and p.stat().st_size > 0, rel
    assert "wrote" in stdout and "report.html" in stdout


def test_metrics_csv_has_the_contract_columns_and_one_row_per_controller(csv_rows):
    header, rows = csv_rows
    assert tuple(header[: len(CONTRACT_COLUMNS)]) == CONTRACT_COLUMNS
    assert tuple(header) == METRICS_CSV_COLUMNS
    for m in TABLE3_METRICS:
        for ax in "xyz":
            assert f"{m}_{ax}" in header
    assert [r["controller"] for r in rows] == list(DEFAULT_CONTROLLERS)
    for r in rows:
        assert r["status"] in ("completed", "diverged")
        if r["status"] == "completed":
            assert float(r["t_end"]) == DURATION
        # The totals are the sum over the axes (metrics module; docs/paper-notes.md, E1).
        for m in TABLE3_METRICS:
            parts = sum(float(r[f"{m}_{ax}"]) for ax in "xyz")
            assert float(r[m]) == pytest.approx(parts, rel=1e-12)


def test_metrics_csv_agrees_with_the_run_data(study, csv_rows):
    out, _, _ = study
    _, rows = csv_rows
    for r in rows:
        cols, meta = read_timeseries(out / "runs" / f"{r['controller']}.parquet")
        assert meta["controller"] == r["controller"]
        assert meta["status"] == r["status"]
        assert meta["t_end"] == float(r["t_end"])
        # Exactly the metrics stored with the run (floats are written with repr).
        for c in METRICS_CSV_COLUMNS[3:-1]:
            assert float(r[c]) == meta["metrics"][c], c
        # And the error criteria recomputed from the logged signals.
        t = cols["time"]
        assert t[-1] == pytest.approx(float(r["t_end"]))
        err = np.column_stack([cols[a] - cols[f"{a}_ref"] for a in ("x", "y", "z")])
        inputs = np.column_stack([cols[n] for n in ("uz", "tau_phi", "tau_theta", "tau_psi")])
        m = compute_metrics(t, err, inputs)
        for c in TABLE3_METRICS:
            assert m[c] == pytest.approx(float(r[c]), rel=LOG_RTOL), (r["controller"], c)


def test_the_sensitivity_run_for_the_main_reading_and_seed_is_the_main_run(csv_rows, study_json):
    # The sensitivity batch replays the main reading and seed; batch and single runs agree bit
    # for bit (batch module), so the two files must carry the same numbers.
    _, rows = csv_rows
    reading = study_json["settings"]["disturbance_reading"]
    seed = study_json["settings"]["seed"]
    by_key = {(s["controller"], s["reading"]): s for s in study_json["sensitivity"]}
    assert {k[1] for k in by_key} == set(RANDOM_READINGS)
    for r in rows:
        s = by_key[(r["controller"], reading)]
        i = s["seeds"].index(seed)
        assert s["iae"][i] == float(r["iae"])
        assert s["energy_inputs"][i] == float(r["energy_inputs"])
        assert s["statuses"][i] == r["status"]


@pytest.mark.parametrize("stem", FIGURES)
def test_figures_are_non_empty_images(study, stem):
    path = study[0] / "figures" / f"{stem}.png"
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 400 and img.shape[1] >= 600
    rgb = img[..., :3].reshape(-1, 3)
    assert float(rgb.std()) > 0.01  # not a blank canvas
    colours = np.unique(np.round(rgb[:: max(1, rgb.shape[0] // 200_000)] * 255), axis=0)
    assert len(colours) > 50


def test_report_html_is_self_contained_and_states_every_claim(study, study_json):
    text = (study[0] / "report.html").read_text()
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(images) == len(FIGURES)
    for data in images:
        assert base64.b64decode(data)[:8] == PNG_SIGNATURE
    assert 'src="figures/' not in text and "<link" not in text and "<script" not in text
    claims = study_json["claims"]
    assert len(claims) == 6  # two ISMC claims, then two per RC variant
    for c in claims:
        assert c["verdict"] in ("holds", "does not hold")
        assert html.escape(c["statement"], quote=False) in text


def test_report_md_states_scenario_interpretations_table_and_claims(study, study_json):
    text = (study[0] / "report.md").read_text()
    for heading in (
        "## Scenario",
        "## Interpretations of the paper used in this run",
        "## The paper's claims, checked",
        "## Sensitivity to the random torque reading and the seed",
    ):
        assert heading in text
    for c in study_json["claims"]:
        assert f"{c['statement']}: **{c['verdict']}**" in text
    for topic in (
        "State order and initial condition",
        "K2 R",
        "Angle-rate reference",
        "Virtual thrust",
        "k1 = 0.64",
        "Random torque reading",
        "Sawtooth on ū_z",
        "sum over the three axes",
        "applied inputs",
        "PD sign convention",
    ):
        assert topic in text, topic
    for f in FIGURES:
        assert f"figures/{f}.png" in text
    assert "runs/<controller>.parquet" in text


def test_table3_md_has_the_papers_numbers_and_ratios(study, csv_rows):
    text = (study[0] / "table3.md").read_text()
    for row in PAPER_TABLE3.values():
        for v in row.values():
            assert f"{v:.4f}" in text
    _, rows = csv_rows
    for r in rows:
        paper = PAPER_TABLE3[PAPER_ROW[r["controller"]]]
        ratio = float(r["iae"]) / paper["iae"]
        assert f"{float(r['iae']):.4f}" in text and f"{ratio:.3f}" in text
    assert "not a comparison" in text  # a 5 s run is flagged against the paper's 100 s


def test_design_json_describes_the_designed_controller_that_flew(study, study_json):
    design = json.loads((study[0] / "design.json").read_text())
    flown = study_json["rc_parameters"]["rc-designed"]
    for s in ("z", "phi", "theta", "psi"):
        d, f = design[s], flown[s]
        assert float(np.ravel(d["R"])[0]) == pytest.approx(f["R"], rel=1e-12)
        for k in ("K1", "K2", "K3", "rho"):
            assert float(d[k]) == pytest.approx(f[k], rel=1e-12), (s, k)
    # The paper's preset flew with the printed gains.
    paper = study_json["rc_parameters"]["rc-paper"]
    assert paper["theta"]["R"] == -1.674 and paper["z"]["rho"] == 7.95455


# ----------------------------------------------------------------------------- claim rules


def _paper_outcomes() -> dict[str, Outcome]:
    """The paper's own Table 3 and energies as run outcomes (both energies = the paper's)."""
    out = {}
    for label in ("pd", "ismc", "rc-paper"):
        p = PAPER_TABLE3[PAPER_ROW[label]]
        m = {c: p[c] for c in TABLE3_METRICS}
        m["energy_inputs"] = m["energy_actions"] = p["energy"]
        out[label] = Outcome("completed", 100.0, m)
    return out


def test_the_papers_own_numbers_satisfy_all_four_claims():
    claims = evaluate_claims(_paper_outcomes())
    assert [c.key for c in claims] == [
        "ismc_lowest_error",
        "ismc_most_energy",
        "rc_error_between[rc-paper]",
        "rc_energy_close_to_pd[rc-paper]",
    ]
    assert all(c.holds for c in claims), [c.line() for c in claims]
    # 9041.6110 / 8905.4839 = 1.0153: within 10 %.
    assert "1.015" in claims[3].evidence


def test_a_diverged_rc_fails_its_claims_and_counts_as_worst():
    runs = _paper_outcomes()
    runs["rc-paper"] = Outcome("diverged", 8.2, {**runs["rc-paper"].metrics, "iae": 1.0})
    claims = {c.key: c for c in evaluate_claims(runs)}
    assert claims["ismc_lowest_error"].holds  # the diverged RC's small IAE over 8 s is no win
    assert claims["rc_error_between[rc-paper]"].holds is False
    assert claims["rc_energy_close_to_pd[rc-paper]"].holds is False
    assert "diverged at t = 8.2 s" in claims["rc_error_between[rc-paper]"].evidence
    assert "Left out: rc-paper diverged" in claims["ismc_most_energy"].evidence


def test_energy_closeness_uses_ten_percent_on_the_applied_inputs():
    runs = _paper_outcomes()
    pd_e = runs["pd"].metrics["energy_inputs"]
    for factor, holds in ((1.099, True), (0.901, True), (1.11, False), (0.85, False)):
        m = {**runs["rc-paper"].metrics, "energy_inputs": factor * pd_e}
        runs["rc-paper"] = Outcome("completed", 100.0, m)
        claim = {c.key: c for c in evaluate_claims(runs)}["rc_energy_close_to_pd[rc-paper]"]
        assert claim.holds is holds, factor


def test_claims_without_the_controllers_they_need_are_not_evaluated():
    claims = evaluate_claims({"pd": _paper_outcomes()["pd"]})
    assert all(c.holds is None and c.verdict == "not evaluated" for c in claims)


# ----------------------------------------------------------------------------- configuration


def test_controller_names_resolve_aliases_and_reject_unknown_ones():
    assert resolve_controllers(None) == DEFAULT_CONTROLLERS
    assert resolve_controllers("rc, pd,rc-paper") == ("rc-paper", "pd")
    with pytest.raises(ConfigError) as exc:
        resolve_controllers("pd,lqr")
    assert exc.value.field == "controllers" and exc.value.value == "lqr"
    with pytest.raises(ConfigError):
        resolve_controllers(" , ")


def test_bad_study_options_are_one_line_errors(tmp_path, capsys):
    assert main(["study", "paper", "--out", str(tmp_path), "--controllers", "lqr"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controllers = 'lqr'" in err[0]
    assert main(["study", "paper", "--out", str(tmp_path), "--duration", "0.0005"]) == 2
    assert "simulation.duration" in capsys.readouterr().err


@pytest.mark.parametrize("reading", RANDOM_READINGS)
def test_the_disturbance_reading_and_seed_are_applied_to_the_paper_scenario(reading):
    sc = study_scenario(duration=2.0, disturbance_reading=reading, seed=7)
    assert random_torque_reading(sc.disturbances) == reading
    assert sc.disturbances.seed == 7 and sc.duration == 2.0 and sc.rotors is None
    # Everything else about the disturbances is kept when re-reading.
    back = with_disturbance_reading(sc, "zoh")
    assert len(back.disturbances.terms) == len(sc.disturbances.terms)
    assert back.disturbances.scale == sc.disturbances.scale


def test_actuator_options():
    with pytest.raises(ConfigError) as exc:
        study_scenario(actuators="magic")
    assert exc.value.field == "actuators"
    try:
        sc = study_scenario(actuators="realistic")
    except ConfigError as err:  # realistic rotors not wired in this tree yet
        assert err.field == "actuators" and "not available" in err.reason
    else:
        assert sc.rotors is not None


# ----------------------------------------------------------------------------- figures


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 30_000), max_points=st.integers(4, 6000), seed=st.integers(0, 2**16))
def test_envelope_decimation_keeps_the_extremes_in_time_order(n, max_points, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-2
    y = np.cumsum(rng.normal(size=n)) + rng.choice([-5.0, 0.0, 5.0], size=n)
    td, yd = envelope_decimate(t, y, max_points)
    assert td.size <= max_points
    assert np.all(np.diff(td) >= 0)
    assert yd.max() == y.max() and yd.min() == y.min()
    # Every drawn point is a sample of the signal.
    idx = np.rint(td / 1e-2).astype(int)
    assert np.array_equal(y[idx], yd)
    assert not math.isnan(float(yd.sum()))


def test_a_rerun_with_fewer_controllers_leaves_no_stale_run_data(tmp_path):
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "rc-paper.parquet").write_bytes(b"from an earlier study")
    (out / "runs" / "mine.parquet").write_bytes(b"the user's own file")
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(
            ["study", "paper", "--out", str(out), "--duration", "1", "--controllers", "pd",
             "--no-progress"]
        )  # fmt: skip
    assert code == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["mine.parquet", "pd.parquet"]


# ----------------------------------------------------------------------- every study variant

VARIANTS = {
    "realistic": (2.0, ["--actuators", "realistic"]),
    # 51 s: rotor 1 is lost at 50 s, so the failure itself is flown and drawn
    "rotor-failure": (51.0, ["--actuators", "rotor-failure"]),
    "per_step": (2.0, ["--disturbance-reading", "per_step"]),
    "band_limited": (2.0, ["--disturbance-reading", "band_limited"]),
    "plugin": (2.0, ["--controllers", "pd,ismc,examples/super_twisting.py:SuperTwisting"]),
}
"""The study's options beside the default (ideal actuators, zoh: the ``study`` fixture)."""


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_study_variant_runs_and_writes_its_figures(tmp_path, variant, monkeypatch):
    # GIVEN a short study with one option off its default
    from pathlib import Path

    monkeypatch.chdir(Path(__file__).resolve().parents[1])  # the plug-in path is the README's
    duration, args = VARIANTS[variant]
    out = tmp_path / "out"
    buf = io.StringIO()
    # WHEN it is run from the command line
    with contextlib.redirect_stdout(buf):
        code = main(
            ["study", "paper", "--out", str(out), "--duration", str(duration), "--no-progress"]
            + args
        )
    # THEN it completes with every figure, one metrics row per controller, and the report
    assert code == 0, buf.getvalue()
    for stem in FIGURES:
        img = mpimg.imread(out / "figures" / f"{stem}.png")
        assert img.shape[0] > 100 and img.std() > 0.01, stem
    with open(out / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    expected = args[1].split(",") if args[0] == "--controllers" else list(DEFAULT_CONTROLLERS)
    assert len(rows) == len(expected)
    settings = json.loads((out / "study.json").read_text())["settings"]
    if args[0] == "--actuators":
        assert settings["actuators"] == args[1]
    if args[0] == "--disturbance-reading":
        assert settings["disturbance_reading"] == args[1]
    assert (out / "report.html").stat().st_size > 1000
