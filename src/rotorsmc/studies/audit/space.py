"""The space of readings the reproduction audit explores: the paper's unstated choices.

Each :class:`Choice` is one place where docs/paper-notes.md had to read the paper rather than
copy it and names a parameter for it (the entry is in ``Choice.note``). A *reading* is one
value for every choice; :func:`reading_scenario` flies it, with the paper's own gains for PD,
ISMC and the RC (Table 3 is the paper's RC, not the designed one). Choices are of two sorts:

* simulated choices change the flight (the random torque's nature and rate, the sawtooth's
  polarity, the outer-loop gains k1..k4, the virtual references' rate and divisor, the sign of
  Ixz, the RC law, the order of x̄0, the plant model);
* scoring choices change only how a flight is scored against Table 3 (whether IAE and ITAE sum
  the three axes or integrate the norm), so every simulated reading is scored under each of
  their values at no extra cost.

:class:`AuditSpace` holds the choices with the ranges searched; the defaults are
:data:`DEFAULT_CHOICES`, and :func:`make_space` narrows them (``--choices name=lo:hi`` or
``name=a,b`` or ``name=value``, or a ``[choices]`` table of a ``--space`` TOML file), checked
against each choice's valid values. This module only describes and applies readings; the
search is :mod:`rotorsmc.studies.audit.run`, the files :mod:`rotorsmc.studies.audit.report`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from ...scenario import Scenario

CONTINUOUS_DIGITS = 6
"""Significant digits a continuous value is rounded to before it is flown and hashed: two
candidates that agree to this many digits are one candidate (the cache and the budget count it
once), and a rerun reproduces the same ids."""

PRINTED_INITIAL_STATE = (4.0, 2.0, 0.02, 0.05, 0.03, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""x̄0 as printed in Section V-B (docs/paper-notes.md, M2), in the order it is printed."""


@dataclass(frozen=True)
class Choice:
    """One unstated choice of the paper and the values the audit may give it.

    Parameters
    ----------
    name
        The name used in ``--choices``, the ``[choices]`` table and every output column.
    note
        The entry of docs/paper-notes.md that describes the reading (e.g. ``"R6"``).
    description
        What the choice is, with its unit.
    default
        The project's reading (what ``scenarios/paper.toml`` flies).
    values
        Discrete choice: the values searched (strings). Empty for a continuous choice.
    low, high
        Continuous choice: the range searched, in the unit of ``description``; equal when the
        choice is fixed.
    valid_low, valid_high
        Continuous choice: the interval any range must lie in (a model's validity, not a
        guess about the paper); discrete: unused (``valid_values`` instead).
    valid_values
        Discrete choice: every value the choice can take.
    log
        Continuous choice searched on a log scale (the range spans a factor, not a width).
    simulated
        False for a scoring choice: it changes how a flight is scored, not the flight.
    """

    name: str
    note: str
    description: str
    default: object
    values: tuple[str, ...] = ()
    low: float | None = None
    high: float | None = None
    valid_low: float | None = None
    valid_high: float | None = None
    valid_values: tuple[str, ...] = ()
    log: bool = False
    simulated: bool = True

    @property
    def continuous(self) -> bool:
        return not self.valid_values

    @property
    def searched(self) -> bool:
        """More than one value is explored."""
        return (self.high > self.low) if self.continuous else len(self.values) > 1

    def range_text(self) -> str:
        """The explored values as the outputs state them."""
        if self.continuous:
            if not self.searched:
                return f"{self.low:g} (fixed)"
            return f"[{self.low:g}, {self.high:g}]" + (" (log scale)" if self.log else "")
        return ", ".join(self.values) + (" (fixed)" if not self.searched else "")

    def from_unit(self, u: float) -> object:
        """The value at ``u`` in [0, 1]: a position in the range, or a level (equal strata)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.continuous:
            if self.log:
                v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
            else:
                v = self.low + u * (self.high - self.low)
            return rounded(min(max(v, self.low), self.high))
        return self.values[min(int(u * len(self.values)), len(self.values) - 1)]

    def to_unit(self, v: object) -> float:
        """Inverse of :meth:`from_unit` (a level gives the centre of its stratum)."""
        if self.continuous:
            if self.high == self.low:
                return 0.5
            if self.log:
                return (math.log(v) - math.log(self.low)) / (
                    math.log(self.high) - math.log(self.low)
                )
            return (v - self.low) / (self.high - self.low)
        return (self.values.index(v) + 0.5) / len(self.values)

    def contains(self, v: object) -> bool:
        if self.continuous:
            return isinstance(v, (int, float)) and self.low <= float(v) <= self.high
        return v in self.values


def rounded(v: float) -> float:
    """``v`` to :data:`CONTINUOUS_DIGITS` significant digits."""
    return float(f"{float(v):.{CONTINUOUS_DIGITS}g}")


def _discrete(name, note, description, valid, default, simulated=True) -> Choice:
    return Choice(
        name,
        note,
        description,
        default,
        values=tuple(valid),
        valid_values=tuple(valid),
        simulated=simulated,
    )


RANDOM_TORQUES = ("zoh", "per_step", "band_limited")
SAWTOOTHS = ("bipolar_rising", "bipolar_falling", "unipolar_rising", "unipolar_falling")

DEFAULT_CHOICES: tuple[Choice, ...] = (
    _discrete(
        "random_torque",
        "R6",
        "nature of the random torque on each channel: uniform values held 1/rate s (zoh), "
        "a new value every step (per_step), or a sum of cosines up to the rate (band_limited)",
        RANDOM_TORQUES,
        "zoh",
    ),
    Choice(
        "random_rate_hz",
        "R6",
        "rate of the random torque, Hz: values per second (zoh) or cut-off (band_limited); "
        "the paper prints 2 Hz, the audit searches a decade either side",
        2.0,
        low=0.2,
        high=20.0,
        valid_low=0.01,
        valid_high=500.0,
        log=True,
    ),
    _discrete(
        "sawtooth",
        "R5",
        "polarity of the 1.2, 1.5 Hz sawtooth on ū_z: −1.2 → +1.2 (bipolar_rising), "
        "+1.2 → −1.2 (bipolar_falling), 0 → 1.2 (unipolar_rising), 1.2 → 0 (unipolar_falling)",
        SAWTOOTHS,
        "bipolar_rising",
    ),
    Choice(
        "outer_wn",
        "A2",
        "natural frequency of the x/y loops of eq 47-48, rad/s: k1 = k3 = ωn², k2 = k4 = 2 ζ ωn",
        0.8,
        low=0.25,
        high=2.5,
        valid_low=0.01,
        valid_high=20.0,
        log=True,
    ),
    Choice(
        "outer_zeta",
        "A2",
        "damping ratio ζ of the x/y loops of eq 47-48 (dimensionless)",
        1.0,
        low=0.5,
        high=2.0,
        valid_low=0.05,
        valid_high=10.0,
        log=True,
    ),
    _discrete(
        "angle_rate_reference",
        "A3",
        "rate of the virtual angle references: dirty derivative (filtered) or zero",
        ("filtered", "zero"),
        "filtered",
    ),
    _discrete(
        "virtual_thrust",
        "A4",
        "the ū_z that eq 47-48 divide by: low-passed (filtered) or as printed (action)",
        ("filtered", "action"),
        "filtered",
    ),
    Choice(
        "filter_tau",
        "A3",
        "time constant of the reference derivative and ū_z filters of A3-A4, s",
        0.02,
        low=0.005,
        high=0.1,
        valid_low=0.002,
        valid_high=1.0,
        log=True,
    ),
    _discrete(
        "ixz_sign",
        "M3",
        "sign of the product of inertia Ixz (Table 1 prints −0.0910 kg m²)",
        ("negative", "positive"),
        "negative",
    ),
    _discrete(
        "rc_law",
        "C4",
        "the RC's z1 coefficient of eq 14: with + K2 R (corrected) or as printed",
        ("corrected", "printed"),
        "corrected",
    ),
    _discrete(
        "initial_state_order",
        "M2",
        "order of the printed x̄0: positions, angles, rates (grouped) or state pairs (pairs)",
        ("grouped", "pairs"),
        "grouped",
    ),
    _discrete(
        "plant",
        "M5",
        "the simulated plant: eq 2-3 (paper) or the rigid body of eq 1 (rigid_body)",
        ("paper", "rigid_body"),
        "paper",
    ),
    _discrete(
        "error_total",
        "E1",
        "how IAE and ITAE combine the x, y, z errors: sum of the axes (sum) or the Euclidean "
        "norm (norm); ISE and ITSE are the same under both",
        ("sum", "norm"),
        "sum",
        simulated=False,
    ),
)
"""Every choice the audit knows, with its default range (docs/paper-notes.md names each)."""

CHOICE_NAMES = tuple(c.name for c in DEFAULT_CHOICES)

NOT_SEARCHED = (
    ("sawtooth phase", "R5", "the scenario's sawtooth has no phase parameter"),
    (
        "random torque distribution (uniform or Gaussian)",
        "R6",
        "the scenario's random terms draw uniform values only",
    ),
    ("z steps of Table 2", "R3", "printed as steps; flown as printed"),
    ("tilt clamp", "A5", "a guard of the model's validity; it never binds under PD"),
)
"""Choices the paper leaves open that the audit does not search, and why (for the report)."""


@dataclass(frozen=True)
class AuditSpace:
    """The choices with the values the audit explores (see :func:`make_space`)."""

    choices: tuple[Choice, ...] = DEFAULT_CHOICES

    def __getitem__(self, name: str) -> Choice:
        for c in self.choices:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.choices)

    @property
    def simulated(self) -> tuple[Choice, ...]:
        return tuple(c for c in self.choices if c.simulated)

    @property
    def scoring(self) -> tuple[Choice, ...]:
        return tuple(c for c in self.choices if not c.simulated)

    @property
    def searched(self) -> tuple[Choice, ...]:
        """The simulated choices with more than one value: the search's dimensions."""
        return tuple(c for c in self.simulated if c.searched)

    def from_unit(self, u: Sequence[float]) -> dict:
        """A simulated reading from a point of the unit cube over :attr:`searched`."""
        out = {c.name: (c.low if c.continuous else c.values[0]) for c in self.simulated}
        for c, x in zip(self.searched, u, strict=True):
            out[c.name] = c.from_unit(x)
        return self.canonical(out)

    def canonical(self, reading: Mapping) -> dict:
        """``reading`` with the choices it makes inert set to their project value (clipped to
        the explored range): the random torque's rate under ``per_step`` (a new value every
        step), the filter's time constant when neither A3 nor A4 filters. Two readings that
        fly the same are then one candidate, evaluated once and counted once."""
        out = dict(reading)
        inert = []
        if out.get("random_torque") == "per_step":
            inert.append("random_rate_hz")
        if out.get("angle_rate_reference") == "zero" and out.get("virtual_thrust") == "action":
            inert.append("filter_tau")
        for name in inert:
            c = self[name]
            out[name] = rounded(min(max(float(c.default), c.low), c.high))
        return out

    def to_unit(self, reading: Mapping) -> list[float]:
        return [c.to_unit(reading[c.name]) for c in self.searched]

    def default_reading(self) -> dict | None:
        """The project's reading of the simulated choices, or None when it lies outside."""
        out = {c.name: c.default for c in self.simulated}
        if all(c.contains(out[c.name]) for c in self.simulated):
            return out
        return None

    def fingerprint(self) -> dict:
        """The space as plain data (for the outputs)."""
        return {
            c.name: (
                {"low": c.low, "high": c.high, "log": c.log}
                if c.continuous
                else {"values": list(c.values)}
            )
            for c in self.choices
        }


def _override(choice: Choice, spec: object, field: str) -> Choice:
    """``choice`` with its explored values replaced by ``spec``, checked."""
    if choice.continuous:
        if isinstance(spec, (list, tuple)):
            if len(spec) != 2:
                raise ConfigError(field, spec, "must be [low, high] or one number")
            lo, hi = spec
        else:
            lo = hi = spec
        for v in (lo, hi):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(field, spec, "must be finite numbers")
        lo, hi = float(lo), float(hi)
        if lo > hi:
            raise ConfigError(field, spec, "low must be <= high")
        if lo < choice.valid_low or hi > choice.valid_high:
            raise ConfigError(
                field,
                spec,
                f"must lie within [{choice.valid_low:g}, {choice.valid_high:g}]",
            )
        return dataclasses.replace(choice, low=rounded(lo), high=rounded(hi))
    items = list(spec) if isinstance(spec, (list, tuple)) else [spec]
    if not items:
        raise ConfigError(field, spec, "must not be empty")
    for v in items:
        if v not in choice.valid_values:
            raise ConfigError(field, v, f"must be one of {list(choice.valid_values)}")
    if len(set(items)) != len(items):
        raise ConfigError(field, spec, "must not repeat a value")
    return dataclasses.replace(choice, values=tuple(items))


def parse_choice_items(items: Sequence[str]) -> dict[str, object]:
    """``["name=lo:hi", "name=a,b", "name=value"]`` (``--choices``) as a mapping of specs."""
    out: dict[str, object] = {}
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise ConfigError("--choices", item, "must be name=low:high, name=a,b or name=value")
        name, _, text = (s.strip() for s in item.partition("="))
        if name in out:
            raise ConfigError("--choices", name, "is given twice")
        if ":" in text:
            parts = text.split(":")
            try:
                out[name] = [float(p) for p in parts]
            except ValueError:
                raise ConfigError(f"choices.{name}", text, "must be numbers low:high") from None
            continue
        values: list[object] = []
        for p in text.split(","):
            p = p.strip()
            try:
                values.append(float(p))
            except ValueError:
                values.append(p)
        out[name] = values if len(values) > 1 else values[0]
    return out


def load_space_file(path: str | Path) -> dict[str, object]:
    """The ``[choices]`` table of a ``--space`` TOML file (no other key is allowed)."""
    from ...io import read_toml

    data = read_toml(path, "--space")
    for k in data:
        if k != "choices":
            raise ConfigError(k, data[k], "unknown key of an audit space file; valid keys: choices")
    table = data.get("choices", {})
    if not isinstance(table, dict):
        raise ConfigError("choices", table, "must be a table")
    return dict(table)


def make_space(overrides: Mapping[str, object] | None = None) -> AuditSpace:
    """:data:`DEFAULT_CHOICES` with the explored values of some choices replaced.

    ``overrides`` maps a choice name to ``[low, high]`` or one number (continuous) or to a
    list of values or one value (discrete); see :func:`parse_choice_items`. An unknown name, a
    range outside the choice's valid values, an unknown value, an empty or repeated list is a
    :class:`~rotorsmc.errors.ConfigError` naming ``choices.<name>``.
    """
    overrides = dict(overrides or {})
    for name in overrides:
        if name not in CHOICE_NAMES:
            raise ConfigError("choices", name, f"unknown choice; valid: {list(CHOICE_NAMES)}")
    choices = tuple(
        _override(c, overrides[c.name], f"choices.{c.name}") if c.name in overrides else c
        for c in DEFAULT_CHOICES
    )
    return AuditSpace(choices)


def candidate_id(reading: Mapping) -> str:
    """First 16 hex digits of the SHA-256 of a simulated reading as canonical JSON."""
    text = json.dumps({k: reading[k] for k in sorted(reading)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -------------------------------------------------------------------- flying a reading


AUDIT_CONTROLLERS = ("pd", "ismc", "rc")
"""Table 3's rows, flown with the paper's gains (``rc``: the RC of eq 50-52)."""


def reading_disturbances(base, reading: Mapping):
    """The paper's disturbances (eq 49 and the text after it) under ``reading``.

    The terms are in the order of :func:`rotorsmc.disturbance.paper_disturbances`, so a
    reading at the paper's 2 Hz draws the same random values as the paper preset for a seed;
    the constant that makes the falling unipolar sawtooth comes last for the same reason.
    """
    from ...disturbance import Constant, Disturbances, Sawtooth, eq49_cosines, random_torques

    saw = reading["sawtooth"]
    amplitude = -1.2 if saw.endswith("falling") else 1.2
    terms = [
        *eq49_cosines(),
        Sawtooth("control_uz_bar", amplitude, 1.5, bipolar=saw.startswith("bipolar")),
        *random_torques(reading["random_torque"], float(reading["random_rate_hz"])),
    ]
    if saw == "unipolar_falling":  # 1.2 - 1.2 frac(1.5 t): from 1.2 down to 0
        terms.append(Constant("control_uz_bar", 1.2))
    d = base.disturbances
    return Disturbances(tuple(terms), scale=d.scale, seed=d.seed, label="custom")


def reading_scenario(base: Scenario, reading: Mapping, controller: str) -> Scenario:
    """``base`` (the paper scenario) flown under the simulated ``reading`` by ``controller``
    (one of :data:`AUDIT_CONTROLLERS`, with the paper's gains)."""
    from ...architecture import OuterLoop
    from ...controllers import ISMC, PD, RobustController

    wn, zeta = float(reading["outer_wn"]), float(reading["outer_zeta"])
    # to 12 digits, so that ωn = 0.8, ζ = 1 gives the file's k1 = 0.64 exactly (0.8² is not)
    kp, kd = float(f"{wn * wn:.12g}"), float(f"{2.0 * zeta * wn:.12g}")
    arch = dataclasses.replace(
        base.architecture if isinstance(base.architecture, OuterLoop) else OuterLoop(),
        k1=kp,
        k2=kd,
        k3=kp,
        k4=kd,
        angle_rate_reference=reading["angle_rate_reference"],
        virtual_thrust=reading["virtual_thrust"],
        filter_time_constant=float(reading["filter_tau"]),
    )
    ixz = abs(base.vehicle.Ixz) * (-1.0 if reading["ixz_sign"] == "negative" else 1.0)
    vehicle = dataclasses.replace(base.vehicle, Ixz=ixz, model=reading["plant"])
    x0 = base.initial_state
    if reading["initial_state_order"] == "pairs":
        x0 = PRINTED_INITIAL_STATE
    if controller == "pd":
        ctrl = PD()
    elif controller == "ismc":
        ctrl = ISMC()
    elif controller == "rc":
        ctrl = RobustController.paper(law=reading["rc_law"])
    else:
        raise ConfigError("controller", controller, f"must be one of {list(AUDIT_CONTROLLERS)}")
    return base.replace(
        architecture=arch,
        vehicle=vehicle,
        initial_state=x0,
        disturbances=reading_disturbances(base, reading),
        controller=ctrl,
    )
