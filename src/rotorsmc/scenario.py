"""Scenarios: one closed-loop experiment, loaded from TOML and validated on load.

A scenario file has the sections ``[simulation]``, ``[vehicle]``, ``[uncertainty]``,
``[initial_state]``, ``[reference]``, ``[controller]``, ``[architecture]``, ``[disturbances]``,
``[rotors]``, ``[sensing]`` and ``[design]``; every key, with its type, unit, default and valid
values, is the data of :func:`rotorsmc.schema.scenario_schema`, from which
``docs/scenarios.md`` is generated.
Unknown keys are errors that list the valid keys; every error names the field by its path as
written in the file, and its value (:class:`rotorsmc.errors.ConfigError`). The paper's
Section V scenario ships as ``scenarios/paper.toml`` and as :func:`paper_scenario`.

Controllers are also named by preset (:func:`controller_from_name`,
:meth:`Scenario.with_controller`): a small registry from name to a factory
``Callable[[Scenario], Controller]`` (:func:`register_controller_preset`). This module
registers ``pd``, ``ismc``, ``rc`` and ``rc-paper``; :mod:`rotorsmc.design.pipeline` registers
``rc-designed`` when it is imported (``import rotorsmc`` does), so this module does not
import the design pipeline.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, KeysView
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .architecture import OuterLoop
from .controllers import ISMC, PD, Controller, RobustController
from .conventions import N_PLANT, STATE_NAMES
from .disturbance import RANDOM_READINGS, TERM_TYPES, Disturbances, paper_disturbances
from .errors import ConfigError
from .integrator import get_integrator
from .reference import REFERENCES, Reference
from .sensing import SENSOR_GROUPS, Sensing, sensing_from_dict
from .validation import under as _under
from .vehicle import Vehicle

ControllerFactory = Callable[["Scenario"], Controller]
"""A controller preset: builds the controller that flies a given scenario (it may read the
scenario, as ``rc-designed`` does to design its gains, or ignore it)."""

_CONTROLLER_PRESETS: dict[str, ControllerFactory] = {}

CONTROLLER_NAMES: KeysView[str] = _CONTROLLER_PRESETS.keys()
"""The registered controller preset names in registration order, a live read-only view:
``pd``, ``ismc``, ``rc`` (= ``rc-paper``), ``rc-paper``, ``rc-designed``, then any preset
added with :func:`register_controller_preset`."""


@dataclass(frozen=True)
class Uncertainty:
    """Relative parameter errors of the true plant against the nominal model.

    ``mass`` and ``inertia`` are fractions (0.1 = the plant is 10 % heavier than the
    controllers believe); the controllers always use the nominal vehicle.
    """

    mass: float = 0.0
    inertia: float = 0.0

    def __post_init__(self) -> None:
        for f in ("mass", "inertia"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"uncertainty.{f}", v, "must be a finite number")
            if v <= -1.0:
                raise ConfigError(f"uncertainty.{f}", v, "must be > -1 (a relative error)")


@dataclass(frozen=True)
class Scenario:
    """A closed-loop experiment.

    Parameters
    ----------
    duration, step
        Simulated time and fixed integration step, s. ``duration`` must be a whole number of
        steps (integer step index, t = k h).
    integrator
        ``bs3`` (Bogacki-Shampine, default), ``rk4`` or ``euler``.
    log_every
        Log every n-th step (1 = all, 0 = metrics only).
    vehicle
        The nominal vehicle (what the controllers know).
    uncertainty
        Relative errors of the true plant.
    initial_state
        Plant state x̄0 in the paper order (conventions), SI units.
    reference, controller, architecture, disturbances
        See :mod:`rotorsmc.reference`, :mod:`rotorsmc.controllers`,
        :mod:`rotorsmc.architecture`, :mod:`rotorsmc.disturbance`.
    rotors
        ``None`` (ideal actuators, the paper) or a :class:`rotorsmc.rotors.config.RotorConfig`.
    sensing
        What the controllers see (:class:`rotorsmc.sensing.Sensing`; the default, ``ideal``,
        is the true state, continuously, as in the paper).
    design
        Options of the ``rc-designed`` preset (:class:`rotorsmc.design.options.DesignOptions`,
        the file's ``[design]`` table), or ``None`` for the defaults.
    """

    name: str = "custom"
    duration: float = 100.0
    step: float = 0.001
    integrator: str = "bs3"
    log_every: int = 1
    vehicle: Vehicle = field(default_factory=Vehicle)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    initial_state: tuple[float, ...] = (0.0,) * N_PLANT
    reference: Reference = field(default_factory=lambda: REFERENCES["hover"]())
    controller: Controller = field(default_factory=PD)
    architecture: OuterLoop = field(default_factory=OuterLoop)
    disturbances: Disturbances = field(default_factory=Disturbances)
    rotors: object | None = None
    design: object | None = None
    sensing: Sensing = field(default_factory=Sensing)

    def __post_init__(self) -> None:
        for f in ("duration", "step"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"simulation.{f}", v, "must be a finite number of seconds")
            object.__setattr__(self, f, float(v))
        if self.step <= 0:
            raise ConfigError("simulation.step", self.step, "must be > 0 s")
        if self.duration <= 0:
            raise ConfigError("simulation.duration", self.duration, "must be > 0 s")
        n = round(self.duration / self.step)
        if n < 1 or abs(n * self.step - self.duration) > 1e-9 * max(self.duration, 1.0):
            raise ConfigError(
                "simulation.duration",
                self.duration,
                f"must be a whole number of steps of {self.step} s",
            )
        get_integrator(self.integrator)
        if isinstance(self.log_every, bool) or not isinstance(self.log_every, int):
            raise ConfigError("simulation.log_every", self.log_every, "must be an integer")
        if self.log_every < 0:
            raise ConfigError("simulation.log_every", self.log_every, "must be >= 0")
        x0 = tuple(self.initial_state)
        if len(x0) != N_PLANT:
            raise ConfigError("initial_state", x0, f"must have {N_PLANT} entries")
        for i, v in enumerate(x0):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"initial_state.{STATE_NAMES[i]}", v, "must be a finite number")
        object.__setattr__(self, "initial_state", tuple(float(v) for v in x0))
        if not isinstance(self.sensing, Sensing):
            raise ConfigError("sensing", self.sensing, "must be a rotorsmc.sensing.Sensing")
        self.sensing.check(self.step)
        if isinstance(self.controller, Controller):
            self.controller.hold_steps(self.step)  # a sample period of whole steps

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.step)

    @property
    def plant_vehicle(self) -> Vehicle:
        """The true plant: the nominal vehicle with the relative errors applied."""
        u = self.uncertainty
        if u.mass == 0.0 and u.inertia == 0.0:
            return self.vehicle
        return self.vehicle.scaled(1.0 + u.mass, 1.0 + u.inertia)

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_controller(self, name: str) -> Scenario:
        """A copy flown by the named controller preset (see :data:`CONTROLLER_NAMES`)."""
        return self.replace(controller=controller_from_name(name, self))


# ----------------------------------------------------------------------- controller presets


def _same_function(a: object, b: object) -> bool:
    """``a`` is ``b``, or the same module-level function defined again (a module reloaded);
    lambdas and nested functions are never taken for one another."""
    if a is b:
        return True
    key_a = (getattr(a, "__module__", None), getattr(a, "__qualname__", None))
    key_b = (getattr(b, "__module__", None), getattr(b, "__qualname__", None))
    return None not in key_a and "<" not in key_a[1] and key_a == key_b


def register_controller_preset(
    name: str, factory: ControllerFactory, *, replace: bool = False
) -> None:
    """Register the controller preset ``name``: ``factory(scenario)`` builds its controller.

    The name is then known to :func:`controller_from_name`, :meth:`Scenario.with_controller`
    (so ``rotorsmc simulate --controller NAME``) and :data:`CONTROLLER_NAMES` (so a sweep's
    ``controller`` axis). The factory is called every time the preset is asked for, with the
    scenario it will fly (the default :class:`Scenario` when :func:`controller_from_name` is
    given none), and must return a :class:`~rotorsmc.controllers.Controller` the simulators
    know (PD, ISMC or RobustController; any other is refused when a run is laid out).

    Parameters
    ----------
    name : str
        Non-empty, without surrounding blanks, e.g. ``"rc-designed"``.
    factory : callable
        ``factory(scenario: Scenario) -> Controller``.
    replace : bool
        Allow replacing a preset already registered under ``name`` by another factory.
        Registering the same function again (e.g. after a module reload) is always allowed.

    Raises
    ------
    ConfigError
        If the name is not a non-empty string, the factory is not callable, or the name is
        taken and ``replace`` is false.

    Examples
    --------
    A plug-in preset, then flown by name::

        soft = {s: (1.0, 0.5) for s in ("z", "phi", "theta", "psi")}
        register_controller_preset("pd-soft", lambda scenario: PD(soft))
        rotorsmc.paper_scenario("pd-soft").controller  # PD(gains=soft)
    """
    if not isinstance(name, str) or not name or name != name.strip():
        raise ConfigError("controller preset", name, "must be a non-empty name without blanks")
    if not callable(factory):
        raise ConfigError(f"controller preset {name!r}", factory, "must be a callable")
    old = _CONTROLLER_PRESETS.get(name)
    if old is not None and not replace and not _same_function(old, factory):
        raise ConfigError(
            "controller preset", name, "is already registered (pass replace=True to replace it)"
        )
    _CONTROLLER_PRESETS[name] = factory


def controller_from_name(name: str, scenario: Scenario | None = None) -> Controller:
    """The controller of the preset ``name`` for ``scenario`` (default: ``Scenario()``).

    The presets are those of :data:`CONTROLLER_NAMES`: ``pd``, ``ismc``, ``rc`` (= ``rc-paper``,
    the paper's gains), ``rc-designed`` (designed for ``scenario`` by
    :func:`rotorsmc.design.pipeline.designed_rc`) and any added by
    :func:`register_controller_preset`.
    """
    factory = _CONTROLLER_PRESETS.get(name) if isinstance(name, str) else None
    if factory is None and isinstance(name, str) and (":" in name or name.endswith(".py")):
        return plugin_controller(name, scenario)  # FILE.py alone: how to name its class
    if factory is None:
        raise ConfigError(
            "controller", name, f"unknown controller; valid: {list(CONTROLLER_NAMES)}"
        )
    controller = factory(scenario if scenario is not None else Scenario())
    if not isinstance(controller, Controller):
        raise ConfigError(
            "controller",
            name,
            f"the preset built a {type(controller).__name__}, not a rotorsmc Controller",
        )
    return controller


def plugin_controller(spec: str, scenario: Scenario | None = None, params: dict | None = None):
    """The plug-in controller named ``spec`` (``"file.py:Name"`` relative to the working
    directory, or ``"module:Name"``), with its default parameters unless ``params``, checked
    against ``scenario``'s nominal vehicle (docs/extending.md)."""
    from .plugins import load_attribute, make_controller

    controller = make_controller(load_attribute(spec, None, field="controller"), params)
    controller.check((scenario if scenario is not None else Scenario()).vehicle)
    return controller


def _pd_preset(scenario: Scenario) -> Controller:
    return PD()


def _ismc_preset(scenario: Scenario) -> Controller:
    return ISMC()


def _paper_rc_preset(scenario: Scenario) -> Controller:
    return RobustController.paper()


register_controller_preset("pd", _pd_preset)
register_controller_preset("ismc", _ismc_preset)
register_controller_preset("rc", _paper_rc_preset)
register_controller_preset("rc-paper", _paper_rc_preset)


# ----------------------------------------------------------------------------- TOML loading
#
# The file format is the data of rotorsmc.schema (docs/scenarios.md is generated from it): each
# table is checked against it (a table, no unknown keys, required keys, value types), then the
# parameter dataclasses check ranges. Errors name the field as written in the file.


def _schema():
    import sys

    from .schema import scenario_schema  # on first use: it describes this module's classes

    return scenario_schema(sys.modules[__name__])


def _checked(path: str, table: object, variant: str = "", *, at: str | None = None) -> dict:
    """``table`` checked against section ``path`` (and ``variant``) of the scenario schema."""
    return _schema().check(path, table, variant, at=at)


def _without(table: dict, key: str) -> dict:
    return {k: v for k, v in table.items() if k != key}


def _initial_state(table: dict) -> tuple[float, ...]:
    _checked("initial_state", table)
    return tuple(table.get(n, 0.0) for n in STATE_NAMES)


def _reference(table: dict, base_dir: Path | None = None) -> Reference:
    kind = _schema().variant("reference", table)
    kw = _without(_checked("reference", table, kind), "kind")
    if kind == "plugin":
        from .plugins import ReferenceSignal, load_attribute, make_signal

        cls = load_attribute(f"{kw['path']}:{kw['name']}", base_dir, field="reference.path")
        return make_signal(cls, kw.get("params"), ReferenceSignal, "reference")
    return REFERENCES[kind](**kw)


def _disturbances(table: dict, base_dir: Path | None = None) -> Disturbances:
    _checked("disturbances", table)
    preset = table.get("preset", "none")
    scale = table.get("scale", 1.0)
    seed = table.get("seed", 0)
    reading = table.get("random_reading", RANDOM_READINGS[0])
    if reading not in RANDOM_READINGS:
        raise ConfigError(
            "disturbances.random_reading", reading, f"must be one of {list(RANDOM_READINGS)}"
        )
    if preset == "paper":
        base = paper_disturbances(
            reading, bipolar_sawtooth=table.get("bipolar_sawtooth", True), scale=scale, seed=seed
        )
        terms = list(base.terms)
    elif preset == "none":
        terms = []
    else:
        raise ConfigError("disturbances.preset", preset, "must be 'paper' or 'none'")
    for i, term in enumerate(table.get("terms", [])):
        f = f"disturbances.terms[{i}]"
        ttype = _schema().variant("disturbances.terms", term, at=f)
        kw = _without(_checked("disturbances.terms", term, ttype, at=f), "type")
        if ttype == "plugin":
            from .plugins import DisturbanceSignal, PluginTerm, load_attribute, make_signal

            cls = load_attribute(f"{kw['path']}:{kw['name']}", base_dir, field=f"{f}.path")
            signal = make_signal(cls, kw.get("params"), DisturbanceSignal, f)
            with _under(f, "disturbance"):
                terms.append(PluginTerm(signal, kw["channel"], kw.get("unit")))
            continue
        with _under(f, "disturbance"):  # a term names its fields disturbance.<key>
            terms.append(TERM_TYPES[ttype](**kw))
    label = f"paper-{reading}" if preset == "paper" else "custom"
    n_preset = len(base.terms) if preset == "paper" else 0
    return Disturbances(tuple(terms), scale=scale, seed=seed, label=label, preset_terms=n_preset)


def _plugin_estimator(table: dict, base_dir: Path | None):
    """A ``[sensing.estimator] kind = "plugin"`` table's StateEstimator."""
    from .plugins import StateEstimator, load_attribute, make_signal

    field = "sensing.estimator"
    cls = load_attribute(f"{table['path']}:{table['name']}", base_dir, field=f"{field}.path")
    return make_signal(cls, table.get("params"), StateEstimator, field)


def _rc_subsystems(base: RobustController, subs: dict | None) -> dict:
    new_subs = dict(base.subsystems)
    for s, v in (subs or {}).items():
        f = f"controller.subsystems.{s}"
        if s not in new_subs:
            raise ConfigError(f, v, f"unknown subsystem; valid keys: {list(new_subs)}")
        _checked("controller.subsystems.<s>", v, at=f)
        with _under(f, "controller"):  # RCSubsystem names its fields controller.<key>
            new_subs[s] = dataclasses.replace(new_subs[s], **v)
    return new_subs


def _controller(table: dict, partial: Scenario, base_dir: Path | None = None) -> Controller:
    kind = _schema().variant("controller", table)
    kw = _without(_checked("controller", table, kind), "kind")
    if kind == "plugin":
        from .plugins import load_attribute, make_controller

        spec = f"{kw['path']}:{kw['name']}"
        cls = load_attribute(spec, base_dir, field="controller.path")
        controller = make_controller(cls, kw.get("params"), field="controller")
        controller.check(partial.vehicle)
        return controller
    if kind == "pd":
        return PD(**kw)
    if kind == "ismc":
        gains = kw.pop("gains", None)
        return ISMC(pd=PD(gains) if gains is not None else PD(), **kw)
    preset = kw.pop("preset", "paper")
    if preset == "paper":
        base = RobustController.paper()
    elif preset == "designed":
        base = controller_from_name("rc-designed", partial)  # registered by design.preset
        if not isinstance(base, RobustController):
            raise ConfigError(
                "controller.preset", preset, "the 'rc-designed' preset must build an RC"
            )
    else:
        raise ConfigError("controller.preset", preset, "must be 'paper' or 'designed'")
    subsystems = _rc_subsystems(base, kw.pop("subsystems", None))
    opts = dict(law=base.law, switching=base.switching, boundary_layer=base.boundary_layer)
    opts.update(kw)
    return RobustController(subsystems=subsystems, preset=preset, **opts)


def scenario_from_dict(data: dict, *, source: str = "<dict>") -> Scenario:
    """Build and validate a scenario from a parsed TOML document (format: docs/scenarios.md)."""
    _checked("", data)
    sim = _checked("simulation", data.get("simulation", {}))
    kw: dict = {"name": data.get("name", Path(source).stem)}
    kw.update(sim)
    if "vehicle" in data:
        kw["vehicle"] = Vehicle(**_checked("vehicle", data["vehicle"]))
    if "uncertainty" in data:
        kw["uncertainty"] = Uncertainty(**_checked("uncertainty", data["uncertainty"]))
    if "initial_state" in data:
        kw["initial_state"] = _initial_state(data["initial_state"])
    base_dir = Path(source).parent if source != "<dict>" else None
    if "reference" in data:
        kw["reference"] = _reference(data["reference"], base_dir)
    if "architecture" in data:
        kw["architecture"] = OuterLoop(**_checked("architecture", data["architecture"]))
    if "disturbances" in data:
        kw["disturbances"] = _disturbances(data["disturbances"], base_dir)
    if "rotors" in data:
        from .rotors.config import rotor_config_from_dict

        rotors = _checked("rotors", data["rotors"])
        if isinstance(rotors.get("failure"), dict):
            _checked("rotors.failure", rotors["failure"])
        kw["rotors"] = rotor_config_from_dict(rotors)
    if "sensing" in data:
        table = _checked("sensing", data["sensing"])
        for g in SENSOR_GROUPS:
            if g in table:
                _checked("sensing.<sensor>", table[g], at=f"sensing.{g}")
        estimator = None
        if "estimator" in table:
            kind = _schema().variant("sensing.estimator", table["estimator"])
            est = _checked("sensing.estimator", table["estimator"], kind)
            if kind == "plugin":
                estimator = _plugin_estimator(est, base_dir)
        kw["sensing"] = sensing_from_dict(table, estimator)
    if "design" in data:
        from .design.options import DesignOptions

        kw["design"] = DesignOptions.from_dict(_checked("design", data["design"]))
    partial = Scenario(**kw)
    if "controller" in data:
        return partial.replace(controller=_controller(data["controller"], partial, base_dir))
    return partial


def plugin_fields(document: dict) -> list[tuple[str, str]]:
    """``(field, "path:name")`` of every plug-in a parsed scenario document names (its
    controller, reference, disturbance terms and estimator of kind/type ``plugin``): the files
    whose code runs when the scenario loads."""
    found = []

    def named(table: object, key: str, field: str) -> None:
        if isinstance(table, dict) and table.get(key) == "plugin":
            found.append((f"{field}.path", f"{table.get('path')}:{table.get('name')}"))

    named(document.get("controller"), "kind", "controller")
    named(document.get("reference"), "kind", "reference")
    sensing = document.get("sensing")
    if isinstance(sensing, dict):
        named(sensing.get("estimator"), "kind", "sensing.estimator")
    dist = document.get("disturbances")
    terms = dist.get("terms", []) if isinstance(dist, dict) else []
    for i, term in enumerate(terms if isinstance(terms, list) else []):
        named(term, "type", f"disturbances.terms[{i}]")
    return found


def refuse_plugins(where: str, spec: str) -> ConfigError:
    """The one line for a plug-in named where plug-ins are switched off (``--no-plugins``)."""
    return ConfigError(
        where,
        spec,
        "names a plug-in, whose file's code would run on loading; refused with --no-plugins "
        "(allow_plugins=False): read that file first, then run without --no-plugins",
    )


def load_scenario(path: str | Path, *, allow_plugins: bool = True) -> Scenario:
    """Read and validate a scenario TOML file.

    A scenario that names a plug-in (a controller, reference or disturbance term of kind
    ``plugin``) runs that plug-in file's code when it loads, as an import does; with
    ``allow_plugins=False`` such a file is refused (one ConfigError naming the field) before
    anything is imported: for flying a scenario someone sent you.
    """
    from .io import read_toml
    from .tabulated import resolve_data_paths

    document = resolve_data_paths(read_toml(path, "scenario"), Path(path).parent)
    if not allow_plugins:
        for where, spec in plugin_fields(document):
            raise refuse_plugins(where, spec)
    return scenario_from_dict(document, source=str(path))


def paper_scenario_path() -> Path:
    """Path of the shipped paper scenario (Section V)."""
    return Path(str(resources.files("rotorsmc") / "data" / "paper.toml"))


def paper_scenario(controller: str = "pd") -> Scenario:
    """The paper's Section V scenario flown by ``controller``."""
    return load_scenario(paper_scenario_path()).with_controller(controller)
