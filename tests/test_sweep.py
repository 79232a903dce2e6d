"""Sweeps: file validation, deterministic expansion and seeds, in-process = Dask cluster,
resumption after an interruption (hook, killed process, lost worker), summaries and the CLI."""

from __future__ import annotations

import logging
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc import simulate
from rotorsmc.cli import main
from rotorsmc.controllers import ISMC, PD, RobustController
from rotorsmc.errors import ConfigError
from rotorsmc.sensing import sensing_preset
from rotorsmc.studies.sweep.expand import base_controllers, build_scenario, expand, run_seed
from rotorsmc.studies.sweep.run import PARTS_DIR, RESULTS_FILE, run_sweep
from rotorsmc.studies.sweep.spec import load_sweep, sweep_from_dict

SMALL = """
name = "small"
base = "paper"
seed = 11
chunk_size = 2
[simulation]
duration = 2.0
[grid]
controller = ["pd", "ismc"]
disturbance_scale = [0.0, 1.0]
replicate = 2
"""
"""2 controllers x 2 scales x 2 seeds = 8 runs of 2 s in 4 chunks."""


def write(tmp_path: Path, body: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(body)
    return path


def sorted_table(path: Path):
    t = pq.read_table(path)
    return t.sort_by("run_id").replace_schema_metadata(None)


def part_snapshot(out: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in (out / PARTS_DIR).iterdir()}


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory) -> Path:
    """The small sweep run in this process, uninterrupted: the numbers to match."""
    tmp = tmp_path_factory.mktemp("reference")
    res = run_sweep(write(tmp, SMALL), tmp / "out", workers=0, progress=False, summaries=False)
    assert res.backend == "in-process" and res.n_executed == 8
    return tmp / "out" / RESULTS_FILE


# ----------------------------------------------------------------------------- the file


def test_expansion_is_deterministic_with_stable_ids(tmp_path):
    # GIVEN the small sweep, WHEN expanded twice and once with an extra scale
    spec = load_sweep(write(tmp_path, SMALL))
    runs = expand(spec)
    wider = expand(load_sweep(write(tmp_path, SMALL.replace("[0.0, 1.0]", "[0.0, 1.0, 2.0]"))))
    # THEN the list is the grid product, ids are unique and repeatable, and adding a value
    # keeps the ids (and so the finished results) of the runs that were already there.
    assert len(runs) == 8 and len({r.run_id for r in runs}) == 8
    assert [r.run_id for r in runs] == [r.run_id for r in expand(spec)]
    assert {r.run_id for r in runs} < {r.run_id for r in wider}
    assert len(wider) == 12


def test_seeds_are_common_random_numbers(tmp_path):
    # The disturbance seed depends on (root seed, replicate) only: every controller and scale
    # meets the same realisation, and different replicates differ.
    spec = load_sweep(write(tmp_path, SMALL))
    runs = expand(spec)
    by_rep: dict[int, set] = {}
    for r in runs:
        ss = run_seed(spec, r)
        by_rep.setdefault(r.replicate, set()).add((ss.entropy, tuple(ss.spawn_key)))
    assert all(len(v) == 1 for v in by_rep.values())
    assert len({next(iter(v)) for v in by_rep.values()}) == 2
    other = sweep_from_dict({**_doc(SMALL), "seed": 12})
    assert run_seed(other, expand(other)[0]).entropy == 12


def _doc(body: str) -> dict:
    import tomllib

    return tomllib.loads(body)


def test_gain_axes_apply_only_to_their_controller(tmp_path):
    body = SMALL.replace(
        "replicate = 2", "replicate = 1\npd.kp_z = [1.5, 3.0]\nismc.rho_angles = [50.0]"
    )
    spec = load_sweep(write(tmp_path, body))
    runs = expand(spec)
    # pd: 2 scales x 2 kp_z; ismc: 2 scales x 1 rho (its kp_z is None, so no duplicates)
    assert sum(r.params["controller"] == "pd" for r in runs) == 4
    assert sum(r.params["controller"] == "ismc" for r in runs) == 2
    ctrls = base_controllers(spec)
    for r in runs:
        c = build_scenario(spec, r, ctrls).controller
        if isinstance(c, ISMC):
            assert r.params["pd.kp_z"] is None
            assert c.rho == {"z": 100.0, "phi": 50.0, "theta": 50.0, "psi": 50.0}
        else:
            assert isinstance(c, PD) and r.params["ismc.rho_angles"] is None
            assert c.gains["z"] == (r.params["pd.kp_z"], 1.0)


def test_build_scenario_applies_every_parameter(tmp_path):
    body = """
base = "paper"
[grid]
controller = ["rc-paper"]
disturbance_scale = [1.5]
disturbance_reading = ["band_limited"]
mass_error = [0.1]
inertia_error = [-0.2]
initial_offset.z = [0.5]
rc.rho_theta = [2.0]
rc.K1_z = [0.05]
"""
    spec = load_sweep(write(tmp_path, body))
    (run,) = expand(spec)
    sc = build_scenario(spec, run, base_controllers(spec))
    base = spec.base
    assert sc.uncertainty.mass == 0.1 and sc.uncertainty.inertia == -0.2
    assert sc.initial_state[4] == base.initial_state[4] + 0.5
    assert sc.initial_state[:4] == base.initial_state[:4]
    assert sc.disturbances.scale == 1.5 and sc.disturbances.label == "paper-band_limited"
    assert len(sc.disturbances.terms) == len(base.disturbances.terms)
    assert isinstance(sc.controller, RobustController)
    assert sc.controller.subsystems["theta"].rho == 2.0
    assert sc.controller.subsystems["z"].K1 == 0.05
    assert sc.controller.subsystems["phi"] == RobustController.paper().subsystems["phi"]


def test_build_scenario_applies_the_sensing_axes(tmp_path):
    body = """
base = "paper"
seed = 5
[grid]
controller = ["ismc", "rc-paper"]
sensing = ["mocap"]
sensing_noise_scale = [3.0]
sensing_latency = [0.01]
sample_period = [0.005]
replicate = 2
"""
    spec = load_sweep(write(tmp_path, body))
    runs = expand(spec)
    controllers = base_controllers(spec)
    scenarios = [build_scenario(spec, r, controllers) for r in runs]
    mocap = sensing_preset("mocap")
    for sc in scenarios:
        assert sc.controller.sample_period == 0.005
        assert sc.sensing.position.noise == tuple(3.0 * v for v in mocap.position.noise)
        assert all(s.latency == 0.01 for s in sc.sensing.sensors)
        assert sc.sensing.position.rate == mocap.position.rate
    # the sensor seed: per replicate, shared by the controllers, not the disturbance seed's
    seeds = {
        (r.params["controller"], r.replicate): sc.sensing.seed
        for r, sc in zip(runs, scenarios, strict=True)
    }
    assert seeds[("ismc", 0)] == seeds[("rc-paper", 0)] != seeds[("ismc", 1)]
    assert seeds[("ismc", 0)] != int(run_seed(spec, runs[0]).generate_state(1)[0])
    explicit = load_sweep(write(tmp_path, body.replace("replicate = 2", "sensing_seed = [7]")))
    (first, *_) = expand(explicit)
    assert build_scenario(explicit, first, base_controllers(explicit)).sensing.seed == 7


@settings(max_examples=15, deadline=None)
@given(
    n_scales=st.integers(1, 4),
    replicate=st.integers(1, 3),
    samples=st.integers(0, 3),
    low=st.floats(-0.5, 0.4),
    width=st.floats(0.01, 0.5),
)
def test_random_samples_lie_in_their_range_and_repeat(n_scales, replicate, samples, low, width):
    doc = {
        "base": "paper",
        "seed": 3,
        "grid": {"disturbance_scale": [0.5 * k for k in range(n_scales)], "replicate": replicate},
        "random": {"samples": samples, "mass_error": [low, low + width]},
    }
    spec = sweep_from_dict(doc)
    runs = expand(spec)
    assert len(runs) == n_scales * replicate * max(samples, 1)
    assert len({r.run_id for r in runs}) == len(runs)
    if samples:
        drawn = {r.sample: r.params["mass_error"] for r in runs}
        assert len(drawn) == samples
        assert all(low <= v <= low + width for v in drawn.values())
        assert {r.sample: r.params["mass_error"] for r in expand(sweep_from_dict(doc))} == drawn


MALFORMED = [
    ("[grid]\nfoo = [1, 2]", "grid.foo", "unknown axis"),
    ("[grid]\ndisturbance_scale = []", "grid.disturbance_scale", "must not be empty"),
    ('[grid]\ndisturbance_scale = ["big"]', "grid.disturbance_scale[0]", "finite number"),
    ("[grid]\ndisturbance_scale = 1.0", "grid.disturbance_scale", "list"),
    ("[grid]\ndisturbance_scale = [-1.0]", "grid.disturbance_scale[0]", ">= 0"),
    ('[grid]\ncontroller = ["pd", "lqr"]', "grid.controller[1]", "unknown controller"),
    ("[grid]\nreplicate = 0", "grid.replicate", ">= 1"),
    ("[grid]\nmass_error = [0.1, 0.1]", "grid.mass_error[1]", "distinct"),
    ("[grid]\npd.kq_z = [1.0]", "grid.pd.kq_z", "unknown axis"),
    ("[grid]\ninitial_offset.w = [1.0]", "grid.initial_offset.w", "unknown axis"),
    ("[random]\nsamples = 4\nmass_error = [0.2, -0.2]", "random.mass_error", "low < high"),
    ("[random]\nsamples = 4\nmass_error = [0.2]", "random.mass_error", "range"),
    ("[random]\nsamples = 4\ninertia_error = [-1.5, 0.0]", "random.inertia_error[0]", "> -1"),
    ('[random]\nsamples = 4\ncontroller = ["pd"]', "random.controller", "[grid]"),
    ("[random]\nsamples = 2.5\nmass_error = [0.0, 0.1]", "random.samples", "integer"),
    ("chunk_size = 0", "chunk_size", ">= 1"),
    ('seed = "x"', "seed", "integer"),
    ("speed = 3", "speed", "unknown key"),
    ("[simulation]\nlog_every = 3", "simulation.log_every", "unknown key"),
    ("[simulation]\nduration = -1.0", "simulation.duration", "> 0"),
    ('[summary]\nmetrics = ["iae", "nope"]', "summary.metrics[1]", "unknown metric"),
    ("[grid\n", "sweep", "not valid TOML"),
    ('[grid]\nsensing = ["lab"]', "grid.sensing[0]", "must be one of"),
    ("[grid]\nsensing_latency = [-0.01]", "grid.sensing_latency[0]", ">= 0"),
    ("[grid]\nsensing_noise_scale = [-1.0]", "grid.sensing_noise_scale[0]", ">= 0"),
    ("[grid]\nsample_period = [0.0025]", "grid.sample_period[0]", "whole number"),
    ("[random]\nsamples = 2\nsample_period = [0.0, 0.01]", "random.sample_period", "[grid]"),
    ("[grid]\nsensing_seed = [-1]", "grid.sensing_seed[0]", ">= 0"),
]


@pytest.mark.parametrize(("body", "field", "reason"), MALFORMED)
def test_malformed_sweep_file_gives_one_clear_line(tmp_path, capsys, body, field, reason):
    path = write(tmp_path, f'base = "paper"\n{body}\n')
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"rotorsmc: error: {field} = ") and reason in err
    assert not (tmp_path / "out").exists()


def test_missing_base_and_missing_file(tmp_path, capsys):
    assert main(["sweep", str(write(tmp_path, 'base = "nope.toml"')), "--out", str(tmp_path)]) == 2
    assert "rotorsmc: error: base = 'nope.toml': cannot be read" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "cannot be read" in capsys.readouterr().err


def test_relative_base_is_read_from_the_sweep_folder(tmp_path):
    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"
    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "base.toml").write_text(scenario.read_text())
    (tmp_path / "sw").mkdir()
    spec = load_sweep(write(tmp_path / "sw", 'base = "../sc/base.toml"\n'))
    assert spec.base == load_sweep(write(tmp_path, 'base = "paper"\n')).base


# ----------------------------------------------------------------------------- execution


def test_row_equals_the_same_run_done_alone(tmp_path, small_reference):
    spec = load_sweep(write(tmp_path, SMALL))
    table = pq.read_table(small_reference)
    rows = {r["run_id"]: r for r in table.to_pylist()}
    assert len(rows) == 8
    ctrls = base_controllers(spec)
    run = expand(spec)[-1]
    alone = simulate(build_scenario(spec, run, ctrls), seed=run_seed(spec, run), log_every=0)
    row = rows[run.run_id]
    assert row["status"] == alone.status and row["t_end"] == alone.t_end
    for k, v in alone.metrics.items():
        assert row[k] == v or (math.isnan(v) and math.isnan(row[k])), k


def test_local_dask_cluster_gives_exactly_the_in_process_numbers(tmp_path, small_reference):
    # WHEN the same sweep runs on a real local Dask cluster of two worker processes
    res = run_sweep(
        write(tmp_path, SMALL), tmp_path / "dask", workers=2, progress=False, summaries=False
    )
    assert res.backend.startswith("local Dask cluster, 2 worker")
    assert res.n_executed == 8 and res.n_skipped == 0
    # THEN every column of every row equals the in-process run, bit for bit
    assert sorted_table(tmp_path / "dask" / RESULTS_FILE).equals(sorted_table(small_reference))


def test_interrupted_sweep_resumes_without_redoing_finished_runs(tmp_path, small_reference):
    path = write(tmp_path, SMALL)
    out = tmp_path / "out"

    def stop_after_two_chunks(done: int, total: int) -> None:
        if done >= 4:
            raise KeyboardInterrupt

    # GIVEN a sweep stopped after two of its four chunks
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, out, workers=0, progress=False, on_chunk=stop_after_two_chunks)
    before = part_snapshot(out)
    assert len(before) == 2
    assert pq.read_table(out / RESULTS_FILE).num_rows == 4  # what finished stays readable
    # WHEN it is run again on the same folder
    res = run_sweep(path, out, workers=0, progress=False, summaries=False)
    # THEN only the four missing runs ran, the finished parts are untouched, every run is there
    # exactly once, and the numbers equal an uninterrupted sweep
    assert (res.n_skipped, res.n_executed) == (4, 4)
    after = part_snapshot(out)
    assert {k: after[k] for k in before} == before and len(after) == 4
    ids = pq.read_table(out / RESULTS_FILE).column("run_id").to_pylist()
    assert sorted(ids) == sorted({r.run_id for r in expand(load_sweep(path))})
    assert sorted_table(out / RESULTS_FILE).equals(sorted_table(small_reference))
    # AND a third call has nothing left to do
    again = run_sweep(path, out, workers=0, progress=False, summaries=False)
    assert (again.n_skipped, again.n_executed) == (8, 0)
    assert part_snapshot(out) == after


def test_keep_complete_returns_a_finished_sweep_as_it_is(tmp_path, small_reference):
    """GIVEN a sweep whose every run is done and whose session completed WHEN it is run again
    with keep_complete THEN nothing is rewritten (no session added, the figures not redrawn)
    and the results are those files; a sweep of fewer of those runs rewrites them as usual."""
    path = write(tmp_path, SMALL)
    out = tmp_path / "out"
    run_sweep(path, out, workers=0, progress=False)
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    res = run_sweep(path, out, workers=0, progress=False, keep_complete=True)
    assert (res.n_skipped, res.n_executed) == (8, 0)
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()} == stamps
    assert {f.name for f in res.files} == set(stamps)
    assert (
        res.table.replace_schema_metadata(None)
        .sort_by("run_id")
        .equals(sorted_table(small_reference))
    )
    fewer = write(tmp_path, SMALL.replace("replicate = 2", "replicate = 1"), "fewer.toml")
    res = run_sweep(fewer, out, workers=0, progress=False, keep_complete=True)
    assert (res.n_skipped, res.n_executed, res.table.num_rows) == (4, 0, 4)
    assert pq.read_table(out / RESULTS_FILE).num_rows == 4


def test_killed_process_resumes_without_redoing_finished_runs(tmp_path):
    # A sweep of 30 chunks run by the CLI in another process, killed (SIGKILL: no clean-up at
    # all) once a few parts exist, then run again.
    body = (
        SMALL.replace("duration = 2.0", "duration = 10.0")
        .replace("chunk_size = 2", "chunk_size = 4")
        .replace("replicate = 2", "replicate = 30")
    )
    path = write(tmp_path, body)
    out = tmp_path / "out"
    total = len(expand(load_sweep(path)))
    assert total == 120
    cmd = [
        sys.executable,
        "-m",
        "rotorsmc",
        "sweep",
        str(path),
        "--out",
        str(out),
        "--workers",
        "0",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / PARTS_DIR).glob("part-*.parquet"))) >= 3:
                break
            time.sleep(0.002)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    before = part_snapshot(out)
    n_done = sum(pq.read_table(out / PARTS_DIR / p).num_rows for p in before)
    assert 0 < n_done < total
    res = run_sweep(path, out, workers=0, progress=False, summaries=False)
    assert (res.n_skipped, res.n_executed) == (n_done, total - n_done)
    after = part_snapshot(out)
    assert {k: after[k] for k in before} == before
    ids = pq.read_table(out / RESULTS_FILE).column("run_id").to_pylist()
    assert len(ids) == total == len(set(ids))


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = distributed.Client(cluster, timeout="30s")
    yield cluster, client
    client.close()
    cluster.close(timeout=30)


def test_lost_worker_is_handled_by_dask_on_an_existing_scheduler(tmp_path, dask_cluster):
    cluster, client = dask_cluster
    killed: list[int] = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed:
            return
        busy = [w for w, tasks in client.processing().items() if tasks]
        if busy:
            pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    # Longer runs than SMALL's, so that chunks are still running when the first one is back
    longer = SMALL.replace("duration = 2.0", "duration = 60.0").replace(
        "replicate = 2", "replicate = 4"
    )
    path = write(tmp_path, longer)
    reference = run_sweep(path, tmp_path / "ref", workers=0, progress=False, summaries=False)
    # WHEN a worker holding chunks is killed after the first chunk of a sweep sent to the
    # cluster's scheduler
    res = run_sweep(
        path,
        tmp_path / "out",
        scheduler=cluster.scheduler_address,
        progress=False,
        on_chunk=kill_a_busy_worker,
        summaries=False,
    )
    # THEN Dask reschedules its chunks and the sweep ends with every run once, as in-process
    assert killed, "no worker was busy when the first chunk came back"
    assert res.backend.startswith("Dask scheduler") and res.n_executed == 16
    assert reference.n_executed == 16
    assert sorted_table(tmp_path / "out" / RESULTS_FILE).equals(
        sorted_table(tmp_path / "ref" / RESULTS_FILE)
    )


def test_unreachable_scheduler_is_one_clear_line(tmp_path, capsys):
    dask = pytest.importorskip("dask")
    path = write(tmp_path, SMALL)
    args = ["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main([*args, "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("rotorsmc: error: --scheduler = 'tcp://127.0.0.1:9'")
    assert err.count("\n") == 1


def test_workers_and_scheduler_are_exclusive(tmp_path):
    with pytest.raises(ConfigError, match="--workers"):
        run_sweep(write(tmp_path, SMALL), tmp_path / "o", workers=2, scheduler="tcp://x:1")


def test_folder_of_another_sweep_is_refused(tmp_path, small_reference):
    out = small_reference.parent
    other = write(tmp_path, SMALL.replace("seed = 11", "seed = 12"))
    with pytest.raises(ConfigError, match="another sweep"):
        run_sweep(other, out, workers=0, progress=False)


# ----------------------------------------------------------------------------- outputs


def test_diverged_runs_are_rows_and_summaries_report_them(tmp_path, capsys):
    # θ0 pushed past π/2 makes the runs diverge at once; they must stay as rows.
    body = """
name = "div"
base = "paper"
seed = 1
[simulation]
duration = 1.0
[grid]
controller = ["pd", "ismc"]
initial_offset.theta = [0.0, 1.6]
mass_error = [0.0, 0.1]
"""
    path = write(tmp_path, body)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "div: 8 runs" in printed and "diverged    2/4" in printed
    table = pq.read_table(out / RESULTS_FILE)
    assert table.num_rows == 8
    rows = table.to_pylist()
    for r in rows:
        assert (r["status"] == "diverged") == (r["initial_offset.theta"] == 1.6)
        assert r["seed"].startswith("SeedSequence(entropy=1, spawn_key=(0, 0, 0))")
        assert r["t_end"] < 1.0 if r["status"] == "diverged" else r["t_end"] == 1.0
    summary = (out / "summary.md").read_text()
    assert "| pd | 4 | 2 (50 %) |" in summary
    assert "## By `initial_offset.theta`" in summary and "## By `mass_error`" in summary
    assert "| ismc | 1.6 | 2 | 2 (100 %) | — | — | — | — |" in summary
    # The ranking puts the divergence rate first (here equal: 50 % each), then the median.
    assert "## Ranking" in summary and "| iae [m s] | " in summary
    ranking = next(ln for ln in summary.splitlines() if ln.startswith("| iae [m s] | "))
    assert ranking.count("(50 %, ") == 2
    for name in ("boxplots.png", "vs_initial_offset_theta.png", "vs_mass_error.png"):
        assert (out / name).stat().st_size > 1000
    log = (out / "sweep.json").read_text()
    assert '"runs_executed": 8' in log and '"completed": true' in log


def test_shipped_sweeps_are_valid():
    root = Path(__file__).resolve().parents[1] / "sweeps"
    pert = load_sweep(root / "perturbation.toml")
    assert len(expand(pert)) == 4 * 5 * 20
    assert [a.values for a in pert.grid if a.name == "disturbance_scale"] == [
        (0.0, 0.5, 1.0, 1.5, 2.0)
    ]
    unc = load_sweep(root / "uncertainty.toml")
    errs = {a.name: a.values for a in unc.grid}
    assert max(map(abs, errs["mass_error"])) == 0.2 == max(map(abs, errs["inertia_error"]))
    assert np.isclose(pert.base.duration, 100.0) and unc.base.step == 0.001


# ------------------------------------------------------------------ resume keys cover inputs

TABULATED_BASE_TERM = (
    "\n[[disturbances.terms]]\ntype = 'tabulated'\nchannel = 'accel_x'\nfile = 'wind.csv'\n"
    "column = 'v'\n"
)


def _tabulated_sweep(tmp_path: Path) -> Path:
    from rotorsmc.scenario import paper_scenario_path

    (tmp_path / "wind.csv").write_text("t,v\n0,0.0\n1,0.5\n2,0.0\n")
    text = paper_scenario_path().read_text().replace("duration = 100.0", "duration = 2.0")
    (tmp_path / "base.toml").write_text(text + TABULATED_BASE_TERM)
    return write(
        tmp_path,
        'name = "tab"\nbase = "base.toml"\nchunk_size = 2\n[grid]\ncontroller = ["pd", "ismc"]\n',
    )


def test_a_rerun_after_the_base_scenarios_table_changed_is_refused(tmp_path, capsys):
    # GIVEN a finished sweep whose base scenario reads a CSV wind
    sweep = _tabulated_sweep(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "0"]) == 0
    before = (out / RESULTS_FILE).read_bytes()
    parts = part_snapshot(out)
    capsys.readouterr()
    # WHEN the CSV is edited (same header, other numbers) and the sweep is run again
    (tmp_path / "wind.csv").write_text("t,v\n0,0.0\n1,3.0\n2,0.0\n")
    code = main(["sweep", str(sweep), "--out", str(out), "--workers", "0"])
    # THEN it is refused in one line, and nothing already there is lost or changed
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "holds results of another sweep" in err
    assert (out / RESULTS_FILE).read_bytes() == before and part_snapshot(out) == parts


PLUGIN_WITH_HELPER = """
from dataclasses import dataclass
from rotorsmc import SubsystemController
from {helper} import GAIN


def _law(t, error, state, params, subsystem, state_rate, diagnostics):
    return -GAIN * error[0] - 2.0 * error[1]


@dataclass(frozen=True)
class HelperPD(SubsystemController):
    law = _law
"""


def _plugin_folder(tmp_path: Path, stem: str) -> Path:
    (tmp_path / f"{stem}_gains.py").write_text("GAIN = 1.0\n")
    (tmp_path / f"{stem}.py").write_text(PLUGIN_WITH_HELPER.format(helper=f"{stem}_gains"))
    return tmp_path / f"{stem}.py"


def test_the_sweep_key_covers_a_base_plugin_and_the_files_it_imports(tmp_path):
    # GIVEN a base scenario flying a plug-in whose law reads a constant from a file beside it
    from rotorsmc.scenario import paper_scenario_path

    plugin = _plugin_folder(tmp_path, "base_helper_pd")
    text = paper_scenario_path().read_text().replace("duration = 100.0", "duration = 2.0")
    text = text.replace(
        '[controller]\nkind = "pd"',
        f'[controller]\nkind = "plugin"\npath = "{plugin.name}"\nname = "HelperPD"',
    )
    (tmp_path / "base.toml").write_text(text)
    sweep = write(tmp_path, 'name = "p"\nbase = "base.toml"\n[grid]\ndisturbance_scale = [1.0]\n')
    first = load_sweep(sweep).fingerprint
    assert load_sweep(sweep).fingerprint == first  # the key is stable
    # WHEN only the imported helper changes, THEN the sweep's key does
    (tmp_path / "base_helper_pd_gains.py").write_text("GAIN = 2.0\n")
    assert load_sweep(sweep).fingerprint != first


def test_an_edited_plugin_on_the_controller_axis_gets_new_run_ids(tmp_path):
    # GIVEN a sweep whose controller axis names a plug-in file (which imports a helper)
    plugin = _plugin_folder(tmp_path, "axis_helper_pd")
    sweep = write(
        tmp_path,
        f'name = "a"\nbase = "paper"\n[grid]\ncontroller = ["pd", "{plugin.name}:HelperPD"]\n',
    )
    spec = load_sweep(sweep)
    ids = {r.params["controller"]: r.run_id for r in expand(spec)}
    # WHEN the helper the plug-in imports is edited
    (tmp_path / "axis_helper_pd_gains.py").write_text("GAIN = 3.0\n")
    spec2 = load_sweep(sweep)
    ids2 = {r.params["controller"]: r.run_id for r in expand(spec2)}
    # THEN the plug-in's runs are new runs (done again), the built-in ones are resumed
    assert spec2.fingerprint == spec.fingerprint
    assert ids2["pd"] == ids["pd"] and ids2["HelperPD"] != ids["HelperPD"]


def test_a_rerun_with_other_rotorsmc_code_is_refused(tmp_path, capsys, monkeypatch):
    """GIVEN a finished sweep WHEN rotorsmc's code differs (its source stamp) THEN the folder is
    refused in one line, never resumed with runs of two versions, and nothing is lost."""
    from rotorsmc import inputs

    sweep = _tabulated_sweep(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "0"]) == 0
    before = (out / RESULTS_FILE).read_bytes()
    parts = part_snapshot(out)
    capsys.readouterr()
    monkeypatch.setattr(inputs, "code_stamp", lambda: "another version of rotorsmc")
    code = main(["sweep", str(sweep), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "rotorsmc's code" in err
    assert (out / RESULTS_FILE).read_bytes() == before and part_snapshot(out) == parts


def test_a_sweep_goes_on_past_a_compiled_law_that_raises(tmp_path):
    """GIVEN a sweep whose controller axis holds a compiled plug-in that raises at 0.5 s THEN
    the sweep completes: its runs are failed rows with their time and message, PD's are
    done."""
    import pyarrow.parquet as pq

    plugin = Path(__file__).parent / "plugins" / "failing_laws.py"
    sweep = write(
        tmp_path,
        f'name = "f"\nbase = "paper"\nchunk_size = 2\n[simulation]\nduration = 1.0\n'
        f'[grid]\ncontroller = ["pd", "{plugin}:CompiledRunsOut"]\nreplicate = 2\n',
    )
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "0"]) == 0
    rows = pq.read_table(out / RESULTS_FILE).to_pylist()
    by = {}
    for r in rows:
        by.setdefault(r["controller"], []).append(r)
    assert [r["status"] for r in by["pd"]] == ["completed"] * 2
    assert [r["status"] for r in by["CompiledRunsOut"]] == ["failed"] * 2
    assert all(r["t_end"] == pytest.approx(0.499) for r in by["CompiledRunsOut"])
    assert all("gain table ran out" in r["message"] for r in by["CompiledRunsOut"])


def test_the_summary_checks_the_papers_claims_at_each_axis_value(tmp_path, small_reference):
    """GIVEN the small sweep's results THEN summary.md checks the paper's claims per
    disturbance scale on each controller's medians, as evaluate_claims does on them."""
    from rotorsmc.studies.paper.claims import Outcome, evaluate_claims
    from rotorsmc.studies.sweep.summary import CLAIM_METRICS, write_summary

    spec = load_sweep(write(tmp_path, SMALL))
    table = pq.read_table(small_reference)
    path = write_summary(spec, table, tmp_path / "summary.md")
    text = path.read_text()
    assert "## The paper's claims by `disturbance_scale`" in text
    cols = table.to_pydict()
    for scale in (0.0, 1.0):
        outcomes = {}
        for c in ("pd", "ismc"):
            rows = [
                i for i, (cc, s, st) in enumerate(
                    zip(cols["controller"], cols["disturbance_scale"], cols["status"], strict=True)
                )
                if cc == c and s == scale and st == "completed"
            ]  # fmt: skip
            metrics = {m: float(np.median([cols[m][i] for i in rows])) for m in CLAIM_METRICS}
            outcomes[c] = Outcome("completed", 2.0, metrics)
        for claim in evaluate_claims(outcomes):
            line = next(ln for ln in text.splitlines() if ln.startswith(f"| {claim.statement} |"))
            cells = [x.strip() for x in line.strip("|").split("|")][1:]
            assert cells[[0.0, 1.0].index(scale)] == claim.verdict, claim.statement
