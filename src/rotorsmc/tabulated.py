"""Tabulated signals: a table of samples read from CSV or Parquet, validated once at load.

A table is a time column and value columns, all finite, with strictly increasing times and at
least two rows. It is read when the disturbance term or reference that names it is built (a
scenario's load), never while a run integrates; the kernel and the reference model only see
the arrays (docs/tabulated-signals.md).

CSV: the first line that is neither blank nor starts with ``#`` is the header (column names);
every following non-comment line is one row of numbers. Parquet: every column of the file
(read with pyarrow). Interpolation between samples is ``linear`` (the piecewise-linear
interpolant, exact for a table sampled from a line) or ``zoh`` (each sample holds until the
next one).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .errors import ConfigError

INTERPOLATIONS = ("linear", "zoh")
"""How a table is read between its samples: index = the kernel's code."""
LINEAR, ZOH = range(2)

OUTSIDE_MODES = ("hold", "zero", "error")
"""What a disturbance table gives outside its time span: the end value, 0, or refuse a run
that reaches past it (checked when the run is laid out). Index = the kernel's code."""
HOLD, ZERO, ERROR = range(3)

SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}

_CACHE: dict[tuple[str, int, int], dict[str, np.ndarray]] = {}


def choice(field_name: str, value: object, choices: tuple[str, ...]) -> int:
    """Index of ``value`` in ``choices`` (the kernel's code), else a ConfigError."""
    if value not in choices:
        raise ConfigError(field_name, value, f"must be one of {list(choices)}")
    return choices.index(value)


def _read_csv(path: Path, field_name: str) -> dict[str, np.ndarray]:
    with path.open(newline="") as fh:
        lines = [
            (i, line)
            for i, line in enumerate(fh, start=1)
            if line.strip() and not line.lstrip().startswith("#")
        ]
    if not lines:
        raise ConfigError(field_name, str(path), "has no header row")
    header = [h.strip() for h in next(csv.reader([lines[0][1]]))]
    if len(set(header)) != len(header):
        raise ConfigError(field_name, str(path), f"repeats a column name in its header {header}")
    rows = []
    for lineno, row in zip(
        (i for i, _ in lines[1:]), csv.reader(line for _, line in lines[1:]), strict=True
    ):
        if len(row) != len(header):
            raise ConfigError(
                field_name,
                str(path),
                f"line {lineno} has {len(row)} cells, the header {len(header)}",
            )
        try:
            rows.append([float(c) if c.strip() else math.nan for c in row])
        except ValueError:
            bad = next(c for c in row if not _is_float(c))
            raise ConfigError(
                field_name, str(path), f"line {lineno}: {bad.strip()!r} is not a number"
            ) from None
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: np.ascontiguousarray(data[:, j]) for j, name in enumerate(header)}


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return not text.strip()
    return True


def _read_parquet(path: Path, field_name: str) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise ConfigError(
            field_name, str(path), f"is not a readable Parquet file ({exc})"
        ) from None
    out = {}
    for name in table.column_names:
        column = table.column(name)
        try:
            out[name] = np.asarray(column.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            out[name] = None  # not numeric: an error only if a term reads it
    return out


def read_columns(path: str | Path, field_name: str) -> dict[str, np.ndarray | None]:
    """Every column of the CSV or Parquet file ``path`` as a float array (None for a
    non-numeric Parquet column); errors name ``field_name`` (the ``file`` key)."""
    p = Path(path)
    kind = SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise ConfigError(
            field_name, str(path), f"must end in one of {sorted(SUFFIXES)} (CSV or Parquet)"
        )
    try:
        st = p.stat()
    except OSError as exc:
        raise ConfigError(field_name, str(path), f"cannot be read ({exc.strerror})") from None
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _CACHE:  # several terms often read one file
        try:
            _CACHE[key] = (_read_csv if kind == "csv" else _read_parquet)(p, field_name)
        except OSError as exc:
            raise ConfigError(field_name, str(path), f"cannot be read ({exc.strerror})") from None
    return _CACHE[key]


def _column(columns: dict, name: str, field_name: str, path: str) -> np.ndarray:
    if name not in columns:
        raise ConfigError(
            field_name, name, f"is not a column of {path}; its columns: {', '.join(columns)}"
        )
    values = columns[name]
    if values is None:
        raise ConfigError(field_name, name, f"is not a numeric column of {path}")
    return values


@dataclass(frozen=True)
class Samples:
    """The validated samples of a table: ``times`` (s, strictly increasing, >= 2) and one
    float array per requested column (in the column's unit), all finite."""

    times: np.ndarray = field(repr=False)
    columns: dict[str, np.ndarray] = field(repr=False)


def load_samples(
    path: str | Path,
    time_column: str,
    columns: dict[str, str],
    *,
    prefix: str,
    time_offset: float = 0.0,
) -> Samples:
    """Read ``path`` and check its ``time_column`` and ``columns`` (key -> column name).

    Errors name the field under ``prefix`` (``disturbance`` -> ``disturbance.file``,
    ``disturbance.time_column``, ``disturbance.column``; a reference's ``reference.columns.x``).
    The returned times are the table's minus ``time_offset`` (s): the table's time
    ``t + time_offset`` plays at simulation time ``t``.
    """
    table = read_columns(path, f"{prefix}.file")
    times = _column(table, time_column, f"{prefix}.time_column", str(path))
    if times.size < 2:
        raise ConfigError(f"{prefix}.file", str(path), f"has {times.size} rows; at least 2 needed")
    bad = np.flatnonzero(~np.isfinite(times))
    if bad.size:
        raise ConfigError(
            f"{prefix}.time_column", time_column, f"is not finite in row {int(bad[0]) + 1}"
        )
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        r = int(np.flatnonzero(steps <= 0.0)[0]) + 2
        raise ConfigError(
            f"{prefix}.time_column",
            time_column,
            f"must increase strictly; row {r} ({float(times[r - 1])!r} s) does not exceed the "
            f"one before it ({float(times[r - 2])!r} s)",
        )
    out = {}
    for key, name in columns.items():
        f = f"{prefix}.{key}"
        values = _column(table, name, f, str(path))
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ConfigError(f, name, f"has a NaN or infinite value in row {int(bad[0]) + 1}")
        out[key] = np.array(values, dtype=float)
    return Samples(np.array(times - time_offset, dtype=float), out)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, _nrt=False, inline="always")
def segment(table, s0, n, t, hint):
    """j in [0, n-2] with ``times[j] <= t < times[j+1]`` for ``times = table[s0:s0+n]``
    (0 before the table, n-2 from its last time on). ``hint`` and the segment after it are
    tried first (O(1) for times that advance by less than a sample), else a binary search."""
    j = min(max(hint, 0), n - 2)
    if table[s0 + j] <= t:
        if j == n - 2 or t < table[s0 + j + 1]:
            return j
        if j + 1 == n - 2 or t < table[s0 + j + 2]:
            return j + 1
    elif j == 0:
        return 0
    if t < table[s0]:
        return 0
    lo, hi = 0, n - 1
    if t >= table[s0 + hi]:
        return n - 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[s0 + mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


def resolve_data_paths(document: dict, base_dir: str | Path) -> dict:
    """A parsed scenario document with the relative ``file`` of every tabulated term and
    reference made relative to ``base_dir`` (the scenario file's directory)."""
    base = Path(base_dir)

    def fix(table: object) -> object:
        if isinstance(table, dict) and isinstance(table.get("file"), str):
            f = table["file"]
            if not os.path.isabs(f):
                return {**table, "file": str(base / f)}
        return table

    out = dict(document)
    if isinstance(out.get("reference"), dict) and out["reference"].get("kind") == "tabulated":
        out["reference"] = fix(out["reference"])
    dist = out.get("disturbances")
    if isinstance(dist, dict) and isinstance(dist.get("terms"), list):
        terms = [
            fix(t) if isinstance(t, dict) and t.get("type") == "tabulated" else t
            for t in dist["terms"]
        ]
        out["disturbances"] = {**dist, "terms": terms}
    return out
