"""The paper's study (Section V) rerun end to end: ``rotorsmc study paper --out DIR``.

The study flies the paper scenario (``scenarios/paper.toml``) with PD, ISMC, the RC with the
paper's gains (``rc-paper``) and the RC designed by this project (``rc-designed``), scores the
runs against the paper's Table 3 and energies, checks the paper's four claims one by one, and
measures how the headline metrics move across the readings of the random torque disturbance
(docs/paper-notes.md, R6, eq 49 and the text after it) and across seeds, because the paper
leaves that signal unclear.

Files written under ``DIR``::

    metrics.csv            one row per controller (columns: report.METRICS_CSV_COLUMNS)
    table3.md              Table 3 and the energies, ours beside the paper's, with ratios
    figures/fig2.png..fig6.png   the paper's figures 2-6
    runs/<controller>.parquet    the logged run of each controller (rotorsmc.io.write_timeseries:
                           one column per signal with its unit; status, message, metrics and
                           the study settings in the file metadata under the key "rotorsmc");
                           a rerun into the same DIR removes the runs of controllers it did
                           not fly
    design.json            the design report of rotorsmc.design.pipeline.design_report
    study.json             settings, scenario, per-run summaries, claims, sensitivity rows,
                           interpretations and the RC parameters flown, machine-readable
    report.md, report.html the report (the HTML is self-contained: figures embedded as base64)

The files are written into a fresh folder beside ``DIR`` and swapped into place once all are
written (:func:`rotorsmc.io.atomic_directory`): a study that fails or is interrupted (Ctrl-C,
also during a run) leaves ``DIR`` as it was, or absent, never a mix of two studies. Entries of
an existing ``DIR`` that are not the study's (:data:`STUDY_FILES`) are moved into the new one.

Only this module loops over the study's runs and writes its files; the runs themselves are
:func:`rotorsmc.simulate` (logged) and :func:`rotorsmc.batch.simulate_batch` (metrics only, for
the sensitivity table, :mod:`rotorsmc.studies.paper.sensitivity`). The setup is
:mod:`rotorsmc.studies.paper.setup`, the claims :mod:`rotorsmc.studies.paper.claims`, the files'
content :mod:`rotorsmc.studies.paper.report`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ... import __version__
from ...compile_status import compile_kernels, notice_if_compiling
from ...disturbance import RANDOM_READINGS
from ...kernel_variants import shared_kernel
from ...results import SimulationResult
from ...scenario import Scenario
from ...sensing import Sensing
from ...simulation import simulate
from ..audit.report import find_audit
from ..document import render_html, render_markdown
from .claims import Claim, Outcome, evaluate_claims
from .report import (
    FIGURE_FILES,
    interpretation_items,
    metrics_csv_text,
    rc_parameters,
    report_blocks,
    scenario_dict,
    sensing_blocks,
    table3_blocks,
)
from .sensitivity import SensitivityRow, run_sensitivity
from .setup import (
    DEFAULT_CONTROLLERS,
    random_torque_reading,
    resolve_controllers,
    study_controller,
    study_scenario,
    with_disturbance_reading,
)

STUDY_FILES = (
    "metrics.csv",
    "table3.md",
    "design.json",
    "study.json",
    "report.md",
    "report.html",
    *(f"figures/{stem}.png" for stem in FIGURE_FILES),
    *(f"runs/{label}.parquet" for label in DEFAULT_CONTROLLERS),
)
"""The study's own files (paths under DIR): a rerun drops those it does not write."""


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`run_study`.

    Attributes
    ----------
    out
        The output folder.
    scenario
        The scenario every run started from (duration, reading, seed and actuators applied).
    results
        The logged run of each controller, by label.
    claims
        The paper's claims, checked.
    sensitivity
        The sensitivity table, one row per (controller, reading).
    files
        Every file written, by role (``"metrics_csv"``, ``"fig2"``, ``"run_pd"``, ...).
    wall_time_s
        Wall-clock time of the study, s.
    """

    out: Path
    scenario: Scenario
    results: Mapping[str, SimulationResult]
    claims: tuple[Claim, ...]
    sensitivity: tuple[SensitivityRow, ...]
    files: Mapping[str, Path] = field(default_factory=dict)
    wall_time_s: float = 0.0

    @property
    def controllers(self) -> tuple[str, ...]:
        return tuple(self.results)

    @property
    def metrics(self) -> dict[str, dict]:
        """Metrics of each controller's run, by label."""
        return {label: r.metrics for label, r in self.results.items()}


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    disable = (not enabled) or not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())
    return tqdm(
        total=total,
        file=sys.stderr,
        disable=disable,
        unit="step",
        leave=True,
        bar_format="{desc:<28}{bar}| {n_fmt}/{total_fmt} [{elapsed}]",
    )


def certificate_checks(scenario, design, runs: dict, results: dict) -> dict:
    """The certificate's verdict on every RC flight of the study (``rc-paper``: the paper's
    LMI point; ``rc-designed``: ``design``, made for ``scenario``), by label; the flights are
    the study's own runs, checked up to their end (a divergence included)."""
    from ...controllers import RobustController
    from ...design.certificate import certificates_from_design, flight_certificates
    from ..verify.flight import check_result

    checks = {}
    # (imported by run_study before anything runs, so that no import happens mid-study)
    for label, sc in runs.items():
        ctrl = sc.controller
        if not isinstance(ctrl, RobustController) or ctrl.preset not in ("paper", "designed"):
            continue
        certs = (
            certificates_from_design(scenario, design)
            if ctrl.preset == "designed"
            else flight_certificates(sc)
        )
        checks[label] = check_result(results[label], certs)
    return checks


def run_study(
    out: str | Path,
    *,
    controllers: str | Sequence[str] | None = DEFAULT_CONTROLLERS,
    scenario_path: str | Path | None = None,
    duration: float | None = None,
    disturbance_reading: str | None = None,
    seed: int | None = None,
    actuators: str = "ideal",
    progress: bool = True,
    backend: str = "compiled",
    sensing: str | None = None,
) -> StudyResult:
    """Rerun the paper's Section V study and write its files under ``out`` (module docstring).

    Parameters
    ----------
    out
        Output folder: built beside it and swapped into place when complete (module
        docstring); Ctrl-C, also during one of the runs, raises KeyboardInterrupt and
        leaves it as it was.
    controllers
        Labels among :data:`DEFAULT_CONTROLLERS` (``rc`` is an alias of ``rc-paper``).
    scenario_path, duration, disturbance_reading, seed, actuators, sensing
        See :func:`study_scenario`. Under a sensing other than ideal every controller is also
        flown with ideal sensing, and the report sets Table 3 and the claims under that
        sensing beside the ideal run's and the paper's.
    progress
        Show a progress bar on stderr (only when it is a terminal).
    backend
        ``"compiled"`` (default) or ``"reference"`` (the readable model, ~250 x slower; the
        sensitivity runs too).

    Returns
    -------
    StudyResult
        The runs, claims, sensitivity rows and the paths written. A controller that diverges
        is a result (its status and t_end are reported), not an error.
    """
    from ...design.pipeline import design_rc
    from ...io import atomic_directory, atomic_write_bytes, write_json, write_timeseries
    from ...plots import PAPER_FIGURES
    from ..verify import flight as verify_flight  # noqa: F401  (certificate_checks' modules, loaded up front)

    t0 = time.perf_counter()
    labels = resolve_controllers(controllers)
    scenario = study_scenario(
        scenario_path=scenario_path,
        duration=duration,
        disturbance_reading=disturbance_reading,
        seed=seed,
        actuators=actuators,
        sensing=sensing,
    )
    reading = random_torque_reading(scenario.disturbances)
    sensed = not scenario.sensing.ideal
    out = Path(out)
    files: dict[str, Path] = {}
    bar = _progress(len(labels) + 5, progress)
    # Everything is written into a fresh folder beside out, swapped into place at the end.
    # Only the paper's disturbance preset can be re-read (a scenario file's own terms, e.g. an
    # audit's best.toml, are flown as written)
    readings = RANDOM_READINGS if scenario.disturbances.label.startswith("paper") else ()
    with contextlib.ExitStack() as stack:
        work = stack.enter_context(atomic_directory(out, owned=STUDY_FILES))
        stack.enter_context(contextlib.closing(bar))
        (work / "figures").mkdir()
        (work / "runs").mkdir()
        runs = {label: study_controller(scenario, label) for label in labels}
        # One kernel for every run of the study, the sensitivity batch's readings included:
        # one compile rather than one per controller and reading.
        ideal_runs = {k: sc.replace(sensing=Sensing()) for k, sc in runs.items()} if sensed else {}
        variants = (
            list(runs.values())
            + list(ideal_runs.values())
            + [with_disturbance_reading(sc, r) for sc in runs.values() for r in readings]
        )
        stack.enter_context(shared_kernel(variants))
        # The kernels first, as a step of their own: a cold first run compiles them
        bar.set_description("loading the kernels")
        first = list(runs.values())[:1]
        # The sensitivity batch's few dozen runs go one after another through the single runs'
        # compiled code (threads=1: the same numbers as on every core): its parallel entry
        # point would compile for ~10 s on a fresh install to save ~1 s of runs.
        kernels = ("single",) if backend == "compiled" else ()
        notice_if_compiling(kernels=kernels, scenarios=first)  # --out and options are valid
        compile_kernels(kernels, scenarios=first)
        bar.update()
        results: dict[str, SimulationResult] = {}
        for label in labels:
            bar.set_description(f"simulating {label}")
            results[label] = simulate(runs[label], backend=backend)
            if results[label].status == "interrupted":  # Ctrl-C stops the study, not a run
                raise KeyboardInterrupt
            bar.update()
        ideal_results: dict[str, SimulationResult] = {}
        for label, sc in ideal_runs.items():
            bar.set_description(f"simulating {label}, ideal sensing")
            ideal_results[label] = simulate(sc, backend=backend)
            if ideal_results[label].status == "interrupted":
                raise KeyboardInterrupt

        bar.set_description("sensitivity (batch)")
        known = {(label, reading): r.scenario.controller for label, r in results.items()}
        sensitivity = (
            run_sensitivity(
                scenario,
                labels,
                known=known,
                readings=readings,
                backend=backend,
                threads=1,
            )
            if readings
            else ()
        )
        bar.update()

        bar.set_description("design report")
        design = design_rc(scenario)
        files["design_json"] = write_json(work / "design.json", design.report())
        checks = certificate_checks(scenario, design, runs, results)
        bar.update()

        bar.set_description("figures")
        images: dict[str, bytes] = {}
        for stem in FIGURE_FILES:
            path = work / "figures" / f"{stem}.png"
            PAPER_FIGURES[stem](results, path)
            files[stem] = path
            images[f"figures/{stem}.png"] = path.read_bytes()
        bar.update()

        bar.set_description("run data and report")
        settings = {
            "study": "paper",
            "scenario_file": None if scenario_path is None else str(scenario_path),
            "disturbance_reading": reading,
            "seed": scenario.disturbances.seed,
            "actuators": actuators,
            "duration_s": scenario.duration,
            "step_s": scenario.step,
            "log_every": scenario.log_every,
            "backend": backend,
            "sensing": scenario.sensing.label,
            "sensing_seed": scenario.sensing.seed,
        }
        for label, r in results.items():
            files[f"run_{label}"] = write_timeseries(
                r, work / "runs" / f"{label}.parquet", extra={**settings, "controller": label}
            )
        files["metrics_csv"] = atomic_write_bytes(
            work / "metrics.csv", metrics_csv_text(results).encode()
        )
        claims = evaluate_claims({k: Outcome.of(r) for k, r in results.items()})
        ideal_claims = (
            evaluate_claims({k: Outcome.of(r) for k, r in ideal_results.items()}) if sensed else []
        )

        def comparison(level: int) -> list[tuple]:
            if not sensed:
                return []
            return sensing_blocks(scenario, results, ideal_results, claims, ideal_claims, level)

        files["table3_md"] = atomic_write_bytes(
            work / "table3.md",
            render_markdown(table3_blocks(results, scenario) + comparison(1)).encode(),
        )
        wall = time.perf_counter() - t0
        files["study_json"] = work / "study.json"
        files["report_md"] = work / "report.md"
        files["report_html"] = work / "report.html"
        audit = find_audit(out)
        blocks = report_blocks(
            scenario,
            results,
            claims,
            sensitivity,
            files,
            work,
            labels,
            scenario_file=None if scenario_path is None else Path(scenario_path).name,
            audit=audit,
            certificates=checks,
            sensing=comparison(2),
        )
        write_json(
            files["study_json"],
            {
                "study": "paper",
                "rotorsmc_version": __version__,
                "settings": settings,
                "scenario": scenario_dict(scenario),
                "controllers": list(labels),
                "runs": {k: {**r.summary(), "controller": k} for k, r in results.items()},
                "claims": [
                    {
                        "key": c.key,
                        "statement": c.statement,
                        "verdict": c.verdict,
                        "evidence": c.evidence,
                    }
                    for c in claims
                ],
                "sensitivity": [dataclasses.asdict(s) for s in sensitivity],
                "sensing": scenario.sensing.describe(),
                "ideal_sensing_runs": {
                    k: {**r.summary(), "controller": k} for k, r in ideal_results.items()
                },
                "ideal_sensing_claims": [
                    {"key": c.key, "verdict": c.verdict, "evidence": c.evidence}
                    for c in ideal_claims
                ],
                "certificates": {
                    label: {s: d.as_dict() for s, d in v.verdicts.items()}
                    for label, v in checks.items()
                },
                "interpretations": interpretation_items(scenario, results),
                "rc_parameters": rc_parameters(results),
                "files": {k: str(p.relative_to(work)) for k, p in files.items()},
                "wall_time_s_before_report": wall,
            },
        )
        atomic_write_bytes(files["report_md"], render_markdown(blocks).encode())
        atomic_write_bytes(
            files["report_html"],
            render_html(blocks, "rotorsmc: the paper's study", images).encode(),
        )
        bar.update()
    # the paths where the files now are
    files = {k: out / p.relative_to(work) for k, p in files.items()}
    return StudyResult(
        out=out,
        scenario=scenario,
        results=results,
        claims=claims,
        sensitivity=sensitivity,
        files=files,
        wall_time_s=time.perf_counter() - t0,
    )
