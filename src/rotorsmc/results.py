"""The outcome of one run: a typed result with a status, whatever backend produced it.

A run that diverges is not an error: its status says when and why (one of
:data:`STATUS_REASONS`), and the data up to the last valid step is kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .compiled.layout import (
    STATUS_COMPLETED,
    STATUS_FAILED,
    STATUS_INTERRUPTED,
)
from .conventions import N_CHANNELS, SUBSYSTEMS, Sig, log_columns

if TYPE_CHECKING:  # pragma: no cover
    from .scenario import Scenario

STATUS_CODES = {
    "completed": 0,
    "nonfinite": 1,
    "attitude": 2,
    "position": 3,
    "interrupted": 4,
    "failed": 5,
}
"""Status code of each way a run ends (the kernel writes codes 0-3; 4 is Ctrl-C; 5 a user's
plug-in that raised, on the reference backend)."""
STATUS_NAMES = ("completed", "diverged", "diverged", "diverged", "interrupted", "failed")
STATUS_REASONS = (
    "",
    "non-finite state",
    "|phi| or |theta| reached pi/2 (outside the model's validity)",
    "position beyond the divergence bound",
    "interrupted (Ctrl-C)",
    "a plug-in raised an exception",
)


def status_message(status: int, k: int, step: float, detail: str = "") -> str:
    """One line describing how a run ended (``detail``: what a failed plug-in said)."""
    if status == STATUS_COMPLETED:
        return f"completed at t = {k * step:.6g} s"
    if status == STATUS_INTERRUPTED:
        return f"interrupted at t = {k * step:.6g} s (the run up to there is kept)"
    if status == STATUS_FAILED:
        return (
            f"failed at t = {(k + 1) * step:.6g} s: {detail or STATUS_REASONS[status]} "
            f"(the run up to t = {k * step:.6g} s is kept)"
        )
    return (
        f"diverged at t = {(k + 1) * step:.6g} s: {STATUS_REASONS[status]} "
        f"(last finite state kept at t = {k * step:.6g} s)"
    )


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one run. Arrays are sampled at ``time`` (every ``log_every`` steps).

    Attributes
    ----------
    time
        (n,) s.
    states
        (n, 12) plant state in the paper order (conventions.STATE_NAMES, SI units).
    controller_states
        (n, 8): two per subsystem (ISMC: G∫(Ae + Bu0); RC: ∫φ and u).
    rotor_states
        (n, 8) rotor thrusts, N (zeros when rotors are off).
    signals
        (n, Sig.N) every output signal (conventions.SIGNAL_NAMES) at the logged samples.
    signal_min, signal_max, signal_mean
        (n, Sig.N) each signal's min, max and mean over the steps since the previous logged
        sample (this one included): what a decimated log would otherwise alias (a
        sliding-mode control switching every step). Equal to ``signals`` at log_every = 1.
    status
        ``"completed"``, ``"diverged"``, ``"interrupted"`` or ``"failed"`` (a user's plug-in
        raised; ``message`` gives its exception); ``t_end`` the last valid time, s;
        ``message``.
    metrics
        Metrics over [0, t_end] computed at every step (not from the decimated log).
    log_file, log_stride
        For a log streamed to a file: its path, and the stride of the in-memory preview
        (every ``log_stride``-th logged sample); else None and 1.
    """

    scenario: Scenario
    time: np.ndarray
    states: np.ndarray
    controller_states: np.ndarray
    rotor_states: np.ndarray
    signals: np.ndarray
    status: str
    status_code: int
    t_end: float
    message: str
    metrics: dict = field(default_factory=dict)
    signal_min: np.ndarray | None = None
    signal_max: np.ndarray | None = None
    signal_mean: np.ndarray | None = None
    log_file: Path | None = None
    log_stride: int = 1

    def __post_init__(self) -> None:
        for name in ("signal_min", "signal_max", "signal_mean"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, self.signals)

    @property
    def reference(self) -> np.ndarray:
        """(n, 12) reference state (virtual attitude references for φ and θ)."""
        return self.signals[:, Sig.X_REF : Sig.X_REF + 12]

    @property
    def actions(self) -> np.ndarray:
        """(n, 4) control actions (ū_z m/s², τφ, τθ, τψ N m) before disturbances."""
        return self.signals[:, Sig.UZ_BAR : Sig.UZ_BAR + 4]

    @property
    def inputs(self) -> np.ndarray:
        """(n, 4) applied inputs (u_z N, τφ, τθ, τψ N m)."""
        return self.signals[:, Sig.UZ : Sig.UZ + 4]

    @property
    def disturbances(self) -> np.ndarray:
        """(n, 10) disturbance values per channel (conventions.CHANNELS)."""
        return self.signals[:, Sig.DIST0 : Sig.DIST0 + N_CHANNELS]

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Sliding variables (σ or Φ) and RC adjoint variables per subsystem."""
        d = {}
        for i, s in enumerate(SUBSYSTEMS):
            d[f"surface_{s}"] = self.signals[:, Sig.SURF0 + i]
            d[f"adjoint_{s}"] = self.signals[:, Sig.ADJ0 + i]
        return d

    @property
    def position_error(self) -> np.ndarray:
        """(n, 3) translational error (x, y, z) - reference, m."""
        return self.states[:, [0, 2, 4]] - self.signals[:, [Sig.X_REF, Sig.Y_REF, Sig.Z_REF]]

    def columns(self) -> dict[str, np.ndarray]:
        """Every logged signal by name (time, states, controller states, signals, and each
        signal's ``_min``, ``_max`` and ``_mean`` over its interval when the log is
        decimated)."""
        envelope = None
        if not (self.signal_min is self.signals and self.signal_max is self.signals):
            envelope = (self.signal_min, self.signal_max, self.signal_mean)
        return log_columns(
            self.time,
            self.states,
            self.controller_states,
            self.signals,
            envelope,
            self.scenario.controller,
            not self.scenario.sensing.ideal,
        )

    def summary(self) -> dict:
        """Status, t_end, message and metrics (what ``metrics.json`` holds)."""
        return {
            "scenario": self.scenario.name,
            "controller": getattr(self.scenario.controller, "label", self.scenario.controller.name),
            "status": self.status,
            "t_end": self.t_end,
            "message": self.message,
            "metrics": self.metrics,
        }

    def save(self, path: str | Path) -> Path:
        """Write the time series as a self-describing Parquet file (units in the metadata)."""
        from .io import write_timeseries

        return write_timeseries(self, Path(path))
