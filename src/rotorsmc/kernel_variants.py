"""Compiled kernels holding only what a run uses, made by binding its parts, and disk-cached.

:mod:`rotorsmc.compiled.runner` and :mod:`rotorsmc.compiled.closed_loop` (with the term
functions of :mod:`rotorsmc.compiled.disturbances` and the law dispatcher of
:mod:`rotorsmc.compiled.laws`: :data:`TEMPLATE_MODULES`) are written as a template: every part
of a run is called through a module-level name, its *hook* (``builtin_law``,
``plant_accelerations``, ``ROTORS`` and the controller plug-in's hooks in the closed loop;
``reference_function``, ``reference_stages`` and the signal plug-ins' hooks in the runner; the
flags ``*_TERMS`` of ``compiled.disturbances`` and ``*_LAWS`` of ``compiled.laws``), each in
the module whose functions read it. As imported,
the hooks hold the general kernel's parts: every built-in kind, selected at run time by the
run's kind codes.

A kernel for one *composition* (:class:`Composition`: the controller, the plant model, the
reference, the disturbance kinds present, the plug-ins, the rotor stage on or off) is the
template's compiled functions made again over a copy of their globals in which each hook names
that run's part: ``builtin_law = controllers.pd_law``, ``ROTORS = False``, a user's
``law``... numba prunes the branches of a hook flag that is False before typing, and inlines
the one bound law, so the kernel compiles the run's code and nothing else. A built-in part and
a user's compiled part are bound the same way; the general kernel is the composition with
every kind (what the differential tests sweep, and what ``ROTORSMC_KERNEL=general`` selects).

Caching: each kernel's functions are cached by numba in a folder of their own,
``<cache root>/kernels/<key>/`` (:func:`cache_root`), stamped with the kernel's key: a hash of
the compiled sources it includes (``_numba_cache.closure_stamp`` of the template modules: the
modules they import, not the CLI, studies or loaders), of the composition, and of each
plug-in's code as it was imported (its file and the files it imports from its own folder). So
an edit of a compiled source or of a plug-in makes a new kernel, an unchanged one loads from
disk in a fresh process, and an edit of anything else recompiles nothing. A manifest beside
the cached code says what the kernel holds; :func:`cache_entries` and :func:`prune` read it
(``rotorsmc cache``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import sys
import threading
import time
import types
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from numba import njit
from numba.core.registry import CPUDispatcher

from . import controllers
from ._numba_cache import closure_stamp
from .compiled import closed_loop, layout, plant, run_model, runner, signals
from .compiled import disturbances as compiled_disturbances
from .compiled import laws as compiled_laws
from .errors import ConfigError
from .inputs import file_digest
from .plugins import (
    PluginController,
    PluginParts,
    PluginTerm,
    SubsystemController,
    class_attribute,
    is_compiled,
    plugin_parts,
    plugin_source_files,
    source_digest,
)

TEMPLATE_MODULES = (runner, closed_loop, compiled_disturbances, compiled_laws)
"""The modules whose compiled functions a kernel makes again with its hooks bound (the first is
the kernel's entry: the namespace :func:`build_kernel` returns)."""
POLICIES = ("specialised", "general")
"""``ROTORSMC_KERNEL``: a kernel per composition (default), or the general kernel for the runs
of built-in parts only (a run with a plug-in needs a kernel of its own either way, and gets
one of its composition)."""

_lock = threading.Lock()
_built: dict[str, ModuleType] = {}


def cache_root() -> Path:
    """rotorsmc's cache folder: ``$ROTORSMC_CACHE_DIR``, else ``$NUMBA_CACHE_DIR/rotorsmc``
    (numba's cache, where one was asked for), else ``$XDG_CACHE_HOME/rotorsmc``
    (``~/.cache/rotorsmc``)."""
    root = os.environ.get("ROTORSMC_CACHE_DIR")
    if root:
        return Path(root)
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        return Path(numba_dir) / "rotorsmc"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "rotorsmc"


def cache_dir() -> Path:
    """Where compiled kernels are cached (one folder per kernel key)."""
    return cache_root() / "kernels"


def policy() -> str:
    """The kernel policy of this process (``ROTORSMC_KERNEL``, default ``specialised``)."""
    value = os.environ.get("ROTORSMC_KERNEL", "specialised") or "specialised"
    if value not in POLICIES:
        raise ConfigError("ROTORSMC_KERNEL", value, f"must be one of {', '.join(POLICIES)}")
    return value


@dataclass(frozen=True)
class Composition:
    """What one kernel compiles: the kinds of each built-in role it can fly (``None``: every
    kind), the rotor stage on or off, and the plug-ins. A role of one kind binds that kind's
    function; a role of several binds the dispatcher, with the absent kinds' branches pruned
    where the role has flags (laws, disturbance terms)."""

    controllers: frozenset[int] | None = None  # layout.*_KIND
    plants: frozenset[int] | None = None  # layout.PAPER, RIGID_BODY
    references: frozenset[int] | None = None  # reference kinds
    terms: frozenset[int] | None = None  # disturbance kinds present
    rotors: bool = True  # the rotor stage compiled in
    plugins: PluginParts = PluginParts()
    sensing: bool = True  # the sensors and the estimator compiled in
    held: bool = True  # a digital controller's hold between its samples compiled in

    @property
    def general(self) -> bool:
        """Every built-in kind and no plug-in: the template module itself."""
        return (
            self.controllers is None
            and self.plants is None
            and self.references is None
            and self.terms is None
            and self.rotors
            and self.sensing
            and self.held
            and self.plugins.empty
        )

    def union(self, other: Composition) -> Composition:
        """A composition that flies the runs of both (same plug-ins)."""
        if other.plugins != self.plugins:
            raise ValueError("a kernel's runs share their plug-ins")

        def merge(a, b):
            return None if a is None or b is None else a | b

        return Composition(
            controllers=merge(self.controllers, other.controllers),
            plants=merge(self.plants, other.plants),
            references=merge(self.references, other.references),
            terms=merge(self.terms, other.terms),
            rotors=self.rotors or other.rotors,
            plugins=self.plugins,
            sensing=self.sensing or other.sensing,
            held=self.held or other.held,
        )

    def covers(self, other: Composition) -> bool:
        """Whether a kernel of this composition can fly the runs of ``other``."""

        def holds(a, b):
            return a is None or (b is not None and b <= a)

        return (
            self.plugins == other.plugins
            and holds(self.controllers, other.controllers)
            and holds(self.plants, other.plants)
            and holds(self.references, other.references)
            and holds(self.terms, other.terms)
            and (self.rotors or not other.rotors)
            and (self.sensing or not other.sensing)
            and (self.held or not other.held)
        )

    def describe(self) -> dict:
        """The composition in words (the kernel's manifest, ``rotorsmc cache info``)."""

        def names(table: dict, kinds):
            if kinds is None:
                return "every kind"
            return sorted(table.get(k, str(k)) for k in kinds)

        p = self.plugins
        law = [_class_name(p.controller)] if p.controller else names(_LAW_NAMES, self.controllers)
        ref = (
            [_class_name(p.reference)] if p.reference else names(_REFERENCE_NAMES, self.references)
        )
        return {
            "controller": law,
            "plant": names(_PLANT_NAMES, self.plants),
            "reference": ref,
            "disturbances": names(_TERM_NAMES, self.terms),
            "disturbance_plugins": [_class_name(c) for c in p.terms],
            "rotors": self.rotors,
            "sensing": self.sensing,
            "estimator": [_class_name(p.estimator)] if p.estimator else [],
            "digital_controller": self.held,
        }


_TERM_KIND_NAMES = {
    "cosine": layout.COSINE,
    "sawtooth": layout.SAWTOOTH,
    "random_hold": layout.RANDOM_HOLD,
    "constant": layout.CONSTANT,
    "pulse": layout.PULSE,
    "band_limited": layout.BAND_LIMITED,
    "tabulated": layout.TERM_TABULATED,
    "dryden": layout.DRYDEN,
}


_TERM_NAMES = {v: k for k, v in _TERM_KIND_NAMES.items()}
_LAW_NAMES = {v: k for k, v in controllers.CONTROLLER_KINDS.items()}
_PLANT_NAMES = {layout.PAPER: "paper", layout.RIGID_BODY: "rigid_body"}
_REFERENCE_NAMES = {
    layout.TABLE2: "table2",
    layout.HOVER: "hover",
    layout.STEP: "step",
    layout.CIRCLE: "circle",
    layout.LISSAJOUS: "lissajous",
    layout.REF_TABULATED: "tabulated",
}
"""The names :meth:`Composition.describe` gives the kinds (the manifests, ``rotorsmc cache``)."""


def _class_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def composition_of(scenario, kernel_policy: str | None = None) -> Composition:
    """The composition that flies ``scenario`` under ``kernel_policy`` (default: :func:`policy`)."""
    parts = plugin_parts(scenario)
    if (kernel_policy or policy()) == "general" and parts.empty:
        return Composition()
    ctrl = frozenset() if parts.controller else frozenset({int(scenario.controller.kind)})
    ref = frozenset() if parts.reference else frozenset({int(scenario.reference.kind)})
    kinds = frozenset(
        int(type(t).kind) for t in scenario.disturbances.terms if not isinstance(t, PluginTerm)
    )
    return Composition(
        controllers=ctrl,
        plants=frozenset({int(scenario.plant_vehicle.kind)}),
        references=ref,
        terms=kinds,
        rotors=scenario.rotors is not None,
        plugins=parts,
        sensing=not scenario.sensing.ideal,
        held=scenario.controller.hold_steps(scenario.step) > 0,
    )


def kernel_key(parts) -> str:
    """Hash naming the kernel of ``parts`` (a :class:`Composition`, a :class:`PluginParts` or
    a plug-in controller class): the compiled sources, the composition, the plug-ins' code."""
    if isinstance(parts, type):
        parts = PluginParts(controller=parts)
    comp = parts if isinstance(parts, Composition) else Composition(plugins=parts)
    digest = hashlib.sha256()
    for module in TEMPLATE_MODULES:
        digest.update(closure_stamp(module.__file__).encode())
    digest.update(json.dumps(comp.describe(), sort_keys=True).encode())
    p = comp.plugins
    roles = (("controller", p.controller), ("reference", p.reference), ("estimator", p.estimator))
    for role, cls in roles:
        digest.update(role.encode())
        if cls is not None:
            digest.update(_class_name(cls).encode())
            digest.update(source_digest(cls).encode())
    for cls in p.terms:
        digest.update(f"term {_class_name(cls)}".encode())
        digest.update(source_digest(cls).encode())
    return digest.hexdigest()[:20]


# ----------------------------------------------------------------------------- the hooks


def _controller_hooks(comp: Composition) -> tuple[dict, dict]:
    """(kernel hooks, controllers-module flags) of ``comp``'s controller."""
    cls = comp.plugins.controller
    if cls is None:
        kinds = comp.controllers
        if kinds is None:
            return {}, {}
        if len(kinds) == 1:
            return {"builtin_law": compiled_laws.LAW_FUNCTIONS[next(iter(kinds))]}, {}
        return {}, {flag: k in kinds for k, flag in compiled_laws.LAW_FLAGS.items()}
    subsystem = issubclass(cls, SubsystemController)
    start = class_attribute(cls, "start")
    update = class_attribute(cls, "update")
    law = class_attribute(cls, "law")
    if subsystem:
        return {
            "CONTROLLER_HOOK": run_model.SUBSYSTEM_PLUGIN,
            "subsystem_law": law,
            "subsystem_start": start if start is not None else closed_loop._no_subsystem_start,
            "subsystem_update": update if update is not None else closed_loop._no_subsystem_update,
        }, {}
    return {
        "CONTROLLER_HOOK": run_model.FULL_STATE_PLUGIN,
        "full_state_law": law,
        "full_state_start": start if start is not None else closed_loop._no_full_state_start,
        "full_state_update": update if update is not None else closed_loop._no_full_state_update,
    }, {}


def _reference_hooks(comp: Composition) -> dict:
    cls = comp.plugins.reference
    if cls is not None:
        return {
            "REFERENCE_HOOK": 1,
            "plugin_reference": class_attribute(cls, "signal"),
            "reference_rotation": signals.no_rotation,
        }
    if comp.references is None or len(comp.references) != 1:
        return {}  # every kind, or several: the dispatchers
    kind = next(iter(comp.references))
    staged = signals.REFERENCE_STAGE_FUNCTIONS.get(kind)
    return {
        "reference_function": signals.REFERENCE_FUNCTIONS[kind],
        "REFERENCE_STAGED": staged is not None,
        "reference_stages": staged if staged is not None else signals.reference_eval_stages,
        "reference_rotation": signals.REFERENCE_ROTATIONS.get(kind, signals.no_rotation),
    }


def _estimator_hooks(comp: Composition) -> dict:
    cls = comp.plugins.estimator
    if cls is None:
        return {}
    start = class_attribute(cls, "start")
    return {
        "ESTIMATOR_HOOK": 1,
        "plugin_estimate": class_attribute(cls, "estimate"),
        "plugin_estimator_start": start if start is not None else runner._no_plugin_estimator_start,
    }


def _plugin_disturbances(terms: tuple[type, ...]):
    """The plug-in terms' hook: row r (slot, channel, gain, params) adds gain x its signal.
    Written for up to a few classes as a chain of calls by slot (each a bound global)."""
    signals = tuple(class_attribute(cls, "signal") for cls in terms)
    source = [
        "def plugin_disturbances(t, rows, out, o):",
        "    for r in range(rows.shape[0]):",
        "        slot = int(rows[r, 0])",
        "        channel = int(rows[r, 1])",
        "        gain = rows[r, 2]",
        "        params = rows[r, 3:]",
    ]
    for k in range(len(signals)):
        kw = "if" if k == 0 else "elif"
        source += [
            f"        {kw} slot == {k}:",
            f"            out[o + channel] += gain * _term_{k}(t, params)",
        ]
    return "\n".join(source) + "\n", {f"_term_{k}": s for k, s in enumerate(signals)}


def _hooks(comp: Composition) -> dict[ModuleType, dict]:
    """The hooks of ``comp`` in each template module: a hook is bound in every template module
    that holds its name (``CONTROLLER_HOOK`` in the closed loop and in the runner)."""
    hooks, law_flags = _controller_hooks(comp)
    if comp.plants is not None and len(comp.plants) == 1:
        hooks["plant_accelerations"] = plant.PLANT_FUNCTIONS[next(iter(comp.plants))]
    hooks.update(_reference_hooks(comp))
    hooks.update(_estimator_hooks(comp))
    hooks["ROTORS"] = comp.rotors
    hooks["SENSING"] = comp.sensing
    hooks["HOLD"] = comp.held
    term_flags = {}
    if comp.terms is not None:
        for kind, flag in compiled_disturbances.TERM_FLAGS.items():
            term_flags[flag] = kind in comp.terms
    if comp.plugins.terms:
        text, names = _plugin_disturbances(comp.plugins.terms)
        hooks["DISTURBANCE_HOOK"] = 1
        hooks["plugin_disturbances"] = (text, names)  # made in the runner's globals
    hooks.update(term_flags)
    hooks.update(law_flags)
    out: dict[ModuleType, dict] = {m: {} for m in TEMPLATE_MODULES}
    for name, value in hooks.items():
        holders = [m for m in TEMPLATE_MODULES if name in vars(m)]
        if not holders:
            raise AssertionError(f"no template module has the hook {name!r}")
        for m in holders:
            out[m][name] = value
    return out


# ----------------------------------------------------------------------------- building


def _rebind(comp: Composition, key: str, folder: Path) -> ModuleType:
    """The template modules' compiled functions made again over globals with ``comp``'s hooks;
    returns the kernel namespace (a module named after the key)."""
    overrides = _hooks(comp)
    entry = TEMPLATE_MODULES[0]
    # Cached only in the kernel's own folder: numba's other locators would put every kernel's
    # copy of a function in one index beside the template, under one key (same code, same
    # signature), and load one composition's machine code for another. No writable folder:
    # no cache (the kernel compiles in every process).
    cacheable = _writable(folder)
    spaces: dict[ModuleType, dict] = {}
    made: dict[int, CPUDispatcher] = {}
    name = f"rotorsmc_kernel_{key}"
    # The runner and the closed loop always (every composition binds ROTORS); a module of
    # flags only where some are bound (the others' functions are shared as they are).
    modules = [m for m in TEMPLATE_MODULES if m in (runner, closed_loop) or overrides[m]]
    namespaces: dict[ModuleType, ModuleType] = {}
    for m in modules:
        # A real module in sys.modules: numba rebuilds a cached function's globals by
        # importing its module's name.
        copy_name = f"{name}_{m.__name__.rsplit('.', 1)[-1]}"
        namespace = ModuleType(copy_name, m.__doc__)
        space = namespace.__dict__
        space.update(vars(m))
        space.update(overrides[m])
        space["__name__"] = copy_name
        space["__spec__"] = None
        spaces[m] = space
        namespaces[m] = namespace
        sys.modules[copy_name] = namespace
    if comp.plugins.terms:
        text, names = overrides[entry]["plugin_disturbances"]
        space = spaces[entry]
        space.update(names)
        exec(compile(text, f"<rotorsmc kernel {key}: plug-in terms>", "exec"), space)  # noqa: S102
        # Inlined into run_one, whose cache entry holds it.
        space["plugin_disturbances"] = njit(error_model="numpy", inline="always")(
            space["plugin_disturbances"]
        )
    for m in modules:
        space = spaces[m]
        for attr, obj in vars(m).items():
            if not isinstance(obj, CPUDispatcher) or attr in overrides[m]:
                continue
            func = obj.py_func
            if func.__module__ != m.__name__:
                continue
            if id(obj) in made:
                space[attr] = made[id(obj)]
                continue
            copy = types.FunctionType(
                func.__code__, space, func.__name__, func.__defaults__, func.__closure__
            )
            copy.__qualname__ = func.__qualname__
            copy.__doc__ = func.__doc__
            copy.__kwdefaults__ = func.__kwdefaults__
            copy.__module__ = space["__name__"]
            copy._rotorsmc_kernel_key = key
            copy._rotorsmc_kernel_dir = str(folder)
            options = {k: v for k, v in obj.targetoptions.items() if k != "nopython"}
            made[id(obj)] = njit(cache=cacheable, **options)(copy)
            space[attr] = made[id(obj)]
    # Every name that held a template function, in any of the spaces, now holds its copy.
    for space in spaces.values():
        for attr, obj in list(space.items()):
            if id(obj) in made:
                space[attr] = made[id(obj)]
    module = namespaces[entry]
    module.composition = comp
    module.key = key
    return module


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe.{os.getpid()}.{threading.get_ident()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def _write_manifest(folder: Path, comp: Composition, key: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "manifest.json"
    files = {}
    for cls in comp.plugins.classes():
        for file in plugin_source_files(cls):
            files[str(file)] = file_digest(file)
    text = json.dumps(
        {
            "key": key,
            "composition": comp.describe(),
            "sources": {m.__name__: closure_stamp(m.__file__) for m in TEMPLATE_MODULES},
            "plugin_files": files,
        },
        indent=1,
        sort_keys=True,
    )
    if path.exists() and path.read_text(encoding="utf-8") == text:
        os.utime(path)  # last used
        return
    tmp = folder / f".manifest.{os.getpid()}.{threading.get_ident()}.tmp"
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _refuse_python(what: str, label: str, fn) -> None:
    if not is_compiled(fn):
        raise ConfigError(
            what,
            label,
            "is plain Python: decorate its function with @numba.njit for the compiled backend, "
            "or use backend='reference'",
        )


def _check_plugins(part, parts: PluginParts) -> None:
    if parts.controller is not None:
        ctrl = part.controller if hasattr(part, "disturbances") else part
        law, start = ctrl.law_function(), ctrl.start_function()
        update = class_attribute(type(ctrl), "update")
        if not is_compiled(law) or any(
            f is not None and not is_compiled(f) for f in (start, update)
        ):
            raise ConfigError(
                "controller",
                ctrl.label,
                "has a plain Python law (or start): decorate them with @numba.njit for the "
                "compiled backend, or use backend='reference'",
            )
    if parts.reference is not None:
        _refuse_python("reference", parts.reference.__name__, part.reference.signal_function())
    for cls in parts.terms:
        _refuse_python("disturbance", cls.__name__, class_attribute(cls, "signal"))
    if parts.estimator is not None:
        for what in ("estimate", "start"):
            fn = class_attribute(parts.estimator, what)
            if fn is not None:
                _refuse_python(f"sensing.estimator {parts.estimator.__name__}.{what}",
                               parts.estimator.__name__, fn)  # fmt: skip


def build_kernel(comp: Composition) -> ModuleType:
    """The kernel of ``comp`` (made once per process; its compiled code from the disk cache
    when an unchanged one was compiled before)."""
    if comp.general:
        return runner
    key = kernel_key(comp)
    with _lock:
        module = _built.get(key)
        if module is not None:
            return module
        folder = cache_dir() / key
        if _writable(folder):
            _write_manifest(folder, comp, key)
        module = _rebind(comp, key, folder)
        _built[key] = module
    prune(keep=key)
    return module


_scopes: list[Composition] = []


def _unions(comps) -> dict[PluginParts, Composition]:
    """One composition per set of plug-ins: the union of those in ``comps``."""
    merged: dict[PluginParts, Composition] = {}
    for c in comps:
        merged[c.plugins] = merged[c.plugins].union(c) if c.plugins in merged else c
    return merged


@contextlib.contextmanager
def shared_kernel(scenarios, kernel_policy: str | None = None):
    """Within the block, every run whose parts one of ``scenarios``' kernels covers flies that
    kernel: a study's single runs and batches share one compile (per set of plug-ins) instead
    of one per composition."""
    merged = _unions([composition_of(sc, kernel_policy) for sc in scenarios])
    with _lock:
        _scopes.extend(merged.values())
    try:
        yield
    finally:
        with _lock:
            for c in merged.values():
                _scopes.remove(c)


def _scoped(comp: Composition) -> Composition:
    with _lock:
        for scope in reversed(_scopes):
            if scope.covers(comp):
                return scope
    return comp


def kernels_for(scenarios, kernel_policy: str | None = None) -> list[ModuleType]:
    """One kernel per scenario, shared: the runs with the same plug-ins fly one kernel that
    holds the union of their compositions (a batch, a study: one compile, not one per
    composition)."""
    comps = []
    for sc in scenarios:
        _check_plugins(sc, plugin_parts(sc))
        comps.append(composition_of(sc, kernel_policy))
    built = {parts: build_kernel(_scoped(c)) for parts, c in _unions(comps).items()}
    return [built[c.plugins] for c in comps]


def kernel_for(part, kernel_policy: str | None = None) -> ModuleType:
    """The kernel module that flies a scenario (or a lone plug-in controller)."""
    if hasattr(part, "disturbances"):
        parts = plugin_parts(part)
        _check_plugins(part, parts)
        return build_kernel(_scoped(composition_of(part, kernel_policy)))
    parts = PluginParts(controller=type(part) if isinstance(part, PluginController) else None)
    _check_plugins(part, parts)
    return build_kernel(Composition(plugins=parts))


# ----------------------------------------------------------------------------- the cache


@dataclass(frozen=True)
class CacheEntry:
    """One cached kernel: its folder, size and whether any source can still reach it."""

    key: str
    path: Path
    size_bytes: int
    last_used: float  # POSIX time of its manifest
    composition: dict
    stale: bool
    why: str  # what made it stale ("" if not)


def _entry(folder: Path) -> CacheEntry:
    size = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    manifest = folder / "manifest.json"
    try:
        data = json.loads(manifest.read_text(encoding="utf-8"))
        used = manifest.stat().st_mtime
    except (OSError, ValueError):
        return CacheEntry(folder.name, folder, size, 0.0, {}, True, "no readable manifest")
    why = ""
    sources = data.get("sources", {})
    for m in TEMPLATE_MODULES:
        if sources.get(m.__name__) != closure_stamp(m.__file__):
            why = "compiled from another version of rotorsmc's sources"
            break
    if not why:
        for file, digest in data.get("plugin_files", {}).items():
            if file_digest(Path(file)) != digest:
                why = f"plug-in file {file} changed or is gone"
                break
    return CacheEntry(folder.name, folder, size, used, data.get("composition", {}), bool(why), why)


def cache_entries() -> list[CacheEntry]:
    """The kernels in :func:`cache_dir`, most recently used first."""
    root = cache_dir()
    if not root.is_dir():
        return []
    entries = [_entry(p) for p in root.iterdir() if p.is_dir()]
    return sorted(entries, key=lambda e: -e.last_used)


PRUNE_AFTER_S = 3600.0
"""A stale kernel (one the current sources can no longer reach) unused this long (s) is removed
when another kernel is made; the hour spares a second installation sharing the cache."""


def prune(keep: str | None = None, older_than_s: float = PRUNE_AFTER_S) -> list[CacheEntry]:
    """Remove the stale kernels (no source can reach them any more) unused for
    ``older_than_s`` seconds; returns what was removed. The kernel ``keep`` stays."""
    removed = []
    now = time.time()
    for entry in cache_entries():
        if entry.key == keep or not entry.stale or now - entry.last_used < older_than_s:
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        removed.append(entry)
    return removed


def clear(stale_only: bool = False) -> list[CacheEntry]:
    """Remove every cached kernel (or only the stale ones); returns what was removed."""
    removed = []
    for entry in cache_entries():
        if stale_only and not entry.stale:
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        removed.append(entry)
    with _lock:
        if not stale_only:
            _built.clear()
    return removed
