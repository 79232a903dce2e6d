"""Time signals: the references (Table 2 and the test references) and the disturbance terms.

A reference gives position, velocity and acceleration analytically (eq 47-48 need ẍ_ref and
ÿ_ref) and the yaw reference with its rates. A disturbance term gives its value on one channel
of :data:`rotorsmc.conventions.CHANNELS` (an acceleration row of eq 2 in m/s² or rad/s², or a
control signal: ū_z in m/s², a torque in N m). Random terms use the values the run drew from
its seed (:meth:`rotorsmc.disturbance.Disturbances.term_rng`), so both backends see the same
draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from ..conventions import CHANNELS
from ..disturbance import (
    BandLimitedNoise,
    Constant,
    Cosine,
    Disturbances,
    Dryden,
    Pulse,
    RandomHold,
    Sawtooth,
    Tabulated,
)
from ..errors import ConfigError
from ..reference import (
    Circle,
    Helix,
    Hover,
    Lissajous,
    PaperTrajectory,
    Reference,
    Step,
    TabulatedReference,
)
from ..validation import under
from ..vehicle import Vehicle


class ReferenceSample(NamedTuple):
    """The reference at one time: position (m), velocity (m/s), acceleration (m/s²) per axis,
    yaw (rad) and its rate (rad/s) and acceleration (rad/s²)."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    yaw: float
    yaw_rate: float
    yaw_acceleration: float


_ZERO3 = (0.0, 0.0, 0.0)


def hover_reference(ref: Hover, t: float) -> ReferenceSample:
    """Hold ``position`` and ``yaw``."""
    return ReferenceSample(tuple(ref.position), _ZERO3, _ZERO3, ref.yaw, 0.0, 0.0)


def step_reference(ref: Step, t: float) -> ReferenceSample:
    """``start`` before ``time``, ``end`` from it on; zero rates."""
    position = ref.start if t < ref.time else ref.end
    return ReferenceSample(tuple(position), _ZERO3, _ZERO3, ref.yaw, 0.0, 0.0)


def circle_reference(ref: Circle, t: float) -> ReferenceSample:
    """``x = cx + r cos(Ωt + phase)``, ``y = cy + r sin(Ωt + phase)``, ``z = cz + climb t``."""
    r, w = ref.radius, ref.angular_rate
    a = w * t + ref.phase
    cx, cy, cz = ref.center
    return ReferenceSample(
        (cx + r * math.cos(a), cy + r * math.sin(a), cz + ref.climb_rate * t),
        (-r * w * math.sin(a), r * w * math.cos(a), ref.climb_rate),
        (-r * w * w * math.cos(a), -r * w * w * math.sin(a), 0.0),
        ref.yaw,
        0.0,
        0.0,
    )


def lissajous_reference(ref: Lissajous, t: float) -> ReferenceSample:
    """``x = cx + ax sin(Ωx t)``, ``y = cy + ay sin(Ωy t + phase)``, constant height."""
    ax, ay, wx, wy = ref.amplitude_x, ref.amplitude_y, ref.rate_x, ref.rate_y
    bx, by = wx * t, wy * t + ref.phase
    cx, cy, cz = ref.center
    return ReferenceSample(
        (cx + ax * math.sin(bx), cy + ay * math.sin(by), cz),
        (ax * wx * math.cos(bx), ay * wy * math.cos(by), 0.0),
        (-ax * wx * wx * math.sin(bx), -ay * wy * wy * math.sin(by), 0.0),
        ref.yaw,
        0.0,
        0.0,
    )


def _cosine_of_t_over_omega(amplitude: float, offset: float, omega: float, t: float):
    """(value, rate, acceleration) of ``offset + amplitude cos(t/ω)``."""
    return (
        offset + amplitude * math.cos(t / omega),
        -amplitude * math.sin(t / omega) / omega,
        -amplitude * math.cos(t / omega) / (omega * omega),
    )


def _still(value: float):
    return value, 0.0, 0.0


def table2_segment(ref: PaperTrajectory, t: float) -> int:
    """Segment 0..5 of Table 2 at time t: edges at k ω π s (k = 1..5), the last one open."""
    return min(max(int(t / (ref.omega * math.pi)), 0), 5)


def table2_height(ref: PaperTrajectory, segment: int, t: float):
    """(z, ż, z̈) of Table 2 as printed on ``segment``: the logistic c3 first, ``b1 + 0.3`` on
    segments 1-4 and c4 = c1 - c1 cos(t/ω) on the last."""
    if segment == 0:
        amplitude = ref.b1 + ref.b2
        e = math.exp(-0.9 * (t - 5.0))
        d = 1.0 + e
        return amplitude / d, amplitude * 0.9 * e / d**2, amplitude * 0.81 * e * (e - 1.0) / d**3
    if segment == 5:
        return _cosine_of_t_over_omega(-ref.c1, ref.c1, ref.omega, t)
    return _still(ref.b1 + 0.3)


def quintic_blend(u: float, duration: float):
    """(s, ṡ, s̈) of the smoothstep ``s = 10u³ - 15u⁴ + 6u⁵``, u = (t - t_edge)/duration."""
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * u * u * (1.0 - u) ** 2 / duration
    dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u * u) / duration**2
    return s, ds, dds


def table2_reference(ref: PaperTrajectory, t: float) -> ReferenceSample:
    """The paper's Table 2 (row 3's ``-a1`` read ``-c1``; docs/paper-notes.md, Table 2)."""
    b1, b2, c1, w = ref.b1, ref.b2, ref.c1, ref.omega
    seg = table2_segment(ref, t)
    if seg in (0, 1):
        x = _still(b1 + b2)
    elif seg == 2:
        x = _cosine_of_t_over_omega(b1, b2, w, t)
    elif seg == 3:
        x = _still(-b1 + b2)
    elif seg == 4:
        x = _cosine_of_t_over_omega(-b1, b2, w, t)
    else:
        x = _cosine_of_t_over_omega(-c1, c1, w, t)
    if seg in (0, 4):
        y = _still(c1)
    elif seg == 1:
        y = _cosine_of_t_over_omega(-c1, 0.0, w, t)
    elif seg == 2:
        y = _still(-c1)
    elif seg == 3:
        y = _cosine_of_t_over_omega(c1, 0.0, w, t)
    else:
        y = _cosine_of_t_over_omega(-2.0 * b2, 2.0 * b2, w, t)
    z = table2_height(ref, seg, t)
    # Smoothed variant: after edges 1 and 5, blend from the left segment's z to this one's.
    if ref.z_transition > 0.0 and seg in (1, 5):
        u = (t - seg * w * math.pi) / ref.z_transition
        if u < 1.0:
            left = table2_height(ref, seg - 1, t)
            s, ds, dds = quintic_blend(u, ref.z_transition)
            d0, d1, d2 = (z[i] - left[i] for i in range(3))
            z = (
                left[0] + s * d0,
                left[1] + s * d1 + ds * d0,
                left[2] + s * d2 + 2.0 * ds * d1 + dds * d0,
            )
    return ReferenceSample(
        (x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]), 0.0, 0.0, 0.0
    )


def tabulated_reference(ref: TabulatedReference, t: float) -> ReferenceSample:
    """The table at t (see :class:`rotorsmc.reference.TabulatedReference`): given columns by
    ``numpy.interp`` (``linear``) or the sample at or before t (``zoh``); a derivative not
    given is the slope of the column one level up on t's segment (``linear``) or 0."""
    times, cols = ref.times, ref.values
    linear = ref.interpolation == "linear"
    n = times.size
    inside = times[0] <= t <= times[-1]
    at = int(np.searchsorted(times, t, side="right")) - 1  # the sample at or before t
    j = min(max(at, 0), n - 2)  # its segment

    def level(name: str) -> float:
        if linear:
            return float(np.interp(t, times, cols[name]))
        return float(cols[name][at])

    def slope(name: str) -> float:
        c = cols[name]
        return float((c[j + 1] - c[j]) / (times[j + 1] - times[j]))

    axes = []
    for pos, vel, acc in (
        ("x", "vx", "ax"),
        ("y", "vy", "ay"),
        ("z", "vz", "az"),
        ("yaw", "yaw_rate", "yaw_acceleration"),
    ):
        if not inside:
            end = 0 if t < times[0] else -1
            axes.append((float(cols[pos][end]) if pos in cols else 0.0, 0.0, 0.0))
            continue
        p = level(pos) if pos in cols else 0.0
        v = level(vel) if vel in cols else (slope(pos) if linear and pos in cols else 0.0)
        a = level(acc) if acc in cols else (slope(vel) if linear and vel in cols else 0.0)
        axes.append((p, v, a))
    (x, vx, ax), (y, vy, ay), (z, vz, az), (yaw, yaw_rate, yaw_acc) = axes
    return ReferenceSample((x, y, z), (vx, vy, vz), (ax, ay, az), yaw, yaw_rate, yaw_acc)


REFERENCE_FUNCTIONS: dict[type, Callable[[Reference, float], ReferenceSample]] = {
    Hover: hover_reference,
    Step: step_reference,
    Circle: circle_reference,
    Helix: circle_reference,
    Lissajous: lissajous_reference,
    PaperTrajectory: table2_reference,
    TabulatedReference: tabulated_reference,
}
"""The reference classes the reference model knows (a Helix is a climbing Circle)."""


def plugin_reference(reference, t: float) -> ReferenceSample:
    """A user's reference (rotorsmc.plugins.ReferenceSignal), its signal run as plain Python
    (a numba function as its ``py_func``)."""
    out = np.zeros(12)
    fn = reference.signal_function()
    getattr(fn, "py_func", fn)(t, reference.parameters(), out)
    x, vx, ax, y, vy, ay, z, vz, az, yaw, yaw_rate, yaw_acceleration = out.tolist()
    return ReferenceSample((x, y, z), (vx, vy, vz), (ax, ay, az), yaw, yaw_rate, yaw_acceleration)


def reference_function(reference: Reference) -> Callable[[float], ReferenceSample]:
    """``t -> ReferenceSample`` of ``reference``; refuses a class it does not know (a
    subclass included: what it overrides would be ignored)."""
    from ..plugins import ReferenceSignal

    if isinstance(reference, ReferenceSignal):
        return partial(plugin_reference, reference)
    fn = REFERENCE_FUNCTIONS.get(type(reference))
    if fn is None:
        known = ", ".join(c.__name__ for c in REFERENCE_FUNCTIONS)
        raise ConfigError(
            "reference",
            type(reference).__name__,
            f"is not a reference rotorsmc knows; known: {known}",
        )
    return partial(fn, reference)


# ---------------------------------------------------------------------------- disturbances


def cosine_value(term: Cosine, scale: float, t: float) -> float:
    """``scale (amplitude cos(ω t + phase) + offset)``."""
    wave = math.cos(term.angular_frequency * t + term.phase)
    return scale * (term.amplitude * wave + term.offset)


def sawtooth_value(term: Sawtooth, scale: float, t: float) -> float:
    """Ramps of one period ``1/frequency``: -A..A when bipolar, else 0..A."""
    fraction = term.frequency * t - math.floor(term.frequency * t)
    ramp = 2.0 * fraction - 1.0 if term.bipolar else fraction
    return scale * term.amplitude * ramp


def hold_index(rate: float, t: float) -> int:
    """Which held value shows at t: ``floor(t rate)``, with 1e-9 of slack so that a time
    written as ``k / rate`` in floating point starts the new hold."""
    return math.floor(t * rate + 1e-9)


def random_hold_value(amplitude: float, rate: float, values: list, t: float) -> float:
    """``amplitude`` times the drawn value of the hold interval (``rate`` Hz) containing t."""
    j = min(max(hold_index(rate, t), 0), len(values) - 1)
    return amplitude * values[j]


def band_limited_value(term: BandLimitedNoise, scale: float, draws, t: float) -> float:
    """``amplitude / components Σ cos(ω_j t + φ_j)`` over the drawn components."""
    angular_frequencies, phases = draws
    total = sum(math.cos(w * t + p) for w, p in zip(angular_frequencies, phases, strict=True))
    return scale * term.amplitude / term.components * total


def constant_value(term: Constant, scale: float, t: float) -> float:
    return scale * term.value


def pulse_value(term: Pulse, scale: float, t: float) -> float:
    """``value`` on [start, stop), else 0."""
    return scale * term.value if term.start <= t < term.stop else 0.0


def tabulated_value(term: Tabulated, scale: float, t: float) -> float:
    """``scale · scale_term`` times the table at t: ``numpy.interp`` for ``linear``, the
    sample at or before t for ``zoh``; outside the table the end value (``hold``, and
    ``error``, whose span the layout checked) or 0 (``zero``)."""
    times, values = term.times, term.values
    a = scale * term.scale
    if t < times[0] or t > times[-1]:
        if term.outside == "zero":
            return 0.0
        return a * float(values[0] if t < times[0] else values[-1])
    if term.interpolation == "zoh":
        return a * float(values[int(np.searchsorted(times, t, side="right")) - 1])
    return a * float(np.interp(t, times, values))


def sampled_value(gain: float, rate: float, samples: list, t: float) -> float:
    """``gain`` times samples taken at t = j / rate (``rate`` Hz), linear between them: on the
    segment of t (:func:`hold_index`, clipped to the table's segments; past the last the line
    goes on). A Dryden axis: the wind velocity (m/s) times the drag per unit mass (1/s)."""
    j = min(max(hold_index(rate, t), 0), len(samples) - 2)
    s = t * rate
    return gain * (samples[j] + (s - j) * (samples[j + 1] - samples[j]))


class DisturbanceSample(NamedTuple):
    """The summed disturbance on every channel at one time (conventions.CHANNELS order)."""

    accel_x: float
    accel_y: float
    accel_z: float
    accel_phi: float
    accel_theta: float
    accel_psi: float
    control_uz_bar: float
    control_tau_phi: float
    control_tau_theta: float
    control_tau_psi: float


assert DisturbanceSample._fields == CHANNELS  # one channel order everywhere


@dataclass(frozen=True)
class DisturbanceTerm:
    """One term of a run: its channel (index into CHANNELS) and ``t -> value``."""

    channel: int
    value: Callable[[float], float]


def disturbance_terms(
    disturbances: Disturbances,
    duration: float,
    step: float,
    seed: int | np.random.SeedSequence | None = None,
    *,
    plant: Vehicle | None = None,
) -> list[DisturbanceTerm]:
    """The terms of one run, random values drawn as the compiled layout draws them.

    A term given as a force or torque is converted with ``plant``, the true vehicle
    (:func:`rotorsmc.disturbance.unit_gains`): one term per channel it reaches, each its
    gain times the same values.
    """
    from ..plugins import PluginTerm

    ss = disturbances.seed_sequence(seed)
    out = []
    for i, term in enumerate(disturbances.terms):
        with under(f"disturbances.terms[{i}]", "disturbance"):
            gains = term.channel_gains(plant)
        kind = type(term)
        if isinstance(term, PluginTerm):
            signal = term.signal.signal_function()
            signal = getattr(signal, "py_func", signal)
            params = term.signal.parameters()
            for channel, gain in gains:
                k = disturbances.scale * gain
                out.append(DisturbanceTerm(CHANNELS.index(channel), partial(
                    plugin_value, signal, params, k)))  # fmt: skip
            continue
        if kind not in KNOWN_TERMS:
            # a subclass included: what it overrides would be ignored
            raise ConfigError(
                f"disturbances.terms[{i}]",
                kind.__name__,
                "is not a disturbance term rotorsmc knows; known: "
                + ", ".join(c.__name__ for c in KNOWN_TERMS),
            )
        if kind is Tabulated:
            with under(f"disturbances.terms[{i}]", "disturbance"):
                term.check_span(duration)
        rng = disturbances.term_rng(ss, i)
        draws = None
        if kind is RandomHold:
            draws = term.draw(rng, duration, step).tolist()
        elif kind is BandLimitedNoise:
            draws = tuple(a.tolist() for a in term.draw(rng, duration, step))
        elif kind is Dryden:
            # the run's wind velocities, one row per axis (gusts sampled at the step)
            draws = term.draws(rng, step)(term.samples(duration, step)).tolist()
        for n, (channel, gain) in enumerate(gains):
            k = disturbances.scale * gain
            if kind is Cosine:
                fn = partial(cosine_value, term, k)
            elif kind is Sawtooth:
                fn = partial(sawtooth_value, term, k)
            elif kind is RandomHold:
                fn = partial(random_hold_value, k * term.amplitude, term.hold_rate(step), draws)
            elif kind is BandLimitedNoise:
                fn = partial(band_limited_value, term, k, draws)
            elif kind is Constant:
                fn = partial(constant_value, term, k)
            elif kind is Pulse:
                fn = partial(pulse_value, term, k)
            elif kind is Dryden:
                fn = partial(sampled_value, k * term.drag, 1.0 / step, draws[n])
            else:
                fn = partial(tabulated_value, term, k)
            out.append(DisturbanceTerm(CHANNELS.index(channel), fn))
    return out


KNOWN_TERMS = (Cosine, Sawtooth, RandomHold, BandLimitedNoise, Constant, Pulse, Tabulated, Dryden)
"""The disturbance classes the reference model knows."""


def plugin_value(signal, params, gain: float, t: float) -> float:
    """``gain`` times a user's disturbance signal (rotorsmc.plugins.DisturbanceSignal)."""
    return gain * float(signal(t, params))


def disturbance_values(terms: list[DisturbanceTerm], t: float) -> DisturbanceSample:
    """Sum of the terms per channel at time t (0 on a channel without terms)."""
    values = [0.0] * len(CHANNELS)
    for term in terms:
        values[term.channel] += term.value(t)
    return DisturbanceSample._make(values)
