"""A user's own controllers, written outside rotorsmc, on both backends.

A plug-in controller is a frozen dataclass of its parameters that subclasses one of two bases:

- :class:`SubsystemController`: one law per subsystem (z, φ, θ, ψ) on the error coordinates
  ``error = (e, ė)`` (measured - reference), inside the paper's loops (eq 41, eq 47-48), like
  the built-in PD, ISMC and RC. Its law is::

      law(t, error, state, params, subsystem, state_rate, diagnostics) -> control

  ``t`` s; ``error`` (2,); ``state`` (n_states,) the law's own states of this subsystem;
  ``params`` (m,) this subsystem's row of :meth:`SubsystemController.parameter_rows`;
  ``subsystem`` 0..3 (z, φ, θ, ψ); the law writes ``state_rate`` (n_states,) and
  ``diagnostics`` (len(diagnostics),) and returns the control: ū_z in m/s² for z, a torque in
  N m for the angles.

- :class:`FullStateController`: one law for the vehicle, replacing the paper's loops::

      law(t, plant_state, reference, params, state, state_rate, diagnostics, action) -> None

  ``plant_state`` (12,) in the order of docs/conventions.md; ``reference`` (12,) in the order
  of :data:`REFERENCE_FIELDS` (position, velocity, acceleration per axis, yaw and its two
  derivatives); it writes ``action`` (4,) = (ū_z m/s², τφ, τθ, τψ N m). ū_z goes through eq
  41's thrust feedback linearisation like every controller's.

Both may define ``start`` (same arguments as ``law`` up to ``state``, without ``t`` and the
outputs), called once at t = 0 to set the initial states (e.g. to record the initial error,
as ISMC does). A sampled (discrete-time) plug-in also sets ``sample_period`` (s, a whole number
of integration steps) and defines ``update(t, error, state, params, subsystem)`` (full state:
``update(t, plant_state, reference, params, state)``), which changes its states in place at
t = 0, Ts, 2 Ts, ... before that step's stages; between samples its states hold (their rates
are whatever ``law`` writes, normally 0).

The signature follows python-control's ``updfcn(t, x, u, params)`` blocks, with
the outputs written into arrays so that the same function, decorated with ``numba.njit``, runs
in the compiled kernel (rotorsmc generates and disk-caches a kernel with it inlined,
:mod:`rotorsmc.kernel_variants`). A plain Python law runs on the reference backend only.

A plug-in's states follow the built-in closed-loop state (``x[31:]``; per subsystem, in
subsystem order) and its diagnostics follow the built-in signals, named
``<diagnostic>_<subsystem>`` (subsystem laws) or ``<diagnostic>``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import inspect
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .compiled.layout import NONE as NO_TERM
from .controllers import Controller
from .conventions import SUBSYSTEMS
from .disturbance import Term
from .errors import ConfigError
from .reference import Reference
from .vehicle import Vehicle

PLUGIN_KIND = 100
"""Controller kind code of every plug-in (the generated kernel ignores it)."""

REFERENCE_FIELDS = (
    "x", "vx", "ax", "y", "vy", "ay", "z", "vz", "az", "psi", "psi_rate", "psi_accel",
)  # fmt: skip
"""Order of the ``reference`` argument of a full-state law (m, m/s, m/s², rad, rad/s, rad/s²)."""

SUBSYSTEM_LAW_ARGS = ("t", "error", "state", "params", "subsystem", "state_rate", "diagnostics")
SUBSYSTEM_START_ARGS = ("error", "params", "subsystem", "state")
SUBSYSTEM_UPDATE_ARGS = ("t", "error", "state", "params", "subsystem")
FULL_STATE_LAW_ARGS = (
    "t", "plant_state", "reference", "params", "state", "state_rate", "diagnostics", "action",
)  # fmt: skip
FULL_STATE_START_ARGS = ("plant_state", "reference", "params", "state")
FULL_STATE_UPDATE_ARGS = ("t", "plant_state", "reference", "params", "state")


def _python_function(fn):
    """The plain Python function behind ``fn`` (a numba dispatcher's ``py_func``)."""
    return getattr(fn, "py_func", fn)


def is_compiled(fn) -> bool:
    """Whether ``fn`` is a numba-compiled function (a dispatcher with ``py_func``)."""
    return fn is not None and hasattr(fn, "py_func") and hasattr(fn, "signatures")


class PluginController(Controller):
    """What the two plug-in bases share: parameters as the dataclass's fields, sizes, names."""

    kind = PLUGIN_KIND
    n_states: ClassVar[int] = 0
    diagnostics: ClassVar[tuple[str, ...]] = ()
    law: ClassVar[Any] = None
    start: ClassVar[Any] = None
    update: ClassVar[Any] = None
    sample_period: ClassVar[float | None] = None
    LAW_ARGS: ClassVar[tuple[str, ...]] = ()
    START_ARGS: ClassVar[tuple[str, ...]] = ()
    UPDATE_ARGS: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__module__ != __name__:  # a user's class (not the bases defined here)
            _record_definition(cls)

    @property
    def name(self) -> str:  # type: ignore[override]
        return type(self).__name__

    @property
    def label(self) -> str:
        return type(self).__name__

    @property
    def plugin(self) -> str:
        """``module:Class``, what names this plug-in in files and on workers."""
        cls = type(self)
        return f"{cls.__module__}:{cls.__qualname__}"

    def law_function(self):
        return class_attribute(type(self), "law")

    def start_function(self):
        return class_attribute(type(self), "start")

    def update_function(self):
        return class_attribute(type(self), "update")

    def hold_steps(self, step: float) -> int:
        """0: a plug-in is never held by the closed loop; a sampled plug-in holds its own
        outputs between its updates (:meth:`sample_steps`)."""
        return 0

    def sample_steps(self, step: float) -> int:
        """Integration steps between the samples of a sampled (discrete-time) plug-in: its
        ``update`` runs at t = 0, Ts, 2 Ts, ... (0: continuous time, no update)."""
        ts = self.sample_period
        if ts is None or self.update_function() is None:
            return 0
        k = round(float(ts) / step)
        if not (ts > 0) or k < 1 or abs(k * step - ts) > 1e-9 * ts:
            raise ConfigError(
                f"controller {self.label}.sample_period", ts,
                f"must be a whole number (>= 1) of integration steps of {step:g} s",
            )  # fmt: skip
        return k

    def state_count(self) -> int:
        """Plug-in states in the closed-loop state (all subsystems)."""
        raise NotImplementedError  # pragma: no cover

    def diagnostic_names(self) -> tuple[str, ...]:
        raise NotImplementedError  # pragma: no cover

    def state_names(self) -> tuple[str, ...]:
        raise NotImplementedError  # pragma: no cover

    def _field_values(self) -> list[tuple[str, object]]:
        if not dataclasses.is_dataclass(self):
            return []
        return [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self)]

    def check(self, nominal: Vehicle) -> None:
        """Refuse a plug-in whose law is missing, has the wrong signature, raises, returns
        the wrong thing or gives NaN at zero error (one line naming the plug-in)."""
        _check_signature(self, "law", self.law_function(), self.LAW_ARGS, required=True)
        _check_signature(self, "start", self.start_function(), self.START_ARGS, required=False)
        _check_signature(self, "update", self.update_function(), self.UPDATE_ARGS, required=False)
        n = self.n_states
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"controller {self.label}.n_states", n, "must be an integer >= 0")
        names = self.diagnostics
        if not isinstance(names, (tuple, list)) or not all(isinstance(d, str) for d in names):
            raise ConfigError(
                f"controller {self.label}.diagnostics", names, "must be a tuple of names"
            )
        self._probe(nominal)

    def _probe(self, nominal: Vehicle) -> None:
        raise NotImplementedError  # pragma: no cover

    def _fail(self, what: str, detail: str) -> ConfigError:
        return ConfigError(f"controller {self.label}.{what}", self.plugin, detail)


def class_attribute(cls: type, name: str):
    """``cls``'s attribute ``name`` as defined (a staticmethod unwrapped), or None."""
    for klass in cls.__mro__:
        if name in klass.__dict__:
            value = klass.__dict__[name]
            if isinstance(value, staticmethod):
                return value.__func__
            return value
    return None


def positional_names(fn) -> list[str] | None:
    """The positional parameters of ``fn`` (a numba function's Python ones), or None when
    Python cannot tell (a builtin)."""
    try:
        params = inspect.signature(_python_function(fn)).parameters
    except (TypeError, ValueError):
        return None
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return [p.name for p in params.values() if p.kind in kinds]


def _check_signature(controller, what: str, fn, expected: tuple[str, ...], required: bool):
    if fn is None:
        if required:
            raise controller._fail(what, f"is missing: define {what}({', '.join(expected)})")
        return
    if not callable(fn):
        raise controller._fail(what, "must be a function")
    positional = positional_names(fn)
    if positional is not None and len(positional) != len(expected):
        got = ", ".join(positional)
        raise controller._fail(
            what,
            f"takes ({got}); a {type(controller).__mro__[1].__name__} {what} takes "
            f"({', '.join(expected)})",
        )


def _user_call(controller, what: str, fn, *args):
    """``fn(*args)``, a user's method (``parameter_rows``); what it raises is one line."""
    try:
        return np.asarray(fn(*args), dtype=float)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of user code is reported in one line
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise controller._fail(
            what, f"raised {type(exc).__name__}: {detail}".rstrip(": ")
        ) from None


def _call_probe(controller, what: str, fn, *args):
    try:
        return _python_function(fn)(*args)
    except Exception as exc:  # noqa: BLE001 - any failure of user code is reported in one line
        detail = str(exc).splitlines()[0] if str(exc) else ""
        if isinstance(exc, IndexError) and int(controller.n_states) == 0:
            detail += (
                f" (n_states = 0: the {what} may not write state_rate or state; set the class "
                "attribute n_states to the number of states it integrates)"
            )
        raise controller._fail(
            what, f"raised {type(exc).__name__} at zero error: {detail}".rstrip(": ")
        ) from None


def _row_values(name: str, value: object, subsystem: str) -> list[float]:
    """The entries one dataclass field contributes to a subsystem's parameter row."""
    if isinstance(value, dict):
        unknown = sorted(str(k) for k in value if k not in SUBSYSTEMS)
        if unknown:
            raise ConfigError(
                f"controller.params.{name}.{unknown[0]}",
                value[unknown[0]],
                f"unknown subsystem; valid keys: {list(SUBSYSTEMS)}",
            )
        if subsystem not in value:
            raise ConfigError(f"controller.params.{name}", value, f"has no entry for {subsystem}")
        value = value[subsystem]
    if isinstance(value, bool):
        return [float(value)]
    if isinstance(value, (int, float, np.integer, np.floating)):
        return [float(value)]
    if isinstance(value, str):
        raise ConfigError(
            f"controller.params.{name}", value, "is a string: give a number (or override "
            "parameter_rows to turn it into numbers)"
        )  # fmt: skip
    arr = np.asarray(value, dtype=float).ravel()
    return arr.tolist()


class SubsystemController(PluginController):
    """Base of a user's per-subsystem law (module docstring). Subclass it as a frozen dataclass
    whose fields are the parameters: a number (the same for every subsystem), a table keyed by
    subsystem (``{"z": ..., "phi": ..., "theta": ..., "psi": ...}``) or a sequence. Set
    ``n_states`` (per subsystem), ``diagnostics`` (names, per subsystem) and ``law`` (and
    optionally ``start``)."""

    LAW_ARGS = SUBSYSTEM_LAW_ARGS
    START_ARGS = SUBSYSTEM_START_ARGS
    UPDATE_ARGS = SUBSYSTEM_UPDATE_ARGS

    def parameter_rows(self, nominal: Vehicle) -> np.ndarray:
        """(4, m) parameters, one row per subsystem: the fields in declaration order (a
        sequence takes consecutive entries). Override to add derived values, e.g. the nominal
        input gain ``nominal.input_gains[s]``."""
        rows = []
        for s in SUBSYSTEMS:
            row: list[float] = []
            for name, value in self._field_values():
                row.extend(_row_values(name, value, s))
            rows.append(row)
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise ConfigError(
                "controller.params", self.label, "every subsystem needs the same number of entries"
            )
        out = np.array(rows, dtype=float).reshape(len(SUBSYSTEMS), -1)
        if out.shape[1] == 0:
            out = np.zeros((len(SUBSYSTEMS), 1))
        return out

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        return np.ascontiguousarray(self.parameter_rows(nominal), dtype=float)

    def state_count(self) -> int:
        return int(self.n_states) * len(SUBSYSTEMS)

    def diagnostic_names(self) -> tuple[str, ...]:
        return tuple(f"{d}_{s}" for s in SUBSYSTEMS for d in self.diagnostics)

    def state_names(self) -> tuple[str, ...]:
        return tuple(f"plugin_state_{s}_{i}" for s in SUBSYSTEMS for i in range(self.n_states))

    def _probe(self, nominal: Vehicle) -> None:
        rows = _user_call(self, "parameter_rows", self.to_array, nominal)
        if rows.ndim != 2 or rows.shape[0] != len(SUBSYSTEMS) or not np.all(np.isfinite(rows)):
            raise self._fail("parameter_rows", f"must be 4 finite rows; got shape {rows.shape}")
        n, nd = int(self.n_states), len(self.diagnostics)
        law, start = self.law_function(), self.start_function()
        for i in range(len(SUBSYSTEMS)):
            error = np.zeros(2)
            state = np.zeros(n)
            if start is not None:
                _call_probe(self, "start", start, error, rows[i].copy(), i, state)
            rate, diag = np.zeros(n), np.zeros(nd)
            u = _call_probe(self, "law", law, 0.0, error, state, rows[i].copy(), i, rate, diag)
            if isinstance(u, (np.ndarray, list, tuple)) or u is None:
                shape = "None" if u is None else f"shape {np.shape(u)}"
                raise self._fail("law", f"must return one number (the control); got {shape}")
            try:
                value = float(u)
            except (TypeError, ValueError):
                raise self._fail("law", f"must return a number; got {type(u).__name__}") from None
            if not math.isfinite(value) or not np.all(np.isfinite(rate)):
                raise self._fail(
                    "law", f"gives a non-finite output at zero error for {SUBSYSTEMS[i]}"
                )


class FullStateController(PluginController):
    """Base of a user's full-state law (module docstring). Subclass it as a frozen dataclass
    of numbers and sequences (flattened in field order into ``params``); set ``n_states``
    (total), ``diagnostics`` and ``law`` (and optionally ``start``)."""

    LAW_ARGS = FULL_STATE_LAW_ARGS
    START_ARGS = FULL_STATE_START_ARGS
    UPDATE_ARGS = FULL_STATE_UPDATE_ARGS

    def parameter_vector(self, nominal: Vehicle) -> np.ndarray:
        """(m,) parameters: the fields in declaration order, sequences flattened."""
        out: list[float] = []
        for name, value in self._field_values():
            if isinstance(value, dict):
                raise ConfigError(f"controller.params.{name}", value, "must be numbers")
            out.extend(_row_values(name, value, SUBSYSTEMS[0]))
        return np.array(out if out else [0.0], dtype=float)

    def to_array(self, nominal: Vehicle) -> np.ndarray:
        return np.ascontiguousarray(self.parameter_vector(nominal), dtype=float)[None, :]

    def state_count(self) -> int:
        return int(self.n_states)

    def diagnostic_names(self) -> tuple[str, ...]:
        return tuple(self.diagnostics)

    def state_names(self) -> tuple[str, ...]:
        return tuple(f"plugin_state_{i}" for i in range(self.n_states))

    def _probe(self, nominal: Vehicle) -> None:
        params = _user_call(self, "parameter_vector", self.to_array, nominal)[0]
        if not np.all(np.isfinite(params)):
            raise self._fail("parameter_vector", "must be finite")
        n, nd = int(self.n_states), len(self.diagnostics)
        law, start = self.law_function(), self.start_function()
        plant, reference, state = np.zeros(12), np.zeros(12), np.zeros(n)
        if start is not None:
            _call_probe(self, "start", start, plant, reference, params.copy(), state)
        rate, diag, action = np.zeros(n), np.zeros(nd), np.zeros(4)
        out = _call_probe(
            self, "law", law, 0.0, plant, reference, params.copy(), state, rate, diag, action
        )
        if out is not None:
            raise self._fail("law", "must write the action array and return None")
        if not np.all(np.isfinite(action)) or not np.all(np.isfinite(rate)):
            raise self._fail("law", "gives a non-finite action at the origin")


def is_plugin(controller: object) -> bool:
    return isinstance(controller, PluginController)


# ------------------------------------------------------------------------- loading by name


def _module_file(cls: type) -> Path | None:
    module = sys.modules.get(cls.__module__)
    path = getattr(module, "__file__", None)
    return Path(path).resolve() if path and Path(path).is_file() else None


def plugin_source_files(cls: type) -> list[Path]:
    """The file that defines ``cls`` and the files of its folder it imports (transitively):
    the code a compiled plug-in's kernel is keyed on (:func:`rotorsmc.inputs.local_imports`,
    which a sweep's resume key reads too)."""
    from .inputs import local_imports

    first = _module_file(cls)
    return [] if first is None else local_imports(first)


def _files_digest(files: list[Path]) -> str:
    from .inputs import file_digest

    base = files[0].parent if files else Path()
    parts = "\n".join(f"{path.relative_to(base)}:{file_digest(path)}" for path in sorted(files))
    return hashlib.sha256(parts.encode()).hexdigest()


_defined: dict[type, str] = {}
"""The code of each plug-in class's files when the class was defined (imported)."""


def _record_definition(cls: type) -> None:
    files = plugin_source_files(cls)
    if files:
        try:
            _defined[cls] = _files_digest(files)
        except OSError:
            pass


def source_digest(cls: type) -> str:
    """SHA-256 of the code ``cls`` was defined from: its file and the files of its folder it
    imports (what a plug-in's kernel is keyed on). ConfigError if they changed on disk since
    the class was defined in this process: the kernel would compile the new text while this
    process flies the old class, and cache the old law under the new text's name."""
    files = plugin_source_files(cls)
    label = f"{cls.__module__}:{cls.__qualname__}"
    if not files:
        raise ConfigError(
            "controller",
            label,
            "is not defined in a .py file; the compiled backend needs the plug-in in a file "
            "(or use backend='reference')",
        )
    now = _files_digest(files)
    then = _defined.setdefault(cls, now)
    if then != now:
        raise ConfigError(
            "plugin",
            f"{label} ({files[0]})",
            "changed on disk since it was imported in this process: start a new Python "
            "process (or importlib.reload its module and load the scenario again) to fly the "
            "edited code",
        )
    return now


def load_module(path: str | Path, field: str = "plugin"):
    """Import the Python file ``path`` as a module named after its stem (once per process:
    a second load returns the same module, so its classes stay the same objects)."""
    p = Path(path).expanduser()
    if p.suffix != ".py":
        raise ConfigError(field, str(path), "must be a .py file")
    name = p.stem
    existing = sys.modules.get(name)
    if existing is not None:
        existing_file = getattr(existing, "__file__", None)
        if p.exists() and existing_file and Path(existing_file).resolve() == p.resolve():
            return existing
        if (
            p.is_file()
            and existing_file
            and Path(existing_file).is_file()
            and (Path(existing_file).read_bytes() == p.read_bytes())
        ):
            return existing  # the same file, copied (e.g. by Dask's upload_file)
        if not p.exists():
            return existing  # a worker that received the module by upload_file
        raise ConfigError(
            field, str(path), f"a different module named {name!r} is already imported; rename "
            "the file"
        )  # fmt: skip
    if not p.is_file():
        try:  # a Dask worker: the file was shipped with Client.upload_file
            return importlib.import_module(name)
        except ImportError:
            pass
        raise ConfigError(field, str(path), "no such plug-in file")
    # Its code runs now: said on the "rotorsmc.plugins" logger (the CLI prints it, one line).
    logging.getLogger("rotorsmc.plugins").info("importing plug-in file %s", p.resolve())
    spec = importlib.util.spec_from_file_location(name, p.resolve())
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    folder = str(p.resolve().parent)
    if folder not in sys.path:  # a plug-in may import the files beside it
        sys.path.append(folder)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - report the user's error in one line
        del sys.modules[name]
        line = str(exc).splitlines()[0] if str(exc) else ""
        raise ConfigError(
            field, str(path), f"failed to import: {type(exc).__name__}: {line}".rstrip(": ")
        ) from None
    return module


def load_attribute(spec: str, base_dir: str | Path | None = None, field: str = "plugin"):
    """The object named by ``spec``: ``"file.py:Name"`` (relative to ``base_dir``) or
    ``"package.module:Name"``."""
    if isinstance(spec, str) and ":" not in spec and spec.endswith(".py"):
        raise ConfigError(
            field, spec, f"names a file but not the class in it: write '{spec}:ClassName'"
        )
    if not isinstance(spec, str) or ":" not in spec:
        raise ConfigError(field, spec, "must be 'file.py:Name' or 'module:Name'")
    where, _, attr = spec.rpartition(":")
    if not where or not attr:
        raise ConfigError(field, spec, "must be 'file.py:Name' or 'module:Name'")
    if where.endswith(".py"):
        path = Path(where).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        module = load_module(path, field)
    else:
        try:
            module = importlib.import_module(where)
        except ImportError as exc:
            raise ConfigError(field, spec, f"cannot import module {where!r}: {exc}") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            available = sorted(n for n in vars(module) if not n.startswith("_"))
            raise ConfigError(
                field, spec, f"has no attribute {attr!r}; it defines {', '.join(available[:12])}"
            )
        obj = getattr(obj, part)
    return obj


def resolve_class(module_name: str, qualname: str):
    """The plug-in class a generated kernel binds: from its module, already imported by
    whoever asked for the kernel (a plug-in file is loaded before its kernel is made)."""
    module = sys.modules.get(module_name)
    if module is None:
        module = importlib.import_module(module_name)
    obj = module
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def make_controller(cls: object, params: dict | None, field: str = "controller"):
    """An instance of the plug-in class ``cls`` with ``params`` (a table of its fields)."""
    if isinstance(cls, PluginController):
        if params:
            return dataclasses.replace(cls, **params)
        return cls
    if not (isinstance(cls, type) and issubclass(cls, PluginController)):
        raise ConfigError(
            field,
            getattr(cls, "__name__", repr(cls)),
            "is not a plug-in controller: subclass rotorsmc.SubsystemController or "
            "rotorsmc.FullStateController",
        )
    own = {
        n: a
        for n, a in vars(cls).get("__annotations__", {}).items()
        if "ClassVar" not in str(a) and not n.startswith("_")
    }
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    lost = [n for n in own if n not in fields]
    if lost:
        raise ConfigError(
            field,
            cls.__name__,
            f"is not a dataclass, so {', '.join(lost)} would not be its parameters: decorate "
            "the class with @dataclasses.dataclass(frozen=True)",
        )
    params = dict(params or {})
    if dataclasses.is_dataclass(cls):
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ConfigError(
                f"{field}.params.{unknown[0]}",
                params[unknown[0]],
                f"is not a parameter of {cls.__name__}; known: {sorted(names)}",
            )
    elif params:
        raise ConfigError(f"{field}.params", params, f"{cls.__name__} takes no parameters")
    try:
        return cls(**params)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's constructor
        line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{field}.params", params, f"{cls.__name__}: {line}") from None


# --------------------------------------------------------------------- signals (plug-ins)


def _signal_params(obj, field: str) -> np.ndarray:
    out: list[float] = []
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, dict):
                raise ConfigError(f"{field}.params.{f.name}", value, "must be numbers")
            out.extend(_row_values(f.name, value, SUBSYSTEMS[0]))
    return np.array(out if out else [0.0], dtype=float)


class _SignalPlugin:
    """What the two signal bases share: their name, parameters and function."""

    signal: ClassVar[Any] = None
    ROLE: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__module__ != __name__:  # a user's class (not the bases defined here)
            _record_definition(cls)

    @property
    def plugin(self) -> str:
        cls = type(self)
        return f"{cls.__module__}:{cls.__qualname__}"

    def parameters(self) -> np.ndarray:
        return _signal_params(self, self.ROLE)

    def signal_function(self):
        return class_attribute(type(self), "signal")


class DisturbanceSignal(_SignalPlugin):
    """Base of a user's disturbance signal: a frozen dataclass of its parameters (numbers or
    sequences, flattened in field order into ``params``) with a function::

        signal(t, params) -> value

    in the unit of the term's channel (or of its ``unit``: N, N m), plain Python for the
    reference backend, ``numba.njit`` for both. It is put on a channel by :class:`PluginTerm`
    (``[[disturbances.terms]] type = "plugin"`` in a scenario file). ``bound`` and
    ``rate_bound`` (class attributes; default unknown, inf) feed the RC design's disturbance
    bound."""

    ROLE = "disturbance"
    bound: ClassVar[float] = math.inf
    rate_bound: ClassVar[float] = math.inf

    def check(self, field: str = "disturbance") -> None:
        fn = self.signal_function()
        if fn is None or not callable(fn):
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              "is missing: define signal(t, params)")  # fmt: skip
        _check_args(field, self, fn, ("t", "params"))
        try:
            value = _python_function(fn)(0.0, self.parameters())
            value = float(value)
        except Exception as exc:  # noqa: BLE001 - the user's code, one line
            reason = f"failed at t = 0: {type(exc).__name__}: {exc}"
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              reason) from None  # fmt: skip
        if not math.isfinite(value):
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              "is not finite at t = 0")  # fmt: skip


class ReferenceSignal(_SignalPlugin, Reference):
    """Base of a user's reference: a frozen dataclass of its parameters with a function::

        signal(t, params, out) -> None

    writing ``out`` (12,) in the order of :data:`REFERENCE_FIELDS` (position, velocity and
    acceleration per axis, yaw and its two derivatives; m, m/s, m/s², rad, rad/s, rad/s²).
    ``[reference] kind = "plugin"`` in a scenario file."""

    ROLE = "reference"
    kind = 0  # the built-in kernel's code for a hover (never flown: a plug-in kernel reads it)

    def to_array(self) -> np.ndarray:
        return np.zeros(8)

    def check(self, field: str = "reference") -> None:
        fn = self.signal_function()
        if fn is None or not callable(fn):
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              "is missing: define signal(t, params, out)")  # fmt: skip
        _check_args(field, self, fn, ("t", "params", "out"))
        out = np.zeros(len(REFERENCE_FIELDS))
        try:
            result = _python_function(fn)(0.0, self.parameters(), out)
        except Exception as exc:  # noqa: BLE001 - the user's code, one line
            reason = f"failed at t = 0: {type(exc).__name__}: {exc}"
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              reason) from None  # fmt: skip
        if result is not None:
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              "must write out (12,) and return None")  # fmt: skip
        if not np.all(np.isfinite(out)):
            raise ConfigError(f"{field} {type(self).__name__}.signal", self.plugin,
                              "is not finite at t = 0")  # fmt: skip


ESTIMATE_ARGS = ("t", "measured", "applied", "params", "state", "estimate")
ESTIMATOR_START_ARGS = ("measured", "params", "state")


class StateEstimator(_SignalPlugin):
    """Base of a user's estimator (docs/sensing.md): the stage between the sensors and the
    controllers, in place of the built-in ``none`` / ``low-pass``. A frozen dataclass of its
    parameters (numbers or sequences, flattened in field order into ``params``) with::

        estimate(t, measured, applied, params, state, estimate) -> None
        start(measured, params, state) -> None        (optional)

    ``estimate`` is called once per integration step at its sample ``t = k h`` s, after the
    sensors and before the step's stages (what it writes is held over them, as a measurement
    is): ``measured`` (12,) the plant state as the sensors deliver it now (held and delayed,
    in the order of docs/conventions.md: x, ẋ, y, ẏ, z, ż, φ, φ̇, θ, θ̇, ψ, ψ̇; m, m/s, rad,
    rad/s); ``applied`` (4,) the wrench the plant received at the previous step's sample
    (u_z N, τφ, τθ, τψ N m; zero at t = 0), for a model-based predictor; ``state``
    (:attr:`state_count`,) its own memory, kept between steps (zero, then what ``start``
    writes at t = 0); ``estimate`` (12,) holds the previous step's estimate (at t = 0 the
    first measurement) and is overwritten with what the controllers and the outer loop (eq
    41, 47-48) read over this step. Plain Python runs on the reference backend only;
    ``numba.njit`` functions on both. ``[sensing.estimator] kind = "plugin"``.
    """

    ROLE = "estimator"
    estimate: ClassVar[Any] = None
    start: ClassVar[Any] = None
    state_count: ClassVar[int] = 0

    def estimate_function(self):
        return class_attribute(type(self), "estimate")

    def start_function(self):
        return class_attribute(type(self), "start")

    def states(self) -> int:
        """Length of the estimator's memory (:attr:`state_count`, >= 0)."""
        n = class_attribute(type(self), "state_count")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"sensing.estimator {type(self).__name__}.state_count", n,
                              "must be an integer >= 0")  # fmt: skip
        return int(n)

    @property
    def label(self) -> str:
        return type(self).__name__

    def check(self, field: str = "sensing.estimator") -> None:
        """Its functions' signatures, then one probe at t = 0 with zero measurements."""
        name = f"{field} {type(self).__name__}"
        est, start = self.estimate_function(), self.start_function()
        if est is None or not callable(est):
            args = ", ".join(ESTIMATE_ARGS)
            missing = f"is missing: define estimate({args})"
            raise ConfigError(f"{name}.estimate", self.plugin, missing)
        for what, fn, expected in (("estimate", est, ESTIMATE_ARGS),
                                   ("start", start, ESTIMATOR_START_ARGS)):  # fmt: skip
            if fn is None:
                continue
            if not callable(fn):
                raise ConfigError(f"{name}.{what}", self.plugin, "must be a function")
            positional = positional_names(fn)
            if positional is not None and len(positional) != len(expected):
                raise ConfigError(f"{name}.{what}", self.plugin,
                                  f"takes ({', '.join(positional)}); an estimator's {what} "
                                  f"takes ({', '.join(expected)})")  # fmt: skip
        params, state = self.parameters(), np.zeros(self.states())
        measured, estimate = np.zeros(12), np.zeros(12)
        for what, fn, args in (
            ("start", start, (measured, params.copy(), state)),
            ("estimate", est, (0.0, measured, np.zeros(4), params.copy(), state, estimate)),
        ):
            if fn is None:
                continue
            try:
                result = _python_function(fn)(*args)
            except Exception as exc:  # noqa: BLE001 - the user's code, one line
                detail = str(exc).splitlines()[0] if str(exc) else ""
                if isinstance(exc, IndexError) and state.size == 0:
                    detail += " (state_count = 0: set it to the length of the state it keeps)"
                raise ConfigError(f"{name}.{what}", self.plugin,
                                  f"failed at t = 0: {type(exc).__name__}: {detail}".rstrip(": ")
                                  ) from None  # fmt: skip
            if result is not None:
                raise ConfigError(f"{name}.{what}", self.plugin,
                                  "must write its outputs in place and return None")  # fmt: skip
        if not np.all(np.isfinite(estimate)):
            raise ConfigError(f"{name}.estimate", self.plugin,
                              "is not finite at t = 0 with zero measurements")  # fmt: skip


def _check_args(field: str, obj, fn, expected: tuple[str, ...]) -> None:
    positional = positional_names(fn)
    if positional is not None and len(positional) != len(expected):
        got = ", ".join(positional)
        raise ConfigError(
            f"{field} {type(obj).__name__}.signal",
            obj.plugin,
            f"takes ({got}); a signal takes ({', '.join(expected)})",
        )


def make_signal(cls: object, params: dict | None, base: type, field: str):
    """An instance of the signal plug-in class ``cls`` (a subclass of ``base``) with ``params``."""
    if isinstance(cls, base):
        return dataclasses.replace(cls, **params) if params else cls
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ConfigError(
            field,
            getattr(cls, "__name__", repr(cls)),
            f"is not a plug-in signal: subclass rotorsmc.plugins.{base.__name__}",
        )
    params = dict(params or {})
    if dataclasses.is_dataclass(cls):
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            known = sorted(names)
            raise ConfigError(f"{field}.params.{unknown[0]}", params[unknown[0]],
                              f"is not a parameter of {cls.__name__}; known: {known}")  # fmt: skip
    try:
        obj = cls(**params)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's constructor
        raise ConfigError(f"{field}.params", params, f"{cls.__name__}: {exc}") from None
    obj.check(field)
    return obj


@dataclass(frozen=True)
class PluginTerm(Term):
    """A disturbance term whose values come from a user's :class:`DisturbanceSignal` on
    ``channel`` (conventions.CHANNELS), in the channel's unit or ``unit`` (N on accel_x/y/z,
    N m on accel_phi/theta/psi: converted by the true vehicle as the built-in terms are)."""

    signal: DisturbanceSignal
    channel: str = "accel_x"
    unit: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.signal, DisturbanceSignal):
            raise ConfigError("disturbance.signal", type(self.signal).__name__,
                              "must be a rotorsmc.plugins.DisturbanceSignal")  # fmt: skip
        self._check_channel_and_unit()

    def bound(self) -> float:
        return float(type(self.signal).bound)

    def rate_bound(self) -> float:
        return float(type(self.signal).rate_bound)

    def compile(self, scale, duration, step, rng):
        # The built-in rows get an empty one; the plug-in kernel evaluates the signal itself
        # from RunModel.plugin_terms (simulation.plugin_term_rows).
        return self._row(NO_TERM), np.zeros(0)


@dataclass(frozen=True)
class PluginParts:
    """The plug-in classes a run needs in its kernel: a controller, a reference, the
    disturbance signals (each at most once; the terms' slot is their index here) and an
    estimator."""

    controller: type | None = None
    reference: type | None = None
    terms: tuple[type, ...] = ()
    estimator: type | None = None

    @property
    def empty(self) -> bool:
        return (
            self.controller is None
            and self.reference is None
            and not self.terms
            and self.estimator is None
        )

    def classes(self) -> tuple[type, ...]:
        parts = (self.controller, self.reference, *self.terms, self.estimator)
        return tuple(c for c in parts if c is not None)


def plugin_parts(scenario) -> PluginParts:
    """The plug-in classes of ``scenario`` (the disturbance signals sorted by name)."""
    controller = (
        type(scenario.controller) if isinstance(scenario.controller, PluginController) else None
    )
    reference = (
        type(scenario.reference) if isinstance(scenario.reference, ReferenceSignal) else None
    )
    terms = sorted(
        {type(t.signal) for t in scenario.disturbances.terms if isinstance(t, PluginTerm)},
        key=lambda c: (c.__module__, c.__qualname__),
    )
    estimator = scenario.sensing.estimator
    estimator_class = type(estimator) if isinstance(estimator, StateEstimator) else None
    return PluginParts(controller, reference, tuple(terms), estimator_class)
