"""Performance metrics: error integrals, control energy (eq 58), chattering.

Readings of the paper: docs/paper-notes.md, E1-E2.

The error is the translational tracking error ``e = (x, y, z) - ref`` in m. Integrals use the
trapezoidal rule on the fixed step. Two totals are reported, both labelled: ``iae`` etc. are
the **sum over the three axes** (the reading under which the paper's Table 3 is compared), and
``iae_norm``/``itae_norm`` integrate the Euclidean norm ``‖e‖``; for the squared criteria the
two coincide (``ise_norm = ise``). Energy ``E_T = ∫ u^T u dt`` is given on the applied inputs
``(u_z, τφ, τθ, τψ)`` (N² and N² m² s) and on the control actions ``(ū_z, τφ, τθ, τψ)``.

The same compiled accumulators serve the simulator (online, every step, no logging needed)
and :func:`compute_metrics` (offline, on arrays), so there is one implementation.
"""

from __future__ import annotations

import math

import numpy as np

from .compiled.layout import (
    A_E_ACT,
    A_E_IN,
    A_HP,
    A_IAE,
    A_IAE_NORM,
    A_ISE,
    A_ITAE,
    A_ITAE_NORM,
    A_ITSE,
    A_PEAK_ACT,
    A_PEAK_IN,
    A_ROTOR_PEAK,
    A_SAT,
    A_TV,
    N_ACC,
)
from .compiled.metrics import (
    _offline,
)
from .conventions import CONTROL_NAMES, INPUT_NAMES

AXES = ("x", "y", "z")

DEFAULT_HF_CUTOFF = 5.0
"""Cut-off (Hz) of the first-order high-pass filter behind the high-frequency power index."""


def high_pass_alpha(step: float, cutoff: float = DEFAULT_HF_CUTOFF) -> float:
    """Coefficient of the discrete first-order high-pass filter with ``cutoff`` Hz."""
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return tau / (tau + step)


def compute_metrics(
    time: np.ndarray,
    error: np.ndarray,
    inputs: np.ndarray,
    actions: np.ndarray | None = None,
    saturated: np.ndarray | None = None,
    rotor_thrusts: np.ndarray | None = None,
    hf_cutoff: float = DEFAULT_HF_CUTOFF,
) -> dict[str, float]:
    """Metrics of sampled signals on a uniform time grid.

    ``time`` (n,) s; ``error`` (n, 3) m; ``inputs`` and ``actions`` (n, 4) in the units of
    :data:`INPUT_NAMES` and :data:`CONTROL_NAMES`. Returns the same dict as a simulation.
    """
    time = np.ascontiguousarray(time, dtype=float)
    n = time.size
    if n < 2:
        raise ValueError("compute_metrics needs at least two samples")
    h = float(time[1] - time[0])
    if not np.allclose(np.diff(time), h, rtol=1e-9, atol=1e-12):
        raise ValueError("compute_metrics needs a uniform time grid")
    actions = inputs if actions is None else actions
    sat = np.zeros(n) if saturated is None else np.asarray(saturated, dtype=float)
    thr = np.zeros((n, 0)) if rotor_thrusts is None else np.asarray(rotor_thrusts, dtype=float)
    acc = np.zeros(N_ACC)
    u = np.ascontiguousarray(np.column_stack([inputs, actions, thr]), dtype=float)
    _offline(
        acc,
        time,
        np.ascontiguousarray(error, dtype=float),
        u,
        sat,
        h,
        high_pass_alpha(h, hf_cutoff),
        thr.shape[1],
    )
    return summarize(acc, float(time[-1] - time[0]), thr.shape[1])


def summarize(acc: np.ndarray, duration: float, n_rotors: int = 0) -> dict[str, float]:
    """Turn an accumulator array into the named metrics (see the module docstring)."""
    m: dict[str, float] = {}
    for name, off in (("iae", A_IAE), ("itae", A_ITAE), ("ise", A_ISE), ("itse", A_ITSE)):
        for a, ax in enumerate(AXES):
            m[f"{name}_{ax}"] = float(acc[off + a])
        m[name] = float(acc[off : off + 3].sum())
    m["iae_norm"] = float(acc[A_IAE_NORM])
    m["itae_norm"] = float(acc[A_ITAE_NORM])
    m["ise_norm"] = m["ise"]
    m["itse_norm"] = m["itse"]
    m["energy_inputs"] = float(acc[A_E_IN : A_E_IN + 4].sum())
    m["energy_actions"] = float(acc[A_E_ACT : A_E_ACT + 4].sum())
    d = max(duration, 1e-300)
    tv = 0.0
    for c in range(4):
        m[f"energy_{INPUT_NAMES[c]}_input"] = float(acc[A_E_IN + c])
        m[f"energy_{CONTROL_NAMES[c]}_action"] = float(acc[A_E_ACT + c])
        m[f"rms_{CONTROL_NAMES[c]}"] = math.sqrt(max(acc[A_E_ACT + c], 0.0) / d)
        m[f"peak_{CONTROL_NAMES[c]}"] = float(acc[A_PEAK_ACT + c])
        m[f"peak_input_{INPUT_NAMES[c]}"] = float(acc[A_PEAK_IN + c])
        m[f"chattering_{CONTROL_NAMES[c]}"] = float(acc[A_TV + c]) / d
        m[f"hf_power_{CONTROL_NAMES[c]}"] = float(acc[A_HP + c]) / d
        tv += float(acc[A_TV + c])
    m["chattering"] = tv / d
    m["time_in_saturation"] = float(acc[A_SAT])
    for r in range(n_rotors):
        m[f"peak_rotor_thrust_{r + 1}"] = float(acc[A_ROTOR_PEAK + r])
    return m


TABLE3_METRICS = ("iae", "itae", "ise", "itse")
PAPER_TABLE3 = {
    "pd": {
        "iae": 64.6069,
        "itae": 3248.7833,
        "ise": 43.1353,
        "itse": 2170.9200,
        "energy": 8905.4839,
    },
    "rc": {"iae": 29.8830, "itae": 1442.2882, "ise": 9.8079, "itse": 450.7579, "energy": 9041.6110},
    "ismc": {
        "iae": 11.2153,
        "itae": 571.4193,
        "ise": 1.5070,
        "itse": 77.0232,
        "energy": 28262.3408,
    },
}
"""The paper's Table 3 and the energies of eq 58 quoted after it (N² m² s)."""
