"""Certificate signals along a flight: z1, its level, the surface and ζ, per subsystem.

Computed in Python from a logged run (:class:`rotorsmc.results.SimulationResult`, either
backend) or from a run of the linear simulator (:class:`rotorsmc.linear.simulation.LinearResponse`);
the compiled kernel is not touched (docs/verify.md, "Where the signals come from"):

* the regular-form state ``z = T e`` (eq 7, 50) from the logged plant state and reference
  (``e = measured - reference``, docs/conventions.md), and ``z1`` its first ``n - m`` rows;
* the level ``V2 = z1ᵀ P z1`` (Proposition 3) against the ellipsoid's ``L = ε ζ̄²/α2``;
* the surface ``Φ`` (eq 8) and the adjoint ``φ`` (logged by the RC at every step, with their
  min and max over each logging interval);
* ``ζ = 𝒜12 φ + ξ̄1`` (eq 29): ``ξ̄1 = (T ξ)_1`` with ``ξ = ė - A e - B u`` the disturbance
  of the error dynamics from the true plant. For a double-integrator subsystem its first row is
  ``ξ1 = ė1 - e2 = ẋ_ref,used - d x_ref/dt``: zero for z and ψ (their references' rates are
  analytic), and for φ, θ the error of the dirty derivative of the virtual references
  (eq 47-48, docs/paper-notes.md A3), which we take by central differences of the logged
  reference (:func:`numpy.gradient` on the log's times). At a jump of the reference the
  certificate knows (Table 2's z steps) ``ξ1`` is a Dirac impulse; it starts a new reaching
  phase instead (the samples next to it are set to 0).
  Jumps the design does not know are found in the log (:func:`reference_jumps_in_log`: the
  virtual references φ_ref, θ_ref jump where ÿ_ref, ẍ_ref do, at Table 2's segment edges,
  since eq 47-48 contain them); they start a reaching phase too (eq 25 holds from any t0),
  predicted from the flight's ``Φ(t0)`` alone.
  The sup of ``||ζ||`` over each logging interval uses the interval's min and max of φ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..conventions import SUBSYSTEM_POSITION, SUBSYSTEMS, Sig
from ..errors import ConfigError
from .certificate import SubsystemCertificate

__all__ = [
    "JUMP_FACTOR",
    "JUMP_FLOOR",
    "CertificateSignals",
    "flight_signals",
    "linear_signals",
    "reference_jumps_in_log",
]

JUMP_FACTOR = 10.0
"""A change of the reference between two samples is a jump when it is more than this many
times what its logged rate explains (and above :data:`JUMP_FLOOR`)."""

JUMP_FLOOR = 0.01
"""... and larger than this share of the certificate's ultimate bound (in z1 units): a smaller
step is left to the assumption check (it shows as an impulse of ζ)."""


@dataclass(frozen=True, eq=False)
class CertificateSignals:
    """The certificate's signals of one subsystem along one flight.

    Attributes
    ----------
    name : str
        Subsystem.
    time : ndarray, shape (k,)
        Logged sample times, s.
    z1 : ndarray, shape (k, r)
        Regular-form state ``z1`` (m for z, rad for the angles, times ``T11``).
    level : ndarray, shape (k,)
        ``V2 = z1ᵀ P z1`` (1).
    surface, surface_min, surface_max : ndarray, shape (k, m)
        ``Φ`` at the samples, and its min and max over each logging interval (surface units).
    adjoint : ndarray, shape (k, m)
        ``φ`` (z2 units).
    zeta : ndarray, shape (k, r)
        ``ζ = 𝒜12 φ + ξ̄1`` at the samples (z1 units per second).
    zeta_sup : ndarray, shape (k,)
        Sup of ``||ζ||`` over each logging interval (equal to ``||ζ||`` at every-step logs).
    segment_starts : tuple of float
        The start (``time[0]``) and each reference jump (known to the certificate or found in
        the log), s.
    segment_design_reach : tuple of float
        The design's predicted reach time of each segment, s (NaN for a jump found in the log).
    t_end : float
        Last valid time of the flight, s (a diverged flight is checked up to there).
    status : str
        The flight's status.
    """

    name: str
    time: np.ndarray
    z1: np.ndarray
    level: np.ndarray
    surface: np.ndarray
    surface_min: np.ndarray
    surface_max: np.ndarray
    adjoint: np.ndarray
    zeta: np.ndarray
    zeta_sup: np.ndarray
    segment_starts: tuple[float, ...]
    t_end: float
    status: str
    segment_design_reach: tuple[float, ...] = ()

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (``<name>_z1``, ``<name>_level`` ...) for a Parquet file."""
        n = self.name
        cols = {}
        for i in range(self.z1.shape[1]):
            sfx = "" if self.z1.shape[1] == 1 else f"_{i}"
            cols[f"{n}_z1{sfx}"] = self.z1[:, i]
            cols[f"{n}_zeta{sfx}"] = self.zeta[:, i]
        cols[f"{n}_level"] = self.level
        cols[f"{n}_zeta_sup"] = self.zeta_sup
        for i in range(self.surface.shape[1]):
            sfx = "" if self.surface.shape[1] == 1 else f"_{i}"
            cols[f"{n}_surface{sfx}"] = self.surface[:, i]
            cols[f"{n}_adjoint{sfx}"] = self.adjoint[:, i]
        return cols


def _interval_sup(a12: np.ndarray, phi_lo, phi_hi, xi1: np.ndarray) -> np.ndarray:
    """``max ||𝒜12 φ + ξ̄1||`` over the corners of each interval's φ range (m = 1: exact for
    the φ range, with ξ̄1 taken at the sample)."""
    lo = phi_lo @ a12.T + xi1
    hi = phi_hi @ a12.T + xi1
    return np.maximum(np.linalg.norm(lo, axis=1), np.linalg.norm(hi, axis=1))


def reference_jumps_in_log(t, position, rate, floor: float) -> np.ndarray:
    """Indices ``k`` of the samples where the logged ``position`` reference jumped since
    ``k - 1``: ``|Δ| > JUMP_FACTOR Δt |rate_{k-1}| + floor`` (the rate before the jump: a
    dirty derivative's rate after it carries the jump itself)."""
    d = np.abs(np.diff(position))
    dt = np.diff(t)
    allowed = JUMP_FACTOR * dt * np.abs(rate[:-1]) + floor
    return np.flatnonzero(d > allowed) + 1


def flight_signals(result, certificates) -> dict[str, CertificateSignals]:
    """The certificate signals of every subsystem in ``certificates`` along ``result``.

    Parameters
    ----------
    result : SimulationResult
        A run flown by the RC the certificates belong to, any backend and ``log_every``
        (the reach times and ζ are then resolved to the logging interval).
    certificates : mapping of str to SubsystemCertificate
        Per subsystem (:func:`rotorsmc.design.certificate.flight_certificates`).

    Returns
    -------
    dict of str to CertificateSignals
    """
    t = np.asarray(result.time, dtype=float)
    if t.size < 2:
        raise ConfigError("result", result.status, "has fewer than two logged samples to check")
    ref = result.reference
    out = {}
    for s, cert in certificates.items():
        if s not in SUBSYSTEMS:
            raise ConfigError("certificates", s, f"must be keyed by {list(SUBSYSTEMS)}")
        if not isinstance(cert, SubsystemCertificate):
            raise ConfigError(f"certificates.{s}", type(cert).__name__, "must be a certificate")
        i = SUBSYSTEMS.index(s)
        pos = int(SUBSYSTEM_POSITION[i])
        e = np.column_stack(
            [result.states[:, pos] - ref[:, pos], result.states[:, pos + 1] - ref[:, pos + 1]]
        )
        T = cert.T
        if T[0, 1] != 0.0:
            raise ConfigError(f"certificates.{s}.T", T.tolist(), "must be diagonal")
        z1 = (e @ T.T)[:, :1]
        # ξ1 = (rate the error uses) - (true rate of the position reference), eq 29's ξ̄1.
        xi1 = ref[:, pos + 1] - np.gradient(ref[:, pos], t)
        starts = {0: (float(t[0]), cert.reach_time)}
        for j in cert.jumps:
            if t[0] < j.time <= t[-1]:
                starts[int(np.searchsorted(t, j.time))] = (j.time, j.reach_time)
        floor = JUMP_FLOOR * cert.ultimate_bound / abs(T[0, 0])
        for k in reference_jumps_in_log(t, ref[:, pos], ref[:, pos + 1], floor):
            if not any(abs(k - k0) <= 1 for k0 in starts):
                starts[int(k)] = (float(t[k]), math.nan)
        for k in starts:
            if k > 0:
                xi1[max(k - 1, 0) : k + 2] = 0.0
        order = sorted(starts)
        xi1bar = (T[0, 0] * xi1)[:, None]
        phi = result.signals[:, [Sig.ADJ0 + i]]
        zeta = phi @ cert.A12.T + xi1bar
        sup = _interval_sup(
            cert.A12,
            result.signal_min[:, [Sig.ADJ0 + i]],
            result.signal_max[:, [Sig.ADJ0 + i]],
            xi1bar,
        )
        out[s] = CertificateSignals(
            name=s,
            time=t,
            z1=z1,
            level=np.einsum("ki,ij,kj->k", z1, cert.P, z1),
            surface=result.signals[:, [Sig.SURF0 + i]],
            surface_min=result.signal_min[:, [Sig.SURF0 + i]],
            surface_max=result.signal_max[:, [Sig.SURF0 + i]],
            adjoint=phi,
            zeta=zeta,
            zeta_sup=np.maximum(sup, np.linalg.norm(zeta, axis=1)),
            segment_starts=tuple(starts[k][0] for k in order),
            t_end=float(result.t_end),
            status=result.status,
            segment_design_reach=tuple(starts[k][1] for k in order),
        )
    return out


def linear_signals(response, certificate: SubsystemCertificate, disturbance=None):
    """The certificate signals of a run of :func:`rotorsmc.linear.simulation.simulate_linear`.

    ``ξ̄1 = (T ξ(t))_1`` is exact there (the disturbance is known), so
    ``ζ = 𝒜12 φ + ξ̄1`` (eq 29) at every step.
    """
    t = np.asarray(response.time, dtype=float)
    r = certificate.A11.shape[0]
    z1 = response.z[:, :r]
    phi = response.phi
    if disturbance is None:
        xi1bar = np.zeros((t.size, r))
    else:
        xi1bar = (disturbance.evaluate(t) @ certificate.T.T)[:, :r]
    zeta = phi @ certificate.A12.T + xi1bar
    return CertificateSignals(
        name=certificate.name,
        time=t,
        z1=z1,
        level=np.einsum("ki,ij,kj->k", z1, certificate.P, z1),
        surface=response.Phi,
        surface_min=response.Phi,
        surface_max=response.Phi,
        adjoint=phi,
        zeta=zeta,
        zeta_sup=np.linalg.norm(zeta, axis=1),
        segment_starts=(float(t[0]), *(j.time for j in certificate.jumps if j.time <= t[-1])),
        t_end=float(t[-1]),
        status="completed",
        segment_design_reach=(
            certificate.reach_time,
            *(j.reach_time for j in certificate.jumps if j.time <= t[-1]),
        ),
    )
