"""Whether the simulation kernels will compile, told without compiling; the one-line notice."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rotorsmc
from rotorsmc import compile_status, kernel_variants
from rotorsmc.compile_status import COMPILE_SECONDS as SPECIALISED
from rotorsmc.compile_status import (
    compile_estimate,
    compile_kernels,
    kernel_status,
    notice_if_compiling,
)
from rotorsmc.errors import ConfigError

NOTICE = "rotorsmc: compiling the simulation kernels, first run only, about "

PROBE = """
import sys
import rotorsmc
from rotorsmc import compile_status
before = compile_status.kernel_status("single")
printed = compile_status.notice_if_compiling()
if sys.argv[1] == "compile":
    compile_status.compile_kernels(("single",))
after = compile_status.kernel_status("single")
print(before.state, printed, after.state, rotorsmc.__file__)
"""


def test_status_is_cheap_and_compiles_nothing():
    t = time.perf_counter()
    for kernel in ("single", "batch"):
        st = kernel_status(kernel)
        assert st.state in ("ready", "cached", "compile", "unknown")
        assert st.seconds is None if st.state == "unknown" else st.seconds >= 0.0
    assert time.perf_counter() - t < 0.5
    with pytest.raises(ConfigError, match="kernel"):
        kernel_status("gpu")


def test_a_ready_kernel_says_nothing(paper):
    rotorsmc.simulate(paper.replace(duration=0.01, log_every=0))
    assert kernel_status("single").state == "ready"
    assert compile_estimate(("single",)) == 0.0
    stream = io.StringIO()
    assert notice_if_compiling(stream) is False and stream.getvalue() == ""
    assert compile_kernels(("single",)) == 0.0


def test_the_estimate_counts_the_shared_closed_loop_once(monkeypatch):
    states = {"run_batch": "compile", "run_one": "compile"}
    monkeypatch.setattr(compile_status, "_state", lambda d: states[d.__name__])
    # The paper's PD scenario flies the general kernel under the suite's policy (conftest),
    # a kernel of its own composition under the default one.
    general = kernel_variants.policy() == "general"
    COMPILE_SECONDS = compile_status.GENERAL_COMPILE_SECONDS if general else SPECIALISED
    full = COMPILE_SECONDS["run_one"]
    assert compile_estimate(("single",)) == full
    assert compile_estimate(("batch",)) == full + COMPILE_SECONDS["run_batch"]
    assert compile_estimate(("single", "batch")) == full + COMPILE_SECONDS["run_batch"]
    assert compile_estimate(("batch", "single")) == full + COMPILE_SECONDS["run_batch"]
    states["run_one"] = "cached"
    assert compile_estimate(("batch",)) == COMPILE_SECONDS["run_batch"]
    stream = io.StringIO()
    assert notice_if_compiling(stream, kernels=("batch",)) is True
    # (seconds of 10 or more are said to the nearest 5)
    said = COMPILE_SECONDS["run_batch"]
    said = int(5 * round(said / 5)) if said >= 10 else round(said)
    assert stream.getvalue() == f"{NOTICE}{said} s\n"
    states["run_batch"] = "unknown"  # numba internals not as expected: say nothing
    assert compile_estimate(("batch",)) is None
    assert notice_if_compiling(io.StringIO(), kernels=("batch",)) is False


def _probe(cache_dir, copy, then: str) -> tuple[list[str], str]:
    """Run PROBE in a fresh process on the numba cache ``cache_dir`` (None: this process's),
    importing rotorsmc from ``copy`` (None: this checkout's); then "compile" or "stop"."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    if copy is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(copy), os.environ.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, then], capture_output=True, text=True, env=env, timeout=900
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split(), proc.stderr


def test_an_empty_cache_announces_the_compile(tmp_path):
    """GIVEN a process with an empty NUMBA_CACHE_DIR THEN the kernel is told "compile" and the
    notice is printed (one line on stderr) before the compile. The probe stops there: the
    compile itself is what the rest of the suite waits for once, and the warm test below
    loads that cache.

    It runs a copy of the package, so that no cache of this checkout's can answer."""
    copy = tmp_path / "copy"
    shutil.copytree(
        Path(rotorsmc.__file__).parent,
        copy / "rotorsmc",
        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"),
    )
    (before, printed, after, where), err = _probe(tmp_path / "cache", copy, "stop")
    assert Path(where).is_relative_to(copy)
    assert (before, printed, after) == ("compile", "True", "compile")
    lines = [line for line in err.splitlines() if line.startswith("rotorsmc:")]
    assert len(lines) == 1 and lines[0].startswith(NOTICE) and lines[0].endswith(" s")


def test_a_warm_cache_is_found_and_nothing_is_announced():
    """GIVEN the kernel compiled (or loaded) in this process, into this checkout's numba
    cache THEN a fresh process on that cache finds it cached, loads it, and prints nothing."""
    compile_kernels(("single",))
    (before, printed, after, where), err = _probe(None, None, "compile")
    assert Path(where).resolve() == Path(rotorsmc.__file__).resolve()
    assert (before, printed, after) == ("cached", "False", "ready")
    assert NOTICE not in err
