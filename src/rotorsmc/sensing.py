"""What the controllers see: the measurement model and the estimator (docs/sensing.md).

Every controller in the paper reads the true state, continuously; that is ``Sensing()``, the
``ideal`` preset, and it stays today's behaviour bit for bit. Any other sensing makes the
measurements discrete. For each measured plant state ``x_c`` (the twelve of
:data:`rotorsmc.conventions.STATE_NAMES`, grouped in four :class:`Sensor` s: position,
velocity, Euler angles, Euler-angle rates) the sensor takes sample ``j`` at the first
integration step ``k`` with ``k h ≥ j / rate`` (every step when ``rate`` is 0):

    b_0 = bias,   b_j = b_{j-1} + σ_w √(1/rate) w_j          (bias random walk)
    y_j = Q(x_c(t_k) + b_j + σ n_j),   Q(v) = q ⌊v / q + 1/2⌋  (quantisation, q > 0)

with ``n_j``, ``w_j`` independent standard normal draws of the channel's own generator
(children of ``SeedSequence(seed)``: a stream of its own, independent of the disturbances').
The sample is held (zero-order hold) until the next; the controllers get it ``d =
⌈latency / h⌉`` steps later (the latest sample taken at or before ``t - latency``; before the
first one arrives they read the first). The estimator stage then gives what the controllers
read: ``none`` (the measurements as they are) or a first-order low-pass per channel,
``x̂_k = x̂_{k-1} + α (ỹ_k - x̂_{k-1})`` with ``α = 1 - exp(-h / τ)`` (exact for a held input)
and ``x̂_0 = ỹ_0``. The controllers, the outer loop (eq 41, 47-48) read ``x̂``; the metrics,
the divergence test and the figures read the true state; both are logged (``<state>_measured``,
``<state>_estimated``).

Presets (:data:`SENSING_PRESETS`) carry the source of every number (:attr:`Sensor.source`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .compiled.layout import (
    N_SC,
    N_SENSING_PARAMS,
    SAMPLE_TOLERANCE,
    SC_ALPHA,
    SC_BIAS,
    SC_DELAY,
    SC_NOISE,
    SC_NOISE_AT,
    SC_PERIOD,
    SC_QUANT,
    SC_RATE,
    SC_WALK,
    SC_WALK_AT,
    SE_CHANNELS,
    SE_ENABLED,
    SE_ESTIMATOR_PARAMS,
    SE_ESTIMATOR_STATES,
    SE_RING,
)
from .compiled.normals import NormalStream
from .conventions import SENSED_SIGNAL_NAMES, STATE_NAMES, STATE_UNITS, S
from .errors import ConfigError
from .validation import number

SENSOR_GROUPS = ("position", "velocity", "attitude", "rate")
"""The measured quantities, each a :class:`Sensor` of three axes."""

GROUP_STATES = {
    "position": (S.X, S.Y, S.Z),
    "velocity": (S.VX, S.VY, S.VZ),
    "attitude": (S.PHI, S.THETA, S.PSI),
    "rate": (S.P, S.Q, S.R),
}
"""The plant states (conventions.S) each sensor measures, axis by axis."""

GROUP_UNITS = {"position": "m", "velocity": "m/s", "attitude": "rad", "rate": "rad/s"}

ESTIMATORS = ("none", "low-pass")
"""The built-in estimators; ``plugin`` in a scenario file names a user's
(:class:`rotorsmc.plugins.StateEstimator`)."""


def plugin_estimator(estimator: object):
    """``estimator`` if it is a user's :class:`~rotorsmc.plugins.StateEstimator`, else None."""
    from .plugins import StateEstimator  # plugins imports this module

    return estimator if isinstance(estimator, StateEstimator) else None


SENSING_SIGNAL_NAMES = SENSED_SIGNAL_NAMES
"""The signals a run with sensing logs (conventions.SENSED_SIGNAL_NAMES)."""
SENSING_SIGNAL_UNITS = STATE_UNITS + STATE_UNITS
N_SENSING_SIGNALS = len(SENSING_SIGNAL_NAMES)


def sample_count(n_steps: int, samples_per_step: float) -> int:
    """Samples a sensor takes in a run of ``n_steps`` steps (sample j at the first step k with
    ⌊k · samples_per_step⌋ >= j, j = 0, 1, ...)."""
    return math.floor(n_steps * samples_per_step + SAMPLE_TOLERANCE) + 1


def channel_draws(
    seed: np.random.SeedSequence, count: int, out: np.ndarray | None = None
) -> np.ndarray:
    """A channel's ``count`` standard normal draws from its own generator, as float64 (into
    ``out``, of length ``count``, where given: no float64 copy made on the way).

    They are drawn in single precision (its ziggurat is a quarter faster; a sensor's noise
    needs no more than 24 bits), one generator per channel and kind of draw. numpy's
    generator: the reference model's; the compiled run's tables are the same numbers drawn
    by :class:`rotorsmc.compiled.normals.NormalStream` (about three times as fast)."""
    single = np.random.default_rng(seed).standard_normal(count, dtype=np.float32)
    if out is None:
        return single.astype(np.float64)
    out[...] = single  # float32 to float64 is exact
    return out


WINDOW_MARGIN = 8
"""Samples a sliding window holds beyond those of its span of steps (sample instants rounded
either way, and a walk's draw one sample behind its noise's)."""


@dataclass
class ChannelWindow:
    """One channel's noise or bias-walk draws as a window of the run's (see
    :class:`SensorWindows`): ``at`` the index of its ``SC_NOISE_AT`` / ``SC_WALK_AT`` in the
    sensing parameters, which the kernel adds to the draw index it reads (the window's start in
    the table minus its first draw index ``base``); ``size`` its length, ``total`` the draws of
    the whole run, ``rate`` samples per step, ``lag`` 1 for a walk (sample j reads draw
    j - 1), else 0; ``stream`` (numpy's normals of the channel's seed) positioned after the
    ``drawn`` draws made so far."""

    at: int
    start: int
    size: int
    total: int
    rate: float
    lag: int
    stream: NormalStream = field(repr=False)
    base: int = 0
    drawn: int = 0

    def fill(self, out: np.ndarray) -> None:
        self.drawn += out.size
        self.stream.fill(out)

    def cover(self, params: np.ndarray, draws: np.ndarray, k_first: int, k_last: int) -> None:
        """Slide forward to hold the draws of the samples taken in steps ``k_first`` to
        ``k_last``; the values are those of one whole-run call (a generator's normals do not
        depend on how many are asked for at a time)."""
        lo = max(0, math.floor(k_first * self.rate) - self.lag - 1)
        hi = min(self.total, math.floor(k_last * self.rate) + 2)
        if self.base <= lo and hi <= self.drawn:
            return
        if lo < self.base or hi - lo > self.size:
            raise ValueError(  # a caller's bug, never the user's
                f"a window of {self.size} sensor draws cannot cover {lo}..{hi} from {self.base}"
            )
        window = draws[self.start : self.start + self.size]
        kept = max(0, self.drawn - lo)
        window[:kept] = window[self.drawn - kept - self.base : self.drawn - self.base]
        while self.drawn < lo:  # draws skipped over are made and dropped, in order
            self.fill(window[kept : kept + min(self.size - kept, lo - self.drawn)])
        end = min(self.total, lo + self.size)
        self.fill(window[kept : end - lo])
        self.base = lo
        params[self.at] = self.start - lo


@dataclass
class SensorWindows:
    """The sliding windows of a run's sensor draws (:meth:`Sensing.compile_windowed`): the
    runner calls :meth:`cover` before each span of steps; it draws what the span reads into
    the run's draw table and moves each channel's offset in the sensing parameters, so a
    run's sensor memory is bounded whatever its duration."""

    params: np.ndarray = field(repr=False)
    draws: np.ndarray = field(repr=False)
    step: float
    windows: tuple[ChannelWindow, ...]

    def cover(self, t_first: float, t_last: float) -> None:
        """Make every window hold the draws of the samples from ``t_first`` to ``t_last`` (s)."""
        k_first, k_last = round(t_first / self.step), round(t_last / self.step)
        for w in self.windows:
            w.cover(self.params, self.draws, k_first, k_last)


def _axes(field_name: str, value: object, *, nonneg: bool) -> tuple[float, float, float]:
    """A per-axis value: one number for the three axes, or three."""
    if isinstance(value, (list, tuple, np.ndarray)):
        values = list(value)
        if len(values) != 3:
            raise ConfigError(field_name, value, "must be a number or a list of 3 numbers")
        return tuple(number(f"{field_name}[{i}]", v, nonneg=nonneg) for i, v in enumerate(values))
    v = number(field_name, value, nonneg=nonneg)
    return (v, v, v)


@dataclass(frozen=True)
class Sensor:
    """One measured quantity's three axes (x, y, z or φ, θ, ψ), in the quantity's unit
    (m, m/s, rad, rad/s; see :data:`GROUP_UNITS`). A scalar means the same on every axis.

    Parameters
    ----------
    noise
        White-noise standard deviation of one sample.
    bias
        Constant bias (the random walk's value at t = 0).
    bias_walk
        Bias random-walk density σ_w, unit/√s: the bias moves by σ_w √Δt w between samples
        Δt apart (w standard normal).
    quantisation
        Quantisation step q of the output (0: none), rounding to the nearest multiple.
    rate
        Sample rate, Hz (0: every integration step); at most 1/step.
    latency
        Age of a sample when the controllers get it, s (rounded up to whole steps).
    source
        Where the numbers come from (a datasheet, a standard, or "assumed" with why).
    """

    noise: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_walk: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quantisation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rate: float = 0.0
    latency: float = 0.0
    source: str = ""
    name: str = field(default="sensor", compare=False, repr=False)

    def __post_init__(self) -> None:
        f = f"sensing.{self.name}"
        for key in ("noise", "bias_walk", "quantisation"):
            object.__setattr__(self, key, _axes(f"{f}.{key}", getattr(self, key), nonneg=True))
        object.__setattr__(self, "bias", _axes(f"{f}.bias", self.bias, nonneg=False))
        object.__setattr__(self, "rate", number(f"{f}.rate", self.rate, nonneg=True))
        object.__setattr__(self, "latency", number(f"{f}.latency", self.latency, nonneg=True))
        if not isinstance(self.source, str):
            raise ConfigError(f"{f}.source", self.source, "must be a string")

    @property
    def ideal(self) -> bool:
        """The true state, every step, at once."""
        return (
            not any(self.noise + self.bias + self.bias_walk + self.quantisation)
            and self.rate == 0.0
            and self.latency == 0.0
        )

    def steps_per_sample(self, step: float) -> float:
        """Integration steps between samples (1 when ``rate`` is 0); refuses a rate above
        the step rate."""
        if self.rate == 0.0:
            return 1.0
        per = 1.0 / (self.rate * step)
        if per < 1.0 - SAMPLE_TOLERANCE:
            raise ConfigError(
                f"sensing.{self.name}.rate",
                self.rate,
                f"must be at most the step rate 1/step = {1.0 / step:g} Hz",
            )
        return max(per, 1.0)

    def delay_steps(self, step: float) -> int:
        """The latency in whole steps, ⌈latency / h⌉ (a decimal latency that is a whole number
        of steps within rounding counts as that number)."""
        ratio = self.latency / step
        nearest = round(ratio)
        if abs(ratio - nearest) <= SAMPLE_TOLERANCE * max(1.0, ratio):
            return int(nearest)
        return int(math.ceil(ratio))


@dataclass(frozen=True)
class Estimator:
    """The stage between the sensors and the controllers.

    ``kind``: ``none`` (the measurements as they are) or ``low-pass`` (first order per
    channel). ``time_constants``: τ per sensor group (position, velocity, attitude, rate), s;
    0 passes that group's measurements as they are.
    """

    kind: str = "none"
    time_constants: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in ESTIMATORS:
            raise ConfigError(
                "sensing.estimator.kind", self.kind, f"must be one of {list(ESTIMATORS)}"
            )
        tau = tuple(self.time_constants)
        if len(tau) != len(SENSOR_GROUPS):
            raise ConfigError(
                "sensing.estimator", tau, f"needs one time constant per group {SENSOR_GROUPS}"
            )
        object.__setattr__(
            self,
            "time_constants",
            tuple(
                number(f"sensing.estimator.{g}", v, nonneg=True)
                for g, v in zip(SENSOR_GROUPS, tau, strict=True)
            ),
        )

    def alpha(self, group: str, step: float) -> float:
        """The per-step low-pass factor of ``group``'s channels (1: pass-through)."""
        tau = self.time_constants[SENSOR_GROUPS.index(group)]
        if self.kind == "none" or tau == 0.0:
            return 1.0
        return -math.expm1(-step / tau)


def _sensor(group: str, **kw) -> Sensor:
    return Sensor(name=group, **kw)


@dataclass(frozen=True)
class Sensing:
    """The measurement model of a run: one :class:`Sensor` per group, the estimator, and the
    seed of the sensors' own random stream. ``label`` names a preset (or ``custom``)."""

    position: Sensor = field(default_factory=lambda: _sensor("position"))
    velocity: Sensor = field(default_factory=lambda: _sensor("velocity"))
    attitude: Sensor = field(default_factory=lambda: _sensor("attitude"))
    rate: Sensor = field(default_factory=lambda: _sensor("rate"))
    estimator: Estimator = field(default_factory=Estimator)
    seed: int = 0
    label: str = "ideal"

    def __post_init__(self) -> None:
        for g in SENSOR_GROUPS:
            s = getattr(self, g)
            if not isinstance(s, Sensor):
                raise ConfigError(f"sensing.{g}", s, "must be a Sensor")
            if s.name != g:
                object.__setattr__(self, g, replace(s, name=g))
        if not isinstance(self.estimator, Estimator) and plugin_estimator(self.estimator) is None:
            raise ConfigError(
                "sensing.estimator",
                self.estimator,
                "must be an Estimator or a rotorsmc.plugins.StateEstimator",
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ConfigError("sensing.seed", self.seed, "must be an integer")
        if self.seed < 0:
            raise ConfigError("sensing.seed", self.seed, "must be >= 0")

    @property
    def sensors(self) -> tuple[Sensor, ...]:
        return tuple(getattr(self, g) for g in SENSOR_GROUPS)

    @property
    def ideal(self) -> bool:
        """The paper's sensing: the controllers read the true state continuously."""
        return all(s.ideal for s in self.sensors) and self.estimator_kind == "none"

    @property
    def estimator_kind(self) -> str:
        """``none``, ``low-pass`` or ``plugin`` (a user's estimator)."""
        return "plugin" if plugin_estimator(self.estimator) is not None else self.estimator.kind

    def alpha(self, group: str, step: float) -> float:
        """The per-step low-pass factor of ``group``'s channels in the sensing stage: the
        built-in estimator's; 0 under a user's estimator (the stage then keeps the previous
        estimate, which the user's ``estimate`` receives and overwrites)."""
        if plugin_estimator(self.estimator) is not None:
            return 0.0
        return self.estimator.alpha(group, step)

    def replace(self, **changes) -> Sensing:
        return replace(self, **changes)

    def with_noise_scaled(self, factor: float) -> Sensing:
        """Every sensor's white noise multiplied by ``factor`` (>= 0)."""
        factor = number("sensing_noise_scale", factor, nonneg=True)
        changes = {
            g: replace(s, noise=tuple(factor * v for v in s.noise))
            for g, s in zip(SENSOR_GROUPS, self.sensors, strict=True)
        }
        return self.replace(**changes, label=f"{self._base_label()}noise x{factor:g}")

    def with_latency(self, latency: float) -> Sensing:
        """Every sensor's latency set to ``latency`` s."""
        changes = {
            g: replace(s, latency=latency) for g, s in zip(SENSOR_GROUPS, self.sensors, strict=True)
        }
        return self.replace(**changes, label=f"{self._base_label()}latency {latency:g} s")

    def _base_label(self) -> str:
        return "" if self.label == "ideal" else f"{self.label}, "

    def channels(self):
        """(state index, group, axis, sensor) of each measured plant state, in state order."""
        out = []
        for g in SENSOR_GROUPS:
            for axis, c in enumerate(GROUP_STATES[g]):
                out.append((int(c), g, axis, getattr(self, g)))
        return sorted(out)

    def check(self, step: float) -> None:
        """Refuse rates above the step rate (the loader calls it with the scenario's step)."""
        for s in self.sensors:
            s.steps_per_sample(step)

    def compile(
        self, duration: float, step: float, seed: int | np.random.SeedSequence | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(parameters laid out by ``compiled.layout`` SE_*/SC_*, the draw table) of a run of
        ``duration`` s at ``step`` s; ``seed`` overrides :attr:`seed`. Channel c's noise draws
        come from child 2c of the seed sequence, its bias-walk draws from child 2c + 1, one
        per sample (so one channel's draws do not depend on another's settings)."""
        params, draws, _ = self.compile_windowed(duration, step, seed)
        return params, draws

    def compile_windowed(
        self,
        duration: float,
        step: float,
        seed: int | np.random.SeedSequence | None = None,
        window_steps: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray, SensorWindows | None]:
        """:meth:`compile` for a run advanced at most ``window_steps`` steps at a time: a
        channel with more draws than such a span reads gets a window of them, and the returned
        :class:`SensorWindows` (None if no channel needs one) slides them as the run advances;
        the values are the same, bit for bit."""
        params = np.zeros(N_SENSING_PARAMS)
        if self.ideal:
            return params, np.zeros(1), None
        ss = (
            seed
            if isinstance(seed, np.random.SeedSequence)
            else np.random.SeedSequence(self.seed if seed is None else int(seed))
        )
        children = ss.spawn(2 * len(STATE_NAMES))
        n_steps = round(duration / step)
        params[SE_ENABLED] = 1.0
        ring, layout = 1, []  # (parameter, table start, child, count, rate, lag) per draw block
        at = 0
        for c, group, axis, sensor in self.channels():
            o = SE_CHANNELS + c * N_SC
            per = sensor.steps_per_sample(step)
            rate = 1.0 / per
            n_samples = sample_count(n_steps, rate)
            params[o + SC_NOISE] = sensor.noise[axis]
            params[o + SC_BIAS] = sensor.bias[axis]
            params[o + SC_WALK] = sensor.bias_walk[axis] * math.sqrt(per * step)
            params[o + SC_QUANT] = sensor.quantisation[axis]
            params[o + SC_RATE] = rate
            params[o + SC_PERIOD] = per
            delay = sensor.delay_steps(step)
            params[o + SC_DELAY] = delay
            ring = max(ring, delay + 1)
            params[o + SC_ALPHA] = self.alpha(group, step)
            params[o + SC_NOISE_AT] = params[o + SC_WALK_AT] = -1.0
            blocks = []
            if sensor.noise[axis] > 0.0:
                blocks.append((o + SC_NOISE_AT, 2 * c, n_samples, 0))
            if sensor.bias_walk[axis] > 0.0:
                blocks.append((o + SC_WALK_AT, 2 * c + 1, n_samples - 1, 1))
            for where, child, count, lag in blocks:
                size = count
                if window_steps is not None:
                    size = min(count, math.floor(window_steps * rate) + WINDOW_MARGIN)
                params[where] = at
                layout.append((where, at, child, count, size, rate, lag))
                at += size
        params[SE_RING] = ring
        user = plugin_estimator(self.estimator)
        if user is not None:
            values = user.parameters()
            params[SE_ESTIMATOR_STATES] = user.states()
            params[SE_ESTIMATOR_PARAMS] = values.size
            params = np.concatenate([params, values])
        draws = np.zeros(max(at, 1))
        windows = []
        for where, start, child, count, size, rate, lag in layout:
            if size == count:
                NormalStream(children[child]).fill(draws[start : start + count])
                continue
            window = ChannelWindow(where, start, size, count, rate, lag,
                                   NormalStream(children[child]))  # fmt: skip
            window.cover(params, draws, 0, 0)
            windows.append(window)
        if not windows:
            return params, draws, None
        return params, draws, SensorWindows(params, draws, step, tuple(windows))

    def describe(self) -> dict:
        """The sensing in words (reports, the run's manifest)."""
        out: dict = {"label": self.label, "seed": self.seed, "estimator": self.estimator_kind}
        for g in SENSOR_GROUPS:
            s = getattr(self, g)
            out[g] = {f.name: getattr(s, f.name) for f in fields(Sensor) if f.name != "name"}
        user = plugin_estimator(self.estimator)
        if user is not None:
            out["estimator_plugin"] = user.plugin
            out["estimator_params"] = user.parameters().tolist()
        elif self.estimator.kind != "none":
            out["estimator_time_constants"] = dict(
                zip(SENSOR_GROUPS, self.estimator.time_constants, strict=True)
            )
        return out


# ----------------------------------------------------------------------------- presets

_DEG = math.pi / 180.0
_CEP_TO_SIGMA = 1.0 / math.sqrt(2.0 * math.log(2.0))
"""σ per axis of a circular normal whose circular error probable is 1 (CEP = 1.1774 σ)."""

# OptiTrack Prime 13 datasheet: 3D accuracy ±0.20 mm, 240 FPS, latency 4.2 ms.
_MOCAP_POSITION_SIGMA = 0.20e-3  # m, the datasheet's ±0.20 mm read as one standard deviation
_MOCAP_RATE = 240.0  # Hz
_MOCAP_LATENCY = 4.2e-3  # s
_MOCAP_MARKER_BASELINE = 0.2  # m between markers on the airframe (assumed: a 0.4 m hexarotor)
# Bosch BMI088 datasheet (gyroscope): output noise density 0.014 °/s/√Hz, sensitivity 16.384
# LSB/(°/s) at the ±2000 °/s range, output data rate up to 2 kHz (sampled here at 1 kHz).
_BMI088_NOISE_DENSITY = 0.014 * _DEG  # rad/s/√Hz
_BMI088_LSB = _DEG / 16.384  # rad/s
_BMI088_RATE = 1000.0  # Hz
# u-blox ZED-F9P datasheet: RTK position accuracy 0.01 m + 1 ppm CEP, velocity accuracy
# 0.05 m/s, RTK navigation update rate up to 20 Hz.
_F9P_POSITION_SIGMA = 0.01 * _CEP_TO_SIGMA  # m
_F9P_VELOCITY_SIGMA = 0.05  # m/s
_F9P_RATE = 20.0  # Hz
_GNSS_LATENCY = 0.05  # s: assumed (the datasheet gives none), one 20 Hz solution period
# VectorNav VN-100 datasheet: pitch/roll accuracy 0.5° RMS (static), heading 2.0° RMS
# (magnetic), gyro noise density 0.0035 °/s/√Hz, attitude output up to 400 Hz, IMU 800 Hz.
_VN100_ROLL_PITCH = 0.5 * _DEG  # rad
_VN100_HEADING = 2.0 * _DEG  # rad
_VN100_ATTITUDE_RATE = 400.0  # Hz
_VN100_NOISE_DENSITY = 0.0035 * _DEG  # rad/s/√Hz
_VN100_IMU_RATE = 800.0  # Hz


def _white(density: float, rate: float) -> float:
    """σ of one sample of white noise of density ``density`` (unit/√Hz) sampled at ``rate``
    Hz: σ = density √rate (the continuous-to-discrete rule of IMU noise models)."""
    return density * math.sqrt(rate)


def mocap_sensing(seed: int = 0) -> Sensing:
    """A motion-capture lab: an OptiTrack Prime 13 class system for position and attitude
    (velocity by finite differences of its positions), the onboard BMI088 gyroscope for the
    angle rates."""
    fd = "; velocity: finite difference of two positions, σ_v = √2 σ_p × rate"
    position = _sensor(
        "position",
        noise=_MOCAP_POSITION_SIGMA,
        rate=_MOCAP_RATE,
        latency=_MOCAP_LATENCY,
        source="OptiTrack Prime 13 datasheet: 3D accuracy ±0.20 mm (as 1σ), 240 FPS, "
        "latency 4.2 ms",
    )
    velocity = _sensor(
        "velocity",
        noise=math.sqrt(2.0) * _MOCAP_POSITION_SIGMA * _MOCAP_RATE,
        rate=_MOCAP_RATE,
        latency=_MOCAP_LATENCY,
        source="OptiTrack Prime 13 datasheet (as position)" + fd,
    )
    attitude = _sensor(
        "attitude",
        noise=math.sqrt(2.0) * _MOCAP_POSITION_SIGMA / _MOCAP_MARKER_BASELINE,
        rate=_MOCAP_RATE,
        latency=_MOCAP_LATENCY,
        source="OptiTrack Prime 13 datasheet (as position); angle from two markers 0.2 m "
        "apart (assumed), σ = √2 σ_p / 0.2 m",
    )
    rate = _sensor(
        "rate",
        noise=_white(_BMI088_NOISE_DENSITY, _BMI088_RATE),
        quantisation=_BMI088_LSB,
        rate=_BMI088_RATE,
        source="Bosch BMI088 datasheet: noise density 0.014 °/s/√Hz (σ = density × √1 kHz), "
        "16.384 LSB/(°/s) at ±2000 °/s; Euler rates taken as the body rates",
    )
    return Sensing(position, velocity, attitude, rate, seed=seed, label="mocap")


def imu_gnss_sensing(seed: int = 0) -> Sensing:
    """Onboard sensing outdoors: an RTK GNSS receiver (u-blox ZED-F9P) for position and
    velocity, an AHRS (VectorNav VN-100) for the attitude and the angle rates."""
    position = _sensor(
        "position",
        noise=_F9P_POSITION_SIGMA,
        rate=_F9P_RATE,
        latency=_GNSS_LATENCY,
        source="u-blox ZED-F9P datasheet: RTK 0.01 m CEP (σ = CEP / 1.1774, vertical taken "
        "as horizontal), 20 Hz; latency 0.05 s assumed (not in the datasheet)",
    )
    velocity = _sensor(
        "velocity",
        noise=_F9P_VELOCITY_SIGMA,
        rate=_F9P_RATE,
        latency=_GNSS_LATENCY,
        source="u-blox ZED-F9P datasheet: velocity accuracy 0.05 m/s (as 1σ), 20 Hz; "
        "latency 0.05 s assumed",
    )
    attitude = _sensor(
        "attitude",
        noise=(_VN100_ROLL_PITCH, _VN100_ROLL_PITCH, _VN100_HEADING),
        rate=_VN100_ATTITUDE_RATE,
        source="VectorNav VN-100 datasheet: pitch/roll 0.5° RMS, heading 2.0° RMS (taken as "
        "white noise: an upper bound), 400 Hz",
    )
    rate = _sensor(
        "rate",
        noise=_white(_VN100_NOISE_DENSITY, _VN100_IMU_RATE),
        rate=_VN100_IMU_RATE,
        source="VectorNav VN-100 datasheet: gyro noise density 0.0035 °/s/√Hz (σ = density × "
        "√800 Hz), 800 Hz; Euler rates taken as the body rates",
    )
    return Sensing(position, velocity, attitude, rate, seed=seed, label="imu-gnss")


SENSING_PRESETS = {
    "ideal": lambda seed=0: Sensing(seed=seed),
    "mocap": mocap_sensing,
    "imu-gnss": imu_gnss_sensing,
}
"""Preset name -> factory(seed) of a :class:`Sensing`."""


def sensing_preset(name: str, seed: int = 0) -> Sensing:
    """The named preset (``ideal``, ``mocap``, ``imu-gnss``)."""
    if name not in SENSING_PRESETS:
        raise ConfigError("sensing.preset", name, f"must be one of {list(SENSING_PRESETS)}")
    return SENSING_PRESETS[name](seed)


def sensing_from_dict(table: dict, estimator=None) -> Sensing:
    """A ``[sensing]`` table (checked against the schema by the loader): a preset, then each
    group's keys on top of the preset's sensor, the estimator and the seed; ``estimator``: a
    user's (:class:`rotorsmc.plugins.StateEstimator`, loaded by the caller from
    ``[sensing.estimator] kind = "plugin"``)."""
    seed = table.get("seed", 0)
    base = sensing_preset(table.get("preset", "ideal"), seed if isinstance(seed, int) else 0)
    changes: dict = {"seed": seed}
    custom = False
    for g in SENSOR_GROUPS:
        if g in table:
            changes[g] = replace(getattr(base, g), **table[g])
            custom = True
    if estimator is not None:
        changes["estimator"] = estimator
        custom = True
    elif "estimator" in table:
        est = table["estimator"]
        kind = est.get("kind", "low-pass")
        tau = tuple(est.get(g, 0.0) for g in SENSOR_GROUPS)
        changes["estimator"] = Estimator(kind, tau)
        custom = True
    if custom:
        changes["label"] = "custom" if base.label == "ideal" else f"{base.label}+custom"
    return base.replace(**changes)


__all__ = [
    "ESTIMATORS",
    "Estimator",
    "SENSING_PRESETS",
    "SENSING_SIGNAL_NAMES",
    "SENSOR_GROUPS",
    "Sensing",
    "Sensor",
    "imu_gnss_sensing",
    "mocap_sensing",
    "sensing_from_dict",
    "sensing_preset",
]
