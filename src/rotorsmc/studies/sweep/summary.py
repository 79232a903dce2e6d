"""Summary statistics of a sweep's results and ``summary.md``.

Per controller, and per controller and value of each swept axis (numeric axes with many values
in equal-width bins): the number of runs, the divergences, and the median, quartiles and worst
case of each summary metric over the completed runs; with PD and ISMC among the controllers,
the paper's claims checked at each value (:func:`claims_by_value`). Rankings (:func:`ranked`)
order by the divergence rate first and by the median of the completed runs only within equal
rates: the completed runs of a controller that often diverges are its easy cases, and would
flatter it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...io import atomic_write_bytes
from .spec import SweepSpec, axis_kind

MAX_EXACT_GROUPS = 12
"""A numeric axis with more distinct values than this is summarised in equal-width bins."""
N_BINS = 5


_ERROR_UNITS = {"iae": "m s", "itae": "m s²", "ise": "m² s", "itse": "m² s²"}
_ACTION_UNITS = {"uz_bar": "m/s²", "tau_phi": "N m", "tau_theta": "N m", "tau_psi": "N m"}
_INPUT_UNITS = {"uz": "N", "tau_phi": "N m", "tau_theta": "N m", "tau_psi": "N m"}
_SQUARED = {"m/s²": "m²/s⁴", "N m": "N² m²", "N": "N²"}
_PER_SECOND = {"m/s²": "m/s³", "N m": "N m/s"}
_WHOLE_UNITS = {
    "energy_inputs": "N², N² m² · s",  # ∫u_z² dt in N² s plus ∫τ² dt in N² m² s
    "energy_actions": "m²/s⁴, N² m² · s",  # ∫ū_z² dt in m²/s³ plus the torques'
    "chattering": "m/s², N m · s⁻¹",  # total variation of ū_z and the torques per second
    "time_in_saturation": "s",
    "t_end": "s",
}


def _metric_units() -> dict[str, str]:
    units = dict(_WHOLE_UNITS)
    for c, u in _ACTION_UNITS.items():
        units[f"energy_{c}_action"] = "m²/s³" if u == "m/s²" else f"{_SQUARED[u]} s"
        units[f"rms_{c}"] = u
        units[f"peak_{c}"] = u
        units[f"chattering_{c}"] = _PER_SECOND[u]
        units[f"hf_power_{c}"] = _SQUARED[u]
    for c, u in _INPUT_UNITS.items():
        units[f"energy_{c}_input"] = f"{_SQUARED[u]} s"
        units[f"peak_input_{c}"] = u
    return units


METRIC_UNITS = _metric_units()
"""Unit of each metric but the error integrals (:func:`metric_unit`)."""


def metric_unit(name: str) -> str:
    """The unit of a metric (see :mod:`rotorsmc.metrics`); '' when it is unknown.

    Error integrals of the tracking error e in m: IAE ∫|e| dt (m s), ITAE ∫t|e| dt (m s²),
    ISE ∫e² dt (m² s), ITSE ∫t e² dt (m² s²), per axis, summed or of the norm. Energies
    ∫u² dt: N² s on u_z, N² m² s on the torques (the totals mix them), m²/s³ on ū_z.
    Chattering is the total variation per second, high-frequency power the mean square of the
    high-passed signal, RMS and peaks in the signal's unit.
    """
    head = name.split("_")[0]
    if head in _ERROR_UNITS:
        return _ERROR_UNITS[head]
    if name.startswith("peak_rotor_thrust"):
        return "N"
    return METRIC_UNITS.get(name, "")


def metric_label(name: str) -> str:
    """``name [unit]`` (just the name when it has no unit)."""
    unit = metric_unit(name)
    return f"{name} [{unit}]" if unit else name


def result_columns(table) -> dict[str, np.ndarray]:
    """Every column of a results table as an object array (``None`` where a value is missing)."""
    return {n: np.asarray(table.column(n).to_pylist(), dtype=object) for n in table.column_names}


def axis_groups(
    spec: SweepSpec, cols: dict[str, np.ndarray], axis: str
) -> list[tuple[str, object]]:
    """(label, mask-function input) groups of ``axis``: exact values or equal-width bins."""
    vals = [v for v in cols[axis] if v is not None]
    distinct = sorted(set(vals), key=lambda v: (isinstance(v, str), v))
    if axis_kind(axis) != "number" or len(distinct) <= MAX_EXACT_GROUPS:
        return [(f"{v:g}" if isinstance(v, float) else str(v), ("eq", v)) for v in distinct]
    edges = np.linspace(min(distinct), max(distinct), N_BINS + 1)
    out = []
    for k in range(N_BINS):
        lo, hi = edges[k], edges[k + 1]
        out.append((f"[{lo:.3g}, {hi:.3g}{']' if k == N_BINS - 1 else ')'}", ("bin", lo, hi, k)))
    return out


def group_mask(col: np.ndarray, group: tuple) -> np.ndarray:
    """Which entries of ``col`` fall in ``group`` (one of :func:`axis_groups`)."""
    if group[0] == "eq":
        return np.array([v == group[1] for v in col], dtype=bool)
    _, lo, hi, k = group
    last = k == N_BINS - 1
    return np.array(
        [v is not None and lo <= v and (v <= hi if last else v < hi) for v in col], dtype=bool
    )


def distribution(values: np.ndarray) -> dict[str, float]:
    """Median, quartiles and worst case (the largest value) of a metric."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": math.nan, "q1": math.nan, "q3": math.nan, "worst": math.nan}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "worst": float(v.max())}


def format_stat(v: float) -> str:
    """A statistic as summary.md writes it (an em dash when it is not finite)."""
    return "—" if not math.isfinite(v) else f"{v:.4g}"


def summary_axes(spec: SweepSpec, cols: dict[str, np.ndarray]) -> list[str]:
    """Axes summarised per value: every swept axis with two or more values, except the
    controller and the seed axes (the Monte Carlo dimension)."""
    out = []
    for a in spec.axis_names:
        if a in ("controller", "disturbance_seed", "sensing_seed") or a not in cols:
            continue
        if len({v for v in cols[a] if v is not None}) > 1:
            out.append(a)
    return out


def summary_rows(spec: SweepSpec, table, axis: str | None, metric: str) -> list[dict]:
    """Per controller (and per value of ``axis``): runs, divergences, metric distribution.

    The distribution is over the completed runs; a diverged run's integrals cover only
    ``[0, t_end]`` and would flatter it, so it counts in ``diverged`` instead.
    """
    cols = result_columns(table)
    completed = cols["status"] == "completed"
    rows = []
    controllers = list(dict.fromkeys(cols["controller"]))
    groups = axis_groups(spec, cols, axis) if axis else [("all", None)]
    for c in controllers:
        in_c = cols["controller"] == c
        for label, g in groups:
            m = in_c & (group_mask(cols[axis], g) if axis else True)
            n = int(m.sum())
            if n == 0:
                continue
            d = distribution(cols[metric][m & completed].astype(float))
            rows.append(
                {
                    "controller": c,
                    "value": label,
                    "runs": n,
                    "diverged": int((m & ~completed).sum()),
                    **d,
                }
            )
    return rows


def divergence_rate(row: dict) -> float:
    """Fraction of a summary row's runs that diverged."""
    return row["diverged"] / row["runs"] if row["runs"] else 0.0


def ranked(rows: list[dict]) -> list[dict]:
    """Summary rows (one per controller) best first, each with its ``rank`` (1 = best).

    The divergence rate decides first; the median over the completed runs only orders
    controllers with equal rates (a missing median last; ties keep the given order). A
    controller that diverges more often is never ranked ahead of one that diverges less, however
    good its completed runs: those are the cases it survived.
    """

    def key(r: dict) -> tuple:
        med = r["median"]
        return (divergence_rate(r), not math.isfinite(med), med if math.isfinite(med) else 0.0)

    return [{**r, "rank": k + 1} for k, r in enumerate(sorted(rows, key=key))]


def controller_ranking(spec: SweepSpec, table, metric: str) -> list[dict]:
    """:func:`ranked` per-controller rows of ``metric`` over the whole sweep."""
    return ranked(summary_rows(spec, table, None, metric))


def write_summary(spec: SweepSpec, table, path: Path) -> Path:
    """``summary.md``: per controller, and per controller and axis value, the distribution of
    every summary metric (median, quartiles, worst) and the divergence rate."""
    cols = result_columns(table)
    n = table.num_rows
    n_div = int((cols["status"] != "completed").sum())
    lines = [f"# Sweep `{spec.name}`", ""]
    if spec.description:
        lines += [spec.description, ""]
    axes = ", ".join(f"`{a.name}` ({len(a.values)})" for a in spec.grid) or "none"
    rnd = ", ".join(f"`{a.name}` U[{a.low:g}, {a.high:g}]" for a in spec.random) or "none"
    lines += [
        f"Base scenario `{spec.base_source}` ({spec.base.duration:g} s, step {spec.base.step:g} s, "
        f"{spec.base.integrator}); root seed {spec.seed}; grid axes: {axes}; "
        f"{spec.replicate} replicate(s) per point; random axes: {rnd}"
        f"{f' ({spec.samples} samples)' if spec.samples else ''}.",
        "",
        f"{n} runs, {n_div} diverged ({100.0 * n_div / max(n, 1):.1f} %).",
        "",
        "Distributions are over the completed runs (median [Q1, Q3], worst = largest value); "
        "a diverged run (stopped at `t_end`) counts in *diverged* and not in the quartiles, "
        "since its integrals cover only part of the flight. The completed runs of a controller "
        "that often diverges are the cases it survived: read its medians with its divergence "
        "rate, as the ranking does.",
        "",
        "Units: " + "; ".join(f"{m} [{metric_unit(m) or '-'}]" for m in spec.summary_metrics) + ".",
        "",
        "## Per controller",
        "",
    ]
    first = spec.summary_metrics[0]
    head = "| controller | runs | diverged |" + "".join(
        f" {m} median [Q1, Q3] | {m} worst |" for m in spec.summary_metrics
    )
    head += f" rank by {first} |"
    lines += [head, "|" + "---|" * (4 + 2 * len(spec.summary_metrics))]
    per_metric = {m: summary_rows(spec, table, None, m) for m in spec.summary_metrics}
    rank = {r["controller"]: r["rank"] for r in ranked(per_metric[first])}
    for k, row in enumerate(per_metric[first]):
        cells = [row["controller"], str(row["runs"]), _rate(row)]
        for m in spec.summary_metrics:
            r = per_metric[m][k]
            cells += [
                f"{format_stat(r['median'])} [{format_stat(r['q1'])}, {format_stat(r['q3'])}]",
                format_stat(r["worst"]),
            ]
        cells.append(str(rank[row["controller"]]))
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Ranking",
        "",
        "Per metric, best first: by divergence rate, then by the median over the completed runs "
        "(a controller that diverges more often never ranks ahead of one that diverges less). "
        "Each entry: controller (diverged %, median).",
        "",
        "| metric | " + " | ".join(str(k + 1) for k in range(len(rank))) + " |",
        "|---|" + "---|" * len(rank),
    ]
    for m in spec.summary_metrics:
        entries = [
            f"{r['controller']} ({100.0 * divergence_rate(r):.0f} %, {format_stat(r['median'])})"
            for r in ranked(per_metric[m])
        ]
        lines.append(f"| {metric_label(m)} | " + " | ".join(entries) + " |")
    lines.append("")
    for axis in summary_axes(spec, cols):
        lines += [f"## By `{axis}`", ""]
        for m in spec.summary_metrics:
            lines += [
                f"### {m}",
                "",
                f"Unit: {metric_unit(m) or '-'}; median, Q1, Q3 and worst over the completed runs "
                "of each row, beside its divergences.",
                "",
                f"| controller | {axis} | runs | diverged | median | Q1 | Q3 | worst |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for r in summary_rows(spec, table, axis, m):
                lines.append(
                    f"| {r['controller']} | {r['value']} | {r['runs']} | {_rate(r)} | "
                    f"{format_stat(r['median'])} | {format_stat(r['q1'])} | "
                    f"{format_stat(r['q3'])} | {format_stat(r['worst'])} |"
                )
            lines.append("")
    lines += claims_lines(spec, table)
    return atomic_write_bytes(path, ("\n".join(lines).rstrip() + "\n").encode())


CLAIM_METRICS = ("iae", "itae", "ise", "itse", "energy_inputs", "energy_actions")
"""What the paper's claims read of a controller (studies.paper.claims.evaluate_claims)."""


def cell_outcome(cols: dict[str, np.ndarray], mask: np.ndarray):
    """A controller's outcome in one cell of a sweep, for the paper's claims: the median of each
    claim metric over its completed runs; diverged when more than half its runs diverged."""
    from ..paper.claims import Outcome

    completed = mask & (cols["status"] == "completed")
    diverged = int(mask.sum() - completed.sum())
    t_end = float(np.median(cols["t_end"][mask].astype(float)))
    if diverged * 2 > int(mask.sum()) or not completed.any():
        return Outcome("diverged", t_end, {m: math.nan for m in CLAIM_METRICS})
    metrics = {m: float(np.median(cols[m][completed].astype(float))) for m in CLAIM_METRICS}
    return Outcome("completed", t_end, metrics)


def claims_by_value(spec: SweepSpec, table, axis: str | None) -> list[tuple[str, list]]:
    """The paper's claims (``studies.paper.claims``) at each value of ``axis`` (or over the
    whole sweep): ``[(value label, claims)]``, each controller's outcome from
    :func:`cell_outcome`. Empty unless the sweep flies ``pd`` and ``ismc``."""
    from ..paper.claims import evaluate_claims

    cols = result_columns(table)
    if not all(m in cols for m in CLAIM_METRICS):
        return []
    controllers = list(dict.fromkeys(cols["controller"]))
    if "pd" not in controllers or "ismc" not in controllers:
        return []
    groups = axis_groups(spec, cols, axis) if axis else [("all", None)]
    out = []
    for label, g in groups:
        in_g = group_mask(cols[axis], g) if axis else np.ones(table.num_rows, dtype=bool)
        outcomes = {
            c: cell_outcome(cols, in_g & (cols["controller"] == c))
            for c in controllers
            if (in_g & (cols["controller"] == c)).any()
        }
        out.append((label, list(evaluate_claims(outcomes))))
    return out


def claims_lines(spec: SweepSpec, table) -> list[str]:
    """``summary.md``'s section on the paper's claims, per value of each summary axis."""
    cols = result_columns(table)
    axes = summary_axes(spec, cols) or [None]
    lines: list[str] = []
    for axis in axes:
        per_value = claims_by_value(spec, table, axis)
        if not per_value:
            return []
        title = f"## The paper's claims by `{axis}`" if axis else "## The paper's claims"
        labels = [label for label, _ in per_value]
        lines += [
            title,
            "",
            "Each controller's outcome in a cell: the median of each metric over its completed "
            "runs, or *diverged* when more than half its runs diverged; then the rules of "
            "`rotorsmc study paper` (docs/paper-notes.md): errors on all of IAE, ITAE, ISE and "
            "ITSE, energies on the applied inputs.",
            "",
            "| claim | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels),
        ]
        for k, first in enumerate(per_value[0][1]):
            cells = [claims[k].verdict for _, claims in per_value]
            lines.append(f"| {first.statement} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _rate(row: dict) -> str:
    return f"{row['diverged']} ({100.0 * row['diverged'] / row['runs']:.0f} %)"
