"""Boundary validation shared by every parameter dataclass: one check, one message style.

Each check raises :class:`rotorsmc.errors.ConfigError` naming the field and its value. A field
is named by its path as written in the file (``disturbances.terms[2].channel``,
``controller.subsystems.phi.K1``); a part built in Python that does not know where in a file it
sits names itself (``disturbance.channel``) and the loader respells the path with
:func:`under` / :func:`respelled`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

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


def respelled(exc: ConfigError, path: str, old: str = "") -> ConfigError:
    """``exc`` with its field named by its path in the file.

    A field ``old``, ``old.key`` or ``old[i]`` becomes ``path``, ``path.key`` or ``path[i]``;
    with ``old`` empty, a bare name ``key`` (no dot) becomes ``path.key``. Any other field is
    already a file path: ``exc`` itself is returned.
    """
    f = exc.field
    if old:
        if f != old and not f.startswith((f"{old}.", f"{old}[")):
            return exc
        new = path + f[len(old) :]
    else:
        if "." in f or f == path:
            return exc
        new = f"{path}.{f}"
    return ConfigError(new, exc.value, exc.reason)


@contextmanager
def under(path: str, old: str = "") -> Iterator[None]:
    """Re-raise a :class:`ConfigError` raised inside with its field :func:`respelled`."""
    try:
        yield
    except ConfigError as exc:
        new = respelled(exc, path, old)
        if new is exc:
            raise
        raise new from None


def memory_budget() -> int:
    """Bytes an allocation that scales with a parameter may take before it is refused up
    front: half of this machine's physical memory (8 GB where it cannot be read)."""
    import os

    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        total = 16 * 10**9
    return int(total // 2)


def check_allocation(
    field: str, value: object, need: float, what: str, hint: str = "lower it or shorten the run"
) -> None:
    """Refuse ``need`` bytes (``what`` they are, e.g. "2e+14 held random values") over
    :func:`memory_budget`, naming ``field`` = ``value`` and giving the estimate."""
    budget = memory_budget()
    if need > budget:
        raise ConfigError(
            field,
            value,
            f"would allocate about {need / 1e9:.3g} GB ({what}), over the "
            f"{budget / 1e9:.3g} GB this machine allows (half its memory); {hint}",
        )
