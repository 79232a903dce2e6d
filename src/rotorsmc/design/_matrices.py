"""Checked conversions of user matrices, shared by the design and linear-RC modules (private).

Every check raises :class:`rotorsmc.errors.ConfigError` naming the argument; the design modules
(:mod:`~rotorsmc.design.regular_form`, :mod:`~rotorsmc.design.ellipsoid_lmi`,
:mod:`~rotorsmc.design.sliding_bounds`, :mod:`~rotorsmc.design.surface_filter`) and the linear
RC (:mod:`rotorsmc.linear.rc`, :mod:`rotorsmc.linear.simulation`) import them under their old
private names.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError

# --------------------------------------------------------------------------- design checks


def matrix(name: str, value: object, shape: tuple[int | None, int | None] | None = None):
    """Return ``value`` as a finite 2-D float array; a scalar becomes a 1x1 matrix."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real matrix") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ConfigError(name, value, f"must be a 2-D matrix (or a scalar), got ndim {arr.ndim}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    if shape is not None:
        for axis, want in enumerate(shape):
            if want is not None and arr.shape[axis] != want:
                raise ConfigError(name, value, f"must have shape {shape}, got {arr.shape}")
    return arr


def positive(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real number") from exc
    if not (math.isfinite(x) and x > 0.0):
        raise ConfigError(name, value, "must be finite and > 0")
    return x


def nonnegative(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be a real number") from exc
    if not (math.isfinite(x) and x >= 0.0):
        raise ConfigError(name, value, "must be finite and >= 0")
    return x


def symmetric(name: str, value: object, size: int | None = None) -> np.ndarray:
    arr = matrix(name, value, (size, size))
    if arr.shape[0] != arr.shape[1]:
        raise ConfigError(name, value, f"must be square, got shape {arr.shape}")
    scale = max(1.0, float(np.max(np.abs(arr))))
    if np.max(np.abs(arr - arr.T)) > 1e-10 * scale:
        raise ConfigError(name, value, "must be symmetric")
    return 0.5 * (arr + arr.T)


def gain(name: str, value: object, m: int) -> np.ndarray:
    """A gain as an ``m x m`` matrix: a scalar or length-m vector is a diagonal matrix."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.ndim == 1:
        if arr.shape[0] != m:
            raise ConfigError(name, value, f"must have {m} diagonal entries, got {arr.shape[0]}")
        arr = np.diag(arr)
    return matrix(name, arr, (m, m))


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy (float, or complex for complex input)."""
    arr = np.array(arr, dtype=np.result_type(arr, float))
    arr.setflags(write=False)
    return arr


def he(M: np.ndarray) -> np.ndarray:
    """``He(M) = M + M^T``."""
    return M + M.T


def lambda_max_sym(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


# ----------------------------------------------------------------------- linear-RC checks


def frozen_float(arr: np.ndarray) -> np.ndarray:
    """A read-only float copy."""
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


def float_array(name: str, value: object) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, "must be real numbers") from exc


def finite_array(name: str, value: object, ndim: int) -> np.ndarray:
    arr = float_array(name, value)
    if arr.ndim != ndim:
        raise ConfigError(name, value, f"must be {ndim}-dimensional, got ndim {arr.ndim}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    return arr


def diagonal(name: str, value: object, m: int, *, positive: bool) -> np.ndarray:
    """A length-m diagonal from a scalar or a sequence."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(name, value, f"must be a number or {m} numbers") from exc
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ConfigError(name, value, f"must be a number or {m} numbers (one per input)")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    if positive and np.any(arr <= 0.0):
        raise ConfigError(name, value, "every entry must be > 0")
    if not positive and np.any(arr < 0.0):
        raise ConfigError(name, value, "every entry must be >= 0")
    return arr
