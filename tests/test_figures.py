"""What the figures show: switching drawn as an envelope, every controller visible, units, and
sweep rankings that account for divergence.

The paper's four controllers fly the study scenario (100 s, logged every 10 steps) once per
module; the figure tests inspect the artists the plot functions return, or their pixels.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pyarrow as pa
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.collections import PolyCollection

import rotorsmc
from rotorsmc.conventions import Sig
from rotorsmc.plots import (
    MAX_BINS,
    MAX_POINTS_PER_LINE,
    PAPER_FIGURES,
    bin_envelope,
    figure6_controls,
    plt,
    quicklook,
)
from rotorsmc.studies.paper.setup import DEFAULT_CONTROLLERS, study_scenario
from rotorsmc.studies.sweep.plots import boxplot_figure, versus_figure
from rotorsmc.studies.sweep.spec import METRIC_NAMES, sweep_from_dict
from rotorsmc.studies.sweep.summary import (
    controller_ranking,
    divergence_rate,
    metric_unit,
    ranked,
    write_summary,
)

LOG_EVERY = 10


@pytest.fixture(scope="module")
def runs():
    scenario = study_scenario()
    assert scenario.log_every == LOG_EVERY
    return {
        label: rotorsmc.simulate(scenario.with_controller(label), log_every=LOG_EVERY)
        for label in DEFAULT_CONTROLLERS
    }


def _axes(fig, ylabel_start: str):
    return [ax for ax in fig.axes if ax.get_ylabel().startswith(ylabel_start)]


def _poly_extent(ax, gid=None) -> tuple[float, float]:
    ys = [
        p.vertices[:, 1]
        for c in ax.collections
        if isinstance(c, PolyCollection) and (gid is None or c.get_gid() == gid)
        for p in c.get_paths()
    ]
    assert ys, f"no envelope (PolyCollection) drawn in {ax.get_ylabel()!r}"
    y = np.concatenate(ys)
    return float(y.min()), float(y.max())


# ----------------------------------------------------------------------------- quick look


def test_decimated_log_keeps_the_switching_the_samples_alias(runs):
    r = runs["ismc"]
    u = r.signals[:, Sig.UZ_BAR]
    lo, hi = r.signal_min[:, Sig.UZ_BAR], r.signal_max[:, Sig.UZ_BAR]
    assert np.all(lo <= u) and np.all(u <= hi)
    # ISMC switches between about ±15 m/s² within (nearly) every 10-step interval...
    width = (hi - lo)[1:]
    assert np.median(width) > 25.0
    # ...which the samples alone cannot show: one value per interval.
    amplitude = max(-lo.min(), hi.max())
    assert amplitude > 14.0


def test_quicklook_of_a_decimated_ismc_run_draws_the_switching_envelope(runs):
    r = runs["ismc"]
    fig = quicklook(r, label="ismc")
    try:
        for ylabel, si in (("ū_z", Sig.UZ_BAR), ("τφ", Sig.TAU_PHI_CMD)):
            (ax,) = _axes(fig, ylabel)
            lo, hi = _poly_extent(ax)
            # The band reaches the logged extremes of the switching, both signs.
            assert lo == pytest.approx(r.signal_min[:, si].min())
            assert hi == pytest.approx(r.signal_max[:, si].max())
            assert lo < -0.9 * max(abs(lo), hi) and hi > 0.9 * max(abs(lo), hi)
            # The mean line is drawn over it, far inside the band.
            (line,) = [ln for ln in ax.lines if ln.get_gid()]
            assert np.nanmax(np.abs(line.get_ydata())) < 0.7 * max(abs(lo), hi)
        assert "logged every 10 steps" in fig._suptitle.get_text()
    finally:
        plt.close(fig)


def test_quicklook_of_a_long_run_draws_a_few_thousand_points_per_trace(runs):
    # A 700 s run logged at 100 Hz: 70 000 samples, drawn from per-bin envelopes.
    r = runs["ismc"]
    k = 7
    n = r.time.size
    h = float(r.time[1] - r.time[0])
    long = dataclasses.replace(
        r,
        time=np.arange(k * n) * h,
        **{
            f: np.tile(getattr(r, f), (k, 1))
            for f in ("states", "controller_states", "rotor_states", "signals")
        },
        signal_min=np.tile(r.signal_min, (k, 1)),
        signal_max=np.tile(r.signal_max, (k, 1)),
        signal_mean=np.tile(r.signal_mean, (k, 1)),
    )
    fig = quicklook(long, label="ismc")
    try:
        for ax in fig.axes:
            for line in ax.lines:
                assert len(line.get_xdata()) <= MAX_POINTS_PER_LINE
            for c in ax.collections:
                for p in c.get_paths():
                    assert len(p.vertices) <= 2 * MAX_BINS + 5
        (ax,) = _axes(fig, "ū_z")
        assert _poly_extent(ax)[1] == pytest.approx(r.signal_max[:, Sig.UZ_BAR].max())
    finally:
        plt.close(fig)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 20_000), bins=st.integers(1, 3000), seed=st.integers(0, 2**16))
def test_bins_keep_the_envelope_and_the_weighted_mean(n, bins, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    mean = rng.normal(size=n)
    lo, hi = mean - rng.random(n), mean + rng.random(n)
    w = rng.random(n) + 0.1
    tb, lb, hb, mb = bin_envelope(t, lo, hi, mean, bins, w)
    assert tb.size <= max(bins, 1) or tb.size == n
    assert lb.min() == lo.min() and hb.max() == hi.max()
    assert np.all(np.diff(tb) > 0)
    assert np.all(np.isfinite(mb)) and np.all(lb <= mb + 1e-12) and np.all(mb <= hb + 1e-12)
    if tb.size < n:  # the weighted mean of all bins is the weighted mean of all samples
        width = -(-n // bins)
        wb = np.add.reduceat(w, np.arange(0, n, width))
        assert np.sum(mb * wb) / wb.sum() == pytest.approx(np.sum(mean * w) / w.sum())


# ----------------------------------------------------------------------------- fig 6


def test_fig6_draws_ismc_switching_as_an_envelope_and_keeps_pd_and_rc_readable(runs):
    fig = figure6_controls(runs)
    try:
        for name, si in (("ū_z", Sig.UZ_BAR), ("τψ", Sig.TAU_PSI_CMD), ("τφ", Sig.TAU_PHI_CMD)):
            strip = [a for a in fig.axes if a.get_title(loc="left").startswith(f"{name} full")]
            (main,) = _axes(fig, name)
            assert len(strip) == 1
            r = runs["ismc"]
            amp = (r.signal_min[:, si].min(), r.signal_max[:, si].max())
            # ISMC's band, at full scale in the strip, reaches its switching amplitude ...
            lo, hi = _poly_extent(strip[0], "ismc")
            assert lo == pytest.approx(amp[0]) and hi == pytest.approx(amp[1])
            assert strip[0].get_ylim()[0] <= lo and strip[0].get_ylim()[1] >= hi
            # ... and its mean is drawn in the panel below.
            assert [ln for ln in main.lines if ln.get_gid() == "ismc"]
            # The panel is fitted to PD and the designed RC: each spans a good part of it,
            # where the switching band would squeeze them into a flat line.
            y0, y1 = main.get_ylim()
            assert (y1 - y0) < 0.5 * (amp[1] - amp[0])
            for label in ("pd", "rc-designed"):
                s = runs[label].signal_mean[:, si]
                assert np.ptp(s) > 0.15 * (y1 - y0), label
                assert y0 <= s.min() and s.max() <= y1
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert any(t.startswith("ismc: min–max band") for t in labels)
        assert any(t.startswith("ismc: mean") for t in labels)
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- figs 2-5


def _render(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


@pytest.mark.parametrize("stem", ["fig2", "fig3", "fig4", "fig5"])
def test_every_controller_stays_visible_where_another_is_drawn(runs, stem):
    """Pairwise: drawn together with any other controller, each keeps at least half of its
    own trace's pixels (the ISMC trace used to vanish under the designed RC's)."""
    fig = PAPER_FIGURES[stem](runs)
    fig.set_dpi(60)
    try:
        artists = {
            label: [
                a for ax in fig.axes for a in [*ax.lines, *ax.collections] if a.get_gid() == label
            ]
            for label in runs
        }
        assert all(artists.values())

        def show(*labels):
            for label, arts in artists.items():
                for a in arts:
                    a.set_visible(label in labels)
            return _render(fig)

        empty = show()
        alone = {label: show(label) for label in runs}
        tol = 60
        for a, b in itertools.combinations(runs, 2):
            pair = show(a, b)
            for x, y in ((a, b), (b, a)):
                ink = np.abs(alone[x] - empty).sum(-1) > tol
                dx = np.abs(pair - alone[x]).sum(-1)
                dy = np.abs(pair - alone[y]).sum(-1)
                seen = ink & (dy > tol) & (dx < dy)
                assert seen.sum() > 0.5 * ink.sum(), (stem, x, "under", y)
        # Distinct line styles or widths as well as colours, so a legend entry identifies
        # the trace.
        lines = [next(a for a in arts if hasattr(a, "get_linestyle")) for arts in
                 artists.values()]  # fmt: skip
        assert len({(ln.get_linestyle(), ln.get_linewidth()) for ln in lines}) == len(runs)
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- sweeps


def _spec():
    return sweep_from_dict(
        {
            "name": "t",
            "base": "paper",
            "seed": 1,
            "grid": {"controller": ["pd", "ismc"], "disturbance_scale": [0.0, 1.0]},
        }
    )


def _table(rows: dict[str, list[tuple[str, float]]]):
    """controller -> [(status, iae)]; the other summary metrics = 2 x iae."""
    cols: dict[str, list] = {"controller": [], "status": [], "disturbance_scale": []}
    metrics = ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions")
    for m in metrics:
        cols[m] = []
    for c, runs_ in rows.items():
        for k, (status, v) in enumerate(runs_):
            cols["controller"].append(c)
            cols["status"].append(status)
            cols["disturbance_scale"].append(float(k % 2))
            for m in metrics:
                cols[m].append(v if m == "iae" else 2.0 * v)
    return pa.table(cols)


def test_every_metric_has_a_unit():
    for m in METRIC_NAMES:
        assert metric_unit(m), m
    assert metric_unit("iae") == "m s" and metric_unit("itae_norm") == "m s²"
    assert metric_unit("ise_x") == "m² s" and metric_unit("itse") == "m² s²"
    assert metric_unit("energy_inputs") == "N², N² m² · s"
    assert metric_unit("energy_uz_input") == "N² s"
    assert metric_unit("energy_tau_phi_input") == "N² m² s"
    assert metric_unit("chattering_tau_psi") == "N m/s"


def test_a_controller_with_more_divergences_is_never_ranked_ahead():
    # "risky" has the best completed runs but half of its runs diverged.
    table = _table(
        {
            "pd": [("completed", 10.0)] * 4,
            "risky": [("completed", 1.0), ("diverged", 0.1), ("completed", 1.0), ("diverged", 0.1)],
            "ismc": [("completed", 3.0)] * 3 + [("diverged", 0.2)],
            "rc": [("completed", 5.0)] * 4,
        }
    )
    spec = _spec()
    order = controller_ranking(spec, table, "iae")
    assert [r["controller"] for r in order] == ["rc", "pd", "ismc", "risky"]
    assert [r["rank"] for r in order] == [1, 2, 3, 4]
    assert order[-1]["median"] == 1.0  # the best completed median, ranked last


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(1, 50), st.integers(0, 50), st.floats(0, 1e3) | st.just(math.nan)),
        min_size=1,
        max_size=8,
    )
)
def test_ranking_orders_by_divergence_rate_first(rows):
    rows = [
        {"controller": f"c{k}", "runs": n, "diverged": min(d, n), "median": m}
        for k, (n, d, m) in enumerate(rows)
    ]
    out = ranked(rows)
    rates = [divergence_rate(r) for r in out]
    assert rates == sorted(rates)
    for a, b in itertools.pairwise(out):
        if divergence_rate(a) == divergence_rate(b) and math.isfinite(b["median"]):
            assert math.isfinite(a["median"]) and a["median"] <= b["median"]


def test_summary_rows_show_the_divergence_rate_and_the_ranking(tmp_path):
    table = _table(
        {
            "pd": [("completed", 10.0)] * 4,
            "rc-paper": [("completed", 1.0), ("diverged", 0.1)] * 2,
        }
    )
    text = write_summary(_spec(), table, tmp_path / "summary.md").read_text()
    assert "| pd | 4 | 0 (0 %) | 10 [10, 10] | 10 |" in text
    assert "| rc-paper | 4 | 2 (50 %) | 1 [1, 1] | 1 |" in text
    assert "rank by iae |" in text
    assert "| iae [m s] | pd (0 %, 10) | rc-paper (50 %, 1) |" in text
    assert "Units: iae [m s]; itae [m s²]; ise [m² s]; itse [m² s²]" in text
    per_controller = [ln for ln in text.splitlines() if ln.startswith("| pd | 4 |")]
    assert per_controller[0].endswith("| 1 |")


def test_sweep_plots_carry_units_and_rank_with_divergence():
    table = _table(
        {
            "pd": [("completed", 10.0)] * 4,
            "rc-paper": [("completed", 1.0), ("diverged", 0.1)] * 2,
        }
    )
    spec = _spec()
    fig = boxplot_figure(spec, table)
    try:
        shown = [ax for ax in fig.axes if ax.get_visible()]
        assert [ax.get_title() for ax in shown[:2]] == ["iae [m s]", "itae [m s²]"]
        for ax in shown:
            assert ax.get_ylabel() and "[" in ax.get_title()
        ticks = [t.get_text() for t in shown[0].get_xticklabels()]
        assert ticks[0].startswith("pd") and ticks[1].startswith("rc-paper")
        assert "50 % diverged" in ticks[1]
    finally:
        plt.close(fig)
    fig = versus_figure(spec, table, "disturbance_scale")
    try:
        for ax in fig.axes:
            if ax.get_visible():
                assert ax.get_xlabel() == "disturbance_scale [× base disturbances]"
                assert ax.get_ylabel()
        ylabels = {ax.get_title(): ax.get_ylabel() for ax in fig.axes}
        assert ylabels["iae (median, Q1–Q3)"] == "m s"
        assert ylabels["diverged runs"] == "diverged runs [%]"
    finally:
        plt.close(fig)
