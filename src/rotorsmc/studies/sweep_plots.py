"""Plots of a sweep's results: box plots per controller and metrics against each axis."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .sweep_spec import SweepSpec, axis_kind
from .sweep_summary import axis_groups, group_mask, result_columns, summary_axes, summary_rows


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def plot_sweep(spec: SweepSpec, table, out: Path) -> list[Path]:
    """``boxplots.png`` (each summary metric per controller, completed runs) and, for every
    numeric summary axis, ``vs_<axis>.png`` (median and quartile band per controller against
    the axis value, and the divergence rate)."""
    from ..plots import colour, plt

    cols = result_columns(table)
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
        if axis_kind(axis) != "number":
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
