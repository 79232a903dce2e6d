"""Figures of ``rotorsmc verify``: the level against the ellipsoid, and the Monte Carlo ratio.

* :func:`levels_figure`: per subsystem, ``V2 / L`` (the level ``z1ᵀ P z1`` over the
  ellipsoid's, log scale) and ``||ζ|| / ζ̄`` over time, with the line 1 (the ellipsoid, the
  assumption), the predicted reach times (dashed) and the observed ones (dotted) marked after
  the start and each reference jump.
* :func:`monte_carlo_figure`: per subsystem, the observed over certified ultimate bound
  (``ratio_to_ultimate``: median and quartiles over the seeds, every flight as a dot) against
  the disturbance scale, with the fraction of flights whose assumption held, and the a-priori
  ``ζ̄(s)/ζ̄``.

Each takes ``ax=``-free inputs and returns the figure; :func:`plot_verify` writes the PNGs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["levels_figure", "monte_carlo_figure", "plot_verify"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def levels_figure(verification, title: str = ""):
    """The flight's certificate signals (module notes)."""
    plt = _plt()
    subs = list(verification.verdicts)
    fig, axes = plt.subplots(len(subs), 2, figsize=(12, 2.4 * len(subs)), squeeze=False)
    for row, s in enumerate(subs):
        sig = verification.signals[s]
        cert = verification.certificates[s]
        v = verification.verdicts[s]
        ax, az = axes[row]
        ratio = np.maximum(sig.level / cert.level, 1e-12)
        ax.semilogy(sig.time, ratio, lw=0.8, color="C0", label="z1ᵀPz1 / L")
        ax.axhline(1.0, color="k", lw=0.8, label="ellipsoid")
        az.semilogy(sig.time, np.maximum(sig.zeta_sup / cert.zeta_bar, 1e-12), lw=0.6, color="C1")
        az.axhline(1.0, color="k", lw=0.8)
        for p in v.reach:
            for a in (ax, az):
                a.axvline(p.start, color="0.6", lw=0.6)
                if math.isfinite(p.predicted):
                    a.axvline(p.start + p.predicted, color="C2", ls="--", lw=0.8)
                if math.isfinite(p.observed):
                    a.axvline(p.start + p.observed, color="C3", ls=":", lw=0.8)
        ax.set_ylabel(f"{s}: level / L")
        az.set_ylabel(f"{s}: ||ζ|| / ζ̄")
        ax.set_title(v.summary[:110], fontsize=7, loc="left")
        if row == 0:
            ax.plot([], [], color="C2", ls="--", label="predicted reach")
            ax.plot([], [], color="C3", ls=":", label="observed reach")
            ax.legend(fontsize=7, loc="upper right")
    for a in axes[-1]:
        a.set_xlabel("t (s)")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def monte_carlo_figure(records: list[dict], summary: dict, title: str = ""):
    """The Monte Carlo's ratio against the scale (module notes)."""
    plt = _plt()
    scales = sorted({r["scale"] for r in records})
    subs = [s for s in ("z", "phi", "theta", "psi") if f"{s}_ratio_to_ultimate" in records[0]]
    fig, axes = plt.subplots(1, len(subs), figsize=(3.6 * len(subs), 3.4), squeeze=False)
    for ax, s in zip(axes[0], subs, strict=True):
        for sc in scales:
            vals = [r[f"{s}_ratio_to_ultimate"] for r in records if r["scale"] == sc]
            vals = np.array([v for v in vals if v is not None and math.isfinite(v)])
            if vals.size:
                ax.plot(np.full(vals.size, sc), vals, ".", color="C0", alpha=0.25, ms=3)
                q1, q2, q3 = np.quantile(vals, [0.25, 0.5, 0.75])
                ax.errorbar(sc, q2, yerr=[[q2 - q1], [q3 - q2]], fmt="o", color="C0", ms=4)
        held = [summary["scales"][repr(sc)]["subsystems"][s]["assumption_held"] for sc in scales]
        prior = [
            summary["scales"][repr(sc)]["subsystems"][s]["zeta_bar_a_priori_ratio"] for sc in scales
        ]
        ax.axhline(1.0, color="k", lw=0.8)
        ax.plot(scales, prior, "--", color="C1", label="a-priori ζ̄(s)/ζ̄")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("disturbance scale")
        ax.set_title(s)
        ax2 = ax.twinx()
        ax2.plot(scales, [np.nan if h is None else h for h in held], "s-", color="C2", ms=3)
        ax2.set_ylim(-0.05, 1.05)
        if s == subs[-1]:
            ax2.set_ylabel("fraction with the assumption held", color="C2")
        if s == subs[0]:
            ax.set_ylabel("observed / certified ultimate bound")
            ax.legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_verify(verification, records, summary, out: Path, title: str = "") -> list[Path]:
    """Write ``certificate_levels.png`` and (with a Monte Carlo) ``monte_carlo.png``."""
    plt = _plt()
    files = []
    fig = levels_figure(verification, title)
    path = Path(out) / "certificate_levels.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files.append(path)
    if records:
        fig = monte_carlo_figure(records, summary, title)
        path = Path(out) / "monte_carlo.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    return files
