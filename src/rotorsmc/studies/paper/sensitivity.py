"""How the headline metrics move across the readings of the random torque and across seeds.

The paper leaves its random torque signal unclear (docs/paper-notes.md, R6), so the study runs
every controller under every reading (:data:`rotorsmc.disturbance.RANDOM_READINGS`) and a few
seeds in one batch (:func:`run_sensitivity`) and tabulates the spread
(:func:`sensitivity_blocks`, :func:`sensitivity_findings`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...disturbance import RANDOM_READINGS
from .claims import format_metric
from .setup import with_disturbance_reading

if TYPE_CHECKING:  # pragma: no cover
    from ...scenario import Scenario

SENSITIVITY_SEED_COUNT = 3
"""Seeds per random-torque reading in the sensitivity table (seed, seed + 1, ...)."""


@dataclass(frozen=True)
class SensitivityRow:
    """Headline metrics of one controller under one random-torque reading, over seeds.

    ``statuses``, ``t_end`` (s) and each metric tuple have one entry per seed in ``seeds``.
    """

    controller: str
    reading: str
    seeds: tuple[int, ...]
    statuses: tuple[str, ...]
    t_end: tuple[float, ...]
    iae: tuple[float, ...]
    itae: tuple[float, ...]
    energy_inputs: tuple[float, ...]
    energy_actions: tuple[float, ...]

    @property
    def n_diverged(self) -> int:
        return sum(s != "completed" for s in self.statuses)


def run_sensitivity(
    scenario: Scenario,
    controllers: Sequence[str],
    *,
    seeds: Sequence[int] | None = None,
    readings: Sequence[str] = RANDOM_READINGS,
    known: Mapping[tuple[str, str], object] | None = None,
    backend: str = "compiled",
    threads: int | None = None,
) -> tuple[SensitivityRow, ...]:
    """Headline metrics of every controller under every reading and seed (one batch).

    ``seeds`` default to ``SENSITIVITY_SEED_COUNT`` seeds from the scenario's own; each run uses
    its seed as the scenario seed would (so the run for the scenario's reading and seed equals
    the main run bit for bit). ``known`` maps (label, reading) to a controller already built, so
    a designed controller is not designed twice. ``threads`` as for
    :func:`rotorsmc.batch.simulate_batch` (1: the runs one after another through the single
    runs' compiled code).
    """
    from ...batch import simulate_batch

    base_seed = scenario.disturbances.seed
    seeds = (
        tuple(range(base_seed, base_seed + SENSITIVITY_SEED_COUNT))
        if seeds is None
        else tuple(int(s) for s in seeds)
    )
    known = dict(known or {})
    scenarios, run_seeds, keys = [], [], []
    for reading in readings:
        sc_r = with_disturbance_reading(scenario, reading)
        for label in controllers:
            ctrl = known.get((label, reading))
            sc = sc_r.replace(controller=ctrl) if ctrl is not None else sc_r.with_controller(label)
            for s in seeds:
                scenarios.append(sc)
                run_seeds.append(s)
                keys.append((label, reading))
    batch = simulate_batch(
        scenarios, seeds=run_seeds, log_every=0, backend=backend, threads=threads
    )
    rows = []
    for reading in readings:
        for label in controllers:
            idx = [i for i, k in enumerate(keys) if k == (label, reading)]
            m = [batch.metrics[i] for i in idx]
            rows.append(
                SensitivityRow(
                    controller=label,
                    reading=reading,
                    seeds=seeds,
                    statuses=tuple(batch.status[i] for i in idx),
                    t_end=tuple(float(batch.t_end[i]) for i in idx),
                    iae=tuple(x["iae"] for x in m),
                    itae=tuple(x["itae"] for x in m),
                    energy_inputs=tuple(x["energy_inputs"] for x in m),
                    energy_actions=tuple(x["energy_actions"] for x in m),
                )
            )
    return tuple(rows)


def _spread(values: Sequence[float]) -> str:
    if not values:
        return "n/a"
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return format_metric(float(v[0]))
    mean, low, high = (format_metric(float(x)) for x in (v.mean(), v.min(), v.max()))
    return f"{mean} [{low}, {high}]"


def sensitivity_blocks(rows: Sequence[SensitivityRow], level: int = 2) -> list[tuple]:
    """The sensitivity table: headline metrics across random-torque readings and seeds."""
    if not rows:
        return []
    seeds = rows[0].seeds
    header = [
        "Controller",
        "Random torque reading",
        "Diverged (of runs)",
        "IAE mean [min, max]",
        "ITAE mean [min, max]",
        "E_T inputs mean [min, max]",
        "E_T actions mean [min, max]",
    ]
    table = []
    for r in rows:
        ok = [i for i, s in enumerate(r.statuses) if s == "completed"]
        div = r.n_diverged
        div_text = f"{div} of {len(r.statuses)}"
        if div:
            first = min(t for t, s in zip(r.t_end, r.statuses, strict=True) if s != "completed")
            div_text += f" (first at t = {first:.3g} s)"
        table.append(
            [
                r.controller,
                r.reading,
                div_text,
                _spread([r.iae[i] for i in ok]),
                _spread([r.itae[i] for i in ok]),
                _spread([r.energy_inputs[i] for i in ok]),
                _spread([r.energy_actions[i] for i in ok]),
            ]
        )
    text = (
        f"Each cell is over the seeds {', '.join(str(s) for s in seeds)} (completed runs "
        "only; a diverged run's integrals cover a shorter interval). The paper leaves the "
        "random torque signal unclear (docs/paper-notes.md, R6), so this shows how much the "
        "headline "
        "metrics depend on its reading."
    )
    return [
        ("h", level, "Sensitivity to the random torque reading and the seed"),
        ("p", text),
        ("table", header, table),
    ]


def sensitivity_findings(rows: Sequence[SensitivityRow]) -> list[str]:
    """One line per RC variant: under which readings it diverges, and how its IAE compares
    with PD's (the honesty rule of docs/paper-notes.md: if the paper's RC does not beat PD, show
    the readings where it would)."""
    pd = {r.reading: r for r in rows if r.controller == "pd"}
    out = []
    for label in dict.fromkeys(r.controller for r in rows if r.controller.startswith("rc")):
        parts = []
        for r in rows:
            if r.controller != label:
                continue
            n = len(r.statuses)
            if r.n_diverged:
                parts.append(f"diverges in {r.n_diverged} of {n} runs under `{r.reading}`")
                continue
            ref = pd.get(r.reading)
            if ref is None or ref.n_diverged:
                parts.append(
                    f"completes under `{r.reading}` (mean IAE {format_metric(np.mean(r.iae))})"
                )
                continue
            ratio = float(np.mean(r.iae)) / float(np.mean(ref.iae))
            verdict = "below" if ratio < 1.0 else "above"
            parts.append(f"mean IAE {ratio:.3g}× PD's ({verdict}) under `{r.reading}`")
        out.append(f"`{label}`: " + "; ".join(parts) + ".")
    return out
