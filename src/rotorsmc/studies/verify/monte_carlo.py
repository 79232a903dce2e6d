"""The certificate over a Monte Carlo: seeds x disturbance scales, resumable, on Dask.

Every run flies the scenario with its disturbances multiplied by a scale and drawn from a seed
(explicit integer seeds ``0 .. K-1``, the same for every scale: common random numbers, so a
scale compares one and the same realisation, as in ``rotorsmc sweep``) and checks it against
the **nominal** design's certificate (designed once for the scenario as given; the scales are
what it then faces). The machinery is the sweep's (:mod:`rotorsmc.studies.sweep.run`): chunks
in this process, on a local Dask cluster or on a scheduler by address; each finished chunk is
written at once as a Parquet part in ``DIR/parts`` stamped with the folder's key
(:func:`fingerprint`: rotorsmc's code, the scenario's parameters, its file and the files it
reads, the controller, the logging, the certificates); a rerun on the same folder skips the
runs already there, and a folder of another key is refused in one line.

:func:`summarise` gives per scale and subsystem the fraction of flights whose assumption held,
whose bound held or broke, the distribution of ``ratio_to_ultimate`` (observed over certified
ultimate bound, certified or not) and the a-priori ``ζ̄`` at that scale over the design's
(:meth:`rotorsmc.design.certificate.SubsystemCertificate.zeta_bar_at_scale`): the design's ζ̄ is
exceeded a priori above scale 1, and the observed scale where a flight's ζ first exceeds it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...conventions import SUBSYSTEMS
from ...errors import ConfigError
from ..sweep.spec import digest

__all__ = [
    "DEFAULT_SCALES",
    "DEFAULT_SEEDS",
    "PARTS_DIR",
    "MonteCarloSpec",
    "fingerprint",
    "run_monte_carlo",
    "summarise",
    "verify_chunk",
]

DEFAULT_SCALES = (0.5, 1.0, 2.0, 4.0)
"""Disturbance scales of the default Monte Carlo (1 = the scenario's disturbances)."""

DEFAULT_SEEDS = 20
"""Seeds per scale of the default Monte Carlo."""

PARTS_DIR = "parts"
MAX_CHUNK_RUNS = 16
VERIFY_FORMAT = 2
_META_KEY = "rotorsmc_verify"


@dataclass(frozen=True)
class MonteCarloSpec:
    """What the Monte Carlo flies.

    Attributes
    ----------
    seeds : int
        Disturbance seeds per scale, ``0 .. seeds - 1`` (0: no Monte Carlo).
    scales : tuple of float
        Disturbance scales (>= 0), distinct.
    """

    seeds: int = DEFAULT_SEEDS
    scales: tuple[float, ...] = DEFAULT_SCALES

    def __post_init__(self) -> None:
        s = self.seeds
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ConfigError("--seeds", s, "must be an integer >= 0")
        scales = tuple(self.scales)
        if not scales:
            raise ConfigError("--scales", list(scales), "must not be empty")
        for v in scales:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError("--scales", v, "must be finite numbers >= 0")
            if v < 0:
                raise ConfigError("--scales", v, "must be >= 0")
        if len(set(scales)) != len(scales):
            raise ConfigError("--scales", list(scales), "must not repeat a value")
        object.__setattr__(self, "scales", tuple(float(v) for v in scales))

    def runs(self) -> list[tuple[str, float, int]]:
        """``(run_id, scale, seed)`` of every run, scales outermost."""
        return [(f"s{sc!r}-seed{k}", sc, k) for sc in self.scales for k in range(self.seeds)]


def fingerprint(scenario, controller: str, certificates, log_every: int, source=None) -> str:
    """The key every run of a folder shares (module notes)."""
    from ...inputs import code_stamp, file_digest, inputs_digest

    key = {
        "code": code_stamp(),
        "format": VERIFY_FORMAT,
        "scenario": scenario.name,
        # every parameter of the scenario (a frozen dataclass's repr: deterministic), not only
        # its file: a scenario built or changed in Python has no file to hash
        "parameters": digest(repr(scenario)),
        "duration": scenario.duration,
        "step": scenario.step,
        "integrator": scenario.integrator,
        "controller": controller,
        "log_every": log_every,
        "certificates": {s: c.as_dict() for s, c in certificates.items()},
    }
    if source is not None:
        key["source"] = file_digest(Path(source))
    inputs = inputs_digest(scenario)
    if inputs:
        key["inputs"] = inputs
    return digest(key)


def scaled(scenario, scale: float):
    """``scenario`` with its disturbances multiplied by ``scale``."""
    d = scenario.disturbances
    return scenario.replace(disturbances=dataclasses.replace(d, scale=d.scale * scale))


def verify_chunk(items: list, certificates: Mapping, log_every: int) -> list[dict]:
    """Fly and check one chunk of ``(run_id, scenario, scale, seed)``; one record per run
    (the task a Dask worker runs)."""
    from .flight import verification_record, verify_flight

    records = []
    for rid, sc, scale, seed in items:
        base = {"run_id": rid, "scale": float(scale), "seed": int(seed)}
        try:
            v = verify_flight(sc, certificates=certificates, seed=seed, log_every=log_every)
        except ConfigError as exc:  # e.g. a flight that diverged before its second sample
            records.append({**base, "status": "unchecked", "t_end": math.nan, "note": str(exc)})
            continue
        records.append({**base, **verification_record(v), "note": ""})
    return records


def _read(out: Path, fp: str):
    from ..sweep.run import read_part_tables

    tables = read_part_tables(
        out / PARTS_DIR,
        _META_KEY,
        fp,
        "holds verified flights of another scenario, controller, logging, certificate or "
        "version of rotorsmc; choose another folder",
    )
    return tables


def _write_part(out: Path, fp: str, records: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ...io import atomic_write_bytes

    parts = out / PARTS_DIR
    parts.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(records)
    table = table.replace_schema_metadata({_META_KEY: json.dumps({"fingerprint": fp})})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    name = f"part-{digest(sorted(r['run_id'] for r in records))}.parquet"
    atomic_write_bytes(parts / name, sink.getvalue().to_pybytes())


def run_monte_carlo(
    scenario,
    certificates: Mapping,
    spec: MonteCarloSpec,
    out: str | Path,
    *,
    controller: str,
    log_every: int,
    workers: int | None = None,
    scheduler: str | None = None,
    source=None,
) -> tuple[list[dict], int, int, str]:
    """Fly the runs of ``spec`` not yet in ``out/parts`` and return every run's record.

    Returns ``(records in run order, runs done now, runs found done, backend text)``.
    ``workers``: 0 in this process, N a local Dask cluster of N processes, None in this
    process for at most 4 chunks else one worker per core; ``scheduler`` an address.
    """
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    out = Path(out)
    fp = fingerprint(scenario, controller, certificates, log_every, source)
    runs = spec.runs()
    tables = _read(out, fp)
    done: dict[str, dict] = {}
    for t in tables:
        for rec in t.to_pylist():
            done.setdefault(rec["run_id"], rec)
    pending = [r for r in runs if r[0] not in done]
    items = [(rid, scaled(scenario, sc), sc, seed) for rid, sc, seed in pending]
    backend = "in-process"
    n_now = 0
    if items:
        threads = workers if workers else (os.cpu_count() or 1)
        size = max(1, min(MAX_CHUNK_RUNS, math.ceil(len(items) / max(1, threads))))
        chunks = [items[i : i + size] for i in range(0, len(items), size)]
        use_dask = scheduler is not None or (
            workers > 0 if workers is not None else len(chunks) > 4
        )
        if use_dask:
            from distributed import as_completed

            from ..sweep.run import dask_client

            with dask_client(workers, scheduler, len(chunks)) as (client, backend):
                token = uuid.uuid4().hex[:8]
                futs = [
                    client.submit(
                        verify_chunk,
                        c,
                        dict(certificates),
                        log_every,
                        key=f"rotorsmc-verify-{token}-{i}",
                        retries=2,
                        pure=False,
                    )
                    for i, c in enumerate(chunks)
                ]
                try:
                    for fut in as_completed(futs):
                        recs = fut.result()
                        _write_part(out, fp, recs)
                        n_now += len(recs)
                        for r in recs:
                            done.setdefault(r["run_id"], r)
                finally:
                    client.cancel([f for f in futs if not f.done()])
        else:
            for c in chunks:
                recs = verify_chunk(c, certificates, log_every)
                _write_part(out, fp, recs)
                n_now += len(recs)
                for r in recs:
                    done.setdefault(r["run_id"], r)
    return [done[r[0]] for r in runs], n_now, len(runs) - len(pending), backend


def _q(values: Sequence[float], q: float) -> float | None:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return float(np.quantile(v, q)) if v.size else None


def summarise(records: list[dict], certificates: Mapping, scales: Sequence[float]) -> dict:
    """Per scale and subsystem: fractions and the ratio's distribution (module notes)."""
    out: dict = {"scales": {}, "assumption_limit_observed": {}}
    for sc in scales:
        rows = [r for r in records if r["scale"] == sc]
        entry: dict = {
            "runs": len(rows),
            "diverged": sum(r["status"] != "completed" for r in rows),
            "confirmed_on_every_step_log": sum(bool(r.get("confirmed")) for r in rows),
            "assumption_held_all": _frac([r.get("assumption_held") for r in rows]),
            "bound_broken_any": _frac([r.get("bound_broken") for r in rows]),
            "subsystems": {},
        }
        for s in SUBSYSTEMS:
            if f"{s}_bound_status" not in (rows[0] if rows else {}):
                continue
            ratio = [r[f"{s}_ratio_to_ultimate"] for r in rows]
            cert = certificates[s]
            entry["subsystems"][s] = {
                "assumption_held": _frac([r[f"{s}_assumption_held"] for r in rows]),
                "bound_held": _frac([r[f"{s}_bound_status"] == "held" for r in rows]),
                "bound_broken": _frac([r[f"{s}_bound_status"] == "broken" for r in rows]),
                "reached_on_time": _frac([r[f"{s}_reached_on_time"] for r in rows]),
                "ratio_median": _q(ratio, 0.5),
                "ratio_q1": _q(ratio, 0.25),
                "ratio_q3": _q(ratio, 0.75),
                "ratio_max": _q(ratio, 1.0),
                "zeta_ratio_median": _q([r[f"{s}_zeta_ratio"] for r in rows], 0.5),
                "zeta_bar_a_priori_ratio": cert.zeta_bar_at_scale(sc) / cert.zeta_bar,
            }
        out["scales"][repr(sc)] = entry
    for s in SUBSYSTEMS:
        failing = sorted({r["scale"] for r in records if r.get(f"{s}_assumption_held") is False})
        out["assumption_limit_observed"][s] = failing[0] if failing else None
    return out


def _frac(values) -> float | None:
    v = [bool(x) for x in values if x is not None]
    return sum(v) / len(v) if v else None
