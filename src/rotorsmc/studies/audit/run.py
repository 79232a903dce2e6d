"""The reproduction audit's search: which reading of the paper's unstated choices reproduces
its Table 3 (``rotorsmc audit paper --out DIR``).

The search is deterministic for given options, so that a rerun on the same folder retraces it
and finds every run it needs already done:

1. **Space-filling**: the project's reading (when it lies in the space) and a Latin hypercube
   (``scipy.stats.qmc.LatinHypercube``, seeded) over the searched choices, discrete ones by
   equal strata of their coordinate; :data:`FILL_FRACTION` of the budget, evaluated as one
   batch.
2. **Refinement**, from the best reading of the sample whose discrete values have not been
   refined yet, until the budget is spent: a discrete neighbourhood step (every reading that
   changes one discrete choice, one batch; move to the best if it is better) alternated with
   ``scipy.optimize``'s bounded Powell over the continuous choices (in the unit cube,
   log-scaled where the choice is; at most :data:`POWELL_EVALS_PER_CHOICE` candidates per
   choice), until neither improves; then the next start.

A *candidate* is one simulated reading; it is flown by PD, ISMC and the paper's RC over seeds
0 .. K-1 (the same seeds for every candidate and controller: common random numbers, so the
search compares readings, not draws) and scored by :mod:`rotorsmc.studies.audit.score` under
every value of the scoring choices; its objective is its best scoring variant. The budget
counts distinct candidates. Runs go to :func:`rotorsmc.studies.sweep.run.run_chunk` in chunks,
in this process or on Dask (a local cluster by default, a scheduler by address), and each
finished chunk is written at once to ``DIR/parts/`` (a whole file or none): a rerun on the
same folder skips every run already there, so an interrupted audit (Ctrl-C, ``kill -9``)
resumed evaluates every candidate once. The consolidated files
(:mod:`rotorsmc.studies.audit.report`) are built beside DIR and swapped into place at the end.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import sys
import time
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import ConfigError
from ...validation import check_allocation
from ..sweep.spec import digest
from .score import CELLS, RUN_METRICS, TABLE3_ROWS, ReadingScore, paper_table, score_reading
from .space import (
    AUDIT_CONTROLLERS,
    AuditSpace,
    candidate_id,
    make_space,
    reading_scenario,
)

DEFAULT_BUDGET = 400
"""Candidates (simulated readings) the default audit evaluates, space-filling and refinement."""

DEFAULT_SEEDS = 10
"""Seeds each candidate is flown with (its cells are the medians over them)."""

RUN_ITEM_BYTES = 8192
"""Memory one run of a stage takes while the stage is laid out and flown (its scenario,
about 4 kB measured with tracemalloc, and its record): what ``--budget`` is checked with."""

FILL_FRACTION = 0.4
"""Share of the budget spent on the space-filling sample."""

FAILED_OBJECTIVE = 10.0
"""What the search minimises for a failed reading, plus its fraction of diverged runs: only a
rank (behind every score, fewer divergences first), never reported as a score."""

POWELL_XTOL = 5e-3
"""Powell's tolerance on the continuous choices, in the unit cube (a 0.5 % share of a range)."""

POWELL_FTOL = 1e-3
"""Powell's relative tolerance on the score: finer gains are far below the seeds' spread of
the score and would spend the budget on one start."""

POWELL_EVALS_PER_CHOICE = 12
"""At most this many candidates per continuous choice in one Powell run, so that the budget
reaches several starts."""

MAX_CHUNK_RUNS = 16
"""At most this many runs per chunk (one batch call, one part file)."""

PARTS_DIR = "parts"
AUDIT_FORMAT = 1
"""Version of the parts' layout; part files of another version are refused."""


@dataclass(frozen=True)
class AuditOptions:
    """What the audit explores and against what.

    Parameters
    ----------
    budget
        Distinct candidates evaluated in all (>= 1).
    seeds
        Seeds per candidate, K (>= 1): seeds 0 .. K-1.
    duration
        Simulated time, s (default: the paper scenario's 100 s).
    space
        The choices and their explored values (:func:`rotorsmc.studies.audit.space.make_space`).
    target
        The twelve cells to reproduce, ``{(controller, criterion): value}`` (default: the
        paper's Table 3, :data:`rotorsmc.metrics.PAPER_TABLE3`).
    target_name
        How the outputs name the target.
    search_seed
        Seed of the Latin hypercube (>= 0).
    """

    budget: int = DEFAULT_BUDGET
    seeds: int = DEFAULT_SEEDS
    duration: float | None = None
    space: AuditSpace = field(default_factory=make_space)
    target: Mapping | None = None
    target_name: str = "the paper's Table 3"
    search_seed: int = 0

    def __post_init__(self) -> None:
        for name, v in (("budget", self.budget), ("seeds", self.seeds)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ConfigError(f"--{name}", v, "must be an integer >= 1")
        stage = round(self.budget * FILL_FRACTION) * self.seeds * len(TABLE3_ROWS)
        check_allocation(
            "--budget",
            self.budget,
            stage * RUN_ITEM_BYTES,
            f"{stage:.3g} runs of the space-filling stage, held at once",
            "give a smaller --budget (or fewer --seeds)",
        )
        s = self.search_seed
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ConfigError("search_seed", s, "must be an integer >= 0")
        if self.duration is not None:
            d = self.duration
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not d > 0:
                raise ConfigError("--duration", d, "must be a number of seconds > 0")
        if self.target is not None:
            for k in CELLS:
                v = self.target.get(k) if isinstance(self.target, Mapping) else None
                if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise ConfigError("target", k, "every Table 3 cell must be a number > 0")

    @property
    def target_cells(self) -> dict:
        return dict(self.target) if self.target is not None else paper_table()

    @property
    def seed_list(self) -> tuple[int, ...]:
        return tuple(range(int(self.seeds)))


def audit_base(duration: float | None = None):
    """The paper scenario (``scenarios/paper.toml``) the readings are applied to."""
    from ...scenario import load_scenario, paper_scenario_path

    base = load_scenario(paper_scenario_path())
    if duration is not None:
        base = base.replace(duration=float(duration))
    return base


def reading_table(reading: Mapping, *, seeds: int = DEFAULT_SEEDS, duration=None) -> dict:
    """The twelve cells rotorsmc gives for one full reading (simulated and scoring choices),
    medians over seeds 0 .. seeds-1: a synthetic "paper table" for a planted reading."""
    from ...batch import simulate_batch
    from ..sweep.run import SWEEP_KERNEL_POLICY

    base = audit_base(duration)
    sim = {k: v for k, v in reading.items() if k != "error_total"}
    seed_list = list(range(seeds))
    scs = [reading_scenario(base, sim, c) for c in AUDIT_CONTROLLERS for _ in seed_list]
    import numba

    res = simulate_batch(
        scs,
        seeds=seed_list * len(AUDIT_CONTROLLERS),
        log_every=0,
        threads=numba.get_num_threads(),  # many batches: compile the parallel entry point
        kernel_policy=SWEEP_KERNEL_POLICY,
    )
    runs = {
        (c, s): rec
        for (c, s), rec in zip(
            itertools.product(AUDIT_CONTROLLERS, seed_list), res.records(), strict=True
        )
    }
    sc = score_reading("", reading, runs, seed_list, {k: 1.0 for k in CELLS}, base.vehicle.mass)
    if not sc.completed:
        raise ConfigError("reading", dict(reading), "a run of it diverges: no table to plant")
    return sc.cells


def fingerprint(base, seeds: int, source: Path | None = None) -> str:
    """What every run of a folder shares: the base scenario (every parameter, the text of its
    file ``source`` and the contents of the data and plug-in files it reads) and the parts'
    layout. A folder of another key is refused, never reused."""
    from ...inputs import code_stamp, file_digest, inputs_digest

    key = {
        "code": code_stamp(),
        "format": AUDIT_FORMAT,
        "base": base.name,
        "parameters": digest(repr(base)),  # every parameter (a frozen dataclass's repr)
        "duration": base.duration,
        "step": base.step,
        "integrator": base.integrator,
    }
    if source is not None:
        key["source"] = file_digest(source)
    inputs = inputs_digest(base)
    if inputs:
        key["inputs"] = inputs
    return digest(key)


def run_key(cid: str, controller: str, seed: int) -> str:
    return f"{cid}-{controller}-{seed}"


# ------------------------------------------------------------------------ parts and runs


class _Parts:
    """The finished runs of a folder: read on start, appended chunk by chunk."""

    def __init__(self, out: Path, fp: str, token: str) -> None:
        self.dir = out / PARTS_DIR
        self.fp = fp
        self.token = token
        self.records: dict[str, dict] = {}

    def load(self) -> None:
        from ..sweep.run import read_part_tables

        tables = read_part_tables(
            self.dir,
            "rotorsmc_audit",
            self.fp,
            "holds runs of another audit (other duration or layout, or the base scenario, a "
            "file it reads or rotorsmc's code has changed); choose another folder",
        )
        for t in tables:
            for rec in t.to_pylist():
                self.records.setdefault(rec["run_id"], rec)

    def write(self, records: list[dict]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        from ...io import atomic_write_bytes

        self.dir.mkdir(parents=True, exist_ok=True)
        cols = ["run_id", "candidate_id", "reading", "controller", "seed", "status", "t_end"]
        data = {c: [r[c] for r in records] for c in cols}
        for m in RUN_METRICS:
            data[m] = [float(r[m]) for r in records]
        types = {"seed": pa.int64(), "t_end": pa.float64()}
        arrays = [
            pa.array(v, type=types.get(n, pa.float64() if n in RUN_METRICS else pa.string()))
            for n, v in data.items()
        ]
        meta = {"rotorsmc_audit": json.dumps({"fingerprint": self.fp, "session": self.token})}
        table = pa.Table.from_arrays(arrays, names=list(data)).replace_schema_metadata(meta)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        name = f"part-{digest(sorted(data['run_id']))}.parquet"
        atomic_write_bytes(self.dir / name, sink.getvalue().to_pybytes())
        for r in records:
            self.records.setdefault(r["run_id"], {k: r[k] for k in (*cols, *RUN_METRICS)})


class _Executor:
    """Runs chunks in this process or on Dask, writing each finished chunk as a part."""

    def __init__(self, parts: _Parts, workers: int | None, scheduler: str | None) -> None:
        self.parts = parts
        self.workers = workers
        self.scheduler = scheduler
        self.stack = contextlib.ExitStack()
        self.client = None
        self.backend = "in-process"
        self.executed = 0

    def __enter__(self) -> _Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.stack.close()

    def _use_dask(self) -> bool:
        return self.scheduler is not None or self.workers != 0

    def _threads(self) -> int:
        if self.client is not None:
            return max(1, sum(self.client.nthreads().values()))
        import numba

        return max(1, numba.get_num_threads())

    def run(self, items: list[tuple[str, object, int, dict]]) -> None:
        """Simulate ``items`` (run_id, scenario, seed, row fields) and write them as parts."""
        from ..sweep.run import chunks_in_process, chunks_on_dask, dask_client

        if not items:
            return
        if self._use_dask() and self.client is None:
            n = self.workers if self.workers else (os.cpu_count() or 1)
            self.client, self.backend = self.stack.enter_context(
                dask_client(self.workers, self.scheduler, n)
            )
        size = max(1, min(MAX_CHUNK_RUNS, math.ceil(len(items) / self._threads())))
        chunks = [items[i : i + size] for i in range(0, len(items), size)]
        payloads = [[(rid, sc, seed) for rid, sc, seed, _ in c] for c in chunks]
        if self.client is not None:
            token = uuid.uuid4().hex[:8]
            keys = [f"rotorsmc-audit-{token}-{digest([p[0] for p in c])}" for c in payloads]
            results = chunks_on_dask(self.client, payloads, keys)
        else:
            results = chunks_in_process(payloads)
        try:
            for i, records in results:
                rows = [
                    {**fields, **rec}
                    for (_, _, _, fields), rec in zip(chunks[i], records, strict=True)
                ]
                self.parts.write(rows)
                self.executed += len(rows)
        finally:
            results.close()


# -------------------------------------------------------------------------------- search


class _Exhausted(Exception):
    """The budget is spent (raised inside the optimiser's objective)."""


@dataclass
class Candidate:
    """A simulated reading, its stage of the search and its scores (one per scoring variant)."""

    id: str
    reading: dict
    stage: str
    order: int
    scores: tuple[ReadingScore, ...]

    @property
    def best(self) -> ReadingScore:
        done = [s for s in self.scores if s.completed]
        if done:
            return min(done, key=lambda s: s.score)
        return self.scores[0]

    @property
    def objective(self) -> float:
        b = self.best
        if b.completed:
            return float(b.score)
        return FAILED_OBJECTIVE + b.n_diverged / b.n_runs


class _Search:
    def __init__(self, options: AuditOptions, executor: _Executor, parts: _Parts, bar) -> None:
        self.options = options
        self.space = options.space
        self.base = audit_base(options.duration)
        self.seeds = options.seed_list
        self.target = options.target_cells
        self.executor = executor
        self.parts = parts
        self.bar = bar
        self.candidates: dict[str, Candidate] = {}
        self.refined: set[tuple] = set()
        self.reused = 0
        self.variants = [
            dict(zip([c.name for c in self.space.scoring], vals, strict=True))
            for vals in itertools.product(*(c.values for c in self.space.scoring))
        ]

    @property
    def remaining(self) -> int:
        return int(self.options.budget) - len(self.candidates)

    def discrete_key(self, reading: Mapping) -> tuple:
        return tuple(reading[c.name] for c in self.space.searched if not c.continuous)

    def evaluate(self, readings: Sequence[dict], stage: str) -> list[Candidate]:
        """The candidates of ``readings`` (new ones flown, within the budget), in order."""
        readings = [self.space.canonical(r) for r in readings]
        new: dict[str, dict] = {}
        for r in readings:
            cid = candidate_id(r)
            if cid not in self.candidates and cid not in new:
                if len(new) >= self.remaining:
                    break
                new[cid] = r
        items = []
        for cid, r in new.items():
            text = json.dumps(r, sort_keys=True)
            for c in TABLE3_ROWS:
                for s in self.seeds:
                    rid = run_key(cid, c, s)
                    if rid in self.parts.records:
                        self.reused += 1
                        continue
                    fields = {
                        "run_id": rid,
                        "candidate_id": cid,
                        "reading": text,
                        "controller": c,
                        "seed": s,
                    }
                    items.append((rid, reading_scenario(self.base, r, c), s, fields))
        self.executor.run(items)
        for cid, r in new.items():
            runs = {(c, s): self.parts.records[run_key(cid, c, s)] for c in TABLE3_ROWS
                    for s in self.seeds}  # fmt: skip
            scores = tuple(
                score_reading(
                    cid, {**r, **v}, runs, self.seeds, self.target, self.base.vehicle.mass
                )
                for v in self.variants
            )
            self.candidates[cid] = Candidate(cid, dict(r), stage, len(self.candidates), scores)
        if new:
            self.bar.update(len(new))
        return [self.candidates[candidate_id(r)] for r in readings
                if candidate_id(r) in self.candidates]  # fmt: skip

    def ranked(self) -> list[Candidate]:
        return sorted(self.candidates.values(), key=lambda c: (c.objective, c.order))

    # --- stages

    def fill(self) -> None:
        from scipy.stats import qmc

        n = max(1, min(int(self.options.budget), round(self.options.budget * FILL_FRACTION)))
        readings = []
        default = self.space.default_reading()
        if default is not None:
            readings.append(default)
        d = len(self.space.searched)
        if d == 0:
            readings.append(self.space.from_unit([]))
        else:
            sampler = qmc.LatinHypercube(d=d, rng=int(self.options.search_seed))
            for u in sampler.random(n):
                readings.append(self.space.from_unit(list(u)))
        self.evaluate(readings[:n] if len(readings) > n else readings, "space-filling")

    def discrete_step(self, x: Candidate) -> Candidate:
        """The best reading that changes one discrete choice of ``x``, if better than ``x``."""
        neighbours = []
        for c in self.space.searched:
            if c.continuous:
                continue
            for v in c.values:
                if v != x.reading[c.name]:
                    neighbours.append({**x.reading, c.name: v})
        found = self.evaluate(neighbours, "refinement (discrete)")
        best = min(found, key=lambda c: (c.objective, c.order), default=x)
        return best if best.objective < x.objective else x

    def continuous_step(self, x: Candidate) -> Candidate:
        """Powell over the continuous choices from ``x``, discrete ones fixed."""
        from scipy.optimize import minimize

        conts = [c for c in self.space.searched if c.continuous]
        if not conts or self.remaining <= 0:
            return x
        best = [x]

        def objective(u: np.ndarray) -> float:
            r = dict(x.reading)
            for c, ui in zip(conts, u, strict=True):
                r[c.name] = c.from_unit(float(ui))
            if candidate_id(r) not in self.candidates and self.remaining <= 0:
                raise _Exhausted
            cand = self.evaluate([r], "refinement (continuous)")[0]
            if cand.objective < best[0].objective:
                best[0] = cand
            return cand.objective

        x0 = [min(max(c.to_unit(x.reading[c.name]), 0.0), 1.0) for c in conts]
        with contextlib.suppress(_Exhausted):
            minimize(
                objective,
                x0,
                method="Powell",
                bounds=[(0.0, 1.0)] * len(conts),
                options={
                    "xtol": POWELL_XTOL,
                    "ftol": POWELL_FTOL,
                    "maxfev": POWELL_EVALS_PER_CHOICE * len(conts),
                },
            )
        return best[0]

    def refine(self) -> None:
        while self.remaining > 0:
            # Starts from the space-filling sample first (distinct basins; the neighbours a
            # refinement visits are near copies of its own start), then from anything left.
            ranked = sorted(self.ranked(), key=lambda c: c.stage != "space-filling")
            start = next(
                (c for c in ranked if self.discrete_key(c.reading) not in self.refined),
                None,
            )
            if start is None:
                return
            x = start
            self.refined.add(self.discrete_key(x.reading))
            while self.remaining > 0:
                y = self.discrete_step(x)
                self.refined.add(self.discrete_key(y.reading))
                z = self.continuous_step(y)
                if z.objective < x.objective:
                    x = z
                else:
                    break


# ------------------------------------------------------------------------------- result


@dataclass(frozen=True)
class AuditResult:
    """Outcome of :func:`run_audit`.

    ``candidates`` are in the order evaluated; ``best`` is the best scoring variant of the best
    candidate; ``runs_executed`` ran in this call, ``runs_reused`` were found in ``parts/``.
    """

    out: Path
    options: AuditOptions
    candidates: tuple[Candidate, ...]
    best: ReadingScore
    backend: str
    runs_executed: int
    runs_reused: int
    wall_s: float
    files: Mapping[str, Path] = field(default_factory=dict)

    @property
    def reproduced(self) -> bool:
        from .score import REPRODUCED_FACTOR

        return self.best.completed and self.best.worst_factor <= REPRODUCED_FACTOR


def run_audit(
    out: str | Path,
    options: AuditOptions | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> AuditResult:
    """Search the readings of ``options.space`` for ``options.target`` into the folder ``out``.

    Parameters
    ----------
    out
        Output folder: ``parts/`` (the finished runs, written as they finish; a rerun skips
        them), then ``audit.parquet``, ``audit.md``, ``audit.json``, ``best.toml`` and
        ``figures/`` built beside it and swapped into place together.
    options
        :class:`AuditOptions` (default: the paper's Table 3, the default space and budget).
    workers
        ``0``: in this process; ``N``: a local Dask cluster of N single-threaded worker
        processes; ``None``: a local cluster with one worker per core.
    scheduler
        Address of a running Dask scheduler; excludes ``workers``.
    progress
        A progress bar of candidates on stderr (a terminal only).
    """
    from tqdm import tqdm

    from ...compile_status import notice_if_compiling
    from ...io import atomic_directory
    from ..sweep.run import SWEEP_KERNEL_POLICY
    from .report import AUDIT_FILES, write_audit_files

    options = options or AuditOptions()
    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if workers is not None and (isinstance(workers, bool) or workers < 0):
        raise ConfigError("--workers", workers, "must be an integer >= 0")
    t0 = time.perf_counter()
    out = Path(out)
    base = audit_base(options.duration)
    token = uuid.uuid4().hex[:8]
    from ...scenario import paper_scenario_path

    parts = _Parts(out, fingerprint(base, options.seeds, paper_scenario_path()), token)
    parts.load()
    out.mkdir(parents=True, exist_ok=True)
    notice_if_compiling(kernels=("batch",), kernel_policy=SWEEP_KERNEL_POLICY)
    bar = tqdm(
        total=int(options.budget),
        unit="reading",
        desc="audit",
        disable=None if progress else True,
        dynamic_ncols=True,
        file=sys.stderr,
    )
    with _Executor(parts, workers, scheduler) as ex, contextlib.closing(bar):
        search = _Search(options, ex, parts, bar)
        search.fill()
        search.refine()
        backend, executed = ex.backend, ex.executed
    ranked = search.ranked()
    best = ranked[0].best
    wall = time.perf_counter() - t0
    result = AuditResult(
        out=out,
        options=options,
        candidates=tuple(sorted(search.candidates.values(), key=lambda c: c.order)),
        best=best,
        backend=backend,
        runs_executed=executed,
        runs_reused=search.reused,
        wall_s=wall,
    )
    records = {(r["candidate_id"], r["controller"], int(r["seed"])): r
               for r in parts.records.values()}  # fmt: skip
    with atomic_directory(out, owned=AUDIT_FILES) as work:
        files = write_audit_files(work, result, base, records)
    return AuditResult(
        **{**result.__dict__, "files": {k: out / p.relative_to(work) for k, p in files.items()}}
    )
