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


CONTROLLER_STYLES = {
    "pd": {"ls": "-", "lw": 1.0, "zorder": 2.0},
    # ISMC tracks as closely as the designed RC: a wide translucent line under the RCs' (which
    # leave it visible on both sides) and over PD's large swings (seen through it).
    "ismc": {"ls": "-", "lw": 3.0, "alpha": 0.65, "zorder": 2.2},
    "rc": {"ls": ":", "lw": 1.4, "zorder": 2.3},
    "rc-paper": {"ls": ":", "lw": 1.4, "zorder": 2.3},
    "rc-designed": {"ls": "-.", "lw": 1.2, "zorder": 2.4},
}
"""Line style, width and drawing order per controller (figs 2-5): where two controllers'
traces coincide, both stay visible (a narrow patterned line over a wide translucent one)."""


def colour(label: str) -> str:
    return CONTROLLER_COLOURS.get(label, "tab:purple")


def style(label: str) -> dict:
    """``plot`` keywords (colour, line style, width, alpha, z-order) of a controller's trace."""
    return {"color": colour(label), **CONTROLLER_STYLES.get(label, {"ls": "--", "lw": 1.1})}


MAX_BINS = 2000
"""Most bins a long signal is drawn from (a min-max band and a mean line per bin)."""


def bin_envelope(
    t: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    mean: np.ndarray,
    max_bins: int = MAX_BINS,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-bin time (mean), minimum of ``lo``, maximum of ``hi`` and mean of ``mean``.

    A series of at most ``max_bins`` samples is returned as it is. Otherwise consecutive
    samples are grouped into at most ``max_bins`` bins: the band [lo, hi] still covers every
    value the signal took (nothing aliased), and ``mean`` is weighted by ``weights`` (the
    interval each logged sample stands for; equal weights if None).
    """
    t = np.asarray(t, dtype=float)
    lo, hi, mean = (np.asarray(a, dtype=float) for a in (lo, hi, mean))
    n = t.size
    if n <= max_bins:
        return t, lo, hi, mean
    width = -(-n // max(max_bins, 1))
    starts = np.arange(0, n, width)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    count = np.diff(np.append(starts, n))
    tb = np.add.reduceat(t, starts) / count
    wsum = np.add.reduceat(w, starts)
    mb = np.add.reduceat(mean * w, starts) / np.where(wsum > 0, wsum, 1.0)
    return tb, np.minimum.reduceat(lo, starts), np.maximum.reduceat(hi, starts), mb


def interval_weights(result: SimulationResult) -> np.ndarray:
    """The time each logged sample's min/max/mean covers: the gap since the previous sample
    (the first sample stands for itself, one step)."""
    t = result.time
    w = np.empty(t.size)
    if t.size:
        w[0] = float(getattr(result.scenario, "step", 0.0)) or 1.0
        w[1:] = np.diff(t)
    return w


def signal_bins(result: SimulationResult, index: int, scale: float = 1.0, max_bins: int = MAX_BINS):
    """(t, min, max, mean) of signal ``index`` of a run, in at most ``max_bins`` bins, from the
    logged interval envelopes (``signal_min``/``signal_max``/``signal_mean``)."""
    return bin_envelope(
        result.time,
        scale * result.signal_min[:, index],
        scale * result.signal_max[:, index],
        scale * result.signal_mean[:, index],
        max_bins,
        interval_weights(result),
    )


def draw_band(
    ax, t, lo, hi, mean, *, color, alpha=0.3, gid=None, fill_zorder=1.0, alpha_line=None, **line_kw
):
    """A signal as its min-max band (``fill_between``: a PolyCollection) and its mean line.

    The band is left out where it would be invisible (never wider than 0.2 % of its span)."""
    span = float(np.nanmax(hi) - np.nanmin(lo)) if t.size else 0.0
    fill = None
    if t.size and np.nanmax(hi - lo) > 2e-3 * max(span, 1e-12):
        fill = ax.fill_between(
            t, lo, hi, color=color, alpha=alpha, lw=0, zorder=fill_zorder, gid=gid
        )
    if alpha_line is not None:
        line_kw["alpha"] = alpha_line
    (line,) = ax.plot(t, mean, color=color, gid=gid, **line_kw)
    return fill, line


def _decimated(result: SimulationResult) -> int:
    """Steps per logged sample (1 when every step is logged)."""
    step = float(getattr(result.scenario, "step", 0.0))
    if result.time.size < 3 or step <= 0:
        return 1
    return max(1, round(float(result.time[2] - result.time[1]) / step))


def quicklook(result: SimulationResult, path: str | Path | None = None, *, label: str = "run"):
    """Positions against references, attitude, and the four control actions of one run.

    The control actions are drawn from the logged interval envelopes: a band from each
    interval's minimum to its maximum and a line through its mean, in at most
    :data:`MAX_BINS` bins. A decimated log of a switching controller (ISMC alternates between
    ±ρ every step) so shows the band it switches in, not an aliased value; and a run of any
    length draws a few thousand points per trace.
    """
    from .conventions import Sig

    # A fixed layout: constrained layout would cost a second full draw of the figure.
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.6), sharex=True)
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.9, wspace=0.16, hspace=0.24)
    t = result.time
    ref = result.reference
    st = result.states
    for i, (name, si, ri) in enumerate((("x", 0, 0), ("y", 2, 2), ("z", 4, 4))):
        ax = axes[0, 0]
        _line(ax, t, st[:, si], color=f"C{i}", label=name)
        _line(ax, t, ref[:, ri], color=f"C{i}", ls="--", lw=0.8)
    axes[0, 0].set(ylabel="position [m]", title="positions (dashed: reference)")
    axes[0, 0].legend(loc="best")
    for i, (name, si) in enumerate((("φ", 6), ("θ", 8), ("ψ", 10))):
        _line(axes[0, 1], t, np.degrees(st[:, si]), color=f"C{i}", label=name)
    axes[0, 1].set(ylabel="angle [deg]", title="attitude")
    axes[0, 1].legend(loc="best")
    c = colour(label)
    for ax, si, name, unit in (
        (axes[1, 0], Sig.UZ_BAR, "ū_z", "m/s²"),
        (axes[1, 1], Sig.TAU_PSI_CMD, "τψ", "N m"),
        (axes[2, 0], Sig.TAU_PHI_CMD, "τφ", "N m"),
        (axes[2, 1], Sig.TAU_THETA_CMD, "τθ", "N m"),
    ):
        tb, lo, hi, mb = signal_bins(result, si)
        draw_band(ax, tb, lo, hi, mb, color=c, alpha=0.35, gid=f"{label}:{name}", lw=0.7)
        ax.set(ylabel=f"{name} [{unit}]", title=f"{name} (action)")
        if lo.size:
            ax.set_title(
                f"range {np.nanmin(lo):.3g} to {np.nanmax(hi):.3g} {unit}", loc="right", fontsize=8
            )
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    le = _decimated(result)
    how = (
        f"logged every {le} steps (each sample keeps its interval's min, max, mean)"
        if le > 1
        else "logged every step"
    ) + "; actions: band = min–max over all steps, line = mean"
    fig.suptitle(f"{result.scenario.name} — {label}: {result.message}\n{how}", fontsize=10)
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
    extra_handles: list | None = None,
    legend_styles: dict | None = None,
):
    """Shared legend (controllers in their line styles, then a dashed entry labelled
    ``reference``, then ``extra_handles``; ``legend_styles`` overrides a controller's line),
    title, save."""
    from matplotlib.lines import Line2D

    handles = []
    for lbl, r in results.items():
        kw = (legend_styles or {}).get(lbl) or style(lbl)
        kw = {k: v for k, v in kw.items() if k != "zorder"}
        kw["lw"] = max(kw.get("lw", 1.0), 1.5)
        text = _legend_label(lbl, r) + kw.pop("suffix", "")
        handles.append(Line2D([], [], label=text, **kw))
    if reference is not None:
        handles.append(Line2D([], [], label=reference, **REFERENCE_STYLE))
    handles += extra_handles or []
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
            _line(ax, res.time, y, gid=label, **style(label))
            if res.status == "completed":
                kept.append(y)
            if angle_refs and ri is not None:
                # φ_ref and θ_ref are each controller's own virtual references (eq 47-48).
                yr = scale * res.signals[:, ri]
                _line(ax, res.time, yr, color=colour(label), lw=0.7, ls="--", alpha=0.8, gid=label)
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
    # Draw in the controllers' z-order (as in figs 2-4), not by depth: a wide translucent
    # trace stays under the narrow patterned ones wherever they coincide.
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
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
        ax.plot(p[:, 0], p[:, 1], p[:, 2], gid=label, **style(label))
        last = p[np.all(np.isfinite(p), axis=1)]
        if last.shape[0]:
            ax.scatter(*last[-1], color=colour(label), s=12, gid=label)
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], zorder=5, **REFERENCE_STYLE)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=24, azim=-60)
    return _finish(
        fig, results, "Fig. 5: trajectories in space (dots: last sample in view)", path, dpi
    )


SWITCHING_RATIO = 0.25
"""A run switches in a panel when its typical band (min to max within one bin, plus the jump
of its mean from bin to bin) is wider than this fraction of its whole range: ISMC's
±ρ switching is about 1, PD's and the RCs' signals below 0.02."""

SWITCHING_MEAN_BINS = 400
"""Most bins of a switching run's mean line in fig. 6 (0.25 s each over the paper's 100 s),
and each at least :data:`SWITCHING_MEAN_WINDOW` long: the average its switching applies,
which the finer bins of its band leave as noise."""

SWITCHING_MEAN_WINDOW = 0.1
"""Shortest bin, s, of a switching run's mean line in fig. 6."""

STRIP_RATIO = 1.5
"""Fig. 6 adds full-scale strips when a switching run's band spans more than this many times
the range that keeps the other runs readable."""


def _switching(lo: np.ndarray, hi: np.ndarray, mean: np.ndarray) -> bool:
    if lo.size == 0:
        return False
    span = float(np.nanmax(hi) - np.nanmin(lo))
    if not span > 0:
        return False
    width = float(np.nanmedian(hi - lo))
    jump = float(np.nanmedian(np.abs(np.diff(mean)))) if mean.size > 1 else 0.0
    return width + jump > SWITCHING_RATIO * span


def _padded(lo: float, hi: float, frac: float = 0.08) -> tuple[float, float]:
    pad = frac * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    return lo - pad, hi + pad


def _range(parts: list[np.ndarray]) -> tuple[float, float] | None:
    v = np.concatenate([np.ravel(p) for p in parts]) if parts else np.zeros(0)
    v = v[np.isfinite(v)]
    return (float(v.min()), float(v.max())) if v.size else None


def figure6_controls(
    results: Mapping[str, SimulationResult],
    path: str | Path | None = None,
    *,
    dpi: int = FIGURE_DPI,
):
    """Fig. 6 of the paper: the control actions ū_z, τψ, τφ, τθ of every run.

    These are the controllers' outputs before the control-signal disturbances are added
    (the applied inputs are in the run data). Each run is drawn from its logged interval
    envelopes in at most :data:`MAX_BINS` bins. A run that switches (ISMC: ±ρ every step) is
    drawn as its min-max band with its mean line (what its switching averages to), under the
    other runs; each panel's axis is fitted to the other runs and to that mean, so PD's and
    the RCs' signals stay readable, and a strip above each panel shows the switching band at
    full scale (grey: the range of the panel below). Diverged runs are clipped as in figs 2-4.
    """
    from matplotlib.patches import Patch

    from .conventions import Sig

    panels = [
        (0, 0, Sig.UZ_BAR, "ū_z", "m/s²"),
        (0, 1, Sig.TAU_PSI_CMD, "τψ", "N m"),
        (1, 0, Sig.TAU_PHI_CMD, "τφ", "N m"),
        (1, 1, Sig.TAU_THETA_CMD, "τθ", "N m"),
    ]
    bins = {lbl: {si: signal_bins(r, si) for *_, si, _, _ in panels} for lbl, r in results.items()}
    dur = max((float(r.time[-1] - r.time[0]) for r in results.values() if r.time.size), default=0)
    n_mean = max(1, min(SWITCHING_MEAN_BINS, int(dur / SWITCHING_MEAN_WINDOW)))
    completed = [lbl for lbl, r in results.items() if r.status == "completed"] or list(results)
    plan = {}
    for *_, si, _, _ in panels:
        switching = [lbl for lbl in results if _switching(*bins[lbl][si][1:])]
        quiet = [lbl for lbl in completed if lbl not in switching]
        # Fitted to the runs that do not switch; to the switching runs' mean when all do.
        main = _range([bins[lbl][si][k] for lbl in quiet for k in (1, 2)]) or _range(
            [
                np.nanpercentile(bins[lbl][si][3], [1, 99])
                for lbl in completed
                if bins[lbl][si][3].size
            ]
        )
        full = _range([bins[lbl][si][k] for lbl in completed for k in (1, 2)])
        plan[si] = (switching, main, full)
    strips = any(
        sw and main and full and (full[1] - full[0]) > STRIP_RATIO * (main[1] - main[0])
        for sw, main, full in plan.values()
    )

    fig = plt.figure(figsize=(11, 8.4 if strips else 6.8), layout="constrained")
    gs = fig.add_gridspec(4 if strips else 2, 2, height_ratios=[1, 2.7, 1, 2.7] if strips else None)
    first = None
    switching_any: list[str] = []
    for r, c, si, name, unit in panels:
        switching, main, full = plan[si]
        switching_any += [lbl for lbl in switching if lbl not in switching_any]
        ax = fig.add_subplot(gs[2 * r + 1 if strips else r, c], sharex=first)
        first = first or ax
        strip = fig.add_subplot(gs[2 * r, c], sharex=first) if strips else None
        for a in (ax, strip) if strips else (ax,):
            for label in sorted(results, key=lambda lbl: lbl not in switching):
                tb, lo, hi, mb = bins[label][si]
                if label in switching:
                    res = results[label]
                    tm, _, _, mm = signal_bins(res, si, max_bins=n_mean)
                    a.fill_between(
                        tb, lo, hi, color=colour(label), alpha=0.22 if a is strip else 0.14,
                        lw=0, zorder=1.0, gid=label,
                    )  # fmt: skip
                    a.plot(tm, mm, color=colour(label), lw=0.8, alpha=0.85, zorder=1.5, gid=label)
                else:
                    kw = style(label)  # its alpha is the line's (ISMC's), the band's is 0.3
                    line_alpha = kw.pop("alpha", None)
                    draw_band(
                        a, tb, lo, hi, mb, alpha=0.3, alpha_line=line_alpha, gid=label,
                        fill_zorder=1.1, **kw,
                    )  # fmt: skip
            for label, res in results.items():
                if res.status != "completed":
                    a.axvline(res.t_end, color=colour(label), ls=":", lw=0.9)
            a.grid(True, lw=0.4, alpha=0.5)
        if main is not None:
            ax.set_ylim(*_padded(*main))
        ax.set_ylabel(f"{name} [{unit}]")
        if strip is not None:
            strip.tick_params(labelbottom=False, labelsize=7)
            if full is not None and main is not None:
                lo, hi = min(full[0], main[0]), max(full[1], main[1])
                strip.set_ylim(*_padded(lo, hi))
                strip.axhspan(*ax.get_ylim(), color="0.5", alpha=0.15, lw=0, zorder=0)
            said = [
                f"{lbl} {np.nanmin(bins[lbl][si][1]):.3g} to {np.nanmax(bins[lbl][si][2]):.3g}"
                for lbl in switching
            ]
            strip.set_title(
                f"{name} full scale: " + ("; ".join(said) + f" {unit}" if said else "no switching")
                + " (grey: range below)",
                fontsize=8,
                loc="left",
            )  # fmt: skip
        if r == 0:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("t [s]")
    n_max = max((r.time.size for r in results.values()), default=0)
    means = f"per {dur / n_mean:.2g} s" if n_max > n_mean else "per logged sample"
    legend_styles = {
        lbl: {"color": colour(lbl), "lw": 1.2, "suffix": f": mean of its switching ({means})"}
        for lbl in switching_any
    }
    extra = [
        Patch(facecolor=colour(lbl), alpha=0.22, label=f"{lbl}: min–max band of its switching")
        for lbl in switching_any
    ]
    return _finish(
        fig,
        results,
        "Fig. 6: control actions (before the control-signal disturbances)",
        path,
        dpi,
        reference=None,
        extra_handles=extra,
        legend_styles=legend_styles,
    )


PAPER_FIGURES = {
    "fig2": figure2_xy,
    "fig3": figure3_z_psi,
    "fig4": figure4_attitude,
    "fig5": figure5_trajectory_3d,
    "fig6": figure6_controls,
}
"""The paper's figures 2-6 by file stem, each ``f(results, path) -> Figure``."""
