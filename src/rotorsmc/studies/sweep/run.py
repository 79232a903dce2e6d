"""Running a sweep: chunks of runs in this process or on Dask, written as resumable parts.

:func:`run_sweep` sends chunks of runs to :func:`rotorsmc.batch.simulate_batch` in this
process, on a local Dask cluster or on an existing Dask scheduler, writes one Parquet part per
finished chunk (atomically), skips runs already written when started again on the same folder,
and ends with ``results.parquet`` (one row per run), ``summary.md`` and plots
(:mod:`rotorsmc.studies.sweep.summary`, :mod:`rotorsmc.studies.sweep.plots`).

The parts are the resumable state and go straight to ``DIR/parts/`` as the chunks finish;
the consolidated files (results, ``sweep.json``, summary, plots) are built in a fresh folder
beside ``DIR`` and swapped into place together (:func:`rotorsmc.io.atomic_directory`), so
they always describe one session. An interrupted or failed session writes the results so far
and its session (``"completed": false``), without summary or plots, unless ``DIR`` holds the
files of a session that completed: a complete result is never replaced by a partial one, so
those stay as they were and only the new parts are added. A process killed outright leaves the
consolidated files as they were, and only new parts.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import math
import os
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...compile_status import notice_if_compiling
from ...errors import ConfigError
from ...io import atomic_directory, atomic_write_bytes, remove_stale_temporaries, write_json
from ..paper.setup import plugin_files
from .expand import SweepRun, base_controllers, build_scenario, expand, run_seed, seed_text
from .plots import plot_sweep
from .spec import SweepSpec, axis_kind, digest, is_int, load_sweep
from .summary import write_summary

if TYPE_CHECKING:  # pragma: no cover
    from ...scenario import Scenario

IN_PROCESS_MAX_CHUNKS = 4
"""With ``workers=None``, sweeps of at most this many pending chunks run in this process."""

PARTS_DIR = "parts"
RESULTS_FILE = "results.parquet"
SUMMARY_FILE = "summary.md"
LOG_FILE = "sweep.json"
SWEEP_FILES = (RESULTS_FILE, SUMMARY_FILE, LOG_FILE, "boxplots.png", "vs_*.png")
"""The sweep's own files besides ``parts/``: a new session drops those it does not write."""

_DASK_RETRIES = 2

_LOG = logging.getLogger("rotorsmc.sweep")  # the logger name from before the split, kept

_KERNEL_LOCK = threading.Lock()


def _worker_threads() -> int | None:
    """Numba threads for one chunk: the Dask worker's thread count (1 in our LocalCluster)."""
    import numba

    try:
        from distributed import get_worker

        n = get_worker().state.nthreads
    except (ImportError, ValueError, AttributeError):
        return None
    return max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))


SWEEP_KERNEL_POLICY = "general"
"""How a sweep's (and an audit's) chunks are flown: the general kernel, one compile for every
chunk on every worker whatever its mix of controllers and disturbance readings (a kernel per
chunk's composition would compile once per distinct mix, on each worker)."""


def run_chunk(
    items: list[tuple[str, Scenario, np.random.SeedSequence]], on_worker: bool = False
) -> list[dict]:
    """Simulate one chunk; one record (run_id, status, status_code, t_end, message, metrics)
    per run.

    This is the task a Dask worker runs. Chunks that share a worker process take turns (a lock)
    and each uses as many numba threads as the worker has Dask threads, so a worker started
    with ``--nthreads N`` uses N cores without launching nested parallel kernels.
    """
    import numba

    from ...batch import simulate_batch

    # Always a thread count: a sweep flies many chunks, so its first one compiles the parallel
    # entry point rather than flying on one thread (batch.SERIAL_FIRST_BATCH_STEPS).
    threads = (_worker_threads() if on_worker else None) or numba.get_num_threads()
    with _KERNEL_LOCK:
        res = simulate_batch(
            [sc for _, sc, _ in items],
            seeds=[s for _, _, s in items],
            log_every=0,
            threads=threads,
            kernel_policy=SWEEP_KERNEL_POLICY,
        )
    return [
        {"run_id": rid, "status_code": int(code), **rec}
        for (rid, _, _), code, rec in zip(items, res.status_code, res.records(), strict=True)
    ]


def _column_type(name: str, kind: str):
    import pyarrow as pa

    if name in ("run_id", "controller", "seed", "status", "message") or kind in (
        "reading",
        "sensing",
    ):
        return pa.string()
    if name in ("replicate", "sample", "status_code") or kind == "seed":
        return pa.int64()
    return pa.float64()


def _rows_table(spec: SweepSpec, runs: list[SweepRun], records: list[dict]):
    """One Parquet table for a chunk: parameters, seed, status, t_end, message, metrics."""
    import pyarrow as pa

    by_id = {r["run_id"]: r for r in records}
    params = ["controller", *spec.axis_names, "replicate"] + (["sample"] if spec.samples else [])
    first = by_id[runs[0].run_id]
    metric_names = [
        k for k in first if k not in ("run_id", "status", "status_code", "t_end", "message")
    ]
    cols: dict[str, list] = {"run_id": [r.run_id for r in runs]}
    for n in params:
        cols[n] = [r.params.get(n) for r in runs]
    cols["seed"] = [seed_text(run_seed(spec, r)) for r in runs]
    for n in ("status", "status_code", "t_end", "message", *metric_names):
        cols[n] = [by_id[r.run_id][n] for r in runs]
    arrays = [pa.array(v, type=_column_type(n, axis_kind(n))) for n, v in cols.items()]
    meta = {"rotorsmc_sweep": json.dumps({"name": spec.name, "fingerprint": spec.fingerprint})}
    return pa.Table.from_arrays(arrays, names=list(cols)).replace_schema_metadata(meta)


def _write_part(parts: Path, table) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    ids = sorted(table.column("run_id").to_pylist())
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return atomic_write_bytes(parts / f"part-{digest(ids)}.parquet", sink.getvalue().to_pybytes())


def _part_files(parts: Path) -> list[Path]:
    return sorted(parts.glob("part-*.parquet")) if parts.is_dir() else []


def read_part_tables(parts: Path, meta_key: str, fingerprint: str, mismatch: str) -> list:
    """The finished parts in the folder ``parts`` (Arrow tables, their metadata dropped), each
    checked to be readable and stamped ``fingerprint`` under the metadata key ``meta_key``;
    ``mismatch`` is the one line for a folder of other results. Stale temporaries that a killed
    writer left are removed first. Shared by sweeps and audits."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    remove_stale_temporaries(parts)
    tables = []
    for f in _part_files(parts):
        try:
            t = pq.read_table(f)
        except (OSError, pa.ArrowException) as exc:
            raise ConfigError(
                str(f), "part", f"is not readable Parquet ({exc}); delete it to rerun its runs"
            ) from None
        meta = json.loads((t.schema.metadata or {}).get(meta_key.encode(), b"{}"))
        if meta.get("fingerprint") != fingerprint:
            raise ConfigError("--out", str(parts.parent), mismatch)
        tables.append(t.replace_schema_metadata(None))
    return tables


def _read_parts(spec: SweepSpec, parts: Path):
    """Every part in ``parts`` (one table), checked to belong to ``spec``'s fingerprint."""
    import pyarrow as pa

    tables = read_part_tables(
        parts,
        "rotorsmc_sweep",
        spec.fingerprint,
        "holds results of another sweep (different base scenario, [simulation] or seed, a "
        "data or plug-in file the base scenario reads has changed, or rotorsmc's code); "
        "choose another folder",
    )
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="default")


def _consolidate(spec: SweepSpec, out: Path, runs: list[SweepRun], dest: Path | None = None):
    """Write ``results.parquet`` into ``dest`` (default ``out``): this sweep's runs from the
    parts in ``out``, once each, in run order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = _read_parts(spec, out / PARTS_DIR)
    if table is None:
        return None
    order = {r.run_id: r.index for r in runs}
    ids = table.column("run_id").to_pylist()
    first: dict[str, int] = {}
    for i, rid in enumerate(ids):
        if rid in order and rid not in first:
            first[rid] = i
    if len(first) < sum(1 for rid in ids if rid in order):
        _LOG.warning("%s: some runs appear in more than one part; keeping the first", out)
    take = sorted(first.values(), key=lambda i: order[ids[i]])
    table = table.take(pa.array(take, type=pa.int64()))
    meta = {
        "rotorsmc_sweep": json.dumps(
            {
                "name": spec.name,
                "fingerprint": spec.fingerprint,
                "base": spec.base_source,
                "seed": spec.seed,
            }
        )
    }
    table = table.replace_schema_metadata(meta)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    atomic_write_bytes((dest or out) / RESULTS_FILE, sink.getvalue().to_pybytes())
    return table


def chunks_in_process(payloads: list[list]) -> Iterator[tuple[int, list[dict]]]:
    """Run the chunks here, one after another; yield (index, records) of each."""
    for i, items in enumerate(payloads):
        yield i, run_chunk(items)


@contextlib.contextmanager
def dask_client(workers: int | None, scheduler: str | None, n_chunks: int):
    """A Dask client: on ``scheduler``, or on a LocalCluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler)  # connect timeout: distributed.comm.timeouts.connect
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(
                "--scheduler", scheduler, f"no Dask scheduler answers there ({exc})"
            ) from None
        try:
            yield client, f"Dask scheduler {scheduler}"
        finally:
            client.close()
        return
    n = workers if workers else max(1, min(os.cpu_count() or 1, n_chunks))
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = Client(cluster)
    try:
        yield client, f"local Dask cluster, {n} worker processes"
    finally:
        client.close()
        cluster.close()


def upload_plugins(client, paths: list[str]) -> None:
    """Ship the plug-in files to the workers by Dask's own mechanism: the worker plug-in
    ``UploadFile`` that ``Client.upload_file`` registers (workers joining later get it too).
    Only its worker half: ``upload_file`` would also import the file on the scheduler, which
    for a local cluster runs in this process and would replace this process's module (and the
    classes of the runs it submits) with the uploaded copy."""
    from distributed.diagnostics.plugin import UploadFile

    for path in paths:
        client.register_plugin(UploadFile(path, load=True), name=f"rotorsmc-plugin-{path}")


def chunks_on_dask(
    client, payloads: list[list], keys: list[str]
) -> Iterator[tuple[int, list[dict]]]:
    """Submit the chunks (a bounded window in flight) and yield them as they complete.

    ``retries`` re-runs a chunk whose task failed; a chunk whose worker was lost is rescheduled
    by Dask itself.
    """
    from distributed import as_completed

    threads = max(1, sum(client.nthreads().values()))
    window = max(4, 2 * threads)
    index = {}
    pending = iter(range(len(payloads)))

    def submit(i: int):
        fut = client.submit(
            run_chunk, payloads[i], True, key=keys[i], retries=_DASK_RETRIES, pure=False
        )
        index[fut.key] = i
        return fut

    first = [submit(i) for i in itertools.islice(pending, window)]
    ac = as_completed(first)
    in_flight = set(first)
    try:
        for fut in ac:
            in_flight.discard(fut)
            records = fut.result()
            nxt = next(pending, None)
            if nxt is not None:
                new = submit(nxt)
                in_flight.add(new)
                ac.add(new)
            yield index[fut.key], records
    finally:
        if in_flight:
            client.cancel(list(in_flight))


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    ``table`` is the content of ``results.parquet`` (a ``pyarrow.Table``, one row per run in
    :func:`expand` order); ``n_skipped`` runs were found done in the folder, ``n_executed`` ran
    in this call on ``backend`` in ``wall_s`` seconds (from starting the backend, a local
    cluster included, to the last chunk written); ``files`` are the files written.
    """

    spec: SweepSpec
    out: Path
    table: object
    n_runs: int
    n_skipped: int
    n_executed: int
    backend: str
    wall_s: float
    files: tuple[Path, ...]

    @property
    def runs_per_minute(self) -> float:
        return 60.0 * self.n_executed / self.wall_s if self.wall_s > 0 else math.nan

    def column(self, name: str) -> np.ndarray:
        """One column of the results as a numpy array."""
        return np.asarray(self.table.column(name).to_pylist())

    def records(self) -> list[dict]:
        """The rows of the results as dicts."""
        return self.table.to_pylist()


def _session_log(out: Path, spec: SweepSpec, session: dict, dest: Path | None = None) -> None:
    """Write ``sweep.json`` into ``dest`` (default ``out``): ``out``'s sessions and this one."""
    path = out / LOG_FILE
    sessions = []
    with contextlib.suppress(OSError, ValueError, KeyError):
        sessions = list(json.loads(path.read_text())["sessions"])
    doc = {
        "name": spec.name,
        "description": spec.description,
        "base": spec.base_source,
        "seed": spec.seed,
        "fingerprint": spec.fingerprint,
        "chunk_size": spec.chunk_size,
        "axes": list(spec.axis_names),
        "sessions": [*sessions, session],
    }
    write_json((dest or out) / LOG_FILE, doc)


def _complete_result(out: Path) -> bool:
    """Whether ``out`` holds the files of a sweep session that completed."""
    try:
        sessions = json.loads((out / LOG_FILE).read_text())["sessions"]
        return bool(sessions[-1]["completed"]) and (out / RESULTS_FILE).is_file()
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        return False


def _complete_outputs(spec: SweepSpec, out: Path, runs: list[SweepRun]):
    """``(table, files)`` of the completed session in ``out`` when it holds exactly ``runs``
    of ``spec`` (results, log, summary and plots as it wrote them), else ``None``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not (_complete_result(out) and (out / SUMMARY_FILE).is_file()):
        return None
    try:
        table = pq.read_table(out / RESULTS_FILE)
    except (OSError, pa.ArrowException):
        return None
    meta = json.loads((table.schema.metadata or {}).get(b"rotorsmc_sweep", b"{}"))
    if meta.get("fingerprint") != spec.fingerprint:
        return None
    if table.column("run_id").to_pylist() != [r.run_id for r in runs]:
        return None
    files = [out / RESULTS_FILE, out / LOG_FILE, out / SUMMARY_FILE, out / "boxplots.png"]
    files += sorted(out.glob("vs_*.png"))
    return table, tuple(files)


def _write_outputs(
    spec: SweepSpec, out: Path, runs: list[SweepRun], session: dict, summaries: bool
) -> tuple[object, tuple[Path, ...]]:
    """Build results, session log and (``summaries``) summary and plots beside ``out`` and
    swap them into place (``parts/`` and the user's files are moved into the new folder);
    (the results table, the files written)."""
    with atomic_directory(out, owned=SWEEP_FILES) as work:
        table = _consolidate(spec, out, runs, work)
        _session_log(out, spec, session, work)
        files = [work / RESULTS_FILE, work / LOG_FILE]
        if summaries:
            files.append(write_summary(spec, table, work / SUMMARY_FILE))
            files.extend(plot_sweep(spec, table, work))
    return table, tuple(out / f.relative_to(work) for f in files)


def run_sweep(
    sweep: str | Path | SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
    summaries: bool = True,
    keep_complete: bool = False,
) -> SweepResult:
    """Run a sweep into the folder ``out``, skipping the runs already there.

    Parameters
    ----------
    sweep
        A sweep TOML path or a :class:`SweepSpec`.
    out
        Output folder: ``parts/`` (one Parquet file per finished chunk, written as it
        finishes), ``results.parquet``, ``summary.md``, plots and ``sweep.json`` (the
        sessions, with their run rates), these swapped into place together at the end (module
        docstring; entries of ``out`` that are not the sweep's are kept).
    workers
        ``0``: run in this process (numba threads over the runs of a chunk). ``N > 0``: a local
        Dask cluster of N single-threaded worker processes. ``None``: in this process for
        small sweeps (at most :data:`IN_PROCESS_MAX_CHUNKS` chunks to run), else a local
        cluster with one worker per core.
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``); excludes ``workers``.
    progress
        Show a progress bar (runs done, runs per second, time left) when stderr is a terminal.
    on_chunk
        Called as ``on_chunk(runs_done, runs_total)`` after each chunk is written.
    summaries
        Write ``summary.md`` and the plots at the end (``results.parquet`` is always written).
    keep_complete
        When no run is left to do and ``out`` holds a completed session's files of exactly
        these runs, return them as they are: nothing is rewritten and no session is added
        (a study that reruns its sweeps to resume does not redraw the finished ones).

    Returns
    -------
    SweepResult
        The whole sweep's results (also those of earlier sessions).
    """
    from tqdm import tqdm

    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if workers is not None and (not is_int(workers) or workers < 0):
        raise ConfigError("--workers", workers, "must be an integer >= 0")
    spec = sweep if isinstance(sweep, SweepSpec) else load_sweep(sweep)
    out = Path(out)
    runs = expand(spec)
    existing = _read_parts(spec, out / PARTS_DIR)
    done = set(existing.column("run_id").to_pylist()) if existing is not None else set()
    pending = [r for r in runs if r.run_id not in done]
    n_skipped = len(runs) - len(pending)
    if keep_complete and not pending and summaries:
        kept = _complete_outputs(spec, out, runs)
        if kept is not None:
            return SweepResult(spec, out, kept[0], len(runs), n_skipped, 0, "none", 0.0, kept[1])
    controllers = base_controllers(spec) if pending else {}
    # Build (and so validate) every scenario before anything runs.
    items = [(r.run_id, build_scenario(spec, r, controllers), run_seed(spec, r)) for r in pending]
    cs = spec.chunk_size
    chunks = [pending[i : i + cs] for i in range(0, len(pending), cs)]
    payloads = [items[i : i + cs] for i in range(0, len(items), cs)]
    token = uuid.uuid4().hex[:8]  # chunk keys unique per session, also on a shared cluster
    keys = [f"rotorsmc-sweep-{token}-{digest([r.run_id for r in c])}" for c in chunks]
    if scheduler is not None:
        use_dask = True
    elif workers is None:
        use_dask = len(chunks) > IN_PROCESS_MAX_CHUNKS
    else:
        use_dask = workers > 0
    out.mkdir(parents=True, exist_ok=True)
    # --out and the file are valid by now
    notice_if_compiling(kernels=("batch",), kernel_policy=SWEEP_KERNEL_POLICY)
    backend = "in-process"
    executed = 0
    started = time.time()
    t0 = time.perf_counter()
    bar = tqdm(
        total=len(runs),
        initial=n_skipped,
        unit="run",
        desc=spec.name,
        disable=None if progress else True,
        dynamic_ncols=True,
        file=sys.stderr,
    )
    finished = False
    try:
        with contextlib.ExitStack() as stack:
            if use_dask and chunks:
                client, backend = stack.enter_context(dask_client(workers, scheduler, len(chunks)))
                # The users' plug-in files reach the workers by Dask's own mechanism: a run's
                # plug-ins are its base's (reference, signals, estimator) and its controller's.
                upload_plugins(client, plugin_files([spec.base, *controllers.values()]))
                results = chunks_on_dask(client, payloads, keys)
            else:
                results = chunks_in_process(payloads)
            stack.callback(getattr(results, "close", lambda: None))
            for i, records in results:
                _write_part(out / PARTS_DIR, _rows_table(spec, chunks[i], records))
                executed += len(chunks[i])
                bar.update(len(chunks[i]))
                if on_chunk is not None:
                    on_chunk(n_skipped + executed, len(runs))
        finished = True
    finally:
        bar.close()
        wall = time.perf_counter() - t0
        session = {
            "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(started)),
            "backend": backend,
            "runs_executed": executed,
            "runs_skipped": n_skipped,
            "wall_s": round(wall, 3),
            "completed": finished,
            "runs_per_minute": round(60.0 * executed / wall, 1) if wall > 0 else None,
        }
        if finished:
            table, files = _write_outputs(spec, out, runs, session, summaries)
        elif not _complete_result(out):
            # Keep what finished readable even when interrupted (the results so far and the
            # session, marked not completed; no summary or plots); never mask the interruption.
            # A complete earlier result is never replaced by a partial one: then only the
            # new parts are added (in parts/, where a rerun finds them).
            with contextlib.suppress(Exception):
                _write_outputs(spec, out, runs, session, summaries=False)
    return SweepResult(spec, out, table, len(runs), n_skipped, executed, backend, wall, files)
