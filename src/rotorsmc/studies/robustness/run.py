"""The robustness study, ``rotorsmc study robustness --out DIR``: the paper's comparison (PD,
ISMC, the RC with the paper's gains and the designed RC) along the three sweeps of what the
controllers see, and one report of where each of the paper's claims still holds.

Files written under ``DIR``::

    <sweep>/               each sweep's own outputs (rotorsmc.studies.sweep.run.run_sweep:
                           parts/, results.parquet, summary.md, sweep.json, figures), for
                           <sweep> in sensing_noise, latency, control_rate
    robustness.json        per sweep, controller and level: n, diverged, median IAE, energy
                           and chattering; per claim and level its verdict
    report.md              the same numbers as tables, the sweeps' figures linked, and where
                           each claim holds

Each sweep is a resumable :func:`~rotorsmc.studies.sweep.run.run_sweep` into its own folder:
an interrupted study keeps every finished run (``<sweep>/parts/``) and a rerun does only the
rest; a sweep found complete is kept as it is (``keep_complete``: not redrawn).
``report.md`` and ``robustness.json`` are written together once every sweep is complete: built
beside ``DIR`` and swapped into place (:func:`rotorsmc.io.atomic_directory`, the sweeps'
folders carried over), so they always describe one complete set of sweeps.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ...errors import ConfigError
from .setup import RobustnessOptions, robustness_sweeps

REPORT_FILE = "report.md"
JSON_FILE = "robustness.json"
STUDY_FILES = (REPORT_FILE, JSON_FILE)
"""The study's own files besides the sweeps' folders."""


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    """Outcome of :func:`run_robustness`: the options flown, each sweep's
    :class:`~rotorsmc.studies.sweep.run.SweepResult` (by name), the document of
    ``robustness.json``, the study's own files and its wall time, s."""

    out: Path
    options: RobustnessOptions
    sweeps: Mapping[str, object]
    document: dict
    files: tuple[Path, ...]
    wall_s: float

    @property
    def n_runs(self) -> int:
        return sum(r.n_runs for r in self.sweeps.values())

    @property
    def n_executed(self) -> int:
        return sum(r.n_executed for r in self.sweeps.values())

    @property
    def n_skipped(self) -> int:
        return sum(r.n_skipped for r in self.sweeps.values())


def run_robustness(
    out: str | Path,
    options: RobustnessOptions | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> RobustnessResult:
    """Run the robustness study into ``out`` (module docstring), skipping finished runs.

    Parameters
    ----------
    out
        The study's folder; each sweep goes to ``out/<sweep>/``.
    options
        Which sweeps, seeds per cell and duration (default: all three, as the files say).
    workers, scheduler, progress
        As :func:`~rotorsmc.studies.sweep.run.run_sweep`, for each sweep.

    Every sweep is built (and so validated) before any runs: bad options are one
    :class:`~rotorsmc.errors.ConfigError` before any work.
    """
    from ...io import atomic_directory, atomic_write_bytes, write_json
    from ..document import render_markdown
    from ..sweep.run import run_sweep
    from ..sweep.spec import is_int
    from .report import report_blocks, robustness_document

    t0 = time.perf_counter()
    options = options or RobustnessOptions()
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if workers is not None and (not is_int(workers) or workers < 0):
        raise ConfigError("--workers", workers, "must be an integer >= 0")
    specs = robustness_sweeps(options)
    out = Path(out)
    results = {
        name: run_sweep(
            spec,
            out / name,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            keep_complete=True,
        )
        for name, spec in specs.items()
    }
    doc = robustness_document(options, out, results)
    with atomic_directory(out, owned=STUDY_FILES) as work:
        write_json(work / JSON_FILE, doc)
        atomic_write_bytes(work / REPORT_FILE, render_markdown(report_blocks(doc)).encode())
    files = tuple(out / f for f in STUDY_FILES)
    return RobustnessResult(out, options, results, doc, files, time.perf_counter() - t0)
