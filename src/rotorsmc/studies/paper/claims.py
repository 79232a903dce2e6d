"""The paper's four claims (Section V, after Table 3 and eq 58) and the rules that check them.

:func:`evaluate_claims` takes one :class:`Outcome` (status, end time, metrics) per controller
and returns one :class:`Claim` per claim and RC variant, each with its verdict and the numbers
behind it. The rules are fixed here, independently of any result.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...metrics import TABLE3_METRICS

if TYPE_CHECKING:  # pragma: no cover
    from ...results import SimulationResult

ENERGY_CLOSE_FRACTION = 0.10
"""Claim 4: the RC's energy is "close" to PD's when it is within ±10 % of it."""

CRITERION_NAMES = {"iae": "IAE", "itae": "ITAE", "ise": "ISE", "itse": "ITSE"}
"""Display names of the error criteria of Table 3."""


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, checked against this run.

    ``holds`` is True, False, or None when the controllers it needs were not run.
    ``evidence`` gives the numbers behind the verdict.
    """

    key: str
    statement: str
    holds: bool | None
    evidence: str

    @property
    def verdict(self) -> str:
        """``"holds"``, ``"does not hold"`` or ``"not evaluated"``."""
        if self.holds is None:
            return "not evaluated"
        return "holds" if self.holds else "does not hold"

    def line(self) -> str:
        """The claim as one report line (Markdown)."""
        return f"{self.statement}: **{self.verdict}**. {self.evidence}"


@dataclass(frozen=True)
class Outcome:
    """What the claims need of one run: status, last valid time (s) and metrics."""

    status: str
    t_end: float
    metrics: Mapping[str, float]

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @classmethod
    def of(cls, result: SimulationResult) -> Outcome:
        return cls(result.status, float(result.t_end), result.metrics)


def _err(o: Outcome, criterion: str) -> float:
    """A run's error criterion; a diverged run lost the trajectory and counts as infinite."""
    return float(o.metrics[criterion]) if o.completed else math.inf


def format_metric(v: float) -> str:
    """A metric as the claims and tables quote it (``diverged`` when it is not finite)."""
    if not math.isfinite(v):
        return "diverged"
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.6g}"


def _actions_note(same: bool, holds_on_actions: bool) -> str:
    """Whether the verdict, taken on the applied inputs, survives on the control actions."""
    if same:
        return "The verdict is the same on the control actions."
    other = "holds" if holds_on_actions else "does not hold"
    return f"The verdict is taken on the applied inputs; on the control actions the claim {other}."


def _diverged_note(label: str, o: Outcome) -> str:
    how = "failed" if o.status == "failed" else "diverged"
    return f"{label} {how} at t = {o.t_end:.4g} s"


def evaluate_claims(outcomes: Mapping[str, Outcome]) -> tuple[Claim, ...]:
    """Check the paper's four claims (Section V, after Table 3 and eq 58) on ``outcomes``.

    Rules, fixed before looking at any result:

    1. *ISMC has the lowest error*: ISMC's IAE, ITAE, ISE and ITSE are each below those of
       every other controller run.
    2. *ISMC uses the most energy*: ISMC's energy on the applied inputs (eq 58 with
       u = (u_z, τφ, τθ, τψ), the input of eq 2) is above every other completed run's; the
       energy of the control actions is quoted beside it.
    3. *RC's error lies between ISMC and PD*: for each RC variant, each of the four criteria
       lies strictly between ISMC's and PD's.
    4. *RC's energy is close to PD's*: for each RC variant, its applied-input energy is within
       :data:`ENERGY_CLOSE_FRACTION` (10 %) of PD's.

    A diverged run fails every claim about itself. In error comparisons it counts as worse than
    any completed run; energy comparisons leave it out (its energy covers only [0, t_end]).
    """
    claims: list[Claim] = []
    ismc = outcomes.get("ismc")
    pd = outcomes.get("pd")
    others = {k: v for k, v in outcomes.items() if k != "ismc"}

    # 1. ISMC has the lowest error.
    text = "ISMC has the lowest error (IAE, ITAE, ISE and ITSE)"
    if ismc is None or not others:
        claims.append(
            Claim("ismc_lowest_error", text, None, "Needs ismc and at least one other controller.")
        )
    elif not ismc.completed:
        claims.append(Claim("ismc_lowest_error", text, False, _diverged_note("ismc", ismc) + "."))
    else:
        parts, ok = [], True
        for c in TABLE3_METRICS:
            mine = _err(ismc, c)
            rivals = {k: _err(v, c) for k, v in others.items()}
            good = all(mine < r for r in rivals.values())
            ok &= good
            rel = ", ".join(f"{k} {format_metric(r)}" for k, r in rivals.items())
            parts.append(f"{CRITERION_NAMES[c]}: ismc {format_metric(mine)} vs {rel}")
        claims.append(Claim("ismc_lowest_error", text, ok, "; ".join(parts) + "."))

    # 2. ISMC uses the most energy.
    text = "ISMC uses the most energy"
    completed_others = {k: v for k, v in others.items() if v.completed}
    skipped = [_diverged_note(k, v) for k, v in others.items() if not v.completed]
    if ismc is None or not others:
        claims.append(
            Claim("ismc_most_energy", text, None, "Needs ismc and at least one other controller.")
        )
    elif not ismc.completed:
        claims.append(Claim("ismc_most_energy", text, False, _diverged_note("ismc", ismc) + "."))
    elif not completed_others:
        claims.append(
            Claim(
                "ismc_most_energy",
                text,
                None,
                "No other controller completed: " + "; ".join(skipped) + ".",
            )
        )
    else:
        parts = []
        verdicts = {}
        for key, name in (("energy_inputs", "applied inputs"), ("energy_actions", "actions")):
            mine = float(ismc.metrics[key])
            rivals = {k: float(v.metrics[key]) for k, v in completed_others.items()}
            verdicts[key] = all(mine > r for r in rivals.values())
            rel = ", ".join(f"{k} {format_metric(r)}" for k, r in rivals.items())
            parts.append(f"E_T on the {name}: ismc {format_metric(mine)} vs {rel}")
        same = verdicts["energy_actions"] == verdicts["energy_inputs"]
        note = _actions_note(same, verdicts["energy_actions"])
        excl = f" Left out: {'; '.join(skipped)}." if skipped else ""
        claims.append(
            Claim(
                "ismc_most_energy",
                text,
                verdicts["energy_inputs"],
                "; ".join(parts) + f". {note}" + excl,
            )
        )

    rc_labels = [k for k in outcomes if k.startswith("rc")]
    if not rc_labels:
        rc_labels = ["rc-paper"]
    for rc_label in rc_labels:
        rc = outcomes.get(rc_label)
        # 3. RC's error lies between ISMC and PD.
        text = f"RC ({rc_label}): its error lies between ISMC's and PD's"
        key = f"rc_error_between[{rc_label}]"
        if rc is None or ismc is None or pd is None:
            claims.append(Claim(key, text, None, f"Needs pd, ismc and {rc_label}."))
        elif not rc.completed:
            claims.append(Claim(key, text, False, _diverged_note(rc_label, rc) + "."))
        else:
            parts, ok = [], True
            for c in TABLE3_METRICS:
                a, b, mine = _err(ismc, c), _err(pd, c), _err(rc, c)
                good = min(a, b) < mine < max(a, b)
                ok &= good
                parts.append(
                    f"{CRITERION_NAMES[c]}: ismc {format_metric(a)}, "
                    f"{rc_label} {format_metric(mine)}, pd {format_metric(b)}"
                )
            claims.append(Claim(key, text, ok, "; ".join(parts) + "."))
        # 4. RC's energy is close to PD's.
        pct = round(100 * ENERGY_CLOSE_FRACTION)
        text = f"RC ({rc_label}): its energy is close to PD's (within {pct} %)"
        key = f"rc_energy_close_to_pd[{rc_label}]"
        if rc is None or pd is None:
            claims.append(Claim(key, text, None, f"Needs pd and {rc_label}."))
        elif not rc.completed:
            claims.append(Claim(key, text, False, _diverged_note(rc_label, rc) + "."))
        elif not pd.completed:
            claims.append(
                Claim(
                    key,
                    text,
                    None,
                    _diverged_note("pd", pd) + ": the energies cover different intervals.",
                )
            )
        else:
            ratios = {
                k: float(rc.metrics[k]) / float(pd.metrics[k])
                for k in ("energy_inputs", "energy_actions")
            }
            ok_in = abs(ratios["energy_inputs"] - 1.0) <= ENERGY_CLOSE_FRACTION
            ok_act = abs(ratios["energy_actions"] - 1.0) <= ENERGY_CLOSE_FRACTION
            e_rc, e_pd = rc.metrics, pd.metrics
            ev = (
                f"E_T on the applied inputs: {rc_label} {format_metric(e_rc['energy_inputs'])} "
                f"vs pd {format_metric(e_pd['energy_inputs'])} "
                f"(ratio {ratios['energy_inputs']:.3f}); "
                f"on the actions: {format_metric(e_rc['energy_actions'])} vs "
                f"{format_metric(e_pd['energy_actions'])} "
                f"(ratio {ratios['energy_actions']:.3f}). " + _actions_note(ok_in == ok_act, ok_act)
            )
            claims.append(Claim(key, text, ok_in, ev))
    return tuple(claims)
