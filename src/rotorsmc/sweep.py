"""Sweeps: many runs of one base scenario over a grid and/or random samples of parameters.

A sweep file (TOML) names a base scenario and the axes to vary; :func:`load_sweep` validates it
as strictly as a scenario (unknown key or axis, empty list, wrong type, bad range: one
:class:`~rotorsmc.errors.ConfigError` naming the field). :func:`expand` turns it into a
deterministic list of :class:`SweepRun`, each with a stable ``run_id`` (a hash of its
parameters) and a disturbance seed that is a pure function of the root seed and the run's
replicate and sample indices. :func:`run_sweep` sends chunks of runs to
:func:`rotorsmc.batch.simulate_batch` in this process, on a local Dask cluster or on an existing
Dask scheduler, writes one Parquet part per finished chunk (atomically), skips runs already
written when started again on the same folder, and ends with ``results.parquet`` (one row per
run), ``summary.md`` and plots. The file format and the outputs are described in
``docs/sweeps.md``.

Common random numbers: the disturbance realisation of a run depends only on the root seed and
its ``(replicate, sample)`` indices, never on the controller, the disturbance scale or the
parameter errors, so every controller meets the same disturbances at every grid point and their
differences are paired, not noise.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import threading
import time
import tomllib
import uuid
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .controllers import ISMC, ISMC_KIND, PD, PD_KIND, RC_KIND, Controller, RobustController
from .conventions import STATE_NAMES, SUBSYSTEMS
from .disturbance import RANDOM_READINGS, Disturbances, Sawtooth, paper_disturbances
from .errors import ConfigError
from .io import atomic_write_bytes, write_json
from .metrics import N_ACC, summarize
from .scenario import CONTROLLER_NAMES, Scenario, Uncertainty, load_scenario
from .validation import table_keys as _check_keys

SWEEP_KEYS = (
    "name",
    "description",
    "base",
    "seed",
    "chunk_size",
    "simulation",
    "grid",
    "random",
    "summary",
)
"""Top-level keys of a sweep file."""

SIMULATION_KEYS = ("duration", "step", "integrator")
"""Keys of a sweep's ``[simulation]`` section (overrides of the base scenario)."""

GAIN_PARAMETERS = {
    "pd": ("kp", "kd"),
    "ismc": ("kp", "kd", "G1", "G2", "rho"),
    "rc": ("R", "K1", "K2", "K3", "rho"),
}
"""Gain axes ``<kind>.<parameter>_<subsystems>``: the parameters of each controller kind."""

SUBSYSTEM_GROUPS = {**{s: (s,) for s in SUBSYSTEMS}, "angles": ("phi", "theta", "psi")}
"""The ``<subsystems>`` suffix of a gain axis: one subsystem, or ``angles`` for φ, θ, ψ."""

_GAIN_KIND = {"pd": PD_KIND, "ismc": ISMC_KIND, "rc": RC_KIND}

GRID_ONLY_AXES = ("controller", "disturbance_reading", "disturbance_seed", "replicate")
"""Axes that take a list (or, for ``replicate``, a count) and cannot be sampled at random."""

NUMERIC_AXES = ("disturbance_scale", "mass_error", "inertia_error")
"""Numeric axes besides ``initial_offset.<state>`` and the gain axes."""

DEFAULT_SUMMARY_METRICS = ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions")
"""Metrics summarised in ``summary.md`` and plotted, unless ``[summary] metrics`` says others."""

METRIC_NAMES = tuple(summarize(np.zeros(N_ACC), 1.0))
"""Every metric a run reports (rotor peaks aside), i.e. the valid ``[summary] metrics``."""

DEFAULT_CHUNK_SIZE = 16
IN_PROCESS_MAX_CHUNKS = 4
"""With ``workers=None``, sweeps of at most this many pending chunks run in this process."""

PARTS_DIR = "parts"
RESULTS_FILE = "results.parquet"
SUMMARY_FILE = "summary.md"
LOG_FILE = "sweep.json"
MAX_EXACT_GROUPS = 12
"""A numeric axis with more distinct values than this is summarised in equal-width bins."""
N_BINS = 5

_DASK_RETRIES = 2
_LOG = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- the sweep spec


@dataclass(frozen=True)
class GridAxis:
    """One grid axis: the run list is the product of every grid axis's ``values``."""

    name: str
    values: tuple


@dataclass(frozen=True)
class RandomAxis:
    """One random axis: sample ``j`` draws a value uniformly from ``[low, high]``."""

    name: str
    low: float
    high: float


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (see ``docs/sweeps.md`` for the file format).

    Parameters
    ----------
    name, description
        Labels of the sweep.
    base
        The base scenario with the ``[simulation]`` overrides applied.
    base_source
        Where ``base`` came from (``"paper"`` or a path).
    seed
        Root seed: run seeds and random samples are spawned from ``SeedSequence(seed)``.
    chunk_size
        Runs per batch call (one Parquet part per chunk).
    grid, replicate
        Grid axes and the number of disturbance realisations per grid point.
    random, samples
        Random axes and the number of samples (each sample is combined with the whole grid).
    summary_metrics
        Metrics of ``summary.md`` and the plots.
    fingerprint
        Hash of the base scenario file, the ``[simulation]`` overrides and the root seed: the
        results in an output folder belong to one fingerprint.
    """

    name: str
    base: Scenario
    base_source: str
    seed: int = 0
    chunk_size: int = DEFAULT_CHUNK_SIZE
    grid: tuple[GridAxis, ...] = ()
    replicate: int = 1
    random: tuple[RandomAxis, ...] = ()
    samples: int = 0
    summary_metrics: tuple[str, ...] = DEFAULT_SUMMARY_METRICS
    description: str = ""
    fingerprint: str = ""

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Names of the swept parameters (grid, then random), without replicate/sample."""
        return tuple(a.name for a in self.grid) + tuple(a.name for a in self.random)

    @property
    def n_grid_points(self) -> int:
        return math.prod(len(a.values) for a in self.grid)


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep.

    ``params`` maps every swept parameter to its value (``None`` where a gain axis does not
    apply to the run's controller), plus ``controller``, ``replicate`` and, with random axes,
    ``sample``. ``run_id`` is the first 16 hex digits of the SHA-256 of ``params`` as canonical
    JSON; ``index`` is the position in :func:`expand`'s list.
    """

    run_id: str
    index: int
    params: dict

    @property
    def replicate(self) -> int:
        return int(self.params.get("replicate", 0))

    @property
    def sample(self) -> int:
        return int(self.params.get("sample") or 0)


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _axis_kind(name: str) -> str:
    """``"controller"``, ``"reading"``, ``"seed"``, ``"count"`` or ``"number"``; else ''."""
    if name == "controller":
        return "controller"
    if name == "disturbance_reading":
        return "reading"
    if name == "disturbance_seed":
        return "seed"
    if name == "replicate":
        return "count"
    if name in NUMERIC_AXES:
        return "number"
    head, _, tail = name.partition(".")
    if head == "initial_offset" and tail in STATE_NAMES:
        return "number"
    if head in GAIN_PARAMETERS:
        param, _, group = tail.rpartition("_")
        if param in GAIN_PARAMETERS[head] and group in SUBSYSTEM_GROUPS:
            return "number"
    return ""


def valid_axis_names() -> list[str]:
    """Every axis a sweep file may name (gain and offset axes as patterns)."""
    gains = [
        f"{k}.{{{','.join(p)}}}_{{{','.join(SUBSYSTEM_GROUPS)}}}"
        for k, p in GAIN_PARAMETERS.items()
    ]
    return [*GRID_ONLY_AXES, *NUMERIC_AXES, f"initial_offset.{{{','.join(STATE_NAMES)}}}", *gains]


def _unknown_axis(field: str, value: object) -> ConfigError:
    return ConfigError(field, value, f"unknown axis; valid axes: {', '.join(valid_axis_names())}")


def _flatten(section: str, table: object) -> dict[str, object]:
    """``{"pd": {"kp_z": [..]}}`` (TOML dotted keys) -> ``{"pd.kp_z": [..]}``."""
    if not isinstance(table, dict):
        raise ConfigError(section, table, "must be a table")
    flat: dict[str, object] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if isinstance(v2, dict):
                    raise _unknown_axis(f"{section}.{k}.{k2}", v2)
                flat[f"{k}.{k2}"] = v2
        else:
            flat[k] = v
    return flat


def _check_number(field: str, name: str, v: object) -> float:
    """Validate one value of numeric axis ``name``."""
    if not _is_number(v):
        raise ConfigError(field, v, "must be a finite number")
    v = float(v)
    if name == "disturbance_scale" and v < 0:
        raise ConfigError(field, v, "must be >= 0 (a multiple of the base disturbances)")
    if name in ("mass_error", "inertia_error") and v <= -1.0:
        raise ConfigError(field, v, "must be > -1 (a relative error)")
    head, _, tail = name.partition(".")
    if head in GAIN_PARAMETERS:
        param = tail.rpartition("_")[0]
        if param in ("kp", "kd", "K1", "K2", "K3") and v <= 0:
            raise ConfigError(field, v, "must be > 0")
        if param == "rho" and v < 0:
            raise ConfigError(field, v, "must be >= 0")
        if param == "G2" and v == 0:
            raise ConfigError(field, v, "must be != 0 (eq 55 needs G B != 0)")
    return v


def _grid_axis(name: str, value: object, base: Scenario) -> GridAxis:
    field = f"grid.{name}"
    kind = _axis_kind(name)
    if not kind:
        raise _unknown_axis(field, value)
    if kind == "count":
        raise ConfigError(field, value, "is a count, not an axis")  # pragma: no cover
    if not isinstance(value, list):
        raise ConfigError(field, value, "must be a list of values")
    if not value:
        raise ConfigError(field, value, "must not be empty")
    out: list = []
    for i, v in enumerate(value):
        f = f"{field}[{i}]"
        if kind == "controller":
            if not isinstance(v, str) or v not in CONTROLLER_NAMES:
                raise ConfigError(f, v, f"unknown controller; valid: {list(CONTROLLER_NAMES)}")
        elif kind == "reading":
            if not isinstance(v, str) or v not in RANDOM_READINGS:
                raise ConfigError(f, v, f"must be one of {list(RANDOM_READINGS)}")
        elif kind == "seed":
            if not _is_int(v) or v < 0:
                raise ConfigError(f, v, "must be an integer >= 0")
        else:
            v = _check_number(f, name, v)
        if v in out:
            raise ConfigError(f, v, "repeats an earlier value; values must be distinct")
        out.append(v)
    if kind == "reading" and not base.disturbances.label.startswith("paper-"):
        raise ConfigError(
            field,
            value,
            "needs a base scenario with the paper's disturbances ([disturbances] preset = 'paper')",
        )
    return GridAxis(name, tuple(out))


def _random_axis(name: str, value: object) -> RandomAxis:
    field = f"random.{name}"
    kind = _axis_kind(name)
    if not kind:
        raise _unknown_axis(field, value)
    if kind != "number":
        raise ConfigError(field, value, "cannot be sampled at random; put it in [grid]")
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(field, value, "must be a range [low, high]")
    low = _check_number(f"{field}[0]", name, value[0])
    high = _check_number(f"{field}[1]", name, value[1])
    if not low < high:
        raise ConfigError(field, value, "must be a range [low, high] with low < high")
    return RandomAxis(name, low, high)


def _gain_targets(name: str) -> set[tuple[str, str, str]]:
    head, _, tail = name.partition(".")
    if head not in GAIN_PARAMETERS:
        return set()
    param, _, group = tail.rpartition("_")
    return {(head, param, s) for s in SUBSYSTEM_GROUPS[group]}


def _resolve_base(base: object, source: str | None) -> tuple[Scenario, dict, str]:
    """(scenario, parsed TOML of the base, label) of the sweep's ``base``."""
    if not isinstance(base, str) or not base:
        raise ConfigError("base", base, "must be 'paper' or the path of a scenario TOML")
    if base == "paper":
        path = Path(str(resources.files("rotorsmc") / "data" / "paper.toml"))
    else:
        path = Path(base)
        if not path.is_absolute() and source is not None:
            path = Path(source).parent / path
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError("base", base, f"cannot be read as {path} ({exc.strerror})") from None
    scenario = load_scenario(path)
    return scenario, tomllib.loads(text), base


def _digest(obj: object, n: int = 16) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def sweep_from_dict(data: dict, *, source: str | None = None) -> SweepSpec:
    """Build and validate a sweep from a parsed TOML document.

    ``source`` is the sweep file's path; a relative ``base`` is read relative to its folder.
    """
    _check_keys("", data, SWEEP_KEYS)
    name = data.get("name", Path(source).stem if source else "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError("name", name, "must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "must be a string")
    if "base" not in data:
        raise ConfigError("base", None, "is missing ('paper' or the path of a scenario TOML)")
    base, base_doc, base_label = _resolve_base(data["base"], source)
    seed = data.get("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise ConfigError("seed", seed, "must be an integer >= 0")
    chunk_size = data.get("chunk_size", DEFAULT_CHUNK_SIZE)
    if not _is_int(chunk_size) or chunk_size < 1:
        raise ConfigError("chunk_size", chunk_size, "must be an integer >= 1")
    sim = _check_keys("simulation", data.get("simulation", {}), SIMULATION_KEYS)
    for k in ("duration", "step"):
        if k in sim and not _is_number(sim[k]):
            raise ConfigError(f"simulation.{k}", sim[k], "must be a finite number of seconds")
    if "integrator" in sim and not isinstance(sim["integrator"], str):
        raise ConfigError("simulation.integrator", sim["integrator"], "must be a string")
    if sim:
        base = base.replace(**sim)

    grid_table = _flatten("grid", data.get("grid", {}))
    replicate = grid_table.pop("replicate", 1)
    if not _is_int(replicate) or replicate < 1:
        raise ConfigError("grid.replicate", replicate, "must be an integer >= 1 (runs per point)")
    grid = tuple(_grid_axis(k, v, base) for k, v in grid_table.items())
    if replicate > 1 and "disturbance_seed" in grid_table:
        raise ConfigError(
            "grid.replicate",
            replicate,
            "cannot be combined with grid.disturbance_seed (give one of them)",
        )

    random_table = _flatten("random", data.get("random", {}))
    samples = random_table.pop("samples", 0)
    if not _is_int(samples) or samples < 0:
        raise ConfigError("random.samples", samples, "must be an integer >= 0")
    random_axes = tuple(_random_axis(k, v) for k, v in random_table.items())
    if samples > 0 and not random_axes:
        raise ConfigError("random.samples", samples, "needs at least one random axis")
    if samples == 0:
        random_axes = ()  # ranges validated above; samples = 0 switches the section off
    for a in random_axes:
        if a.name in grid_table:
            raise ConfigError(f"random.{a.name}", [a.low, a.high], "is also a grid axis")

    targets: dict[tuple[str, str, str], str] = {}
    named = [f"grid.{a.name}" for a in grid] + [f"random.{a.name}" for a in random_axes]
    for n in named:
        for t in _gain_targets(n.partition(".")[2]):
            if t in targets:
                raise ConfigError(n, f"{t[1]} of {t[2]}", f"sets the same gain as {targets[t]}")
            targets[t] = n

    summary = _check_keys("summary", data.get("summary", {}), ("metrics",))
    metrics = summary.get("metrics", list(DEFAULT_SUMMARY_METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise ConfigError("summary.metrics", metrics, "must be a non-empty list of metric names")
    for i, m in enumerate(metrics):
        if m not in METRIC_NAMES:
            raise ConfigError(
                f"summary.metrics[{i}]", m, f"unknown metric; valid: {', '.join(METRIC_NAMES)}"
            )

    fingerprint = _digest({"base": base_doc, "simulation": sim, "seed": seed}, 32)
    return SweepSpec(
        name=name,
        base=base,
        base_source=base_label,
        seed=seed,
        chunk_size=chunk_size,
        grid=grid,
        replicate=replicate,
        random=random_axes,
        samples=samples,
        summary_metrics=tuple(metrics),
        description=description,
        fingerprint=fingerprint,
    )


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file."""
    from .io import read_toml

    return sweep_from_dict(read_toml(path, "sweep"), source=str(path))


# ----------------------------------------------------------------------------- expansion


def _controller_label(c: Controller) -> str:
    if isinstance(c, RobustController):
        return f"rc-{c.preset}" if c.preset in ("paper", "designed") else "rc"
    return c.name


def _sample_values(spec: SweepSpec, j: int) -> dict[str, float]:
    """Values of the random axes in sample ``j``.

    Each axis has its own stream, ``SeedSequence(seed, spawn_key=(1, j, crc32(name)))``, so
    adding an axis to a sweep leaves the other axes' samples as they were.
    """
    out = {}
    for a in spec.random:
        key = (1, j, zlib.crc32(a.name.encode()))
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=key))
        out[a.name] = float(rng.uniform(a.low, a.high))
    return out


def _applies(axis: str, controller_kind: int) -> bool:
    head = axis.partition(".")[0]
    return head not in _GAIN_KIND or _GAIN_KIND[head] == controller_kind


def _controller_kinds(spec: SweepSpec) -> dict[str, int]:
    names = next((a.values for a in spec.grid if a.name == "controller"), None)
    if names is None:
        return {_controller_label(spec.base.controller): spec.base.controller.kind}
    kinds = {"pd": PD_KIND, "ismc": ISMC_KIND}
    return {n: kinds.get(n, RC_KIND) for n in names}


def expand(spec: SweepSpec) -> list[SweepRun]:
    """Every run of the sweep, in a deterministic order.

    The order is: random sample (outermost), the grid axes in file order, replicate
    (innermost). Gain axes that do not apply to a run's controller are ``None``, and the runs
    that then coincide are kept once.
    """
    kinds = _controller_kinds(spec)
    grid_names = [a.name for a in spec.grid]
    has_ctrl = "controller" in grid_names
    default_ctrl = next(iter(kinds))
    runs: list[SweepRun] = []
    seen: set[str] = set()
    for j in range(spec.samples) if spec.samples else [None]:
        drawn = _sample_values(spec, j) if j is not None else {}
        for point in itertools.product(*(a.values for a in spec.grid)):
            values = dict(zip(grid_names, point, strict=True))
            ctrl = values["controller"] if has_ctrl else default_ctrl
            for r in range(spec.replicate):
                params: dict = {"controller": ctrl}
                for k, v in {**values, **drawn}.items():
                    if k != "controller":
                        params[k] = v if _applies(k, kinds[ctrl]) else None
                params["replicate"] = r
                if j is not None:
                    params["sample"] = j
                rid = _digest({k: v for k, v in params.items() if v is not None})
                if rid in seen:
                    continue
                seen.add(rid)
                runs.append(SweepRun(rid, len(runs), params))
    return runs


def run_seed(spec: SweepSpec, run: SweepRun) -> np.random.SeedSequence:
    """The disturbance seed of ``run``: a pure function of the root seed and its indices.

    ``SeedSequence(disturbance_seed)`` where the grid gives explicit seeds, else
    ``SeedSequence(spec.seed, spawn_key=(0, replicate, sample))``.
    """
    explicit = run.params.get("disturbance_seed")
    if explicit is not None:
        return np.random.SeedSequence(int(explicit))
    return np.random.SeedSequence(spec.seed, spawn_key=(0, run.replicate, run.sample))


def _seed_text(ss: np.random.SeedSequence) -> str:
    if ss.spawn_key:
        return f"SeedSequence(entropy={ss.entropy}, spawn_key={tuple(ss.spawn_key)})"
    return f"SeedSequence(entropy={ss.entropy})"


def base_controllers(spec: SweepSpec) -> dict[str, Controller]:
    """The controller of each name in the sweep, built once for the base scenario.

    ``rc-designed`` is designed for the nominal base scenario; the sweep's perturbations are
    what the design then faces, not what it was designed for.
    """
    names = next((a.values for a in spec.grid if a.name == "controller"), None)
    if names is None:
        return {_controller_label(spec.base.controller): spec.base.controller}
    out = {}
    for n in names:
        try:
            out[n] = spec.base.with_controller(n).controller
        except ImportError as exc:
            raise ConfigError(
                "grid.controller", n, f"cannot be built in this installation ({exc})"
            ) from None
    return out


def _with_gain(c: Controller, axis: str, value: float) -> Controller:
    head, _, tail = axis.partition(".")
    param, _, group = tail.rpartition("_")
    for s in SUBSYSTEM_GROUPS[group]:
        if isinstance(c, PD):
            kp, kd = c.gains[s]
            new = (value, kd) if param == "kp" else (kp, value)
            c = PD(gains={**c.gains, s: new})
        elif isinstance(c, ISMC):
            if param in ("kp", "kd"):
                c = dataclasses.replace(c, pd=_with_gain(c.pd, f"pd.{param}_{s}", value))
            elif param == "rho":
                c = dataclasses.replace(c, rho={**c.rho, s: value})
            else:
                g1, g2 = c.G[s]
                c = dataclasses.replace(
                    c, G={**c.G, s: (value, g2) if param == "G1" else (g1, value)}
                )
        else:
            sub = dataclasses.replace(c.subsystems[s], **{param: value})
            c = dataclasses.replace(c, subsystems={**c.subsystems, s: sub})
    return c


def _with_reading(d: Disturbances, reading: str) -> Disturbances:
    """The paper's disturbances with another reading of the random torques (SPEC section 7)."""
    n_paper = len(paper_disturbances("zoh").terms)
    saw = next((t for t in d.terms if isinstance(t, Sawtooth)), None)
    new = paper_disturbances(
        reading, bipolar_sawtooth=saw.bipolar if saw else True, scale=d.scale, seed=d.seed
    )
    return dataclasses.replace(new, terms=new.terms + d.terms[n_paper:])


def build_scenario(spec: SweepSpec, run: SweepRun, controllers: dict[str, Controller]) -> Scenario:
    """The scenario of ``run``: the base with the run's parameters applied.

    ``disturbance_scale`` multiplies the base's disturbance scale; ``mass_error`` and
    ``inertia_error`` replace the base's ``[uncertainty]``; ``initial_offset.<state>`` is added
    to the base's initial state; gain axes replace one gain of the run's controller.
    ``controllers`` comes from :func:`base_controllers`. Rerun one row alone with
    ``simulate(build_scenario(spec, run, controllers), seed=run_seed(spec, run))``.
    """
    base = spec.base
    p = run.params
    ctrl = controllers[p["controller"]]
    for axis in sorted(p):
        if axis.partition(".")[0] in GAIN_PARAMETERS and p[axis] is not None:
            ctrl = _with_gain(ctrl, axis, p[axis])
    unc = Uncertainty(
        mass=p.get("mass_error", base.uncertainty.mass),
        inertia=p.get("inertia_error", base.uncertainty.inertia),
    )
    x0 = list(base.initial_state)
    for i, s in enumerate(STATE_NAMES):
        x0[i] += p.get(f"initial_offset.{s}", 0.0)
    dist = base.disturbances
    if "disturbance_reading" in p:
        dist = _with_reading(dist, p["disturbance_reading"])
    if "disturbance_scale" in p:
        dist = dataclasses.replace(dist, scale=base.disturbances.scale * p["disturbance_scale"])
    return base.replace(
        controller=ctrl, uncertainty=unc, initial_state=tuple(x0), disturbances=dist, log_every=0
    )


# ----------------------------------------------------------------------------- execution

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


def run_chunk(
    items: list[tuple[str, Scenario, np.random.SeedSequence]], on_worker: bool = False
) -> list[dict]:
    """Simulate one chunk; one record (run_id, status, status_code, t_end, message, metrics)
    per run.

    This is the task a Dask worker runs. Chunks that share a worker process take turns (a lock)
    and each uses as many numba threads as the worker has Dask threads, so a worker started
    with ``--nthreads N`` uses N cores without launching nested parallel kernels.
    """
    from .batch import simulate_batch

    threads = _worker_threads() if on_worker else None
    with _KERNEL_LOCK:
        res = simulate_batch(
            [sc for _, sc, _ in items], seeds=[s for _, _, s in items], log_every=0, threads=threads
        )
    return [
        {"run_id": rid, "status_code": int(code), **rec}
        for (rid, _, _), code, rec in zip(items, res.status_code, res.records(), strict=True)
    ]


def _column_type(name: str, kind: str):
    import pyarrow as pa

    if name in ("run_id", "controller", "seed", "status", "message") or kind == "reading":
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
    cols["seed"] = [_seed_text(run_seed(spec, r)) for r in runs]
    for n in ("status", "status_code", "t_end", "message", *metric_names):
        cols[n] = [by_id[r.run_id][n] for r in runs]
    arrays = [pa.array(v, type=_column_type(n, _axis_kind(n))) for n, v in cols.items()]
    meta = {"rotorsmc_sweep": json.dumps({"name": spec.name, "fingerprint": spec.fingerprint})}
    return pa.Table.from_arrays(arrays, names=list(cols)).replace_schema_metadata(meta)


def _write_part(parts: Path, table) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    ids = sorted(table.column("run_id").to_pylist())
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return atomic_write_bytes(parts / f"part-{_digest(ids)}.parquet", sink.getvalue().to_pybytes())


def _part_files(parts: Path) -> list[Path]:
    return sorted(parts.glob("part-*.parquet")) if parts.is_dir() else []


def _read_parts(spec: SweepSpec, parts: Path):
    """Every part in ``parts`` (one table), checked to belong to ``spec``'s fingerprint."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for f in _part_files(parts):
        try:
            t = pq.read_table(f)
        except (OSError, pa.ArrowException) as exc:
            raise ConfigError(
                str(f), "part", f"is not readable Parquet ({exc}); delete it to rerun its runs"
            ) from None
        meta = json.loads((t.schema.metadata or {}).get(b"rotorsmc_sweep", b"{}"))
        if meta.get("fingerprint") != spec.fingerprint:
            raise ConfigError(
                "--out",
                str(parts.parent),
                "holds results of another sweep (different base scenario, "
                "[simulation] or seed); choose another folder",
            )
        tables.append(t.replace_schema_metadata(None))
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="default")


def _consolidate(spec: SweepSpec, out: Path, runs: list[SweepRun]):
    """Write ``results.parquet``: this sweep's runs from the parts, once each, in run order."""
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
    atomic_write_bytes(out / RESULTS_FILE, sink.getvalue().to_pybytes())
    return table


def _in_process(payloads: list[list]) -> Iterator[tuple[int, list[dict]]]:
    for i, items in enumerate(payloads):
        yield i, run_chunk(items)


@contextlib.contextmanager
def _dask_client(workers: int | None, scheduler: str | None, n_chunks: int):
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


def _on_dask(client, payloads: list[list], keys: list[str]) -> Iterator[tuple[int, list[dict]]]:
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


def _session_log(out: Path, spec: SweepSpec, session: dict) -> None:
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
    write_json(path, doc)


def run_sweep(
    sweep: str | Path | SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
    summaries: bool = True,
) -> SweepResult:
    """Run a sweep into the folder ``out``, skipping the runs already there.

    Parameters
    ----------
    sweep
        A sweep TOML path or a :class:`SweepSpec`.
    out
        Output folder: ``parts/`` (one Parquet file per finished chunk), ``results.parquet``,
        ``summary.md``, plots and ``sweep.json`` (the sessions, with their run rates).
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

    Returns
    -------
    SweepResult
        The whole sweep's results (also those of earlier sessions).
    """
    from tqdm import tqdm

    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", workers, "cannot be combined with --scheduler")
    if workers is not None and (not _is_int(workers) or workers < 0):
        raise ConfigError("--workers", workers, "must be an integer >= 0")
    spec = sweep if isinstance(sweep, SweepSpec) else load_sweep(sweep)
    out = Path(out)
    runs = expand(spec)
    existing = _read_parts(spec, out / PARTS_DIR)
    done = set(existing.column("run_id").to_pylist()) if existing is not None else set()
    pending = [r for r in runs if r.run_id not in done]
    n_skipped = len(runs) - len(pending)
    controllers = base_controllers(spec) if pending else {}
    # Build (and so validate) every scenario before anything runs.
    items = [(r.run_id, build_scenario(spec, r, controllers), run_seed(spec, r)) for r in pending]
    cs = spec.chunk_size
    chunks = [pending[i : i + cs] for i in range(0, len(pending), cs)]
    payloads = [items[i : i + cs] for i in range(0, len(items), cs)]
    token = uuid.uuid4().hex[:8]  # chunk keys unique per session, also on a shared cluster
    keys = [f"rotorsmc-sweep-{token}-{_digest([r.run_id for r in c])}" for c in chunks]
    if scheduler is not None:
        use_dask = True
    elif workers is None:
        use_dask = len(chunks) > IN_PROCESS_MAX_CHUNKS
    else:
        use_dask = workers > 0
    out.mkdir(parents=True, exist_ok=True)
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
                client, backend = stack.enter_context(_dask_client(workers, scheduler, len(chunks)))
                results = _on_dask(client, payloads, keys)
            else:
                results = _in_process(payloads)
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
            table = _consolidate(spec, out, runs)
            _session_log(out, spec, session)
        else:
            # Keep what finished readable even when interrupted; never mask the interruption.
            with contextlib.suppress(Exception):
                _consolidate(spec, out, runs)
                _session_log(out, spec, session)
    files = [out / RESULTS_FILE, out / LOG_FILE]
    if summaries:
        files.append(write_summary(spec, table, out / SUMMARY_FILE))
        files.extend(plot_sweep(spec, table, out))
    return SweepResult(
        spec, out, table, len(runs), n_skipped, executed, backend, wall, tuple(files)
    )


# ----------------------------------------------------------------------------- summaries


def _columns(table) -> dict[str, np.ndarray]:
    return {n: np.asarray(table.column(n).to_pylist(), dtype=object) for n in table.column_names}


def _groups(spec: SweepSpec, cols: dict[str, np.ndarray], axis: str) -> list[tuple[str, object]]:
    """(label, mask-function input) groups of ``axis``: exact values or equal-width bins."""
    vals = [v for v in cols[axis] if v is not None]
    distinct = sorted(set(vals), key=lambda v: (isinstance(v, str), v))
    if _axis_kind(axis) != "number" or len(distinct) <= MAX_EXACT_GROUPS:
        return [(f"{v:g}" if isinstance(v, float) else str(v), ("eq", v)) for v in distinct]
    edges = np.linspace(min(distinct), max(distinct), N_BINS + 1)
    out = []
    for k in range(N_BINS):
        lo, hi = edges[k], edges[k + 1]
        out.append((f"[{lo:.3g}, {hi:.3g}{']' if k == N_BINS - 1 else ')'}", ("bin", lo, hi, k)))
    return out


def _mask(col: np.ndarray, group: tuple) -> np.ndarray:
    if group[0] == "eq":
        return np.array([v == group[1] for v in col], dtype=bool)
    _, lo, hi, k = group
    last = k == N_BINS - 1
    return np.array(
        [v is not None and lo <= v and (v <= hi if last else v < hi) for v in col], dtype=bool
    )


def distribution(values: np.ndarray) -> dict[str, float]:
    """Median, quartiles and worst case (the largest value) of a metric."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": math.nan, "q1": math.nan, "q3": math.nan, "worst": math.nan}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "worst": float(v.max())}


def _fmt(v: float) -> str:
    return "—" if not math.isfinite(v) else f"{v:.4g}"


def summary_axes(spec: SweepSpec, cols: dict[str, np.ndarray]) -> list[str]:
    """Axes summarised per value: every swept axis with two or more values, except the
    controller and the seed axes (the Monte Carlo dimension)."""
    out = []
    for a in spec.axis_names:
        if a in ("controller", "disturbance_seed") or a not in cols:
            continue
        if len({v for v in cols[a] if v is not None}) > 1:
            out.append(a)
    return out


def summary_rows(spec: SweepSpec, table, axis: str | None, metric: str) -> list[dict]:
    """Per controller (and per value of ``axis``): runs, divergences, metric distribution.

    The distribution is over the completed runs; a diverged run's integrals cover only
    ``[0, t_end]`` and would flatter it, so it counts in ``diverged`` instead.
    """
    cols = _columns(table)
    completed = cols["status"] == "completed"
    rows = []
    controllers = list(dict.fromkeys(cols["controller"]))
    groups = _groups(spec, cols, axis) if axis else [("all", None)]
    for c in controllers:
        in_c = cols["controller"] == c
        for label, g in groups:
            m = in_c & (_mask(cols[axis], g) if axis else True)
            n = int(m.sum())
            if n == 0:
                continue
            d = distribution(cols[metric][m & completed].astype(float))
            rows.append(
                {
                    "controller": c,
                    "value": label,
                    "runs": n,
                    "diverged": int((m & ~completed).sum()),
                    **d,
                }
            )
    return rows


def write_summary(spec: SweepSpec, table, path: Path) -> Path:
    """``summary.md``: per controller, and per controller and axis value, the distribution of
    every summary metric (median, quartiles, worst) and the divergence rate."""
    cols = _columns(table)
    n = table.num_rows
    n_div = int((cols["status"] != "completed").sum())
    lines = [f"# Sweep `{spec.name}`", ""]
    if spec.description:
        lines += [spec.description, ""]
    axes = ", ".join(f"`{a.name}` ({len(a.values)})" for a in spec.grid) or "none"
    rnd = ", ".join(f"`{a.name}` U[{a.low:g}, {a.high:g}]" for a in spec.random) or "none"
    lines += [
        f"Base scenario `{spec.base_source}` ({spec.base.duration:g} s, step {spec.base.step:g} s, "
        f"{spec.base.integrator}); root seed {spec.seed}; grid axes: {axes}; "
        f"{spec.replicate} replicate(s) per point; random axes: {rnd}"
        f"{f' ({spec.samples} samples)' if spec.samples else ''}.",
        "",
        f"{n} runs, {n_div} diverged ({100.0 * n_div / max(n, 1):.1f} %).",
        "",
        "Distributions are over the completed runs (median [Q1, Q3], worst = largest value); "
        "a diverged run (stopped at `t_end`) counts in *diverged* and not in the quartiles, "
        "since its integrals cover only part of the flight.",
        "",
        "## Per controller",
        "",
    ]
    head = "| controller | runs | diverged |" + "".join(
        f" {m} median [Q1, Q3] | {m} worst |" for m in spec.summary_metrics
    )
    lines += [head, "|" + "---|" * (3 + 2 * len(spec.summary_metrics))]
    per_metric = {m: summary_rows(spec, table, None, m) for m in spec.summary_metrics}
    for k, row in enumerate(per_metric[spec.summary_metrics[0]]):
        cells = [row["controller"], str(row["runs"]), _rate(row)]
        for m in spec.summary_metrics:
            r = per_metric[m][k]
            cells += [f"{_fmt(r['median'])} [{_fmt(r['q1'])}, {_fmt(r['q3'])}]", _fmt(r["worst"])]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    for axis in summary_axes(spec, cols):
        lines += [f"## By `{axis}`", ""]
        for m in spec.summary_metrics:
            lines += [
                f"### {m}",
                "",
                f"| controller | {axis} | runs | diverged | median | Q1 | Q3 | worst |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for r in summary_rows(spec, table, axis, m):
                lines.append(
                    f"| {r['controller']} | {r['value']} | {r['runs']} | {_rate(r)} | "
                    f"{_fmt(r['median'])} | {_fmt(r['q1'])} | {_fmt(r['q3'])} | "
                    f"{_fmt(r['worst'])} |"
                )
            lines.append("")
    return atomic_write_bytes(path, ("\n".join(lines).rstrip() + "\n").encode())


def _rate(row: dict) -> str:
    return f"{row['diverged']} ({100.0 * row['diverged'] / row['runs']:.0f} %)"


# ----------------------------------------------------------------------------- plots


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def plot_sweep(spec: SweepSpec, table, out: Path) -> list[Path]:
    """``boxplots.png`` (each summary metric per controller, completed runs) and, for every
    numeric summary axis, ``vs_<axis>.png`` (median and quartile band per controller against
    the axis value, and the divergence rate)."""
    from .plots import colour, plt

    cols = _columns(table)
    completed = cols["status"] == "completed"
    controllers = list(dict.fromkeys(cols["controller"]))
    metrics = spec.summary_metrics
    files = []
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False, constrained_layout=True
    )
    for ax, m in zip(axes.ravel(), metrics, strict=False):
        data, labels = [], []
        for c in controllers:
            sel = (cols["controller"] == c) & completed
            v = cols[m][sel].astype(float)
            data.append(v[np.isfinite(v)])
            n_c = int((cols["controller"] == c).sum())
            labels.append(f"{c}\n{int(sel.sum())}/{n_c} ok")
        shown = [d if d.size else np.array([np.nan]) for d in data]
        bp = ax.boxplot(
            shown,
            tick_labels=labels,
            patch_artist=True,
            showfliers=True,
            medianprops={"color": "black"},
        )
        for patch, c in zip(bp["boxes"], controllers, strict=True):
            patch.set_facecolor(colour(c))
            patch.set_alpha(0.5)
        _log_if_wide(ax, data)
        ax.set_title(m)
        ax.tick_params(axis="x", labelsize=8)
    for ax in axes.ravel()[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle(f"{spec.name}: completed runs per controller")
    files.append(out / "boxplots.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    for axis in summary_axes(spec, cols):
        if _axis_kind(axis) != "number":
            continue
        fig, axes = plt.subplots(
            nrow,
            ncol + 1,
            figsize=(4.0 * (ncol + 1), 3.3 * nrow),
            squeeze=False,
            constrained_layout=True,
        )
        for ax, m in zip(axes[:, :ncol].ravel(), metrics, strict=False):
            for c in controllers:
                rows = summary_rows(spec, table, axis, m)
                rows = [r for r in rows if r["controller"] == c]
                x = _group_centres(spec, cols, axis, c)
                med = np.array([r["median"] for r in rows])
                ax.plot(x, med, "o-", color=colour(c), label=c, ms=3)
                ax.fill_between(
                    x,
                    [r["q1"] for r in rows],
                    [r["q3"] for r in rows],
                    color=colour(c),
                    alpha=0.2,
                    lw=0,
                )
            _log_if_wide(ax, [cols[m][completed].astype(float)])
            ax.set(xlabel=axis, title=f"{m} (median, Q1–Q3)")
        for ax in axes[:, :ncol].ravel()[len(metrics) :]:
            ax.set_visible(False)
        ax = axes[0, ncol]
        for c in controllers:
            rows = [r for r in summary_rows(spec, table, axis, metrics[0]) if r["controller"] == c]
            x = _group_centres(spec, cols, axis, c)
            ax.plot(
                x,
                [100.0 * r["diverged"] / r["runs"] for r in rows],
                "o-",
                color=colour(c),
                label=c,
                ms=3,
            )
        ax.set(xlabel=axis, ylabel="%", title="diverged runs", ylim=(-5, 105))
        ax.legend(loc="best", fontsize=8)
        for ax in axes[1:, ncol]:
            ax.set_visible(False)
        fig.suptitle(f"{spec.name}: metrics against {axis}")
        files.append(out / f"vs_{_safe(axis)}.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def _group_centres(spec: SweepSpec, cols: dict, axis: str, controller: str) -> np.ndarray:
    in_c = cols["controller"] == controller
    xs = []
    for _, g in _groups(spec, cols, axis):
        if not (in_c & _mask(cols[axis], g)).any():
            continue
        xs.append(g[1] if g[0] == "eq" else 0.5 * (g[1] + g[2]))
    return np.array(xs, dtype=float)


def _log_if_wide(ax, data: list[np.ndarray]) -> None:
    v = np.concatenate([np.asarray(d, dtype=float) for d in data]) if data else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size and v.min() > 0 and v.max() / v.min() > 100.0:
        ax.set_yscale("log")


# ----------------------------------------------------------------------------- CLI


def run_sweep_command(args) -> int:
    """``rotorsmc sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS]``."""
    result = run_sweep(
        args.sweep,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    spec = result.spec
    rate = f", {result.runs_per_minute:.0f} runs/min" if result.n_executed else ""
    print(
        f"{spec.name}: {result.n_runs} runs in {result.out} ({result.n_skipped} already done, "
        f"{result.n_executed} run now on {result.backend} in {result.wall_s:.1f} s{rate})"
    )
    m0 = spec.summary_metrics[0]
    for row in summary_rows(spec, result.table, None, m0):
        print(
            f"  {row['controller']:<12} diverged {row['diverged']:>4}/{row['runs']:<4} "
            f"{m0} median {_fmt(row['median'])} [{_fmt(row['q1'])}, {_fmt(row['q3'])}]"
        )
    print(f"  wrote {', '.join(str(f) for f in result.files)}")
    return 0
