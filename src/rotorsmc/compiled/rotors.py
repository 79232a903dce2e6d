"""The rotor stage in compiled form: allocation and desaturation, the motors' first-order lag,
a failed rotor's health, and :func:`rotor_stage` (what the kernel calls at every stage when the
rotors are on). The parameter classes, the geometry and the documentation of the allocator are
in :mod:`rotorsmc.rotors.allocation`, :mod:`rotorsmc.rotors.geometry` and
:mod:`rotorsmc.rotors.config`; the reference is :mod:`rotorsmc.reference_model.rotors`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..conventions import ROTOR_OFFSET, Sig
from .layout import (
    R_ENABLED,
    R_F_MIN,
    R_FAIL_TIME,
    R_FAILED,
    R_FRACTION,
    R_INFORMED,
    R_MAX_RATE,
    R_MOTOR,
    R_N,
    R_NB0,
    R_NB1,
    R_PRIORITY,
    R_TAU,
)

_THRUST_TOL = 1e-10  # N; slack on the thrust limits in the feasibility tests, then clipped
_ROUND_TOL = 1e-12  # N; slack on the limits when picking the point on a line (rounding only)
_MULTIPLIER_TOL = 1e-10  # N; a bound multiplier below -this is dropped from the working set
_STEP_TOL = 1e-12  # N; an active-set step shorter than this counts as zero
_LINE_RANGE = 1e9  # N; half-range searched for the nearest reachable u_z
_FLAT_DIRECTION = 1e-200  # N per unit s; a thrust that moves less along the line is constant
# (over |s| <= _LINE_RANGE it moves < 1e-191 N; smaller slopes made the interval bounds of
# the vertex test overflow, inf - inf = NaN, and let an infeasible vertex pass)


@njit(cache=True)
def wrench_from_thrusts(B, thrusts, out):
    """``out[:] = B @ thrusts``: rotor thrusts (n,) to the wrench (u_z, τφ, τθ, τψ) (4,).

    ``B`` is the 4 x n effectiveness matrix of the *real* vehicle; pass thrusts already
    multiplied by :func:`rotor_health` to model a failure.
    """
    m, n = B.shape
    for r in range(m):
        acc = 0.0
        for i in range(n):
            acc += B[r, i] * thrusts[i]
        out[r] = acc


@njit(cache=True)
def motor_derivative(f_cmd, f, time_constant, max_rate):
    """First-order motor lag ``ḟ = clip((f_cmd - f) / τ_m, -max_rate, max_rate)``, N/s.

    ``time_constant`` must be > 0 (with ideal motors the closed loop uses the command as the
    thrust and has no motor state); ``max_rate`` may be ``inf``.
    """
    rate = (f_cmd - f) / time_constant
    if rate > max_rate:
        return max_rate
    if rate < -max_rate:
        return -max_rate
    return rate


@njit(cache=True)
def motor_derivatives(f_cmd, f, time_constant, max_rate, out):
    """:func:`motor_derivative` for every rotor: ``out[i] = ḟ_i``, over ``len(f_cmd)``."""
    for i in range(f_cmd.shape[0]):
        out[i] = motor_derivative(f_cmd[i], f[i], time_constant, max_rate)


@njit(cache=True)
def rotor_health(t, failed_rotor, failure_time, remaining_fraction, i):
    """Fraction of its motor thrust rotor ``i`` produces at time ``t``.

    ``remaining_fraction`` for ``i == failed_rotor`` once ``t >= failure_time``, else 1.
    ``failed_rotor = -1`` means no failure.
    """
    if i == failed_rotor and t >= failure_time:
        return remaining_fraction
    return 1.0


@njit(cache=True)
def _solve4(G, rhs, x):
    """Solve the 4 x 4 system ``G x = rhs``; ``G`` is row-major flat (16,); both are overwritten.

    Gaussian elimination with partial pivoting; returns False if a pivot is negligible.
    """
    scale = 0.0
    for r in range(4):
        for c in range(4):
            scale = max(scale, abs(G[4 * r + c]))
    if scale == 0.0:
        return False
    for k in range(4):
        p = k
        for r in range(k + 1, 4):
            if abs(G[4 * r + k]) > abs(G[4 * p + k]):
                p = r
        if abs(G[4 * p + k]) <= 1e-13 * scale:
            return False
        if p != k:
            for c in range(4):
                tmp = G[4 * k + c]
                G[4 * k + c] = G[4 * p + c]
                G[4 * p + c] = tmp
            tmp = rhs[k]
            rhs[k] = rhs[p]
            rhs[p] = tmp
        for r in range(k + 1, 4):
            factor = G[4 * r + k] / G[4 * k + k]
            for c in range(k, 4):
                G[4 * r + c] -= factor * G[4 * k + c]
            rhs[r] -= factor * rhs[k]
    for k in range(3, -1, -1):
        acc = rhs[k]
        for c in range(k + 1, 4):
            acc -= G[4 * k + c] * x[c]
        x[k] = acc / G[4 * k + k]
    return True


@njit(cache=True)
def _nearest_on_line(
    f_min, f_max, partitions, basis_inv, vertex_offsets, wa, wb, target, s_lo, s_hi, out, tmp
):
    """Reachable point of ``w(s) = wa + s wb``, ``s`` in [s_lo, s_hi], nearest to ``target``.

    Enumerates the vertices of ``{f : B f = w(s), f_min <= f <= f_max}``: partition ``b`` puts
    rotors ``partitions[b, :4]`` in the basis (``basis_inv[b]`` inverts their columns of B) and
    the others at a limit, the lower or upper one by the bits of ``mask``
    (``vertex_offsets[b, mask] = basis_inv[b] @ B_N f_N``). Writes the vertex thrusts to
    ``out`` and returns ``(found, s)``. ``tmp`` is scratch of length 8.
    """
    nb = partitions.shape[0]
    n = partitions.shape[1]
    n_patterns = vertex_offsets.shape[1]
    best_dist = np.inf
    best_s = 0.0
    best_b = -1
    best_mask = 0
    for b in range(nb):
        for r in range(4):
            acc_a = 0.0
            acc_b = 0.0
            for c in range(4):
                acc_a += basis_inv[b, r, c] * wa[c]
                acc_b += basis_inv[b, r, c] * wb[c]
            tmp[r] = acc_a
            tmp[4 + r] = acc_b
        for mask in range(n_patterns):
            lo = s_lo  # s-interval with the limits widened by the tolerance: feasibility
            hi = s_hi
            lo_exact = s_lo  # and with the exact limits: where to pick s if it is nonempty
            hi_exact = s_hi
            ok = True
            for r in range(4):
                j = partitions[b, r]
                base = tmp[r] - vertex_offsets[b, mask, r]
                d = tmp[4 + r]
                if abs(d) < _FLAT_DIRECTION:
                    if base < f_min - _THRUST_TOL or base > f_max[j] + _THRUST_TOL:
                        ok = False
                        break
                    if base < f_min - _ROUND_TOL or base > f_max[j] + _ROUND_TOL:
                        lo_exact = np.inf
                else:
                    t1 = (f_min - _ROUND_TOL - base) / d
                    t2 = (f_max[j] + _ROUND_TOL - base) / d
                    widen = (_THRUST_TOL - _ROUND_TOL) / abs(d)
                    if t1 > t2:
                        t1, t2 = t2, t1
                    lo_exact = max(lo_exact, t1)
                    hi_exact = min(hi_exact, t2)
                    lo = max(lo, t1 - widen)
                    hi = min(hi, t2 + widen)
                    if lo > hi:
                        ok = False
                        break
            if ok:
                if lo_exact <= hi_exact:
                    lo = lo_exact
                    hi = hi_exact
                s = min(max(target, lo), hi)
                dist = abs(s - target)
                if dist < best_dist:
                    best_dist = dist
                    best_s = s
                    best_b = b
                    best_mask = mask
                    if dist == 0.0:
                        break
        if best_dist == 0.0:
            break
    if best_b < 0:
        return False, 0.0
    b = best_b
    for r in range(4):
        acc_a = 0.0
        acc_b = 0.0
        for c in range(4):
            acc_a += basis_inv[b, r, c] * wa[c]
            acc_b += basis_inv[b, r, c] * wb[c]
        j = partitions[b, r]
        out[j] = acc_a - vertex_offsets[b, best_mask, r] + best_s * acc_b
    for k in range(n - 4):
        j = partitions[b, 4 + k]
        out[j] = f_max[j] if (best_mask >> k) & 1 else f_min
    return True, best_s


@njit(cache=True)
def _min_norm_polish(B, f_min, f_max, w, f, work):
    """Move feasible ``f`` (``B f = w``, within limits) to the minimum-norm such thrusts.

    Primal active-set method for ``min ½|f|²  s.t.  B f = w, f_min <= f <= f_max``
    (Nocedal & Wright, Algorithm 16.3) started from the vertex ``f`` with an empty working
    set: every rotor free, so the first step heads for the unconstrained minimum-norm point
    and a bound enters only where it blocks. (Starting with the vertex's bounds active
    stalls at a degenerate vertex, whose free columns have rank < 4, short of the minimum
    norm.) The equality target is what the clamped start produces, ``B f``, which is ``w``
    to rounding. Every iterate stays feasible, so stopping early (iteration cap,
    near-singular system) still returns thrusts that produce ``w``. ``work`` is scratch of
    length >= 28 + 3 n.
    """
    n = B.shape[1]
    lam = work[0:4]
    G = work[4:20]  # 4 x 4, row-major
    rhs = work[20:24]
    produced = work[24:28]
    p = work[28 : 28 + n]
    state = work[28 + n : 28 + 2 * n]  # -1 at f_min, +1 at f_max, 0 free
    target = work[28 + 2 * n : 28 + 3 * n]
    for i in range(n):
        f[i] = min(max(f[i], f_min), f_max[i])
        state[i] = 0.0
    for r in range(4):
        acc = 0.0
        for i in range(n):
            acc += B[r, i] * f[i]
        produced[r] = acc
    for _ in range(4 * n + 8):
        # equality-constrained step: free thrusts f_F = B_F^T λ with B_F B_F^T λ = w - B_W f_W
        for r in range(4):
            acc = produced[r]
            for i in range(n):
                if state[i] != 0.0:
                    acc -= B[r, i] * f[i]
            rhs[r] = acc
            for c in range(4):
                g = 0.0
                for i in range(n):
                    if state[i] == 0.0:
                        g += B[r, i] * B[c, i]
                G[4 * r + c] = g
        if not _solve4(G, rhs, lam):
            return
        step = 0.0
        for i in range(n):
            t = 0.0
            for r in range(4):
                t += B[r, i] * lam[r]
            target[i] = t
            p[i] = t - f[i] if state[i] == 0.0 else 0.0
            step = max(step, abs(p[i]))
        if step <= _STEP_TOL:
            # at the subproblem's minimum: check the bound multipliers
            worst = -_MULTIPLIER_TOL
            drop = -1
            for i in range(n):
                if state[i] != 0.0:
                    mult = state[i] * (target[i] - f[i])  # must be >= 0 at the optimum
                    if mult < worst:
                        worst = mult
                        drop = i
            if drop < 0:
                return
            state[drop] = 0.0
            continue
        alpha = 1.0
        block = -1
        for i in range(n):
            if state[i] == 0.0 and abs(p[i]) > _STEP_TOL:
                if p[i] < 0.0:
                    ratio = (f_min - f[i]) / p[i]
                else:
                    ratio = (f_max[i] - f[i]) / p[i]
                ratio = max(ratio, 0.0)
                if ratio < alpha:
                    alpha = ratio
                    block = i
        for i in range(n):
            f[i] += alpha * p[i]
        if block >= 0:
            if p[block] < 0.0:
                state[block] = -1.0
                f[block] = f_min
            else:
                state[block] = 1.0
                f[block] = f_max[block]


@njit(cache=True)
def _solve_on_line(tables, wa, wb, target, s_lo, s_hi, out, work):
    """Nearest reachable ``wa + s wb`` to ``s = target``, s in [s_lo, s_hi]; True if any.

    ``tables = (B, f_min, f_max, partitions, basis_inv, vertex_offsets)``. Writes the
    minimum-norm thrusts for that wrench to ``out``; ``work`` is scratch of length >= 64.
    """
    B, f_min, f_max, partitions, basis_inv, vertex_offsets = tables
    found, s = _nearest_on_line(
        f_min,
        f_max,
        partitions,
        basis_inv,
        vertex_offsets,
        wa,
        wb,
        target,
        s_lo,
        s_hi,
        out,
        work[0:8],
    )
    if not found:
        return False
    w = work[8:12]
    for r in range(4):
        w[r] = wa[r] + s * wb[r]
    _min_norm_polish(B, f_min, f_max, w, out, work[12:])
    return True


@njit(cache=True)
def _clip_thrusts(f, f_min, f_max):
    for i in range(f.shape[0]):
        f[i] = min(max(f[i], f_min), f_max[i])


@njit(cache=True)
def _set4(v, a, b, c, d):
    v[0] = a
    v[1] = b
    v[2] = c
    v[3] = d


@njit(cache=True)
def _desaturate(tables, wrench, priority, out, work):
    """Stages 2-5 of :func:`allocate`; returns 0 if ``wrench`` is reachable, else 1."""
    B, f_min, f_max = tables[0], tables[1], tables[2]
    uz, tau_phi, tau_theta, tau_psi = wrench[0], wrench[1], wrench[2], wrench[3]
    wa = work[0:4]
    wb = work[4:8]
    sub = work[8:]
    full, zero = (0.0, 1.0), (0.0, 0.0)  # s ranges for fractions and for a single point
    shift = (-_LINE_RANGE, _LINE_RANGE)  # s range for the nearest reachable u_z
    # 2. reachable after all (the null space of B is needed): exact wrench, minimum norm
    _set4(wa, uz, tau_phi, tau_theta, tau_psi)
    _set4(wb, 0.0, 0.0, 0.0, 0.0)
    if _solve_on_line(tables, wa, wb, 0.0, zero[0], zero[1], out, sub):
        return 0
    # 3. saturated; give up yaw first: the largest reachable fraction of τψ
    _set4(wa, uz, tau_phi, tau_theta, 0.0)
    _set4(wb, 0.0, 0.0, 0.0, tau_psi)
    if _solve_on_line(tables, wa, wb, 1.0, full[0], full[1], out, sub):
        return 1
    if priority == 0:
        # 4. THRUST priority: zero yaw, the largest fraction of (τφ, τθ) at the commanded u_z
        _set4(wa, uz, 0.0, 0.0, 0.0)
        _set4(wb, 0.0, tau_phi, tau_theta, 0.0)
        if _solve_on_line(tables, wa, wb, 1.0, full[0], full[1], out, sub):
            return 1
        # 5. the nearest reachable u_z with zero torques
        _set4(wb, 1.0, 0.0, 0.0, 0.0)
        if _solve_on_line(tables, wa, wb, 0.0, shift[0], shift[1], out, sub):
            return 1
    else:
        # 4. ATTITUDE priority: zero yaw, the nearest reachable u_z keeping τφ, τθ
        _set4(wb, 1.0, 0.0, 0.0, 0.0)
        if _solve_on_line(tables, wa, wb, 0.0, shift[0], shift[1], out, sub):
            return 1
        # 5. the nearest reachable zero-torque u_z, then the largest fraction of (τφ, τθ)
        _set4(wa, uz, 0.0, 0.0, 0.0)
        if _solve_on_line(tables, wa, wb, 0.0, shift[0], shift[1], out, sub):
            # anchor on the thrust actually reached, so that the next line starts reachable
            _clip_thrusts(out, f_min, f_max)
            reached = 0.0
            for i in range(B.shape[1]):
                reached += B[0, i] * out[i]
            _set4(wa, reached, 0.0, 0.0, 0.0)
            _set4(wb, 0.0, tau_phi, tau_theta, 0.0)
            if _solve_on_line(tables, wa, wb, 1.0, full[0], full[1], out, sub):
                return 1
    return -1  # no zero-torque thrust is reachable (a degenerate failed layout)


@njit(cache=True)
def allocate(
    wrench, B, B_pinv, f_min, f_max, partitions, basis_inv, vertex_offsets, priority, out, work
):
    """Rotor thrusts for the wrench ``(u_z, τφ, τθ, τψ)``; returns 1 if saturated, else 0.

    Parameters
    ----------
    wrench
        Commanded ``(u_z, τφ, τθ, τψ)``, (4,), N and N m.
    B, B_pinv
        Effectiveness matrix the allocator believes in, (4, n), and its pseudo-inverse (n, 4).
    f_min, f_max
        Thrust limits: a float and an (n,) array, N.
    partitions, basis_inv, vertex_offsets
        Vertex tables precomputed by :class:`Allocator` (see ``_nearest_on_line``).
    priority
        ``int(Priority.THRUST)`` or ``int(Priority.ATTITUDE)``.
    out
        (n,) output thrust commands, N; always within ``[f_min, f_max]``.
    work
        float64 scratch of length :data:`ALLOCATION_WORK_SIZE`.

    Returns 0 when ``B out = wrench`` (to rounding) and 1 when the wrench was unreachable and
    axes were given up in the :class:`Priority` order (see the module docstring). No arrays
    are allocated; the common unsaturated case costs one n x 4 product.
    """
    n = B.shape[1]
    # 1. pseudo-inverse: the minimum-norm solution, accepted if within the limits
    inside = True
    for i in range(n):
        acc = 0.0
        for c in range(4):
            acc += B_pinv[i, c] * wrench[c]
        out[i] = acc
        if acc < f_min - _THRUST_TOL or acc > f_max[i] + _THRUST_TOL:
            inside = False
    if inside:
        scale = 1.0
        worst = 0.0
        for r in range(4):
            acc = -wrench[r]
            for i in range(n):
                acc += B[r, i] * out[i]
            worst = max(worst, abs(acc))
            scale = max(scale, abs(wrench[r]))
        if worst <= 1e-9 * scale:  # B has full rank, or the command lies in its range
            _clip_thrusts(out, f_min, f_max)
            return 0
    tables = (B, f_min, f_max, partitions, basis_inv, vertex_offsets)
    status = _desaturate(tables, wrench, priority, out, work)
    if status < 0:
        # fall back to the clipped pseudo-inverse solution
        for i in range(n):
            acc = 0.0
            for c in range(4):
                acc += B_pinv[i, c] * wrench[c]
            out[i] = acc
        status = 1
    _clip_thrusts(out, f_min, f_max)
    return status


@njit(cache=True, error_model="numpy", _nrt=False)
def rotor_stage(t, x, rot, rB, rBp, rfmax, rpart, rbinv, rvoff, ws, wr, wsr, dx, row, sig):
    """Replace the commanded wrench ``ws[wr:wr+4]`` by the rotors' wrench; returns saturation.

    ``ws[wsr:wsr+W_ROTOR_SCRATCH]`` is scratch. ``rot`` as laid out by rotors.config.
    """
    n = int(rot[R_N])
    ideal = rot[R_ENABLED] == 2.0
    k = 1 if (rot[R_INFORMED] != 0.0 and t >= rot[R_FAIL_TIME]) else 0
    nb = int(rot[R_NB1]) if k == 1 else int(rot[R_NB0])
    f_cmd = ws[wsr : wsr + n]
    f_act = ws[wsr + 8 : wsr + 8 + n]
    work = ws[wsr + 16 : wsr + 16 + 96]
    wrench = ws[wr : wr + 4]
    sat = allocate(
        wrench,
        rB[k, :, :n],
        rBp[k, :n, :],
        rot[R_F_MIN],
        rfmax[k, :n],
        rpart[k, :nb, :n],
        rbinv[k, :nb],
        rvoff[k, :nb],
        int(rot[R_PRIORITY]),
        f_cmd,
        work,
    )
    failed = int(rot[R_FAILED])
    motor = rot[R_MOTOR] != 0.0
    for i in range(n):
        f = x[ROTOR_OFFSET + i] if motor else f_cmd[i]
        if motor:
            dx[row, ROTOR_OFFSET + i] = motor_derivative(f_cmd[i], f, rot[R_TAU], rot[R_MAX_RATE])
        f_act[i] = rotor_health(t, failed, rot[R_FAIL_TIME], rot[R_FRACTION], i) * f
        sig[Sig.F0 + i] = f_act[i]
    if ideal:
        return 0.0
    # The rotors' real wrench uses the healthy effectiveness (the failure is in the thrust).
    for r in range(4):
        acc = 0.0
        for i in range(n):
            acc += rB[0, r, i] * f_act[i]
        ws[wr + r] = acc
    return float(sat)
