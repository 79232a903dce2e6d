"""Plots of a sweep's results: box plots per controller and metrics against each axis."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .spec import SweepSpec, axis_kind
from .summary import (
    axis_groups,
    divergence_rate,
    group_mask,
    metric_label,
    metric_unit,
    ranked,
    result_columns,
    summary_axes,
    summary_rows,
)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def axis_label(axis: str) -> str:
    """A swept axis with its unit, as the x label of ``vs_<axis>.png``."""
    from ...conventions import STATE_NAMES, STATE_UNITS

    head, _, tail = axis.partition(".")
    if axis == "disturbance_scale":
        return f"{axis} [× base disturbances]"
    if axis in ("mass_error", "inertia_error"):
        return f"{axis} [relative: 0.1 = 10 % more than modelled]"
    if head == "initial_offset" and tail in STATE_NAMES:
        return f"{axis} [{STATE_UNITS[STATE_NAMES.index(tail)]}]"
    return axis


def controller_order(spec: SweepSpec, table) -> list[dict]:
    """The controllers as the plots order them: :func:`ranked` on the first summary metric
    (divergence rate first, then the median of the completed runs)."""
    return ranked(summary_rows(spec, table, None, spec.summary_metrics[0]))


def plot_sweep(spec: SweepSpec, table, out: Path) -> list[Path]:
    """``boxplots.png`` (each summary metric per controller, completed runs) and, for every
    numeric summary axis, ``vs_<axis>.png`` (median and quartile band per controller against
    the axis value, and the divergence rate)."""
    from ...plots import plt

    cols = result_columns(table)
    files = [out / "boxplots.png"]
    fig = boxplot_figure(spec, table)
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    for axis in summary_axes(spec, cols):
        if axis_kind(axis) != "number":
            continue
        fig = versus_figure(spec, table, axis)
        files.append(out / f"vs_{_safe(axis)}.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def boxplot_figure(spec: SweepSpec, table):
    """Box plots of each summary metric per controller over its completed runs.

    Controllers are in :func:`controller_order` (best first), each tick says how many runs
    completed and the share that diverged, and the box of a controller with diverged runs is
    hatched: it shows only the runs that survived."""
    from ...plots import colour, plt

    cols = result_columns(table)
    completed = cols["status"] == "completed"
    order = controller_order(spec, table)
    metrics = spec.summary_metrics
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(4.2 * ncol, 3.6 * nrow), squeeze=False, constrained_layout=True
    )
    for ax, m in zip(axes.ravel(), metrics, strict=False):
        data, labels = [], []
        for r in order:
            c = r["controller"]
            sel = (cols["controller"] == c) & completed
            v = cols[m][sel].astype(float)
            data.append(v[np.isfinite(v)])
            rate = 100.0 * divergence_rate(r)
            labels.append(f"{c}\n{int(sel.sum())}/{r['runs']} ok\n{rate:.0f} % diverged")
        shown = [d if d.size else np.array([np.nan]) for d in data]
        bp = ax.boxplot(
            shown,
            tick_labels=labels,
            patch_artist=True,
            showfliers=True,
            medianprops={"color": "black"},
        )
        for patch, r in zip(bp["boxes"], order, strict=True):
            patch.set_facecolor(colour(r["controller"]))
            patch.set_alpha(0.5)
            if r["diverged"]:
                patch.set_hatch("///")
        _log_if_wide(ax, data)
        unit = metric_unit(m)
        ax.set_title(metric_label(m))
        ax.set_ylabel(unit or m)
        ax.tick_params(axis="x", labelsize=7)
    for ax in axes.ravel()[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{spec.name}: completed runs per controller, best first by divergence rate, then median "
        f"{metrics[0]}\n(hatched: some runs diverged; the box holds only the runs that completed)",
        fontsize=10,
    )
    return fig


def versus_figure(spec: SweepSpec, table, axis: str):
    """Each summary metric's median and Q1-Q3 band per controller against ``axis``, and the
    divergence rate; a median drawn as an open marker stands for a group in which some runs
    diverged (it is over the completed ones only)."""
    from ...plots import colour, plt

    cols = result_columns(table)
    completed = cols["status"] == "completed"
    controllers = [r["controller"] for r in controller_order(spec, table)]
    metrics = spec.summary_metrics
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(
        nrow,
        ncol + 1,
        figsize=(4.0 * (ncol + 1), 3.3 * nrow),
        squeeze=False,
        constrained_layout=True,
    )
    xlabel = axis_label(axis)
    for ax, m in zip(axes[:, :ncol].ravel(), metrics, strict=False):
        all_rows = summary_rows(spec, table, axis, m)
        for c in controllers:
            rows = [r for r in all_rows if r["controller"] == c]
            x = _group_centres(spec, cols, axis, c)
            med = np.array([r["median"] for r in rows])
            ax.plot(x, med, "-", color=colour(c), label=c)
            div = np.array([r["diverged"] > 0 for r in rows], dtype=bool)
            ax.plot(x[~div], med[~div], "o", color=colour(c), ms=3)
            ax.plot(x[div], med[div], "o", color=colour(c), mfc="white", ms=4)
            ax.fill_between(
                x,
                [r["q1"] for r in rows],
                [r["q3"] for r in rows],
                color=colour(c),
                alpha=0.2,
                lw=0,
            )
        _log_if_wide(ax, [cols[m][completed].astype(float)])
        ax.set(xlabel=xlabel, ylabel=metric_unit(m) or m, title=f"{m} (median, Q1–Q3)")
    for ax in axes[:, :ncol].ravel()[len(metrics) :]:
        ax.set_visible(False)
    ax = axes[0, ncol]
    rows_all = summary_rows(spec, table, axis, metrics[0])
    for c in controllers:
        rows = [r for r in rows_all if r["controller"] == c]
        x = _group_centres(spec, cols, axis, c)
        ax.plot(
            x,
            [100.0 * divergence_rate(r) for r in rows],
            "o-",
            color=colour(c),
            label=c,
            ms=3,
        )
    ax.set(xlabel=xlabel, ylabel="diverged runs [%]", title="diverged runs", ylim=(-5, 105))
    ax.legend(loc="best", fontsize=8)
    for ax in axes[1:, ncol]:
        ax.set_visible(False)
    fig.suptitle(
        f"{spec.name}: metrics against {axis} (open marker: some runs of that group diverged; "
        "the median is over the completed ones)",
        fontsize=10,
    )
    return fig


def _group_centres(spec: SweepSpec, cols: dict, axis: str, controller: str) -> np.ndarray:
    in_c = cols["controller"] == controller
    xs = []
    for _, g in axis_groups(spec, cols, axis):
        if not (in_c & group_mask(cols[axis], g)).any():
            continue
        xs.append(g[1] if g[0] == "eq" else 0.5 * (g[1] + g[2]))
    return np.array(xs, dtype=float)


def _log_if_wide(ax, data: list[np.ndarray]) -> None:
    v = np.concatenate([np.asarray(d, dtype=float) for d in data]) if data else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size and v.min() > 0 and v.max() / v.min() > 100.0:
        ax.set_yscale("log")
