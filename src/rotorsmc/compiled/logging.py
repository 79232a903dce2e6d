"""The compiled log of a run: every ``log_every``-th sample (time, state, signals) and the min,
max and mean of every signal over the samples between two logged ones (the envelope the
figures draw; docs/performance.md for its cost).

The running min and max live in two rows each (``env_min[2, n_signals]``, ``env_max[2,
n_signals]``): the ``i``-th sample since the previous logged one (``i = 0, 1, ...``) reads row
``(i - 1) & 1`` and writes row ``i & 1``. Updated in place (``lo[i] = min(lo[i], v)``), LLVM
makes the store conditional and vectorises it as a masked store, which is slow on some x86
processors (AMD: ~3 x the whole envelope's time); reading one row and writing the other keeps
every store unconditional, with the same comparisons in the same order (the same numbers).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False)
def log_sample(logs, j, t, x, sig, env, count):
    """Logged sample ``j``: time, state, signals, and (``count`` > 0) the min, max and mean of
    every signal over the ``count`` samples since the previous logged one (this one
    included); with ``count`` = 0 (log_every = 1) the envelope is the sample and not stored."""
    log_t, log_x, log_sig, log_min, log_max, log_mean = logs
    log_t[j] = t
    for i in range(x.size):
        log_x[j, i] = x[i]
    for i in range(sig.size):
        log_sig[j, i] = sig[i]
    if count > 0:
        env_min, env_max, env_sum = env
        row = (count - 1) & 1  # where the last sample wrote (envelope)
        inv = 1.0 / count
        for i in range(sig.size):
            log_min[j, i] = env_min[row, i]
            log_max[j, i] = env_max[row, i]
            log_mean[j, i] = env_sum[i] * inv


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def envelope(env, sig, count):
    """Running min, max and sum of every signal between logged samples: ``sig`` is the
    ``count``-th sample since the previous logged one (0: the first, which starts them)."""
    env_min, env_max, env_sum = env
    if count == 0:
        lo, hi = env_min[0], env_max[0]
        for i in range(sig.size):
            v = sig[i]
            lo[i] = v
            hi[i] = v
            env_sum[i] = v
    else:
        new, old = count & 1, (count - 1) & 1
        lo, hi = env_min[new], env_max[new]
        lo_old, hi_old = env_min[old], env_max[old]
        for i in range(sig.size):
            v = sig[i]
            lo[i] = min(lo_old[i], v)
            hi[i] = max(hi_old[i], v)
            env_sum[i] += v
