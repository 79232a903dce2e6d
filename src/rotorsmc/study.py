"""The paper's study (Section V) rerun end to end: ``rotorsmc study paper --out DIR``.

The study flies the paper scenario (``scenarios/paper.toml``) with PD, ISMC, the RC with the
paper's gains (``rc-paper``) and the RC designed by this project (``rc-designed``), scores the
runs against the paper's Table 3 and energies, checks the paper's four claims one by one, and
measures how the headline metrics move across the readings of the random torque disturbance
(SPEC section 7) and across seeds, because the paper leaves that signal unclear.

Files written under ``DIR``::

    metrics.csv            one row per controller (columns: METRICS_CSV_COLUMNS)
    table3.md              Table 3 and the energies, ours beside the paper's, with ratios
    figures/fig2.png..fig6.png   the paper's figures 2-6
    runs/<controller>.parquet    the logged run of each controller (rotorsmc.io.write_timeseries:
                           one column per signal with its unit; status, message, metrics and
                           the study settings in the file metadata under the key "rotorsmc");
                           a rerun into the same DIR removes the runs of controllers it did
                           not fly
    design.json            the design report of rotorsmc.presets.design_report
    study.json             settings, scenario, per-run summaries, claims, sensitivity rows,
                           interpretations and the RC parameters flown, machine-readable
    report.md, report.html the report (the HTML is self-contained: figures embedded as base64)

Only this layer loops over runs and writes files (STYLE habit 1); the runs themselves are
:func:`rotorsmc.simulate` (logged) and :func:`rotorsmc.batch.simulate_batch` (metrics only, for
the sensitivity table).
"""

from __future__ import annotations

import base64
import csv
import dataclasses
import html
import io
import math
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .conventions import STATE_NAMES, SUBSYSTEMS
from .disturbance import (
    RANDOM_READINGS,
    BandLimitedNoise,
    Cosine,
    Disturbances,
    RandomHold,
    Sawtooth,
    paper_disturbances,
)
from .errors import ConfigError
from .metrics import AXES, PAPER_TABLE3, TABLE3_METRICS
from .scenario import Scenario, load_scenario, paper_scenario_path
from .simulation import SimulationResult, simulate

DEFAULT_CONTROLLERS = ("pd", "ismc", "rc-paper", "rc-designed")
"""The study's controllers, by the labels used in every file."""

CONTROLLER_ALIASES = {"rc": "rc-paper"}
"""Other accepted names of a controller label."""

PAPER_ROW = {"pd": "pd", "ismc": "ismc", "rc-paper": "rc", "rc-designed": "rc"}
"""Row of :data:`rotorsmc.metrics.PAPER_TABLE3` each label is compared with."""

PAPER_DURATION = 100.0
"""Length of the paper's runs, s (Table 3 and the energies are over [0, 100] s)."""

METRICS_CSV_COLUMNS = (
    (
        "controller",
        "status",
        "t_end",
        "iae",
        "itae",
        "ise",
        "itse",
        "energy_inputs",
        "energy_actions",
        "chattering",
    )
    + tuple(f"{m}_{a}" for m in TABLE3_METRICS for a in AXES)
    + ("iae_norm", "itae_norm", "time_in_saturation", "message")
)
"""Columns of ``metrics.csv``: the contract ones first, then per axis, norms and the message."""

ENERGY_CLOSE_FRACTION = 0.10
"""Claim 4: the RC's energy is "close" to PD's when it is within ±10 % of it."""

SENSITIVITY_SEED_COUNT = 3
"""Seeds per random-torque reading in the sensitivity table (seed, seed + 1, ...)."""

ACTUATORS = ("ideal", "realistic", "rotor-failure")
FAILED_ROTOR, FAILURE_TIME = 0, 50.0
"""``--actuators rotor-failure``: rotor 1 (index 0) stops at 50 s; the allocator is told."""

FIGURE_FILES = ("fig2", "fig3", "fig4", "fig5", "fig6")

FIGURE_CAPTIONS = {
    "fig2": "Fig. 2: x and y positions (top) and velocities (bottom); reference dashed grey.",
    "fig3": "Fig. 3: altitude z and yaw ψ (top) and their rates (bottom).",
    "fig4": "Fig. 4: roll φ and pitch θ (top) and their rates (bottom); dashed: each "
    "controller's own virtual attitude reference (eq 47-48).",
    "fig5": "Fig. 5: 3-D trajectories with the reference (dots: last sample in view).",
    "fig6": "Fig. 6: control actions ū_z, τψ, τφ, τθ, before the control-signal disturbances.",
}

_CRITERION_NAMES = {"iae": "IAE", "itae": "ITAE", "ise": "ISE", "itse": "ITSE"}
_CRITERION_UNITS = {"iae": "m s", "itae": "m s²", "ise": "m² s", "itse": "m² s²"}


# ----------------------------------------------------------------------------- typed results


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


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`run_study`.

    Attributes
    ----------
    out
        The output folder.
    scenario
        The scenario every run started from (duration, reading, seed and actuators applied).
    results
        The logged run of each controller, by label.
    claims
        The paper's claims, checked.
    sensitivity
        The sensitivity table, one row per (controller, reading).
    files
        Every file written, by role (``"metrics_csv"``, ``"fig2"``, ``"run_pd"``, ...).
    wall_time_s
        Wall-clock time of the study, s.
    """

    out: Path
    scenario: Scenario
    results: Mapping[str, SimulationResult]
    claims: tuple[Claim, ...]
    sensitivity: tuple[SensitivityRow, ...]
    files: Mapping[str, Path] = field(default_factory=dict)
    wall_time_s: float = 0.0

    @property
    def controllers(self) -> tuple[str, ...]:
        return tuple(self.results)

    @property
    def metrics(self) -> dict[str, dict]:
        """Metrics of each controller's run, by label."""
        return {label: r.metrics for label, r in self.results.items()}


# ----------------------------------------------------------------------------- configuration


def resolve_controllers(names: str | Sequence[str] | None) -> tuple[str, ...]:
    """Controller labels from a comma-separated string or a sequence (aliases resolved).

    Order is kept and repeats dropped; ``None`` gives :data:`DEFAULT_CONTROLLERS`.
    """
    if names is None:
        return DEFAULT_CONTROLLERS
    items = names.split(",") if isinstance(names, str) else list(names)
    out: list[str] = []
    for item in items:
        if not isinstance(item, str):
            raise ConfigError("controllers", item, "must be controller names")
        name = CONTROLLER_ALIASES.get(item.strip(), item.strip())
        if name not in DEFAULT_CONTROLLERS:
            valid = list(DEFAULT_CONTROLLERS) + list(CONTROLLER_ALIASES)
            raise ConfigError("controllers", item, f"unknown controller; valid: {valid}")
        if name not in out:
            out.append(name)
    if not out:
        raise ConfigError("controllers", names, "must name at least one controller")
    return tuple(out)


def random_torque_reading(disturbances: Disturbances) -> str:
    """Which reading of the paper's random torque disturbance ``disturbances`` uses.

    One of :data:`rotorsmc.disturbance.RANDOM_READINGS`, ``"none"`` when no torque channel has
    a random term, or ``"custom"`` when the torque channels mix readings.
    """
    kinds = set()
    for t in disturbances.terms:
        if not t.channel.startswith("control_tau"):
            continue
        if isinstance(t, RandomHold):
            kinds.add("per_step" if t.frequency is None else "zoh")
        elif isinstance(t, BandLimitedNoise):
            kinds.add("band_limited")
    if not kinds:
        return "none"
    return kinds.pop() if len(kinds) == 1 else "custom"


def _bipolar_sawtooth(disturbances: Disturbances) -> bool:
    saws = [t for t in disturbances.terms if isinstance(t, Sawtooth)]
    return saws[0].bipolar if saws else True


def with_disturbance_reading(scenario: Scenario, reading: str) -> Scenario:
    """The scenario with the paper's disturbances under another random-torque ``reading``.

    Scale, seed and the sawtooth's polarity are kept. Only the paper's disturbance preset can be
    re-read this way.
    """
    d = scenario.disturbances
    if not d.label.startswith("paper"):
        raise ConfigError(
            "disturbances.preset",
            d.label,
            "the random-torque reading can only be changed on the paper's preset",
        )
    if reading == random_torque_reading(d):
        return scenario
    new = paper_disturbances(
        reading, bipolar_sawtooth=_bipolar_sawtooth(d), scale=d.scale, seed=d.seed
    )
    return scenario.replace(disturbances=new)


def _with_actuators(scenario: Scenario, actuators: str) -> Scenario:
    if actuators not in ACTUATORS:
        raise ConfigError("actuators", actuators, f"must be one of {list(ACTUATORS)}")
    if actuators == "ideal":
        return scenario.replace(rotors=None)
    from .rotor_config import realistic_rotors
    from .rotors import RotorFailure

    if actuators == "rotor-failure":
        failure = RotorFailure(FAILED_ROTOR, FAILURE_TIME, 0.0, allocator_informed=True)
        return scenario.replace(rotors=realistic_rotors(failure))
    return scenario.replace(rotors=realistic_rotors())


def actuator_text(scenario: Scenario) -> str:
    """``ideal``, ``realistic`` or ``realistic, rotor N fails at T s`` for reports."""
    if scenario.rotors is None:
        return "ideal"
    f = scenario.rotors.failure
    if f is None:
        return "realistic"
    told = "told" if f.allocator_informed else "not told"
    return (
        f"realistic, rotor {f.rotor + 1} at {100 * f.remaining_fraction:g} % thrust from "
        f"t = {f.time:g} s (allocator {told})"
    )


def study_scenario(
    *,
    duration: float | None = None,
    disturbance_reading: str | None = None,
    seed: int | None = None,
    actuators: str = "ideal",
) -> Scenario:
    """The paper scenario (``scenarios/paper.toml``) with the study's options applied.

    Parameters
    ----------
    duration
        Simulated time, s (default: the file's 100 s). Must be a whole number of steps.
    disturbance_reading
        ``"zoh"``, ``"per_step"`` or ``"band_limited"`` (SPEC section 7; default: the file's).
    seed
        Disturbance seed (default: the file's).
    actuators
        ``"ideal"`` (the paper: the wrench is applied directly), ``"realistic"`` (hexa-X rotors
        with thrust limits and motor lag) or ``"rotor-failure"`` (realistic, and rotor 1 stops
        at 50 s; the allocator is told).
    """
    scenario = load_scenario(paper_scenario_path())
    if duration is not None:
        if isinstance(duration, bool) or not isinstance(duration, (int, float)):
            raise ConfigError("duration", duration, "must be a number of seconds")
        scenario = scenario.replace(duration=float(duration))
    if disturbance_reading is not None:
        if disturbance_reading not in RANDOM_READINGS:
            raise ConfigError(
                "disturbance_reading",
                disturbance_reading,
                f"must be one of {list(RANDOM_READINGS)}",
            )
        scenario = with_disturbance_reading(scenario, disturbance_reading)
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError("seed", seed, "must be an integer >= 0")
        scenario = scenario.replace(
            disturbances=dataclasses.replace(scenario.disturbances, seed=int(seed))
        )
    return _with_actuators(scenario, actuators)


# ----------------------------------------------------------------------------- the claims


def _err(o: Outcome, criterion: str) -> float:
    """A run's error criterion; a diverged run lost the trajectory and counts as infinite."""
    return float(o.metrics[criterion]) if o.completed else math.inf


def _fmt(v: float) -> str:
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
    return f"{label} diverged at t = {o.t_end:.4g} s"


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
            rel = ", ".join(f"{k} {_fmt(r)}" for k, r in rivals.items())
            parts.append(f"{_CRITERION_NAMES[c]}: ismc {_fmt(mine)} vs {rel}")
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
            rel = ", ".join(f"{k} {_fmt(r)}" for k, r in rivals.items())
            parts.append(f"E_T on the {name}: ismc {_fmt(mine)} vs {rel}")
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
                    f"{_CRITERION_NAMES[c]}: ismc {_fmt(a)}, {rc_label} {_fmt(mine)}, pd {_fmt(b)}"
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
            ev = (
                f"E_T on the applied inputs: {rc_label} {_fmt(rc.metrics['energy_inputs'])} vs "
                f"pd {_fmt(pd.metrics['energy_inputs'])} (ratio {ratios['energy_inputs']:.3f}); "
                f"on the actions: {_fmt(rc.metrics['energy_actions'])} vs "
                f"{_fmt(pd.metrics['energy_actions'])} (ratio {ratios['energy_actions']:.3f}). "
                + _actions_note(ok_in == ok_act, ok_act)
            )
            claims.append(Claim(key, text, ok_in, ev))
    return tuple(claims)


# ----------------------------------------------------------------------------- sensitivity


def run_sensitivity(
    scenario: Scenario,
    controllers: Sequence[str],
    *,
    seeds: Sequence[int] | None = None,
    readings: Sequence[str] = RANDOM_READINGS,
    known: Mapping[tuple[str, str], object] | None = None,
) -> tuple[SensitivityRow, ...]:
    """Headline metrics of every controller under every reading and seed (one batch).

    ``seeds`` default to ``SENSITIVITY_SEED_COUNT`` seeds from the scenario's own; each run uses
    its seed as the scenario seed would (so the run for the scenario's reading and seed equals
    the main run bit for bit). ``known`` maps (label, reading) to a controller already built, so
    a designed controller is not designed twice.
    """
    from .batch import simulate_batch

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
    batch = simulate_batch(scenarios, seeds=run_seeds, log_every=0)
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


# ----------------------------------------------------------------------------- a small document

# A report is a list of blocks rendered to Markdown and to HTML by the same code:
# ("h", level, text), ("p", text), ("list", [items]), ("table", header, rows),
# ("img", relative_path, caption).


def _render_md(blocks: list[tuple]) -> str:
    out: list[str] = []
    for b in blocks:
        kind = b[0]
        if kind == "h":
            out.append("#" * b[1] + " " + b[2])
        elif kind == "p":
            out.append(b[1])
        elif kind == "list":
            out.append("\n".join(f"- {item}" for item in b[1]))
        elif kind == "table":
            header, rows = b[1], b[2]
            lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
            lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
            out.append("\n".join(lines))
        elif kind == "img":
            out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
    return "\n\n".join(out) + "\n"


def _inline_html(text: str) -> str:
    s = html.escape(str(text), quote=False)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    return re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<em>\1</em>", s)


_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 70rem;
       margin: 2rem auto; padding: 0 1rem; line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.55rem; text-align: left; }
th { background: #f0f0f0; }
td { font-variant-numeric: tabular-nums; }
code { background: #f4f4f4; padding: 0 0.2rem; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-style: italic; font-size: 0.9rem; }
"""


def _render_html(blocks: list[tuple], title: str, images: Mapping[str, bytes]) -> str:
    body: list[str] = []
    for b in blocks:
        kind = b[0]
        if kind == "h":
            body.append(f"<h{b[1]}>{_inline_html(b[2])}</h{b[1]}>")
        elif kind == "p":
            body.append(f"<p>{_inline_html(b[1])}</p>")
        elif kind == "list":
            items = "".join(f"<li>{_inline_html(i)}</li>" for i in b[1])
            body.append(f"<ul>{items}</ul>")
        elif kind == "table":
            head = "".join(f"<th>{_inline_html(h)}</th>" for h in b[1])
            rows = "".join(
                "<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in r) + "</tr>" for r in b[2]
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode(images[b[1]]).decode("ascii")
            body.append(
                f'<figure><img alt="{html.escape(b[2])}" '
                f'src="data:image/png;base64,{data}"><figcaption>'
                f"{_inline_html(b[2])}</figcaption></figure>"
            )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


# ----------------------------------------------------------------------------- content


def _num(v: float, digits: int = 4) -> str:
    v = float(v)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}f}"


def _status_text(r: SimulationResult) -> str:
    if r.status == "completed":
        return "completed"
    return f"diverged at t = {r.t_end:.4g} s"


def table3_blocks(
    results: Mapping[str, SimulationResult], scenario: Scenario, level: int = 1
) -> list[tuple]:
    """Table 3 and the energies (eq 58): this project beside the paper, with ratios."""
    header = ["Controller", "Status", "Criterion", "This project", "Paper", "Ratio (ours / paper)"]
    rows = []
    for label, r in results.items():
        paper = PAPER_TABLE3[PAPER_ROW[label]]
        paper_name = f"{PAPER_ROW[label].upper()}"
        status = _status_text(r)
        entries = [
            (f"{_CRITERION_NAMES[c]} ({_CRITERION_UNITS[c]})", r.metrics[c], paper[c])
            for c in TABLE3_METRICS
        ]
        entries.append(
            ("E_T, applied inputs (u_z, τφ, τθ, τψ)", r.metrics["energy_inputs"], paper["energy"])
        )
        entries.append(
            ("E_T, control actions (ū_z, τφ, τθ, τψ)", r.metrics["energy_actions"], paper["energy"])
        )
        for name, ours, theirs in entries:
            ratio = float(ours) / theirs if theirs else math.nan
            rows.append(
                [label, status, name, _num(ours), f"{theirs:.4f} ({paper_name})", _num(ratio, 3)]
            )
    reading = random_torque_reading(scenario.disturbances)
    notes = [
        f"Scenario `{scenario.name}`, {scenario.duration:g} s, random torque reading "
        f"`{reading}`, seed {scenario.disturbances.seed}. Error totals are the **sum over the "
        "three axes** x, y, z of the translational error; metrics are integrated at every "
        "integration step (trapezoid), not from the logged samples.",
        "The paper quotes one energy per controller (eq 58, in N² m² s); we report eq 58 on the "
        "applied inputs (u_z in N, torques in N m) and on the control actions (ū_z in m/s², "
        "torques in N m), both against the paper's single value. `rc-designed` is compared "
        "with the paper's RC row.",
    ]
    if abs(scenario.duration - PAPER_DURATION) > 1e-9:
        notes.append(
            f"**This run lasts {scenario.duration:g} s, the paper's {PAPER_DURATION:g} s:"
            " the ratios are not a comparison.**"
        )
    if any(r.status != "completed" for r in results.values()):
        notes.append("A diverged run's metrics are over [0, t_end] only (t_end in its status).")
    return (
        [("h", level, "Table 3 and the energies: this project beside the paper")]
        + [("p", n) for n in notes]
        + [("table", header, rows)]
    )


def _term_text(t) -> str:
    if isinstance(t, Cosine):
        return f"{t.amplitude:g} cos({t.angular_frequency:g} t)"
    if isinstance(t, Sawtooth):
        kind = f"bipolar ±{t.amplitude:g}" if t.bipolar else f"0..{t.amplitude:g}"
        return f"sawtooth {kind} at {t.frequency:g} Hz"
    if isinstance(t, RandomHold):
        if t.frequency is None:
            return f"uniform in [-{t.amplitude:g}, {t.amplitude:g}], new value every step"
        return (
            f"uniform in [-{t.amplitude:g}, {t.amplitude:g}], held {1 / t.frequency:g} s "
            f"(a new value at {t.frequency:g} Hz)"
        )
    if isinstance(t, BandLimitedNoise):
        return (
            f"sum of {t.components} random cosines up to {t.cutoff:g} Hz, "
            f"|value| <= {t.amplitude:g}"
        )
    return repr(t)


def interpretation_items(scenario: Scenario, results: Mapping[str, SimulationResult]) -> list[str]:
    """The readings of the paper this study used, with values taken from the run objects."""
    from .controllers import ISMC, PD, RobustController

    items: list[str] = []
    x0 = {n: v for n, v in zip(STATE_NAMES, scenario.initial_state, strict=True) if v != 0.0}
    x0_text = ", ".join(f"{n} = {v:g}" for n, v in x0.items())
    items.append(
        "**State order and initial condition** (SPEC 2): the plant state is "
        f"x̄ = [{', '.join(STATE_NAMES)}]; the printed x̄0 = [4, 2, 0.02, 0.05, 0.03, "
        f"0.05, 0, ...] is read as positions then angles: {x0_text} (m, rad), all "
        "rates zero."
    )
    v = scenario.vehicle
    items.append(
        f"**Plant**: model `{v.model}` (eq 2-3), m = {v.mass:g} kg, Ixx = {v.Ixx:g}, "
        f"Iyy = {v.Iyy:g}, Izz = {v.Izz:g}, Ixz = {v.Ixz:g} kg m², g = {v.gravity:g} "
        f"m/s²; input gains b = "
        + ", ".join(f"{s} {b:.4g}" for s, b in v.input_gains.items())
        + " (θ: 1/Iyy and ψ: Ixx/a1 from eq 2, where eq 39 prints Izz/a1)."
    )
    ref = scenario.reference
    ref_fields = {f.name: getattr(ref, f.name) for f in dataclasses.fields(ref)}
    z_note = ""
    if "z_transition" in ref_fields:
        z_note = (
            "; the z steps of Table 2 are kept as printed"
            if ref_fields["z_transition"] == 0
            else f"; z steps smoothed over {ref_fields['z_transition']:g} s"
        )
    items.append(
        f"**Reference**: `{type(ref).__name__}` "
        + ", ".join(f"{k} = {val:g}" for k, val in ref_fields.items())
        + z_note
        + "; ψ_ref = 0."
    )
    a = scenario.architecture
    items.append(
        f"**Outer loop gains k1..k4** (eq 47-48, not given by the paper): k1 = {a.k1:g}, "
        f"k2 = {a.k2:g}, k3 = {a.k3:g}, k4 = {a.k4:g} (s⁻², s⁻¹), tilt clamp "
        f"{a.max_tilt_deg:g}°."
    )
    items.append(
        f"**Angle-rate reference**: `{a.angle_rate_reference}`"
        + (
            f" (dirty derivative of θ_ref, φ_ref with τ = {a.filter_time_constant:g} s)"
            if a.angle_rate_reference == "filtered"
            else " (φ̇_ref = θ̇_ref = 0)"
        )
        + "."
    )
    items.append(
        f"**Virtual thrust** in eq 47-48: `{a.virtual_thrust}`"
        + (
            f" (ū_z low-passed with τ = {a.filter_time_constant:g} s)"
            if a.virtual_thrust == "filtered"
            else " (the instantaneous ū_z)"
        )
        + "; thrust by feedback linearisation, eq 41."
    )
    d = scenario.disturbances
    reading = random_torque_reading(d)
    per_channel: dict[str, list[str]] = {}
    for t in d.terms:
        per_channel.setdefault(t.channel, []).append(_term_text(t))
    dist_text = "; ".join(f"{ch}: {' + '.join(ts)}" for ch, ts in per_channel.items())
    items.append(
        f"**Disturbances** (eq 49 and the text after it, scale {d.scale:g}, seed "
        f"{d.seed}): {dist_text}."
    )
    items.append(
        f"**Random torque reading**: `{reading}` (SPEC 7; the paper's \"random "
        'function of amplitude 1.2 and frequency 2 Hz"). The sensitivity table below '
        "shows the other readings."
    )
    saw = [t for t in d.terms if isinstance(t, Sawtooth)]
    if saw:
        items.append(
            f"**Sawtooth on ū_z**: {'bipolar' if saw[0].bipolar else 'unipolar'} "
            f"({_term_text(saw[0])})."
        )
    for label, r in results.items():
        c = r.scenario.controller
        if isinstance(c, PD):
            gains = ", ".join(f"{s} ({kp:g}, {kd:g})" for s, (kp, kd) in c.gains.items())
            items.append(
                f"**PD sign convention** (eq 54): u = -(k_p e1 + k_d e2) with "
                f"e = measured - reference; (k_p, k_d): {gains}. The printed "
                "u = k_p x̄ + k_d ẋ̄ is unstable with positive gains."
            )
        elif isinstance(c, ISMC):
            g = ", ".join(f"{s} {list(v)}" for s, v in c.G.items())
            rho = ", ".join(f"{s} {v:g}" for s, v in c.rho.items())
            items.append(
                f"**ISMC** (eq 55-57) on the error coordinates, u0 = the PD law; "
                f"G: {g}; ρ: {rho}; switching `{c.switching}`."
            )
        elif isinstance(c, RobustController):
            law = (
                "`corrected`: eq 14's z1 coefficient with the missing + K2 R restored"
                if c.law == "corrected"
                else "`printed`: eq 14 as printed (no + K2 R)"
            )
            items.append(
                f"**RC law ({label})**: {law}; switching `{c.switching}`; T, 𝒜 = T A T⁻¹"
                " and ℬ = T B computed from eq 50 (the printed 𝒜_z, 𝒜_h, ℬ_z, ℬ_h are "
                "inconsistent with it); φ̇ from the nominal model. Per subsystem below."
            )
    items.append(
        "**Metrics** (SPEC 9): error e = (x, y, z) - reference; the totals IAE, ITAE, "
        "ISE, ITSE are the **sum over the three axes** (the Euclidean-norm variants are "
        "in study.json); integrated at every step by the trapezoid rule."
    )
    items.append(
        "**Energy** (eq 58): ∫uᵀu dt on the applied inputs (u_z N, τφ, τθ, τψ N m) "
        "and on the control actions (ū_z m/s², torques N m), both reported; the claims "
        "use the applied inputs (the u of eq 2)."
    )
    items.append(
        f"**Integration**: `{scenario.integrator}` fixed step h = {scenario.step:g} s, "
        f"{scenario.n_steps} steps; logged every {scenario.log_every} steps."
    )
    act = (
        "ideal (the wrench is applied directly, as in the paper)"
        if scenario.rotors is None
        else f"{actuator_text(scenario)}: hexa-X rotors with thrust limits and motor lag"
    )
    items.append(f"**Actuators**: {act}.")
    items.append("**Diverged runs** stop with a status; their metrics are over [0, t_end].")
    return items


def _rc_table(results: Mapping[str, SimulationResult], scenario: Scenario) -> list[tuple]:
    from .controllers import RobustController
    from .design import surface_roots

    header = [
        "Controller",
        "Subsystem",
        "T = diag",
        "𝒜12",
        "ℬ2",
        "R",
        "K1, K2, K3",
        "ρ",
        "surface roots (rad/s)",
    ]
    rows = []
    for label, r in results.items():
        c = r.scenario.controller
        if not isinstance(c, RobustController):
            continue
        for s in SUBSYSTEMS:
            p = c.subsystems[s]
            k = c.linear_blocks(s, scenario.vehicle)
            roots = surface_roots(p.K1, p.K2, p.K3)
            rt = ", ".join(
                f"{z.real:.4g}" + (f"{z.imag:+.3g}j" if abs(z.imag) > 1e-12 else "") for z in roots
            )
            rows.append(
                [
                    label,
                    s,
                    f"({p.T[0]:g}, {p.T[1]:g})",
                    f"{k['A12']:.4g}",
                    f"{k['B2']:.5g}",
                    f"{p.R:.6g}",
                    f"{p.K1:.5g}, {p.K2:.5g}, {p.K3:.5g}",
                    f"{p.rho:.6g}",
                    rt,
                ]
            )
    if not rows:
        return []
    return [
        ("p", "The RC's per-subsystem parameters as flown (𝒜 and ℬ computed from T):"),
        ("table", header, rows),
    ]


def rc_parameters(results: Mapping[str, SimulationResult]) -> dict[str, dict]:
    """The RC parameters each RC run flew, per subsystem: T (diagonal), R, K1..K3, ρ."""
    from .controllers import RobustController

    out = {}
    for label, r in results.items():
        c = r.scenario.controller
        if isinstance(c, RobustController):
            out[label] = {
                "law": c.law,
                "switching": c.switching,
                **{s: dataclasses.asdict(p) for s, p in c.subsystems.items()},
            }
    return out


def _spread(values: Sequence[float]) -> str:
    if not values:
        return "n/a"
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return _fmt(float(v[0]))
    return f"{_fmt(float(v.mean()))} [{_fmt(float(v.min()))}, {_fmt(float(v.max()))}]"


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
        "random torque signal unclear (SPEC 7), so this shows how much the headline "
        "metrics depend on its reading."
    )
    return [
        ("h", level, "Sensitivity to the random torque reading and the seed"),
        ("p", text),
        ("table", header, table),
    ]


def sensitivity_findings(rows: Sequence[SensitivityRow]) -> list[str]:
    """One line per RC variant: under which readings it diverges, and how its IAE compares
    with PD's (SPEC 10: if the paper's RC does not beat PD, show the readings where it would)."""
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
                parts.append(f"completes under `{r.reading}` (mean IAE {_fmt(np.mean(r.iae))})")
                continue
            ratio = float(np.mean(r.iae)) / float(np.mean(ref.iae))
            verdict = "below" if ratio < 1.0 else "above"
            parts.append(f"mean IAE {ratio:.3g}× PD's ({verdict}) under `{r.reading}`")
        out.append(f"`{label}`: " + "; ".join(parts) + ".")
    return out


def _scenario_dict(scenario: Scenario) -> dict:
    v = scenario.vehicle
    ref = scenario.reference
    a = scenario.architecture
    return {
        "name": scenario.name,
        "source": str(paper_scenario_path()),
        "duration_s": scenario.duration,
        "step_s": scenario.step,
        "integrator": scenario.integrator,
        "log_every": scenario.log_every,
        "vehicle": {f.name: getattr(v, f.name) for f in dataclasses.fields(v) if f.init},
        "uncertainty": dataclasses.asdict(scenario.uncertainty),
        "initial_state": dict(zip(STATE_NAMES, scenario.initial_state, strict=True)),
        "reference": {
            "kind": type(ref).__name__,
            **{f.name: getattr(ref, f.name) for f in dataclasses.fields(ref)},
        },
        "architecture": dataclasses.asdict(a),
        "disturbances": {
            "label": scenario.disturbances.label,
            "random_torque_reading": random_torque_reading(scenario.disturbances),
            "seed": scenario.disturbances.seed,
            "scale": scenario.disturbances.scale,
            "terms": [f"{t.channel}: {_term_text(t)}" for t in scenario.disturbances.terms],
        },
        "actuators": actuator_text(scenario),
    }


def _csv_value(v) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def metrics_csv_text(results: Mapping[str, SimulationResult]) -> str:
    """``metrics.csv``: one row per controller; floats written exactly (``repr``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(METRICS_CSV_COLUMNS)
    for label, r in results.items():
        row = {
            "controller": label,
            "status": r.status,
            "t_end": float(r.t_end),
            "message": r.message,
        }
        for c in METRICS_CSV_COLUMNS:
            if c not in row:
                row[c] = float(r.metrics[c])
        w.writerow([_csv_value(row[c]) for c in METRICS_CSV_COLUMNS])
    return buf.getvalue()


# ----------------------------------------------------------------------------- the study


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    disable = (not enabled) or not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())
    return tqdm(
        total=total,
        file=sys.stderr,
        disable=disable,
        unit="step",
        leave=True,
        bar_format="{desc:<28}{bar}| {n_fmt}/{total_fmt} [{elapsed}]",
    )


def run_study(
    out: str | Path,
    *,
    controllers: str | Sequence[str] | None = DEFAULT_CONTROLLERS,
    duration: float | None = None,
    disturbance_reading: str | None = None,
    seed: int | None = None,
    actuators: str = "ideal",
    progress: bool = True,
) -> StudyResult:
    """Rerun the paper's Section V study and write its files under ``out`` (module docstring).

    Parameters
    ----------
    out
        Output folder (created).
    controllers
        Labels among :data:`DEFAULT_CONTROLLERS` (``rc`` is an alias of ``rc-paper``).
    duration, disturbance_reading, seed, actuators
        See :func:`study_scenario`.
    progress
        Show a progress bar on stderr (only when it is a terminal).

    Returns
    -------
    StudyResult
        The runs, claims, sensitivity rows and the paths written. A controller that diverges
        is a result (its status and t_end are reported), not an error.
    """
    from . import presets
    from .io import atomic_write_bytes, write_json, write_timeseries
    from .plots import PAPER_FIGURES

    t0 = time.perf_counter()
    labels = resolve_controllers(controllers)
    scenario = study_scenario(
        duration=duration, disturbance_reading=disturbance_reading, seed=seed, actuators=actuators
    )
    reading = random_torque_reading(scenario.disturbances)
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    bar = _progress(len(labels) + 4, progress)
    try:
        results: dict[str, SimulationResult] = {}
        for label in labels:
            bar.set_description(f"simulating {label}")
            results[label] = simulate(scenario.with_controller(label))
            bar.update()

        bar.set_description("sensitivity (batch)")
        known = {(label, reading): r.scenario.controller for label, r in results.items()}
        sensitivity = run_sensitivity(scenario, labels, known=known)
        bar.update()

        bar.set_description("design report")
        files["design_json"] = write_json(out / "design.json", presets.design_report(scenario))
        bar.update()

        bar.set_description("figures")
        images: dict[str, bytes] = {}
        for stem in FIGURE_FILES:
            path = out / "figures" / f"{stem}.png"
            PAPER_FIGURES[stem](results, path)
            files[stem] = path
            images[f"figures/{stem}.png"] = path.read_bytes()
        bar.update()

        bar.set_description("run data and report")
        settings = {
            "study": "paper",
            "disturbance_reading": reading,
            "seed": scenario.disturbances.seed,
            "actuators": actuators,
            "duration_s": scenario.duration,
            "step_s": scenario.step,
            "log_every": scenario.log_every,
        }
        for label, r in results.items():
            files[f"run_{label}"] = write_timeseries(
                r, out / "runs" / f"{label}.parquet", extra={**settings, "controller": label}
            )
        # A rerun with fewer controllers into the same DIR must not leave an earlier run's
        # data beside the new report (only the study's own file names are touched).
        for label in DEFAULT_CONTROLLERS:
            stale = out / "runs" / f"{label}.parquet"
            if label not in results and stale.exists():
                stale.unlink()
        files["metrics_csv"] = atomic_write_bytes(
            out / "metrics.csv", metrics_csv_text(results).encode()
        )
        files["table3_md"] = atomic_write_bytes(
            out / "table3.md", _render_md(table3_blocks(results, scenario)).encode()
        )
        claims = evaluate_claims({k: Outcome.of(r) for k, r in results.items()})
        wall = time.perf_counter() - t0
        files["study_json"] = out / "study.json"
        files["report_md"] = out / "report.md"
        files["report_html"] = out / "report.html"
        blocks = _report_blocks(scenario, results, claims, sensitivity, files, out, labels)
        write_json(
            files["study_json"],
            {
                "study": "paper",
                "rotorsmc_version": __version__,
                "settings": settings,
                "scenario": _scenario_dict(scenario),
                "controllers": list(labels),
                "runs": {k: {**r.summary(), "controller": k} for k, r in results.items()},
                "claims": [
                    {
                        "key": c.key,
                        "statement": c.statement,
                        "verdict": c.verdict,
                        "evidence": c.evidence,
                    }
                    for c in claims
                ],
                "sensitivity": [dataclasses.asdict(s) for s in sensitivity],
                "interpretations": interpretation_items(scenario, results),
                "rc_parameters": rc_parameters(results),
                "files": {k: str(p.relative_to(out)) for k, p in files.items()},
                "wall_time_s_before_report": wall,
            },
        )
        atomic_write_bytes(files["report_md"], _render_md(blocks).encode())
        atomic_write_bytes(
            files["report_html"],
            _render_html(blocks, "rotorsmc: the paper's study", images).encode(),
        )
        bar.update()
    finally:
        bar.close()
    return StudyResult(
        out=out,
        scenario=scenario,
        results=results,
        claims=claims,
        sensitivity=sensitivity,
        files=files,
        wall_time_s=time.perf_counter() - t0,
    )


def _report_blocks(scenario, results, claims, sensitivity, files, out, labels) -> list[tuple]:
    reading = random_torque_reading(scenario.disturbances)
    blocks: list[tuple] = [("h", 1, "rotorsmc: the paper's study (Section V) rerun")]
    blocks.append(
        (
            "p",
            'Ortega Ventura et al., "Dynamic Sliding Mode Control With PID Surface '
            'for Trajectory Tracking of a Multirotor Aircraft", Section V, rerun by '
            f"rotorsmc {__version__} with `rotorsmc study paper`. The project's reading "
            "of the paper is SPEC.md; every choice it makes is listed below.",
        )
    )
    blocks.append(("h", 2, "Summary"))
    blocks.append(
        (
            "list",
            [
                f"`{k}`: {_status_text(r)}, IAE {_fmt(r.metrics['iae'])}, E_T "
                f"(applied inputs) {_fmt(r.metrics['energy_inputs'])}"
                for k, r in results.items()
            ]
            + [f"{c.statement}: **{c.verdict}**." for c in claims],
        )
    )
    blocks.append(("h", 2, "Scenario"))
    blocks.append(
        (
            "list",
            [
                f"Scenario file `{paper_scenario_path().name}` (`{scenario.name}`): the "
                "hexarotor of "
                "Table 1 on the Table 2 trajectory.",
                f"Duration {scenario.duration:g} s, step {scenario.step:g} s, integrator "
                f"`{scenario.integrator}`, logged every {scenario.log_every} steps.",
                f"Controllers: {', '.join(f'`{k}`' for k in labels)}.",
                f"Random torque reading `{reading}`, seed {scenario.disturbances.seed}, actuators "
                f"{actuator_text(scenario)}.",
            ],
        )
    )
    blocks.append(("h", 2, "Runs"))
    blocks.append(
        (
            "table",
            ["Controller", "Status", "t_end (s)", "Message"],
            [[k, r.status, f"{r.t_end:g}", r.message] for k, r in results.items()],
        )
    )
    blocks.append(("h", 2, "Interpretations of the paper used in this run"))
    blocks.append(("list", interpretation_items(scenario, results)))
    blocks += _rc_table(results, scenario)
    blocks += table3_blocks(results, scenario, level=2)
    blocks.append(("h", 2, "The paper's claims, checked"))
    blocks.append(
        (
            "p",
            "Rules (fixed before running): a claim about errors must hold for each "
            "of IAE, ITAE, ISE and ITSE; energy claims use eq 58 on the applied inputs "
            f'and "close" means within {round(100 * ENERGY_CLOSE_FRACTION)} %; a '
            "diverged run fails the claims about itself and counts as the worst in "
            "error comparisons.",
        )
    )
    blocks.append(("list", [c.line() for c in claims]))
    if abs(scenario.duration - PAPER_DURATION) > 1e-9:
        blocks.append(
            (
                "p",
                f"**Note:** this run lasts {scenario.duration:g} s; the paper's "
                f"claims are about {PAPER_DURATION:g} s runs.",
            )
        )
    blocks += sensitivity_blocks(sensitivity)
    findings = sensitivity_findings(sensitivity)
    if findings:
        blocks.append(("p", "The RC against PD across the readings (mean IAE over the seeds):"))
        blocks.append(("list", findings))
    blocks.append(("h", 2, "Figures"))
    if any(r.status != "completed" for r in results.values()):
        blocks.append(
            (
                "p",
                "A diverged run is drawn up to where it stopped (dotted vertical "
                "line) and clipped to the range of the completed runs, so that its "
                "growth does not flatten the others.",
            )
        )
    for stem in FIGURE_FILES:
        blocks.append(("img", f"figures/{stem}.png", FIGURE_CAPTIONS[stem]))
    blocks.append(("h", 2, "Files"))
    blocks.append(
        (
            "list",
            [
                "`metrics.csv`: one row per controller (status, t_end, the Table 3 criteria "
                "summed over "
                "the axes and per axis, both energies, chattering).",
                "`table3.md`: Table 3 and the energies beside the paper's, with ratios.",
                "`figures/fig2.png` .. `figures/fig6.png`: the paper's figures 2-6.",
                "`runs/<controller>.parquet`: each controller's logged run, one column per "
                "signal with its unit in the field metadata; the status, message, metrics and "
                "study settings are "
                "in the file metadata (key `rotorsmc`); read with `rotorsmc.io.read_timeseries`.",
                "`design.json`: the attractive-ellipsoid design report (`rotorsmc.presets`).",
                "`study.json`: settings, scenario, metrics, claims, sensitivity and "
                "interpretations.",
                "`report.md`, `report.html` (self-contained, figures embedded).",
            ],
        )
    )
    return blocks


def run_study_command(args) -> int:
    """``rotorsmc study NAME --out DIR [...]`` (argparse namespace from :mod:`rotorsmc.cli`).

    Returns 0 once every file is written; a diverged controller is a result, reported in the
    files and on stdout, not a failure of the study.
    """
    if args.name != "paper":
        raise ConfigError("study", args.name, "unknown study; valid: ['paper']")
    res = run_study(
        Path(args.out),
        controllers=resolve_controllers(args.controllers),
        duration=args.duration,
        disturbance_reading=args.disturbance_reading,
        seed=args.seed,
        actuators=getattr(args, "actuators", "ideal") or "ideal",
        progress=not args.no_progress,
    )
    sc = res.scenario
    print(
        f"paper study: {sc.duration:g} s, random torque "
        f"'{random_torque_reading(sc.disturbances)}', seed {sc.disturbances.seed}, "
        f"actuators {actuator_text(sc)}"
    )
    for label, r in res.results.items():
        m = r.metrics
        print(
            f"  {label:<12} {_status_text(r):<26} IAE {m['iae']:10.4f}  ITAE {m['itae']:11.4f}"
            f"  E_T inputs {m['energy_inputs']:12.4f}  actions {m['energy_actions']:11.4f}"
        )
    for c in res.claims:
        print(f"  [{c.verdict}] {c.statement}")
    print(
        f"  wrote {len(res.files)} files under {res.out} in {res.wall_time_s:.1f} s "
        f"(report: {res.files['report_html']})"
    )
    return 0
