"""Atomic outputs: every command builds its folder beside DIR and swaps it into place.

An interrupted (SIGINT, SIGTERM, SIGHUP), killed (SIGKILL) or failed ``simulate``, ``design``,
``study`` or ``sweep`` over a complete result leaves that result byte for byte as it was; an
interrupted ``simulate`` is itself a result (the run so far, marked interrupted), written
beside a complete earlier one (``DIR.partial``) or into DIR when there is none; a sweep
interrupted over a complete result still resumes. The subprocess tests start the real
command, wait until it is midway (its temporary folder, or a file in it, exists) and signal it.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from rotorsmc import io as rotorsmc_io
from rotorsmc.cli import main
from rotorsmc.io import (
    _sigint_deferred,
    atomic_directory,
    atomic_write_bytes,
    read_timeseries,
    remove_stale_temporaries,
)
from rotorsmc.plots import PAPER_FIGURES
from rotorsmc.scenario import paper_scenario_path
from rotorsmc.studies.sweep import run as sweep_run
from rotorsmc.studies.sweep.run import PARTS_DIR, RESULTS_FILE, run_sweep

PAPER = paper_scenario_path()


def snapshot(folder: Path) -> dict[str, tuple[bytes, int, int] | None]:
    """Every entry under ``folder``: (content, mtime_ns, mode) of a file, None of a folder."""
    snap: dict[str, tuple[bytes, int, int] | None] = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        rel = p.relative_to(folder).as_posix()
        snap[rel] = None if p.is_dir() else (p.read_bytes(), st.st_mtime_ns, st.st_mode)
    return snap


def siblings(out: Path) -> list[str]:
    """Temporary folders (``.NAME.tmp-*``, ``.NAME.old-*``) beside ``out``."""
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


def quiet_main(args: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()):
        return main(args)


# ----------------------------------------------------------------------------- the mechanism


def test_success_replaces_out_keeps_the_users_files_and_drops_stale_owned_ones(tmp_path):
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "sub").mkdir()
    (out / "metrics.csv").write_text("old")
    (out / "quicklook.png").write_text("old, not written this time")
    (out / "runs" / "pd.parquet").write_text("old")
    (out / "runs" / "ismc.parquet").write_text("old, not written this time")
    (out / "runs" / "mine.parquet").write_text("the user's")
    (out / "notes.txt").write_text("the user's")
    (out / "sub" / "deep.txt").write_text("the user's")
    os.chmod(out, 0o750)
    owned = ("metrics.csv", "quicklook.png", "runs/pd.parquet", "runs/ismc.parquet")
    with atomic_directory(out, owned=owned) as work:
        assert work.parent == out.parent and work.name.startswith(".out.tmp-")
        assert list(work.iterdir()) == []
        (work / "runs").mkdir()
        (work / "metrics.csv").write_text("new")
        (work / "runs" / "pd.parquet").write_text("new")
        assert (out / "metrics.csv").read_text() == "old"  # nothing moves before the end
    assert {k: v[0] for k, v in snapshot(out).items() if v} == {
        "metrics.csv": b"new",
        "notes.txt": b"the user's",
        "runs/mine.parquet": b"the user's",
        "runs/pd.parquet": b"new",
        "sub/deep.txt": b"the user's",
    }
    assert stat.S_IMODE(out.stat().st_mode) == 0o750
    assert siblings(out) == []


@pytest.fixture
def out_is_a_mount_point(tmp_path, monkeypatch):
    """``tmp_path/out`` behaves as a mount point (a Docker volume, an NFS export): it cannot
    be renamed (EBUSY), and nothing can be renamed onto it."""
    import errno

    out = tmp_path / "out"
    real_rename, real_ismount = os.rename, os.path.ismount

    def rename(src, dst, *args, **kwargs):
        if os.path.abspath(src) == str(out) or os.path.abspath(dst) == str(out):
            raise OSError(errno.EBUSY, "Device or resource busy", str(src))
        return real_rename(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "rename", rename)
    monkeypatch.setattr(os.path, "ismount", lambda p: str(p) == str(out) or real_ismount(p))
    return out


def test_an_out_on_a_mount_point_is_replaced_by_swapping_its_contents(out_is_a_mount_point):
    # GIVEN --out a mount point holding an earlier result, the user's files, and a temporary
    # folder a killed command left inside it
    out = out_is_a_mount_point
    (out / "runs").mkdir(parents=True)
    (out / "metrics.csv").write_text("old")
    (out / "quicklook.png").write_text("old, not written this time")
    (out / "runs" / "mine.parquet").write_text("the user's")
    (out / "notes.txt").write_text("the user's")
    (out / ".out.tmp-deadbeef").mkdir()
    owned = ("metrics.csv", "quicklook.png", "runs/pd.parquet")
    # WHEN a command writes it
    with atomic_directory(out, owned=owned) as work:
        assert work.parent == out  # built inside the mount, not beside it
        (work / "runs").mkdir()
        (work / "metrics.csv").write_text("new")
        (work / "runs" / "pd.parquet").write_text("new")
        assert (out / "metrics.csv").read_text() == "old"
    # THEN out holds the new result and the user's files, and no temporary anywhere
    assert {k: v[0] for k, v in snapshot(out).items() if v} == {
        "metrics.csv": b"new",
        "notes.txt": b"the user's",
        "runs/mine.parquet": b"the user's",
        "runs/pd.parquet": b"new",
    }
    assert sorted(p.name for p in out.iterdir()) == ["metrics.csv", "notes.txt", "runs"]
    assert siblings(out) == []
    # AND a command that fails there leaves it as it was
    before = snapshot(out)
    with pytest.raises(RuntimeError), atomic_directory(out, owned=owned) as work:
        (work / "metrics.csv").write_text("newer")
        raise RuntimeError("fails")
    assert snapshot(out) == before


def test_simulate_into_a_mount_point_writes_its_files(out_is_a_mount_point):
    out = out_is_a_mount_point
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    args = ["simulate", str(PAPER), "--out", str(out), "--duration", "1"]
    assert quiet_main(args) == 0
    assert quiet_main(args) == 0  # and again, over its own result
    names = sorted(p.name for p in out.iterdir())
    assert names == ["metrics.json", "notes.txt", "quicklook.png", "timeseries.parquet"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_error_leaves_out_as_it_was_and_no_temporary_folder(tmp_path, error):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.csv").write_text("old")
    (out / "notes.txt").write_text("the user's")
    before = snapshot(out)
    with pytest.raises(error), atomic_directory(out, owned=("metrics.csv",)) as work:
        (work / "metrics.csv").write_text("new")
        raise error
    assert snapshot(out) == before and siblings(out) == []
    # a fresh folder is not made at all
    with pytest.raises(error), atomic_directory(tmp_path / "fresh") as work:
        (work / "a").write_text("x")
        raise error
    assert not (tmp_path / "fresh").exists() and siblings(tmp_path / "fresh") == []


def test_an_os_error_inside_names_the_final_path(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(OSError) as info, atomic_directory(out) as work:
        (work / "missing" / "f.txt").read_text()
    assert info.value.filename == str(out / "missing" / "f.txt")


def test_a_symlinked_out_has_its_target_replaced(tmp_path):
    target = tmp_path / "target"
    target.mkdir()
    (target / "a.txt").write_text("old")
    link = tmp_path / "link"
    link.symlink_to(target)
    with atomic_directory(link, owned=("a.txt",)) as work:
        (work / "a.txt").write_text("new")
    assert link.is_symlink() and (target / "a.txt").read_text() == "new"
    assert siblings(target) == []


def test_ctrl_c_during_the_commit_is_held_back_then_raised():
    reached = []
    with pytest.raises(KeyboardInterrupt), _sigint_deferred():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        reached.append(True)  # the signal waited for the end of the block
    assert reached


def test_ctrl_c_right_after_the_temporary_file_appears_leaves_nothing(tmp_path, monkeypatch):
    # The window that stranded an empty ``.part-*.tmp`` in a sweep's parts on CI: the
    # temporary exists but its writer has not started.
    real_open = open

    def open_then_interrupt(path, mode="r", *args, **kwargs):
        real_open(path, mode, *args, **kwargs).close()
        raise KeyboardInterrupt

    monkeypatch.setattr(rotorsmc_io, "open", open_then_interrupt, raising=False)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(tmp_path / "part-1.parquet", b"data")
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_right_after_the_temporary_folder_appears_leaves_nothing(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old")
    real_mkdir = os.mkdir

    def mkdir_then_interrupt(path, *args, **kwargs):
        real_mkdir(path, *args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(rotorsmc_io.os, "mkdir", mkdir_then_interrupt)
    with pytest.raises(KeyboardInterrupt), atomic_directory(out) as work:
        (work / "a.txt").write_text("new")  # never reached
    monkeypatch.undo()
    assert siblings(out) == [] and (out / "a.txt").read_text() == "old"


def test_stale_temporaries_are_removed_and_live_ones_kept(tmp_path):
    stale, live = tmp_path / ".part-a.parquet.0011.tmp", tmp_path / ".part-b.parquet.0022.tmp"
    finished = tmp_path / "part-c.parquet"
    for f in (stale, live, finished):
        f.write_bytes(b"")
    old = time.time() - 3600
    os.utime(stale, (old, old))
    os.utime(finished, (old, old))
    assert remove_stale_temporaries(tmp_path) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, finished.name])


@pytest.mark.parametrize("command", ["simulate", "design", "study", "sweep"])
def test_an_out_that_is_a_file_is_one_line_naming_out(tmp_path, capsys, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    sweep = tmp_path / "small.toml"
    sweep.write_text(SMALL.format(replicate=1))
    first = {"simulate": [str(PAPER)], "design": [], "study": ["paper"], "sweep": [str(sweep)]}
    first = first[command]
    assert main([command, *first, "--out", str(blocker)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"rotorsmc: error: --out = '{blocker}'")
    assert blocker.read_text() == "not a folder" and siblings(blocker) == []


# ----------------------------------------------------------------------------- the commands


TRACEBACKS_ON_SIGUSR1 = """
import faulthandler, signal
faulthandler.register(signal.SIGUSR1, all_threads=True)
"""
"""Every thread's traceback to stderr on SIGUSR1: what a command that does not exit was doing
(:func:`_finish` asks for it before it gives up)."""

HOLD_AT_FIRST_FIGURE = (
    TRACEBACKS_ON_SIGUSR1
    + """
import pathlib, runpy, sys, time
from rotorsmc.plots import PAPER_FIGURES

def held(results, path):
    # the study's new design.json is written and its figures are next: say so, then wait
    # for the test's signal (a signal raises out of the sleep)
    (pathlib.Path(path).parent.parent / "held").write_text("held")
    time.sleep(300)

PAPER_FIGURES["fig2"] = held
sys.argv = ["rotorsmc", *sys.argv[1:]]
runpy.run_module("rotorsmc", run_name="__main__")
"""
)
"""A study that stops at its first figure until it is signalled, so that a test's signal
lands at that point every time, however fast or loaded the machine."""

RUN_THE_CLI = (
    TRACEBACKS_ON_SIGUSR1
    + """
import runpy, sys
sys.argv = ["rotorsmc", *sys.argv[1:]]
runpy.run_module("rotorsmc", run_name="__main__")
"""
)
"""``python -m rotorsmc``, with the tracebacks on SIGUSR1."""


def _start(args: list[str], cwd: Path, hold: bool = False) -> subprocess.Popen:
    env = dict(os.environ, MPLBACKEND="Agg")
    entry = ["-c", HOLD_AT_FIRST_FIGURE if hold else RUN_THE_CLI]
    return subprocess.Popen(
        [sys.executable, *entry, *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _signal_when(
    proc: subprocess.Popen, out: Path, pattern: str, sig: int, min_size: int = 1
) -> float:
    """Send ``sig`` once ``out.parent.glob(pattern)`` has a match of ``min_size`` bytes or
    more; seconds waited."""
    t0 = time.perf_counter()
    deadline = time.monotonic() + 240.0
    while proc.poll() is None and time.monotonic() < deadline:
        if any(p.stat().st_size >= min_size for p in out.parent.glob(pattern) if p.exists()):
            proc.send_signal(sig)
            return time.perf_counter() - t0
        time.sleep(0.005)
    stdout, stderr = proc.communicate(timeout=30) if proc.poll() is not None else ("", "")
    proc.kill()
    pytest.fail(f"never saw {pattern} (exit {proc.returncode}): {stdout}{stderr}")


def _finish(proc: subprocess.Popen, sig: int) -> tuple[str, str, float]:
    t0 = time.perf_counter()
    try:
        stdout, stderr = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        # Say where it is stuck: its threads' tracebacks, then its output so far
        proc.send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        proc.kill()
        stdout, stderr = proc.communicate(timeout=30)
        pytest.fail(f"no exit 120 s after {signal.Signals(sig).name}:\n{stdout}\n{stderr}")
    waited = time.perf_counter() - t0
    expected = -signal.SIGKILL if sig == signal.SIGKILL else 128 + sig
    assert proc.returncode == expected, stdout + stderr
    if sig != signal.SIGKILL:
        assert "Traceback" not in stderr, stderr
    return stdout, stderr, waited


def _report(label: str, midway: float, end: float) -> None:
    print(f"\n{label}: signalled {midway:.1f} s after start, exited {end:.2f} s later")


@pytest.fixture(scope="module")
def complete_study(tmp_path_factory) -> Path:
    """A complete study result (short, another seed than the reruns) with a file of the
    user's, to be copied for each test."""
    out = tmp_path_factory.mktemp("study") / "base"
    args = ["study", "paper", "--out", str(out), "--duration", "2", "--seed", "5"]
    assert quiet_main([*args, "--no-progress"]) == 0
    (out / "notes.txt").write_text("the user's")
    return out


STOPS = [signal.SIGINT, signal.SIGTERM, signal.SIGHUP]
"""The signals a command stops on cleanly (exit 128 + the signal, no temporaries left)."""


@pytest.mark.parametrize("sig", [*STOPS, signal.SIGKILL], ids=lambda s: signal.Signals(s).name)
def test_a_signal_during_a_study_rerun_leaves_the_previous_result_byte_identical(
    tmp_path, complete_study, sig
):
    out = tmp_path / "out"
    shutil.copytree(complete_study, out)
    before = snapshot(out)
    proc = _start(
        ["study", "paper", "--out", str(out), "--duration", "2", "--no-progress"],
        tmp_path,
        hold=True,
    )
    # midway: the runs are done, the new design.json is written and the figures are next, the
    # point where a rerun used to leave a folder of two studies (held there until signalled:
    # racing a running study let it finish first on a fast or a loaded machine)
    midway = _signal_when(proc, out, ".out.tmp-*/held", sig)
    assert list(out.parent.glob(".out.tmp-*/design.json"))
    _, stderr, end = _finish(proc, sig)
    _report(f"study {signal.Signals(sig).name}", midway, end)
    assert snapshot(out) == before
    if sig != signal.SIGKILL:
        name = "" if sig == signal.SIGINT else f" by {signal.Signals(sig).name}"
        assert stderr.strip().endswith(f"rotorsmc: interrupted{name}")
        assert siblings(out) == []
    else:  # no clean-up at all: the unfinished new folder stays beside it
        assert [s.startswith(".out.tmp-") for s in siblings(out)] == [True]
        assert not (out.parent / siblings(out)[0] / "report.html").exists()


def test_a_failing_study_rerun_leaves_the_previous_result(tmp_path, complete_study, monkeypatch):
    out = tmp_path / "out"
    shutil.copytree(complete_study, out)
    before = snapshot(out)

    def broken(results, path):
        raise RuntimeError("a figure that fails")

    monkeypatch.setitem(PAPER_FIGURES, "fig5", broken)
    with pytest.raises(RuntimeError, match="a figure that fails"):
        quiet_main(["study", "paper", "--out", str(out), "--duration", "1", "--no-progress"])
    assert snapshot(out) == before and siblings(out) == []


@pytest.fixture(scope="module")
def complete_simulate(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("simulate") / "base"
    assert quiet_main(["simulate", str(PAPER), "--out", str(out), "--duration", "2"]) == 0
    assert (out / "quicklook.png").exists()
    (out / "notes.txt").write_text("the user's")
    return out


STREAMING = ".out.tmp-*/.timeseries.parquet.*"
STREAMED = 1_000_000
"""Midway: the run streams its log into the new folder, a whole chunk of it written (~3 MB;
the first step alone, before Ctrl-C ends a run rather than the command, is ~16 kB)."""


def _long_simulate(out: Path, cwd: Path) -> subprocess.Popen:
    return _start(
        ["simulate", str(PAPER), "--out", str(out), "--duration", "20000", "--log-every", "100"],
        cwd,
    )


def test_sigkill_during_a_simulate_rerun_leaves_the_previous_result_byte_identical(
    tmp_path, complete_simulate
):
    out = tmp_path / "out"
    shutil.copytree(complete_simulate, out)
    before = snapshot(out)
    proc = _long_simulate(out, tmp_path)
    midway = _signal_when(proc, out, STREAMING, signal.SIGKILL, min_size=STREAMED)
    _, _, end = _finish(proc, signal.SIGKILL)
    _report("simulate SIGKILL", midway, end)
    assert snapshot(out) == before


@pytest.mark.parametrize("sig", STOPS, ids=lambda s: signal.Signals(s).name)
def test_a_stop_during_a_simulate_rerun_keeps_the_complete_result_and_the_partial_beside_it(
    tmp_path, complete_simulate, sig
):
    # GIVEN a complete simulate result, rerun on the same --out as a long run
    out = tmp_path / "out"
    shutil.copytree(complete_simulate, out)
    before = snapshot(out)
    proc = _long_simulate(out, tmp_path)
    # WHEN the rerun is stopped midway
    midway = _signal_when(proc, out, STREAMING, sig, min_size=STREAMED)
    stdout, stderr, end = _finish(proc, sig)
    _report(f"simulate {signal.Signals(sig).name}", midway, end)
    # THEN the complete result is kept byte for byte, the partial run is beside it, whole,
    # one line on stderr says where, and no temporary folder is left
    assert snapshot(out) == before
    partial = tmp_path / "out.partial"
    assert sorted(p.name for p in partial.iterdir()) == ["metrics.json", "timeseries.parquet"]
    data = json.loads((partial / "metrics.json").read_text())
    assert data["status"] == "interrupted" and 2.0 < data["t_end"] < 20000
    cols, meta = read_timeseries(partial / "timeseries.parquet")
    assert meta["status"] == "interrupted" and cols["time"][-1] == pytest.approx(data["t_end"])
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and f"is in {partial}" in lines[0] and str(out) in lines[0], stderr
    assert f"wrote {partial / 'metrics.json'}" in stdout
    assert siblings(out) == [] and siblings(partial) == []


def test_sigterm_during_a_first_simulate_writes_the_partial_run_into_out(tmp_path):
    # GIVEN no earlier result, WHEN a long run gets SIGTERM midway
    out = tmp_path / "out"
    proc = _long_simulate(out, tmp_path)
    _signal_when(proc, out, STREAMING, signal.SIGTERM, min_size=STREAMED)
    _finish(proc, signal.SIGTERM)
    # THEN the run so far is the result in out (nothing complete to keep), exit 143
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "interrupted" and (out / "timeseries.parquet").exists()
    assert not (tmp_path / "out.partial").exists() and siblings(out) == []


@pytest.fixture(scope="module")
def complete_design(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("design") / "base"
    assert quiet_main(["design", "--out", str(out)]) == 0
    (out / "design.json").write_text('{"an": "earlier design"}\n')  # tell old from new
    (out / "notes.txt").write_text("the user's")
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_a_signal_during_a_design_rerun_leaves_the_previous_result_byte_identical(
    tmp_path, complete_design, sig
):
    out = tmp_path / "out"
    shutil.copytree(complete_design, out)
    before = snapshot(out)
    proc = _start(["design", "--out", str(out)], tmp_path)
    # midway: the folder is open (the design is solved inside it)
    midway = _signal_when(proc, out, ".out.tmp-*", sig)
    _, _, end = _finish(proc, sig)
    _report(f"design {signal.Signals(sig).name}", midway, end)
    assert snapshot(out) == before
    if sig == signal.SIGINT:
        assert siblings(out) == []


def test_design_rerun_replaces_design_json_and_keeps_other_files(tmp_path, complete_design):
    out = tmp_path / "out"
    shutil.copytree(complete_design, out)
    assert quiet_main(["design", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["design.json", "notes.txt"]
    assert "earlier design" not in (out / "design.json").read_text()
    assert siblings(out) == []


# ----------------------------------------------------------------------------- the sweep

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
replicate = {replicate}
"""


def _parts(out: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in (out / PARTS_DIR).iterdir()}


def test_a_sweep_interrupted_over_a_complete_result_resumes(tmp_path):
    # GIVEN a complete sweep of 8 runs, with a file of the user's
    small, larger = tmp_path / "small.toml", tmp_path / "larger.toml"
    small.write_text(SMALL.format(replicate=2))
    larger.write_text(SMALL.format(replicate=3))  # 4 more runs, same fingerprint
    out = tmp_path / "out"
    run_sweep(small, out, workers=0, progress=False)
    (out / "notes.txt").write_text("the user's")
    assert (out / "summary.md").exists() and (out / "boxplots.png").exists()
    parts = _parts(out)

    def stop_after_one_chunk(done: int, total: int) -> None:
        if done >= 10:
            raise KeyboardInterrupt

    before = {k: v for k, v in snapshot(out).items() if not k.startswith(PARTS_DIR)}
    # WHEN the larger sweep is interrupted after one of its two new chunks
    with pytest.raises(KeyboardInterrupt):
        run_sweep(larger, out, workers=0, progress=False, on_chunk=stop_after_one_chunk)
    # THEN the finished parts are there, and the complete earlier result (results, session,
    # summary, plots) is kept byte for byte: a partial one never replaces it
    after = _parts(out)
    assert {k: after[k] for k in parts} == parts and len(after) == len(parts) + 1
    assert {k: v for k, v in snapshot(out).items() if not k.startswith(PARTS_DIR)} == before
    assert pq.read_table(out / RESULTS_FILE).num_rows == 8
    assert (out / "summary.md").exists() and (out / "boxplots.png").exists()
    assert (out / "notes.txt").read_text() == "the user's" and siblings(out) == []
    # AND a rerun does only the two missing runs and writes everything
    res = run_sweep(larger, out, workers=0, progress=False)
    assert (res.n_skipped, res.n_executed) == (10, 2)
    assert pq.read_table(out / RESULTS_FILE).num_rows == 12
    assert all(f.parent == out and f.exists() for f in res.files)
    assert (out / "summary.md").exists() and (out / "notes.txt").exists()
    assert siblings(out) == []


def test_a_sweep_whose_plots_fail_leaves_the_previous_result(tmp_path, monkeypatch):
    path = tmp_path / "small.toml"
    path.write_text(SMALL.format(replicate=1))
    out = tmp_path / "out"
    run_sweep(path, out, workers=0, progress=False)
    before = snapshot(out)
    path.write_text(SMALL.format(replicate=2))

    def broken(spec, table, folder):
        raise RuntimeError("a plot that fails")

    monkeypatch.setattr(sweep_run, "plot_sweep", broken)
    with pytest.raises(RuntimeError, match="a plot that fails"):
        run_sweep(path, out, workers=0, progress=False)
    # the consolidated files are the earlier session's, untouched; the new parts are kept
    now = snapshot(out)
    assert {k: v for k, v in now.items() if not k.startswith(PARTS_DIR)} == {
        k: v for k, v in before.items() if not k.startswith(PARTS_DIR)
    }
    assert len(list((out / PARTS_DIR).iterdir())) == 4 and siblings(out) == []
    monkeypatch.undo()
    res = run_sweep(path, out, workers=0, progress=False)
    assert (res.n_skipped, res.n_executed) == (8, 0)
    assert pq.read_table(out / RESULTS_FILE).num_rows == 8


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stop_to_a_real_sweep_keeps_its_finished_parts_and_a_rerun_resumes(tmp_path, sig):
    # GIVEN a sweep of 120 runs in chunks of 2, run in process (no Dask)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SMALL.format(replicate=30))
    out = tmp_path / "out"
    proc = _start(["sweep", str(spec), "--out", str(out), "--workers", "0", "--no-progress"],
                  tmp_path)  # fmt: skip
    # WHEN it gets SIGINT once a finished part is on disk
    _signal_when(proc, out, f"{out.name}/{PARTS_DIR}/*", sig)
    _, stderr = proc.communicate(timeout=120)
    # THEN it stops with the interrupt's exit code, one line, and keeps its finished parts
    assert proc.returncode == 128 + sig, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    kept = _parts(out)
    assert kept and not list(tmp_path.glob(".out.tmp-*"))
    assert not [name for name in kept if name.endswith(".tmp")], kept
    # AND a rerun on the same --out does only the runs that are missing, and clears what a
    # killed writer would have left
    leftover = out / PARTS_DIR / ".part-0123.parquet.abcd1234.tmp"
    leftover.write_bytes(b"")
    os.utime(leftover, (time.time() - 3600,) * 2)
    result = run_sweep(spec, out, workers=0, progress=False)
    assert not leftover.exists()
    assert result.n_runs == 120 and result.n_skipped == 2 * len(kept) < 120
    assert result.n_executed == 120 - result.n_skipped
    assert {k: v for k, v in _parts(out).items() if k in kept} == kept
