"""Sweeps of one base scenario, re-exported from their homes in :mod:`rotorsmc.studies`.

The sweep file and its validation are :mod:`rotorsmc.studies.sweep_spec`, the runs
:mod:`rotorsmc.studies.sweep_expand`, the execution (in process or on Dask, resumable)
:mod:`rotorsmc.studies.sweep_run`, and the outputs :mod:`rotorsmc.studies.sweep_summary` and
:mod:`rotorsmc.studies.sweep_plots`; ``docs/sweeps.md`` describes the format and the outputs.
This module keeps the names importable from ``rotorsmc.sweep`` for existing scripts.
"""

from .studies.sweep_expand import SweepRun, base_controllers, build_scenario, expand, run_seed
from .studies.sweep_plots import plot_sweep
from .studies.sweep_run import (
    IN_PROCESS_MAX_CHUNKS,
    LOG_FILE,
    PARTS_DIR,
    RESULTS_FILE,
    SUMMARY_FILE,
    SweepResult,
    run_chunk,
    run_sweep,
)
from .studies.sweep_spec import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_SUMMARY_METRICS,
    GAIN_PARAMETERS,
    GRID_ONLY_AXES,
    METRIC_NAMES,
    NUMERIC_AXES,
    SIMULATION_KEYS,
    SUBSYSTEM_GROUPS,
    SWEEP_KEYS,
    GridAxis,
    RandomAxis,
    SweepSpec,
    load_sweep,
    sweep_from_dict,
    valid_axis_names,
)
from .studies.sweep_summary import (
    MAX_EXACT_GROUPS,
    N_BINS,
    distribution,
    summary_axes,
    summary_rows,
    write_summary,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_SUMMARY_METRICS",
    "GAIN_PARAMETERS",
    "GRID_ONLY_AXES",
    "IN_PROCESS_MAX_CHUNKS",
    "LOG_FILE",
    "MAX_EXACT_GROUPS",
    "METRIC_NAMES",
    "NUMERIC_AXES",
    "N_BINS",
    "PARTS_DIR",
    "RESULTS_FILE",
    "SIMULATION_KEYS",
    "SUBSYSTEM_GROUPS",
    "SUMMARY_FILE",
    "SWEEP_KEYS",
    "GridAxis",
    "RandomAxis",
    "SweepResult",
    "SweepRun",
    "SweepSpec",
    "base_controllers",
    "build_scenario",
    "distribution",
    "expand",
    "load_sweep",
    "plot_sweep",
    "run_chunk",
    "run_seed",
    "run_sweep",
    "summary_axes",
    "summary_rows",
    "sweep_from_dict",
    "valid_axis_names",
    "write_summary",
]
