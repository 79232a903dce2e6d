"""The report of an RC design: the ``design.json`` content and its text table.

:func:`report_dict` turns a :class:`rotorsmc.design.pipeline.RcDesign` into the JSON-ready dict that
``rotorsmc design`` writes as ``design.json`` (the contract keys per subsystem, the rest of the
design, and the paper's preset checked against the same scenario); :func:`format_report` prints
it as a table. The design itself is :mod:`rotorsmc.design.pipeline`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..controllers import PAPER_RC_GAINS, PAPER_RC_R, PAPER_RC_RHO
from ..conventions import SUBSYSTEMS
from ..linear.rc import DOUBLE_INTEGRATOR, DOUBLE_INTEGRATOR_INPUT, LinearRC
from .ellipsoid_lmi import (
    PAPER_ALPHA2,
    PAPER_EPSILON,
    PAPER_X,
    PAPER_Y_ANGLES,
    PAPER_Y_Z,
    check_lmi,
    optimal_X_for_fixed_R,
)

if TYPE_CHECKING:
    from ..controllers import RobustController
    from .pipeline import RcDesign, SubsystemDesign

__all__ = [
    "PRINTED_BOUND_TIME",
    "PRINTED_ULTIMATE_BOUND",
    "REPORT_NOTES",
    "format_report",
    "report_dict",
]

PRINTED_ULTIMATE_BOUND = 0.0010
"""The paper's printed ultimate bound b (Section V.B, eq 32); it cannot be reproduced
(docs/paper-notes.md, D10)."""

PRINTED_BOUND_TIME = 2.046
"""The paper's printed time to reach the bound, s (Section V.B, with γ = 1e-4)."""


def report_dict(design: RcDesign) -> dict:
    """The ``design.json`` content of ``design``.

    See :func:`rotorsmc.design.pipeline.design_report` for the keys.
    """
    out: dict = {"scenario": design.scenario_name}
    for s in SUBSYSTEMS:
        out[s] = _subsystem_report(design.subsystems[s], design.controller)
    if design.closed_loop_check is not None:
        out["closed_loop_check"] = dict(design.closed_loop_check)
    out["options"] = design.options.as_dict()
    out["notes"] = list(REPORT_NOTES)
    return out


REPORT_NOTES = (
    "R, X, Y, P are matrices (lists of rows); surface_roots and closed_loop_eigenvalues are "
    "[re, im] pairs in rad/s.",
    "ultimate_bound bounds |z1| = |e1| (m for z, rad for the angles) after the reaching phase "
    "and the surface filter's transient; it assumes the disturbance bound delta1 holds.",
    "reach_time = |Phi(0)|/alpha1 (eq 20-25); every reference jump starts a new reaching "
    "phase (reference_jumps).",
    "The paper's random torques and sawtooth jump: Assumption 1 (eq 5) has no finite delta2; "
    "the implemented RC (nominal phi_dot) does not need it (see rotorsmc.design.pipeline).",
    "The paper's b = 0.0010 and T = 2.046 s cannot be reproduced from its data "
    "(docs/paper-notes.md, D10, eq 32).",
    "step_check: the poles against the explicit integrator's stability radius at the "
    "scenario's step (|lambda h| <= step_safety * stability_radius; max_pole, max_abs_R) and "
    "the step-scale chattering ripple of (e1, e2) against the state scale "
    "(ripple <= ripple_fraction * state_scale); see rotorsmc.design.pipeline, 'Design sanity'.",
    "closed_loop_check (when present): the first duration_s of the scenario flown with the "
    "designed RC; rotorsmc design refuses a design whose run does not complete.",
)


def _mat(a) -> list:
    return np.atleast_2d(np.asarray(a, dtype=float)).tolist()


def _pairs(values) -> list:
    return [[float(np.real(v)), float(np.imag(v))] for v in np.ravel(values)]


def _or_none(v: float):
    return v if math.isfinite(v) else None


def _subsystem_report(d: SubsystemDesign, controller: RobustController) -> dict:
    rc = d.rc
    lmi = d.lmi
    return {
        # the contract keys
        "R": _mat(lmi.R),
        "X": _mat(lmi.X),
        "alpha2": lmi.alpha2,
        "epsilon": lmi.epsilon,
        "lmi_max_eigenvalue": lmi.lmi_max_eigenvalue,
        "surface_roots": _pairs(rc.surface_roots()),
        "ultimate_bound": _or_none(d.ultimate_bound),
        "reach_time": _or_none(d.reach_time),
        "rho": d.rho,
        # the rest of the design
        "T": _mat(rc.T),
        "input_gain": float(rc.B[1, 0]),
        "Y": _mat(lmi.Y),
        "P": _mat(lmi.P),
        "lmi_status": lmi.status,
        "lmi_objective": lmi.objective,
        "lmi_solve_time_s": lmi.solve_time_s,
        "pole_bound": d.pole_bound,
        "z1_poles": _pairs(rc.z1_poles()),
        "surface_natural_frequency": d.natural_frequency,
        "surface_damping": d.damping,
        "K1": float(rc.K1[0]),
        "K2": float(rc.K2[0]),
        "K3": float(rc.K3[0]),
        "Q1": _mat(rc.Q1),
        "Q2": _mat(rc.Q2),
        "closed_loop_eigenvalues": _pairs(rc.closed_loop_eigenvalues()),
        "initial_error": list(d.initial_error),
        "Phi0": d.Phi0,
        "reference_jumps": [
            {"time": t, "size": s, "surface_jump": p, "reach_time": abs(p) / d.alpha1}
            for t, s, p in d.jumps
        ],
        "delta1": d.disturbance.bound,
        "delta1_contributions": dict(d.disturbance.contributions),
        "delta2_smooth": d.disturbance.rate_bound_smooth,
        "jump_terms": list(d.disturbance.jump_terms),
        "delta3": d.delta3,
        "delta4_smooth": d.delta4,
        "alpha1": d.alpha1,
        "chi_bound": d.chi_bound,
        "rho_eq19_unstructured": d.rho_eq19,
        "chattering_band": _or_none(d.chattering_band),
        "delta6": _or_none(d.delta6),
        "zeta_bar": _or_none(d.zeta_bar),
        "zeta_bar_eq28": d.zeta_bar_eq28,
        "ultimate_bound_eq28": d.ultimate_bound_eq28,
        "step_check": {
            k: _or_none(v) if isinstance(v, float) else v for k, v in d.step_check.items()
        },
        "paper": _paper_comparison(d, controller),
    }


def _paper_comparison(d: SubsystemDesign, controller: RobustController) -> dict:
    """The paper's preset for this subsystem, checked against the same scenario."""
    s = d.name
    ts = d.rc.system
    Y = PAPER_Y_Z if s == "z" else PAPER_Y_ANGLES
    check = check_lmi(ts.A11, ts.A12, [[PAPER_X]], [[Y]], PAPER_ALPHA2, PAPER_EPSILON)
    x_opt = optimal_X_for_fixed_R(ts.A11, ts.A12, [[PAPER_RC_R[s]]])
    K1, K2, K3 = PAPER_RC_GAINS[s]
    paper_rc = LinearRC.build(
        DOUBLE_INTEGRATOR,
        d.rc.B,
        T=d.rc.T,
        R=PAPER_RC_R[s],
        K1=K1,
        K2=K2,
        K3=K3,
        rho=PAPER_RC_RHO[s],
    )
    chi = float(paper_rc.chi_bound(DOUBLE_INTEGRATOR_INPUT, [d.disturbance.bound])[0])
    _, Phi0, _, _ = paper_rc.law_terms(np.array(d.initial_error), [0.0], [0.0])
    margin = PAPER_RC_RHO[s] - chi
    return {
        "R": PAPER_RC_R[s],
        "X": PAPER_X,
        "Y": Y,
        "alpha2": PAPER_ALPHA2,
        "epsilon": PAPER_EPSILON,
        "lmi_eigenvalues": [float(v) for v in check.eigenvalues],
        "lmi_feasible": check.feasible,
        "optimal_X_for_paper_R": float(x_opt.X[0, 0]),
        "z1_poles": _pairs(paper_rc.z1_poles()),
        "K1": K1,
        "K2": K2,
        "K3": K3,
        "surface_roots": _pairs(paper_rc.surface_roots()),
        "rho": PAPER_RC_RHO[s],
        "chi_bound": chi,
        "reaching_guaranteed": bool(margin > 0.0),
        "reach_time": float(abs(Phi0[0]) / margin) if margin > 0.0 else None,
        "printed_ultimate_bound": PRINTED_ULTIMATE_BOUND,
        "printed_bound_time": PRINTED_BOUND_TIME,
    }


# --------------------------------------------------------------------------------------------
# The report as text
# --------------------------------------------------------------------------------------------


def _fmt(v, spec: str = ".4g") -> str:
    if v is None:
        return "-"
    return format(v, spec)


def format_report(report: dict) -> str:
    """A readable table of a :func:`rotorsmc.design.pipeline.design_report`."""
    head = (
        f"{'':6} {'pole':>6} {'R':>10} {'X':>10} {'alpha2':>7} {'lmi_max_eig':>12} "
        f"{'surface roots (rad/s)':>24} {'rho':>10} {'rho paper':>10} {'bound':>10} "
        f"{'t_reach':>8}"
    )
    lines = [
        f"RC design for scenario '{report['scenario']}' (attractive ellipsoid eq 30/38, "
        "surface eq 36-37, reaching eq 17-20)",
        head,
    ]
    for s in SUBSYSTEMS:
        d = report[s]
        roots = ", ".join(
            f"{re:.3g}{im:+.3g}j" if im else f"{re:.3g}" for re, im in d["surface_roots"]
        )
        lines.append(
            f"{s:6} {d['pole_bound']:>6.3g} {d['R'][0][0]:>10.4g} {d['X'][0][0]:>10.4g} "
            f"{d['alpha2']:>7.3g} {d['lmi_max_eigenvalue']:>12.3g} {roots:>24} "
            f"{d['rho']:>10.4g} {d['paper']['rho']:>10.4g} {_fmt(d['ultimate_bound']):>10} "
            f"{_fmt(d['reach_time'], '.3g'):>8}"
        )
    lines.append(
        "bound: ultimate bound on |e1| (m for z, rad for the angles); rho paper: eq 52's "
        "value, below the disturbance term chi where 'reaching not guaranteed':"
    )
    for s in SUBSYSTEMS:
        d = report[s]
        p = d["paper"]
        verdict = "guaranteed" if p["reaching_guaranteed"] else "not guaranteed"
        jumps = f"; jump terms: {', '.join(d['jump_terms'])}" if d["jump_terms"] else ""
        lines.append(
            f"  {s}: delta1 = {d['delta1']:.4g}, chi = {d['chi_bound']:.4g}, "
            f"alpha1 = {d['alpha1']:.4g}; paper rho {p['rho']:.4g} vs chi "
            f"{p['chi_bound']:.4g}: reaching {verdict}{jumps}"
        )
    checks = [report[s]["step_check"] for s in SUBSYSTEMS if report[s].get("step_check")]
    if checks:
        c0 = checks[0]
        lam_h = max(c["largest_eigenvalue_times_step"] for c in checks)
        ripple = max(
            max(c["ripple_e1"] / c["state_scale_e1"], c["ripple_e2"] / c["state_scale_e2"])
            for c in checks
        )
        lines.append(
            f"step check (h = {c0['step']:g} s, {c0['integrator']}): largest |λ h| "
            f"{lam_h:.3g} of {c0['step_safety'] * c0['stability_radius']:.3g} allowed; "
            f"chattering ripple {100 * ripple:.2g} % of the state scale "
            f"({100 * c0['ripple_fraction']:g} % allowed)"
        )
    check = report.get("closed_loop_check")
    if check is not None:
        lines.append(
            f"closed-loop check: the first {check['duration_s']:g} s of '{report['scenario']}' "
            f"with this RC {check['message']} (IAE {check['iae']:.4g})"
        )
    return "\n".join(lines)
