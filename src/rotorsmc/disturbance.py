"""Disturbances: pure functions of time (and seed) that add to the dynamics or the controls.

A disturbance *term* acts on one channel of :data:`rotorsmc.conventions.CHANNELS`: one of the six
acceleration rows of eq 2 (ξx .. ξψ, in m/s^2 or rad/s^2) or one of the four control signals
(ū_z in m/s^2 before the feedback linearisation of eq 41, the torques in N m). Terms compose by
summation (:class:`Disturbances`). Each term compiles to rows of a float array read by the
kernel :func:`disturbance_eval`; random terms draw their values once, from an explicit seed,
into a table, so a run stays a pure function of time and seed. A tabulated term
(:class:`Tabulated`) puts its recorded samples into that table.

A term on an acceleration channel may be given as a force or a torque (``unit = "N"`` on
``accel_x/y/z``, ``"N m"`` on ``accel_phi/theta/psi``): :func:`unit_gains` converts it with the
true plant's mass and inverse inertia when the run is laid out (docs/tabulated-signals.md).

A user adds their own by composing the building blocks (cosine, sawtooth, held random values,
band-limited noise, constants, pulses such as a gust), or by subclassing :class:`Term` and
returning a table-driven ``RandomHold``-style row.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from . import dryden as _dryden
from . import tabulated as _tab
from .compiled.disturbances import (
    _eval_many,
)
from .compiled.layout import (
    BAND_LIMITED,
    CONSTANT,
    COSINE,
    D_CHANNEL,
    D_KIND,
    D_P0,
    D_P1,
    D_P2,
    D_P3,
    D_TABLE_LEN,
    D_TABLE_START,
    DRYDEN,
    N_TERM_COLS,
    PULSE,
    RANDOM_HOLD,
    SAWTOOTH,
)
from .compiled.layout import TERM_TABULATED as TABULATED
from .conventions import CHANNELS, N_CHANNELS
from .dryden import W20_KNOTS, DrydenTurbulence
from .errors import ConfigError
from .validation import check_allocation
from .validation import number as _num
from .validation import under as _under

if TYPE_CHECKING:
    from .vehicle import Vehicle


RANDOM_READINGS = ("zoh", "per_step", "band_limited")
"""Readings of the paper's "random function of amplitude 1.2 and frequency 2 Hz".

See docs/paper-notes.md, R6."""


NATIVE_UNITS = {
    "accel_x": "m/s^2",
    "accel_y": "m/s^2",
    "accel_z": "m/s^2",
    "accel_phi": "rad/s^2",
    "accel_theta": "rad/s^2",
    "accel_psi": "rad/s^2",
    "control_uz_bar": "m/s^2",
    "control_tau_phi": "N m",
    "control_tau_theta": "N m",
    "control_tau_psi": "N m",
}
"""The unit of each channel: what a term's values are in unless its ``unit`` says otherwise."""
FORCE_UNITS = {c: "N" for c in ("accel_x", "accel_y", "accel_z")} | {
    c: "N m" for c in ("accel_phi", "accel_theta", "accel_psi")
}
"""The other unit an acceleration channel accepts: a force (N) on the translational rows, a
body torque (N m) on the angular ones. The control channels' units are fixed."""


def _channel(value: object) -> str:
    if value not in CHANNELS:
        raise ConfigError("disturbance.channel", value, f"must be one of {list(CHANNELS)}")
    return str(value)


def _unit(channel: str, unit: object) -> str:
    """``unit`` checked against ``channel`` (None: the channel's own unit)."""
    if unit is None:
        return NATIVE_UNITS[channel]
    valid = [NATIVE_UNITS[channel]] + ([FORCE_UNITS[channel]] if channel in FORCE_UNITS else [])
    if unit not in valid:
        raise ConfigError("disturbance.unit", unit, f"on channel {channel} must be one of {valid}")
    return str(unit)


def unit_gains(channel: str, unit: str, plant: Vehicle | None) -> tuple[tuple[str, float], ...]:
    """(channel, gain) pairs that turn a value in ``unit`` on ``channel`` into the channels'
    own units: the value times each gain adds to that channel.

    A force F (N) on ``accel_x/y/z`` adds F/m to the acceleration (eq 2's ``m V̇ = R e3 u_z -
    m g e3 + F``, m the true plant's mass). A body torque (N m) on ``accel_phi/theta/psi`` adds
    where the control torques enter eq 2-3 of the paper plant: with a1 = Ixx Izz - Ixz²,
    τφ adds Izz/a1 to φ̈ and -Ixz/a1 to ψ̈, τθ adds 1/Iyy to θ̈, τψ adds Ixx/a1 to ψ̈ and
    -Ixz/a1 to φ̈ (the plant's inverse inertia; a zero coupling gives no row). The rigid-body
    plant (eq 1) maps a body torque to the Euler accelerations through W(η)⁻¹, which depends
    on the attitude: it is refused there (a body torque on that plant is a ``control_tau_*``
    term without rotors).
    """
    if unit == NATIVE_UNITS[channel]:
        return ((channel, 1.0),)
    if plant is None:
        raise ConfigError(
            "disturbance.unit", unit, "needs the plant vehicle to convert (lay the run out with it)"
        )
    if unit == "N":
        return ((channel, 1.0 / plant.mass),)
    if plant.model != "paper":
        raise ConfigError(
            "disturbance.unit",
            unit,
            f"a body torque on {channel} is exact only on the paper plant (vehicle.model = "
            f"{plant.model!r}); use the control_tau_* channels for a torque in N m",
        )
    ixx, iyy, izz, ixz = plant.Ixx, plant.Iyy, plant.Izz, plant.Ixz
    a1 = ixx * izz - ixz * ixz
    gains = {
        "accel_phi": (("accel_phi", izz / a1), ("accel_psi", -ixz / a1)),
        "accel_theta": (("accel_theta", 1.0 / iyy),),
        "accel_psi": (("accel_psi", ixx / a1), ("accel_phi", -ixz / a1)),
    }[channel]
    return tuple((c, g) for c, g in gains if g != 0.0)


class Term:
    """Interface of a disturbance term: one channel, a unit, a bound, and a compiled row."""

    slides: ClassVar[bool] = False
    """Its draws can be laid out as a window that slides as the run advances
    (:meth:`Disturbances.compile_windowed`): its ``compile`` and ``table_bytes`` then take
    ``window_steps``, and its :meth:`draws` gives the run's values in order."""
    own_rows: ClassVar[bool] = False
    """It lays out a row per channel itself (``compile`` returns rows (m, N_TERM_COLS), each
    reading its own block of the term's table, D_TABLE_START counted from the table's start)
    instead of one row that :meth:`Disturbances.compile` copies per channel of its unit."""

    channel: str
    unit: str | None = None

    def channel_gains(self, plant: Vehicle | None = None) -> tuple[tuple[str, float], ...]:
        """(channel, gain) pairs the term adds to: :func:`unit_gains` of its channel and
        unit (``plant``, the true vehicle, converts a force or torque)."""
        return unit_gains(self.channel, self.unit, plant)

    def _check_channel_and_unit(self) -> None:
        object.__setattr__(self, "channel", _channel(self.channel))
        object.__setattr__(self, "unit", _unit(self.channel, self.unit))

    @property
    def stochastic(self) -> bool:
        return False

    def bound(self) -> float:
        """Largest |value| the term can take (same unit as its channel)."""
        raise NotImplementedError  # pragma: no cover

    def rate_bound(self) -> float:
        """Largest |d value / dt| (inf for signals that jump)."""
        raise NotImplementedError  # pragma: no cover

    def compile(
        self, scale: float, duration: float, step: float, rng: np.random.Generator | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Row (N_TERM_COLS,) and table for the kernel; amplitudes multiplied by ``scale``."""
        raise NotImplementedError  # pragma: no cover

    def table_bytes(self, duration: float, step: float) -> tuple[float, str, str, str]:
        """(bytes its draws take at their peak while a run of ``duration`` s is laid out, the
        key that sets them, what they are, how to lower them): 0 for a term without draws."""
        return 0.0, "", "", ""

    def _row(self, kind: int, *params: float) -> np.ndarray:
        row = np.zeros(N_TERM_COLS)
        row[D_KIND] = kind
        row[D_CHANNEL] = CHANNELS.index(self.channel)
        for i, p in enumerate(params):
            row[D_P0 + i] = p
        return row


@dataclass(frozen=True)
class Cosine(Term):
    """``amplitude cos(angular_frequency t + phase) + offset``; angular_frequency in rad/s."""

    kind: ClassVar[int] = COSINE  # its compiled rows' D_KIND

    channel: str
    amplitude: float
    angular_frequency: float
    phase: float = 0.0
    offset: float = 0.0
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        for f in ("amplitude", "angular_frequency", "phase", "offset"):
            object.__setattr__(self, f, _num(f"disturbance.{f}", getattr(self, f)))

    def bound(self) -> float:
        return abs(self.amplitude) + abs(self.offset)

    def rate_bound(self) -> float:
        return abs(self.amplitude * self.angular_frequency)

    def compile(self, scale, duration, step, rng):
        row = self._row(
            COSINE, scale * self.amplitude, self.angular_frequency, self.phase, scale * self.offset
        )
        return row, np.zeros(0)


@dataclass(frozen=True)
class Sawtooth(Term):
    """Sawtooth of ``amplitude`` at ``frequency`` Hz.

    ``bipolar=True`` ramps from -amplitude to +amplitude each period (Simulink's Signal
    Generator sawtooth, the default reading of the paper's ū_z disturbance);
    ``bipolar=False`` ramps from 0 to amplitude.
    """

    kind: ClassVar[int] = SAWTOOTH  # its compiled rows' D_KIND

    channel: str
    amplitude: float
    frequency: float
    bipolar: bool = True
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        object.__setattr__(self, "amplitude", _num("disturbance.amplitude", self.amplitude))
        object.__setattr__(
            self, "frequency", _num("disturbance.frequency", self.frequency, positive=True)
        )
        if not isinstance(self.bipolar, bool):
            raise ConfigError("disturbance.bipolar", self.bipolar, "must be true or false")

    def bound(self) -> float:
        return abs(self.amplitude)

    def rate_bound(self) -> float:
        return math.inf

    def compile(self, scale, duration, step, rng):
        row = self._row(SAWTOOTH, scale * self.amplitude, self.frequency, float(self.bipolar))
        return row, np.zeros(0)


@dataclass(frozen=True)
class RandomHold(Term):
    """Uniform random values in [-amplitude, amplitude] held for 1/frequency s each.

    ``frequency`` in Hz; ``None`` means one new value every integration step (the "per-step
    noise" reading). Drawn once per run from the run's generator.
    """

    kind: ClassVar[int] = RANDOM_HOLD  # its compiled rows' D_KIND
    slides: ClassVar[bool] = True

    channel: str
    amplitude: float
    frequency: float | None = 2.0
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        object.__setattr__(self, "amplitude", _num("disturbance.amplitude", self.amplitude))
        if self.frequency is not None:
            object.__setattr__(
                self, "frequency", _num("disturbance.frequency", self.frequency, positive=True)
            )

    @property
    def stochastic(self) -> bool:
        return True

    def bound(self) -> float:
        return abs(self.amplitude)

    def rate_bound(self) -> float:
        return math.inf

    def hold_rate(self, step: float) -> float:
        """New values per second, Hz (one per integration step ``step`` s when ``frequency``
        is None)."""
        return 1.0 / step if self.frequency is None else self.frequency

    def held_values(self, duration: float, step: float) -> int:
        """How many values a run of ``duration`` s holds: one per hold interval, and two
        spare."""
        return int(math.ceil(duration * self.hold_rate(step))) + 2

    def window_values(self, window_steps: int, step: float) -> int:
        """Values a window of draws covering ``window_steps`` integration steps of ``step`` s
        holds (the stages of a step and the holds either side of the span included)."""
        return int(math.ceil((window_steps + 1) * step * self.hold_rate(step))) + 8

    def draw(self, rng: np.random.Generator, duration: float, step: float) -> np.ndarray:
        """The held values in [-1, 1] (scaled by the amplitude when used), one per hold
        interval of a run of ``duration`` s, and two spare."""
        return rng.uniform(-1.0, 1.0, self.held_values(duration, step))

    def table_bytes(
        self, duration: float, step: float, window_steps: int | None = None
    ) -> tuple[float, str, str, str]:
        n = float(self.held_values(duration, step))
        if window_steps is not None:
            n = min(n, float(self.window_values(window_steps, step)))
        what = f"{n:.3g} held random values of a {duration:g} s run"
        return 8.0 * n, "frequency", what, "lower the frequency or shorten the run"

    def draws(self, rng: np.random.Generator, step: float) -> Callable[[int], np.ndarray]:
        """The run's held values in order: ``count -> (1, count)`` values in [-1, 1]."""
        return lambda count: rng.uniform(-1.0, 1.0, count)[None, :]

    def compile(
        self,
        scale,
        duration,
        step,
        rng,
        window_steps: int | None = None,
        draws: Callable[[int], np.ndarray] | None = None,
    ):
        """Row and table; with ``window_steps``, a run advanced that many steps at a time
        whose draws outnumber a window gets only the window's first values
        (:class:`DrawWindows` slides it, drawing the rest in order from ``draws``, default
        :meth:`draws` of ``rng``, as the run advances)."""
        total = self.held_values(duration, step)
        size = total if window_steps is None else min(total, self.window_values(window_steps, step))
        table = (draws or self.draws(rng, step))(size)[0]
        # D_P2: the hold index of the table's first value; D_P3: the run's count of values
        row = self._row(RANDOM_HOLD, scale * self.amplitude, self.hold_rate(step), 0.0, total)
        return row, table


@dataclass(frozen=True)
class BandLimitedNoise(Term):
    """A random sum of ``components`` cosines with frequencies uniform in (0, cutoff] Hz.

    Weights are 1/components, so |value| <= amplitude; random phases.
    """

    kind: ClassVar[int] = BAND_LIMITED  # its compiled rows' D_KIND

    channel: str
    amplitude: float
    cutoff: float = 2.0
    components: int = 32
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        object.__setattr__(self, "amplitude", _num("disturbance.amplitude", self.amplitude))
        object.__setattr__(self, "cutoff", _num("disturbance.cutoff", self.cutoff, positive=True))
        if not isinstance(self.components, int) or self.components < 1:
            raise ConfigError("disturbance.components", self.components, "must be an int >= 1")

    @property
    def stochastic(self) -> bool:
        return True

    def bound(self) -> float:
        return abs(self.amplitude)

    def rate_bound(self) -> float:
        return abs(self.amplitude) * 2.0 * math.pi * self.cutoff

    def draw(
        self, rng: np.random.Generator, duration: float, step: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(angular frequencies in rad/s, phases in rad) of the components."""
        freqs = rng.uniform(0.0, self.cutoff, self.components)
        phases = rng.uniform(0.0, 2.0 * math.pi, self.components)
        return 2.0 * math.pi * freqs, phases

    def table_bytes(self, duration: float, step: float) -> tuple[float, str, str, str]:
        # frequencies, phases, angular frequencies and their stacked copy: 4 arrays at once
        n = float(self.components)
        what = f"{n:.3g} random frequencies and phases"
        return 4 * 8.0 * n, "components", what, "use fewer components"

    def compile(self, scale, duration, step, rng):
        angular_frequencies, phases = self.draw(rng, duration, step)
        table = np.column_stack([angular_frequencies, phases]).ravel()
        return self._row(BAND_LIMITED, scale * self.amplitude / self.components), table


@dataclass(frozen=True)
class Constant(Term):
    """A constant ``value`` (a constant force per unit mass, or a constant torque)."""

    kind: ClassVar[int] = CONSTANT  # its compiled rows' D_KIND

    channel: str
    value: float
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        object.__setattr__(self, "value", _num("disturbance.value", self.value))

    def bound(self) -> float:
        return abs(self.value)

    def rate_bound(self) -> float:
        return 0.0

    def compile(self, scale, duration, step, rng):
        return self._row(CONSTANT, scale * self.value), np.zeros(0)


@dataclass(frozen=True)
class Pulse(Term):
    """``value`` between ``start`` and ``stop`` s, else 0 (a gust)."""

    kind: ClassVar[int] = PULSE  # its compiled rows' D_KIND

    channel: str
    value: float
    start: float
    stop: float
    unit: str | None = None

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        for f in ("value", "start", "stop"):
            object.__setattr__(self, f, _num(f"disturbance.{f}", getattr(self, f)))
        if self.stop < self.start:
            raise ConfigError("disturbance.stop", self.stop, "must be >= start")

    def bound(self) -> float:
        return abs(self.value)

    def rate_bound(self) -> float:
        return math.inf

    def compile(self, scale, duration, step, rng):
        return self._row(PULSE, scale * self.value, self.start, self.stop), np.zeros(0)


@dataclass(frozen=True)
class Tabulated(Term):
    """A recorded signal: column ``column`` of the CSV or Parquet ``file`` against its
    ``time_column`` (in ``time_unit``: ``s`` by default, ``ms`` or ``us``; a Parquet duration
    or timestamp column in its own unit), times ``scale``, in ``unit`` (default the channel's).

    The table is read and checked when the term is built (:mod:`rotorsmc.tabulated`): a file
    that is missing, a column that is not in it, fewer than 2 rows, times that are not finite
    or not strictly increasing, or a NaN value is a ConfigError naming the field. Between
    samples the value is ``linear``-interpolated or held (``zoh``); the table's time
    ``t + time_offset`` plays at simulation time t. Outside the table's span ``outside``
    gives the end value (``hold``), 0 (``zero``), or refuses a run that reaches past it
    (``error``, checked when the run is laid out). The samples are :attr:`times` (s, already
    shifted by ``time_offset``) and :attr:`values` (unscaled, in ``unit``).
    """

    kind: ClassVar[int] = TABULATED  # its compiled rows' D_KIND

    channel: str
    file: str
    column: str
    time_column: str = "t"
    interpolation: str = "linear"
    scale: float = 1.0
    time_offset: float = 0.0
    outside: str = "hold"
    unit: str | None = None
    time_unit: str = "s"
    times: np.ndarray = field(init=False, repr=False, compare=False)
    values: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._check_channel_and_unit()
        for f in ("file", "column", "time_column"):
            if not isinstance(getattr(self, f), str) or not getattr(self, f):
                raise ConfigError(
                    f"disturbance.{f}", getattr(self, f), "must be a non-empty string"
                )
        _tab.choice("disturbance.interpolation", self.interpolation, _tab.INTERPOLATIONS)
        _tab.choice("disturbance.outside", self.outside, _tab.OUTSIDE_MODES)
        object.__setattr__(self, "scale", _num("disturbance.scale", self.scale))
        object.__setattr__(self, "time_offset", _num("disturbance.time_offset", self.time_offset))
        samples = _tab.load_samples(
            self.file,
            self.time_column,
            {"column": self.column},
            prefix="disturbance",
            time_offset=self.time_offset,
            time_unit=self.time_unit,
        )
        object.__setattr__(self, "times", samples.times)
        object.__setattr__(self, "values", samples.columns["column"])

    def bound(self) -> float:
        return abs(self.scale) * float(np.max(np.abs(self.values)))

    def rate_bound(self) -> float:
        if self.interpolation == "zoh" or (self.outside == "zero" and self.values[[0, -1]].any()):
            return math.inf
        return abs(self.scale) * float(np.max(np.abs(np.diff(self.values) / np.diff(self.times))))

    def check_span(self, duration: float) -> None:
        """With ``outside = "error"``, refuse a run of ``duration`` s the table does not span."""
        if self.outside == "error" and (self.times[0] > 0.0 or self.times[-1] < duration):
            raise ConfigError(
                "disturbance.outside",
                self.outside,
                f"the table spans {float(self.times[0])!r} .. {float(self.times[-1])!r} s of "
                f"simulation time (after time_offset), the run 0 .. {duration!r} s",
            )

    def compile(self, scale, duration, step, rng):
        self.check_span(duration)
        row = self._row(
            TABULATED,
            scale * self.scale,
            _tab.INTERPOLATIONS.index(self.interpolation),
            _tab.OUTSIDE_MODES.index(self.outside),
            self.times.size,
        )
        return row, np.concatenate([self.times, self.values])


DRYDEN_CHANNELS = ("accel_x", "accel_y", "accel_z")
"""The channels of a Dryden term's gusts u, v, w (world x, y, z; docs/dryden.md)."""


@dataclass(frozen=True)
class Dryden(Term):
    """Dryden turbulence (MIL-F-8785C 3.7.2): the accelerations ``drag (mean_wind + gust(t))``
    (m/s²) on ``accel_x``, ``accel_y``, ``accel_z`` (docs/dryden.md).

    ``drag`` (1/s, >= 0): the linear drag coefficient per unit mass, so a wind velocity w
    (m/s) relative to a vehicle at rest gives the acceleration ``drag w``; the drag of the
    vehicle's own velocity is a plant property the paper does not model, and is left out, so
    the term stays a pure function of time. ``level`` (``light``, ``moderate``, ``severe``:
    W20 = 15, 30, 45 kt) and ``altitude`` (m) give the low-altitude intensities σ and scale
    lengths L (:func:`rotorsmc.dryden.low_altitude`); ``speed`` V (m/s, > 0) is the speed at
    which the frozen turbulence field is carried past the vehicle, by default the mean wind's
    magnitude; ``mean_wind`` (m/s, world frame) the steady wind. The gusts u, v, w act along
    world x, y, z (for a hovering vehicle its body axes are the world's up to its small tilt
    and its yaw).

    The gusts are the forming filters' outputs sampled exactly at the integration step h
    (:class:`rotorsmc.dryden.DrydenSampler`, drawn once per run from the run's seed) and read
    linearly between samples at the stage times; a long run lays them out window by window
    (:meth:`Disturbances.compile_windowed`), the same values bit for bit.
    """

    kind: ClassVar[int] = DRYDEN  # its compiled rows' D_KIND
    slides: ClassVar[bool] = True
    own_rows: ClassVar[bool] = True
    channels: ClassVar[tuple[str, ...]] = DRYDEN_CHANNELS

    drag: float
    level: str = "light"
    altitude: float = 10.0
    speed: float | None = None
    mean_wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    model: DrydenTurbulence = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "drag", _num("disturbance.drag", self.drag, nonneg=True))
        if self.level not in W20_KNOTS:
            raise ConfigError("disturbance.level", self.level, f"must be one of {list(W20_KNOTS)}")
        object.__setattr__(
            self, "altitude", _num("disturbance.altitude", self.altitude, positive=True)
        )
        wind = self.mean_wind
        if not isinstance(wind, (list, tuple, np.ndarray)) or len(wind) != 3:
            raise ConfigError("disturbance.mean_wind", wind, "must be 3 numbers (x, y, z) in m/s")
        wind = tuple(_num("disturbance.mean_wind", v) for v in wind)
        object.__setattr__(self, "mean_wind", wind)
        if self.speed is None:
            v = math.sqrt(sum(w * w for w in wind))
            if v <= 0.0:
                raise ConfigError(
                    "disturbance.speed",
                    None,
                    "is needed when mean_wind is 0: the speed (m/s) at which the turbulence "
                    "is carried past the vehicle",
                )
        else:
            v = _num("disturbance.speed", self.speed, positive=True)
        object.__setattr__(self, "speed", self.speed if self.speed is None else v)
        sigma, length = _dryden.low_altitude(self.altitude, self.level)
        object.__setattr__(self, "model", DrydenTurbulence(sigma, length, v))

    @property
    def channel(self) -> str:
        """Where it adds, for messages: the three channels of :attr:`channels`."""
        return "accel_x/y/z"

    @property
    def stochastic(self) -> bool:
        return True

    def channel_gains(self, plant: Vehicle | None = None) -> tuple[tuple[str, float], ...]:
        return tuple((c, 1.0) for c in self.channels)

    def bound(self) -> float:
        return math.inf  # Gaussian gusts have no bound

    def rate_bound(self) -> float:
        return math.inf

    def samples(self, duration: float, step: float) -> int:
        """Gust samples per axis of a run of ``duration`` s at ``step`` s: one per step, the
        end's and two spare."""
        return int(math.ceil(duration / step)) + 2

    def window_samples(self, window_steps: int, step: float) -> int:
        """Samples per axis a window covering ``window_steps`` steps holds (the stages of a
        step and the samples either side of the span included)."""
        return int(window_steps) + 9

    def draws(self, rng: np.random.Generator, step: float) -> Callable[[int], np.ndarray]:
        """The run's wind velocities ``mean_wind + gust`` (m/s) at t = 0, step, ... in order:
        ``count -> (3, count)``, one row per axis."""
        sampler = self.model.sampler(step, rng)
        mean = np.array(self.mean_wind)
        return lambda count: sampler.draw_axes(count, mean)

    def table_bytes(
        self, duration: float, step: float, window_steps: int | None = None
    ) -> tuple[float, str, str, str]:
        n = float(self.samples(duration, step))
        if window_steps is not None:
            n = min(n, float(self.window_samples(window_steps, step)))
        what = f"{3 * n:.3g} Dryden gust samples of a {duration:g} s run"
        # while drawn: 5 normals and the 3 axes' values per step (named by its level: no key
        # of the term sets the count, one sample per step does)
        hint = "the samples are one per step: lengthen the step or shorten the run"
        return 8 * 8.0 * n, "level", what, hint

    def compile(
        self,
        scale,
        duration,
        step,
        rng,
        window_steps: int | None = None,
        draws: Callable[[int], np.ndarray] | None = None,
    ):
        """Rows (3, N_TERM_COLS), one per axis, and the table of the three axes' blocks of
        wind velocities (m/s); with ``window_steps``, the first window's only (see
        :meth:`RandomHold.compile`). D_P0: scale x drag; D_P1: samples per second (1/step);
        D_P2: the sample index of the blocks' first value; D_P3: the run's samples."""
        total = self.samples(duration, step)
        size = (
            total if window_steps is None else min(total, self.window_samples(window_steps, step))
        )
        table = (draws or self.draws(rng, step))(size).ravel()  # the axes' blocks in a row
        rows = np.zeros((3, N_TERM_COLS))
        for i, channel in enumerate(self.channels):
            rows[i, D_KIND] = DRYDEN
            rows[i, D_CHANNEL] = CHANNELS.index(channel)
            rows[i, D_P0] = scale * self.drag
            rows[i, D_P1] = 1.0 / step
            rows[i, D_P3] = total
            rows[i, D_TABLE_START] = i * size
            rows[i, D_TABLE_LEN] = size
        return rows, table


TERM_TYPES = {
    "cosine": Cosine,
    "sawtooth": Sawtooth,
    "random_hold": RandomHold,
    "band_limited": BandLimitedNoise,
    "constant": Constant,
    "pulse": Pulse,
    "tabulated": Tabulated,
    "dryden": Dryden,
}


def _child_seed(parent: np.random.SeedSequence, i: int) -> np.random.SeedSequence:
    """Child ``i`` of ``parent``, as the first ``parent.spawn`` would make it.

    Built directly: it does not advance the parent's spawn counter (compiling the same seed
    twice gives the same tables) and skips the children of deterministic terms (``spawn``
    of ten children was a third of laying out a paper run).
    """
    return np.random.SeedSequence(
        parent.entropy, spawn_key=(*parent.spawn_key, i), pool_size=parent.pool_size
    )


@dataclass
class HoldWindow:
    """One sliding term's draws as a window of its run's values (see :class:`DrawWindows`):
    a random hold's held values, or a Dryden term's gust samples.

    ``rows``: its rows in the sorted rows (one per channel it reaches); ``start``, ``size``:
    the window's place in the table and its length per block; ``blocks``: its blocks of
    ``size`` values side by side (1; a Dryden term's 3, one per axis); ``total``: the values
    per block a whole-run table would hold; ``rate``: values per second (Hz); ``draw``: the
    term's :meth:`~RandomHold.draws` (``count -> (blocks, count)``), positioned after the
    ``drawn`` values drawn so far; ``base``: the index of the window's first value."""

    rows: tuple[int, ...]
    start: int
    size: int
    total: int
    rate: float
    draw: Callable[[int], np.ndarray] = field(repr=False)
    blocks: int = 1
    base: int = 0
    drawn: int = -1

    def __post_init__(self) -> None:
        if self.drawn < 0:
            self.drawn = self.size  # compile drew the window's first values

    def cover(self, rows: np.ndarray, table: np.ndarray, t_first: float, t_last: float) -> None:
        """Slide the window forward to hold the values from ``t_first`` to ``t_last`` (s)."""
        lo = max(0, int(math.floor(t_first * self.rate + 1e-9)) - 2)
        hi = min(self.total, int(math.floor(t_last * self.rate + 1e-9)) + 3)
        if self.base <= lo and hi <= self.drawn:
            return
        if lo < self.base or hi - lo > self.size:
            raise ValueError(  # a caller's bug, never the user's: the run goes forward
                f"a window of {self.size} held values cannot cover indices {lo}..{hi} "
                f"from {self.base}"
            )
        window = table[self.start : self.start + self.blocks * self.size]
        window = window.reshape(self.blocks, self.size)
        kept = max(0, self.drawn - lo)
        window[:, :kept] = window[:, self.drawn - kept - self.base : self.drawn - self.base]
        while self.drawn < lo:  # values skipped over are drawn and dropped, in order
            self.drawn += self.draw(min(self.size, lo - self.drawn)).shape[1]
        end = min(self.total, lo + self.size)
        window[:, kept : end - lo] = self.draw(end - lo - kept)
        self.base, self.drawn = lo, end
        rows[list(self.rows), D_P2] = lo


@dataclass
class DrawWindows:
    """The sliding windows of a run's random holds (:meth:`Disturbances.compile_windowed`):
    before each span of steps its runner calls :meth:`cover`, which draws what the span
    reads into the rows' and table's arrays in place."""

    rows: np.ndarray = field(repr=False)
    table: np.ndarray = field(repr=False)
    windows: tuple[HoldWindow, ...]

    def cover(self, t_first: float, t_last: float) -> None:
        """Make every window hold its values from ``t_first`` to ``t_last`` (s)."""
        for w in self.windows:
            w.cover(self.rows, self.table, t_first, t_last)


@dataclass(frozen=True)
class Disturbances:
    """A sum of terms, scaled by ``scale`` (1 = as specified).

    ``seed`` seeds every stochastic term: term ``i`` draws from child ``i`` of
    ``SeedSequence(seed)`` (the i-th child ``spawn`` would give). ``preset_terms``: how many
    leading terms a preset made (a file's ``terms[j]`` is term ``preset_terms + j``), for
    messages that name a term as written in the file.
    """

    terms: tuple[Term, ...] = ()
    scale: float = 1.0
    seed: int = 0
    label: str = "custom"
    preset_terms: int = field(default=0, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "terms", tuple(self.terms))
        for i, t in enumerate(self.terms):
            if not isinstance(t, Term):
                raise ConfigError(f"disturbances.terms[{i}]", t, "must be a disturbance Term")
        object.__setattr__(self, "scale", _num("disturbances.scale", self.scale, nonneg=True))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ConfigError("disturbances.seed", self.seed, "must be an integer")
        if self.seed < 0:
            raise ConfigError("disturbances.seed", self.seed, "must be >= 0")

    def compile(
        self,
        duration: float,
        step: float,
        seed: int | np.random.SeedSequence | None = None,
        *,
        plant: Vehicle | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rows (n_rows, N_TERM_COLS) and one flat table for :func:`disturbance_eval`.

        ``seed`` overrides ``self.seed`` (a batch passes a spawned SeedSequence). ``plant``,
        the true vehicle, converts the terms given as a force or torque (:func:`unit_gains`);
        such a term becomes one row per channel it reaches, all reading one copy of its
        draws. Without such terms the rows are one per term, as they always were.
        """
        rows, table, _ = self.compile_windowed(duration, step, seed, plant=plant)
        return rows, table

    def compile_windowed(
        self,
        duration: float,
        step: float,
        seed: int | np.random.SeedSequence | None = None,
        *,
        plant: Vehicle | None = None,
        window_steps: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray, DrawWindows | None]:
        """:meth:`compile` for a run advanced ``window_steps`` steps at a time: a random hold
        whose draws outnumber such a span gets a window of them in the table, and the
        returned :class:`DrawWindows` (None if no term needs one) slides it as the run
        advances, so memory stays bounded for any duration; the values are the same, bit for
        bit (one generator per term, drawn in order)."""
        self.check_allocation(duration, step, window_steps)
        ss = self.seed_sequence(seed)
        rows_list, tables, windows = [], [], []
        start = 0
        for i, term in enumerate(self.terms):
            with _under(f"disturbances.terms[{i}]", "disturbance"):
                first_start = start
                first_row = len(rows_list)
                windowed = term.slides and window_steps is not None
                if term.own_rows:  # its rows, each on its own block of its table
                    rng = self.term_rng(ss, i)
                    extra = {}
                    if windowed:
                        extra = {"window_steps": window_steps, "draws": term.draws(rng, step)}
                    rows_t, table = term.compile(self.scale, duration, step, rng, **extra)
                    rows_t[:, D_TABLE_START] += first_start
                    start += table.size
                    tables.append(table)
                    rows_list.extend(rows_t)
                    row = rows_t[0]
                    if windowed and row[D_TABLE_LEN] < row[D_P3]:  # fewer than the run's
                        n_rows = len(rows_t)  # one block per row
                        windows.append(
                            (first_row, n_rows, n_rows, first_start, extra["draws"], row)
                        )
                    continue
                gains = term.channel_gains(plant)
                for n, (channel, gain) in enumerate(gains):
                    # A fresh generator from the same child seed: the same draws for each row.
                    rng = self.term_rng(ss, i)
                    extra = {}
                    if windowed:
                        extra = {"window_steps": window_steps, "draws": term.draws(rng, step)}
                    row, table = term.compile(self.scale * gain, duration, step, rng, **extra)
                    row[D_CHANNEL] = CHANNELS.index(channel)
                    row[D_TABLE_START] = first_start
                    row[D_TABLE_LEN] = table.size
                    if n == 0:
                        start += table.size
                        tables.append(table)
                        if windowed and table.size < row[D_P3]:  # fewer than the run's
                            draws = extra["draws"]  # one block read by every row
                            windows.append((first_row, len(gains), 1, first_start, draws, row))
                    rows_list.append(row)
        rows = np.zeros((max(len(rows_list), 1), N_TERM_COLS))
        for k, row in enumerate(rows_list):
            rows[k] = row
        table = np.concatenate(tables) if tables else np.zeros(0)
        # Adjacent equal cosines share one evaluation in the kernel (stable sort: the order,
        # and so the floating-point sum, is a function of the terms alone).
        order = np.lexsort((rows[:, D_P2], rows[:, D_P1], rows[:, D_KIND]))
        rows = np.ascontiguousarray(rows[order])
        table = table if table.size else np.zeros(1)
        if not windows:
            return rows, table, None
        where = np.argsort(order)  # a row's place after the sort
        slides = [
            HoldWindow(
                rows=tuple(int(where[r]) for r in range(first, first + count)),
                start=start,
                size=int(row[D_TABLE_LEN]),
                total=int(row[D_P3]),
                rate=float(row[D_P1]),
                draw=draw,
                blocks=blocks,
            )
            for first, count, blocks, start, draw, row in windows
        ]
        return rows, table, DrawWindows(rows, table, tuple(slides))

    def check_allocation(
        self, duration: float, step: float, window_steps: int | None = None
    ) -> None:
        """Refuse up front draws that would not fit in memory (one line with the estimate,
        naming the key of the term that takes the most): the terms' tables, and their
        concatenation, are held at once (a random hold's window of them only, for a run
        advanced ``window_steps`` steps at a time, :meth:`compile_windowed`)."""
        sizes = [
            t.table_bytes(duration, step, window_steps)
            if t.slides
            else t.table_bytes(duration, step)
            for t in self.terms
        ]
        total = 2.0 * sum(s[0] for s in sizes)
        if not sizes or total <= 0:
            return
        i = max(range(len(sizes)), key=lambda k: sizes[k][0])
        _, key, what, hint = sizes[i]
        j = i - self.preset_terms
        where = f"disturbances.terms[{j}]" if j >= 0 else f"disturbances.{self.label} term {i}"
        check_allocation(f"{where}.{key}", getattr(self.terms[i], key), total, what, hint)

    def seed_sequence(self, seed: int | np.random.SeedSequence | None = None):
        """The run's SeedSequence: ``seed`` if it is one, else ``SeedSequence(seed)`` with
        ``self.seed`` for None."""
        if isinstance(seed, np.random.SeedSequence):
            return seed
        return np.random.SeedSequence(self.seed if seed is None else int(seed))

    def term_rng(self, seed: np.random.SeedSequence, i: int) -> np.random.Generator | None:
        """The generator term ``i`` draws from (None for a deterministic term)."""
        if not self.terms[i].stochastic:
            return None
        return np.random.default_rng(_child_seed(seed, i))

    def channel_bounds(self, plant: Vehicle | None = None) -> dict[str, tuple[float, float]]:
        """(bound, rate bound) of the summed disturbance per channel, scaled, in the channels'
        units (``plant`` converts the terms given as a force or torque)."""
        out = {c: (0.0, 0.0) for c in CHANNELS}
        for i, t in enumerate(self.terms):
            with _under(f"disturbances.terms[{i}]", "disturbance"):
                gains = t.channel_gains(plant)
            for channel, gain in gains:
                b, r = out[channel]
                k = self.scale * abs(gain)
                out[channel] = (b + k * t.bound(), r + k * t.rate_bound())
        return out

    def evaluate(
        self,
        t: np.ndarray,
        step: float = 1e-3,
        seed: int | None = None,
        *,
        plant: Vehicle | None = None,
    ) -> np.ndarray:
        """Values (len(t), N_CHANNELS) at times ``t`` in s (for plots and tests)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        rows, table = self.compile(float(t.max()) + step, step, seed, plant=plant)
        out = np.zeros((t.size, N_CHANNELS))
        _eval_many(rows, table, t, out)
        return out


def paper_disturbances(
    reading: str = "zoh", *, bipolar_sawtooth: bool = True, scale: float = 1.0, seed: int = 0
) -> Disturbances:
    """The paper's disturbances (eq 49 and the text after it; docs/paper-notes.md, R4-R6).

    Eq 49 on the accelerations: ξx = ξy = 0.1 cos(0.1 t), ξz = 0.1 cos(3.3 t),
    ξφ = ξθ = 0.05 cos(12.54 t), ξψ = 0.1 cos(0.1 t). On the controls: a sawtooth of
    amplitude 1.2 at 1.5 Hz on ū_z, and on each torque a "random function of amplitude 1.2
    and frequency 2 Hz", read as ``reading``: ``"zoh"`` (uniform in [-1.2, 1.2], held 0.5 s,
    the default), ``"per_step"`` (a new value every integration step) or ``"band_limited"``
    (a random sum of cosines up to 2 Hz).
    """
    if reading not in RANDOM_READINGS:
        raise ConfigError(
            "disturbances.random_reading", reading, f"must be one of {list(RANDOM_READINGS)}"
        )
    terms: list[Term] = [
        *eq49_cosines(),
        Sawtooth("control_uz_bar", 1.2, 1.5, bipolar=bipolar_sawtooth),
        *random_torques(reading, 2.0),
    ]
    return Disturbances(
        tuple(terms), scale=scale, seed=seed, label=f"paper-{reading}", preset_terms=len(terms)
    )


def eq49_cosines() -> list[Term]:
    """Eq 49's cosines on the accelerations (m/s², rad/s²; rad/s), in the paper's order."""
    return [
        Cosine("accel_x", 0.1, 0.1),
        Cosine("accel_y", 0.1, 0.1),
        Cosine("accel_z", 0.1, 3.3),
        Cosine("accel_phi", 0.05, 12.54),
        Cosine("accel_theta", 0.05, 12.54),
        Cosine("accel_psi", 0.1, 0.1),
    ]


def random_torques(reading: str, rate_hz: float) -> list[Term]:
    """The paper's random function of amplitude 1.2 on each torque, read as ``reading``
    (:data:`RANDOM_READINGS`) at ``rate_hz`` Hz (the paper's 2; unused by ``per_step``)."""
    terms: list[Term] = []
    for ch in ("control_tau_phi", "control_tau_theta", "control_tau_psi"):
        if reading == "zoh":
            terms.append(RandomHold(ch, 1.2, rate_hz))
        elif reading == "per_step":
            terms.append(RandomHold(ch, 1.2, None))
        else:
            terms.append(BandLimitedNoise(ch, 1.2, rate_hz))
    return terms
