"""The scenario and sweep file formats as data: every section and key, with type, unit, default,
valid values, a description and an example.

The loaders check each table against it before the parameter dataclasses check ranges
(:meth:`Schema.check`: a table, no unknown keys, required keys present, each value of its
type; :meth:`Schema.variant`: the ``kind``/``type`` that picks a variant), and
``docs/scenarios.md`` is generated from it::

    python -m rotorsmc.schema > docs/scenarios.md

``tests/test_scenario_docs.py`` regenerates the file and compares, loads every example, checks
every default against what the loader builds without the key, and checks that the loader
accepts exactly the documented keys. Key lists and defaults are read from the code (the
dataclasses' fields, the registries of references, disturbance terms, controllers, channels,
integrators, metrics), so they cannot drift; units, ranges and descriptions are written here,
next to the key they describe.

This module imports no scenario or sweep code at import time (they import it); the schemas
are built on first use.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import ConfigError
from .validation import table_keys


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()
"""Default of a key that must be given."""

_FROM_CODE = object()  # default not written here: read from the dataclass field


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_list(v: object) -> bool:
    return isinstance(v, (list, tuple))  # a TOML array (or, from Python, a tuple)


# type -> (phrase after "must be", test of the value, test of each element or None)
TYPES: dict[str, tuple[str, object, object]] = {
    "number": ("a number", _is_number, None),
    "integer": ("an integer", _is_int, None),
    "string": ("a string", lambda v: isinstance(v, str), None),
    "boolean": ("true or false", lambda v: isinstance(v, bool), None),
    "table": ("a table", lambda v: isinstance(v, dict), None),
    "number or table": (
        "a number or a table",
        lambda v: _is_number(v) or isinstance(v, dict),
        None,
    ),
    "array of tables": ("an array of tables", _is_list, ("a table", dict)),
    "number or list of numbers": (
        "a number or a list of numbers",
        lambda v: _is_number(v) or (_is_list(v) and all(_is_number(e) for e in v)),
        None,
    ),
    "list of numbers": (
        "a list of numbers",
        _is_list,
        ("a number", _is_number),
    ),
    "list of integers": (
        "a list of integers",
        _is_list,
        ("an integer", _is_int),
    ),
    "list of strings": (
        "a list of strings",
        _is_list,
        ("a string", lambda v: isinstance(v, str)),
    ),
    "list": ("a list", _is_list, None),
}
"""The value types of the schema: what a key's ``type`` names and how it is checked."""


@dataclass(frozen=True)
class Key:
    """One key of a section.

    ``type`` is one of :data:`TYPES`; ``shape`` shows its layout (``[x, y, z]``); ``choices``
    are its valid strings; ``valid`` says the rest of what it must be; ``default`` is the
    value used when the key is absent (:data:`REQUIRED` if it must be given) or
    ``default_text`` says it in words.
    """

    name: str
    type: str
    doc: str
    unit: str = ""
    valid: str = ""
    choices: tuple[str, ...] = ()
    shape: str = ""
    default: object = _FROM_CODE
    default_text: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Section:
    """One table of a file (``path`` ``""`` for the top level).

    A section with a ``dispatch`` key (``kind``, ``type``) has variants: sections of the same
    path whose ``variant`` is a value of that key and whose keys come on top of the base's.
    ``source`` is the class the keys are the fields of, where there is one.
    """

    path: str
    doc: str
    keys: tuple[Key, ...]
    example: str = ""
    variant: str = ""
    aliases: tuple[str, ...] = ()
    dispatch: str = ""
    unknown: str = ""  # reason for an unknown dispatch value, e.g. "unknown reference"
    source: type | None = None
    array: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)

    def key(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(f"{self.path or '<top level>'} has no key {name!r}")

    @property
    def title(self) -> str:
        """How the section is written in a file (``[rotors.failure]``), or ``Top level``."""
        if not self.path:
            return "Top level"
        return f"[[{self.path}]]" if self.array else f"[{self.path}]"


@dataclass(frozen=True)
class Axis:
    """One sweep axis (or a family, ``pd.<p>_<s>``): the names it stands for and its values."""

    pattern: str
    names: tuple[str, ...]
    grid: str
    random: str
    doc: str


@dataclass(frozen=True)
class Schema:
    """The sections of one kind of file, in document order."""

    file: str
    doc: str
    sections: tuple[Section, ...]
    axes: tuple[Axis, ...] = ()

    def section(self, path: str, variant: str = "") -> Section:
        for s in self.sections:
            if s.path == path and variant in (s.variant, *s.aliases):
                return s
        raise KeyError(f"no section {path!r} {variant!r} in the {self.file} schema")

    def variants(self, path: str) -> dict[str, Section]:
        """Dispatch value (aliases included) -> variant section, for a section with variants."""
        out = {}
        for s in self.sections:
            if s.path == path and s.variant:
                for v in (s.variant, *s.aliases):
                    out[v] = s
        return out

    def keys(self, path: str, variant: str = "") -> tuple[Key, ...]:
        """The keys of section ``path`` (with those of its ``variant``)."""
        keys = self.section(path).keys
        return keys + self.section(path, variant).keys if variant else keys

    def variant(self, path: str, table: object, *, at: str | None = None) -> str:
        """The variant ``table`` names by its dispatch key, checked (its default if absent)."""
        at = path if at is None else at
        if not isinstance(table, dict):
            raise ConfigError(at, table, "must be a table")
        base = self.section(path)
        key = base.key(base.dispatch)
        value = table.get(key.name, key.default)
        if value is REQUIRED or not isinstance(value, str) or value not in key.choices:
            shown = None if value is REQUIRED else value
            raise ConfigError(
                f"{at}.{key.name}", shown, f"{base.unknown}; valid: {list(key.choices)}"
            )
        return value

    def check(self, path: str, table: object, variant: str = "", *, at: str | None = None) -> dict:
        """``table`` itself, after checking it against section ``path`` (and its ``variant``).

        It must be a table with only the section's keys, its required keys, and each value of
        its key's type (a number, a list of numbers, ...); ranges and choices are checked by
        the code that uses the values. ``at`` is the table's path in the file when it differs
        from ``path`` (``disturbances.terms[2]``, ``controller.subsystems.phi``).
        """
        at = path if at is None else at
        keys = self.keys(path, variant)
        table_keys(at, table, [k.name for k in keys])
        for k in keys:
            name = f"{at}.{k.name}" if at else k.name
            if k.name not in table:
                if k.required:
                    raise ConfigError(
                        name, None, f"is missing ({k.valid})" if k.valid else "is missing"
                    )
                continue
            _check_type(name, table[k.name], k)
        return table


def _check_type(name: str, value: object, key: Key) -> None:
    phrase, ok, element = TYPES[key.type]
    if not ok(value):
        raise ConfigError(name, value, f"must be {phrase}" + (f" {key.shape}" if key.shape else ""))
    if element is not None:
        what, test = element
        for i, v in enumerate(value):
            if not (isinstance(v, test) if isinstance(test, type) else test(v)):
                raise ConfigError(f"{name}[{i}]", v, f"must be {what}")


def _fields(
    cls: type, keys: list[Key], *, shared: Mapping[str, Key] | None = None
) -> tuple[Key, ...]:
    """The keys of ``cls``'s init fields in field order, described by ``keys`` (or, for a
    field ``keys`` lacks, by ``shared``), with the defaults read from the fields. A field
    neither describes gets an empty key (the docs test fails on it); a key of ``keys`` that
    is no field is kept (the loader then fails on it)."""
    by_name = {k.name: k for k in keys}
    shared = shared or {}
    out = []
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("_"):
            continue
        k = by_name.pop(f.name, None) or shared.get(f.name) or Key(f.name, "", "")
        if k.default is _FROM_CODE and not k.default_text:
            if f.default is not dataclasses.MISSING:
                k = dataclasses.replace(k, default=f.default)
            elif f.default_factory is not dataclasses.MISSING:
                k = dataclasses.replace(k, default=f.default_factory())
            else:
                k = dataclasses.replace(k, default=REQUIRED)
        out.append(k)
    out.extend(by_name.values())
    return tuple(out)


def _ordered(names: tuple[str, ...], keys: list[Key]) -> tuple[Key, ...]:
    """``keys`` in the order of ``names`` (a loader's own key list); as :func:`_fields`."""
    by_name = {k.name: k for k in keys}
    out = [by_name.pop(n, None) or Key(n, "", "") for n in names]
    return tuple(out) + tuple(by_name.values())


def _codes(values) -> str:
    return ", ".join(f"`{v}`" for v in values)


def _inline(d: Mapping) -> str:
    return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in d.items()) + "}"


def _toml(v: object) -> str:
    """``v`` written as TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return _inline(v)
    return repr(v)


# --------------------------------------------------------------------------------- scenarios

_CHANNEL_UNIT = "the channel's"
_TERM_DOC = {
    "cosine": "`amplitude cos(angular_frequency t + phase) + offset`.",
    "sawtooth": "A sawtooth of `amplitude` at `frequency` Hz.",
    "random_hold": (
        "Uniform random values in [-amplitude, amplitude], each held 1/frequency s, drawn once "
        "per run from the run's seed (the paper's zoh reading of its random torque)."
    ),
    "band_limited": (
        "A random sum of `components` cosines with frequencies uniform in (0, cutoff] Hz and "
        "random phases, weights 1/components (so |value| <= amplitude)."
    ),
    "constant": "A constant `value` (a constant force per unit mass, or a constant torque).",
    "pulse": "`value` from `start` to `stop` s, else 0: a gust.",
    "dryden": (
        "Dryden turbulence (MIL-F-8785C 3.7.2, low-altitude model): the accelerations "
        "`drag (mean_wind + gust)` on `accel_x`, `accel_y`, `accel_z`, the gusts u, v, w along "
        "world x, y, z from the standard's forming filters, sampled exactly at the integration "
        "step from the run's seed and linear between samples (docs/dryden.md)."
    ),
    "tabulated": (
        "A recorded signal: column `column` of a CSV or Parquet `file` against its "
        "`time_column`, interpolated (`linear` or held, `zoh`), times `scale`; the table's "
        "time t + `time_offset` plays at simulation time t. Read and checked when the "
        "scenario loads (docs/tabulated-signals.md)."
    ),
}
_TERM_EXAMPLE = {
    "cosine": (
        'channel = "accel_z"\namplitude = 0.1\nangular_frequency = 3.3\nphase = 0.5\n'
        'unit = "m/s^2"\n'
    ),
    "sawtooth": (
        'channel = "control_uz_bar"\namplitude = 1.2\nfrequency = 1.5\nbipolar = true\n'
        'unit = "m/s^2"\n'
    ),
    "random_hold": 'channel = "control_tau_psi"\namplitude = 0.3\nfrequency = 2.0\nunit = "N m"\n',
    "band_limited": (
        'channel = "accel_phi"\namplitude = 0.1\ncutoff = 2.0\ncomponents = 16\nunit = "N m"\n'
    ),
    "constant": 'channel = "accel_x"\nvalue = 0.6\nunit = "N"\n',
    "pulse": 'channel = "accel_y"\nvalue = 1.5\nstart = 20.0\nstop = 22.0\nunit = "m/s^2"\n',
    "dryden": (
        'drag = 0.25\nlevel = "light"\naltitude = 10.0\nmean_wind = [4.0, 0.0, 0.0]\nspeed = 4.0\n'
    ),
    "tabulated": (
        'channel = "accel_x"\nfile = "scenarios/data/recorded_wind.csv"\ncolumn = "force_x"\n'
        'time_column = "t"\nunit = "N"\ninterpolation = "linear"\noutside = "hold"\n'
    ),
}
_REFERENCE_DOC = {
    "paper": (
        "The paper's Table 2 trajectory (docs/paper-notes.md, R1-R3): six segments with edges "
        "at k ω π s; z steps by 0.2 m at ωπ and 5ωπ unless `z_transition` > 0."
    ),
    "hover": "Hold a point.",
    "step": "Jump from `start` to `end` at `time`; zero velocity and acceleration.",
    "circle": ("x = cx + r cos(Ω t + phase), y = cy + r sin(Ω t + phase), z = cz + climb_rate t."),
    "helix": "A circle that climbs (as `circle`, `climb_rate` default 0.1 m/s).",
    "lissajous": "x = cx + ax sin(Ωx t), y = cy + ay sin(Ωy t + phase), constant height.",
    "tabulated": (
        "A recorded trajectory: columns of a CSV or Parquet `file` against its `time_column`. "
        "A derivative not given is the derivative of the interpolant one level up: with "
        "`linear`, the velocity is the slope of the position's segment and the acceleration "
        "the slope of a given velocity (else 0); with `zoh`, 0. Outside the table the "
        "position and yaw hold their end values, the rates are 0 "
        "(docs/tabulated-signals.md)."
    ),
}
_REFERENCE_EXAMPLE = {
    "paper": "z_transition = 2.0\n",
    "hover": "position = [0.0, 0.0, 2.0]\nyaw = 0.5\n",
    "step": "start = [0.0, 0.0, 1.0]\nend = [1.0, 0.0, 1.5]\ntime = 5.0\n",
    "circle": "center = [0.0, 0.0, 1.5]\nradius = 2.0\nangular_rate = 0.3\n",
    "helix": "radius = 1.0\nangular_rate = 0.5\nclimb_rate = 0.05\n",
    "lissajous": "amplitude_x = 2.0\namplitude_y = 1.0\nrate_x = 0.2\nrate_y = 0.4\n",
    "tabulated": (
        'file = "scenarios/data/recorded_flight.csv"\n'
        'columns = { x = "x", y = "y", z = "z", yaw = "yaw", vx = "vx", vy = "vy", vz = "vz" }\n'
        'interpolation = "linear"\n'
    ),
}


def _simulation_keys() -> list[Key]:
    from .integrator import INTEGRATOR_ALIASES, INTEGRATORS

    return [
        Key("duration", "number", "Simulated time.", "s", "> 0, a whole number of steps"),
        Key("step", "number", "Fixed integration step h (time t = k h).", "s", "> 0"),
        Key(
            "integrator",
            "string",
            "Explicit Runge-Kutta scheme: `bs3` Bogacki-Shampine (3rd order), `rk4`, `euler`; "
            f"{_codes(sorted(INTEGRATOR_ALIASES))} are aliases of `bs3`.",
            choices=(*sorted(INTEGRATORS), *sorted(INTEGRATOR_ALIASES)),
        ),
        Key(
            "log_every",
            "integer",
            "Log every n-th step to the time series (0: metrics only; the metrics use every "
            "step regardless).",
            "steps",
            ">= 0",
        ),
    ]


TIME_OFFSET_KEY = Key("time_offset", "number", "The table's time t + time_offset plays at t.", "s")


def _table_timing_keys() -> list[Key]:
    """The keys a tabulated reference and a tabulated disturbance term share: how the table's
    time is read and how values between its samples are taken."""
    from .tabulated import INTERPOLATIONS, TIME_UNITS

    return [
        Key("time_column", "string", "The time column.", "`time_unit`"),
        Key(
            "time_unit",
            "string",
            "Unit of a plain numeric time column. A Parquet duration or timestamp column "
            "carries its own unit and is read in seconds (a timestamp from its first row): "
            "`ms` or `us` is refused for it.",
            choices=tuple(TIME_UNITS),
        ),
        Key(
            "interpolation",
            "string",
            "Between samples: `linear` or held (`zoh`).",
            choices=INTERPOLATIONS,
        ),
    ]


def _reference_sections() -> list[Section]:
    from .reference import REFERENCES

    pos = "[x, y, z]"
    shared = {
        "yaw": Key("yaw", "number", "Yaw reference ψ_ref.", "rad"),
        "phase": Key("phase", "number", "Phase of the angle Ω t.", "rad"),
        "center": Key("center", "list of numbers", "Centre.", "m", "3 numbers", shape=pos),
    }
    own = {
        "paper": [
            Key("b1", "number", "Table 2's b1 (x amplitude; z hold height b1 + 0.3).", "m"),
            Key("b2", "number", "Table 2's b2 (x offset).", "m"),
            Key("c1", "number", "Table 2's c1 (y amplitude).", "m"),
            Key(
                "omega",
                "number",
                "Table 2's w: the trajectory uses t/ω; segment edges at k ω π s.",
                "s",
                "> 0",
            ),
            Key(
                "z_transition",
                "number",
                "0: z steps as printed; > 0: each step replaced by a quintic blend of this "
                "duration.",
                "s",
                ">= 0",
            ),
        ],
        "hover": [
            Key("position", "list of numbers", "Point to hold.", "m", "3 numbers", shape=pos)
        ],
        "step": [
            Key("start", "list of numbers", "Position before `time`.", "m", "3 numbers", shape=pos),
            Key("end", "list of numbers", "Position from `time` on.", "m", "3 numbers", shape=pos),
            Key("time", "number", "Time of the jump.", "s"),
        ],
        "circle": [
            Key("radius", "number", "Radius r.", "m", ">= 0"),
            Key("angular_rate", "number", "Angular rate Ω.", "rad/s"),
            Key("climb_rate", "number", "Vertical speed (non-zero: a helix).", "m/s"),
        ],
        "lissajous": [
            Key("amplitude_x", "number", "Amplitude ax.", "m"),
            Key("amplitude_y", "number", "Amplitude ay.", "m"),
            Key("rate_x", "number", "Angular rate Ωx.", "rad/s"),
            Key("rate_y", "number", "Angular rate Ωy.", "rad/s"),
            Key("phase", "number", "Phase of y.", "rad"),
        ],
        "tabulated": [
            Key(
                "file",
                "string",
                "CSV or Parquet file; a relative path is read from the scenario file's directory.",
                "path",
                default=REQUIRED,
            ),
            Key(
                "columns",
                "table",
                "Output = column name: `x`, `y`, `z` (m) required; `yaw` (rad, else 0), `vx`, "
                "`vy`, `vz` (m/s), `ax`, `ay`, `az` (m/s²), `yaw_rate` (rad/s), "
                "`yaw_acceleration` (rad/s²) optional.",
                default_text='{ x = "x", y = "y", z = "z" }',
            ),
            *_table_timing_keys(),
            TIME_OFFSET_KEY,
        ],
    }
    own["helix"] = own["circle"]
    names: dict[type, list[str]] = {}
    for name, cls in REFERENCES.items():
        names.setdefault(cls, []).append(name)
    sections = [
        Section(
            "reference",
            "The trajectory to track (position, velocity and acceleration are analytic). "
            "Without the section the vehicle hovers at [0, 0, 1] m. The other keys depend on "
            "`kind`, below.",
            (
                Key(
                    "kind",
                    "string",
                    "The reference.",
                    choices=(*REFERENCES, "plugin"),
                    default="paper",
                ),
            ),
            '[reference]\nkind = "circle"\nradius = 2.0\n',
            dispatch="kind",
            unknown="unknown reference",
        )
    ]
    for cls, (first, *aliases) in names.items():
        sections.append(
            Section(
                "reference",
                _REFERENCE_DOC[first],
                _fields(cls, own[first], shared=shared),
                f'[reference]\nkind = "{first}"\n{_REFERENCE_EXAMPLE[first]}',
                variant=first,
                aliases=tuple(aliases),
                dispatch="kind",
                source=cls,
            )
        )
    sections.append(
        Section(
            "reference",
            "A user's reference (docs/extending.md): a subclass of "
            "`rotorsmc.plugins.ReferenceSignal` in a Python file or module, its `signal(t, "
            "params, out)` writing position, velocity, acceleration per axis and yaw with its "
            "two derivatives." + PLUGIN_CODE_RUNS,
            (_PLUGIN_PATH, _PLUGIN_NAME, _PLUGIN_PARAMS),
            '[reference]\nkind = "plugin"\npath = "examples/signals.py"\nname = "FigureEight"\n'
            "params = { a = 2.0, omega = 0.2 }\n",
            variant="plugin",
            dispatch="kind",
        )
    )
    return sections


_PLUGIN_PATH = Key(
    "path",
    "string",
    "The plug-in's file (relative to the scenario file's directory) or an importable module.",
    valid="a .py file or a module name",
    default=REQUIRED,
)
_PLUGIN_NAME = Key("name", "string", "The plug-in class in that file or module.", default=REQUIRED)

PLUGIN_CODE_RUNS = (
    " **A scenario that names a plug-in runs that file's code when it loads** (as an import, "
    "Hydra's `instantiate` or a pickle does): read a file someone sent you before you fly it, "
    "or fly it with `--no-plugins` (`load_scenario(path, allow_plugins=False)`), which refuses "
    "it before importing anything. The CLI prints one line per plug-in file it imports."
)
"""Said in every plug-in section of docs/scenarios.md (and in docs/extending.md)."""
_PLUGIN_PARAMS = Key(
    "params",
    "table",
    "Values of the class's fields (its parameters); fields not given keep their defaults.",
    shape="{field = value}",
    default_text="the class's defaults",
)


def _controller_sections() -> list[Section]:
    from .controllers import (
        CONTROLLER_KINDS,
        ISMC,
        LAWS,
        PAPER_ISMC_G,
        PAPER_ISMC_RHO,
        PAPER_PD_GAINS,
        PD,
        SWITCHING,
        RCSubsystem,
        RobustController,
    )
    from .conventions import SUBSYSTEMS

    subs = ", ".join(SUBSYSTEMS)
    paper = RobustController.paper()
    gains = Key(
        "gains",
        "table",
        "PD gains (kp, kd) of each subsystem, u = -(kp e1 + kd e2) (eq 54).",
        "z: (m/s²)/m, (m/s²)/(m/s); angles: N m/rad, N m s/rad",
        f"> 0; all of {subs}",
        shape="{z = [kp, kd], phi = [kp, kd], theta = [kp, kd], psi = [kp, kd]}",
        default=dict(PAPER_PD_GAINS),
    )
    switching = Key(
        "switching",
        "string",
        "Switching function: `sign`, or a boundary layer sat(s/ε) or tanh(s/ε).",
        choices=tuple(SWITCHING),
    )
    layer = Key(
        "boundary_layer", "number", "Width ε of the boundary layer.", "units of the surface", "> 0"
    )
    sample_period = Key(
        "sample_period",
        "number",
        "0: the law runs in continuous time (the paper). Ts > 0: a digital controller, its "
        "actions and its states' rates computed from the measurements at t = 0, Ts, 2 Ts, ... "
        "and held until the next sample.",
        "s",
        "0, or a whole number of steps",
        default=0.0,
    )
    ismc = ISMC()
    rc_keys = (
        Key(
            "preset",
            "string",
            "Where the gains come from: `paper` (eq 50-52) or `designed` (designed for this "
            "scenario by rotorsmc's LMI pipeline with the `[design]` options).",
            choices=("paper", "designed"),
            default="paper",
        ),
        Key(
            "law",
            "string",
            "`corrected`: eq 14 with the + K2 R term restored; `printed`: as printed.",
            choices=LAWS,
            default=paper.law,
        ),
        dataclasses.replace(switching, default=paper.switching),
        dataclasses.replace(layer, default=paper.boundary_layer),
        Key(
            "subsystems",
            "table",
            "Gains to change, per subsystem: `[controller.subsystems.<s>]` below.",
            valid=f"some of {subs}",
            shape="{<s> = {T, R, K1, K2, K3, rho}}",
            default_text="the preset's",
        ),
        sample_period,
    )
    paper_rows = "; ".join(
        f"{s}: T = {_toml(p.T)}, R = {p.R!r}, K1 = {p.K1!r}, K2 = {p.K2!r}, K3 = {p.K3!r}, "
        f"rho = {p.rho!r}"
        for s, p in paper.subsystems.items()
    )
    return [
        Section(
            "controller",
            "The scenario's controller (`rotorsmc simulate --controller NAME` flies a named "
            "preset instead). Without the section: PD with the paper's gains. The other keys "
            "depend on `kind`, below.",
            (
                Key(
                    "kind",
                    "string",
                    "The control law.",
                    choices=(*CONTROLLER_KINDS, "plugin"),
                    default="pd",
                ),
            ),
            '[controller]\nkind = "ismc"\n',
            dispatch="kind",
            unknown="unknown controller",
        ),
        Section(
            "controller",
            "PD control of each subsystem (eq 54).",
            _fields(PD, [gains, sample_period]),
            '[controller]\nkind = "pd"\n'
            "gains = { z = [2.0, 1.0], phi = [3.0, 1.2], theta = [3.0, 1.2], psi = [2.5, 1.0] }\n",
            variant="pd",
            dispatch="kind",
            source=PD,
        ),
        Section(
            "controller",
            "Integral sliding mode control (eq 55-57): u = u0 + u1, u0 the PD law, "
            "u1 = -(G B)^T ρ sw(σ).",
            (
                dataclasses.replace(gains, doc="PD gains (kp, kd) of u0, as for `pd`."),
                Key(
                    "G",
                    "table",
                    "Sliding-variable gains (G1, G2) of each subsystem.",
                    "",
                    f"G2 != 0; all of {subs}",
                    shape="{z = [G1, G2], phi = [G1, G2], theta = [G1, G2], psi = [G1, G2]}",
                    default=dict(PAPER_ISMC_G),
                ),
                Key(
                    "rho",
                    "table",
                    "Switching gain ρ of each subsystem.",
                    "the input's per unit of G B",
                    f">= 0; all of {subs}",
                    shape="{z = ρ, phi = ρ, theta = ρ, psi = ρ}",
                    default=dict(PAPER_ISMC_RHO),
                ),
                dataclasses.replace(switching, default=ismc.switching),
                dataclasses.replace(layer, default=ismc.boundary_layer, unit="units of σ"),
                sample_period,
            ),
            '[controller]\nkind = "ismc"\nswitching = "saturation"\nboundary_layer = 0.05\n'
            "rho = { z = 50.0, phi = 50.0, theta = 50.0, psi = 50.0 }\n",
            variant="ismc",
            dispatch="kind",
            source=ISMC,
        ),
        Section(
            "controller",
            "The paper's robust controller: dynamic sliding mode with a PID surface "
            "(eq 6-14, 51-53).",
            rc_keys,
            '[controller]\nkind = "rc"\npreset = "paper"\nlaw = "corrected"\n'
            'switching = "tanh"\nboundary_layer = 0.01\n\n'
            "[controller.subsystems.phi]\nrho = 0.5\n",
            variant="rc",
            dispatch="kind",
            source=RobustController,
        ),
        Section(
            "controller",
            "A user's own controller (docs/extending.md): a subclass of "
            "`rotorsmc.SubsystemController` or `rotorsmc.FullStateController` defined in a "
            "Python file or an importable module. Its law runs on both backends when it is "
            "compiled with `numba.njit`, on the reference backend when it is plain Python. A "
            "sweep's `controller` axis takes `FILE.py:CLASS` too." + PLUGIN_CODE_RUNS,
            (
                Key(
                    "path",
                    "string",
                    "The plug-in's file (relative to the scenario file's directory) or an "
                    "importable module name.",
                    valid="a .py file or a module name",
                    default=REQUIRED,
                ),
                Key(
                    "name",
                    "string",
                    "The plug-in class in that file or module.",
                    default=REQUIRED,
                ),
                Key(
                    "params",
                    "table",
                    "Values of the class's fields (its parameters); fields not given keep "
                    "their defaults.",
                    shape="{field = value}",
                    default_text="the class's defaults",
                ),
            ),
            '[controller]\nkind = "plugin"\npath = "examples/super_twisting.py"\n'
            'name = "SuperTwisting"\n\n[controller.params]\n'
            "k1 = { z = 3.0, phi = 12.0, theta = 12.0, psi = 8.0 }\n",
            variant="plugin",
            dispatch="kind",
        ),
        Section(
            "controller.subsystems.<s>",
            f'RC gains of subsystem `<s>` (one of {_codes(SUBSYSTEMS)}), with `kind = "rc"`; '
            f"keys not given keep the preset's value. The `paper` preset: {paper_rows}.",
            _fields(
                RCSubsystem,
                [
                    Key(
                        "T",
                        "list of numbers",
                        "Diagonal (T11, T22) of the transformation z = T e (eq 50).",
                        "",
                        "2 numbers, non-zero",
                        shape="[T11, T22]",
                        default_text="the preset's",
                    ),
                    Key("R", "number", "Adjoint gain: φ = z2 + R z1.", default_text="the preset's"),
                    Key(
                        "K1",
                        "number",
                        "Gain of φ in the PID surface Φ = K1 φ + K2 ∫φ + K3 φ̇.",
                        valid="> 0",
                        default_text="the preset's",
                    ),
                    Key(
                        "K2",
                        "number",
                        "Gain of ∫φ in the surface.",
                        valid="> 0",
                        default_text="the preset's",
                    ),
                    Key(
                        "K3",
                        "number",
                        "Gain of φ̇ in the surface.",
                        valid="> 0",
                        default_text="the preset's",
                    ),
                    Key(
                        "rho",
                        "number",
                        "Switching gain ρ.",
                        valid=">= 0",
                        default_text="the preset's",
                    ),
                ],
            ),
            '[controller]\nkind = "rc"\n\n[controller.subsystems.z]\nT = [-1.0, 100.0]\n'
            "R = -167.487\nK1 = 0.03118\nK2 = 0.02348\nK3 = 0.0188\nrho = 7.95455\n",
            source=RCSubsystem,
        ),
    ]


def _disturbance_sections() -> list[Section]:
    from .conventions import CHANNELS
    from .disturbance import FORCE_UNITS, NATIVE_UNITS, RANDOM_READINGS, TERM_TYPES, Disturbances
    from .dryden import W20_KNOTS
    from .tabulated import OUTSIDE_MODES

    dist = Disturbances()
    channel = Key("channel", "string", "Where the term adds (see above).", choices=CHANNELS)
    unit = Key(
        "unit",
        "string",
        "Unit of the term's values: the channel's own (`m/s^2` on `accel_x/y/z` and "
        "`control_uz_bar`, `rad/s^2` on `accel_phi/theta/psi`, `N m` on `control_tau_*`), or "
        "on `accel_x/y/z` a force `N` (divided by the true plant's mass), on "
        "`accel_phi/theta/psi` a body torque `N m` (through the paper plant's inverse "
        "inertia, eq 3: it reaches φ̈ and ψ̈ when Ixz ≠ 0).",
        choices=tuple(dict.fromkeys([*NATIVE_UNITS.values(), *FORCE_UNITS.values()])),
        default_text="the channel's",
    )
    term_keys = {
        "cosine": [
            Key("amplitude", "number", "Amplitude.", _CHANNEL_UNIT),
            Key("angular_frequency", "number", "Angular frequency.", "rad/s"),
            Key("phase", "number", "Phase.", "rad"),
            Key("offset", "number", "Constant added.", _CHANNEL_UNIT),
        ],
        "sawtooth": [
            Key("amplitude", "number", "Amplitude.", _CHANNEL_UNIT),
            Key("frequency", "number", "Repetition frequency.", "Hz", "> 0"),
            Key(
                "bipolar",
                "boolean",
                "true: ramps from -amplitude to +amplitude each period; false: 0 to amplitude.",
            ),
        ],
        "random_hold": [
            Key("amplitude", "number", "Bound of the values.", _CHANNEL_UNIT),
            Key("frequency", "number", "New values per second.", "Hz", "> 0"),
        ],
        "band_limited": [
            Key("amplitude", "number", "Bound of the sum.", _CHANNEL_UNIT),
            Key("cutoff", "number", "Highest component frequency.", "Hz", "> 0"),
            Key("components", "integer", "Number of cosines.", "", ">= 1"),
        ],
        "constant": [Key("value", "number", "The value.", _CHANNEL_UNIT)],
        "pulse": [
            Key("value", "number", "Value during the pulse.", _CHANNEL_UNIT),
            Key("start", "number", "Start of the pulse.", "s"),
            Key("stop", "number", "End of the pulse.", "s", ">= start"),
        ],
        "dryden": [
            Key(
                "drag",
                "number",
                "Linear drag coefficient per unit mass: a wind velocity w gives the "
                "acceleration `drag w`. The vehicle's own drag on its velocity is not modelled "
                "(a plant property the paper leaves out): the term is a function of time.",
                "1/s",
                ">= 0",
            ),
            Key(
                "level",
                "string",
                "MIL-F-8785C low-altitude turbulence level: the wind speed at 20 ft W20 = 15, "
                "30, 45 kt; σ_w = 0.1 W20.",
                choices=tuple(W20_KNOTS),
            ),
            Key(
                "altitude",
                "number",
                "Altitude of the low-altitude model (its scale lengths and intensities; the "
                "standard's formulas hold from 3 m to 300 m and the altitude is clipped to "
                "that range).",
                "m",
                "> 0",
            ),
            Key(
                "speed",
                "number",
                "Speed V at which the frozen turbulence field is carried past the vehicle "
                "(sets the time scales L/V). Needed when `mean_wind` is 0.",
                "m/s",
                "> 0",
                default_text="|mean_wind|",
            ),
            Key(
                "mean_wind",
                "list of numbers",
                "Steady wind velocity, world frame; the gusts add to it.",
                "m/s",
                shape="[x, y, z]",
            ),
        ],
        "tabulated": [
            Key(
                "file",
                "string",
                "CSV (a header row of column names; `#` lines are comments) or Parquet file; "
                "a relative path is read from the scenario file's directory.",
                "path",
                default=REQUIRED,
            ),
            Key("column", "string", "The column of values.", "`unit`", default=REQUIRED),
            *_table_timing_keys(),
            Key("scale", "number", "Multiplies the column.", "factor"),
            TIME_OFFSET_KEY,
            Key(
                "outside",
                "string",
                "Outside the table's span: the end value (`hold`), 0 (`zero`), or refuse a run "
                "that reaches past it (`error`).",
                choices=OUTSIDE_MODES,
            ),
        ],
    }
    sections = [
        Section(
            "disturbances",
            "What acts on the vehicle besides the controls: a preset, extra terms, a scale and "
            "a seed. Without the section: none.",
            (
                Key(
                    "preset",
                    "string",
                    "`paper`: eq 49 on the accelerations, a sawtooth on ū_z and random torques "
                    "(docs/paper-notes.md, R4-R6); `none`: only `terms`.",
                    choices=("paper", "none"),
                    default="none",
                ),
                Key(
                    "random_reading",
                    "string",
                    "Reading of the paper's random torque (docs/paper-notes.md, R6): `zoh` "
                    "held 0.5 s, `per_step` a new value every step, `band_limited` a random sum "
                    'of cosines up to 2 Hz. Used with `preset = "paper"`.',
                    choices=RANDOM_READINGS,
                    default=RANDOM_READINGS[0],
                ),
                Key(
                    "bipolar_sawtooth",
                    "boolean",
                    "The paper's ū_z sawtooth ramps -1.2 .. +1.2 (true) or 0 .. 1.2 (false). "
                    'Used with `preset = "paper"`.',
                    default=True,
                ),
                Key(
                    "scale",
                    "number",
                    "Multiplies every term, the preset's and `terms`.",
                    "factor",
                    ">= 0",
                    default=dist.scale,
                ),
                Key(
                    "seed",
                    "integer",
                    "Seed of the random terms: term i draws from child i of "
                    "SeedSequence(seed). A sweep or batch passes its own.",
                    "",
                    ">= 0",
                    default=dist.seed,
                ),
                Key(
                    "terms",
                    "array of tables",
                    "Terms added to the preset's: `[[disturbances.terms]]` below.",
                    default=[],
                ),
            ),
            '[disturbances]\npreset = "paper"\nrandom_reading = "zoh"\n'
            "bipolar_sawtooth = true\nscale = 0.5\nseed = 7\n",
        ),
        Section(
            "disturbances.terms",
            "One disturbance term per table, in a `[[disturbances.terms]]` array; terms on the "
            "same channel add. Errors name a term by its 0-based index: "
            "`disturbances.terms[2].channel`. The keys depend on `type`, below. Every term has "
            "a `channel`, where it adds: the acceleration rows of eq 2 `accel_x`, `accel_y`, "
            "`accel_z` (m/s²), `accel_phi`, `accel_theta`, `accel_psi` (rad/s²), or the "
            "control signals `control_uz_bar` (m/s², before the feedback linearisation), "
            "`control_tau_phi`, `control_tau_theta`, `control_tau_psi` (N m); the unit of an "
            "amplitude or value is its channel's unless the term's `unit` gives a force (N) "
            "or a body torque (N m) on an acceleration channel. A `dryden` term is the "
            "exception: it adds to `accel_x`, `accel_y`, `accel_z` at once.",
            (
                Key(
                    "type",
                    "string",
                    "The kind of term.",
                    choices=(*TERM_TYPES, "plugin"),
                    default=REQUIRED,
                ),
            ),
            '[[disturbances.terms]]\ntype = "constant"\nchannel = "accel_z"\nvalue = -0.3\n\n'
            '[[disturbances.terms]]\ntype = "pulse"\nchannel = "accel_x"\nvalue = 1.0\n'
            "start = 10.0\nstop = 12.0\n",
            dispatch="type",
            unknown="unknown disturbance",
            array=True,
        ),
    ]
    for name, cls in TERM_TYPES.items():
        # Every term has a channel and a unit, but a Dryden term: its three channels are fixed
        channel_keys = [] if cls.own_rows else [channel]
        unit_keys = [] if cls.own_rows else [unit]
        sections.append(
            Section(
                "disturbances.terms",
                _TERM_DOC[name],
                _fields(cls, [*channel_keys, *term_keys[name], *unit_keys]),
                f'[[disturbances.terms]]\ntype = "{name}"\n{_TERM_EXAMPLE[name]}',
                variant=name,
                dispatch="type",
                source=cls,
                array=True,
            )
        )
    sections.append(
        Section(
            "disturbances.terms",
            "A user's disturbance signal (docs/extending.md): a subclass of "
            "`rotorsmc.plugins.DisturbanceSignal` in a Python file or module, its `signal(t, "
            "params)` giving the value on `channel` (in the channel's unit or `unit`)."
            + PLUGIN_CODE_RUNS,
            (
                dataclasses.replace(channel, default=REQUIRED),
                _PLUGIN_PATH,
                _PLUGIN_NAME,
                _PLUGIN_PARAMS,
                dataclasses.replace(unit, default=_FROM_CODE, default_text="the channel's"),
            ),
            '[[disturbances.terms]]\ntype = "plugin"\nchannel = "accel_x"\nunit = "N"\n'
            'path = "examples/signals.py"\nname = "Gust"\nparams = { amplitude = 2.0 }\n',
            variant="plugin",
            dispatch="type",
            array=True,
        )
    )
    return sections


def _rotor_sections() -> list[Section]:
    from .conventions import N_ROTORS_MAX
    from .rotors.config import _FAILURE_KEYS, _ROTOR_KEYS, LAYOUTS, PRIORITIES, RotorConfig
    from .rotors.geometry import (
        DEFAULT_ARM_LENGTH,
        DEFAULT_DRAG_TO_THRUST,
        DEFAULT_MAX_THRUST,
        DEFAULT_MOTOR_TIME_CONSTANT,
        HEXA_SPINS,
        N_ROTORS_MIN,
        RotorFailure,
        RotorGeometry,
    )

    geometry = {f.name: f.default for f in dataclasses.fields(RotorGeometry)}
    config = {f.name: f.default for f in dataclasses.fields(RotorConfig)}
    failure = {f.name: f.default for f in dataclasses.fields(RotorFailure)}
    custom = '; layout = "custom" only'
    rotors = [
        Key("enabled", "boolean", "false: ideal actuators, as without the section.", default=True),
        Key(
            "layout",
            "string",
            "`hexa_x`: arms at 30°, 90°, ..., 330°; `hexa_plus`: 0°, 60°, ..., 300°; "
            "`custom`: `angles_deg`, `spins`, `tilt_deg`.",
            choices=LAYOUTS,
            default=LAYOUTS[0],
        ),
        Key(
            "arm_length",
            "number",
            "Distance from the centre of mass to each hub.",
            "m",
            "> 0",
            default=DEFAULT_ARM_LENGTH,
        ),
        Key(
            "angles_deg",
            "list of numbers",
            "Arm azimuths, counter-clockwise from x_B seen from above" + custom + ".",
            "deg",
            f"{N_ROTORS_MIN} to {N_ROTORS_MAX} rotors",
            default_text='required with layout = "custom"',
        ),
        Key(
            "spins",
            "list of integers",
            "+1: counter-clockwise seen from above, -1: clockwise, one per rotor" + custom + ".",
            valid="+1 or -1 each; both directions",
            default=list(HEXA_SPINS),
        ),
        Key(
            "tilt_deg",
            "number",
            "Tilt of each thrust axis about its arm" + custom + ".",
            "deg",
            default=0.0,
        ),
        Key(
            "max_thrust",
            "number",
            "Thrust limit f_max of each rotor.",
            "N",
            "> min_thrust",
            default=DEFAULT_MAX_THRUST,
        ),
        Key(
            "min_thrust",
            "number",
            "Lower thrust limit f_min.",
            "N",
            ">= 0",
            default=geometry["min_thrust"],
        ),
        Key(
            "drag_to_thrust",
            "number",
            "Propeller drag torque per unit thrust k_m.",
            "m",
            "> 0",
            default=DEFAULT_DRAG_TO_THRUST,
        ),
        Key(
            "motor_time_constant",
            "number",
            "First-order thrust lag τ_m (0: ideal motors).",
            "s",
            ">= 0",
            default=DEFAULT_MOTOR_TIME_CONSTANT,
        ),
        Key(
            "max_thrust_rate",
            "number",
            "Limit on the rate of change of each thrust.",
            "N/s",
            "finite, > 0; needs motor_time_constant > 0",
            default_text="no limit",
        ),
        Key(
            "priority",
            "string",
            "What the allocator gives up once the wrench is unreachable: `thrust` keeps u_z "
            "(gives up yaw, then roll/pitch), `attitude` gives up yaw, then u_z (PX4's).",
            choices=tuple(PRIORITIES),
            default=config["priority"],
        ),
        Key(
            "ideal",
            "boolean",
            "Apply the wrench as commanded through the rotor path (a check that it leaves "
            "the paper's numbers unchanged).",
            default=config["ideal"],
        ),
        Key("failure", "table", "A rotor failure: `[rotors.failure]` below.", default_text="none"),
    ]
    return [
        Section(
            "rotors",
            "Rotor-level realism beyond the paper: a mixer (allocator) with thrust limits, "
            "motor lag and optionally a rotor failure between the controller's wrench and the "
            "plant. Without the section: ideal actuators (the paper).",
            _ordered(_ROTOR_KEYS, rotors),
            '[rotors]\nlayout = "custom"\nangles_deg = [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]\n'
            "spins = [1, -1, 1, -1, 1, -1]\ntilt_deg = 5.0\narm_length = 0.5\n"
            "max_thrust = 15.0\nmin_thrust = 0.5\ndrag_to_thrust = 0.02\n"
            'motor_time_constant = 0.03\nmax_thrust_rate = 200.0\npriority = "attitude"\n'
            "enabled = true\nideal = false\n",
        ),
        Section(
            "rotors.failure",
            "One rotor's thrust drops to a fraction of its command from a given time.",
            _ordered(
                _FAILURE_KEYS,
                [
                    Key(
                        "rotor",
                        "integer",
                        "The failed rotor, 1-based (rotor 1 = the first arm).",
                        valid="1..number of rotors",
                        default=REQUIRED,
                    ),
                    Key("time", "number", "Failure time.", "s", ">= 0", default=0.0),
                    Key(
                        "remaining_fraction",
                        "number",
                        "Thrust the rotor still produces.",
                        "fraction",
                        "in [0, 1)",
                        default=failure["remaining_fraction"],
                    ),
                    Key(
                        "allocator_informed",
                        "boolean",
                        "The allocator is told (it reallocates from `time` on).",
                        default=failure["allocator_informed"],
                    ),
                ],
            ),
            '[rotors]\nlayout = "hexa_x"\n\n[rotors.failure]\nrotor = 1\ntime = 50.0\n'
            "remaining_fraction = 0.0\nallocator_informed = true\n",
        ),
    ]


def _sensing_sections() -> list[Section]:
    """``[sensing]``: the sensors and the estimator (rotorsmc.sensing, docs/sensing.md)."""
    from .sensing import ESTIMATORS, GROUP_UNITS, SENSING_PRESETS, SENSOR_GROUPS

    axes = "one number for the three axes, or [x, y, z] / [φ, θ, ψ]"
    per_axis = "number or list of numbers"
    sensor_keys = (
        Key("noise", per_axis, "White-noise standard deviation of one sample.", "unit", ">= 0",
            shape=axes, default=0.0),
        Key("bias", per_axis, "Constant bias (the random walk's start).", "unit", "finite",
            shape=axes, default=0.0),
        Key("bias_walk", per_axis, "Bias random-walk density σ_w: the bias moves by "
            "σ_w √Δt w between samples Δt apart.", "unit/√s", ">= 0", shape=axes, default=0.0),
        Key("quantisation", per_axis, "Quantisation step of the output (0: none).", "unit",
            ">= 0", shape=axes, default=0.0),
        Key("rate", "number", "Sample rate (0: every integration step); a sample is taken at "
            "the first step at or after its instant, and held.", "Hz", ">= 0 and <= 1/step",
            default=0.0),
        Key("latency", "number", "Age of a sample when the controllers get it (rounded up to "
            "whole steps).", "s", ">= 0", default=0.0),
        Key("source", "string", "Where the numbers come from.", default=""),
    )  # fmt: skip
    units = ", ".join(f"`{g}` {u}" for g, u in GROUP_UNITS.items())
    return [
        Section(
            "sensing",
            "What the controllers and the outer loop (eq 41, 47-48) read: the sensors, then the "
            "estimator (docs/sensing.md). The metrics, the divergence test and the figures read "
            "the true state. The default, `ideal`, is the true state continuously (the paper).",
            (
                Key(
                    "preset",
                    "string",
                    "The sensors to start from; the group tables below "
                    "change a preset's sensor key by key.",
                    choices=tuple(SENSING_PRESETS),
                    default="ideal",
                ),
                Key(
                    "seed",
                    "integer",
                    "Seed of the sensors' random stream (independent of `disturbances.seed`).",
                    valid=">= 0",
                    default=0,
                ),
                *(
                    Key(
                        g, "table", f"The {g} sensor: `[sensing.{g}]`.", default_text="the preset's"
                    )
                    for g in SENSOR_GROUPS
                ),
                Key(
                    "estimator",
                    "table",
                    "The estimator: `[sensing.estimator]`.",
                    default_text="none",
                ),
            ),  # fmt: skip
            '[sensing]\npreset = "mocap"\nseed = 3\n\n[sensing.position]\nlatency = 0.01\n\n'
            "[sensing.velocity]\nnoise = 0.05\n\n[sensing.attitude]\nrate = 200.0\n\n"
            "[sensing.rate]\nquantisation = 0.001\n",
        ),
        Section(
            "sensing.<sensor>",
            f"One sensor, `<sensor>` one of {_codes(SENSOR_GROUPS)} (units: {units}); keys not "
            "given keep the preset's value.",
            sensor_keys,
            "[sensing.attitude]\nnoise = [0.001, 0.001, 0.003]\nrate = 200.0\nlatency = 0.004\n",
        ),
        Section(
            "sensing.estimator",
            "The stage between the sensors and the controllers (docs/sensing.md). The other "
            "keys depend on `kind`, below.",
            (
                Key(
                    "kind",
                    "string",
                    "`none`: the measurements as they are; `low-pass`; `plugin`: a user's.",
                    choices=(*ESTIMATORS, "plugin"),
                    default="low-pass",
                ),
            ),
            '[sensing.estimator]\nkind = "low-pass"\nvelocity = 0.01\n',
            dispatch="kind",
            unknown="unknown estimator",
        ),
        Section(
            "sensing.estimator",
            "A first-order low-pass per channel, x̂_k = x̂_{k-1} + α (ỹ_k - x̂_{k-1}), "
            "α = 1 - exp(-h/τ), per group (`none` ignores the time constants).",
            tuple(
                Key(
                    g,
                    "number",
                    f"τ of the {g} channels (0: as measured).",
                    "s",
                    ">= 0",
                    default=0.0,
                )
                for g in SENSOR_GROUPS
            ),  # fmt: skip
            '[sensing.estimator]\nkind = "low-pass"\nvelocity = 0.01\nrate = 0.005\n',
            variant="low-pass",
            aliases=("none",),
            dispatch="kind",
        ),
        Section(
            "sensing.estimator",
            "A user's estimator (docs/sensing.md): a subclass of "
            "`rotorsmc.plugins.StateEstimator` in a Python file or module, its `estimate(t, "
            "measured, applied, params, state, estimate)` called once per step after the "
            "sensors, writing what the controllers read." + PLUGIN_CODE_RUNS,
            (_PLUGIN_PATH, _PLUGIN_NAME, _PLUGIN_PARAMS),
            '[sensing.estimator]\nkind = "plugin"\npath = "examples/estimators.py"\n'
            'name = "AltitudeObserver"\nparams = { bandwidth = 20.0 }\n',
            variant="plugin",
            dispatch="kind",
        ),
    ]


def _design_section() -> Section:
    from .controllers import LAWS, SWITCHING
    from .design.ellipsoid_lmi import PAPER_EPSILON
    from .design.options import (
        DEFAULT_DAMPING,
        DEFAULT_K3,
        DEFAULT_NATURAL_FREQUENCY,
        DEFAULT_POLE_BOUND,
        REACHING_BOUNDS,
        DesignOptions,
    )

    per = "one number for all subsystems, or a table of some of z, phi, theta, psi"
    return Section(
        "design",
        "Options of the designed RC (the `rc-designed` preset, and `[controller]` "
        '`kind = "rc"`, `preset = "designed"`); docs/paper-notes.md (C8, C10, C11) gives '
        "the reasons for each default. A per-subsystem option takes one number or a table of "
        "some subsystems (the others keep their defaults).",
        _fields(
            DesignOptions,
            [
                Key(
                    "pole_bound",
                    "number or table",
                    "Bound on the z1 pole (the LMI places it).",
                    "rad/s",
                    "> 0; " + per,
                    default=dict(DEFAULT_POLE_BOUND),
                ),
                Key(
                    "natural_frequency",
                    "number or table",
                    "Natural frequency of the surface filter K3 s² + K1 s + K2 (eq 36-37).",
                    "rad/s",
                    "> 0; " + per,
                    default=dict(DEFAULT_NATURAL_FREQUENCY),
                ),
                Key(
                    "damping",
                    "number or table",
                    "Damping ratio of the surface filter.",
                    "",
                    "> 0; " + per,
                    default=dict(DEFAULT_DAMPING),
                ),
                Key(
                    "K3",
                    "number or table",
                    "Leading surface gain (a gauge).",
                    "s",
                    "> 0; " + per,
                    default=dict(DEFAULT_K3),
                ),
                Key(
                    "alpha2",
                    "number",
                    "Decay rate α2 of eq 30, fixed instead of searched.",
                    "1/s",
                    "> 0 (>= 2 pole_bound is infeasible)",
                    default_text="searched",
                ),
                Key(
                    "epsilon",
                    "number",
                    "ε of eq 30 (a gauge for X).",
                    "",
                    "> 0",
                    default_text=f"the paper's {PAPER_EPSILON!r}",
                ),
                Key(
                    "alpha1",
                    "number or table",
                    "Reaching margin α1, fixed instead of derived from `reach_time_target`.",
                    "surface units/s",
                    "> 0; " + per,
                    default_text="from reach_time_target",
                ),
                Key("reach_time_target", "number", "Reach time that α1 is sized for.", "s", "> 0"),
                Key(
                    "alpha1_fraction",
                    "number",
                    "Lower bound of α1 as a fraction of χ̄.",
                    "fraction",
                    ">= 0",
                ),
                Key(
                    "disturbance_margin",
                    "number",
                    "Factor on every disturbance bound of the scenario (>= 1 is conservative).",
                    "factor",
                    "> 0",
                ),
                Key(
                    "reaching_bound",
                    "string",
                    "How ρ is sized: `matched` ρ = α1 + χ̄ (the matched disturbance term of Φ̇); "
                    "`eq19` eq 19-20 as the paper states it (far larger for z).",
                    choices=REACHING_BOUNDS,
                ),
                Key(
                    "law",
                    "string",
                    "Law of the resulting RC (as `[controller]` `law`).",
                    choices=LAWS,
                ),
                Key(
                    "switching",
                    "string",
                    "Switching of the resulting RC.",
                    choices=tuple(SWITCHING),
                ),
                Key(
                    "boundary_layer",
                    "number",
                    "Boundary layer of the resulting RC.",
                    "units of the surface",
                    "> 0",
                ),
            ],
        ),
        "[design]\npole_bound = { z = 2.0, phi = 2.5 }\nnatural_frequency = 6.0\n"
        "damping = 0.9\nalpha2 = 0.5\nepsilon = 2.9e-5\nalpha1 = { z = 0.2 }\n"
        'reach_time_target = 0.5\nreaching_bound = "matched"\n',
        source=DesignOptions,
    )


@functools.cache
def scenario_schema(scenario_module) -> Schema:
    """The scenario file format; ``scenario_module`` is :mod:`rotorsmc.scenario` (passed in by
    its loader: this module sits below the loaders it describes, so it imports neither)."""
    from .architecture import ANGLE_RATE_REFERENCES, VIRTUAL_THRUSTS, OuterLoop
    from .conventions import STATE_NAMES, STATE_UNITS
    from .vehicle import PLANT_MODELS, Vehicle

    Scenario, Uncertainty = scenario_module.Scenario, scenario_module.Uncertainty

    scenario = {f.name: f.default for f in dataclasses.fields(Scenario)}
    simulation = [dataclasses.replace(k, default=scenario[k.name]) for k in _simulation_keys()]
    inertia = "the tensor positive definite (vehicle.inertia)"
    state_doc = {
        "x": "Position x (inertial frame, z up).",
        "y": "Position y.",
        "z": "Height z.",
        "vx": "Velocity ẋ.",
        "vy": "Velocity ẏ.",
        "vz": "Velocity ż.",
        "phi": "Roll angle φ.",
        "theta": "Pitch angle θ.",
        "psi": "Yaw angle ψ.",
        "phi_dot": "Roll rate φ̇.",
        "theta_dot": "Pitch rate θ̇.",
        "psi_dot": "Yaw rate ψ̇.",
    }
    table = "table"
    sections = [
        Section(
            "",
            "A scenario file holds one closed-loop experiment. Every section is optional.",
            (
                Key(
                    "name",
                    "string",
                    "Label of the scenario (results, plots).",
                    default_text="the file name without .toml",
                ),
                Key("description", "string", "Free text.", default=""),
                Key(
                    "simulation",
                    table,
                    "Time span, step, integrator: `[simulation]`.",
                    default_text="the defaults of [simulation]",
                ),
                Key("vehicle", table, "The nominal airframe: `[vehicle]`.", default_text="Table 1"),
                Key(
                    "uncertainty",
                    table,
                    "Errors of the true plant: `[uncertainty]`.",
                    default_text="none",
                ),
                Key("initial_state", table, "x̄0: `[initial_state]`.", default_text="all 0"),
                Key(
                    "reference",
                    table,
                    "The trajectory: `[reference]`.",
                    default_text="hover at [0, 0, 1] m",
                ),
                Key(
                    "controller",
                    table,
                    "The controller: `[controller]`.",
                    default_text="PD, the paper's gains",
                ),
                Key(
                    "architecture",
                    table,
                    "Outer loop and feedback linearisation: `[architecture]`.",
                    default_text="the defaults of [architecture]",
                ),
                Key("disturbances", table, "Disturbances: `[disturbances]`.", default_text="none"),
                Key(
                    "rotors",
                    table,
                    "Rotor-level actuators: `[rotors]`.",
                    default_text="ideal actuators",
                ),
                Key(
                    "sensing",
                    table,
                    "What the controllers see: `[sensing]`.",
                    default_text="ideal (the true state)",
                ),
                Key(
                    "design",
                    table,
                    "Options of the designed RC: `[design]`.",
                    default_text="the defaults of [design]",
                ),
            ),
            'name = "hover-gust"\ndescription = "Hover at 1 m, a 2 s gust along x, PD"\n\n'
            "[simulation]\nduration = 10.0\nstep = 0.001\n\n"
            '[reference]\nkind = "hover"\nposition = [0.0, 0.0, 1.0]\n\n'
            '[controller]\nkind = "pd"\n\n'
            '[[disturbances.terms]]\ntype = "pulse"\nchannel = "accel_x"\nvalue = 0.5\n'
            "start = 2.0\nstop = 4.0\n",
        ),
        Section(
            "simulation",
            "Time span and numerical integration (fixed step).",
            tuple(simulation),
            '[simulation]\nduration = 20.0\nstep = 0.002\nintegrator = "rk4"\nlog_every = 10\n',
        ),
        Section(
            "vehicle",
            "The nominal vehicle: what the controllers know (Table 1 by default).",
            _fields(
                Vehicle,
                [
                    Key("mass", "number", "Total mass m.", "kg", "> 0"),
                    Key("Ixx", "number", "Moment of inertia about body x.", "kg m²", inertia),
                    Key("Iyy", "number", "Moment of inertia about body y.", "kg m²", inertia),
                    Key("Izz", "number", "Moment of inertia about body z.", "kg m²", inertia),
                    Key(
                        "Ixz",
                        "number",
                        "Product of inertia Ixz = Izx.",
                        "kg m²",
                        "Ixx Izz - Ixz² > 0",
                    ),
                    Key(
                        "Ixy",
                        "number",
                        "Product of inertia Ixy (eq 2 assumes 0).",
                        "kg m²",
                        '0 with model = "paper"',
                    ),
                    Key(
                        "Iyz",
                        "number",
                        "Product of inertia Iyz (eq 2 assumes 0).",
                        "kg m²",
                        '0 with model = "paper"',
                    ),
                    Key("gravity", "number", "Gravitational acceleration g.", "m/s²", "> 0"),
                    Key(
                        "model",
                        "string",
                        "`paper`: eq 2-3 (body rates taken equal to the Euler-angle rates); "
                        "`rigid_body`: eq 1 with the full inertia tensor.",
                        choices=PLANT_MODELS,
                    ),
                ],
            ),
            '[vehicle]\nmodel = "rigid_body"\nmass = 3.091\nIxx = 0.5059\nIyy = 0.4119\n'
            "Izz = 0.7822\nIxz = -0.0910\nIxy = 0.0\nIyz = 0.0\ngravity = 9.81\n",
            source=Vehicle,
        ),
        Section(
            "uncertainty",
            "Relative errors of the true plant against the nominal `[vehicle]`; the "
            "controllers always use the nominal one.",
            _fields(
                Uncertainty,
                [
                    Key(
                        "mass",
                        "number",
                        "The plant's mass is (1 + mass) x nominal.",
                        "fraction",
                        "> -1",
                    ),
                    Key(
                        "inertia",
                        "number",
                        "The plant's inertia tensor is (1 + inertia) x nominal.",
                        "fraction",
                        "> -1",
                    ),
                ],
            ),
            "[uncertainty]\nmass = 0.1\ninertia = -0.2\n",
            source=Uncertainty,
        ),
        Section(
            "initial_state",
            "The plant state x̄0 at t = 0 (docs/conventions.md); keys not given are 0.",
            tuple(
                Key(n, "number", state_doc[n], u, "finite", default=0.0)
                for n, u in zip(STATE_NAMES, STATE_UNITS, strict=True)
            ),
            "[initial_state]\nx = 4.0\ny = 2.0\nz = 0.02\nphi = 0.05\ntheta = 0.03\npsi = 0.05\n",
        ),
        *_reference_sections(),
        *_controller_sections(),
        Section(
            "architecture",
            "The outer loop (eq 47-48: x/y PD loops giving the attitude references) and the "
            "thrust feedback linearisation (eq 41).",
            _fields(
                OuterLoop,
                [
                    Key("k1", "number", "x-loop position gain (eq 47).", "s⁻²", "> 0"),
                    Key("k2", "number", "x-loop velocity gain (eq 47).", "s⁻¹", "> 0"),
                    Key("k3", "number", "y-loop position gain (eq 48).", "s⁻²", "> 0"),
                    Key("k4", "number", "y-loop velocity gain (eq 48).", "s⁻¹", "> 0"),
                    Key(
                        "max_tilt_deg",
                        "number",
                        "Clamp of |θ_ref| and |φ_ref|.",
                        "deg",
                        "> 0 and < 90",
                    ),
                    Key(
                        "min_thrust_accel",
                        "number",
                        "Lower bound on g + ū_z in eq 47-48.",
                        "m/s²",
                        "> 0",
                    ),
                    Key(
                        "position_bound",
                        "number",
                        "A run whose |x|, |y| or |z| exceeds it is stopped as diverged.",
                        "m",
                        "> 0",
                    ),
                    Key(
                        "angle_rate_reference",
                        "string",
                        "Rate of the attitude references: `filtered` a dirty derivative "
                        "s/(τ s + 1) of θ_ref and φ_ref, `zero` none.",
                        choices=ANGLE_RATE_REFERENCES,
                    ),
                    Key(
                        "filter_time_constant",
                        "number",
                        "τ of the derivative filter and of the ū_z low-pass.",
                        "s",
                        "> 0",
                    ),
                    Key(
                        "virtual_thrust",
                        "string",
                        "The ū_z eq 47-48 divide by: `filtered` low-passed with τ, `action` the "
                        "instantaneous one (as printed).",
                        choices=VIRTUAL_THRUSTS,
                    ),
                ],
            ),
            "[architecture]\nk1 = 0.64\nk2 = 1.6\nk3 = 0.64\nk4 = 1.6\nmax_tilt_deg = 30.0\n"
            'min_thrust_accel = 0.5\nposition_bound = 100.0\nangle_rate_reference = "zero"\n'
            'filter_time_constant = 0.02\nvirtual_thrust = "action"\n',
            source=OuterLoop,
        ),
        *_disturbance_sections(),
        *_rotor_sections(),
        *_sensing_sections(),
        _design_section(),
    ]
    return Schema(
        "scenario",
        "Scenario files (`rotorsmc simulate FILE`, `rotorsmc.load_scenario(path)`, a sweep's "
        "`base`): one closed-loop experiment. `scenarios/paper.toml` is the paper's Section V.",
        tuple(sections),
    )


# ------------------------------------------------------------------------------------ sweeps

_AXIS_DOC = {
    "controller": (
        "The controller preset (without this axis the base scenario's controller flies every "
        "run); `rc-designed` is designed once, for the nominal base scenario."
    ),
    "disturbance_reading": (
        'Reading of the paper\'s random torque; needs a base with `preset = "paper"`.'
    ),
    "disturbance_seed": "Explicit disturbance seeds instead of `replicate` (not both).",
    "replicate": "Disturbance realisations per grid point (default 1).",
    "disturbance_scale": "Multiplies the base's `[disturbances] scale`.",
    "mass_error": "Relative error of the plant's mass; replaces the base's `[uncertainty]`.",
    "inertia_error": "Relative error of the plant's inertia; replaces the base's `[uncertainty]`.",
    "initial_offset": "Added to the base's initial state (the state's SI unit).",
    "pd": "PD gain (absolute), flown by the runs of PD controllers.",
    "ismc": "ISMC gain (absolute), flown by the runs of ISMC controllers.",
    "rc": "RC gain (absolute), any RC preset.",
    "sensing": "A sensing preset (docs/sensing.md) instead of the base's `[sensing]`.",
    "sensing_seed": (
        "Explicit sensor seeds (else each replicate and sample draws its own, independent of "
        "its disturbance seed)."
    ),
    "sensing_noise_scale": "Multiplies every sensor's white noise (after `sensing`).",
    "sensing_latency": "Every sensor's latency, s (after `sensing`).",
    "sample_period": (
        "The built-in controllers' `sample_period`, s (a whole number of steps; 0: continuous)."
    ),
}
_AXIS_VALUES = {
    "controller": None,  # the registry, at build time
    "disturbance_reading": None,
    "disturbance_seed": "list of integers >= 0",
    "replicate": "integer >= 1 (a count, not a list)",
    "disturbance_scale": "numbers >= 0",
    "mass_error": "numbers > -1",
    "inertia_error": "numbers > -1",
    "sensing": None,
    "sensing_seed": "list of integers >= 0",
    "sensing_noise_scale": "numbers >= 0",
    "sensing_latency": "numbers >= 0",
    "sample_period": "numbers >= 0 (whole steps)",
}


def builtin_controller_presets(scenario) -> tuple[str, ...]:
    """The controller presets rotorsmc itself registers (``pd`` .. ``rc-designed``) in the
    registry of :mod:`rotorsmc.scenario`, in order: a plug-in's preset is valid in a sweep
    too, but not part of the documented format."""
    return tuple(
        name
        for name, factory in scenario._CONTROLLER_PRESETS.items()
        if getattr(factory, "__module__", "").startswith("rotorsmc.")
    )


def _axes(sweep_module, scenario_module) -> tuple[Axis, ...]:
    from .conventions import STATE_NAMES
    from .disturbance import RANDOM_READINGS

    GAIN_PARAMETERS, GRID_ONLY_AXES = sweep_module.GAIN_PARAMETERS, sweep_module.GRID_ONLY_AXES
    NUMERIC_AXES, SUBSYSTEM_GROUPS = sweep_module.NUMERIC_AXES, sweep_module.SUBSYSTEM_GROUPS

    values = dict(_AXIS_VALUES)
    values["controller"] = (
        f"list of {_codes(builtin_controller_presets(scenario_module))} (and presets "
        "registered with "
        "register_controller_preset)"
    )
    values["disturbance_reading"] = f"list of {_codes(RANDOM_READINGS)}"
    from .sensing import SENSING_PRESETS

    values["sensing"] = f"list of {_codes(tuple(SENSING_PRESETS))}"
    rng = "[low, high]"
    axes = [Axis(a, (a,), values.get(a, ""), "–", _AXIS_DOC.get(a, "")) for a in GRID_ONLY_AXES]
    axes += [Axis(a, (a,), values.get(a, ""), rng, _AXIS_DOC.get(a, "")) for a in NUMERIC_AXES]
    axes.append(
        Axis(
            "initial_offset.<state>",
            tuple(f"initial_offset.{s}" for s in STATE_NAMES),
            "numbers",
            rng,
            f"{_AXIS_DOC['initial_offset']} `<state>`: {_codes(STATE_NAMES)}.",
        )
    )
    groups = _codes(SUBSYSTEM_GROUPS)
    checks = {
        "kp": "> 0",
        "kd": "> 0",
        "K1": "> 0",
        "K2": "> 0",
        "K3": "> 0",
        "rho": ">= 0",
        "G2": "!= 0",
    }
    for kind, params in GAIN_PARAMETERS.items():
        rules = ", ".join(f"{p} {checks[p]}" for p in params if p in checks)
        axes.append(
            Axis(
                f"{kind}.<p>_<s>",
                tuple(f"{kind}.{p}_{g}" for p in params for g in SUBSYSTEM_GROUPS),
                f"numbers ({rules})",
                rng,
                f"{_AXIS_DOC.get(kind, '')} `<p>`: {_codes(params)}; `<s>`: {groups} "
                "(`angles`: phi, theta and psi together).",
            )
        )
    return tuple(axes)


@functools.cache
def sweep_schema(sweep_module, scenario_module) -> Schema:
    """The sweep file format; the modules are :mod:`rotorsmc.studies.sweep.spec` and
    :mod:`rotorsmc.scenario` (passed in by the sweep loader, see :func:`scenario_schema`)."""
    DEFAULT_CHUNK_SIZE = sweep_module.DEFAULT_CHUNK_SIZE
    DEFAULT_SUMMARY_METRICS = sweep_module.DEFAULT_SUMMARY_METRICS
    METRIC_NAMES, SIMULATION_KEYS = sweep_module.METRIC_NAMES, sweep_module.SIMULATION_KEYS
    SWEEP_KEYS = sweep_module.SWEEP_KEYS

    base_default = "the base scenario's"
    simulation = [
        dataclasses.replace(k, default=_FROM_CODE, default_text=base_default)
        for k in _simulation_keys()
        if k.name in SIMULATION_KEYS
    ]
    axis = Key("<axis>", "list", "An axis (see the axes below).", default_text="none")
    return Schema(
        "sweep",
        "Sweep files (`rotorsmc sweep FILE`): one base scenario run over a grid and/or random "
        "samples of parameters. docs/sweeps.md explains runs, ids, seeds and execution.",
        (
            Section(
                "",
                "The base scenario and the sweep's own settings.",
                _ordered(
                    SWEEP_KEYS,
                    [
                        Key(
                            "name",
                            "string",
                            "Label of the sweep.",
                            valid="non-empty",
                            default_text="the file name without .toml",
                        ),
                        Key(
                            "description",
                            "string",
                            "Free text, copied into summary.md.",
                            default="",
                        ),
                        Key(
                            "base",
                            "string",
                            "The base scenario: `paper` (the packaged one) or a scenario file, "
                            "relative to the sweep file.",
                            valid="'paper' or the path of a scenario TOML",
                            default=REQUIRED,
                        ),
                        Key(
                            "seed",
                            "integer",
                            "Root seed of every run's seeds and samples.",
                            "",
                            ">= 0",
                            default=0,
                        ),
                        Key(
                            "chunk_size",
                            "integer",
                            "Runs per batch call and per Parquet part.",
                            "runs",
                            ">= 1",
                            default=DEFAULT_CHUNK_SIZE,
                        ),
                        Key(
                            "simulation",
                            "table",
                            "Overrides of the base: `[simulation]`.",
                            default_text="none",
                        ),
                        Key("grid", "table", "Grid axes: `[grid]`.", default_text="none"),
                        Key("random", "table", "Random axes: `[random]`.", default_text="none"),
                        Key(
                            "summary",
                            "table",
                            "What summary.md reports: `[summary]`.",
                            default_text="the defaults of [summary]",
                        ),
                    ],
                ),
                'name = "scale"\ndescription = "PD and ISMC under 0-2x the disturbances"\n'
                'base = "paper"\nseed = 2024\nchunk_size = 16\n\n'
                '[grid]\ncontroller = ["pd", "ismc"]\ndisturbance_scale = [0.0, 1.0, 2.0]\n',
            ),
            Section(
                "simulation",
                "Overrides of the base scenario's `[simulation]` (`log_every` is the sweep's "
                "business: results hold metrics only).",
                _ordered(SIMULATION_KEYS, simulation),
                'base = "paper"\n\n[simulation]\nduration = 20.0\nstep = 0.002\n'
                'integrator = "rk4"\n',
            ),
            Section(
                "grid",
                "Every combination of the grid axes is run (file order; replicates innermost). "
                "A grid axis is a non-empty list of distinct values.",
                (
                    Key(
                        "replicate",
                        "integer",
                        "Disturbance realisations per grid point.",
                        "runs",
                        ">= 1",
                        default=1,
                    ),
                    dataclasses.replace(axis, doc="A grid axis: a list of its values."),
                ),
                'base = "paper"\n\n[grid]\ncontroller = ["pd", "rc-paper"]\n'
                "mass_error = [-0.1, 0.0, 0.1]\nreplicate = 4\n",
            ),
            Section(
                "random",
                "`samples` random points, each combined with the whole grid; each value is "
                "drawn uniformly from its axis's range. `samples = 0` switches the section "
                "off (its ranges are still checked).",
                (
                    Key("samples", "integer", "Number of random points.", "", ">= 0", default=0),
                    dataclasses.replace(
                        axis, doc="A random axis: its range [low, high], low < high."
                    ),
                ),
                'base = "paper"\n\n[random]\nsamples = 10\nmass_error = [-0.2, 0.2]\n'
                "initial_offset.z = [-0.1, 0.1]\n",
            ),
            Section(
                "summary",
                "What summary.md and the plots report.",
                (
                    Key(
                        "metrics",
                        "list of strings",
                        "Metrics summarised.",
                        valid="non-empty",
                        choices=METRIC_NAMES,
                        default=list(DEFAULT_SUMMARY_METRICS),
                    ),
                ),
                'base = "paper"\n\n[summary]\nmetrics = ["iae", "energy_inputs"]\n',
            ),
        ),
        _axes(sweep_module, scenario_module),
    )


# ----------------------------------------------------------------------------- the document


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if text else "–"


def _default(k: Key) -> str:
    if k.default_text:
        return k.default_text
    if k.required:
        return "required"
    return f"`{_toml(k.default)}`"


def _valid(k: Key) -> str:
    parts = []
    if k.choices:
        parts.append(
            "one of " + _codes(k.choices)
            if k.type != "list of strings"
            else "each one of " + _codes(k.choices)
        )
    if k.valid:
        parts.append(k.valid)
    return "; ".join(parts)


def _type(k: Key) -> str:
    return f"{k.type} `{k.shape}`" if k.shape else k.type


def _heading(s: Section) -> str:
    if s.variant:
        also = ", ".join(f'`"{a}"`' for a in s.aliases)
        return f'`{s.dispatch} = "{s.variant}"`' + (f" (also {also})" if also else "")
    return f"`{s.title}`" if s.path else s.title


def _section_md(s: Section, level: str) -> list[str]:
    out = [f"{level} {_heading(s)}", "", s.doc, ""]
    out += [
        "| key | type | unit | default | valid values | description |",
        "|---|---|---|---|---|---|",
    ]
    for k in s.keys:
        out.append(
            "| "
            + " | ".join(
                _cell(c) for c in (f"`{k.name}`", _type(k), k.unit, _default(k), _valid(k), k.doc)
            )
            + " |"
        )
    if s.example:
        out += ["", "```toml", s.example.rstrip("\n"), "```"]
    return [*out, ""]


def _schema_md(schema: Schema) -> list[str]:
    out = [schema.doc, ""]
    for s in schema.sections:
        out += _section_md(s, "####" if s.variant else "###")
    if schema.axes:
        out += [
            "### Axes",
            "",
            "Axis names in `[grid]` and `[random]` (TOML dotted keys: "
            "`initial_offset.z = [..]`, `pd.kp_z = [..]`). Two axes that set the same gain "
            "are an error.",
            "",
            "| axis | in [grid] | in [random] | meaning |",
            "|---|---|---|---|",
        ]
        for a in schema.axes:
            out.append(
                "| "
                + " | ".join(_cell(c) for c in (f"`{a.pattern}`", a.grid, a.random, a.doc))
                + " |"
            )
        out.append("")
    return out


def render(scenario_module, sweep_module) -> str:
    """``docs/scenarios.md``: the scenario and sweep file formats."""
    lines = [
        "# Scenario and sweep files",
        "",
        "<!-- Generated from src/rotorsmc/schema.py by `python -m rotorsmc.scenario_docs > "
        "docs/scenarios.md`; do not edit by hand (tests/test_scenario_docs.py fails when it "
        "is stale). -->",
        "",
        "Scenarios and sweeps are TOML files, validated on load. This page lists every "
        "section and key: its type, unit, default, valid values and an example. Keys not "
        "listed are errors.",
        "",
        "Bad input stops before anything runs with one line `field = value: reason` (exit "
        "code 2 from the command line). The field is the key's path as written in the file: "
        "`simulation.step`, `reference.position[2]`, `controller.gains.z`, "
        "`controller.subsystems.phi.K1`, `disturbances.terms[2].channel` (the third "
        "`[[disturbances.terms]]` table), `rotors.failure.time`, `grid.disturbance_scale[0]`. "
        "An unknown key lists the valid keys. One path is not a key: `vehicle.inertia`, the "
        "inertia tensor (Ixx .. Iyz) that is not positive definite. A sweep whose base "
        "scenario is invalid names the field in the base file.",
        "",
        "Types are TOML's: a number is an integer or a float (`1` or `1.0`), a list is an "
        "array (`[1.0, 2.0]`), a table is a `[section]` or an inline table (`{ z = 2.0 }`). "
        "Units are SI unless said; angles in files are radians except where a key ends in "
        "`_deg`.",
        "",
        "## Scenario files",
        "",
        *_schema_md(scenario_schema(scenario_module)),
        "## Sweep files",
        "",
        *_schema_md(sweep_schema(sweep_module, scenario_module)),
    ]
    while lines and lines[-1] == "":
        lines.pop()
    return "\n".join(lines) + "\n"
