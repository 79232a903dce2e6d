"""``rotorsmc verify SCENARIO --out DIR``: the certificate of an RC checked on a flight and over
a Monte Carlo (docs/verify.md).

:func:`run_verify` loads the scenario (the controller from ``--controller`` or the file),
builds its certificates (:func:`rotorsmc.design.certificate.flight_certificates`; ``rc-designed`` is
designed once, for the scenario as given), checks the certificate on the scenario's flight
(:func:`rotorsmc.studies.verify.flight.verify_flight`) and over seeds x disturbance scales
(:mod:`rotorsmc.studies.verify.monte_carlo`, resumable in ``DIR/parts``), and writes
``verify.md``, ``verify.json``, ``verify.parquet`` (one row per flight: the nominal flight
``run_id = "flight"``, then the Monte Carlo's), ``signals.parquet`` (the nominal flight's
certificate signals, every logged sample) and the figures (:mod:`.plots`), all built
beside DIR and swapped into place together (:func:`rotorsmc.io.atomic_directory`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ...errors import ConfigError
from .monte_carlo import DEFAULT_SCALES, DEFAULT_SEEDS, MonteCarloSpec

__all__ = ["VERIFY_FILES", "VerifyResult", "run_verify", "verify_setup"]

VERIFY_FILES = (
    "verify.md",
    "verify.json",
    "verify.parquet",
    "signals.parquet",
    "certificate_levels.png",
    "monte_carlo.png",
)
"""The command's own files besides ``parts/``."""


@dataclass(frozen=True, eq=False)
class VerifyResult:
    """Outcome of :func:`run_verify`: the flight's verification, the Monte Carlo's records and
    summary (None without one), the files written and the wall time, s."""

    scenario: object
    controller: str
    verification: object
    records: list
    summary: dict | None
    files: tuple[Path, ...]
    wall_s: float


def verify_setup(
    scenario_path,
    *,
    controller: str | None = None,
    duration: float | None = None,
    allow_plugins: bool = True,
):
    """``(scenario, controller label, certificates)`` for the command (bad input first)."""
    from ...design.certificate import certificates_from_design, flight_certificates
    from ...scenario import load_scenario

    scenario = load_scenario(scenario_path, allow_plugins=allow_plugins)
    if duration is not None:
        scenario = scenario.replace(duration=duration)
    label = getattr(scenario.controller, "label", scenario.controller.name)
    designed = controller is None and getattr(scenario.controller, "preset", "") == "designed"
    if controller == "rc-designed" or designed:
        from ...design.pipeline import design_rc

        design = design_rc(scenario)
        same = designed and dict(design.controller.subsystems) == dict(
            scenario.controller.subsystems
        )
        if controller == "rc-designed" or same:
            scenario = scenario.replace(controller=design.controller)
            return scenario, "rc-designed", certificates_from_design(scenario, design)
    if controller is not None:
        scenario = scenario.with_controller(controller)
        label = controller
    return scenario, label, flight_certificates(scenario)


def _signals_table(verification):
    import numpy as np
    import pyarrow as pa

    sig = next(iter(verification.signals.values()))
    cols = {"time": sig.time}
    for s in verification.signals.values():
        cols.update(s.columns())
    return pa.table({k: np.asarray(v, dtype=float) for k, v in cols.items()})


def _write_table(path: Path, table) -> None:
    import pyarrow.parquet as pq

    pq.write_table(table, path, compression="zstd")


def run_verify(
    scenario_path,
    out,
    *,
    controller: str | None = None,
    seeds: int = DEFAULT_SEEDS,
    scales=DEFAULT_SCALES,
    workers: int | None = None,
    scheduler: str | None = None,
    duration: float | None = None,
    log_every: int | None = None,
    backend: str = "compiled",
    allow_plugins: bool = True,
) -> VerifyResult:
    """Run the command (module notes); returns a :class:`VerifyResult`.

    Raises ConfigError (one line naming the option) on bad input, before anything is flown.
    """
    import pyarrow as pa

    from ...io import atomic_directory, write_json
    from .flight import verification_record, verify_flight
    from .monte_carlo import run_monte_carlo, summarise
    from .plots import plot_verify
    from .report import verify_dict, verify_markdown

    start = time.perf_counter()
    spec = MonteCarloSpec(seeds=seeds, scales=tuple(scales))
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if log_every is not None and (isinstance(log_every, bool) or int(log_every) < 1):
        raise ConfigError("--log-every", log_every, "must be an integer >= 1 to check a flight")
    scenario, label, certs = verify_setup(
        scenario_path, controller=controller, duration=duration, allow_plugins=allow_plugins
    )
    le = int(log_every) if log_every is not None else max(1, scenario.log_every)
    verification = verify_flight(scenario, certificates=certs, log_every=le, backend=backend)
    out = Path(out)
    records: list = []
    mc = None
    if spec.seeds > 0:
        out.mkdir(parents=True, exist_ok=True)
        records, n_now, n_old, where = run_monte_carlo(
            scenario,
            certs,
            spec,
            out,
            controller=label,
            log_every=le,
            workers=workers,
            scheduler=scheduler,
            source=scenario_path,
        )
        summary = summarise(records, certs, spec.scales)
        mc = {
            "seeds": spec.seeds,
            "scale_list": list(spec.scales),
            "runs": len(records),
            "executed": n_now,
            "reused": n_old,
            "backend": where,
            "summary": summary,
        }
    flight_row = {
        "run_id": "flight",
        "scale": 1.0,
        "seed": int(scenario.disturbances.seed),
        **verification_record(verification),
        "note": "",
    }
    rows = [flight_row, *records]
    with atomic_directory(out, owned=VERIFY_FILES) as work:
        write_json(work / "verify.json", verify_dict(scenario.name, label, verification, mc))
        (work / "verify.md").write_text(verify_markdown(scenario.name, label, verification, mc))
        _write_table(work / "verify.parquet", pa.Table.from_pylist(rows))
        _write_table(work / "signals.parquet", _signals_table(verification))
        title = f"{scenario.name}, {label}"
        figs = plot_verify(verification, records, mc["summary"] if mc else None, work, title)
        names = ["verify.md", "verify.json", "verify.parquet", "signals.parquet"]
        names += [f.name for f in figs]
    return VerifyResult(
        scenario=scenario,
        controller=label,
        verification=verification,
        records=records,
        summary=mc,
        files=tuple(out / n for n in names),
        wall_s=time.perf_counter() - start,
    )
