"""Figures: a quick look at one run, and the paper's figures 2-6 (see the study module).

Plot functions take ``ax=`` or a figure path, label axes with units and return handles. The
Agg backend is used so figures work on machines without a screen.
"""

from __future__ import annotations

from collections.abc import Mapping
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


# ----------------------------------------------------------------------------- paper figures

FIGURE_DPI = 110
"""Resolution of the study's PNG figures (moderate: the study must stay under a minute)."""

MAX_POINTS_PER_LINE = 5000
"""Most points drawn per line; longer traces are reduced by :func:`envelope_decimate`."""

REFERENCE_STYLE = {"color": "0.45", "ls": "--", "lw": 1.1}
"""Reference trajectories: dashed grey throughout (the controllers keep their colours)."""


def envelope_decimate(
    t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS_PER_LINE
) -> tuple[np.ndarray, np.ndarray]:
    """Reduce a trace to at most ``max_points`` samples, keeping its envelope.

    Plain striding would alias a chattering control signal (ISMC switches at the integration
    rate) into a false low-frequency pattern. Instead the samples are cut into buckets and each
    bucket contributes its minimum and its maximum, in time order, so the drawn band covers
    exactly the values the signal took.
    """
    t = np.asarray(t)
    y = np.asarray(y)
    n = t.size
    if n <= max_points:
        return t, y
    width = -(-n // max(max_points // 2, 1))  # samples per bucket (ceil)
    n_buckets = -(-n // width)  # the last bucket may be short; 2 n_buckets <= max_points
    # Pad the short last bucket with its own last sample so min/max are unchanged.
    idx = np.minimum(np.arange(n_buckets * width), n - 1).reshape(n_buckets, width)
    yb = y[idx]
    i_min = np.argmin(yb, axis=1)
    i_max = np.argmax(yb, axis=1)
    rows = np.arange(n_buckets)
    first = idx[rows, np.minimum(i_min, i_max)]
    second = idx[rows, np.maximum(i_min, i_max)]
    keep = np.column_stack([first, second]).ravel()
    return t[keep], y[keep]


def _line(ax, t, y, **kw):
    td, yd = envelope_decimate(t, y)
    return ax.plot(td, yd, **kw)


def _reference_source(results: Mapping[str, SimulationResult]) -> SimulationResult:
    """The run whose logged reference is drawn: the longest one (all share x, y, z, ψ refs)."""
    return max(results.values(), key=lambda r: r.time.size)


def _finish(
    fig,
    results: Mapping[str, SimulationResult],
    title: str,
    path,
    dpi: int,
    reference: str | None = "reference",
):
    """Shared legend (controllers, then a dashed entry labelled ``reference``), title, save."""
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=colour(lbl), lw=1.6, label=_legend_label(lbl, r))
        for lbl, r in results.items()
    ]
    if reference is not None:
        handles.append(Line2D([], [], label=reference, **REFERENCE_STYLE))
    # One row when the labels fit the figure's width, else two.
    width_chars = fig.get_figwidth() * 11.0
    n_chars = sum(len(h.get_label()) + 6 for h in handles)
    ncol = len(handles) if n_chars <= width_chars else -(-len(handles) // 2)
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol, frameon=False, fontsize=9)
    fig.suptitle(title, fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
    return fig


def _legend_label(label: str, result: SimulationResult) -> str:
    if result.status == "completed":
        return label
    return f"{label} (diverged at {result.t_end:.3g} s, clipped)"


def _scale_to_completed(ax, results: Mapping[str, SimulationResult], kept: list[np.ndarray]):
    """Fit the y axis to the completed runs (and references) when some run diverged.

    A diverged run grows without bound before it stops and would squeeze every other trace
    into a flat line; its trace is clipped instead, and a dotted line marks where it stopped.
    """
    diverged = {lbl: r for lbl, r in results.items() if r.status != "completed"}
    if not diverged or not kept:
        return
    for lbl, r in diverged.items():
        ax.axvline(r.t_end, color=colour(lbl), ls=":", lw=0.9)
    values = np.concatenate([np.ravel(k) for k in kept])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return
    lo, hi = float(values.min()), float(values.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    ax.set_ylim(lo - pad, hi + pad)


def _state_panels(results, panels, *, angle_refs=False):
    """2 x 2 panels of states against time.

    ``panels`` is a list of (row, column, state index, reference signal index or None, scale,
    y label); ``scale`` converts rad to deg where the label says so.
    """
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.8), sharex=True, layout="constrained")
    src = _reference_source(results)
    for r, c, si, ri, scale, ylabel in panels:
        ax = axes[r, c]
        kept = []
        for label, res in results.items():
            y = scale * res.states[:, si]
            _line(ax, res.time, y, color=colour(label), lw=0.9)
            if res.status == "completed":
                kept.append(y)
            if angle_refs and ri is not None:
                # φ_ref and θ_ref are each controller's own virtual references (eq 47-48).
                yr = scale * res.signals[:, ri]
                _line(ax, res.time, yr, color=colour(label), lw=0.7, ls="--", alpha=0.8)
                if res.status == "completed":
                    kept.append(yr)
        if not angle_refs and ri is not None:
            yr = scale * src.signals[:, ri]
            _line(ax, src.time, yr, zorder=5, **REFERENCE_STYLE)
            kept.append(yr)
        _scale_to_completed(ax, results, kept)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.5)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    return fig, axes


def figure2_xy(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 2 of the paper: x and y positions (top) and velocities (bottom) of every run."""
    from .conventions import S, Sig

    panels = [
        (0, 0, S.X, Sig.X_REF, 1.0, "x [m]"),
        (0, 1, S.Y, Sig.Y_REF, 1.0, "y [m]"),
        (1, 0, S.VX, Sig.VX_REF, 1.0, "ẋ [m/s]"),
        (1, 1, S.VY, Sig.VY_REF, 1.0, "ẏ [m/s]"),
    ]
    fig, _ = _state_panels(results, panels)
    return _finish(fig, results, "Fig. 2: x and y positions and velocities", path, dpi)


def figure3_z_psi(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 3 of the paper: altitude z and yaw ψ (top) and their rates (bottom)."""
    from .conventions import S, Sig

    deg = float(np.degrees(1.0))
    panels = [
        (0, 0, S.Z, Sig.Z_REF, 1.0, "z [m]"),
        (0, 1, S.PSI, Sig.PSI_REF, deg, "ψ [deg]"),
        (1, 0, S.VZ, Sig.VZ_REF, 1.0, "ż [m/s]"),
        (1, 1, S.R, Sig.R_REF, deg, "ψ̇ [deg/s]"),
    ]
    fig, _ = _state_panels(results, panels)
    return _finish(fig, results, "Fig. 3: altitude z and yaw ψ, and their rates", path, dpi)


def figure4_attitude(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 4 of the paper: roll φ and pitch θ (top) and their rates (bottom).

    The attitude references are each controller's own virtual references (eq 47-48), so they
    are drawn dashed in the controller's colour rather than once in grey.
    """
    from .conventions import S, Sig

    deg = float(np.degrees(1.0))
    panels = [
        (0, 0, S.PHI, Sig.PHI_REF, deg, "φ [deg]"),
        (0, 1, S.THETA, Sig.THETA_REF, deg, "θ [deg]"),
        (1, 0, S.P, None, deg, "φ̇ [deg/s]"),
        (1, 1, S.Q, None, deg, "θ̇ [deg/s]"),
    ]
    fig, _ = _state_panels(results, panels, angle_refs=True)
    return _finish(
        fig,
        results,
        "Fig. 4: roll φ and pitch θ, and their rates",
        path,
        dpi,
        reference="virtual references (eq 47-48)",
    )


def figure5_trajectory_3d(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 5 of the paper: the 3-D trajectories of every run and the reference."""
    from .conventions import S, Sig

    fig = plt.figure(figsize=(8.5, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    src = _reference_source(results)
    n_max = MAX_POINTS_PER_LINE
    k = max(1, -(-src.time.size // n_max))
    ref = src.signals[::k][:, [Sig.X_REF, Sig.Y_REF, Sig.Z_REF]]
    paths = {}
    for label, res in results.items():
        k = max(1, -(-res.time.size // n_max))
        paths[label] = res.states[::k][:, [S.X, S.Y, S.Z]]
    # As in the 2-D figures, a diverged run is clipped to the box of the completed runs and
    # the reference (mplot3d does not clip lines to the axes itself).
    kept = [ref] + [p for lbl, p in paths.items() if results[lbl].status == "completed"]
    box = np.concatenate(kept)
    lo, hi = box.min(axis=0), box.max(axis=0)
    pad = 0.08 * np.maximum(hi - lo, 0.1)
    lo, hi = lo - pad, hi + pad
    for label, p in paths.items():
        if results[label].status != "completed":
            p = np.where(np.all((p >= lo) & (p <= hi), axis=1)[:, None], p, np.nan)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colour(label), lw=0.9)
        last = p[np.all(np.isfinite(p), axis=1)]
        if last.shape[0]:
            ax.scatter(*last[-1], color=colour(label), s=12)
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], **REFERENCE_STYLE)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=24, azim=-60)
    return _finish(
        fig, results, "Fig. 5: trajectories in space (dots: last sample in view)", path, dpi
    )


def figure6_controls(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 6 of the paper: the control actions ū_z, τψ, τφ, τθ of every run.

    These are the controllers' outputs before the control-signal disturbances are added
    (the applied inputs are in the run data).
    """
    from .conventions import Sig

    fig, axes = plt.subplots(2, 2, figsize=(11, 6.8), sharex=True, layout="constrained")
    panels = [
        (0, 0, Sig.UZ_BAR, "ū_z [m/s²]"),
        (0, 1, Sig.TAU_PSI_CMD, "τψ [N m]"),
        (1, 0, Sig.TAU_PHI_CMD, "τφ [N m]"),
        (1, 1, Sig.TAU_THETA_CMD, "τθ [N m]"),
    ]
    # Draw the busiest (chattering) signals first, and faded, so the smoother ones stay
    # visible on top of a switching controller's band.
    chat = {lbl: float(r.metrics.get("chattering", 0.0)) for lbl, r in results.items()}
    order = sorted(results, key=lambda lbl: -chat[lbl])
    quiet = min(chat.values()) if chat else 0.0
    for r, c, si, ylabel in panels:
        ax = axes[r, c]
        for label in order:
            res = results[label]
            alpha = 0.45 if len(results) > 1 and chat[label] > 10.0 * max(quiet, 1e-12) else 1.0
            _line(ax, res.time, res.signals[:, si], color=colour(label), lw=0.7, alpha=alpha)
        kept = [r.signals[:, si] for r in results.values() if r.status == "completed"]
        _scale_to_completed(ax, results, kept)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.5)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    return _finish(
        fig,
        results,
        "Fig. 6: control actions (before the control-signal disturbances)",
        path,
        dpi,
        reference=None,
    )


PAPER_FIGURES = {
    "fig2": figure2_xy,
    "fig3": figure3_z_psi,
    "fig4": figure4_attitude,
    "fig5": figure5_trajectory_3d,
    "fig6": figure6_controls,
}
"""The paper's figures 2-6 by file stem, each ``f(results, path) -> Figure``."""
