"""Files: self-describing time series (Parquet), JSON, atomic writes and atomic folders.

Every file is written to a temporary name in the same folder and renamed into place, so a
reader never sees a half-written file and an interrupted run loses only what it was writing.
A command's whole output folder is built beside it and swapped into place when complete
(:func:`atomic_directory`), so a folder never mixes two runs.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import json
import math
import os
import secrets
import shutil
import signal
import stat
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .conventions import (
    CHANNELS,
    CONTROL_UNITS,
    INPUT_UNITS,
    N_PLANT,
    N_ROTORS_MAX,
    SENSED_SIGNAL_NAMES,
    SIGNAL_NAMES,
    STATE_NAMES,
    STATE_UNITS,
    SUBSYSTEMS,
    controller_state_block,
    log_columns,
)
from .errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import SimulationResult


def temporary_sibling(path: Path) -> Path:
    """A fresh name ``.{name}.<random>.tmp`` beside ``path``, not yet created.

    Callers create it inside their ``try`` (mode ``"xb"``), so that an interrupt that lands
    right after the file appears still finds its name to remove (``mkstemp`` returns the name
    only once the file exists, which leaves a window where Ctrl-C strands an empty file)."""
    return path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"


def remove_stale_temporaries(folder: Path, older_than_s: float = 60.0) -> int:
    """Remove the temporaries of :func:`atomic_write_bytes` that a killed process (SIGKILL,
    power loss) left in ``folder``; how many. A live write holds its temporary for
    milliseconds, so one untouched for ``older_than_s`` seconds is nobody's."""
    if not folder.is_dir():
        return 0
    cutoff = time.time() - older_than_s
    stale = [p for p in folder.glob(".*.tmp") if p.is_file() and p.stat().st_mtime < cutoff]
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(path)
    try:
        with open(tmp, "xb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _owned(rel: str, owned: Iterable[str]) -> bool:
    return any(fnmatch.fnmatchcase(rel, pattern) for pattern in owned)


def _carry_over(
    old: Path,
    new: Path,
    owned: tuple[str, ...],
    moves: list,
    rel: str = "",
    skip: tuple[str, ...] = (),
) -> None:
    """Move into ``new`` every entry of ``old`` that ``new`` lacks and that is not ``owned``
    (nor, at the top, a name starting with one of ``skip``); folders present in both are
    merged entry by entry. ``moves`` records (to, from)."""
    for entry in sorted(os.scandir(old), key=lambda e: e.name):
        if not rel and skip and entry.name.startswith(skip):
            continue
        name = rel + entry.name
        if _owned(name, owned):
            continue  # the command's own file, not written this time: stale, dropped
        target = new / entry.name
        if os.path.lexists(target):
            if entry.is_dir(follow_symlinks=False) and target.is_dir() and not target.is_symlink():
                _carry_over(Path(entry.path), target, owned, moves, name + "/")
            continue  # written by the command: the new one wins
        os.rename(entry.path, target)
        moves.append((target, Path(entry.path)))


def _undo(moves: list) -> None:
    for to, frm in reversed(moves):
        with contextlib.suppress(OSError):
            os.rename(to, frm)


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C back for the few renames of a commit; honour it right after."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is None  # a handler not set from Python: kept
    ):
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        signal.raise_signal(signal.SIGINT)


def _name_final(exc: OSError, tmp: Path, out: Path) -> None:
    """Give ``exc`` the final path of a file it names inside ``tmp`` (messages name --out)."""
    for attr in ("filename", "filename2"):
        name = getattr(exc, attr, None)
        if isinstance(name, (str, os.PathLike)):
            with contextlib.suppress(ValueError):
                setattr(exc, attr, str(out / Path(os.path.abspath(name)).relative_to(tmp)))


def _own_file_system(out: Path) -> bool:
    """Whether the folder ``out`` is a mount point, or on another file system than its
    parent: renames between the two fail (EBUSY, EXDEV)."""
    try:
        return os.path.ismount(out) or out.stat().st_dev != out.parent.stat().st_dev
    except OSError:
        return False


@contextlib.contextmanager
def _atomic_inside(out: Path, owned: tuple[str, ...]) -> Iterator[Path]:
    """:func:`atomic_directory` for an ``out`` that cannot be renamed: the new files are built
    in ``out/.{name}.tmp-*``; when complete, the user's entries are carried into it as usual,
    the command's previous entries moved into ``out/.{name}.old-*``, the new ones moved up
    into ``out`` and both hidden folders removed. Every move is a rename inside one file
    system; a kill between them can leave both hidden folders in ``out`` (safe to delete)."""
    token = secrets.token_hex(4)
    tmp = out / f".{out.name}.tmp-{token}"
    old = out / f".{out.name}.old-{token}"
    try:
        os.mkdir(tmp, 0o700)
        os.chmod(tmp, stat.S_IMODE(out.stat().st_mode))
        yield tmp
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            _name_final(exc, tmp, out)
        raise
    with _sigint_deferred():
        moves: list = []
        skip = (tmp.name, old.name)
        try:
            # this command's temporaries, and any a killed one left, are never the user's
            _carry_over(out, tmp, owned, moves, skip=(f".{out.name}.tmp-", f".{out.name}.old-"))
            os.mkdir(old)
            for entry in sorted(os.listdir(out)):
                if entry not in skip:
                    os.rename(out / entry, old / entry)
                    moves.append((old / entry, out / entry))
            for entry in sorted(os.listdir(tmp)):
                os.rename(tmp / entry, out / entry)
                moves.append((out / entry, tmp / entry))
        except BaseException:
            _undo(moves)
            shutil.rmtree(tmp, ignore_errors=True)
            with contextlib.suppress(OSError):
                os.rmdir(old)
            raise
        os.rmdir(tmp)
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_directory(out: str | Path, owned: Iterable[str] = ()) -> Iterator[Path]:
    """Build a command's output folder ``out`` in a temporary folder and swap it into place.

    Yields a fresh empty folder ``.{name}.tmp-<random>`` beside ``out`` (same parent, so the
    final moves are renames on one file system). When the block ends normally, ``out`` is
    replaced by it: the entries of the old ``out`` that the command did not write and that
    are not ``owned`` (the user's own files and folders, at any depth of a folder the command
    also writes) are moved over first; then the old ``out`` is renamed aside to
    ``.{name}.old-<random>``, the new one renamed to ``out`` and the old one removed, with
    everything left in it: the command's previous files, including ``owned`` ones it did not
    write this time (``owned``: ``fnmatch`` patterns of paths relative to ``out``, ``/``
    separated, e.g. ``"runs/pd.parquet"``, ``"vs_*.png"``). Ctrl-C is held back during these
    renames and raised once they are done.

    When the block raises (KeyboardInterrupt included), the temporary folder is removed and
    ``out`` is left as it was (or absent); an :class:`OSError` naming a file in the
    temporary folder is made to name its final path under ``out``. A process killed outright
    (SIGKILL, power loss) leaves ``out`` as it was and the temporary folder beside it (safe to
    delete). The only window is between the moves of the commit: a kill there can leave the
    user's carried entries in the temporary folder, or, between the two final renames,
    ``out`` absent with both ``.{name}.old-*`` (the previous result) and the complete new
    ``.{name}.tmp-*`` beside it.

    ``out`` itself being a symbolic link, its target is replaced. The new folder gets the
    permissions of the old one (else the umask's). A process whose working directory is in
    ``out`` is moved to the same path in the new folder.
    """
    out = Path(os.path.abspath(out))
    if out.is_symlink():
        out = Path(os.path.realpath(out))
    if not out.name:
        raise ConfigError("--out", str(out), "must be a folder inside another one")
    owned = tuple(owned)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.exists() and not out.is_dir():
            raise FileExistsError(errno.EEXIST, "it is a file, not a folder", str(out))
        mode = stat.S_IMODE(out.stat().st_mode) if out.is_dir() else 0o777 & ~_umask()
    except OSError as exc:
        name = exc.filename
        if name is None or not out.is_relative_to(Path(os.path.abspath(name))):
            exc.filename, exc.filename2 = str(out), None
        raise
    if out.is_dir() and _own_file_system(out):
        # A mount point (a Docker volume, an NFS export): out cannot be renamed, nor a
        # folder beside it renamed onto it. Build inside it and swap the contents instead.
        with _atomic_inside(out, owned) as work:
            yield work
        return
    # Named before it exists and made inside the try (not mkdtemp, which returns the name only
    # once the folder exists): a Ctrl-C right after its creation still removes it.
    tmp = out.parent / f".{out.name}.tmp-{secrets.token_hex(4)}"
    try:
        os.mkdir(tmp, 0o700)
        os.chmod(tmp, mode)
        yield tmp
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            _name_final(exc, tmp, out)
        raise
    try:
        cwd = os.getcwd()
    except OSError:
        cwd = None
    with _sigint_deferred():
        moves: list = []
        spare = aside = None  # an empty folder with a free name; the old out once moved there
        try:
            if out.is_dir():
                _carry_over(out, tmp, owned, moves)
                spare = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
                os.rename(out, spare)  # rename(2) replaces an empty folder
                aside, spare = spare, None
            os.rename(tmp, out)
        except BaseException:
            if aside is not None:
                with contextlib.suppress(OSError):
                    os.rename(aside, out)
                    aside = None
            if aside is None:  # out is back as it was: undo the rest
                _undo(moves)
                shutil.rmtree(tmp, ignore_errors=True)
            # else both stay beside out: the previous result (aside) and the new one (tmp)
            if spare is not None:
                with contextlib.suppress(OSError):
                    os.rmdir(spare)
            raise
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)
        if cwd is not None and Path(cwd).is_relative_to(out):
            with contextlib.suppress(OSError):
                os.chdir(cwd)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def _encoding_found(data: bytes) -> str:
    """A guess at the encoding of bytes that are not UTF-8, in words."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "UTF-16 (it starts with a UTF-16 byte-order mark)"
    if data.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        return "UTF-32"  # pragma: no cover - caught by the UTF-16 mark above
    head = data[:4096]
    if head and head.count(b"\x00") > len(head) // 4:
        return "UTF-16 without a byte-order mark (every other byte is 0)"
    return "Latin-1 or Windows-1252 (bytes above 0x7f that are not UTF-8)"


def read_text(path: str | Path, field: str) -> str:
    """The text of ``path`` decoded as UTF-8 (a UTF-8 byte-order mark is dropped). A file in
    another encoding (Latin-1, UTF-16, ...) is a ConfigError on ``field`` naming the file and
    the encoding found, with where the first byte that is not UTF-8 is; unreadable is too."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(field, str(p), f"cannot be read ({exc.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError(
            field,
            str(p),
            f"is not UTF-8 text: it looks like {_encoding_found(data)}; byte "
            f"0x{data[exc.start]:02x} on line {line}; save it as UTF-8",
        ) from None


def read_toml(path: str | Path, field: str) -> dict:
    """Parse a TOML file; an unreadable, non-UTF-8 or invalid file is a ConfigError on
    ``field``."""
    import tomllib

    p = Path(path)
    text = read_text(p, field)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(field, str(p), f"is not valid TOML ({exc})") from None


def write_json(path: Path, obj) -> Path:
    """Write ``obj`` as indented JSON (NaN and inf become null), atomically."""
    text = json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n"
    return atomic_write_bytes(Path(path), text.encode())


def signal_units() -> dict[str, str]:
    """Unit of every column of a run's time series."""
    units = {"time": "s"}
    units.update(dict(zip(STATE_NAMES, STATE_UNITS, strict=True)))
    for i in range(8):
        units[f"controller_state_{SUBSYSTEMS[i // 2]}_{i % 2}"] = "mixed (see docs/conventions.md)"
    for name, unit in zip(STATE_NAMES, STATE_UNITS, strict=True):
        units[f"{name}_ref"] = unit
    units.update({"ax_ref": "m/s^2", "ay_ref": "m/s^2", "az_ref": "m/s^2"})
    for n, u in zip(
        ("uz_bar", "tau_phi_cmd", "tau_theta_cmd", "tau_psi_cmd"), CONTROL_UNITS, strict=True
    ):
        units[n] = u
    for n, u in zip(("uz", "tau_phi", "tau_theta", "tau_psi"), INPUT_UNITS, strict=True):
        units[n] = u
    for c in CHANNELS:
        if c.startswith("accel_"):
            units[f"dist_{c}"] = "m/s^2" if c[6:] in "xyz" else "rad/s^2"
        else:
            units[f"dist_{c}"] = "m/s^2" if c.endswith("uz_bar") else "N m"
    for s in SUBSYSTEMS:
        units[f"surface_{s}"] = "controller units"
        units[f"adjoint_{s}"] = "controller units"
    units["saturated"] = "1"
    for i in range(N_ROTORS_MAX):
        units[f"rotor_thrust_{i + 1}"] = "N"
    for name, unit in zip(SENSED_SIGNAL_NAMES, STATE_UNITS + STATE_UNITS, strict=True):
        units[name] = unit
    missing = [n for n in SIGNAL_NAMES if n not in units]
    for n in missing:  # pragma: no cover - kept in step with conventions by a test
        units[n] = ""
    for n in SIGNAL_NAMES:
        for suffix in ("_min", "_max", "_mean"):
            units[n + suffix] = units[n]
    return units


def _arrow_table(cols: dict, units: dict):
    import pyarrow as pa

    fields = [pa.field(n, pa.float64(), metadata={"unit": units.get(n, "")}) for n in cols]
    return pa.Table.from_arrays(
        [pa.array(np.asarray(v, dtype=float)) for v in cols.values()], schema=pa.schema(fields)
    )


class TimeseriesWriter:
    """A run's time series written to Parquet chunk by chunk as the run advances (bounded
    memory), into a temporary file renamed into place by :meth:`close`; :meth:`abandon`
    removes it. Same columns, units and metadata as :func:`write_timeseries`."""

    def __init__(self, path: Path, scenario) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # The file itself is created by the first write (pyarrow opens it by name).
        self._tmp = temporary_sibling(self.path)
        self._writer = None
        self._units = signal_units()
        self._scenario = scenario

    def write(self, chunk: tuple[np.ndarray, ...]) -> None:
        """Append logged samples ``(time, state, signals, min, max, mean)``."""
        import pyarrow.parquet as pq

        t, x, sig, lo, hi, mean = chunk
        envelope = (lo, hi, mean) if len(lo) == len(t) else None  # none at log_every = 1
        controller = self._scenario.controller
        cols = log_columns(
            t, x[:, :N_PLANT], controller_state_block(controller, x), sig, envelope, controller,
            not self._scenario.sensing.ideal,
        )  # fmt: skip
        table = _arrow_table(cols, self._units)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._tmp, table.schema, compression="zstd")
        self._writer.write_table(table)

    def close(self, result, extra: dict | None = None) -> Path:
        """Finish the file with the run's summary in its metadata and move it into place."""
        if self._writer is None:
            self.write(_empty_chunk(self._scenario))
        meta = {"rotorsmc": json.dumps(_jsonable({**result.summary(), **(extra or {})}))}
        self._writer.add_key_value_metadata(meta)
        self._writer.close()
        self._writer = None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)
        os.replace(self._tmp, self.path)
        return self.path

    def abandon(self) -> None:
        """Close and remove the temporary file (a run that did not finish writing)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._tmp.exists():
            self._tmp.unlink()


def _empty_chunk(scenario):
    from .conventions import plugin_widths

    n_state, n_signals = plugin_widths(scenario.controller, not scenario.sensing.ideal)
    return (np.zeros(0), np.zeros((0, n_state))) + tuple(np.zeros((0, n_signals)) for _ in range(4))


def write_timeseries(result: SimulationResult, path: Path, extra: dict | None = None) -> Path:
    """Write one run's logged signals as Parquet; units, status and metrics in the metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = _arrow_table(result.columns(), signal_units())
    meta = {"rotorsmc": json.dumps(_jsonable({**result.summary(), **(extra or {})}))}
    table = table.replace_schema_metadata(meta)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return atomic_write_bytes(Path(path), sink.getvalue().to_pybytes())


def read_timeseries(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(columns, metadata) of a file written by :func:`write_timeseries`."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    # a file written at once keeps the summary in its schema, a streamed one in its footer
    meta = (table.schema.metadata or {}).get(b"rotorsmc")
    if meta is None:
        meta = pq.read_metadata(path).metadata[b"rotorsmc"]
    meta = json.loads(meta)
    return {n: table.column(n).to_numpy() for n in table.column_names}, meta
