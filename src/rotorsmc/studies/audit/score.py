"""How the reproduction audit scores one reading against a Table 3 (pure functions, no runs).

A reading is flown by PD, ISMC and the paper's RC over K seeds. Each of Table 3's twelve cells
(controller × IAE, ITAE, ISE, ITSE) is the **median over the seeds**, and the reading's
**score** is the mean of ``|log10(ours / paper)|`` over the twelve cells: 0 is an exact
reproduction, 0.1 a typical factor of 1.26, 1 a typical factor of 10. A reading in which any
run diverges **fails**: it has no score (the paper's three controllers all complete its run),
and the search ranks it behind every reading that has one.

The energies (eq 58) are not scored, because the paper's values cannot be eq 58 on u_z in
newtons (docs/paper-notes.md, E2); their ratios are reported under each definition of
:data:`ENERGY_DEFINITIONS`, and the paper's four claims are checked on the median cells with
the rules of :func:`rotorsmc.studies.paper.claims.evaluate_claims`, once per energy definition.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...metrics import PAPER_TABLE3, TABLE3_METRICS
from ..paper.claims import Outcome, evaluate_claims

TABLE3_ROWS = ("pd", "ismc", "rc")
"""Table 3's controllers, in its order (``rc``: the paper's RC)."""

CELLS = tuple((c, k) for c in TABLE3_ROWS for k in TABLE3_METRICS)
"""Table 3's twelve cells as (controller, criterion)."""

REPRODUCED_FACTOR = 1.25
"""A table is *reproduced* when every one of its twelve cells is within this factor."""


def _torques(m: Mapping[str, float]) -> float:
    return sum(float(m[f"energy_{c}_action"]) for c in ("tau_phi", "tau_theta", "tau_psi"))


ENERGY_DEFINITIONS: dict[str, tuple[str, object]] = {
    "inputs": (
        "∫(u_z² + τφ² + τθ² + τψ²) dt on the applied inputs of eq 2 (u_z in N)",
        lambda m, mass: float(m["energy_inputs"]),
    ),
    "actions": (
        "∫(ū_z² + τφ² + τθ² + τψ²) dt on the control actions (ū_z in m/s², before eq 41)",
        lambda m, mass: float(m["energy_actions"]),
    ),
    "thrust_change": (
        "∫((m ū_z)² + τφ² + τθ² + τψ²) dt: ū_z in newtons (m ū_z, the thrust beyond hover "
        "at level attitude)",
        lambda m, mass: mass * mass * float(m["energy_uz_bar_action"]) + _torques(m),
    ),
    "torques": (
        "∫(τφ² + τθ² + τψ²) dt, the torques alone",
        lambda m, mass: _torques(m),
    ),
}
"""Readings of eq 58's ``E_T = ∫ uᵀu dt``: name -> (what it integrates, f(metrics, mass))."""

RUN_METRICS = (
    "iae",
    "itae",
    "ise",
    "itse",
    "iae_norm",
    "itae_norm",
    "energy_inputs",
    "energy_actions",
    "energy_uz_bar_action",
    "energy_tau_phi_action",
    "energy_tau_theta_action",
    "energy_tau_psi_action",
)
"""The metrics of a run the audit keeps (everything a cell or an energy needs)."""


def cell_metric(criterion: str, error_total: str) -> str:
    """The run metric behind a criterion under the ``error_total`` choice (E1)."""
    if error_total == "norm" and criterion in ("iae", "itae"):
        return f"{criterion}_norm"
    return criterion


def paper_table() -> dict[tuple[str, str], float]:
    """:data:`rotorsmc.metrics.PAPER_TABLE3` as the twelve cells."""
    return {(c, k): float(PAPER_TABLE3[c][k]) for c, k in CELLS}


def paper_energies() -> dict[str, float]:
    return {c: float(PAPER_TABLE3[c]["energy"]) for c in TABLE3_ROWS}


def table_score(ours: Mapping, target: Mapping) -> float:
    """Mean |log10(ours / target)| over the twelve cells (both tables keyed like :data:`CELLS`)."""
    return float(np.mean([abs(math.log10(ours[k] / target[k])) for k in CELLS]))


@dataclass(frozen=True)
class ReadingScore:
    """One reading (a simulated candidate under one value of each scoring choice), scored.

    Attributes
    ----------
    candidate_id, reading
        The simulated candidate's id and the full reading (simulated and scoring choices).
    completed
        Every run of every controller and seed completed; else the reading failed.
    n_runs, n_diverged
        Runs flown, runs diverged; ``first_divergence`` (controller, seed, t_end s) of the
        earliest.
    cells
        Median over the seeds of each cell (m s, m s², m² s, m² s²), or empty if failed.
    spread
        Each cell's (min, Q1, Q3, max) over the seeds.
    score
        Mean |log10 ratio| over the cells; None when the reading failed.
    seed_scores
        The score of each seed's own table (the seed spread of the score).
    energies, energy_ratios
        Median energy of each controller under each of :data:`ENERGY_DEFINITIONS`, and its
        ratio to the paper's.
    claims
        Energy definition -> claim key -> holds (True/False/None).
    worst_factor
        The largest cell factor max(ours/paper, paper/ours); inf when the reading failed.
    """

    candidate_id: str
    reading: dict
    completed: bool
    n_runs: int
    n_diverged: int
    first_divergence: tuple | None
    cells: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)
    score: float | None = None
    seed_scores: tuple[float, ...] = ()
    energies: dict = field(default_factory=dict)
    energy_ratios: dict = field(default_factory=dict)
    claims: dict = field(default_factory=dict)

    worst_factor: float = math.inf

    def ratios(self, target: Mapping) -> dict:
        return {k: self.cells[k] / target[k] for k in CELLS} if self.completed else {}


CLAIM_KEYS = {
    "ismc_lowest_error": "ISMC has the lowest error (IAE, ITAE, ISE, ITSE)",
    "ismc_most_energy": "ISMC uses the most energy",
    "rc_error_between[rc]": "RC's error lies between ISMC's and PD's",
    "rc_energy_close_to_pd[rc]": "RC's energy is close to PD's (within 10 %)",
}
"""The paper's four claims as :func:`~rotorsmc.studies.paper.claims.evaluate_claims` keys them."""


def table_claims(cells: Mapping, energies: Mapping[str, float]) -> dict[str, bool | None]:
    """The four claims on one table (cells as :data:`CELLS`, one energy per controller)."""
    outcomes = {
        c: Outcome(
            "completed",
            0.0,
            {
                **{k: cells[(c, k)] for k in TABLE3_METRICS},
                "energy_inputs": energies[c],
                "energy_actions": energies[c],
            },
        )
        for c in TABLE3_ROWS
    }
    return {cl.key: cl.holds for cl in evaluate_claims(outcomes) if cl.key in CLAIM_KEYS}


def score_reading(
    candidate_id: str,
    reading: Mapping,
    runs: Mapping[tuple[str, int], Mapping],
    seeds: Sequence[int],
    target: Mapping,
    mass: float,
) -> ReadingScore:
    """Score one reading from its runs (``(controller, seed) -> record`` with ``status``,
    ``t_end`` and :data:`RUN_METRICS`) against ``target`` (twelve cells)."""
    total = reading["error_total"]
    recs = [runs[(c, s)] for c in TABLE3_ROWS for s in seeds]
    diverged = [
        (c, s, float(runs[(c, s)]["t_end"]))
        for c in TABLE3_ROWS
        for s in seeds
        if runs[(c, s)]["status"] != "completed"
    ]
    first = min(diverged, key=lambda d: d[2]) if diverged else None
    base = dict(
        candidate_id=candidate_id,
        reading=dict(reading),
        n_runs=len(recs),
        n_diverged=len(diverged),
        first_divergence=first,
    )
    if diverged:
        return ReadingScore(completed=False, **base)
    per_seed = {
        (c, k): np.array([float(runs[(c, s)][cell_metric(k, total)]) for s in seeds])
        for c, k in CELLS
    }
    cells = {k: float(np.median(v)) for k, v in per_seed.items()}
    spread = {
        k: tuple(float(x) for x in np.quantile(v, [0.0, 0.25, 0.75, 1.0]))
        for k, v in per_seed.items()
    }
    seed_scores = tuple(
        table_score({k: float(per_seed[k][i]) for k in CELLS}, target) for i in range(len(seeds))
    )
    energies, ratios, claims = {}, {}, {}
    paper_e = paper_energies()
    for name, (_, fn) in ENERGY_DEFINITIONS.items():
        e = {c: float(np.median([fn(runs[(c, s)], mass) for s in seeds])) for c in TABLE3_ROWS}
        energies[name] = e
        ratios[name] = {c: e[c] / paper_e[c] for c in TABLE3_ROWS}
        claims[name] = table_claims(cells, e)
    worst = max(max(cells[k] / target[k], target[k] / cells[k]) for k in CELLS)
    return ReadingScore(
        completed=True,
        cells=cells,
        spread=spread,
        score=table_score(cells, target),
        seed_scores=seed_scores,
        energies=energies,
        energy_ratios=ratios,
        claims=claims,
        worst_factor=worst,
        **base,
    )
