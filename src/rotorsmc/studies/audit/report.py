"""What the reproduction audit writes: ``audit.parquet``, ``audit.md``, ``audit.json``,
``best.toml`` and the figures (:func:`write_audit_files`).

``audit.parquet`` has one row per reading (a candidate under one value of each scoring
choice) and seed: every choice, the seed, the status of the seed's three runs, the twelve
cells of that seed, the energies under each definition, and the reading's score (medians over
the seeds; empty when the reading failed). ``audit.md`` gives the best readings with their
per-cell ratios beside the target, the energies' ratios, the claims, the seed spread, which
choices move the score most and the conclusion. ``best.toml`` is a scenario file that flies
the best reading (seed 0).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ... import __version__
from ...metrics import TABLE3_METRICS
from ..paper.claims import CRITERION_NAMES
from .score import (
    CELLS,
    CLAIM_KEYS,
    ENERGY_DEFINITIONS,
    REPRODUCED_FACTOR,
    TABLE3_ROWS,
    ReadingScore,
    cell_metric,
    paper_energies,
    table_score,
)
from .space import NOT_SEARCHED, AuditSpace, reading_scenario

if TYPE_CHECKING:  # pragma: no cover
    from ...scenario import Scenario
    from .run import AuditResult, Candidate

AUDIT_FILES = (
    "audit.parquet",
    "audit.md",
    "audit.json",
    "best.toml",
    "figures/ratios.png",
    "figures/score_vs_choices.png",
)
"""The audit's own files besides ``parts/``: a new call drops those it does not write."""

TOP_READINGS = 5
"""Best readings tabulated in audit.md."""

CONTROLLER_NAMES = {"pd": "PD", "ismc": "ISMC", "rc": "RC (paper gains)"}


def _fmt(v: float | None, digits: int = 4) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g}"


def all_scores(candidates: Sequence[Candidate]) -> list[ReadingScore]:
    return [s for c in candidates for s in c.scores]


def ranked_scores(candidates: Sequence[Candidate]) -> list[ReadingScore]:
    """Every reading, scored ones by score, then failed ones by fewest divergences."""
    order = {c.id: c.order for c in candidates}
    scores = all_scores(candidates)
    return sorted(
        scores,
        key=lambda s: (
            not s.completed,
            s.score if s.completed else s.n_diverged / s.n_runs,
            order[s.candidate_id],
        ),
    )


def distinct_best(ranked: Sequence[ReadingScore], space: AuditSpace) -> list[ReadingScore]:
    """The best :data:`TOP_READINGS` readings with distinct discrete choices (the refinement
    leaves many near-copies of the best one; the next distinct ones say more)."""
    seen, out = set(), []
    for s in ranked:
        key = tuple(s.reading[c.name] for c in space.choices if not c.continuous)
        if key not in seen:
            seen.add(key)
            out.append(s)
        if len(out) == TOP_READINGS:
            break
    return out


def _differences(reading: Mapping, space: AuditSpace) -> str:
    """The choices of ``reading`` that differ from the project's reading."""
    parts = []
    for c in space.choices:
        v = reading[c.name]
        same = (
            abs(float(v) - float(c.default)) <= 1e-9 * abs(float(c.default))
            if c.continuous
            else v == c.default
        )
        if not same:
            parts.append(f"{c.name} = {_fmt(v) if c.continuous else v}")
    return ", ".join(parts) if parts else "the project's reading"


# ------------------------------------------------------------------------------ effects


def choice_effects(candidates: Sequence[Candidate], space: AuditSpace) -> list[dict]:
    """How much each searched choice moves the score, from the space-filling sample.

    For a discrete choice, the median score of the sample's readings at each value (their best
    scoring variant; failed readings left out of the median and counted as a failure rate);
    for a continuous one, the same per third of its range. ``effect`` is the spread of those
    medians (max - min), the ranking key.
    """
    sample = [c for c in candidates if c.stage == "space-filling"]
    rows = []
    for ch in space.searched:
        groups: dict[str, list] = {}
        if ch.continuous:
            for c in sample:
                u = ch.to_unit(c.reading[ch.name])
                k = min(int(u * 3), 2)
                lo, hi = ch.from_unit(k / 3), ch.from_unit((k + 1) / 3)
                groups.setdefault(f"[{lo:.3g}, {hi:.3g}]", []).append(c)
            order = sorted(groups, key=lambda g: float(g[1:].split(",")[0]))
        else:
            for c in sample:
                groups.setdefault(c.reading[ch.name], []).append(c)
            order = [v for v in ch.values if v in groups]
        levels = []
        for g in order:
            cs = groups[g]
            done = [c.best.score for c in cs if c.best.completed]
            levels.append(
                {
                    "value": g,
                    "n": len(cs),
                    "failed": sum(not c.best.completed for c in cs),
                    "median_score": float(np.median(done)) if done else None,
                }
            )
        meds = [lv["median_score"] for lv in levels if lv["median_score"] is not None]
        fail = [lv["failed"] / lv["n"] for lv in levels]
        rows.append(
            {
                "choice": ch.name,
                "levels": levels,
                "effect": (max(meds) - min(meds)) if len(meds) > 1 else 0.0,
                "failure_spread": (max(fail) - min(fail)) if fail else 0.0,
            }
        )
    sample_scores = [
        c.scores for c in sample
    ]  # the scoring choices: the median difference between their values on the same flights
    for ch in space.scoring:
        if not ch.searched:
            continue
        by_value: dict[str, list] = {v: [] for v in ch.values}
        for scores in sample_scores:
            for s in scores:
                if s.completed:
                    by_value[s.reading[ch.name]].append(s.score)
        levels = [
            {
                "value": v,
                "n": len(by_value[v]),
                "failed": 0,
                "median_score": float(np.median(by_value[v])) if by_value[v] else None,
            }
            for v in ch.values
        ]
        meds = [lv["median_score"] for lv in levels if lv["median_score"] is not None]
        rows.append(
            {
                "choice": ch.name,
                "levels": levels,
                "effect": (max(meds) - min(meds)) if len(meds) > 1 else 0.0,
                "failure_spread": 0.0,
            }
        )
    rows.sort(key=lambda r: (-r["failure_spread"] - r["effect"], r["choice"]))
    return rows


# ------------------------------------------------------------------------------- verdict


def conclusion(best: ReadingScore, target_name: str) -> str:
    """The honest one-paragraph conclusion of the audit."""
    if not best.completed:
        return (
            f"**Not reproducible within the explored space**: every reading evaluated has a "
            f"diverged run (the best has {best.n_diverged} of {best.n_runs}), while the paper's "
            "three controllers complete their runs."
        )
    typical = 10**best.score
    if best.worst_factor <= REPRODUCED_FACTOR:
        return (
            f"**Reproduced within a factor {best.worst_factor:.3f}**: under the best reading "
            f"every cell of {target_name} is within a factor {best.worst_factor:.3f} of ours "
            f"(score {best.score:.4f}, a typical factor of {typical:.4f}; reproduced means "
            f"every cell within {REPRODUCED_FACTOR:g})."
        )
    return (
        f"**Not reproducible within the explored space**: the best reading has a score of "
        f"{best.score:.3f} (a typical factor of {typical:.3g} per cell) and its farthest cell "
        f"is off by a factor of {best.worst_factor:.3g}, more than the {REPRODUCED_FACTOR:g} "
        f"that would count as reproducing {target_name}."
    )


def _why(best: ReadingScore, target: Mapping) -> list[str]:
    """The cells farthest from the target under the best reading, and their direction."""
    if not best.completed:
        return []
    far = sorted(CELLS, key=lambda k: -abs(math.log10(best.cells[k] / target[k])))
    out = []
    for c, k in far[:4]:
        r = best.cells[(c, k)] / target[(c, k)]
        out.append(
            f"{CONTROLLER_NAMES[c]} {CRITERION_NAMES[k]}: ours {_fmt(best.cells[(c, k)])} vs "
            f"{_fmt(target[(c, k)])} (ratio {r:.3g}, {'above' if r > 1 else 'below'})"
        )
    return out


def _claim_table(scores: Sequence[ReadingScore]) -> tuple[list, list]:
    header = ["Reading", "Energy definition", *CLAIM_KEYS.values()]
    rows = []
    for i, s in enumerate(scores, 1):
        if not s.completed:
            continue
        for name in ENERGY_DEFINITIONS:
            cl = s.claims[name]
            rows.append(
                [
                    f"#{i}",
                    name,
                    *(
                        "holds" if cl.get(k) else ("–" if cl.get(k) is None else "does not hold")
                        for k in CLAIM_KEYS
                    ),
                ]
            )
    return header, rows


def report_blocks(result: AuditResult, base: Scenario, records: Mapping) -> list[tuple]:
    """The blocks of ``audit.md`` (``records``: the runs, by (candidate id, controller, seed))."""
    from .score import table_claims

    opts = result.options
    space = opts.space
    target = opts.target_cells
    cands = result.candidates
    ranked = ranked_scores(cands)
    best = ranked[0]
    top = distinct_best(ranked, space)
    n_runs = sum(s.n_runs for s in (c.scores[0] for c in cands))
    n_failed = sum(not c.best.completed for c in cands)
    is_paper = opts.target is None
    blocks: list[tuple] = [("h", 1, "Reproduction audit: which reading reproduces Table 3")]
    blocks.append(
        (
            "p",
            f"rotorsmc {__version__}, `rotorsmc audit paper`. Target: {opts.target_name}. "
            "Every reading flies the paper scenario (`scenarios/paper.toml`) with the paper's "
            "own gains for PD, ISMC and the RC (eq 50-52), "
            f"{base.duration:g} s at h = {base.step:g} s ({base.integrator}), "
            f"seeds 0 .. {opts.seeds - 1}. The choices and their readings are "
            "docs/paper-notes.md; this audit searches them, it changes no default.",
        )
    )
    blocks.append(("h", 2, "Conclusion"))
    blocks.append(("p", conclusion(best, opts.target_name)))
    why = _why(best, target)
    if why and best.worst_factor > REPRODUCED_FACTOR:
        blocks.append(("p", "The farthest cells under the best reading:"))
        blocks.append(("list", why))
    default = next((c for c in cands if c.stage == "space-filling" and c.order == 0), None)
    if default is not None and space.default_reading() is not None:
        d = default.best
        blocks.append(
            (
                "p",
                "The project's reading (the defaults of `scenarios/paper.toml`) scores "
                + (
                    f"{d.score:.3f}"
                    if d.completed
                    else f"as failed ({d.n_diverged} of {d.n_runs} runs diverge)"
                )
                + " on the same seeds.",
            )
        )
    blocks.append(
        (
            "p",
            f"Searched: {len(cands)} candidate readings (budget {opts.budget}; "
            f"{sum(c.stage == 'space-filling' for c in cands)} space-filling, the rest "
            f"refinement), {n_runs} runs, {n_failed} candidates failed (a diverged run). "
            f"This call ran {result.runs_executed} runs and found {result.runs_reused} done, "
            f"on {result.backend}, in {result.wall_s:.1f} s.",
        )
    )
    blocks.append(("h", 2, "Score"))
    blocks.append(
        (
            "p",
            "Each of Table 3's twelve cells (PD, ISMC, RC × IAE, ITAE, ISE, ITSE) is the median "
            "over the seeds; the score is the mean of |log10(ours / target)| over the twelve "
            "(0: exact; 0.1: a typical factor of 1.26). A reading with any diverged run fails "
            "and has no score. Reproduced means every cell within a factor "
            f"{REPRODUCED_FACTOR:g}. The energies are not scored (the paper's are below "
            "(m g)² T, docs/paper-notes.md, E2); their ratios are given under each definition "
            "below.",
        )
    )
    blocks.append(("h", 2, "The explored space"))
    blocks.append(
        (
            "table",
            ["Choice", "docs/paper-notes.md", "What it is", "Explored", "Project's reading"],
            [
                [
                    f"`{c.name}`",
                    c.note,
                    c.description,
                    c.range_text(),
                    _fmt(c.default) if c.continuous else f"`{c.default}`",
                ]
                for c in space.choices
            ],
        )
    )
    blocks.append(
        (
            "p",
            "A choice a reading makes inert is set to the project's value, so that two "
            "readings that fly the same are one candidate: `random_rate_hz` under "
            "`random_torque = per_step`, `filter_tau` when `angle_rate_reference = zero` and "
            "`virtual_thrust = action`.",
        )
    )
    blocks.append(
        (
            "p",
            "Open but not searched: "
            + "; ".join(f"{n} ({note}: {why})" for n, note, why in NOT_SEARCHED)
            + ".",
        )
    )
    blocks.append(("h", 2, "The best readings"))
    blocks.append(
        (
            "table",
            ["#", "Score", "Worst cell factor", "Score over the seeds [min, max]", "Reading"],
            [
                [
                    f"#{i}",
                    _fmt(s.score) if s.completed else f"failed ({s.n_diverged}/{s.n_runs})",
                    _fmt(s.worst_factor, 3),
                    f"[{_fmt(min(s.seed_scores), 3)}, {_fmt(max(s.seed_scores), 3)}]"
                    if s.completed
                    else "–",
                    _differences(s.reading, space),
                ]
                for i, s in enumerate(top, 1)
            ],
        )
    )
    if best.completed:
        blocks.append(("h", 2, "Per cell, best reading (#1)"))
        rows = []
        for c, k in CELLS:
            lo, q1, q3, hi = best.spread[(c, k)]
            rows.append(
                [
                    CONTROLLER_NAMES[c],
                    CRITERION_NAMES[k],
                    _fmt(target[(c, k)], 6),
                    _fmt(best.cells[(c, k)], 6),
                    f"{best.cells[(c, k)] / target[(c, k)]:.3f}",
                    f"[{_fmt(lo)}, {_fmt(hi)}]",
                    f"{q3 / q1:.3f}" if q1 > 0 else "–",
                ]
            )
        blocks.append(
            (
                "table",
                [
                    "Controller",
                    "Criterion",
                    "Target",
                    "Ours (median)",
                    "Ratio",
                    "Seeds [min, max]",
                    "Q3/Q1",
                ],
                rows,
            )
        )
        blocks.append(("h", 2, "Energies (eq 58) of the best reading, ratio to the paper's"))
        pe = paper_energies()
        blocks.append(
            (
                "table",
                ["Definition", "What it integrates"]
                + [f"{CONTROLLER_NAMES[c]} (paper {_fmt(pe[c], 6)})" for c in TABLE3_ROWS],
                [
                    [
                        f"`{name}`",
                        text,
                        *(
                            f"{_fmt(best.energies[name][c], 5)} "
                            f"({best.energy_ratios[name][c]:.3g}×)"
                            for c in TABLE3_ROWS
                        ),
                    ]
                    for name, (text, _) in ENERGY_DEFINITIONS.items()
                ],
            )
        )
    blocks.append(("h", 2, "The paper's claims under the best readings"))
    paper_claims = table_claims(target, paper_energies()) if is_paper else None
    blocks.append(
        (
            "p",
            "Rules of `rotorsmc.studies.paper.claims` on the median cells: ISMC lowest in each "
            "criterion; ISMC the most energy; RC strictly between ISMC and PD in each "
            "criterion; RC's energy within 10 % of PD's. The energy claims are checked under "
            "each energy definition."
            + (
                " On the paper's own table all four hold."
                if paper_claims and all(paper_claims.values())
                else ""
            ),
        )
    )
    header, rows = _claim_table(top)
    if rows:
        blocks.append(("table", header, rows))
    blocks.append(("h", 2, "Which choices move the score most"))
    blocks.append(
        (
            "p",
            "From the space-filling sample: the median score of its readings at each value of "
            "a choice (each third of a continuous range), and how many failed; choices ranked "
            "by the spread of their failure rates plus the spread of those medians.",
        )
    )
    effects = choice_effects(cands, space)
    blocks.append(
        (
            "table",
            ["Choice", "Spread of median score", "Per value: median score (failed/n)"],
            [
                [
                    f"`{e['choice']}`",
                    _fmt(e["effect"], 3),
                    "; ".join(
                        f"{lv['value']}: {_fmt(lv['median_score'], 3)} ({lv['failed']}/{lv['n']})"
                        for lv in e["levels"]
                    ),
                ]
                for e in effects
            ],
        )
    )
    blocks.append(("h", 2, "Fly the best reading"))
    blocks.append(
        (
            "list",
            [
                "`rotorsmc simulate best.toml --controller pd --out DIR` (also `ismc`; "
                + (
                    "the RC is the file's own controller, `rotorsmc simulate best.toml`, "
                    "because its law is not the paper preset's default)"
                    if best.reading.get("rc_law") == "printed"
                    else "`rc-paper` for the RC)"
                ),
                "`rotorsmc study paper --scenario best.toml --out DIR` flies all of them.",
                f"The file flies seed 0; the cells above are medians over seeds 0 .. "
                f"{opts.seeds - 1} (seed 0 alone: "
                + (
                    ", ".join(
                        f"{c} IAE {_fmt(seed0(records, best, c, 'iae'), 7)}" for c in TABLE3_ROWS
                    )
                    if best.completed
                    else "–"
                )
                + ")"
                + (
                    "; this reading integrates the norm of the error, which `simulate` and "
                    "`study` report as `iae_norm` and `itae_norm` (their IAE and ITAE sum the "
                    "axes)."
                    if best.reading.get("error_total") == "norm"
                    else "."
                ),
            ],
        )
    )
    blocks.append(("h", 2, "Figures"))
    blocks.append(
        (
            "img",
            "figures/ratios.png",
            "Ratio ours / target per controller and criterion for the best readings "
            "(log colour scale; white = 1).",
        )
    )
    blocks.append(
        (
            "img",
            "figures/score_vs_choices.png",
            "Score of every candidate (its best scoring variant) against each choice; failed "
            "readings on the top band.",
        )
    )
    blocks.append(("h", 2, "Files"))
    blocks.append(
        (
            "list",
            [
                "`audit.parquet`: one row per reading and seed (every choice, the seed's "
                "status, cells, energies; the reading's score).",
                "`audit.json`: the options, the space, the best readings and their numbers, "
                "machine-readable.",
                "`best.toml`: the scenario of the best reading.",
                "`parts/`: the runs, one file per finished chunk (a rerun skips them).",
            ],
        )
    )
    return blocks


def seed0(records: Mapping, score: ReadingScore, controller: str, criterion: str) -> float:
    """The seed-0 value of a cell of ``score`` (what ``best.toml`` flies)."""
    rec = records.get((score.candidate_id, controller, 0))
    if rec is None:
        return math.nan
    return float(rec[cell_metric(criterion, score.reading["error_total"])])


# ----------------------------------------------------------------------------- parquet


def audit_table(result: AuditResult, records: Mapping, mass: float):
    """``audit.parquet``: one row per reading and seed (``mass``: the nominal mass, kg)."""
    import pyarrow as pa

    recs = records
    space = result.options.space
    target = result.options.target_cells
    seeds = result.options.seed_list
    rows = []
    for cand in result.candidates:
        for s in cand.scores:
            for seed in seeds:
                runs = {c: recs[(cand.id, c, seed)] for c in TABLE3_ROWS}
                ok = all(r["status"] == "completed" for r in runs.values())
                row = {
                    "candidate_id": cand.id,
                    "stage": cand.stage,
                    "order": cand.order,
                    **{c.name: s.reading[c.name] for c in space.choices},
                    "seed": seed,
                    "status": "completed" if ok else "diverged",
                    "reading_status": "completed" if s.completed else "failed",
                    "reading_score": s.score,
                    "reading_worst_factor": s.worst_factor if s.completed else None,
                }
                for c in TABLE3_ROWS:
                    row[f"{c}_status"] = runs[c]["status"]
                    row[f"{c}_t_end"] = float(runs[c]["t_end"])
                cells = {}
                for c, k in CELLS:
                    v = float(runs[c][cell_metric(k, s.reading["error_total"])])
                    cells[(c, k)] = v
                    row[f"{c}_{k}"] = v if runs[c]["status"] == "completed" else None
                row["seed_score"] = table_score(cells, target) if ok else None
                for name, (_, fn) in ENERGY_DEFINITIONS.items():
                    for c in TABLE3_ROWS:
                        row[f"{c}_energy_{name}"] = fn(runs[c], mass)
                rows.append(row)
    return pa.Table.from_pylist(rows)


# ------------------------------------------------------------------------------ figures


def plot_ratios(scores: Sequence[ReadingScore], target: Mapping, path: Path) -> Path:
    """Heat maps of log10(ours / target), controller × criterion, one per reading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    scores = [s for s in scores if s.completed][:4] or []
    n = max(1, len(scores))
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n + 0.8, 3.2), squeeze=False)
    lim = 1.0
    data = []
    for s in scores:
        m = np.array([[math.log10(s.cells[(c, k)] / target[(c, k)]) for k in TABLE3_METRICS]
                      for c in TABLE3_ROWS])  # fmt: skip
        data.append(m)
        lim = max(lim, float(np.abs(m).max()))
    norm = TwoSlopeNorm(vmin=-lim, vcenter=0.0, vmax=lim)
    im = None
    for i, ax in enumerate(axes[0]):
        if i >= len(data):
            ax.text(0.5, 0.5, "no completed reading", ha="center", va="center")
            ax.set_axis_off()
            continue
        m = data[i]
        im = ax.imshow(m, cmap="RdBu_r", norm=norm)
        for r in range(m.shape[0]):
            for c in range(m.shape[1]):
                ax.text(c, r, f"{10 ** m[r, c]:.2f}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(4), [CRITERION_NAMES[k] for k in TABLE3_METRICS])
        ax.set_yticks(range(3), ["PD", "ISMC", "RC"])
        ax.set_title(f"#{i + 1}: score {scores[i].score:.3f}", fontsize=9)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label="log10(ours / target)", shrink=0.8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_score_vs_choices(candidates: Sequence[Candidate], space: AuditSpace, path: Path) -> Path:
    """Score (best scoring variant) of every candidate against each simulated choice."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chs = list(space.searched) or list(space.simulated)
    ncol = min(4, len(chs))
    nrow = math.ceil(len(chs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 2.8 * nrow), squeeze=False)
    done = [c.best.score for c in candidates if c.best.completed]
    top = (max(done) * 1.15 + 0.05) if done else 1.0
    for ax, ch in zip(axes.ravel(), chs, strict=False):
        xs, ys, fx = [], [], []
        for c in candidates:
            v = c.reading[ch.name]
            x = (
                float(v)
                if ch.continuous
                else ch.values.index(v) + 0.25 * ((hash(c.id) % 1000) / 1000 - 0.5)
            )
            if c.best.completed:
                xs.append(x)
                ys.append(c.best.score)
            else:
                fx.append(x)
        ax.scatter(xs, ys, s=10, alpha=0.6, color="tab:blue")
        if fx:
            ax.scatter(fx, [top] * len(fx), s=12, marker="x", color="tab:red", label="failed")
        if ch.continuous:
            if ch.log:
                ax.set_xscale("log")
        else:
            ax.set_xticks(range(len(ch.values)), ch.values, rotation=20, fontsize=7)
        ax.set_title(ch.name, fontsize=9)
        ax.set_ylabel("score")
    for ax in axes.ravel()[len(chs) :]:
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- best.toml


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(float(v)) if isinstance(v, float) else str(v)


def best_toml(base: Scenario, reading: Mapping, score: ReadingScore | None) -> str:
    """A scenario file that flies ``reading`` (seed 0) with the paper's gains."""
    from ...disturbance import BandLimitedNoise, Constant, Cosine, RandomHold, Sawtooth

    sc = reading_scenario(base, reading, "pd")
    v, a, d = sc.vehicle, sc.architecture, sc.disturbances
    lines = [
        "# The best reading of the reproduction audit (`rotorsmc audit paper`, audit.md):",
        "# the paper scenario with the audit's choices applied; seed 0.",
    ]
    for k in sorted(reading):
        lines.append(f"#   {k} = {_toml_value(reading[k])}")
    if score is not None and score.completed:
        lines.append(f"# score {score.score:.4f} (medians over the audit's seeds)")
    lines += [
        'name = "audit-best"',
        'description = "The paper scenario under the best reading of the reproduction audit"',
        "",
        "[simulation]",
        f"duration = {_toml_value(sc.duration)}",
        f"step = {_toml_value(sc.step)}",
        f'integrator = "{sc.integrator}"',
        f"log_every = {sc.log_every}",
        "",
        "[vehicle]",
        f'model = "{v.model}"',
    ]
    for f in ("mass", "Ixx", "Iyy", "Izz", "Ixz", "gravity"):
        lines.append(f"{f} = {_toml_value(getattr(v, f))}")
    from ...conventions import STATE_NAMES

    lines += ["", "[initial_state]"]
    for name, x in zip(STATE_NAMES, sc.initial_state, strict=True):
        if x != 0.0:
            lines.append(f"{name} = {_toml_value(x)}")
    ref = sc.reference
    lines += [
        "",
        "[reference]",
        'kind = "paper"',
        f"z_transition = {_toml_value(ref.z_transition)}",
        "",
        "[controller]",
    ]
    if reading.get("rc_law") == "printed":
        lines += [
            "# the paper's RC with eq 14 as printed (docs/paper-notes.md, C4): fly it without",
            "# --controller; --controller pd / ismc fly the paper's PD and ISMC",
            'kind = "rc"',
            'preset = "paper"',
            'law = "printed"',
        ]
    else:
        lines.append('kind = "pd"')
    lines += ["", "[architecture]"]
    for f in ("k1", "k2", "k3", "k4"):
        lines.append(f"{f} = {_toml_value(getattr(a, f))}")
    lines += [
        f'angle_rate_reference = "{a.angle_rate_reference}"',
        f'virtual_thrust = "{a.virtual_thrust}"',
        f"filter_time_constant = {_toml_value(a.filter_time_constant)}",
        "",
        "[disturbances]",
        "# eq 49 and the control-signal disturbances under the reading, in the order of the",
        "# paper preset (term i draws from child i of the seed)",
        'preset = "none"',
        f"scale = {_toml_value(d.scale)}",
        "seed = 0",
    ]
    for t in d.terms:
        lines += ["", "[[disturbances.terms]]"]
        if isinstance(t, Cosine):
            lines += ['type = "cosine"', f'channel = "{t.channel}"',
                      f"amplitude = {_toml_value(t.amplitude)}",
                      f"angular_frequency = {_toml_value(t.angular_frequency)}"]  # fmt: skip
        elif isinstance(t, Sawtooth):
            lines += ['type = "sawtooth"', f'channel = "{t.channel}"',
                      f"amplitude = {_toml_value(t.amplitude)}",
                      f"frequency = {_toml_value(t.frequency)}",
                      f"bipolar = {_toml_value(t.bipolar)}"]  # fmt: skip
        elif isinstance(t, RandomHold):
            freq = t.hold_rate(sc.step)  # per step: one value per step of 1/step Hz, the same
            lines += ['type = "random_hold"', f'channel = "{t.channel}"',
                      f"amplitude = {_toml_value(t.amplitude)}",
                      f"frequency = {_toml_value(float(freq))}"]  # fmt: skip
        elif isinstance(t, BandLimitedNoise):
            lines += ['type = "band_limited"', f'channel = "{t.channel}"',
                      f"amplitude = {_toml_value(t.amplitude)}",
                      f"cutoff = {_toml_value(t.cutoff)}",
                      f"components = {t.components}"]  # fmt: skip
        elif isinstance(t, Constant):
            lines += ['type = "constant"', f'channel = "{t.channel}"',
                      f"value = {_toml_value(t.value)}"]  # fmt: skip
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- files


def audit_json(result: AuditResult) -> dict:
    opts = result.options
    ranked = ranked_scores(result.candidates)
    target = opts.target_cells

    def entry(s: ReadingScore) -> dict:
        return {
            "candidate_id": s.candidate_id,
            "reading": s.reading,
            "completed": s.completed,
            "n_diverged": s.n_diverged,
            "score": s.score,
            "worst_factor": s.worst_factor if s.completed else None,
            "seed_scores": list(s.seed_scores),
            "cells": {f"{c}_{k}": v for (c, k), v in s.cells.items()},
            "ratios": {f"{c}_{k}": v / target[(c, k)] for (c, k), v in s.cells.items()},
            "energies": s.energies,
            "energy_ratios": s.energy_ratios,
            "claims": s.claims,
        }

    return {
        "audit": "paper",
        "rotorsmc_version": __version__,
        "target": opts.target_name,
        "target_cells": {f"{c}_{k}": v for (c, k), v in target.items()},
        "budget": opts.budget,
        "seeds": opts.seeds,
        "duration_s": opts.duration,
        "space": opts.space.fingerprint(),
        "candidates": len(result.candidates),
        "reproduced": result.reproduced,
        "reproduced_factor": REPRODUCED_FACTOR,
        "conclusion": conclusion(ranked[0], opts.target_name),
        "best": [entry(s) for s in distinct_best(ranked, opts.space)],
        "session": {
            "backend": result.backend,
            "runs_executed": result.runs_executed,
            "runs_reused": result.runs_reused,
            "wall_s": round(result.wall_s, 3),
        },
    }


def write_audit_files(
    work: Path, result: AuditResult, base: Scenario, records: Mapping
) -> dict[str, Path]:
    """Write every file of the audit into ``work``; the paths by role. ``records`` are the
    runs, by (candidate id, controller, seed)."""
    import pyarrow.parquet as pq

    from ...io import atomic_write_bytes, write_json
    from ..document import render_markdown

    (work / "figures").mkdir(exist_ok=True)
    ranked = ranked_scores(result.candidates)
    files = {}
    table = audit_table(result, records, base.vehicle.mass)
    pq.write_table(table, work / "audit.parquet", compression="zstd")
    files["audit_parquet"] = work / "audit.parquet"
    top = distinct_best(ranked, result.options.space)
    files["ratios_png"] = plot_ratios(top, result.options.target_cells,
                                      work / "figures" / "ratios.png")  # fmt: skip
    files["score_png"] = plot_score_vs_choices(
        result.candidates, result.options.space, work / "figures" / "score_vs_choices.png"
    )
    best = ranked[0]
    sim = {c.name: best.reading[c.name] for c in result.options.space.simulated}
    files["best_toml"] = atomic_write_bytes(work / "best.toml", best_toml(base, sim, best).encode())
    files["audit_json"] = write_json(work / "audit.json", audit_json(result))
    files["audit_md"] = atomic_write_bytes(
        work / "audit.md", render_markdown(report_blocks(result, base, records)).encode()
    )
    return files


# ------------------------------------------------------------------- cited by the study


def find_audit(out: str | Path) -> tuple[Path, dict] | None:
    """A reproduction audit's result in the folder tree of ``out``, or None.

    Looked for as ``audit.json`` (with ``"audit": "paper"``) in ``out``, in its sub-folders,
    beside it (its parent) and in the parent's other sub-folders, so that
    ``rotorsmc audit paper --out R/audit`` and ``rotorsmc study paper --out R/study`` cite each
    other's tree; the most recent one when there are several. Folders whose name starts with a
    dot (the commands' temporary folders) are skipped.
    """
    out = Path(os.path.abspath(out))
    places = [out, out.parent]
    found = []
    for p in places:
        candidates = [p / "audit.json"]
        if p.is_dir():
            candidates += [
                q / "audit.json" for q in sorted(p.iterdir()) if q.is_dir() and q.name[:1] != "."
            ]
        for f in candidates:
            try:
                doc = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(doc, dict) and doc.get("audit") == "paper" and doc.get("best"):
                found.append((f.stat().st_mtime, f, doc))
    if not found:
        return None
    _, f, doc = max(found, key=lambda x: x[0])
    return f, doc


def audit_blocks(path: Path, doc: Mapping, out: Path, level: int = 2) -> list[tuple]:
    """The study report's section citing a reproduction audit (``path``: its audit.json)."""
    rel = os.path.relpath(Path(path).parent, Path(os.path.abspath(out)))
    best = doc["best"][0]
    text = (
        f"`rotorsmc audit paper` (in `{rel}`, {doc.get('candidates')} readings × "
        f"{doc.get('seeds')} seeds, against {doc.get('target')}) searched the readings of the "
        f"paper's unstated choices with the paper's gains for PD, ISMC and the RC. "
        f"{doc.get('conclusion', '')}"
    )
    blocks: list[tuple] = [("h", level, "Reproduction audit"), ("p", text)]
    if best.get("completed"):
        reading = ", ".join(f"`{k} = {v}`" for k, v in best["reading"].items())
        blocks.append(("p", f"Best reading (score {best['score']:.4f}): {reading}."))
        ratios = best["ratios"]
        blocks.append(
            (
                "table",
                ["Controller", *(CRITERION_NAMES[k] for k in TABLE3_METRICS)],
                [
                    [CONTROLLER_NAMES[c], *(f"{ratios[f'{c}_{k}']:.3g}" for k in TABLE3_METRICS)]
                    for c in TABLE3_ROWS
                ],
            )
        )
        blocks.append(("p", f"Ratios ours / target of the best reading; see `{rel}/audit.md`."))
    return blocks
