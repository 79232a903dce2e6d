"""Reference trajectories: the paper's Table 2, the usual test references and a recorded one.

Every reference is a frozen dataclass with a ``kind`` code and a flat parameter array, and is
evaluated by one compiled kernel, :func:`reference_eval`, which returns position, velocity and
acceleration (eq 47-48 need ẍ_ref and ÿ_ref) and the yaw reference: analytically, or for
:class:`TabulatedReference` from the table's interpolant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from . import tabulated as _tab
from .compiled.layout import (
    CIRCLE,
    HOVER,
    LISSAJOUS,
    N_REF_OUT,
    N_REF_PARAMS,
    STEP,
    TAB_HEADER,
    TABLE2,
)
from .compiled.layout import REF_TABULATED as TABULATED
from .compiled.signals import (
    _eval_many,
)
from .errors import ConfigError
from .validation import number as _num


def _vec3(name: str, value: object) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise ConfigError(name, value, "must be a list of 3 numbers [x, y, z] in m")
    return tuple(_num(f"{name}[{i}]", v) for i, v in enumerate(value))  # type: ignore[return-value]


class Reference:
    """Interface of every reference: a kind code and its flat parameter array."""

    kind: int

    def to_array(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def evaluate(self, t: float | np.ndarray) -> np.ndarray:
        """Reference outputs at time(s) ``t`` in s, shape (..., 12) in the R_* layout."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((ts.size, N_REF_OUT))
        params = self.to_array()
        _eval_many(self.kind, params, ts, out)
        return out[0] if np.ndim(t) == 0 else out


@dataclass(frozen=True)
class Hover(Reference):
    """Hold a point: ``position`` in m, ``yaw`` in rad."""

    position: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw: float = 0.0
    kind = HOVER

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3("reference.position", self.position))
        object.__setattr__(self, "yaw", _num("reference.yaw", self.yaw))

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_REF_PARAMS)
        p[0:3] = self.position
        p[3] = self.yaw
        return p


@dataclass(frozen=True)
class Step(Reference):
    """Jump from ``start`` to ``end`` (m) at ``time`` (s); zero velocity and acceleration."""

    start: tuple[float, float, float] = (0.0, 0.0, 1.0)
    end: tuple[float, float, float] = (1.0, 1.0, 2.0)
    time: float = 1.0
    yaw: float = 0.0
    kind = STEP

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vec3("reference.start", self.start))
        object.__setattr__(self, "end", _vec3("reference.end", self.end))
        object.__setattr__(self, "time", _num("reference.time", self.time))
        object.__setattr__(self, "yaw", _num("reference.yaw", self.yaw))

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_REF_PARAMS)
        p[0:3], p[3:6], p[6], p[7] = self.start, self.end, self.time, self.yaw
        return p


@dataclass(frozen=True)
class Circle(Reference):
    """Horizontal circle of ``radius`` m about ``center`` at ``angular_rate`` rad/s.

    x = cx + r cos(Ωt + phase), y = cy + r sin(Ωt + phase), z = cz + climb_rate t.
    ``climb_rate`` (m/s) turns it into a helix (see :class:`Helix`).
    """

    center: tuple[float, float, float] = (0.0, 0.0, 1.0)
    radius: float = 1.0
    angular_rate: float = 0.5
    phase: float = 0.0
    climb_rate: float = 0.0
    yaw: float = 0.0
    kind = CIRCLE

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("reference.center", self.center))
        for f in ("radius", "angular_rate", "phase", "climb_rate", "yaw"):
            object.__setattr__(self, f, _num(f"reference.{f}", getattr(self, f)))
        if self.radius < 0:
            raise ConfigError("reference.radius", self.radius, "must be >= 0 m")

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_REF_PARAMS)
        p[0:3] = self.center
        p[3:8] = self.radius, self.angular_rate, self.phase, self.climb_rate, self.yaw
        return p


@dataclass(frozen=True)
class Helix(Circle):
    """A circle that climbs at ``climb_rate`` m/s (default 0.1)."""

    climb_rate: float = 0.1
    kind = CIRCLE


@dataclass(frozen=True)
class Lissajous(Reference):
    """x = cx + ax sin(Ωx t), y = cy + ay sin(Ωy t + phase), constant height."""

    center: tuple[float, float, float] = (0.0, 0.0, 1.0)
    amplitude_x: float = 1.0
    amplitude_y: float = 1.0
    rate_x: float = 0.3
    rate_y: float = 0.6
    phase: float = 0.0
    yaw: float = 0.0
    kind = LISSAJOUS

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("reference.center", self.center))
        for f in ("amplitude_x", "amplitude_y", "rate_x", "rate_y", "phase", "yaw"):
            object.__setattr__(self, f, _num(f"reference.{f}", getattr(self, f)))

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_REF_PARAMS)
        p[0:3] = self.center
        p[3:9] = (
            self.amplitude_x,
            self.amplitude_y,
            self.rate_x,
            self.rate_y,
            self.phase,
            self.yaw,
        )
        return p


@dataclass(frozen=True)
class PaperTrajectory(Reference):
    """The paper's Table 2 trajectory (docs/paper-notes.md, R1-R3).

    ``b1 = 3.5, b2 = 0.5, c1 = 2`` m, ``omega = 5`` (the table's ``w``, used as ``t/ω``, s);
    segment edges at ``k ω π`` s. Row 3's ``-a1`` is read ``-c1`` (it makes y continuous).
    x and y and their velocities are continuous at every edge; z as printed steps by 0.2 m at
    ``ωπ`` and ``5ωπ`` (the ``b1 + 0.3`` rows). ``z_transition`` > 0 (s) replaces each step by
    a quintic blend of that duration, starting at the edge, for a smoothed variant.
    ``hold_height`` is the table's ``b1 + 0.3`` = 3.8 m.
    """

    b1: float = 3.5
    b2: float = 0.5
    c1: float = 2.0
    omega: float = 5.0
    z_transition: float = 0.0
    kind = TABLE2

    def __post_init__(self) -> None:
        for f in ("b1", "b2", "c1", "omega", "z_transition"):
            object.__setattr__(self, f, _num(f"reference.{f}", getattr(self, f)))
        if self.omega <= 0:
            raise ConfigError("reference.omega", self.omega, "must be > 0 s")
        if self.z_transition < 0:
            raise ConfigError("reference.z_transition", self.z_transition, "must be >= 0 s")

    @property
    def segment_edges(self) -> np.ndarray:
        """Segment edges k ω π, s (k = 1..5)."""
        return np.arange(1, 6) * self.omega * np.pi

    def to_array(self) -> np.ndarray:
        p = np.zeros(N_REF_PARAMS)
        p[0:5] = self.b1, self.b2, self.c1, self.omega, self.z_transition
        p[5] = 1.0 / (self.omega * math.pi)
        return p


REFERENCE_COLUMNS = (
    "x", "vx", "ax", "y", "vy", "ay", "z", "vz", "az", "yaw", "yaw_rate", "yaw_acceleration",
)  # fmt: skip
"""The outputs a tabulated reference's ``columns`` may name, in the R_* order."""


@dataclass(frozen=True)
class TabulatedReference(Reference):
    """A recorded trajectory: the columns of a CSV or Parquet ``file`` against its
    ``time_column`` (in ``time_unit``: ``s`` by default, ``ms`` or ``us``; a Parquet duration
    or timestamp column in its own unit); the table's time ``t + time_offset`` (s) plays at
    simulation time t.

    ``columns`` maps outputs to file columns: ``x``, ``y``, ``z`` (m) are required; ``yaw``
    (rad, 0 when absent) and the derivatives ``vx, vy, vz`` (m/s), ``ax, ay, az`` (m/s²),
    ``yaw_rate`` (rad/s), ``yaw_acceleration`` (rad/s²) are optional. Every given column is
    interpolated (``linear`` or ``zoh``). A derivative that is not given is the derivative of
    the interpolant one level up: with ``linear``, the velocity is the slope of the position's
    segment (piecewise constant, the right-hand slope at a sample) and the acceleration the
    slope of a given velocity's segment, or 0 where the velocity is itself a slope (the
    piecewise-linear position has zero second derivative between samples); with ``zoh`` they
    are 0. So a table sampled from a line is tracked exactly; give the derivative columns for a
    smooth recorded trajectory. Outside the table's span the position and yaw hold their end
    values and every rate is 0. Data are read and checked when the reference is built.
    """

    file: str = ""
    columns: Mapping[str, str] | tuple[tuple[str, str], ...] = (("x", "x"), ("y", "y"), ("z", "z"))
    time_column: str = "t"
    interpolation: str = "linear"
    time_offset: float = 0.0
    time_unit: str = "s"
    kind = TABULATED
    times: np.ndarray = field(init=False, repr=False, compare=False)
    values: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for f in ("file", "time_column"):
            if not isinstance(getattr(self, f), str) or not getattr(self, f):
                raise ConfigError(f"reference.{f}", getattr(self, f), "must be a non-empty name")
        cols = self.columns
        if not isinstance(cols, Mapping):
            try:
                cols = dict(cols)  # (output, column) pairs, as this class stores them
            except (TypeError, ValueError):
                raise ConfigError(
                    "reference.columns", self.columns, "must be a table output = column name"
                ) from None
        for k, v in cols.items():
            if k not in REFERENCE_COLUMNS:
                raise ConfigError(
                    f"reference.columns.{k}", v, f"unknown output; valid: {list(REFERENCE_COLUMNS)}"
                )
            if not isinstance(v, str) or not v:
                raise ConfigError(f"reference.columns.{k}", v, "must be a column name")
        for k in ("x", "y", "z"):
            if k not in cols:
                raise ConfigError("reference.columns", dict(cols), f"must name the {k} column")
        # Hashable (a Scenario is) and canonical: (output, column) pairs in the R_* order.
        pairs = tuple((k, cols[k]) for k in REFERENCE_COLUMNS if k in cols)
        object.__setattr__(self, "columns", pairs)
        _tab.choice("reference.interpolation", self.interpolation, _tab.INTERPOLATIONS)
        object.__setattr__(self, "time_offset", _num("reference.time_offset", self.time_offset))
        samples = _tab.load_samples(
            self.file,
            self.time_column,
            dict(self.columns),
            prefix="reference.columns",
            time_offset=self.time_offset,
            time_unit=self.time_unit,
        )
        object.__setattr__(self, "times", samples.times)
        object.__setattr__(self, "values", samples.columns)

    def to_array(self) -> np.ndarray:
        """``[n, interpolation, slot of each R_* output (-1: not given), times, columns]``."""
        n = self.times.size
        header = np.full(TAB_HEADER, -1.0)
        header[0], header[1] = n, _tab.INTERPOLATIONS.index(self.interpolation)
        data = [self.times]
        for r, name in enumerate(REFERENCE_COLUMNS):
            if name in self.values:
                header[2 + r] = len(data) - 1
                data.append(self.values[name])
        return np.concatenate([header, *data])


# Every reference kind has an ``*_eval(kind, p, t, out, o)``: its value at time ``t`` (s) into
# ``out[o:o+12]`` (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈, ψ, ψ̇, ψ̈: R_* order, SI units; an offset rather
# than a slice, as array views cost reference counting in the hot loop), every entry written.
# ``kind`` is unused by the per-kind functions: they share :func:`reference_eval`'s signature,
# so a kernel binds one kind or the dispatcher by the same name. Table 2 and the tabulated
# reference also have ``*_eval_stages`` (all the stages of a step at once, sharing work).


REFERENCES = {
    "paper": PaperTrajectory,
    "table2": PaperTrajectory,
    "hover": Hover,
    "step": Step,
    "circle": Circle,
    "helix": Helix,
    "lissajous": Lissajous,
    "tabulated": TabulatedReference,
}
