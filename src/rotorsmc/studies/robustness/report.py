"""What the robustness study writes: per sweep, each controller's medians and divergences at
each level and the paper's claims level by level, as ``robustness.json``'s document and the
blocks of ``report.md`` (rendered by :mod:`rotorsmc.studies.document`).

The numbers are those of each sweep's ``summary.md`` (:mod:`rotorsmc.studies.sweep.summary`:
:func:`~rotorsmc.studies.sweep.summary.summary_rows` for the medians over the completed runs
and the divergences, :func:`~rotorsmc.studies.sweep.summary.claims_by_value` for the claims),
so the report and the sweeps' summaries cannot disagree. The report is made from the document
alone: the two files say the same.
"""

from __future__ import annotations

from collections.abc import Mapping

from ... import __version__
from ..sweep.summary import (
    axis_groups,
    claims_by_value,
    format_stat,
    metric_unit,
    result_columns,
    summary_axes,
    summary_rows,
)
from .setup import AXIS_NOTES, AXIS_UNITS, SWEEP_TITLES, RobustnessOptions

CELL_METRICS = {
    "median_iae": "iae",
    "median_energy": "energy_inputs",
    "median_chattering": "chattering",
}
"""The medians of each cell and the metric each is of. The energy is on the applied inputs
(eq 58 with u = (u_z, τφ, τθ, τψ)), the one the paper's energy claims are checked on."""

CELL_HEADS = {
    "median_iae": "IAE",
    "median_energy": "E_T inputs",
    "median_chattering": "chattering",
}

VERDICTS = ("holds", "does not hold", "not evaluated")


def sweep_axis(spec, table) -> str:
    """The axis a robustness sweep varies (its one summary axis: the level)."""
    axes = summary_axes(spec, result_columns(table))
    return axes[0] if axes else "controller"


def sweep_cells(spec, table, axis: str) -> dict[str, dict[str, dict]]:
    """``{controller: {level: cell}}``: per controller and level of ``axis`` the runs ``n``,
    the ``diverged`` ones and the median of each of :data:`CELL_METRICS` over the completed
    runs (``nan`` when none completed), from :func:`summary_rows`."""
    cols = result_columns(table)
    values = {label: (g[1] if g[0] == "eq" else None) for label, g in axis_groups(spec, cols, axis)}
    cells: dict[str, dict[str, dict]] = {}
    for key, metric in CELL_METRICS.items():
        for row in summary_rows(spec, table, axis, metric):
            cell = cells.setdefault(row["controller"], {}).setdefault(
                row["value"],
                {"value": values.get(row["value"]), "n": row["runs"], "diverged": row["diverged"]},
            )
            cell[key] = row["median"]
    return cells


def sweep_claims(spec, table, axis: str) -> list[dict]:
    """The paper's claims at each level of ``axis`` (:func:`claims_by_value`): per claim its
    ``key``, ``statement`` and ``verdicts`` (``{level: verdict}``)."""
    per_level = claims_by_value(spec, table, axis)
    out: list[dict] = []
    for label, claims in per_level:
        for k, c in enumerate(claims):
            if len(out) <= k:
                out.append({"key": c.key, "statement": c.statement, "verdicts": {}})
            out[k]["verdicts"][label] = c.verdict
    return out


def sweep_document(name: str, result, out) -> dict:
    """One sweep's entry of ``robustness.json``: what was flown, its files (relative to the
    study's folder ``out``), cells and claims."""
    spec, table = result.spec, result.table
    axis = sweep_axis(spec, table)
    cols = result_columns(table)
    n = table.num_rows
    return {
        "sweep": spec.name,
        "file": f"rotorsmc/data/sweeps/{name}.toml",
        "axis": axis,
        "levels": [label for label, _ in axis_groups(spec, cols, axis)],
        "controllers": list(dict.fromkeys(cols["controller"])),
        "replicates": spec.replicate,
        "seed": spec.seed,
        "duration_s": spec.base.duration,
        "runs": n,
        "diverged": int((cols["status"] != "completed").sum()),
        "files": [str(f.relative_to(out)) for f in result.files],
        "cells": sweep_cells(spec, table, axis),
        "claims": sweep_claims(spec, table, axis),
    }


def robustness_document(options: RobustnessOptions, out, results: Mapping[str, object]) -> dict:
    """``robustness.json``: the settings, the command, the metrics of the cells and each
    sweep's :func:`sweep_document` (``results``: the :class:`SweepResult` of each sweep)."""
    specs = [r.spec for r in results.values()]
    return {
        "study": "robustness",
        "rotorsmc_version": __version__,
        "command": options.command(out),
        "settings": {
            "sweeps": list(results),
            "replicates": sorted({s.replicate for s in specs}),
            "duration_s": sorted({s.base.duration for s in specs}),
            "step_s": sorted({s.base.step for s in specs}),
        },
        "metrics": {
            k: {"metric": m, "unit": metric_unit(m), "of": "the completed runs of a cell"}
            for k, m in CELL_METRICS.items()
        },
        "sweeps": {name: sweep_document(name, r, out) for name, r in results.items()},
    }


def _level(axis: str, label: str) -> str:
    return f"{label} s" if AXIS_UNITS.get(axis) == "s" else label


def _axis_head(axis: str) -> str:
    unit = AXIS_UNITS.get(axis)
    return f"{axis} [{unit}]" if unit else axis


def _levels_text(axis: str, labels: list[str], total: int) -> str:
    if not labels:
        return "no level"
    if len(labels) == total:
        return "every level"
    return ", ".join(_level(axis, x) for x in labels)


def _where_text(sweep: dict, claim: dict) -> str:
    """Where one claim holds and fails along one sweep's axis, in words."""
    axis, levels = sweep["axis"], sweep["levels"]
    by = {v: [x for x in levels if claim["verdicts"].get(x) == v] for v in VERDICTS}
    parts = [f"holds at {_levels_text(axis, by['holds'], len(levels))}"]
    if by["does not hold"]:
        parts.append(f"fails at {_levels_text(axis, by['does not hold'], len(levels))}")
    if by["not evaluated"]:
        parts.append(f"not evaluated at {_levels_text(axis, by['not evaluated'], len(levels))}")
    return "; ".join(parts)


def _cell_row(axis: str, level: str, controller: str, cell: dict) -> list[str]:
    rate = 100.0 * cell["diverged"] / cell["n"] if cell["n"] else 0.0
    return [
        _level(axis, level),
        controller,
        *(format_stat(cell[k]) for k in CELL_METRICS),
        f"{cell['diverged']}/{cell['n']} ({rate:.0f} %)",
    ]


def report_blocks(doc: dict) -> list[tuple]:
    """The blocks of ``report.md`` from the :func:`robustness_document` ``doc``."""
    sweeps = doc["sweeps"]
    first = next(iter(sweeps.values()), None)
    seeds = ", ".join(map(str, doc["settings"]["replicates"]))
    duration = ", ".join(f"{d:g}" for d in doc["settings"]["duration_s"])
    controllers = ", ".join(f"`{c}`" for c in (first["controllers"] if first else []))
    blocks: list[tuple] = [
        ("h", 1, "The paper's comparison under realistic sensing"),
        (
            "p",
            f'The paper scenario (`base = "paper"`, {duration} s at h = '
            f"{', '.join(f'{h:g}' for h in doc['settings']['step_s'])} s) flown by {controllers} "
            f"along {len(sweeps)} one-factor sweep(s) of what the controllers see "
            "(docs/sensing.md, docs/sweeps.md), "
            f"{seeds} disturbance and sensor realisation(s) per controller and level; every "
            "controller meets the same draws at a level (common random numbers).",
        ),
        ("p", f"Made by `{doc['command']}` (a rerun resumes it: finished runs are kept)."),
        (
            "p",
            "Each cell: the median over its completed runs of "
            + ", ".join(
                f"{CELL_HEADS[k]} ({m['metric']}, {m['unit']})" for k, m in doc["metrics"].items()
            )
            + ", and the runs that diverged out of all; a diverged run's integrals cover only "
            "part of the flight and are left out of the medians. The claims are those of "
            "`rotorsmc study paper` on each controller's medians, a controller counting as "
            "diverged where more than half its runs diverged (each sweep's `summary.md`).",
        ),
    ]
    for name, s in sweeps.items():
        axis = s["axis"]
        blocks += [
            ("h", 2, f"{SWEEP_TITLES.get(name, name)}: `{axis}`"),
            (
                "p",
                f"Sweep `{s['sweep']}` ({s['file']}): {s['runs']} runs, {s['diverged']} diverged; "
                f"levels {', '.join(_level(axis, x) for x in s['levels'])}"
                + (f" ({AXIS_NOTES[axis]})" if axis in AXIS_NOTES else "")
                + f"; root seed {s['seed']}. Its own outputs are in `{name}/`.",
            ),
        ]
        rows = [
            _cell_row(axis, level, c, s["cells"][c][level])
            for level in s["levels"]
            for c in s["controllers"]
            if level in s["cells"].get(c, {})
        ]
        head = [_axis_head(axis), "controller", *CELL_HEADS.values(), "diverged"]
        blocks.append(("table", head, rows))
        figures = [f for f in s["files"] if f.endswith(".png")]
        links = [f"[{f.rpartition('/')[2]}]({f})" for f in figures]
        links += [f"[summary.md]({name}/summary.md)", f"[results.parquet]({name}/results.parquet)"]
        blocks.append(("p", "Figures and files: " + ", ".join(links) + "."))
    blocks += [
        ("h", 2, "Where the paper's claims hold"),
        (
            "p",
            "Per claim, the levels of each sweep at which it holds, fails or cannot be "
            "evaluated (a controller it needs diverged in most runs).",
        ),
    ]
    statements: dict[str, str] = {}
    for s in sweeps.values():
        for c in s["claims"]:
            statements.setdefault(c["key"], c["statement"])
    rows = []
    for key, statement in statements.items():
        for s in sweeps.values():
            claim = next((c for c in s["claims"] if c["key"] == key), None)
            if claim is not None:
                rows.append([statement, f"`{s['axis']}`", _where_text(s, claim)])
    if rows:
        blocks.append(("table", ["claim", "sweep", "where"], rows))
    else:
        blocks.append(("p", "Not evaluated: the claims need `pd` and `ismc` in a sweep."))
    return blocks
