"""The run's metrics from its samples at every step (docs/paper-notes.md, Table 3 and eq 58).

Error criteria on the translational error ``e = (x, y, z) - ref`` (m) by the trapezoidal rule
on the fixed step: IAE ``∫|e|``, ITAE ``∫t|e|``, ISE ``∫e²``, ITSE ``∫t e²`` per axis and summed
over the axes (``iae`` ...), and the Euclidean-norm variants. Energy eq 58 ``∫uᵀu dt`` on the
applied inputs (u_z, τφ, τθ, τψ) and on the control actions (ū_z, τφ, τθ, τψ). Beyond the
paper: peaks, RMS, chattering (total variation per second), high-frequency power (a
first-order high-pass at 5 Hz), time in saturation, peak rotor thrusts. The keys are those of
:func:`rotorsmc.metrics.summarize`.
"""

from __future__ import annotations

import math

import numpy as np

from ..conventions import CONTROL_NAMES, INPUT_NAMES
from ..metrics import AXES, high_pass_alpha


def trapezoid_weights(n_samples: int, step: float) -> np.ndarray:
    """Weights (s) of the trapezoidal rule on ``n_samples`` equally spaced samples."""
    w = np.full(n_samples, step)
    w[0] = w[-1] = 0.5 * step
    if n_samples == 1:
        w[0] = 0.0
    return w


def high_pass(signal: np.ndarray, alpha: float) -> np.ndarray:
    """First-order high-pass ``y_k = α (y_{k-1} + u_k - u_{k-1})``, ``y_0 = 0``."""
    y = np.zeros_like(signal)
    for k in range(1, signal.size):
        y[k] = alpha * (y[k - 1] + signal[k] - signal[k - 1])
    return y


def run_metrics(
    time: np.ndarray,
    error: np.ndarray,
    inputs: np.ndarray,
    actions: np.ndarray,
    saturated: np.ndarray,
    rotor_thrusts: np.ndarray,
    step: float,
) -> dict[str, float]:
    """Metrics of samples 0..k of one run (``time`` (k+1,), ``error`` (k+1, 3) m, ``inputs``
    and ``actions`` (k+1, 4), ``saturated`` (k+1,), ``rotor_thrusts`` (k+1, n_rotors))."""
    w = trapezoid_weights(time.size, step)
    duration = max(float(time[-1] - time[0]), 1e-300)
    m: dict[str, float] = {}
    abs_e = np.abs(error)
    for name, integrand in (
        ("iae", abs_e),
        ("itae", time[:, None] * abs_e),
        ("ise", abs_e**2),
        ("itse", time[:, None] * abs_e**2),
    ):
        per_axis = w @ integrand
        for a, ax in enumerate(AXES):
            m[f"{name}_{ax}"] = float(per_axis[a])
        m[name] = float(per_axis.sum())
    norm = np.sqrt((error**2).sum(axis=1))
    m["iae_norm"] = float(w @ norm)
    m["itae_norm"] = float(w @ (time * norm))
    m["ise_norm"] = m["ise"]
    m["itse_norm"] = m["itse"]
    energy_in = w @ inputs**2
    energy_act = w @ actions**2
    m["energy_inputs"] = float(energy_in.sum())
    m["energy_actions"] = float(energy_act.sum())
    alpha = high_pass_alpha(step)
    total_variation = 0.0
    for c in range(4):
        tv = float(np.abs(np.diff(actions[:, c])).sum())
        hp = high_pass(actions[:, c], alpha)
        m[f"energy_{INPUT_NAMES[c]}_input"] = float(energy_in[c])
        m[f"energy_{CONTROL_NAMES[c]}_action"] = float(energy_act[c])
        m[f"rms_{CONTROL_NAMES[c]}"] = math.sqrt(max(float(energy_act[c]), 0.0) / duration)
        m[f"peak_{CONTROL_NAMES[c]}"] = float(np.abs(actions[:, c]).max())
        m[f"peak_input_{INPUT_NAMES[c]}"] = float(np.abs(inputs[:, c]).max())
        m[f"chattering_{CONTROL_NAMES[c]}"] = tv / duration
        # The compiled accumulator weighs y_k by the weight of sample k (trapezoid).
        m[f"hf_power_{CONTROL_NAMES[c]}"] = float(w @ hp**2) / duration
        total_variation += tv
    m["chattering"] = total_variation / duration
    m["time_in_saturation"] = float(w @ saturated)
    for r in range(rotor_thrusts.shape[1]):
        m[f"peak_rotor_thrust_{r + 1}"] = float(max(rotor_thrusts[:, r].max(), 0.0))
    return m
