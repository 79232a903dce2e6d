"""The metrics' compiled accumulators (``A_*`` of :mod:`rotorsmc.compiled.layout`): the
simulator calls them online every step, :func:`rotorsmc.metrics.compute_metrics` offline on
arrays, so there is one implementation.
"""

from __future__ import annotations

import math

from numba import njit

from ..conventions import S, Sig
from .layout import (
    A_E_ACT,
    A_E_IN,
    A_HP,
    A_HPY,
    A_IAE,
    A_IAE_NORM,
    A_ISE,
    A_ITAE,
    A_ITAE_NORM,
    A_ITSE,
    A_PEAK_ACT,
    A_PEAK_IN,
    A_PREV,
    A_ROTOR_PEAK,
    A_SAT,
    A_TV,
)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def accumulate_weighted(acc, w, t, ex, ey, ez, u, o_in, o_act, sat):
    """Add ``w`` times the integrands of one sample (trapezoid weight ``w`` in s).

    ``u[o_in:o_in+4]`` are the applied inputs, ``u[o_act:o_act+4]`` the control actions.
    """
    e = (ex, ey, ez)
    for a in range(3):
        ea = abs(e[a])
        acc[A_IAE + a] += w * ea
        acc[A_ITAE + a] += w * t * ea
        acc[A_ISE + a] += w * ea * ea
        acc[A_ITSE + a] += w * t * ea * ea
    en = math.sqrt(ex * ex + ey * ey + ez * ez)
    acc[A_IAE_NORM] += w * en
    acc[A_ITAE_NORM] += w * t * en
    for c in range(4):
        ui, ua = u[o_in + c], u[o_act + c]
        acc[A_E_IN + c] += w * ui * ui
        acc[A_E_ACT + c] += w * ua * ua
        y = acc[A_HPY + c]
        acc[A_HP + c] += w * y * y
    acc[A_SAT] += w * sat


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def accumulate_sample(acc, k, u, o_in, o_act, hp_alpha, o_thrust, n_rot):
    """Unweighted per-sample updates: peaks, total variation, high-pass filter state.

    Offsets into ``u`` as in :func:`accumulate_weighted`; ``u[o_thrust:o_thrust+n_rot]`` are
    rotor thrusts.
    """
    for c in range(4):
        ui, ua = abs(u[o_in + c]), u[o_act + c]
        if ui > acc[A_PEAK_IN + c]:
            acc[A_PEAK_IN + c] = ui
        if abs(ua) > acc[A_PEAK_ACT + c]:
            acc[A_PEAK_ACT + c] = abs(ua)
        if k > 0:
            du = ua - acc[A_PREV + c]
            acc[A_TV + c] += abs(du)
            acc[A_HPY + c] = hp_alpha * (acc[A_HPY + c] + du)
        else:
            acc[A_HPY + c] = 0.0
        acc[A_PREV + c] = ua
    for r in range(n_rot):
        if u[o_thrust + r] > acc[A_ROTOR_PEAK + r]:
            acc[A_ROTOR_PEAK + r] = u[o_thrust + r]


@njit(cache=True)
def _offline(acc, time, err, u, sat, h, hp_alpha, n_rot):
    n = time.size
    for k in range(n):
        uk = u[k]
        accumulate_sample(acc, k, uk, 0, 4, hp_alpha, 8, n_rot)
        w = 0.5 * h if (k == 0 or k == n - 1) else h
        accumulate_weighted(acc, w, time[k], err[k, 0], err[k, 1], err[k, 2], uk, 0, 4, sat[k])


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def sample_metrics(acc, k, t, x, sig, hp_alpha, n_rot, weight):
    """The metrics of the closed loop's sample at step k into ``acc``: the per-sample
    accumulators (peaks, total variation, high-pass chattering) and ``weight`` (s, its
    trapezoid weight) times its integrands."""
    accumulate_sample(acc, k, sig, Sig.UZ, Sig.UZ_BAR, hp_alpha, Sig.F0, n_rot)
    weighted_integrands(acc, weight, t, x, sig)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def weighted_integrands(acc, weight, t, x, sig):
    """``weight`` (s) times the sample's integrands (errors, energies, saturation) into acc."""
    accumulate_weighted(
        acc,
        weight,
        t,
        x[S.X] - sig[Sig.X_REF],
        x[S.Y] - sig[Sig.Y_REF],
        x[S.Z] - sig[Sig.Z_REF],
        sig,
        Sig.UZ,
        Sig.UZ_BAR,
        sig[Sig.SAT],
    )
