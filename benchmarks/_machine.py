"""Shared helpers of the benchmark scripts: the machine they ran on, timing, and the figures.

Every benchmark prints the machine first (CPU model, cores, the numba thread count, Python,
numpy and numba versions, and the load average, since a loaded machine slows every figure),
then its figures. With ``--json PATH`` it also writes them as JSON for ``run_all.py``, which
turns them into the table of ``docs/performance.md``.

Timings are best-of-N wall-clock times (``time.perf_counter``): on a shared machine the best
of several repeats is the figure least disturbed by other processes; the median is printed
beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo on Linux, else ``platform``)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def usable_cores() -> int:
    """Cores this process may run on (the affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def machine_info() -> dict:
    """What the figures depend on: CPU, cores, thread count, versions, load."""
    import numba
    import numpy

    try:
        load = tuple(round(v, 2) for v in os.getloadavg())
    except OSError:
        load = None
    return {
        "cpu": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "usable_cores": usable_cores(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "numba_threading_layer": numba.config.THREADING_LAYER,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "load_average": load,
    }


def machine_line(info: dict | None = None) -> str:
    """One line describing the machine."""
    m = machine_info() if info is None else info
    return (
        f"machine: {m['cpu']}; {m['usable_cores']} usable cores ({m['logical_cpus']} logical), "
        f"numba {m['numba']} with {m['numba_threads']} threads; Python {m['python']}, "
        f"numpy {m['numpy']}; {m['platform']}; load average {m['load_average']}"
    )


def print_machine() -> dict:
    """Print :func:`machine_line` and return the machine info."""
    info = machine_info()
    print(machine_line(info), flush=True)
    return info


@dataclass(frozen=True)
class Timing:
    """Wall times of repeated calls, s."""

    times: tuple[float, ...]

    @property
    def best(self) -> float:
        return min(self.times)

    @property
    def median(self) -> float:
        return statistics.median(self.times)

    def __str__(self) -> str:
        return f"best {self.best * 1e3:.2f} ms, median {self.median * 1e3:.2f} ms of {len(self)}"

    def __len__(self) -> int:
        return len(self.times)


def best_of(fn: Callable[[], object], repeats: int, warmup: int = 1) -> tuple[Timing, object]:
    """Call ``fn`` ``warmup`` times untimed, then ``repeats`` times timed: (timings, result)."""
    result = None
    for _ in range(warmup):
        result = fn()
    times = []
    for _ in range(max(repeats, 1)):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return Timing(tuple(times)), result


def interleaved(cases: dict[str, Callable[[], object]], repeats: int):
    """Each case once untimed, then ``repeats`` rounds of every case in turn (a shared machine's
    slow minutes fall on all of them alike): ({case: wall times}, {case: CPU times}), s."""
    for fn in cases.values():
        fn()
    wall = {k: [] for k in cases}
    cpu = {k: [] for k in cases}
    for _ in range(max(repeats, 1)):
        for name, fn in cases.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    return wall, cpu


def add_mean_times(report, table: dict[str, list[float]], what: str) -> None:
    """One figure per case of ``table`` (its times, s): the mean, with median and minimum."""
    import statistics

    for name, v in table.items():
        report.add(
            f"{name}: {what} time per run (mean)",
            statistics.mean(v) * 1e3,
            "ms",
            f"{len(v)} runs, median {statistics.median(v) * 1e3:.1f} ms, min {min(v) * 1e3:.1f} ms",
        )


@dataclass(frozen=True)
class Figure:
    """One measured figure: ``value`` in ``unit``, with how it was measured in ``note``."""

    name: str
    value: float
    unit: str
    note: str = ""


@dataclass
class Report:
    """The figures of one benchmark script, printed as they come and written as JSON."""

    benchmark: str
    command: str = field(default_factory=lambda: "python " + " ".join(sys.argv))
    machine: dict = field(default_factory=machine_info)
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, name: str, value: float, unit: str, note: str = "") -> Figure:
        fig = Figure(name, float(value), unit, note)
        self.figures.append(fig)
        print(
            f"  {name}: {format_value(value, unit)}" + (f"  ({note})" if note else ""), flush=True
        )
        return fig

    def note(self, text: str) -> None:
        self.notes.append(text)
        print(f"  note: {text}", flush=True)

    def write(self, path: str | None) -> None:
        if not path:
            return
        data = asdict(self)
        Path(path).write_text(json.dumps(data, indent=2) + "\n")


def format_value(value: float, unit: str) -> str:
    """A figure with a sensible number of digits for its size."""
    if value != value:  # NaN: the figure could not be measured
        return "n/a"
    a = abs(value)
    if a >= 1e6:
        text = f"{value / 1e6:.3g} M"
    elif a >= 1e4:
        text = f"{value / 1e3:.3g} k"
    elif a >= 100:
        text = f"{value:.0f} "
    else:
        text = f"{value:.3g} "
    return (text + unit).strip()


def common_arguments(parser: argparse.ArgumentParser, repeats: int) -> argparse.ArgumentParser:
    """``--repeats`` and ``--json``, shared by every script."""
    parser.add_argument("--repeats", type=int, default=repeats, help="timed repeats (best of N)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    return parser


def start(benchmark: str, description: str) -> Report:
    """Print the benchmark's title and the machine; return an empty report."""
    print(f"== {benchmark}: {description}", flush=True)
    report = Report(benchmark)
    print(machine_line(report.machine), flush=True)
    return report
