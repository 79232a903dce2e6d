"""Tabulated signals: a table of samples read from CSV or Parquet, validated once at load.

A table is a time column and value columns, all finite, with strictly increasing times and at
least two rows. It is read when the disturbance term or reference that names it is built (a
scenario's load), never while a run integrates; the kernel and the reference model only see
the arrays (docs/tabulated-signals.md).

CSV: the first line that is neither blank nor starts with ``#`` is the header (column names);
every following non-comment line is one row of numbers. Only the columns a run reads are kept:
pyarrow's streaming CSV reader converts them block by block (memory about the size of those
columns as numbers, not of the text); a file it cannot take as it is (a comment after the
header, a ragged row, a cell that is not a number, another encoding) is read again line by
line, which names the line at fault. Parquet: the columns a run reads (pyarrow).
Interpolation between samples is ``linear`` (the piecewise-linear interpolant, exact for a
table sampled from a line) or ``zoh`` (each sample holds until the next one).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError

INTERPOLATIONS = ("linear", "zoh")
"""How a table is read between its samples: index = the kernel's code."""

OUTSIDE_MODES = ("hold", "zero", "error")
"""What a disturbance table gives outside its time span: the end value, 0, or refuse a run
that reaches past it (checked when the run is laid out). Index = the kernel's code."""

SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
"""Units a plain numeric time column may be in (``time_unit``): seconds per unit."""

SPAN_WARNING_RATIO = 10.0
"""A table whose time span is this many times shorter or longer than the run it plays in
gets a one-line warning (a time column in ms read as s spans 1000 x the run)."""

_CACHE: dict[tuple, tuple[dict[str, np.ndarray | None], dict[str, str], list[str]]] = {}
"""Tables read in this process by (file, its mtime and size): the columns read so far, their
time units, and every column name of the file."""


def choice(field_name: str, value: object, choices: tuple[str, ...]) -> int:
    """Index of ``value`` in ``choices`` (the kernel's code), else a ConfigError."""
    if value not in choices:
        raise ConfigError(field_name, value, f"must be one of {list(choices)}")
    return choices.index(value)


CSV_BLOCK_BYTES = 1 << 20
"""Bytes of CSV text pyarrow's streaming reader converts at a time (1 MiB: 4 MiB blocks
peaked ~90 MB higher for a 178 MB file, at the same speed)."""


def _csv_header(path: Path) -> tuple[list[str], int] | None:
    """The header's cells and the byte offset of the line after it, if the file's first
    64 KiB show them as plain UTF-8 (None: leave the file to the careful reader)."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if b"\x00" in head:  # UTF-16 or binary: the careful reader names the encoding
        return None
    pos = 3 if head.startswith(b"\xef\xbb\xbf") else 0
    while True:
        end = head.find(b"\n", pos)
        if end < 0:
            return None
        try:
            text = head[pos:end].decode("utf-8")
        except UnicodeDecodeError:
            return None
        if text.strip() and not text.lstrip().startswith("#"):
            return [h.strip() for h in next(csv.reader([text.rstrip("\r")]))], end + 1
        pos = end + 1


def _read_csv_arrow(path: Path, wanted: frozenset[str] | None):
    """(columns, names) by pyarrow's streaming reader, or None where the file is not plain
    (then :func:`_read_csv_lines` reads it and names what is wrong)."""
    import pyarrow as pa
    from pyarrow import csv as pa_csv

    found = _csv_header(path)
    if found is None:
        return None
    names, body = found
    if len(set(names)) != len(names) or "" in names:
        return None
    keep = [n for n in names if wanted is None or n in wanted]
    if not keep:  # the names alone: the header says them
        return {}, names
    chunks: dict[str, list[np.ndarray]] = {n: [] for n in keep}
    try:
        with open(path, "rb") as fh:
            fh.seek(body)
            reader = pa_csv.open_csv(
                fh,
                read_options=pa_csv.ReadOptions(
                    column_names=names, block_size=CSV_BLOCK_BYTES, use_threads=False
                ),
                convert_options=pa_csv.ConvertOptions(
                    column_types={n: pa.float64() for n in names},
                    include_columns=keep,
                    null_values=[""],  # an empty cell is NaN, as the careful reader has it
                    strings_can_be_null=False,
                ),
            )
            for batch in reader:
                for n in keep:
                    column = batch.column(n)
                    chunks[n].append(column.to_numpy(zero_copy_only=False).astype(float))
    except (pa.ArrowException, UnicodeDecodeError, ValueError):
        return None  # not plain: the careful reader says where
    columns = {
        n: np.ascontiguousarray(np.concatenate(c) if c else np.zeros(0)) for n, c in chunks.items()
    }
    return columns, names


def _read_csv(path: Path, field_name: str, wanted: frozenset[str] | None = None):
    """(columns, names): the ``wanted`` columns (every one for None) of the CSV file and
    its header's names."""
    fast = _read_csv_arrow(path, wanted)
    if fast is not None:
        return fast
    columns = _read_csv_lines(path, field_name)
    names = list(columns)
    return {n: v for n, v in columns.items() if wanted is None or n in wanted}, names


def _read_csv_lines(path: Path, field_name: str) -> dict[str, np.ndarray]:
    """Every column, line by line: slow, and the one that names a line at fault."""
    import io

    from .io import read_text

    with io.StringIO(read_text(path, field_name), newline="") as fh:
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


def _read_parquet(path: Path, field_name: str, wanted: frozenset[str] | None = None):
    """(columns, time units, names) of the ``wanted`` columns (every one for None)."""
    import pyarrow.parquet as pq

    try:
        names = list(pq.read_schema(path).names)
        keep = [n for n in names if wanted is None or n in wanted]
        table = pq.read_table(path, columns=keep)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise ConfigError(
            field_name, str(path), f"is not a readable Parquet file ({exc})"
        ) from None
    import pyarrow as pa

    out: dict[str, np.ndarray | None] = {}
    units: dict[str, str] = {}
    for name in table.column_names:
        column = table.column(name)
        kind = column.type
        if pa.types.is_duration(kind) or pa.types.is_timestamp(kind):
            # A time with a unit: converted to seconds (a timestamp from the first row).
            ticks = np.asarray(column.cast(pa.int64()).to_numpy(zero_copy_only=False))
            per_s = {"s": 1, "ms": 1_000, "us": 1_000_000, "ns": 1_000_000_000}[kind.unit]
            if pa.types.is_timestamp(kind) and ticks.size:
                ticks = ticks - ticks[0]
            out[name] = ticks.astype(float) / per_s
            units[name] = str(kind)
            continue
        try:
            out[name] = np.asarray(column.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError, pa.ArrowException):
            out[name] = None  # not numeric: an error only if a term reads it
    return out, units, names


def read_columns(
    path: str | Path, field_name: str, columns: tuple[str, ...] | None = None
) -> dict[str, np.ndarray | None]:
    """The ``columns`` (every one for None) of the CSV or Parquet file ``path`` that it has,
    each as a float array (None for a non-numeric Parquet column; a Parquet duration or
    timestamp column in seconds, a timestamp from its first row); errors name
    ``field_name`` (the ``file`` key)."""
    return _read_table(path, field_name, columns)[0]


def column_names(path: str | Path, field_name: str) -> list[str]:
    """Every column name of the CSV or Parquet file ``path``, in the file's order."""
    return _read_table(path, field_name, ())[2]


def _read_table(path: str | Path, field_name: str, columns: tuple[str, ...] | None = None):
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
    entry = _CACHE.get(key)
    if entry is not None:  # several terms often read one file: read only what is new
        values, units, names = entry
        wanted = set(names) if columns is None else set(columns) & set(names)
        if wanted <= set(values):
            return entry
        missing: frozenset[str] | None = frozenset(wanted - set(values))
    else:
        missing = None if columns is None else frozenset(columns)
    try:
        if kind == "csv":
            read, names = _read_csv(p, field_name, missing)
            read_units: dict[str, str] = {}
        else:
            read, read_units, names = _read_parquet(p, field_name, missing)
    except OSError as exc:
        raise ConfigError(field_name, str(path), f"cannot be read ({exc.strerror})") from None
    if entry is not None:
        read, read_units = {**entry[0], **read}, {**entry[1], **read_units}
    _CACHE[key] = (read, read_units, names)
    return _CACHE[key]


def _column(columns: dict, name: str, field_name: str, path: str, names: list[str]) -> np.ndarray:
    if name not in columns:
        raise ConfigError(
            field_name, name, f"is not a column of {path}; its columns: {', '.join(names)}"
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
    time_unit: str | None = None,
) -> Samples:
    """Read ``path`` and check its ``time_column`` and ``columns`` (key -> column name).

    Errors name the field under ``prefix`` (``disturbance`` -> ``disturbance.file``,
    ``disturbance.time_column``, ``disturbance.column``; a reference's ``reference.columns.x``).
    A plain numeric time column is in ``time_unit`` (:data:`TIME_UNITS`, default seconds); a
    Parquet duration or timestamp column carries its own unit and is converted to seconds (a
    timestamp from the first row), so ``time_unit`` must then be ``s`` or None. The returned times
    are the table's in seconds minus ``time_offset`` (s): the table's time
    ``t + time_offset`` plays at simulation time ``t``.
    """
    unit_field = prefix.partition(".")[0] + ".time_unit"
    if time_unit is not None and time_unit not in TIME_UNITS:
        raise ConfigError(unit_field, time_unit, f"must be one of {list(TIME_UNITS)}")
    wanted = (time_column, *columns.values())  # only what the run reads
    table, typed_columns, names = _read_table(path, f"{prefix}.file", wanted)
    times = _column(table, time_column, f"{prefix}.time_column", str(path), names)
    typed = typed_columns.get(time_column)
    if typed is not None and time_unit not in (None, "s"):
        raise ConfigError(
            unit_field,
            time_unit,
            f"the time column {time_column!r} of {path} is a {typed} column and carries its "
            "own unit; leave time_unit out (or 's')",
        )
    if time_unit is not None and time_unit != "s":
        times = times * TIME_UNITS[time_unit]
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
        values = _column(table, name, f, str(path), names)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ConfigError(f, name, f"has a NaN or infinite value in row {int(bad[0]) + 1}")
        out[key] = np.array(values, dtype=float)
    return Samples(np.array(times - time_offset, dtype=float), out)


def span_warning(times: np.ndarray, duration: float, field_name: str, path: str) -> str | None:
    """One line when a table's time span (s) is far (:data:`SPAN_WARNING_RATIO`) from the
    run's ``duration`` (s): the usual sign of a time column in ms or us read as seconds."""
    span = float(times[-1] - times[0])
    if duration <= 0 or span <= 0:
        return None
    if span > SPAN_WARNING_RATIO * duration or span * SPAN_WARNING_RATIO < duration:
        return (
            f"{field_name} = {path!r}: the table spans {span:.6g} s, the run {duration:g} s; "
            "if its time column is not in seconds, give time_unit ('ms' or 'us')"
        )
    return None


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
