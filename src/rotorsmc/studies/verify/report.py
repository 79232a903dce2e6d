"""The text of ``rotorsmc verify``: ``verify.md``, the ``verify.json`` content, console lines.

:func:`verify_dict` assembles the JSON (the flight's certificates and verdicts, the Monte
Carlo's summary), :func:`verify_markdown` the report a person reads, :func:`flight_table`
the per-subsystem table shared with ``rotorsmc design`` and ``rotorsmc study paper``.
"""

from __future__ import annotations

import math

__all__ = [
    "NOTES",
    "certificate_blocks",
    "flight_lines",
    "flight_table",
    "verify_dict",
    "verify_markdown",
]

NOTES = (
    "zeta = A12 phi + xi1 (eq 29), from the logged flight; xi1 (the error of the rate the "
    "error uses against the true rate of the reference) is zero for z and psi and, for phi "
    "and theta, the dirty derivative's error on the virtual references (eq 47-48), by central "
    "differences: at Table 2's segment edges the virtual references jump and xi1 is an "
    "impulse, whose sampled size grows as the log gets finer.",
    "The bound (eq 31) is checked where it is certified: from the predicted reach, and again "
    "after every sample where the assumption failed (the envelope restarts from the observed "
    "level there); it is called broken only where a certified sample exceeds its envelope.",
    "worst observed/certified: max sqrt(V2/envelope) over the certified samples, the anchors "
    "left out (by eq 31 the envelope starts at the observed level, so it is close to 1 just "
    "after each reach). Conservatism: the ultimate bound over the largest |z1| once the "
    "envelope has settled within 5 % of the ellipsoid.",
    "Reach times are resolved to the logging interval; a reaching phase starts at t = 0, at "
    "each reference jump the design knows (Table 2's z steps) and at each jump of the "
    "(virtual) reference found in the log (phi_ref, theta_ref at Table 2's segment edges), "
    "the latter predicted from the flight's Phi(t0) alone.",
)


def _f(v, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def _reach_text(v) -> str:
    parts = []
    for p in v.reach:
        parts.append(f"{_f(p.observed)}/{_f(p.predicted)}")
    return ", ".join(parts)


def flight_table(verification) -> list[str]:
    """Markdown table rows of a verified flight, one per subsystem."""
    lines = [
        "| subsystem | zeta_bar | assumption held (share of sliding time) | worst ‖ζ‖/ζ̄ (t) "
        "| reach observed/predicted (s) | bound | worst observed/certified | b | largest "
        "settled ‖z1‖ | conservatism |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s, v in verification.verdicts.items():
        a, b = v.assumption, v.bound
        lines.append(
            f"| {s} | {_f(a.zeta_bar, '.4g')} | {'yes' if a.held else 'no'} "
            f"({_f(100 * a.fraction if math.isfinite(a.fraction) else None, '.4g')} %) "
            f"| {_f(a.worst_ratio)} ({_f(a.worst_time, '.5g')} s) | {_reach_text(v)} "
            f"| {b.status} | {_f(b.worst_ratio, '.4g')} | {_f(b.ultimate_bound, '.4g')} "
            f"| {_f(b.largest_settled, '.4g')} | {_f(b.conservatism)} |"
        )
    return lines


def flight_lines(verification, indent: str = "  ") -> list[str]:
    """One console line per subsystem (its verdict's summary)."""
    return [f"{indent}{s}: {v.summary}" for s, v in verification.verdicts.items()]


def verify_dict(
    scenario_name: str, controller: str, verification, monte_carlo: dict | None
) -> dict:
    """The ``verify.json`` content."""
    return {
        "scenario": scenario_name,
        "controller": controller,
        "flight": verification.as_dict(),
        "monte_carlo": monte_carlo,
        "notes": list(NOTES),
    }


def verify_markdown(
    scenario_name: str, controller: str, verification, monte_carlo: dict | None
) -> str:
    """``verify.md``."""
    r = verification.result
    out = [
        f"# Certificate verification: `{scenario_name}`, {controller}",
        "",
        "The RC's certificate (reaching eq 25, the assumption ‖ζ‖ <= ζ̄ of eq 29, the "
        "attractive ellipsoid and eq 31's envelope) checked on the flight "
        "(docs/verify.md explains every column).",
        "",
        f"Flight: {r.message}; logged every {r.scenario.step * max(1, r.scenario.log_every):g}"
        f" s; flight {verification.flight_s * 1e3:.1f} ms, check "
        f"{verification.check_s * 1e3:.1f} ms.",
        "",
        *flight_table(verification),
        "",
        *(f"- **{s}**: {v.summary}" for s, v in verification.verdicts.items()),
        "",
    ]
    if monte_carlo:
        mc = monte_carlo
        out += [
            f"## Monte Carlo: {mc['seeds']} seeds x scales "
            + ", ".join(_f(s) for s in mc["scale_list"]),
            "",
            f"{mc['runs']} flights ({mc['executed']} flown now, {mc['reused']} found done, "
            f"{mc['backend']}). Against the nominal design's certificate. Columns per "
            "subsystem: share of flights whose assumption held / bound held / bound broken, "
            "the observed over certified ultimate bound (median [q1, q3], max) and the "
            "a-priori ζ̄ at that scale over the design's.",
            "",
            "| scale | subsystem | runs | diverged | assumption held | bound held | bound "
            "broken | observed/certified | ζ̄(s)/ζ̄ |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        summ = mc["summary"]
        for sc, e in summ["scales"].items():
            for s, d in e["subsystems"].items():
                out.append(
                    f"| {sc} | {s} | {e['runs']} | {e['diverged']} "
                    f"| {_f(d['assumption_held'])} | {_f(d['bound_held'])} "
                    f"| {_f(d['bound_broken'])} | {_f(d['ratio_median'])} "
                    f"[{_f(d['ratio_q1'])}, {_f(d['ratio_q3'])}], {_f(d['ratio_max'])} "
                    f"| {_f(d['zeta_bar_a_priori_ratio'])} |"
                )
        confirmed = sum(e.get("confirmed_on_every_step_log", 0) for e in summ["scales"].values())
        out += [
            "",
            f"{confirmed} flights had a bound broken on the decimated log and were flown again "
            "logged at every step, whose verdict is the one reported.",
        ]
        lim = summ["assumption_limit_observed"]
        out += [
            "",
            "Smallest scale at which a flight's ‖ζ‖ exceeded the design's ζ̄: "
            + ", ".join(f"{s} {_f(v)}" for s, v in lim.items())
            + " (a priori it is exceeded above scale 1, where ζ̄(s)/ζ̄ > 1).",
            "",
        ]
    out += ["## Notes", "", *(f"- {n}" for n in NOTES), ""]
    return "\n".join(out)


def certificate_blocks(checks: dict) -> list[tuple]:
    """Report blocks (:mod:`rotorsmc.studies.document`) of the certificates of a study's RC
    flights: ``checks`` maps a controller label to its :class:`FlightVerification`."""
    blocks: list[tuple] = [("h", 2, "The RC's certificate, checked on the flights")]
    blocks.append(
        (
            "p",
            "Each RC's certificate (the reaching time of eq 25, the assumption ‖ζ‖ <= ζ̄ of "
            "eq 29, the attractive ellipsoid and eq 31's envelope; for the paper's gains its "
            "printed LMI point of eq 52 and ρ, for the designed RC the design's) checked on "
            "its flight above, up to the end of the flight (a diverged flight up to its "
            "divergence). `rotorsmc verify` adds the Monte Carlo; docs/verify.md explains "
            "the columns.",
        )
    )
    header = [
        "controller",
        "subsystem",
        "assumption held (share)",
        "worst ‖ζ‖/ζ̄",
        "reach observed/predicted (s)",
        "bound",
        "worst observed/certified",
        "b",
        "conservatism",
    ]
    rows = []
    for label, v in checks.items():
        for s, d in v.verdicts.items():
            a, b = d.assumption, d.bound
            share = 100 * a.fraction if math.isfinite(a.fraction) else None
            rows.append(
                [
                    f"`{label}`",
                    s,
                    f"{'yes' if a.held else 'no'} ({_f(share, '.4g')} %)",
                    _f(a.worst_ratio),
                    _reach_text(d),
                    b.status,
                    _f(b.worst_ratio, ".4g"),
                    _f(b.ultimate_bound, ".4g"),
                    _f(b.conservatism),
                ]
            )
    blocks.append(("table", header, rows))
    blocks.append(
        (
            "list",
            [
                f"`{label}`, {s}: {d.summary}"
                for label, v in checks.items()
                for s, d in v.verdicts.items()
            ],
        )
    )
    return blocks
