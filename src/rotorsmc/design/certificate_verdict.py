"""The verdict of a certificate on a flight, per subsystem (docs/verify.md).

Three questions, each answered where the certificate makes its claim (docs/paper-notes.md,
V3-V6):

1. **The assumption** (eq 29): does ``||ζ|| <= ζ̄`` hold in the sliding phases (from each
   predicted reach to the next reference jump)? The fraction of that time it holds, the worst
   ``||ζ||`` and its excess over ``ζ̄``.
2. **The reaching** (eq 25): after the start and after each reference jump ``t0``, is
   ``|Φ|`` within the chattering band by ``t0 + ||Φ(t0)||/α1``? Observed against predicted,
   the latter both from the flight's ``Φ(t0)`` (the claim) and from the design.
3. **The bound** (eq 31): from the predicted reach on, and again after each sample where the
   assumption failed, eq 31's comparison argument gives
   ``V2(t) <= L + (V2(t_s) - L) e^{-α2 (t - t_s)}`` for as long as the assumption holds since
   ``t_s``. A sample is *certified* when that is so; the bound is **broken** only where a
   certified sample exceeds its envelope. Where the assumption fails the bound is not called
   broken: the verdict says the assumption failed (and, as ``exceeded_without_assumption``,
   whether a check that ignored the assumption would have called it broken).

Also: the worst ratio of observed to certified (``sqrt(V2/V̄)``, the ellipsoid's norm; the
anchor samples, where it is 1 by construction, left out), the time outside, and the
conservatism: ``sqrt(L / max V2)`` over the *settled* certified samples (the envelope within
``(1 + settle)²`` of ``L``), i.e. the ultimate bound over the largest ``||z1||`` observed once
the certificate's own transient is over (for a scalar z1 exactly ``b / max |z1|``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .certificate import SubsystemCertificate
from .certificate_signals import CertificateSignals

__all__ = [
    "REL_TOL",
    "SETTLE",
    "AssumptionVerdict",
    "BoundVerdict",
    "ReachPhase",
    "SubsystemVerdict",
    "verdict",
]

REL_TOL = 1e-4
"""Relative tolerance of every comparison with a certified value: the resolution of a check
made at samples (ζ from central differences, the assumption known at the samples only). Where
the assumption holds with ‖ζ‖ ≈ ζ̄, eq 31's envelope is tight and a sampled check can exceed it
by a few 1e-6 (measured: 4e-6 on an every-step log at scale 2); 1e-4 sits above that and far
below any excess that matters (the tests' halved bound exceeds by 100 %)."""

SETTLE = 0.05
"""A certified sample is *settled* when its envelope is within ``(1 + SETTLE)²`` of the
ellipsoid's level (its ultimate bound within 5 %): the conservatism is measured there."""


@dataclass(frozen=True)
class AssumptionVerdict:
    """``||ζ|| <= ζ̄`` (eq 29) in the sliding phases.

    Attributes
    ----------
    held : bool
        At every sliding-phase sample (within :data:`REL_TOL`).
    fraction : float
        Share of the sliding-phase time it holds (1).
    fraction_all : float
        Share of the whole flight's time it holds (reaching phases included).
    zeta_bar : float
        ``ζ̄``, z1 units per second.
    worst, worst_ratio, worst_excess, worst_time : float
        Largest ``||ζ||`` in the sliding phases, over ``ζ̄``, ``max(0, worst - ζ̄)``, and when
        (s). NaN where there is no sliding phase.
    """

    held: bool
    fraction: float
    fraction_all: float
    zeta_bar: float
    worst: float
    worst_ratio: float
    worst_excess: float
    worst_time: float


@dataclass(frozen=True)
class ReachPhase:
    """One reaching phase (after the start or a reference jump).

    Attributes
    ----------
    start : float
        ``t0``, s.
    surface_at_start : float
        ``||Φ||`` at the first sample at or after ``t0`` (surface units).
    predicted : float
        ``t0 + ...`` to the predicted reach, s after ``t0``: the sample's delay plus
        ``||Φ||/α1`` (eq 25); ``inf`` when reaching is not certified.
    predicted_design : float or None
        The design's prediction (``reach_time`` or the jump's), s; None when not certified.
    observed : float
        s after ``t0`` to the first sample whose interval reaches the chattering band; NaN if
        never within the phase.
    on_time : bool or None
        ``observed <= predicted`` to the logging resolution; None when not certified.
    """

    start: float
    surface_at_start: float
    predicted: float
    predicted_design: float | None
    observed: float
    on_time: bool | None


@dataclass(frozen=True)
class BoundVerdict:
    """Eq 31 after reaching.

    Attributes
    ----------
    status : {"held", "broken", "uncertified"}
        ``uncertified``: no sample where the certificate applies (never reached, or the
        assumption failed throughout).
    certified_fraction : float
        Share of the sliding-phase time that is certified (assumption held since the anchor).
    worst_ratio : float
        Max ``sqrt(V2/V̄)`` over the certified samples, anchors left out (> 1: broken).
    time_outside : float
        Certified time with ``V2 > V̄``, s.
    first_broken : float or None
        s.
    worst_ratio_settled : float
        Max ``sqrt(V2/V̄)`` over the settled certified samples.
    conservatism : float
        ``sqrt(L / max V2)`` over the settled certified samples (``b / max |z1|``).
    largest_settled : float
        ``sqrt(max V2 · λmax(P⁻¹))`` there: the largest ``||z1||`` bound observed (z1 units).
    time_outside_ellipsoid : float
        Sliding-phase time with ``V2 > L`` (certified or not), s.
    ratio_to_ultimate : float
        ``sqrt(max V2 / L)`` over the sliding-phase samples once eq 31's envelope from the
        predicted reach has settled, certified or not: the observed size against the
        ultimate bound whatever the assumption did (> 1: outside the ellipsoid).
    exceeded_without_assumption : bool
        Whether ``V2`` exceeded eq 31's envelope anchored only at each predicted reach (what a
        check blind to the assumption would call a broken bound).
    ultimate_bound, level : float
        ``b`` (z1 units) and ``L`` of the certificate.
    """

    status: str
    certified_fraction: float
    worst_ratio: float
    time_outside: float
    first_broken: float | None
    worst_ratio_settled: float
    conservatism: float
    largest_settled: float
    time_outside_ellipsoid: float
    ratio_to_ultimate: float
    exceeded_without_assumption: bool
    ultimate_bound: float
    level: float


@dataclass(frozen=True)
class SubsystemVerdict:
    """The certificate's verdict on one subsystem of one flight."""

    name: str
    t_end: float
    status: str
    reaching_certified: bool
    assumption: AssumptionVerdict
    reach: tuple[ReachPhase, ...]
    bound: BoundVerdict

    @property
    def reached_on_time(self) -> bool | None:
        """Every phase on time (None when reaching is not certified)."""
        if not self.reaching_certified:
            return None
        return all(p.on_time for p in self.reach)

    @property
    def summary(self) -> str:
        """One line: the bound's status, and why when the assumption failed."""
        b, a = self.bound, self.assumption
        if b.status == "broken":
            text = (
                f"bound BROKEN at t = {b.first_broken:.4g} s (worst {b.worst_ratio:.3g} x the "
                f"certified, {b.time_outside:.3g} s outside)"
            )
        elif b.status == "uncertified":
            text = "bound not certified anywhere"
        else:
            text = f"bound held (worst {b.worst_ratio:.3g} of the certified"
            text += (
                f", conservatism {b.conservatism:.3g})" if math.isfinite(b.conservatism) else ")"
            )
        if not a.held:
            text = (
                f"assumption failed (||zeta|| <= zeta_bar {100 * a.fraction:.3g} % of the "
                f"sliding time, worst {a.worst_ratio:.3g} x zeta_bar at t = {a.worst_time:.4g} "
                f"s); {text}" + (" where certified" if b.status == "held" else "")
            )
        reach = self.reached_on_time
        if reach is None:
            text += "; reaching not certified (alpha1 <= 0)"
        elif not reach:
            text += "; surface reached LATE"
        else:
            text += "; surface reached on time"
        return text

    def as_dict(self) -> dict:
        """JSON-ready (NaN and inf as None)."""

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            return v

        return clean(
            {
                "name": self.name,
                "t_end": self.t_end,
                "status": self.status,
                "summary": self.summary,
                "reaching_certified": self.reaching_certified,
                "reached_on_time": self.reached_on_time,
                "assumption": asdict(self.assumption),
                "reach": [asdict(p) for p in self.reach],
                "bound": asdict(self.bound),
            }
        )


def _first(mask: np.ndarray, lo: int, hi: int) -> int | None:
    idx = np.flatnonzero(mask[lo:hi])
    return int(lo + idx[0]) if idx.size else None


def verdict(
    signals: CertificateSignals,
    certificate: SubsystemCertificate,
    *,
    rel_tol: float = REL_TOL,
    settle: float = SETTLE,
) -> SubsystemVerdict:
    """Check ``certificate`` on ``signals`` (module notes).

    Parameters
    ----------
    signals : CertificateSignals
        Of the same subsystem and flight.
    certificate : SubsystemCertificate
    rel_tol : float
        Relative tolerance of the comparisons.
    settle : float
        Share above the ultimate bound within which an envelope counts as settled.
    """
    t = signals.time
    k = t.size
    w = np.diff(t, prepend=t[0])
    V2 = signals.level
    L = certificate.level
    band = certificate.chattering_band * (1.0 + rel_tol)
    in_band = np.all((signals.surface_min <= band) & (signals.surface_max >= -band), axis=1)
    at_band = np.all(np.abs(signals.surface) <= band, axis=1)
    starts = list(signals.segment_starts)
    k0s = [int(np.searchsorted(t, s0 - 1e-12)) for s0 in starts]
    ends = k0s[1:] + [k]
    design_pred = list(signals.segment_design_reach) or [certificate.reach_time]
    sliding = np.zeros(k, bool)
    is_anchor = np.zeros(k, bool)
    naive_anchor = np.zeros(k, bool)
    phases = []
    for n, (s0, k0, k1) in enumerate(zip(starts, k0s, ends, strict=True)):
        if k0 >= k1:
            continue
        surf0 = float(np.linalg.norm(signals.surface[k0]))
        delay = float(t[k0] - s0)
        pred = delay + certificate.predicted_reach(surf0)
        kr = k0 if at_band[k0] else _first(in_band, k0 + 1, k1)
        observed = float(t[kr] - s0) if kr is not None else math.nan
        on_time = None
        if certificate.reaching_certified:
            earliest = float(t[kr - 1] - s0) if kr is not None and kr > k0 else observed
            on_time = bool(kr is not None and earliest <= pred + 1e-9)
        dp = design_pred[n] if n < len(design_pred) else math.nan
        phases.append(
            ReachPhase(
                start=float(s0),
                surface_at_start=surf0,
                predicted=pred,
                predicted_design=dp if math.isfinite(dp) else None,
                observed=observed,
                on_time=on_time,
            )
        )
        if certificate.reaching_certified:
            ks = _first(t >= s0 + pred - 1e-12, k0, k1)
        else:
            ks = kr
        if ks is None:
            continue
        sliding[ks:k1] = True
        is_anchor[ks] = True
        naive_anchor[ks] = True
    zb = certificate.zeta_bar
    ok = signals.zeta_sup <= zb * (1.0 + rel_tol)
    idx = np.arange(k)
    prev_fail = np.concatenate([[False], ~ok[:-1]])
    is_anchor |= sliding & prev_fail
    anchor = np.maximum.accumulate(np.where(is_anchor, idx, -1))
    certified = sliding & ok & (anchor >= 0)
    a = np.maximum(anchor, 0)
    a2 = certificate.alpha2
    env = L + (V2[a] - L) * np.exp(-a2 * (t - t[a]))
    tol_abs = rel_tol * L
    exceed = certified & (V2 > env * (1.0 + rel_tol) + tol_abs)
    naive = np.maximum(np.maximum.accumulate(np.where(naive_anchor, idx, -1)), 0)
    env_naive = L + (V2[naive] - L) * np.exp(-a2 * (t - t[naive]))
    exceeded_naive = bool(np.any(sliding & (V2 > env_naive * (1.0 + rel_tol) + tol_abs)))
    settled_naive = sliding & (env_naive <= (1.0 + settle) ** 2 * L)
    ratio_ult = math.sqrt(float(np.max(V2[settled_naive])) / L) if settled_naive.any() else math.nan
    # Assumption.
    w_sl = float(np.sum(w[sliding]))
    if sliding.any():
        j = int(np.argmax(np.where(sliding, signals.zeta_sup, -np.inf)))
        worst = float(signals.zeta_sup[j])
        assumption = AssumptionVerdict(
            held=bool(np.all(ok[sliding])),
            fraction=float(np.sum(w[sliding & ok]) / w_sl) if w_sl > 0 else float(ok[j]),
            fraction_all=float(np.sum(w[ok]) / max(np.sum(w), 1e-300)),
            zeta_bar=zb,
            worst=worst,
            worst_ratio=worst / zb if zb > 0 else math.inf,
            worst_excess=max(0.0, worst - zb),
            worst_time=float(t[j]),
        )
    else:
        assumption = AssumptionVerdict(
            held=False,
            fraction=math.nan,
            fraction_all=float(np.sum(w[ok]) / max(np.sum(w), 1e-300)),
            zeta_bar=zb,
            worst=math.nan,
            worst_ratio=math.nan,
            worst_excess=math.nan,
            worst_time=math.nan,
        )
    # Bound.
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.sqrt(V2 / env)
    rated = certified & (idx != anchor) & (env > 0)
    settled = rated & (env <= (1.0 + settle) ** 2 * L)
    lam = float(np.linalg.eigvalsh(np.linalg.inv(certificate.P))[-1])
    vmax_settled = float(np.max(V2[settled])) if settled.any() else math.nan
    status = "broken" if exceed.any() else ("held" if certified.any() else "uncertified")
    bound = BoundVerdict(
        status=status,
        certified_fraction=float(np.sum(w[certified]) / w_sl) if w_sl > 0 else math.nan,
        worst_ratio=float(np.max(ratio[rated])) if rated.any() else math.nan,
        time_outside=float(np.sum(w[exceed])),
        first_broken=float(t[np.argmax(exceed)]) if exceed.any() else None,
        worst_ratio_settled=float(np.max(ratio[settled])) if settled.any() else math.nan,
        conservatism=math.sqrt(L / vmax_settled) if vmax_settled > 0 else math.nan,
        largest_settled=math.sqrt(vmax_settled * lam) if settled.any() else math.nan,
        time_outside_ellipsoid=float(np.sum(w[sliding & (V2 > L * (1.0 + rel_tol))])),
        ratio_to_ultimate=ratio_ult,
        exceeded_without_assumption=exceeded_naive,
        ultimate_bound=certificate.ultimate_bound,
        level=L,
    )
    return SubsystemVerdict(
        name=signals.name,
        t_end=signals.t_end,
        status=signals.status,
        reaching_certified=certificate.reaching_certified,
        assumption=assumption,
        reach=tuple(phases),
        bound=bound,
    )
