"""The RC's certificate: what the attractive-ellipsoid design promises a flight (eq 25-34).

A :class:`SubsystemCertificate` holds, for one subsystem, everything a flight can be checked
against (docs/verify.md; the readings are docs/paper-notes.md, V1-V6):

* **the reaching claim** (Proposition 2, eq 17-25, with D6): while ``|χ| <= χ̄`` the surface
  ``Φ`` reaches zero within ``t_r = ||Φ(t0)|| / α1`` after ``t0`` (the start and every jump of
  the reference), ``α1 = min_i(ρ_i - χ̄_i)`` the margin the gains give (eq 19-20); in discrete
  time it stays within the chattering band (:func:`rotorsmc.design.pipeline.chattering_band`);
* **the assumption** of Proposition 3 (eq 29): ``||ζ(t)|| <= ζ̄`` in the sliding phase,
  ``ζ = 𝒜12 φ + ξ̄1`` (the rest of ``ż1`` once ``z1``'s own term is removed);
* **the bound** (eq 31-34, with D5): under the assumption on ``[t_s, t]``,
  ``z1ᵀ P z1 <= L + (V2(t_s) - L) e^{-α2 (t - t_s)}`` with the ellipsoid's level
  ``L = ε ζ̄² / α2`` (``β/α2`` of eq 12 and 31), and the ultimate bound
  ``||z1|| <= b = sqrt(L λmax(P⁻¹)) = ζ̄ sqrt(λmax(ε X)/α2)``.

The certificate of an RC is derived from its gains, an LMI point ``(X, α2, ε)`` and a bound of
the disturbance (:func:`certificate_for_linear_rc`, general in dimension); for the hexarotor
subsystems :func:`certificate_for_subsystem` takes the scenario's matched disturbance bound
(:func:`rotorsmc.design.pipeline.subsystem_disturbance`), exactly as the design does, so that the
designed RC's certificate repeats ``design.json`` (``ultimate_bound``, ``reach_time``,
``zeta_bar``, ``chattering_band``, the reach time after each jump; tested).
:func:`flight_certificates` picks the LMI point by preset: the design's for ``rc-designed``,
the paper's printed point (eq 52) for ``rc-paper``, the optimum of eq 38 for the RC's own R
otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..controllers import RobustController
from ..conventions import SUBSYSTEMS
from ..errors import ConfigError
from ..integrator import get_integrator
from ..linear.rc import DOUBLE_INTEGRATOR_INPUT, LinearRC

__all__ = [
    "CertificateJump",
    "SubsystemCertificate",
    "certificate_for_linear_rc",
    "certificate_for_subsystem",
    "certificates_from_design",
    "flight_certificates",
]


@dataclass(frozen=True)
class CertificateJump:
    """A jump of the reference that starts a new reaching phase (designed for it).

    Attributes
    ----------
    time : float
        s.
    size : float
        Jump of the position reference (m for z, rad for ψ).
    surface_jump : float
        ``ΔΦ`` it causes (surface units).
    reach_time : float
        ``|ΔΦ| / α1``, s (``inf`` when reaching is not certified).
    """

    time: float
    size: float
    surface_jump: float
    reach_time: float


@dataclass(frozen=True, eq=False)
class SubsystemCertificate:
    """What an RC promises one subsystem (see the module notes).

    Attributes
    ----------
    name : str
        Subsystem (``z``, ``phi``, ``theta``, ``psi``, or a user's label).
    source : str
        Where the LMI point came from: ``designed``, ``paper`` (eq 52) or ``optimal-X``.
    T : ndarray, shape (n, n)
        ``z = T x`` (eq 6, 50).
    A11, A12 : ndarray
        Blocks of eq 13, shapes ``(r, r)``, ``(r, m)``, 1/s (and z1 per z2 unit).
    R : ndarray, shape (m, r)
        Adjoint gain of eq 8.
    P : ndarray, shape (r, r)
        ``X⁻¹``, the matrix of ``V2 = z1ᵀ P z1`` (Proposition 3), 1/z1².
    alpha2, epsilon : float
        α2 (1/s) and ε of eq 30.
    zeta_bar : float
        ``ζ̄``, bound of ``||ζ||`` assumed in the sliding phase (eq 29), z1 units per second.
    chattering_band : float
        ``|Φ|`` the discrete sliding mode keeps after reaching (surface units).
    alpha1 : float
        ``min_i(ρ_i - χ̄_i)``, the reaching margin (surface units per second); ``<= 0``: the
        reaching is not certified (the paper's ρ, docs/paper-notes.md, C7).
    rho, chi_bound : float
        Largest ρ_i and χ̄_i (surface units per second).
    Phi0 : float
        ``||Φ(0)||`` from the initial state (surface units).
    reach_time : float
        ``||Φ(0)|| / α1`` (eq 25, D6), s; ``inf`` when not certified.
    jumps : tuple of CertificateJump
        The reference jumps the certificate knows (Table 2's z steps).
    disturbance_bound : float
        ``d̄`` the certificate was derived with (state units per s², margin included).
    disturbance_scaled : float
        The part of ``d̄`` that scales with the scenario's ``[disturbances] scale`` (the rest,
        such as ``sup |z̈_ref|``, does not).
    zeta_bar_slope : float
        ``dζ̄/ds`` for a disturbance scale ``s`` (:meth:`zeta_bar_at_scale`).
    bound_factor : float
        1 for the certificate as derived. A deliberately wrong certificate (the tests plant
        0.5) multiplies the ultimate bound, i.e. the level by its square.
    """

    name: str
    source: str
    T: np.ndarray
    A11: np.ndarray
    A12: np.ndarray
    R: np.ndarray
    P: np.ndarray
    alpha2: float
    epsilon: float
    zeta_bar: float
    chattering_band: float
    alpha1: float
    rho: float
    chi_bound: float
    Phi0: float
    reach_time: float
    jumps: tuple[CertificateJump, ...] = ()
    disturbance_bound: float = math.nan
    disturbance_scaled: float = math.nan
    zeta_bar_slope: float = 0.0
    bound_factor: float = 1.0

    @property
    def z1_matrix(self) -> np.ndarray:
        """``𝒜11 - 𝒜12 R``, the z1 dynamics of eq 29, 1/s."""
        return self.A11 - self.A12 @ self.R

    @property
    def level(self) -> float:
        """``L = ε ζ̄² / α2`` (β/α2 of eq 31 with D5), times ``bound_factor²``."""
        return self.bound_factor**2 * self.epsilon * self.zeta_bar**2 / self.alpha2

    @property
    def ultimate_bound(self) -> float:
        """``b = sqrt(L λmax(P⁻¹))`` on ``||z1||`` (eq 32 corrected), z1 units."""
        lam = float(np.linalg.eigvalsh(np.linalg.inv(self.P))[-1])
        return math.sqrt(self.level * lam)

    @property
    def reaching_certified(self) -> bool:
        """Whether the gains give a positive reaching margin (``α1 > 0``)."""
        return self.alpha1 > 0.0

    def predicted_reach(self, surface: float) -> float:
        """``||Φ(t0)|| / α1`` (eq 25), s; ``inf`` when reaching is not certified."""
        return abs(surface) / self.alpha1 if self.alpha1 > 0.0 else math.inf

    def with_bound_scaled(self, factor: float) -> SubsystemCertificate:
        """The same certificate with its bound multiplied by ``factor`` (a wrong one for tests)."""
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise ConfigError("factor", factor, "must be a finite number > 0")
        return dataclasses.replace(self, bound_factor=self.bound_factor * float(factor))

    def zeta_bar_at_scale(self, scale: float) -> float:
        """The a-priori ``ζ̄`` under the disturbances multiplied by ``scale`` (the design's is
        ``scale = 1``): ``ζ̄`` is affine in ``d̄`` (module notes) and only
        ``disturbance_scaled`` of ``d̄`` scales, so ``ζ̄(s) = ζ̄ + (s - 1) zeta_bar_slope``."""
        return self.zeta_bar + (float(scale) - 1.0) * self.zeta_bar_slope

    def as_dict(self) -> dict:
        """JSON-ready summary."""

        def fin(v: float):
            return float(v) if math.isfinite(v) else None

        return {
            "name": self.name,
            "source": self.source,
            "alpha2": self.alpha2,
            "epsilon": self.epsilon,
            "P": np.atleast_2d(self.P).tolist(),
            "R": np.atleast_2d(self.R).tolist(),
            "z1_poles": [float(v.real) for v in np.linalg.eigvals(self.z1_matrix)],
            "zeta_bar": self.zeta_bar,
            "level": self.level,
            "ultimate_bound": self.ultimate_bound,
            "bound_factor": self.bound_factor,
            "chattering_band": self.chattering_band,
            "alpha1": self.alpha1,
            "rho": self.rho,
            "chi_bound": self.chi_bound,
            "reaching_certified": self.reaching_certified,
            "Phi0": self.Phi0,
            "reach_time": fin(self.reach_time),
            "jumps": [
                {
                    "time": j.time,
                    "size": j.size,
                    "surface_jump": j.surface_jump,
                    "reach_time": fin(j.reach_time),
                }
                for j in self.jumps
            ],
            "disturbance_bound": fin(self.disturbance_bound),
            "disturbance_scaled": fin(self.disturbance_scaled),
            "zeta_bar_slope": self.zeta_bar_slope,
        }


def certificate_for_linear_rc(
    rc: LinearRC,
    *,
    X: object,
    alpha2: float,
    epsilon: float,
    E: object,
    w_bound: object,
    step: float,
    x0: object,
    integrator: str = "bs3",
    name: str = "linear",
    source: str = "given",
    jumps: tuple = (),
) -> SubsystemCertificate:
    """The certificate of a general RC for ``ẋ = A x + B u + E w``, ``|w_j| <= w̄_j``.

    Parameters
    ----------
    rc : LinearRC
        Gains, plant and ``T``.
    X, alpha2, epsilon : LMI point of eq 30 (convex form, D1): ``X = P⁻¹``, α2 (1/s), ε.
    E : array_like, shape (n, q)
        Where each disturbance component enters ``ẋ``.
    w_bound : array_like, shape (q,)
        Bounds of the components.
    step : float
        The fixed step, s (sets the chattering band).
    x0 : array_like, shape (n,)
        Initial state (``Φ(0)`` with ``∫φ = 0``, ``u = 0``, eq 14).
    integrator : str
        Fixed-step method (the band's factor).
    jumps : tuple of (t, Δx), optional
        Reference jumps as state jumps ``Δx`` (shape (n,)) at time ``t``; ``ΔΦ`` follows.

    Notes
    -----
    With φ̇ from the nominal model (C5) the disturbance enters ``Φ̇`` as ``χ = M4 T E w``
    (C8, :meth:`LinearRC.chi_bound`), and in the sliding phase ``φ`` is the output of eq 36's
    filter driven by ``w_φ = [R, I] T E w`` plus the chattering band (D11):
    ``|φ_i| <= ||h_w||₁ w̄_φ,i + (||h_w||₁ / K3_i) Φ_band,i``. Then ``ζ̄ = ||𝒜12|| ||δ6|| +
    ||ξ̄1||`` with ``ξ̄1 = (T E w)_1`` (eq 29).
    """
    from .pipeline import chattering_band, filter_l1_norm

    E = np.atleast_2d(np.asarray(E, dtype=float))
    wb = np.atleast_1d(np.asarray(w_bound, dtype=float))
    ts = rc.system
    r, m = rc.r, rc.m
    chi = rc.chi_bound(E, wb)
    rho = rc.rho
    alpha1 = float(np.min(rho - chi))
    method = get_integrator(integrator).name
    bands = np.array(
        [
            chattering_band(rc.switching, rho[i], chi[i], step, rc.boundary_layer, method)
            for i in range(m)
        ]
    )
    TE = rc.T @ E
    w_phi = np.abs(np.hstack([rc.R, np.eye(m)]) @ TE) @ wb
    l1 = np.array([filter_l1_norm(rc.K1[i], rc.K2[i], rc.K3[i]) for i in range(m)])
    delta6 = l1 * w_phi + (l1 / rc.K3) * bands
    xi1 = np.abs(TE[:r]) @ wb
    zeta_bar = float(np.linalg.norm(ts.A12, 2) * np.linalg.norm(delta6) + np.linalg.norm(xi1))
    _, Phi0, _, _ = rc.law_terms(np.asarray(x0, dtype=float), np.zeros(m), np.zeros(m))
    Phi0n = float(np.linalg.norm(Phi0))
    X = np.atleast_2d(np.asarray(X, dtype=float))
    cert_jumps = []
    for t_jump, dx in jumps:
        _, dPhi, _, _ = rc.law_terms(np.asarray(dx, dtype=float), np.zeros(m), np.zeros(m))
        dPhin = float(np.linalg.norm(dPhi))
        size = float(np.asarray(dx, dtype=float)[0])
        cert_jumps.append(
            CertificateJump(
                time=float(t_jump),
                size=-size,
                surface_jump=float(dPhi[0]) if m == 1 else dPhin,
                reach_time=dPhin / alpha1 if alpha1 > 0.0 else math.inf,
            )
        )
    d_bar = float(np.max(wb)) if wb.size else 0.0
    return SubsystemCertificate(
        name=name,
        source=source,
        T=rc.T.copy(),
        A11=np.array(ts.A11, dtype=float),
        A12=np.array(ts.A12, dtype=float),
        R=np.array(rc.R, dtype=float),
        P=np.linalg.inv(X),
        alpha2=float(alpha2),
        epsilon=float(epsilon),
        zeta_bar=zeta_bar,
        chattering_band=float(np.max(bands)),
        alpha1=alpha1,
        rho=float(np.max(rho)),
        chi_bound=float(np.max(chi)),
        Phi0=Phi0n,
        reach_time=Phi0n / alpha1 if alpha1 > 0.0 else math.inf,
        jumps=tuple(cert_jumps),
        disturbance_bound=d_bar,
        disturbance_scaled=d_bar,
    )


def _scaled_part(scenario, contributions: dict, margin: float) -> float:
    """The part of the disturbance bound that scales with ``[disturbances] scale``."""
    fixed = ("reference_acceleration_", "mass_uncertainty_gravity")
    return margin * sum(v for k, v in contributions.items() if not k.startswith(fixed))


def certificate_for_subsystem(
    scenario,
    controller: RobustController,
    subsystem: str,
    *,
    X: object,
    alpha2: float,
    epsilon: float,
    source: str,
    margin: float = 1.0,
) -> SubsystemCertificate:
    """The certificate of one hexarotor subsystem of ``controller`` on ``scenario``.

    The disturbance is the scenario's matched bound ``d̄`` on the subsystem's acceleration row
    (:func:`rotorsmc.design.pipeline.subsystem_disturbance`, D12, times ``margin``), the initial
    error that of a run (:func:`rotorsmc.design.pipeline.initial_errors`) and the jumps those of the
    reference (:func:`rotorsmc.design.pipeline.reference_jumps`): the same inputs as the design.
    """
    from .pipeline import initial_errors, reference_jumps, subsystem_disturbance

    if subsystem not in SUBSYSTEMS:
        raise ConfigError("subsystem", subsystem, f"must be one of {list(SUBSYSTEMS)}")
    rc = LinearRC.for_subsystem(controller, subsystem, scenario.vehicle)
    dist = subsystem_disturbance(scenario, subsystem, margin=margin)
    e0 = initial_errors(scenario)[subsystem]
    scaled = _scaled_part(scenario, dist.contributions, margin)
    cert = certificate_for_linear_rc(
        rc,
        X=X,
        alpha2=alpha2,
        epsilon=epsilon,
        E=DOUBLE_INTEGRATOR_INPUT,
        w_bound=[dist.bound],
        step=scenario.step,
        x0=np.array(e0),
        integrator=scenario.integrator,
        name=subsystem,
        source=source,
        jumps=tuple((t, [-size, 0.0]) for t, size in reference_jumps(scenario, subsystem)),
    )
    # ζ̄ with only the fixed part of d̄: the slope of ζ̄ in the disturbance scale.
    fixed = certificate_for_linear_rc(
        rc,
        X=X,
        alpha2=alpha2,
        epsilon=epsilon,
        E=DOUBLE_INTEGRATOR_INPUT,
        w_bound=[dist.bound - scaled],
        step=scenario.step,
        x0=np.array(e0),
        integrator=scenario.integrator,
    )
    return dataclasses.replace(
        cert,
        disturbance_bound=dist.bound,
        disturbance_scaled=scaled,
        zeta_bar_slope=cert.zeta_bar - fixed.zeta_bar,
    )


def certificates_from_design(scenario, design) -> MappingProxyType:
    """The certificates of an :class:`rotorsmc.design.pipeline.RcDesign` made for ``scenario``
    (its LMI points, its disturbance margin), per subsystem."""
    margin = design.options.disturbance_margin
    out = {}
    for s in SUBSYSTEMS:
        lmi = design.subsystems[s].lmi
        out[s] = certificate_for_subsystem(
            scenario,
            design.controller,
            s,
            X=lmi.X,
            alpha2=lmi.alpha2,
            epsilon=lmi.epsilon,
            source="designed",
            margin=margin,
        )
    return MappingProxyType(out)


def flight_certificates(scenario, controller=None) -> MappingProxyType:
    """The certificates of the RC that flies ``scenario`` (or ``controller``), per subsystem.

    * preset ``designed``: the design's LMI point (:func:`rotorsmc.design.pipeline.design_rc` on
      ``scenario``, its ``[design]`` options; the design is deterministic, so it is the point
      of the controller that ``rc-designed`` builds), when the controller's gains are the
      design's (else as any other RC);
    * preset ``paper``: the paper's printed point (eq 52: X = 1.319e4, α2 = 0.35,
      ε = 2.9e-5; feasible for the paper's R, docs/paper-notes.md D1);
    * any other RC: the optimum of eq 38 for its own R (α2 searched, ε = the paper's).

    Raises ConfigError (one line) when the controller is not an RC.
    """
    from .ellipsoid_lmi import PAPER_ALPHA2, PAPER_EPSILON, PAPER_X, design_lmi

    controller = scenario.controller if controller is None else controller
    if not isinstance(controller, RobustController):
        name = getattr(controller, "label", getattr(controller, "name", type(controller).__name__))
        raise ConfigError(
            "controller", name, "has no certificate: only an RC (rc-paper, rc-designed, kind rc)"
        )
    out = {}
    if controller.preset == "designed":
        from .pipeline import design_rc

        design = design_rc(scenario)
        if dict(design.controller.subsystems) == dict(controller.subsystems):
            return certificates_from_design(scenario, design)
        # gains changed after the design (a scenario's [controller.subsystems]): its own R
    for s in SUBSYSTEMS:
        if controller.preset == "paper":
            X, a2, eps, src = [[PAPER_X]], PAPER_ALPHA2, PAPER_EPSILON, "paper"
        else:
            rc = LinearRC.for_subsystem(controller, s, scenario.vehicle)
            lmi = design_lmi(rc.system.A11, rc.system.A12, R_fixed=rc.R, epsilon=PAPER_EPSILON)
            X, a2, eps, src = lmi.X, lmi.alpha2, lmi.epsilon, "optimal-X"
        out[s] = certificate_for_subsystem(
            scenario, controller, s, X=X, alpha2=a2, epsilon=eps, source=src
        )
    return MappingProxyType(out)
