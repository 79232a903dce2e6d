"""Boundary validation shared by every parameter dataclass: one check, one message style.

Each check raises :class:`rotorsmc.errors.ConfigError` naming the field and its value.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError


def number(field: str, value: object, *, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float (> 0 if ``positive``, >= 0 if ``nonneg``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(field, value, "must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(field, value, "must be finite")
    if positive and v <= 0.0:
        raise ConfigError(field, value, "must be > 0")
    if nonneg and v < 0.0:
        raise ConfigError(field, value, "must be >= 0")
    return v


def table_keys(section: str, table: object, valid) -> dict:
    """``table`` itself, after checking it is a TOML table with only ``valid`` keys."""
    if not isinstance(table, dict):
        raise ConfigError(section, table, "must be a table")
    for k in table:
        if k not in valid:
            raise ConfigError(
                f"{section}.{k}" if section else k,
                table[k],
                f"unknown key; valid keys: {', '.join(valid)}",
            )
    return table
