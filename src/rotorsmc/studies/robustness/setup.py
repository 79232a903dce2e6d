"""The robustness study's sweeps and options: the three shipped sensing sweeps, read from the
package's data and narrowed by the study's options (which sweeps, seeds per cell, duration).

The sweeps are ``rotorsmc/data/sweeps/<name>.toml`` (byte-identical to the repository's
``sweeps/<name>.toml``, ``base = "paper"``: the shipped paper scenario), so the study runs from
an installed package as from a checkout.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ...errors import ConfigError

SWEEP_NAMES = ("sensing_noise", "latency", "control_rate")
"""The study's sweeps, in report order: what the controllers see (docs/sweeps.md)."""

SWEEP_TITLES = {
    "sensing_noise": "Sensor noise (mocap sensing)",
    "latency": "Sensor latency",
    "control_rate": "Control rate (digital controllers)",
}

AXIS_UNITS = {
    "sensing_noise_scale": "x the datasheets' noise",
    "sensing_latency": "s",
    "sample_period": "s",
}
"""Units of the study's axes as the report's tables head them."""

AXIS_NOTES = {
    "sensing_noise_scale": "mocap sensing, 0: its sampling and latency without noise",
    "sensing_latency": "noiseless sensors, 0: the paper's ideal sensing",
    "sample_period": "ideal sensing, 0: continuous controllers as in the paper",
}
"""What the lowest level of each axis is, for the report."""


def sweep_path(name: str) -> Path:
    """The shipped file of sweep ``name`` (one of :data:`SWEEP_NAMES`)."""
    return Path(str(resources.files("rotorsmc") / "data" / "sweeps" / f"{name}.toml"))


def parse_only(text: str | Sequence[str] | None) -> tuple[str, ...]:
    """``--only``'s sweeps (comma-separated text or names) in :data:`SWEEP_NAMES` order;
    every sweep when ``None``. An unknown or empty name is a ConfigError on ``--only``."""
    if text is None:
        return SWEEP_NAMES
    items = text.split(",") if isinstance(text, str) else list(text)
    names = [str(i).strip() for i in items]
    for n in names:
        if n not in SWEEP_NAMES:
            raise ConfigError("--only", n, f"unknown sweep; valid: {','.join(SWEEP_NAMES)}")
    return tuple(n for n in SWEEP_NAMES if n in names)


@dataclass(frozen=True)
class RobustnessOptions:
    """What the study flies.

    Parameters
    ----------
    sweeps
        The sweeps to run, a subset of :data:`SWEEP_NAMES` (``--only``).
    replicates
        Disturbance and sensor realisations (seeds) per controller and level; ``None``: the
        files' (20). Fewer seeds fly the first ones of the full study (a run's seeds depend
        only on its replicate index), so a later full study on the same folder reuses them.
    duration
        Simulated time of every run, s; ``None``: the files' (100 s). Another duration makes
        other runs: a folder holding runs of one duration refuses another.
    """

    sweeps: tuple[str, ...] = SWEEP_NAMES
    replicates: int | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sweeps", parse_only(self.sweeps))
        if not self.sweeps:
            raise ConfigError("--only", "", f"names no sweep; valid: {','.join(SWEEP_NAMES)}")
        r = self.replicates
        if r is not None and (isinstance(r, bool) or not isinstance(r, int) or r < 1):
            raise ConfigError("--replicates", r, "must be an integer >= 1 (seeds per cell)")
        d = self.duration
        if d is not None and (
            isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d <= 0
        ):
            raise ConfigError("--duration", d, "must be a number of seconds > 0")

    def command(self, out: str | Path) -> str:
        """The ``rotorsmc`` command line that flies these options into ``out`` (how to run
        the workers is left out: it does not change a number)."""
        parts = ["rotorsmc", "study", "robustness", "--out", str(out)]
        if self.sweeps != SWEEP_NAMES:
            parts += ["--only", ",".join(self.sweeps)]
        if self.replicates is not None:
            parts += ["--replicates", str(self.replicates)]
        if self.duration is not None:
            parts += ["--duration", f"{self.duration:g}"]
        return " ".join(parts)


def robustness_sweeps(options: RobustnessOptions, *, allow_plugins: bool = True) -> dict:
    """The :class:`~rotorsmc.studies.sweep.spec.SweepSpec` of each of ``options.sweeps``:
    the shipped file with ``grid.replicate`` and ``simulation.duration`` replaced where the
    options give them, validated as a sweep file is (a duration too short for the paper's
    step is the sweep's own one line)."""
    from ...io import read_toml
    from ..sweep.spec import sweep_from_dict

    specs = {}
    for name in options.sweeps:
        path = sweep_path(name)
        doc = read_toml(path, "sweep")
        if options.replicates is not None:
            doc["grid"]["replicate"] = options.replicates
        if options.duration is not None:
            doc.setdefault("simulation", {})["duration"] = float(options.duration)
        specs[name] = sweep_from_dict(doc, source=str(path), allow_plugins=allow_plugins)
    return specs
