"""What the paper study writes: Table 3 beside the paper's, the readings used, the RC
parameters, ``metrics.csv``, the scenario summary of ``study.json`` and the report's blocks
(rendered by :mod:`rotorsmc.studies.document`)."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from ... import __version__
from ...controllers import ISMC, PD, RobustController
from ...conventions import STATE_NAMES, SUBSYSTEMS
from ...disturbance import BandLimitedNoise, Cosine, RandomHold, Sawtooth
from ...metrics import AXES, PAPER_TABLE3, TABLE3_METRICS
from ...scenario import paper_scenario_path
from ..audit.report import audit_blocks
from .claims import CRITERION_NAMES, ENERGY_CLOSE_FRACTION, format_metric
from .sensitivity import sensitivity_blocks, sensitivity_findings
from .setup import PAPER_DURATION, PAPER_ROW, actuator_text, random_torque_reading

if TYPE_CHECKING:  # pragma: no cover
    from ...results import SimulationResult
    from ...scenario import Scenario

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

FIGURE_FILES = ("fig2", "fig3", "fig4", "fig5", "fig6")

FIGURE_CAPTIONS = {
    "fig2": "Fig. 2: x and y positions (top) and velocities (bottom); reference dashed grey.",
    "fig3": "Fig. 3: altitude z and yaw ψ (top) and their rates (bottom).",
    "fig4": "Fig. 4: roll φ and pitch θ (top) and their rates (bottom); dashed: each "
    "controller's own virtual attitude reference (eq 47-48).",
    "fig5": "Fig. 5: 3-D trajectories with the reference (dots: last sample in view).",
    "fig6": "Fig. 6: control actions ū_z, τψ, τφ, τθ, before the control-signal disturbances; "
    "a full-scale strip above each panel shows ISMC's switching as its min-max band and mean, "
    "the panel below is scaled to the controllers that do not switch.",
}

_CRITERION_UNITS = {"iae": "m s", "itae": "m s²", "ise": "m² s", "itse": "m² s²"}
"""Units of the error criteria of Table 3."""


def _num(v: float, digits: int = 4) -> str:
    v = float(v)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}f}"


def status_text(r: SimulationResult) -> str:
    """``completed``, or when the run diverged or failed (a plug-in that raised)."""
    if r.status == "completed":
        return "completed"
    if r.status == "failed":
        return f"failed at t = {r.t_end:.4g} s"
    return f"diverged at t = {r.t_end:.4g} s"


def table3_blocks(
    results: Mapping[str, SimulationResult], scenario: Scenario, level: int = 1
) -> list[tuple]:
    """Table 3 and the energies (eq 58): this project beside the paper, with ratios."""
    header = ["Controller", "Status", "Criterion", "This project", "Paper", "Ratio (ours / paper)"]
    rows = []
    for label, r in results.items():
        row = PAPER_ROW.get(label)  # none for a plug-in: no paper value to compare with
        paper = PAPER_TABLE3[row] if row else dict.fromkeys((*TABLE3_METRICS, "energy"), 0.0)
        paper_name = row.upper() if row else ""
        status = status_text(r)
        entries = [
            (f"{CRITERION_NAMES[c]} ({_CRITERION_UNITS[c]})", r.metrics[c], paper[c])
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
            paper_text = f"{theirs:.4f} ({paper_name})" if row else "—"
            rows.append([label, status, name, _num(ours), paper_text, _num(ratio, 3)])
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


def sensing_blocks(
    scenario, results, ideal_results, claims, ideal_claims, level: int = 1
) -> list[tuple]:
    """Table 3 under the scenario's sensing beside the same runs under ideal sensing and the
    paper, and each claim's verdict under both (``rotorsmc study paper --sensing PRESET``)."""
    label = scenario.sensing.label
    header = ["Controller", "Criterion", f"Sensing `{label}`", "Ideal sensing", "Paper"]
    rows = []
    for name, r in results.items():
        ideal = ideal_results.get(name)
        row = PAPER_ROW.get(name)
        paper = PAPER_TABLE3[row] if row else None
        rows.append([name, "status", status_text(r), status_text(ideal) if ideal else "—", ""])
        for c in (*TABLE3_METRICS, "energy_inputs"):
            theirs = (
                "—" if paper is None else f"{paper['energy' if c == 'energy_inputs' else c]:.4f}"
            )
            name_c = "E_T, applied inputs" if c == "energy_inputs" else CRITERION_NAMES[c]
            rows.append([
                name, name_c, _num(r.metrics[c]), _num(ideal.metrics[c]) if ideal else "—", theirs
            ])  # fmt: skip
        chatter = "chattering (total variation of the actions per s)"
        rows.append([
            name, chatter, _num(r.metrics["chattering"]),
            _num(ideal.metrics["chattering"]) if ideal else "—", "",
        ])  # fmt: skip
    ideal_by_key = {c.key: c for c in ideal_claims}
    claim_rows = [
        [c.statement, c.verdict, ideal_by_key[c.key].verdict if c.key in ideal_by_key else "—"]
        for c in claims
    ]
    return [
        ("h", level, f"Under sensing `{label}`: beside ideal sensing and the paper"),
        (
            "p",
            f"Every controller flown twice on the same disturbances: the controllers reading the "
            f"`{label}` sensors (seed {scenario.sensing.seed}), and reading the true state "
            "(ideal sensing, the paper's setting). Metrics are of the true state in both.",
        ),
        ("table", header, rows),
        ("table", ["Claim", f"Sensing `{label}`", "Ideal sensing"], claim_rows),
    ]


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
    items: list[str] = []
    x0 = {n: v for n, v in zip(STATE_NAMES, scenario.initial_state, strict=True) if v != 0.0}
    x0_text = ", ".join(f"{n} = {v:g}" for n, v in x0.items())
    items.append(
        "**State order and initial condition** (docs/paper-notes.md, M1-M2, eq 40-46): the "
        "plant state is "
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
        f"**Random torque reading**: `{reading}` (docs/paper-notes.md, R6; the paper's \"random "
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
        "**Metrics** (docs/paper-notes.md, E1, Table 3): error e = (x, y, z) - reference; the "
        "totals IAE, ITAE, "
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
    from ...design.surface_filter import surface_roots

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


def scenario_dict(scenario: Scenario) -> dict:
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


def report_blocks(
    scenario,
    results,
    claims,
    sensitivity,
    files,
    out,
    labels,
    scenario_file=None,
    audit=None,
    certificates=None,
    sensing=None,
) -> list[tuple]:
    """The blocks of ``report.md`` and ``report.html``.

    ``scenario_file`` names a scenario file flown instead of the paper's; ``audit`` is the
    ``(path, audit.json content)`` of a reproduction audit found in the same folder tree
    (:func:`rotorsmc.studies.audit.report.find_audit`), cited in the report;
    ``certificates`` maps an RC's label to its certificate check
    (:func:`rotorsmc.studies.paper.run.certificate_checks`), reported after the claims;
    ``sensing``: the blocks of :func:`sensing_blocks` at level 2 (a study under realistic
    sensing).
    """
    reading = random_torque_reading(scenario.disturbances)
    blocks: list[tuple] = [("h", 1, "rotorsmc: the paper's study (Section V) rerun")]
    blocks.append(
        (
            "p",
            'Ortega Ventura et al., "Dynamic Sliding Mode Control With PID Surface '
            'for Trajectory Tracking of a Multirotor Aircraft", Section V, rerun by '
            f"rotorsmc {__version__} with `rotorsmc study paper`. The project's reading "
            "of the paper is docs/paper-notes.md; every choice it makes is listed below.",
        )
    )
    blocks.append(("h", 2, "Summary"))
    blocks.append(
        (
            "list",
            [
                f"`{k}`: {status_text(r)}, IAE {format_metric(r.metrics['iae'])}, E_T "
                f"(applied inputs) {format_metric(r.metrics['energy_inputs'])}"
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
                f"Scenario file `{scenario_file or paper_scenario_path().name}` "
                f"(`{scenario.name}`): the "
                "hexarotor of "
                "Table 1 on the Table 2 trajectory.",
                f"Duration {scenario.duration:g} s, step {scenario.step:g} s, integrator "
                f"`{scenario.integrator}`, logged every {scenario.log_every} steps.",
                f"Controllers: {', '.join(f'`{k}`' for k in labels)}.",
                f"Random torque reading `{reading}`, seed {scenario.disturbances.seed}, actuators "
                f"{actuator_text(scenario)}.",
                f"Sensing `{scenario.sensing.label}`"
                + (
                    " (the controllers read the true state, continuously: the paper)."
                    if scenario.sensing.ideal
                    else f", sensor seed {scenario.sensing.seed} (docs/sensing.md): the "
                    "controllers read the sensors; every metric is of the true state."
                ),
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
    if sensing:
        blocks += sensing
    if abs(scenario.duration - PAPER_DURATION) > 1e-9:
        blocks.append(
            (
                "p",
                f"**Note:** this run lasts {scenario.duration:g} s; the paper's "
                f"claims are about {PAPER_DURATION:g} s runs.",
            )
        )
    if audit is not None:
        blocks += audit_blocks(*audit, out)
    blocks += sensitivity_blocks(sensitivity)
    findings = sensitivity_findings(sensitivity)
    if findings:
        blocks.append(("p", "The RC against PD across the readings (mean IAE over the seeds):"))
        blocks.append(("list", findings))
    if certificates:
        from ..verify.report import certificate_blocks

        blocks.extend(certificate_blocks(certificates))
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
                "`design.json`: the attractive-ellipsoid design report "
                "(`rotorsmc.design.pipeline`).",
                "`study.json`: settings, scenario, metrics, claims, sensitivity and "
                "interpretations.",
                "`report.md`, `report.html` (self-contained, figures embedded).",
            ],
        )
    )
    return blocks
