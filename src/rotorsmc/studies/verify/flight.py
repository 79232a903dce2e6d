"""One verified flight: fly an RC, compute its certificate signals and the verdict per subsystem.

:func:`verify_flight` flies a scenario (compiled or reference backend, any logging), checks
each subsystem's certificate (:mod:`rotorsmc.design.certificate`,
:mod:`rotorsmc.design.certificate_signals`, :mod:`rotorsmc.design.certificate_verdict`) up to
the flight's end (a diverged flight is checked up to its divergence) and returns a
:class:`FlightVerification`. The certificates are computed once per design
(:func:`rotorsmc.design.certificate.flight_certificates`) and may be passed in, so that a Monte
Carlo (:mod:`rotorsmc.studies.verify.monte_carlo`) checks every flight against
the nominal design's certificate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

from ...conventions import SUBSYSTEMS
from ...design.certificate import SubsystemCertificate, flight_certificates
from ...design.certificate_signals import CertificateSignals, flight_signals
from ...design.certificate_verdict import SubsystemVerdict, verdict

__all__ = [
    "RECORD_FIELDS",
    "FlightVerification",
    "check_result",
    "design_flight_check",
    "verification_record",
    "verify_flight",
]


@dataclass(frozen=True, eq=False)
class FlightVerification:
    """A flight and its certificate's verdict.

    Attributes
    ----------
    result : SimulationResult
        The flight.
    certificates, signals, verdicts : mapping of subsystem to the certificate, its signals
        along the flight and the verdict.
    flight_s, check_s : float
        Wall time of the flight and of the check (signals and verdicts), s.
    confirmed : bool
        The flight was flown again logged at every step to confirm a broken bound found on a
        decimated log (:func:`verify_flight`); these are that flight's signals and verdicts.
    """

    result: object
    certificates: Mapping[str, SubsystemCertificate]
    signals: Mapping[str, CertificateSignals]
    verdicts: Mapping[str, SubsystemVerdict]
    flight_s: float
    check_s: float
    confirmed: bool = False

    def as_dict(self) -> dict:
        """JSON-ready: the flight's status and every subsystem's certificate and verdict."""
        r = self.result
        return {
            "status": r.status,
            "t_end": float(r.t_end),
            "message": r.message,
            "iae": float(r.metrics.get("iae", math.nan)) if r.metrics else None,
            "log_interval_s": float(r.scenario.step * max(1, r.scenario.log_every)),
            "flight_s": self.flight_s,
            "check_s": self.check_s,
            "confirmed_on_every_step_log": self.confirmed,
            "subsystems": {
                s: {
                    "certificate": self.certificates[s].as_dict(),
                    "verdict": self.verdicts[s].as_dict(),
                }
                for s in self.verdicts
            },
        }


RECORD_FIELDS = (
    ("assumption_held", "bool"),
    ("assumption_fraction", "float"),
    ("zeta_ratio", "float"),
    ("reached_on_time", "bool"),
    ("reach_observed", "float"),
    ("reach_predicted", "float"),
    ("bound_status", "str"),
    ("worst_ratio", "float"),
    ("worst_ratio_settled", "float"),
    ("ratio_to_ultimate", "float"),
    ("conservatism", "float"),
    ("exceeded_without_assumption", "bool"),
)
"""Per-subsystem columns of a verified flight's record (``<subsystem>_<field>``)."""


def verification_record(v: FlightVerification) -> dict:
    """One flat row: status, t_end, and :data:`RECORD_FIELDS` per subsystem, plus the flight's
    ``assumption_held`` (every subsystem) and ``bound_broken`` (any subsystem)."""
    r = v.result
    rec: dict = {"status": r.status, "t_end": float(r.t_end)}
    for s, d in v.verdicts.items():
        a, b = d.assumption, d.bound
        first = d.reach[0] if d.reach else None
        vals = {
            "assumption_held": bool(a.held),
            "assumption_fraction": a.fraction,
            "zeta_ratio": a.worst_ratio,
            "reached_on_time": d.reached_on_time,
            "reach_observed": first.observed if first else math.nan,
            "reach_predicted": first.predicted if first else math.nan,
            "bound_status": b.status,
            "worst_ratio": b.worst_ratio,
            "worst_ratio_settled": b.worst_ratio_settled,
            "ratio_to_ultimate": b.ratio_to_ultimate,
            "conservatism": b.conservatism,
            "exceeded_without_assumption": bool(b.exceeded_without_assumption),
        }
        for k, x in vals.items():
            rec[f"{s}_{k}"] = x
    rec["assumption_held"] = all(d.assumption.held for d in v.verdicts.values())
    rec["bound_broken"] = any(d.bound.status == "broken" for d in v.verdicts.values())
    rec["confirmed"] = bool(v.confirmed)
    return rec


def check_result(result, certificates: Mapping[str, SubsystemCertificate]) -> FlightVerification:
    """The certificate's verdict on a flight already flown (``flight_s`` is 0)."""
    t1 = time.perf_counter()
    sig = flight_signals(result, certificates)
    verdicts = {s: verdict(sig[s], certificates[s]) for s in certificates}
    return FlightVerification(
        result=result,
        certificates=dict(certificates),
        signals=sig,
        verdicts=verdicts,
        flight_s=0.0,
        check_s=time.perf_counter() - t1,
    )


def design_flight_check(scenario, design) -> tuple[FlightVerification, dict]:
    """The flight check of a designed RC (``rotorsmc design``): ``scenario`` flown by
    ``design.controller`` and checked against the design's certificate; returns the
    verification and its ``flight_check`` entry of ``design.json``."""
    from ...design.certificate import certificates_from_design

    certs = certificates_from_design(scenario, design)
    v = verify_flight(scenario.replace(controller=design.controller), certificates=certs)
    entry = {
        "status": v.result.status,
        "t_end": float(v.result.t_end),
        "message": v.result.message,
        "log_interval_s": float(scenario.step * max(1, scenario.log_every)),
        "subsystems": {s: d.as_dict() for s, d in v.verdicts.items()},
    }
    return v, entry


def verify_flight(
    scenario,
    *,
    certificates: Mapping[str, SubsystemCertificate] | None = None,
    seed=None,
    log_every: int | None = None,
    backend: str = "compiled",
    subsystems=SUBSYSTEMS,
    confirm: bool = True,
) -> FlightVerification:
    """Fly ``scenario`` (its controller must be an RC) and check its certificate.

    Parameters
    ----------
    scenario : Scenario
    certificates : mapping, optional
        Default :func:`rotorsmc.design.certificate.flight_certificates` of ``scenario``.
    seed, log_every, backend
        As :func:`rotorsmc.simulate` (the scenario's logging by default: the reach times and
        ``ζ`` are resolved to the logging interval, the sliding variables' interval min and
        max are used between samples).
    subsystems : tuple of str
        Which subsystems to check.
    confirm : bool
        When a bound is found broken on a decimated log, fly again logged at every step and
        report that flight's verdicts (``confirmed``): between samples a decimated log
        resolves neither ``ζ`` (the virtual references' rate) nor every jump of the virtual
        references, so only an every-step log may call a bound broken. Costs a second flight
        only for those flights.
    """
    from ...errors import ConfigError
    from ...simulation import simulate

    if log_every is not None and int(log_every) < 1:
        raise ConfigError("log_every", log_every, "must be >= 1 to check a flight")
    if log_every is None and scenario.log_every < 1:
        log_every = 1
    certs = flight_certificates(scenario) if certificates is None else certificates
    t0 = time.perf_counter()
    result = simulate(scenario, seed=seed, log_every=log_every, backend=backend)
    t1 = time.perf_counter()
    chosen = {s: certs[s] for s in subsystems}
    sig = flight_signals(result, chosen)
    verdicts = {s: verdict(sig[s], chosen[s]) for s in subsystems}
    t2 = time.perf_counter()
    le = result.scenario.log_every if log_every is None else int(log_every)
    broken = any(d.bound.status == "broken" for d in verdicts.values())
    if confirm and broken and le > 1:
        again = verify_flight(
            scenario,
            certificates=certs,
            seed=seed,
            log_every=1,
            backend=backend,
            subsystems=subsystems,
            confirm=False,
        )
        return FlightVerification(
            result=again.result,
            certificates=again.certificates,
            signals=again.signals,
            verdicts=again.verdicts,
            flight_s=t1 - t0 + again.flight_s,
            check_s=t2 - t1 + again.check_s,
            confirmed=True,
        )
    return FlightVerification(
        result=result,
        certificates=chosen,
        signals=sig,
        verdicts=verdicts,
        flight_s=t1 - t0,
        check_s=t2 - t1,
    )
