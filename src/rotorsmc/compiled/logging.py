"""The compiled log of a run: every ``log_every``-th sample (time, state, signals) and the min,
max and mean of every signal over the samples between two logged ones (the envelope the
figures draw; docs/performance.md for its cost).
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
        inv = 1.0 / count
        for i in range(sig.size):
            log_min[j, i] = env_min[i]
            log_max[j, i] = env_max[i]
            log_mean[j, i] = env_sum[i] * inv


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def envelope(env, sig, fresh):
    """Running min, max and sum of every signal between logged samples."""
    env_min, env_max, env_sum = env
    if fresh:
        for i in range(sig.size):
            v = sig[i]
            env_min[i] = v
            env_max[i] = v
            env_sum[i] = v
    else:
        for i in range(sig.size):
            v = sig[i]
            env_min[i] = min(env_min[i], v)
            env_max[i] = max(env_max[i], v)
            env_sum[i] += v
