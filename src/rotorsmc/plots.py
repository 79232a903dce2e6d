"""Figures: a quick look at one run, and the paper's figures 2-6 (see the study module).

Plot functions take ``ax=`` or a figure path, label axes with units and return handles. The
Agg backend is used so figures work on machines without a screen.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import SimulationResult

CONTROLLER_COLOURS = {
    "pd": "tab:blue",
    "ismc": "tab:orange",
    "rc": "black",
    "rc-paper": "black",
    "rc-designed": "tab:green",
}
"""One colour per controller throughout (the paper: PD blue, ISMC orange, RC black)."""


def colour(label: str) -> str:
    return CONTROLLER_COLOURS.get(label, "tab:purple")


def quicklook(result: SimulationResult, path: str | Path | None = None, *, label: str = "run"):
    """Positions against references, attitude, and control actions of one run."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    t = result.time
    ref = result.reference
    st = result.states
    c = colour(label)
    for i, (name, si, ri) in enumerate((("x", 0, 0), ("y", 2, 2), ("z", 4, 4))):
        ax = axes[0, 0]
        ax.plot(t, st[:, si], color=f"C{i}", label=name)
        ax.plot(t, ref[:, ri], color=f"C{i}", ls="--", lw=0.8)
    axes[0, 0].set(xlabel="t [s]", ylabel="position [m]", title="positions (dashed: reference)")
    axes[0, 0].legend(loc="best")
    for i, (name, si) in enumerate((("φ", 6), ("θ", 8), ("ψ", 10))):
        axes[0, 1].plot(t, np.degrees(st[:, si]), color=f"C{i}", label=name)
    axes[0, 1].set(xlabel="t [s]", ylabel="angle [deg]", title="attitude")
    axes[0, 1].legend(loc="best")
    act = result.actions
    axes[1, 0].plot(t, act[:, 0], color=c, lw=0.6)
    axes[1, 0].set(xlabel="t [s]", ylabel="ū_z [m/s²]", title="altitude action")
    for i, name in enumerate(("τφ", "τθ", "τψ")):
        axes[1, 1].plot(t, act[:, i + 1], color=f"C{i}", lw=0.6, label=name)
    axes[1, 1].set(xlabel="t [s]", ylabel="torque [N m]", title="torque actions")
    axes[1, 1].legend(loc="best")
    fig.suptitle(f"{result.scenario.name} — {label}: {result.message}")
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
