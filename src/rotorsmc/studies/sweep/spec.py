"""Sweep files: the axes a sweep may vary, and their strict validation into a :class:`SweepSpec`.

A sweep file (TOML) names a base scenario and the axes to vary; :func:`load_sweep` validates it
as strictly as a scenario (unknown key or axis, empty list, wrong type, bad range: one
:class:`~rotorsmc.errors.ConfigError` naming the field). Its sections and keys are the data of
:func:`rotorsmc.scenario_docs.sweep_schema` (listed in ``docs/scenarios.md``); ``docs/sweeps.md``
explains the runs; :mod:`rotorsmc.studies.sweep.expand` turns a spec into runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ...compiled.layout import N_ACC
from ...conventions import STATE_NAMES, SUBSYSTEMS
from ...disturbance import RANDOM_READINGS
from ...errors import ConfigError
from ...metrics import summarize
from ...scenario import CONTROLLER_NAMES, Scenario, load_scenario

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

GRID_ONLY_AXES = (
    "controller",
    "disturbance_reading",
    "disturbance_seed",
    "replicate",
    "sensing",
    "sensing_seed",
)
"""Axes that take a list (or, for ``replicate``, a count) and cannot be sampled at random."""

NUMERIC_AXES = (
    "disturbance_scale",
    "mass_error",
    "inertia_error",
    "sensing_noise_scale",
    "sensing_latency",
    "sample_period",
)
"""Numeric axes besides ``initial_offset.<state>`` and the gain axes."""

DEFAULT_SUMMARY_METRICS = ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions")
"""Metrics summarised in ``summary.md`` and plotted, unless ``[summary] metrics`` says others."""

METRIC_NAMES = tuple(summarize(np.zeros(N_ACC), 1.0))
"""Every metric a run reports (rotor peaks aside), i.e. the valid ``[summary] metrics``."""

DEFAULT_CHUNK_SIZE = 16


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
        Hash of the base scenario file, the contents of the files it reads (tabulated data,
        plug-in code: :mod:`rotorsmc.inputs`), the ``[simulation]`` overrides and the root
        seed: the results in an output folder belong to one fingerprint.
    controller_inputs
        ``(label, digest)`` of each plug-in controller of the ``controller`` axis: the hash of
        its code (its file and the files it imports from its folder), part of its runs' ids, so
        an edited plug-in's runs are done again rather than reused.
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
    controller_inputs: tuple[tuple[str, str], ...] = ()

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Names of the swept parameters (grid, then random), without replicate/sample."""
        return tuple(a.name for a in self.grid) + tuple(a.name for a in self.random)

    @property
    def n_grid_points(self) -> int:
        return math.prod(len(a.values) for a in self.grid)


def is_number(v: object) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def is_int(v: object) -> bool:
    """An int (not a bool)."""
    return isinstance(v, int) and not isinstance(v, bool)


def axis_kind(name: str) -> str:
    """``"controller"``, ``"reading"``, ``"seed"``, ``"count"`` or ``"number"``; else ''."""
    if name == "controller":
        return "controller"
    if name == "disturbance_reading":
        return "reading"
    if name in ("disturbance_seed", "sensing_seed"):
        return "seed"
    if name == "sensing":
        return "sensing"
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


def _plugin_axis_value(field: str, spec: str, folder: Path | None) -> str:
    """A plug-in controller on the controller axis (``file.py:Name``, relative to the sweep
    file's folder): registered under its class name, which the axis then holds."""
    from ..paper.setup import plugin_label

    where, _, attr = spec.rpartition(":")
    if where.endswith(".py") and folder is not None and not Path(where).is_absolute():
        spec = f"{(folder / where).resolve()}:{attr}"
    try:
        return plugin_label(spec)
    except ConfigError as exc:
        raise ConfigError(field, spec, exc.reason) from None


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
    if not is_number(v):
        raise ConfigError(field, v, "must be a finite number")
    v = float(v)
    if name == "disturbance_scale" and v < 0:
        raise ConfigError(field, v, "must be >= 0 (a multiple of the base disturbances)")
    if name in ("mass_error", "inertia_error") and v <= -1.0:
        raise ConfigError(field, v, "must be > -1 (a relative error)")
    if name in ("sensing_noise_scale", "sensing_latency", "sample_period") and v < 0:
        raise ConfigError(field, v, "must be >= 0")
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


def _grid_axis(name: str, value: object, base: Scenario, folder: Path | None = None) -> GridAxis:
    field = f"grid.{name}"
    kind = axis_kind(name)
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
        if (
            kind == "controller"
            and isinstance(v, str)
            and (":" in v or v.endswith(".py"))
            and v not in CONTROLLER_NAMES
        ):
            v = _plugin_axis_value(f, v, folder)
        elif kind == "controller":
            if not isinstance(v, str) or v not in CONTROLLER_NAMES:
                raise ConfigError(f, v, f"unknown controller; valid: {list(CONTROLLER_NAMES)}")
        elif kind == "reading":
            if not isinstance(v, str) or v not in RANDOM_READINGS:
                raise ConfigError(f, v, f"must be one of {list(RANDOM_READINGS)}")
        elif kind == "seed":
            if not is_int(v) or v < 0:
                raise ConfigError(f, v, "must be an integer >= 0")
        elif kind == "sensing":
            from ...sensing import SENSING_PRESETS

            if not isinstance(v, str) or v not in SENSING_PRESETS:
                raise ConfigError(f, v, f"must be one of {list(SENSING_PRESETS)}")
        else:
            v = _check_number(f, name, v)
            if name == "sample_period":
                _check_sample_period(f, v, base.step)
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


def _check_sample_period(field: str, value: float, step: float) -> None:
    """A controller sample period must be a whole number of the base's steps."""
    from ...controllers import PD

    try:
        PD(sample_period=value).hold_steps(step)
    except ConfigError as exc:
        raise ConfigError(field, value, exc.reason) from None


def _random_axis(name: str, value: object) -> RandomAxis:
    field = f"random.{name}"
    kind = axis_kind(name)
    if not kind:
        raise _unknown_axis(field, value)
    if name == "sample_period":
        raise ConfigError(field, value, "takes whole numbers of steps: put it in [grid]")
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


def _resolve_base(
    base: object, source: str | None, allow_plugins: bool = True
) -> tuple[Scenario, dict, str]:
    """(scenario, parsed TOML of the base, label) of the sweep's ``base``."""
    if not isinstance(base, str) or not base:
        raise ConfigError("base", base, "must be 'paper' or the path of a scenario TOML")
    if base == "paper":
        path = Path(str(resources.files("rotorsmc") / "data" / "paper.toml"))
    else:
        path = Path(base)
        if not path.is_absolute() and source is not None:
            path = Path(source).parent / path
    from ...io import read_text

    try:
        path.stat()
    except OSError as exc:
        raise ConfigError("base", base, f"cannot be read as {path} ({exc.strerror})") from None
    text = read_text(path, "base")
    scenario = load_scenario(path, allow_plugins=allow_plugins)
    return scenario, tomllib.loads(text), base


def digest(obj: object, n: int = 16) -> str:
    """The first ``n`` hex digits of the SHA-256 of ``obj`` as canonical JSON."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def sweep_from_dict(
    data: dict, *, source: str | None = None, allow_plugins: bool = True
) -> SweepSpec:
    """Build and validate a sweep from a parsed TOML document.

    ``source`` is the sweep file's path; a relative ``base`` is read relative to its folder.
    A plug-in named by the base scenario or the ``controller`` axis runs its file's code when
    the sweep loads; ``allow_plugins=False`` refuses such a sweep before importing anything.
    """
    import sys

    from ... import scenario
    from ...schema import sweep_schema  # it describes this module's constants

    schema = sweep_schema(sys.modules[__name__], scenario)
    schema.check("", data)  # keys, required base, types of the top-level values
    name = data.get("name", Path(source).stem if source else "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError("name", name, "must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "must be a string")
    if "base" not in data:
        raise ConfigError("base", None, "is missing ('paper' or the path of a scenario TOML)")
    base, base_doc, base_label = _resolve_base(data["base"], source, allow_plugins)
    seed = data.get("seed", 0)
    if not is_int(seed) or seed < 0:
        raise ConfigError("seed", seed, "must be an integer >= 0")
    chunk_size = data.get("chunk_size", DEFAULT_CHUNK_SIZE)
    if not is_int(chunk_size) or chunk_size < 1:
        raise ConfigError("chunk_size", chunk_size, "must be an integer >= 1")
    sim = schema.check("simulation", data.get("simulation", {}))
    for k in ("duration", "step"):
        if k in sim and not is_number(sim[k]):
            raise ConfigError(f"simulation.{k}", sim[k], "must be a finite number of seconds")
    if "integrator" in sim and not isinstance(sim["integrator"], str):
        raise ConfigError("simulation.integrator", sim["integrator"], "must be a string")
    if sim:
        base = base.replace(**sim)

    grid_table = _flatten("grid", data.get("grid", {}))
    if not allow_plugins:
        from ...scenario import refuse_plugins

        for i, v in enumerate(grid_table.get("controller", [])):
            if isinstance(v, str) and (":" in v or v.endswith(".py")):
                raise refuse_plugins(f"grid.controller[{i}]", v)
    replicate = grid_table.pop("replicate", 1)
    if not is_int(replicate) or replicate < 1:
        raise ConfigError("grid.replicate", replicate, "must be an integer >= 1 (runs per point)")
    folder = Path(source).parent if source else None
    grid = tuple(_grid_axis(k, v, base, folder) for k, v in grid_table.items())
    if replicate > 1 and "disturbance_seed" in grid_table:
        raise ConfigError(
            "grid.replicate",
            replicate,
            "cannot be combined with grid.disturbance_seed (give one of them)",
        )

    random_table = _flatten("random", data.get("random", {}))
    samples = random_table.pop("samples", 0)
    if not is_int(samples) or samples < 0:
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

    summary = schema.check("summary", data.get("summary", {}))
    metrics = summary.get("metrics", list(DEFAULT_SUMMARY_METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise ConfigError("summary.metrics", metrics, "must be a non-empty list of metric names")
    for i, m in enumerate(metrics):
        if m not in METRIC_NAMES:
            raise ConfigError(
                f"summary.metrics[{i}]", m, f"unknown metric; valid: {', '.join(METRIC_NAMES)}"
            )

    from ...inputs import code_stamp, inputs_digest
    from ..paper.setup import plugin_spec

    key = {"base": base_doc, "simulation": sim, "seed": seed, "code": code_stamp()}
    inputs = inputs_digest(base)  # "" without data or plug-in files: the key as before
    if inputs:
        key["inputs"] = inputs
    fingerprint = digest(key, 32)
    names = next((a.values for a in grid if a.name == "controller"), ())
    controller_inputs = tuple(
        (n, inputs_digest(scenario.plugin_controller(plugin_spec(n), base)))
        for n in names
        if plugin_spec(n) is not None
    )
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
        controller_inputs=controller_inputs,
    )


def load_sweep(path: str | Path, *, allow_plugins: bool = True) -> SweepSpec:
    """Read and validate a sweep TOML file (``allow_plugins``: see :func:`sweep_from_dict`)."""
    from ...io import read_toml

    return sweep_from_dict(read_toml(path, "sweep"), source=str(path), allow_plugins=allow_plugins)
