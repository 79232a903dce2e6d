"""The RC design pipeline: the paper's gains, and the RC designed for a given scenario.

The options of the design are :class:`rotorsmc.design.options.DesignOptions`;
``rotorsmc design`` prints :func:`~rotorsmc.design.report.format_report` of
:func:`design_report` and writes it as ``design.json`` (the report: :mod:`rotorsmc.design.report`).
Importing this module registers the ``rc-designed`` controller preset
(:func:`rotorsmc.scenario.register_controller_preset`).

* ``paper``: :meth:`rotorsmc.controllers.RobustController.paper` (eq 50-52, the printed R,
  K1..K3 and ρ).
* ``designed``: :func:`designed_rc` / :func:`design_rc`, per subsystem (z, φ, θ, ψ):

  1. ``T`` of eq 50 (:func:`rotorsmc.design.regular_form.paper_transformation`), ``𝒜 = T A T⁻¹``,
     ``ℬ = T B`` with the nominal input gain ``b`` (eq 7, eq 13);
  2. ``R`` from the attractive-ellipsoid LMI (eq 30 in convex form, eq 38) with a bound on the
     z1 pole (:func:`rotorsmc.design.ellipsoid_lmi.design_lmi`); for these double integrators
     the optimum puts the z1 pole ``𝒜11 - 𝒜12 R`` exactly at ``-pole_bound``, with
     ``α2 = pole_bound``;
  3. ``K1, K2, K3`` from the second-order filter of eq 36-37
     (:func:`rotorsmc.design.surface_filter.surface_gains`, natural frequency and damping);
  4. ``ρ = α1 + χ̄`` from the reaching condition (eq 17-20) with ``χ̄`` the bound of the
     disturbance term of ``Φ̇`` computed from the scenario's disturbance bounds
     (:meth:`rotorsmc.linear.rc.LinearRC.chi_bound`), and α1 from a target reach time;
  5. the ultimate bound of eq 29-34 (corrected, ``b = ζ̄ sqrt(λmax(ε X)/α2)``) and the reach
     time ``t_r = |Φ(0)|/α1`` (eq 20-25), with ``Φ(0)`` from the scenario's initial state.

Choices the paper leaves open (all named parameters of :class:`DesignOptions`; see also
docs/paper-notes.md):

* **Pole bounds** (rad/s): z1 pole at -3 for φ and θ, so the attitude loops sit well above
  the outer x/y loop (:class:`rotorsmc.architecture.OuterLoop`, ωn = 0.8 rad/s: a ratio of
  almost 4, the usual cascade separation); -2 for ψ (no loop above it) and -2 for z. The
  paper's R put the pole at -1.674 for every subsystem.
* **Surface filter** (eq 36-37): ωn = 8 rad/s for φ and θ, 6 rad/s for z and ψ, ζ = 0.9:
  in the sliding phase the matched disturbance reaches φ through the band-pass
  ``K3 s / (K3 s² + K1 s + K2)``, whose gain at low frequency is ``ω/ωn²``, so a fast filter
  rejects more; ζ = 0.9 keeps it almost without overshoot. ``K3 = 1`` is a gauge: K1, K2, ρ
  and α1 all scale with it and eq 14 gives the same ``u̇`` (Φ is then in units of φ̇).
* **Disturbance bounds** per subsystem (Assumption 1, eq 5; docs/paper-notes.md, D12): every term of
  the scenario enters the subsystem's acceleration row, i.e. it is *matched*: ``ξ = [0, d]``
  in error coordinates with ``|d| <= d̄``, where ``d̄`` is the sum of the bound of the
  subsystem's acceleration channel, the control-channel bounds mapped through the plant
  (``ū_z`` enters z with gain 1; torques through the inverse inertia of the true plant, which
  for eq 2 is ``[[Izz, 0, -Ixz], [0, a1/Iyy, 0], [-Ixz, 0, Ixx]] / a1``, so φ and ψ also see
  the other axis's torque disturbance through ``Ixz``), and ``sup |z̈_ref|`` (``sup |ψ̈_ref|``)
  over the run, since the error dynamics are ``ë = ū + ξ - ẍ_ref``; with a mass error
  (``uncertainty.mass``) also the gravity part ``|m/m_true - 1| g`` of the residual that eq 41
  leaves. Multiplied by ``disturbance_margin`` (default 1). Not bounded a priori, and therefore
  not included: the accelerations of the virtual references φ_ref, θ_ref (eq 47-48, produced by
  the outer loop; they jump at Table 2's segment edges, where ẍ_ref and ÿ_ref jump), the
  gyroscopic terms ``a2..a4`` of eq 3, the cross-inertia effect of the controllers' own
  torques, and the input-gain mismatch of an uncertain vehicle times the control.
* **Rates and jumps**: the sawtooth on ``ū_z`` and the random-hold torques jump, so their
  rate bound is infinite and **eq 5's Assumption 1 (``||ξ̇|| <= δ2 < ∞``) does not hold** for
  the paper's disturbances. It is not needed here: the RC takes φ̇ from the nominal model, so
  ξ enters ``Φ̇`` only as ``χ = M4 ξ̄`` (eq 17's ``M5 ξ̄̇`` term belongs to a surface on the
  true φ̇, eq 16) and the reaching condition ``ρ_i >= α1 + |χ_i|`` holds for any bounded ξ,
  jumps included. ``δ2`` is still reported, from the smooth terms only (jump terms listed
  separately), and so is eq 19-20's unstructured ``ρ >= α1 + ||M4|| δ3 + ||M5|| δ4``
  (``rho_eq19``), for comparison.
* **α1**: ``α1 = max(|Φ(0)|, max |ΔΦ_jump|) / reach_time_target`` (default 0.5 s), where
  ``ΔΦ_jump`` is the surface jump caused by a step in the reference (Table 2's 0.2 m z
  steps), but at least ``alpha1_fraction · χ̄`` (default 0.25) so that the reaching margin is
  not negligible against the disturbance; if both are zero, ``α1 = K3 ℬ2`` (a switching
  amplitude of one input unit per second in ``u̇``).
* **Ultimate bound**: after the reaching phase ``|Φ| <= Φ_band`` (the chattering band of the
  discrete sliding mode, :func:`chattering_band`), and Φ computed with the nominal φ̇ gives
  ``K3 φ̈ + K1 φ̇ + K2 φ = Φ̇ + K3 ẇ`` with ``w = [R, I] ξ̄``, so
  ``|φ| <= ||h_w||₁ w̄ + ||h_Φ||₁ Φ_band`` (L1 norms of the impulse responses of
  ``K3 s/(K3 s² + K1 s + K2)`` and ``s/(K3 s² + K1 s + K2)``) once the filter's transient has
  decayed: this ``δ6`` replaces eq 28's, which drops the state terms of φ̇ and φ̈ when it
  bounds eq 27 and so is not a derived bound (it is reported, as ``ultimate_bound_eq28``, and
  is 10-1000 times larger here). Then ``ζ̄ = ||𝒜12|| δ6 + ||ξ̄1||`` (eq 29, ``ξ̄1 = 0`` for matched
  ξ) and ``b = ζ̄ sqrt(λmax(ε X)/α2)`` bounds ``|z1| = |e1|`` (eq 31-34, corrected).

Design sanity: what the scenario's fixed step ``h`` and explicit integrator can realise
(:func:`rotorsmc.design.sliding_bounds.stability_radius`, ``step_check`` in the report). A design
beyond it is refused with one line naming the option and the value to choose:

* **Poles.** One step of the method on ``ẏ = λ y`` multiplies y by ``R(λ h)`` (its stability
  polynomial, ``1 + z + z²/2 + z³/6`` for BS3), so every eigenvalue of the designed loop (the
  z1 pole, the surface-filter roots) needs ``λ h`` inside ``|R| <= 1``: on the negative real
  axis ``|λ| h <= 2.5127`` (BS3), ``2.7853`` (RK4), ``2`` (Euler). Of that radius a design may
  use :data:`~rotorsmc.design.sliding_bounds.STEP_SAFETY` = 0.6 (a chosen margin for what the linear
  design leaves out), so ``pole_bound <= 0.6 · 2.5127 / h`` = 1507.6 rad/s at h = 1 ms with BS3
  (``design.pole_bound.<s>``), and the filter roots ``ωn (-ζ ± sqrt(ζ² - 1))`` the same along
  their direction (``design.natural_frequency.<s>``). Since the z1 pole is ``𝒜11 - 𝒜12 R``
  (``𝒜11 = 0`` here), this bounds ``|R| <= λmax / |𝒜12|``: 1507.6 for the angles
  (``𝒜12 = -1``) and 1.5076e5 for z (``𝒜12 = -1/100``); the LMI's R is checked against it.
* **Chattering.** With sign switching Φ flips within ``|Φ| <= c h (ρ + χ̄)``
  (:func:`chattering_band`; also with a boundary layer thinner than the step resolves,
  ``ρ h/ε`` beyond the stability radius), which ripples ``φ`` by ``h Φ_band/K3`` a step and
  ``(e1, e2)`` by :func:`rotorsmc.design.sliding_bounds.chattering_ripple`. Each must stay below
  :data:`~rotorsmc.design.sliding_bounds.RIPPLE_FRACTION` = 0.25 of the subsystem's state scale
  (:func:`state_scale`: the initial error and the reference jumps, at least
  :data:`STATE_SCALE_FLOOR`; for e2 also ``|λ_z1|`` times that and the reference's speed),
  else the option that set ρ is refused (``design.alpha1.<s>``, ``design.reach_time_target``,
  ``design.alpha1_fraction``, or the switching or boundary layer when the disturbance term χ̄
  alone is too large for the step). The default design's ripple on the paper's scenario is
  under 0.2 % of its scale.
* **A closed-loop run.** ``design_rc(..., check_closed_loop=True)`` (what ``rotorsmc design``
  uses) then flies the first :data:`CLOSED_LOOP_CHECK_DURATION` s of the scenario with the
  designed RC (:func:`closed_loop_check`) and refuses a design whose run does not complete;
  the run is reported as ``closed_loop_check`` in ``design.json``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..compiled.layout import R_AZ, R_DDPSI, R_DPSI, R_PSI, R_VZ, R_Z
from ..controllers import SWITCHING, RobustController
from ..conventions import SUBSYSTEMS
from ..errors import ConfigError, DesignError
from ..integrator import get_integrator
from ..linear.rc import DOUBLE_INTEGRATOR, DOUBLE_INTEGRATOR_INPUT, LinearRC
from ..reference_model import ClosedLoop
from ..reference_model.runner import initial_state
from ..scenario import Scenario, load_scenario, paper_scenario_path, register_controller_preset
from ..validation import number as _checked_number
from ..validation import under
from .ellipsoid_lmi import LmiDesign, design_lmi, ultimate_bound
from .options import (
    DesignOptions,
)
from .regular_form import paper_transformation, split_system
from .report import (
    report_dict,
)
from .sliding_bounds import (
    RIPPLE_FRACTION,
    STEP_SAFETY,
    chattering_ripple,
    disturbance_bounds_transformed,
    max_stable_rate,
    reach_time,
    reaching_rho,
    stability_radius,
    zeta_bound,
)
from .surface_filter import surface_gains

__all__ = [
    "CLOSED_LOOP_CHECK_DURATION",
    "SIGN_BAND_FACTOR",
    "STATE_SCALE_FLOOR",
    "RcDesign",
    "SubsystemDesign",
    "SubsystemDisturbance",
    "chattering_band",
    "check_options_against_step",
    "closed_loop_check",
    "design_rc",
    "design_report",
    "designed_rc",
    "filter_l1_norm",
    "initial_errors",
    "load_design_input",
    "reference_jumps",
    "state_scale",
    "subsystem_disturbance",
]

_MATCHED = DOUBLE_INTEGRATOR_INPUT
"""Input direction of a disturbance on a subsystem's acceleration row (error coordinates)."""


# --------------------------------------------------------------------------------------------
# Scenario-derived quantities
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SubsystemDisturbance:
    """Bound of the matched disturbance ``d`` on one subsystem's acceleration row.

    Attributes
    ----------
    bound : float
        ``d̄ >= |d(t)|`` (m/s² for z, rad/s² for the angles), margin included; ``δ1`` of eq 5
        in error coordinates (``ξ = [0, d]``).
    rate_bound_smooth : float
        Bound on ``|ḋ|`` from the smooth terms only (m/s³, rad/s³); jump terms excluded.
    jump_terms : tuple of str
        The terms that jump (infinite rate bound): Assumption 1's ``δ2`` does not exist.
    contributions : dict
        The parts of ``bound`` by source (channel or reference), before the margin.
    """

    bound: float
    rate_bound_smooth: float
    jump_terms: tuple[str, ...]
    contributions: dict


def _channel_gains(scenario: Scenario, subsystem: str) -> dict[str, float]:
    """Gain from each disturbance channel to the subsystem's acceleration row (eq 2)."""
    if subsystem == "z":
        # Eq 41-42: ū_z + d passes through the feedback linearisation, scaled by m/m_true.
        ratio = scenario.vehicle.mass / scenario.plant_vehicle.mass
        return {"accel_z": 1.0, "control_uz_bar": ratio}
    inv_inertia = np.linalg.inv(scenario.plant_vehicle.inertia_matrix)
    row = {"phi": 0, "theta": 1, "psi": 2}[subsystem]
    torques = ("control_tau_phi", "control_tau_theta", "control_tau_psi")
    gains = {f"accel_{subsystem}": 1.0}
    for j, ch in enumerate(torques):
        gains[ch] = abs(float(inv_inertia[row, j]))
    return gains


def _reference_samples(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) of every step of the run and the reference there (R_* layout)."""
    t = np.arange(scenario.n_steps + 1) * scenario.step
    return t, scenario.reference.evaluate(t)


def subsystem_disturbance(
    scenario: Scenario, subsystem: str, *, margin: float = 1.0
) -> SubsystemDisturbance:
    """The matched disturbance bound of ``subsystem`` under ``scenario`` (see module notes).

    Parameters
    ----------
    scenario : Scenario
        Its disturbances (scaled terms), true plant inertia and reference are used.
    subsystem : {"z", "phi", "theta", "psi"}
    margin : float
        Factor on the bound.

    Returns
    -------
    SubsystemDisturbance
    """
    if subsystem not in SUBSYSTEMS:
        raise ConfigError("subsystem", subsystem, f"must be one of {list(SUBSYSTEMS)}")
    gains = _channel_gains(scenario, subsystem)
    dist = scenario.disturbances
    contributions: dict[str, float] = {}
    rate = 0.0
    jumps = []
    for i, term in enumerate(dist.terms):
        # A force or torque term reaches its channels through the plant's mass and inertia.
        with under(f"disturbances.terms[{i}]", "disturbance"):
            parts = term.channel_gains(scenario.plant_vehicle)
        for channel, unit_gain in parts:
            g = gains.get(channel, 0.0)
            if g == 0.0:
                continue
            label = f"{type(term).__name__}({channel})[{i}]"
            k = g * dist.scale * abs(unit_gain)
            if not math.isfinite(term.bound()):  # Dryden gusts, a plug-in of unknown bound
                j = i - dist.preset_terms
                where = f"disturbances.terms[{j}]" if j >= 0 else f"disturbances term {i}"
                raise ConfigError(
                    where,
                    type(term).__name__,
                    f"has no bound on {channel}, which the {subsystem} subsystem reads: the RC "
                    "design and its certificate need a bounded disturbance there",
                )
            contributions[channel] = contributions.get(channel, 0.0) + k * term.bound()
            term_rate = term.rate_bound()
            if math.isfinite(term_rate):
                rate += k * term_rate
            else:
                jumps.append(label)
    if subsystem == "z":
        # A mass error leaves (m/m_true - 1)(g + ū_z) after eq 41; its gravity part is known.
        ratio = scenario.vehicle.mass / scenario.plant_vehicle.mass
        if ratio != 1.0:
            contributions["mass_uncertainty_gravity"] = abs(ratio - 1.0) * scenario.vehicle.gravity
    if subsystem in ("z", "psi"):
        _, ref = _reference_samples(scenario)
        col = R_AZ if subsystem == "z" else R_DDPSI
        contributions[f"reference_acceleration_{subsystem}"] = float(np.max(np.abs(ref[:, col])))
    bound = margin * sum(contributions.values())
    return SubsystemDisturbance(
        bound=bound,
        rate_bound_smooth=margin * rate,
        jump_terms=tuple(jumps),
        contributions=contributions,
    )


def initial_errors(scenario: Scenario) -> dict[str, tuple[float, float]]:
    """Tracking errors ``(e1, e2)`` of each subsystem at t = 0 under an RC.

    Read from the start-up of the reference model's closed loop
    (:meth:`rotorsmc.reference_model.ClosedLoop.start_up`), so the virtual references φ_ref,
    θ_ref (eq 47-48) are exactly those of a run (the compiled kernel is held to the reference
    model by tests/test_differential.py). Every RC starts with ``u(0) = 0`` (eq 14), so
    ``ū_z(0) = 0`` and the errors do not depend on the RC's gains.
    """
    loop = ClosedLoop(scenario.replace(controller=RobustController.paper()))
    loop.start_up(initial_state(scenario))
    errors = loop.initial_errors
    return {s: (float(errors[s][0]), float(errors[s][1])) for s in SUBSYSTEMS}


def reference_jumps(scenario: Scenario, subsystem: str) -> list[tuple[float, float]]:
    """``(t, Δ)`` of every jump of the subsystem's position reference (z or ψ), in SI units.

    A jump (Table 2's 0.2 m z steps, a Step reference) moves ``e1`` by ``-Δ`` and starts a new
    reaching phase; it is detected as a sample-to-sample change larger than what the
    reference's own velocity explains.
    """
    if subsystem not in ("z", "psi"):
        return []
    t, ref = _reference_samples(scenario)
    col = R_Z if subsystem == "z" else R_PSI
    vel = R_VZ if subsystem == "z" else R_DPSI
    d = np.diff(ref[:, col])
    allowed = 2.0 * scenario.step * np.maximum(np.abs(ref[:-1, vel]), np.abs(ref[1:, vel])) + 1e-9
    idx = np.nonzero(np.abs(d) > allowed)[0]
    return [(float(t[k + 1]), float(d[k])) for k in idx]


# --------------------------------------------------------------------------------------------
# Bounds of the sliding phase
# --------------------------------------------------------------------------------------------


def filter_l1_norm(K1: float, K2: float, K3: float) -> float:
    """``||h||₁`` of ``h`` = impulse response of ``K3 s / (K3 s² + K1 s + K2)`` (eq 36).

    ``h = ġ`` with ``g`` the impulse response of ``1/(s² + a s + b)``, ``a = K1/K3``,
    ``b = K2/K3`` (``g(0) = 0``, ``g(∞) = 0``), so ``||h||₁`` is the total variation of ``g``,
    twice the sum of ``|g|`` at its extrema. Closed forms: underdamped (roots ``σ ± jω_d``,
    ``ωn = sqrt(b)``): extrema at ``t_k = (atan2(ω_d, -σ) + kπ)/ω_d`` with
    ``|g(t_k)| = e^{σ t_k}/ωn``, a geometric series; otherwise a single maximum of
    ``g = (e^{s1 t} - e^{s2 t})/(s1 - s2)`` (``t e^{s t}`` when critical): ``2/(e ωn)`` for
    ζ = 1. It bounds ``sup |φ|`` per unit of ``sup |w|`` in the sliding phase.

    Parameters
    ----------
    K1, K2, K3 : float
        Surface gains (> 0).

    Returns
    -------
    float
        ``||h||₁``, s (per unit of w: φ is in w's units times seconds).
    """
    for name, v in (("K1", K1), ("K2", K2), ("K3", K3)):
        _checked_number(name, v, positive=True)
    a, b = K1 / K3, K2 / K3
    wn = math.sqrt(b)
    disc = a * a - 4.0 * b
    if disc < -1e-12 * a * a:
        sigma = -0.5 * a
        wd = 0.5 * math.sqrt(-disc)
        t0 = math.atan2(wd, -sigma) / wd
        return 2.0 * math.exp(sigma * t0) / (wn * (1.0 - math.exp(sigma * math.pi / wd)))
    if abs(disc) <= 1e-12 * a * a:
        return 2.0 / (math.e * wn)
    s1 = 0.5 * (-a + math.sqrt(disc))
    s2 = 0.5 * (-a - math.sqrt(disc))
    t_max = math.log(s2 / s1) / (s1 - s2)
    return 2.0 * (math.exp(s1 * t_max) - math.exp(s2 * t_max)) / (s1 - s2)


SIGN_BAND_FACTOR = MappingProxyType({"euler": 1.0, "bs3": 19.0 / 18.0, "rk4": 2.0})
"""Factor c of the sign-switching band ``c h (ρ + χ̄)`` per integrator (see chattering_band)."""


def chattering_band(
    switching: str,
    rho: float,
    chi: float,
    step: float,
    boundary_layer: float,
    integrator: str = "bs3",
) -> float:
    """Band ``|Φ| <= Φ_band`` kept after the reaching phase (surface units).

    ``Φ̇ = -ρ sw(Φ) + χ`` with ``|χ| <= χ̄ < ρ``; write ``B = ρ + χ̄`` and ``α1 = ρ - χ̄``.

    * ``sign`` with a fixed step ``h``: each stage derivative lies in ``[-B, -α1]`` where the
      stage value is positive and in ``[α1, B]`` where it is negative, so a step moves Φ by at
      most ``h B`` and the first step across zero lands within ``h B``. Euler then keeps
      ``|Φ| <= h B``. For BS3 (weights 2/9, 1/3, 4/9 at c = 0, 1/2, 3/4), starting from
      ``0 < Φ_k <= h B``: a positive second stage needs ``Φ_k < h|f1|/2``, giving
      ``Φ_{k+1} < h|f1|/2 - 2h|f1|/9 + 7hB/9 <= (19/18) h B``; a positive third stage alone
      gives at most ``(31/36) h B``; otherwise Φ decreases; and from ``(h B, (19/18) h B]``
      every stage is on the same side. So ``|Φ| <= (19/18) h B`` is invariant. For RK4 the
      factor 2 is an estimate, not derived (:data:`SIGN_BAND_FACTOR`).
    * ``sat(Φ/ε)``: Φ settles where ``ρ Φ/ε = χ``, ``|Φ| <= ε χ̄/ρ``; ``tanh``:
      ``|Φ| <= ε atanh(χ̄/ρ)`` (continuous time; infinite when ``ρ <= χ̄``).
    """
    if switching == "sign":
        factor = SIGN_BAND_FACTOR.get(integrator)
        if factor is None:
            raise ConfigError("integrator", integrator, f"must be one of {list(SIGN_BAND_FACTOR)}")
        return factor * step * (rho + chi)
    if rho <= chi:
        return math.inf
    if switching == "saturation":
        return boundary_layer * chi / rho
    if switching == "tanh":
        return boundary_layer * math.atanh(chi / rho)
    raise ConfigError("switching", switching, f"must be one of {list(SWITCHING)}")


# --------------------------------------------------------------------------------------------
# Design sanity: what the scenario's step and integrator can realise (module notes)
# --------------------------------------------------------------------------------------------

STATE_SCALE_FLOOR = MappingProxyType({"z": 0.01, "phi": 0.01, "theta": 0.01, "psi": 0.01})
"""Smallest e1 scale of each subsystem (m for z, rad for the angles): 1 cm, 0.57°, the size
below which a scenario is taken to ask for no particular error (a hover started on its
reference), so that its chattering is still judged against something."""

CLOSED_LOOP_CHECK_DURATION = 2.0
"""Simulated seconds of the closed-loop check of a designed RC (:func:`closed_loop_check`)."""


class _Shown(float):
    """A float that an error message shows as ``1e+12`` rather than ``1000000000000.0``."""

    def __repr__(self) -> str:
        return format(float(self), "g")


def _step_context(scenario: Scenario) -> tuple[float, str, float]:
    """``(h, integrator name, its stability radius on the negative real axis)``."""
    name = get_integrator(scenario.integrator).name
    return scenario.step, name, stability_radius(-1.0, name)


def check_options_against_step(scenario: Scenario, options: DesignOptions) -> None:
    """Refuse (ConfigError, one line) a pole bound or surface filter beyond the step.

    Every z1 pole lies in ``[-pole_bound, 0)`` and the filter roots are
    ``ωn (-ζ ± sqrt(ζ² - 1))``: each ``|λ|`` must be at most
    :func:`rotorsmc.design.sliding_bounds.max_stable_rate` along its direction (module notes).
    """
    h, name, radius = _step_context(scenario)
    for s in SUBSYSTEMS:
        p = options.pole_bound[s]
        p_max = max_stable_rate(-1.0, h, name)
        if p > p_max:
            raise ConfigError(
                f"design.pole_bound.{s}",
                _Shown(p),
                f"gives a z1 pole of -{p:.4g} rad/s, beyond what a step of {h:g} s can "
                f"integrate (|λ h| <= {STEP_SAFETY * radius:.3g} for {name}: "
                f"{STEP_SAFETY:g} of its stability limit {radius:.4g}); choose at most "
                f"{math.floor(p_max):d} rad/s (or a smaller simulation.step)",
            )
        wn, zeta = options.natural_frequency[s], options.damping[s]
        if zeta < 1.0:
            roots = [complex(-zeta, math.sqrt(1.0 - zeta * zeta))]
        else:
            roots = [complex(-zeta - math.sqrt(zeta * zeta - 1.0), 0.0)]
        wn_max = min(max_stable_rate(r, h, name) / abs(r) for r in roots)
        if wn > wn_max:
            root = roots[0] * wn
            shown = f"{root.real:.4g} ± {abs(root.imag):.4g}j" if root.imag else f"{root.real:.4g}"
            raise ConfigError(
                f"design.natural_frequency.{s}",
                _Shown(wn),
                f"with damping {zeta:g} puts a surface-filter root at {shown} rad/s, beyond "
                f"what a step of {h:g} s can integrate with {name} ({STEP_SAFETY:g} of its "
                f"stability region); choose at most {wn_max:.4g} rad/s (or a smaller "
                "simulation.step)",
            )


def state_scale(
    scenario: Scenario, subsystem: str, e0: tuple[float, float], pole: float
) -> tuple[float, float]:
    """The size of the errors ``(e1, e2)`` of ``subsystem`` that ``scenario`` asks the RC to
    remove: e1 (m or rad) the largest of ``|e1(0)|`` and the reference jumps, at least
    :data:`STATE_SCALE_FLOOR`; e2 (m/s or rad/s) the largest of ``|e2(0)|``, ``pole`` (the z1
    rate, 1/s) times the e1 scale (the speed at which the sliding phase removes such an
    error) and, for z and ψ, the reference's largest speed (a speed error at its start)."""
    e1 = [abs(e0[0]), STATE_SCALE_FLOOR[subsystem]]
    e1 += [abs(d) for _, d in reference_jumps(scenario, subsystem)]
    e2 = [abs(e0[1])]
    if subsystem in ("z", "psi"):
        _, ref = _reference_samples(scenario)
        e2.append(float(np.max(np.abs(ref[:, R_VZ if subsystem == "z" else R_DPSI]))))
    s1 = max(e1)
    return s1, max(*e2, abs(pole) * s1)


def _discrete_band(switching, rho, chi, step, boundary_layer, integrator) -> float:
    """The band the step realises: the sign band also for a boundary layer the step cannot
    resolve (its pole ``ρ/ε`` beyond the stability radius: Φ then jumps across the layer)."""
    band = chattering_band(switching, rho, chi, step, boundary_layer, integrator)
    if switching != "sign" and rho * step / boundary_layer > stability_radius(-1.0, integrator):
        band = max(band, chattering_band("sign", rho, chi, step, boundary_layer, integrator))
    return band


def _check_subsystem_step(scenario, s, options, rc, e0, alpha1, chi, rho, biggest) -> dict:
    """The step checks of one designed subsystem (module notes); the ``step_check`` entry."""
    h, name, radius = _step_context(scenario)
    A12 = float(rc.system.A12[0, 0])
    R = float(rc.R[0, 0])
    K3 = float(rc.K3[0])
    lam_max = max_stable_rate(-1.0, h, name)
    pole = float(np.max(np.abs(rc.z1_poles())))
    r_max = lam_max / abs(A12) if A12 != 0.0 else math.inf
    if pole > lam_max:
        raise DesignError(
            f"RC design of subsystem '{s}': R = {R:.4g} puts the z1 pole at -{pole:.4g} "
            f"rad/s, beyond what a step of {h:g} s can integrate (|λ h| <= "
            f"{STEP_SAFETY * radius:.3g} for {name}, i.e. |R| <= {r_max:.4g}); lower "
            f"design.pole_bound.{s} (now {options.pole_bound[s]:g})"
        )
    band = _discrete_band(options.switching, rho, chi, h, options.boundary_layer, name)
    ripple = chattering_ripple(band, K3, h, A12, R, rc.T)
    scale = state_scale(scenario, s, e0, pole)
    entry = {
        "step": h,
        "integrator": name,
        "stability_radius": radius,
        "step_safety": STEP_SAFETY,
        "max_pole": lam_max,
        "max_abs_R": r_max,
        "pole_times_step": pole * h,
        "largest_eigenvalue_times_step": float(np.max(np.abs(rc.closed_loop_eigenvalues()))) * h,
        "discrete_band": band,
        "ripple_e1": ripple[0],
        "ripple_e2": ripple[1],
        "state_scale_e1": scale[0],
        "state_scale_e2": scale[1],
        "ripple_fraction": RIPPLE_FRACTION,
    }
    worst = max((0, 1), key=lambda i: ripple[i] / scale[i])
    if ripple[worst] <= RIPPLE_FRACTION * scale[worst]:
        return entry
    # The ripple is linear in the band, and the sign band in ρ + χ̄ = α1 + 2 χ̄.
    shrink = RIPPLE_FRACTION * scale[worst] / ripple[worst]
    a1_max = shrink * (alpha1 + 2.0 * chi) - 2.0 * chi
    unit = ("m", "m/s") if s == "z" else ("rad", "rad/s")
    what = (
        f"gives ρ = {rho:.4g} for subsystem '{s}', whose chattering band |Φ| <= {band:.3g} "
        f"at a step of {h:g} s ({name}) ripples e{worst + 1} by ~{ripple[worst]:.3g} "
        f"{unit[worst]} a step, more than {RIPPLE_FRACTION:g} of its state scale "
        f"{scale[worst]:.3g} {unit[worst]}"
    )
    if a1_max <= 0.0:
        eps_min = rho * h / radius
        if options.switching != "sign":
            raise ConfigError(
                "design.boundary_layer",
                _Shown(options.boundary_layer),
                f"{what}: the layer is thinner than the step resolves (ρ h/ε = "
                f"{rho * h / options.boundary_layer:.3g} > {radius:.4g}); choose at least "
                f"{eps_min:.3g} (or a smaller simulation.step)",
            )
        raise ConfigError(
            "design.switching",
            options.switching,
            f"{what}: the disturbance term chi = {chi:.4g} alone is too large for this step; "
            "use a boundary layer (design.switching = 'saturation', design.boundary_layer "
            f">= {eps_min:.3g}), a smaller simulation.step or a smaller "
            "design.disturbance_margin",
        )
    if (options.alpha1 is not None and s in options.alpha1) or biggest <= 0.0:
        raise ConfigError(
            f"design.alpha1.{s}", _Shown(alpha1), f"{what}; choose at most {a1_max:.4g}"
        )
    if options.alpha1_fraction * chi > a1_max:
        raise ConfigError(
            "design.alpha1_fraction",
            _Shown(options.alpha1_fraction),
            f"{what}; choose at most {a1_max / chi:.3g}",
        )
    raise ConfigError(
        "design.reach_time_target",
        _Shown(options.reach_time_target),
        f"{what}; choose at least {biggest / a1_max:.3g} s",
    )


def closed_loop_check(
    scenario: Scenario, controller, *, duration: float = CLOSED_LOOP_CHECK_DURATION
) -> dict:
    """Fly the first ``duration`` s of ``scenario`` with ``controller`` (metrics only).

    Returns the ``closed_loop_check`` entry of ``design.json``: ``duration_s``, ``status``,
    ``passed`` (the run completed), ``message``, ``t_end`` and ``iae`` of that stretch.
    """
    from ..simulation import simulate  # the simulator is not needed to design

    t = min(float(duration), scenario.duration)
    result = simulate(scenario.replace(controller=controller, duration=t, log_every=0))
    return {
        "duration_s": t,
        "status": result.status,
        "passed": result.status == "completed",
        "message": result.message,
        "t_end": float(result.t_end),
        "iae": float(result.metrics["iae"]),
    }


# --------------------------------------------------------------------------------------------
# The design
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SubsystemDesign:
    """The designed RC of one subsystem and what it guarantees.

    Attributes
    ----------
    name : str
    rc : LinearRC
        The controller in general form (error coordinates ``x = e``).
    lmi : LmiDesign
        The attractive-ellipsoid solution (X, Y, R, α2, ε, status, ...).
    pole_bound, natural_frequency, damping : float
        rad/s, rad/s, 1.
    disturbance : SubsystemDisturbance
    initial_error : tuple of float
        ``(e1, e2)`` at t = 0.
    Phi0 : float
        Surface at t = 0 (surface units).
    jumps : tuple
        ``(t, Δ, ΔΦ)`` for every reference jump.
    alpha1, chi_bound, rho, rho_eq19 : float
        Reaching margin, disturbance term, chosen ρ, and eq 19-20's unstructured ρ
        (surface units per second).
    delta3, delta4 : float
        Eq 18's ``||T|| δ1`` and ``||T|| δ2`` (δ2 from the smooth terms only).
    chattering_band, delta6, zeta_bar, ultimate_bound : float
        Sliding-phase bounds (surface units; φ units; z1 units per second; z1 units).
    zeta_bar_eq28, ultimate_bound_eq28 : float
        The same from eq 28-29 as printed (for comparison).
    reach_time : float
        ``|Φ(0)|/α1``, s.
    step_check : dict
        What the scenario's step realises of it (module notes, "Design sanity"): the largest
        pole and ``|R|`` the step allows, ``|λ h|``, the discrete band and the ripple of
        ``(e1, e2)`` against the state scale.
    """

    name: str
    rc: LinearRC
    lmi: LmiDesign
    pole_bound: float
    natural_frequency: float
    damping: float
    disturbance: SubsystemDisturbance
    initial_error: tuple[float, float]
    Phi0: float
    jumps: tuple
    alpha1: float
    chi_bound: float
    rho: float
    rho_eq19: float
    delta3: float
    delta4: float
    chattering_band: float
    delta6: float
    zeta_bar: float
    ultimate_bound: float
    zeta_bar_eq28: float
    ultimate_bound_eq28: float
    reach_time: float
    step_check: dict = dataclasses.field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class RcDesign:
    """A designed :class:`~rotorsmc.controllers.RobustController` with its design data."""

    controller: RobustController
    subsystems: MappingProxyType
    options: DesignOptions
    scenario_name: str
    closed_loop_check: dict | None = None
    """The :func:`closed_loop_check` run (:meth:`with_closed_loop_check`), if made."""

    def report(self) -> dict:
        """The ``design.json`` content (see :func:`design_report`)."""
        return report_dict(self)

    def with_closed_loop_check(
        self, scenario: Scenario, *, duration: float = CLOSED_LOOP_CHECK_DURATION
    ) -> RcDesign:
        """This design with its :func:`closed_loop_check` on ``scenario`` (the one it was
        designed for); raises DesignError (one line) if that run does not complete."""
        check = closed_loop_check(scenario, self.controller, duration=duration)
        if not check["passed"]:
            raise DesignError(
                f"closed-loop check of the RC designed for scenario '{scenario.name}': its "
                f"first {check['duration_s']:g} s {check['message']}; the design passed the "
                f"step checks (step {scenario.step:g} s, {scenario.integrator}), so look at "
                "the disturbance bounds (design.disturbance_margin) and the [design] options"
            )
        return dataclasses.replace(self, closed_loop_check=check)


def _design_subsystem(
    scenario: Scenario,
    s: str,
    options: DesignOptions,
    e0: tuple[float, float],
) -> SubsystemDesign:
    b = scenario.vehicle.input_gains[s]
    B = np.array([[0.0], [b]])
    T = paper_transformation(s)
    h = options.pole_bound[s]
    # Step 1-2: eq 7, 13, 30, 38. A DesignError names the subsystem and keeps the status.
    ts = split_system(DOUBLE_INTEGRATOR, B, T)
    try:
        lmi = design_lmi(
            ts.A11, ts.A12, pole_bound=h, alpha2=options.alpha2, epsilon=options.epsilon
        )
    except DesignError as exc:
        text = str(exc)
        if exc.status is not None:
            text = text.removesuffix(f" (solver status: {exc.status})")
        raise DesignError(
            f"RC design of subsystem '{s}' (pole_bound = {h:g} rad/s"
            f"{'' if options.alpha2 is None else f', alpha2 = {options.alpha2:g}'}"
            f"): {text}",
            status=exc.status,
        ) from None
    # Step 3: eq 36-37.
    wn, zeta = options.natural_frequency[s], options.damping[s]
    K = surface_gains(wn, zeta, options.K3[s])
    rc0 = LinearRC.build(DOUBLE_INTEGRATOR, B, T=T, R=lmi.R, K1=K.K1, K2=K.K2, K3=K.K3)
    # Step 4: eq 17-20 with the scenario's matched disturbance.
    dist = subsystem_disturbance(scenario, s, margin=options.disturbance_margin)
    chi = float(rc0.chi_bound(_MATCHED, [dist.bound])[0])
    _, Phi0_arr, _, _ = rc0.law_terms(np.array(e0), [0.0], [0.0])
    Phi0 = float(Phi0_arr[0])
    jumps = []
    for t_jump, size in reference_jumps(scenario, s):
        # e1 = x - x_ref moves by -Δ; Φ is linear in (e, ∫φ, u).
        _, dPhi, _, _ = rc0.law_terms(np.array([-size, 0.0]), [0.0], [0.0])
        jumps.append((t_jump, size, float(dPhi[0])))
    biggest = max([abs(Phi0)] + [abs(j[2]) for j in jumps])
    if options.alpha1 is not None and s in options.alpha1:
        alpha1 = options.alpha1[s]
    else:
        alpha1 = max(biggest / options.reach_time_target, options.alpha1_fraction * chi)
        if alpha1 <= 0.0:
            alpha1 = float(K.K3 * abs(ts.B2[0, 0]))
    delta3, delta4 = disturbance_bounds_transformed(T, dist.bound, dist.rate_bound_smooth)
    rho_eq19 = float(reaching_rho(K.K1, K.K3, lmi.R, rc0.Q1, rc0.Q2, alpha1, delta3, delta4)[0])
    rho = alpha1 + chi if options.reaching_bound == "matched" else rho_eq19
    rc = dataclasses.replace(
        rc0,
        rho=np.array([rho]),
        law=options.law,
        switching=options.switching,
        boundary_layer=options.boundary_layer,
    )
    # Step 5: the sliding-phase bounds (module notes) and eq 29-34.
    band = chattering_band(
        options.switching,
        rho,
        chi,
        scenario.step,
        options.boundary_layer,
        get_integrator(scenario.integrator).name,
    )
    step_check = _check_subsystem_step(scenario, s, options, rc, e0, alpha1, chi, rho, biggest)
    l1_w = filter_l1_norm(K.K1, K.K2, K.K3)
    w_bar = float(np.abs(np.hstack([rc.R, np.eye(1)]) @ T @ _MATCHED)[0, 0] * dist.bound)
    delta6 = l1_w * w_bar + (l1_w / K.K3) * band
    xi1_bar = float(np.abs(T[:1] @ _MATCHED)[0, 0] * dist.bound)
    zeta_bar = float(np.linalg.norm(ts.A12, 2)) * delta6 + xi1_bar
    bound = (
        ultimate_bound(lmi.X, lmi.epsilon, lmi.alpha2, zeta_bar)
        if math.isfinite(zeta_bar)
        else math.inf
    )
    zb28 = zeta_bound(K.K1, K.K2, K.K3, lmi.R, rc.Q1, rc.Q2, ts.A12, delta3, delta4, rho)
    bound28 = ultimate_bound(lmi.X, lmi.epsilon, lmi.alpha2, zb28.zeta_bar)
    return SubsystemDesign(
        name=s,
        rc=rc,
        lmi=lmi,
        pole_bound=h,
        natural_frequency=wn,
        damping=zeta,
        disturbance=dist,
        initial_error=e0,
        Phi0=Phi0,
        jumps=tuple(jumps),
        alpha1=alpha1,
        chi_bound=chi,
        rho=rho,
        rho_eq19=rho_eq19,
        delta3=delta3,
        delta4=delta4,
        chattering_band=band,
        delta6=delta6,
        zeta_bar=zeta_bar,
        ultimate_bound=bound,
        zeta_bar_eq28=zb28.zeta_bar,
        ultimate_bound_eq28=bound28,
        reach_time=reach_time([Phi0], alpha1) if alpha1 > 0 else math.inf,
        step_check=step_check,
    )


def design_rc(
    scenario: Scenario,
    options: DesignOptions | None = None,
    *,
    check_closed_loop: bool = False,
    **kwargs,
) -> RcDesign:
    """Design the RC for ``scenario`` (steps 1-5 of the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Nominal vehicle (input gains), true plant (disturbance map), disturbances, reference,
        initial state and step are used.
    options : DesignOptions, optional
        All choices; keyword arguments (the fields of :class:`DesignOptions`) override them.
    check_closed_loop : bool
        Also fly the first :data:`CLOSED_LOOP_CHECK_DURATION` s of ``scenario`` with the
        designed RC and refuse the design if that run does not complete
        (:meth:`RcDesign.with_closed_loop_check`: ``.closed_loop_check`` of the result, and
        ``closed_loop_check`` in its report; ``rotorsmc design`` checks before it reports
        success).

    Returns
    -------
    RcDesign
        ``.controller`` (preset "designed") and ``.subsystems[s]`` (:class:`SubsystemDesign`).

    Raises
    ------
    DesignError
        If the LMI of a subsystem has no solution (e.g. ``alpha2 >= 2 pole_bound``); the
        message names the subsystem and the solver status. Also if the LMI's R puts a z1 pole
        beyond the step, or the closed-loop check does not complete.
    ConfigError
        On a bad option, also one the scenario's step cannot realise (module notes, "Design
        sanity": a pole bound, a surface filter or a ρ beyond the step), naming the option
        and the value to choose.
    """
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a rotorsmc Scenario")
    names = [f.name for f in dataclasses.fields(DesignOptions)]
    for k, v in kwargs.items():
        if k not in names:
            raise ConfigError(f"design.{k}", v, f"unknown option; valid: {', '.join(names)}")
    if options is None and scenario.design is not None:
        options = scenario.design  # the scenario file's [design] table
    if options is None:
        options = DesignOptions(**kwargs)
    elif kwargs:
        # A partial per-subsystem override keeps the other subsystems of ``options``.
        merged = {
            k: {**getattr(options, k), **v}
            if isinstance(v, Mapping) and isinstance(getattr(options, k), Mapping)
            else v
            for k, v in kwargs.items()
        }
        options = dataclasses.replace(options, **merged)
    check_options_against_step(scenario, options)
    e0 = initial_errors(scenario)
    subs = {s: _design_subsystem(scenario, s, options, e0[s]) for s in SUBSYSTEMS}
    controller = RobustController(
        subsystems={s: d.rc.to_subsystem() for s, d in subs.items()},
        law=options.law,
        switching=options.switching,
        boundary_layer=options.boundary_layer,
        preset="designed",
    )
    design = RcDesign(
        controller=controller,
        subsystems=MappingProxyType(subs),
        options=options,
        scenario_name=scenario.name,
    )
    return design.with_closed_loop_check(scenario) if check_closed_loop else design


def designed_rc(scenario: Scenario, **kwargs) -> RobustController:
    """The designed RC for ``scenario`` (``preset="designed"``); see :func:`design_rc`.

    Keyword arguments are the fields of :class:`DesignOptions`, e.g.
    ``designed_rc(s, pole_bound={"theta": 4.0}, natural_frequency=10.0, damping=0.9)``.
    """
    return design_rc(scenario, **kwargs).controller


def design_report(scenario: Scenario, **kwargs) -> dict:
    """The design of :func:`design_rc` as a JSON-ready dict (the ``design.json`` content).

    For each subsystem ``z, phi, theta, psi`` (top-level keys) the contract keys ``R, X,
    alpha2, epsilon, lmi_max_eigenvalue, surface_roots, ultimate_bound, reach_time, rho``, and
    the rest of the design (T, Y, P, pole bound, z1 poles, K1..K3, δ1..δ4, α1, χ̄, the
    unstructured eq 19-20 ρ, the chattering band, δ6, ζ̄, eq 28's bound, reference jumps) and
    ``paper``: the paper's preset checked on the same scenario (its LMI point's eigenvalues,
    the optimum X for its R against the printed 1.319e4, its surface roots, its ρ against the
    disturbance term χ̄). Also ``scenario``, ``options`` and ``notes``.
    """
    return design_rc(scenario, **kwargs).report()


# --------------------------------------------------------------------------------------------
# Scenario input
# --------------------------------------------------------------------------------------------


def load_design_input(path: str | Path | None) -> tuple[Scenario, DesignOptions]:
    """A scenario and design options from a TOML file (default: the paper's scenario).

    The file is a scenario file that may carry a ``[design]`` table with the fields of
    :class:`DesignOptions` (per-subsystem values as sub-tables), e.g.
    ``[design.pole_bound] theta = 4.0``; ``rotorsmc simulate`` reads the same table for the
    ``rc-designed`` controller.
    """
    scenario = load_scenario(paper_scenario_path() if path is None else Path(path))
    return scenario, scenario.design if scenario.design is not None else DesignOptions()


# The "rc-designed" preset: ``Scenario.with_controller("rc-designed")`` and a scenario file's
# ``[controller] kind = "rc", preset = "designed"`` design the RC for that scenario. Registered
# here, not in scenario.py, so that scenario.py does not import the design pipeline
# (rotorsmc/__init__.py imports this module, so the preset is always there).
# Replaces the stand-in of rotorsmc.design.preset (which imports this module on first use, so
# that `import rotorsmc` does not load scipy).
register_controller_preset("rc-designed", designed_rc, replace=True)
