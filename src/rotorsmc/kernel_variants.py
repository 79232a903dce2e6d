"""Compiled kernels specialised to a plug-in controller, generated and disk-cached.

numba caches a function only with its own module's source stamp, and it cannot cache a
function that takes another compiled function as an argument across processes. So for a
plug-in with a compiled law, rotorsmc writes a copy of :mod:`rotorsmc.kernel` whose plug-in
hook block binds the plug-in's ``law`` and ``start`` as module globals (the only difference),
imports it, and lets numba compile and cache it like any module. The copy's file name carries
a hash of the kernel's source, of the whole rotorsmc package and of the file that defines the
plug-in, so an edit of either compiles a new kernel and an unchanged one loads from numba's
cache in a fresh process.

Where: ``$ROTORSMC_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rotorsmc`` (``~/.cache/rotorsmc``),
under ``kernels/``; numba's cache of each copy lives in its ``__pycache__``. Only what the
plug-in's own file holds is hashed: a plug-in that imports compiled helpers from another of
the user's files must be re-saved (or the cache cleared) after an edit of those helpers.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from . import kernel
from ._numba_cache import PACKAGE_ROOT, source_stamp
from .errors import ConfigError
from .plugins import (
    PluginController,
    PluginTerm,
    ReferenceSignal,
    SubsystemController,
    class_attribute,
    is_compiled,
    source_digest,
)

HOOK_BEGIN = "# >>> plug-in hook"
HOOK_END = "# <<< plug-in hook"
_lock = threading.Lock()
_loaded: dict[str, ModuleType] = {}


def cache_dir() -> Path:
    """Where generated kernels are written (module docstring)."""
    root = os.environ.get("ROTORSMC_CACHE_DIR")
    if root:
        return Path(root) / "kernels"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "rotorsmc" / "kernels"


def _kernel_source() -> str:
    return Path(kernel.__file__).read_text(encoding="utf-8")


@dataclass(frozen=True)
class PluginParts:
    """The plug-in classes a run needs in its kernel: a controller, a reference and the
    disturbance signals (each at most once; the terms' slot is their index here)."""

    controller: type | None = None
    reference: type | None = None
    terms: tuple[type, ...] = ()

    @property
    def empty(self) -> bool:
        return self.controller is None and self.reference is None and not self.terms

    def classes(self) -> tuple[type, ...]:
        return tuple(c for c in (self.controller, self.reference, *self.terms) if c is not None)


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
    return PluginParts(controller, reference, tuple(terms))


def _resolve_line(name: str, cls: type) -> str:
    # By module name only: the plug-in's path differs between processes (relative or absolute
    # on the command line, a Dask worker's uploaded copy), and a text that changed with it
    # would rewrite the file, whose mtime is numba's cache stamp: every process would compile.
    return f"{name} = _resolve_class({cls.__module__!r}, {cls.__qualname__!r})"


def _hook(parts: PluginParts) -> str:
    """The generated kernel's hook block: the plug-ins bound as module globals."""
    names = ", ".join(f"{c.__module__}:{c.__qualname__}" for c in parts.classes())
    lines = [
        f"{HOOK_BEGIN} (generated for {names})",
        "from rotorsmc.plugins import resolve_class as _resolve_class",
    ]
    cls = parts.controller
    subsystem = cls is not None and issubclass(cls, SubsystemController)
    full = cls is not None and not subsystem
    start = cls is not None and class_attribute(cls, "start") is not None
    update = cls is not None and class_attribute(cls, "update") is not None
    if cls is not None:
        lines.append(_resolve_line("_controller", cls))
    mode = "SUBSYSTEM_PLUGIN" if subsystem else ("FULL_STATE_PLUGIN" if full else "BUILTIN_LAWS")
    lines += [
        f"CONTROLLER_HOOK = {mode}",
        f"subsystem_law = {'_controller.law' if subsystem else '_no_subsystem_law'}",
        "subsystem_start = "
        + ("_controller.start" if subsystem and start else "_no_subsystem_start"),
        f"full_state_law = {'_controller.law' if full else '_no_full_state_law'}",
        "full_state_start = " + ("_controller.start" if full and start else "_no_full_state_start"),
        "subsystem_update = "
        + ("_controller.update" if subsystem and update else "_no_subsystem_update"),
        "full_state_update = "
        + ("_controller.update" if full and update else "_no_full_state_update"),
    ]
    if parts.reference is not None:
        lines += [
            _resolve_line("_reference", parts.reference),
            "REFERENCE_HOOK = 1",
            "plugin_reference = _reference.signal",
        ]
    else:
        lines += ["REFERENCE_HOOK = 0", "plugin_reference = _no_plugin_reference"]
    if parts.terms:
        for k, term in enumerate(parts.terms):
            lines.append(_resolve_line(f"_term_class_{k}", term))
            lines.append(f"_term_{k} = _term_class_{k}.signal")
        lines += [
            "DISTURBANCE_HOOK = 1",
            "",
            "",
            '@njit(cache=True, error_model="numpy", inline="always")',
            "def plugin_disturbances(t, rows, out, o):",
            '    """Each plug-in term (slot, channel, gain, params) adds gain x its signal."""',
            "    for r in range(rows.shape[0]):",
            "        slot = int(rows[r, 0])",
            "        channel = int(rows[r, 1])",
            "        gain = rows[r, 2]",
            "        params = rows[r, 3:]",
        ]
        for k in range(len(parts.terms)):
            kw = "if" if k == 0 else "elif"
            lines += [
                f"        {kw} slot == {k}:",
                f"            out[o + channel] += gain * _term_{k}(t, params)",
            ]
        lines.append("")
    else:
        lines += ["DISTURBANCE_HOOK = 0", "plugin_disturbances = _no_plugin_disturbances"]
    lines.append(HOOK_END)
    return "\n".join(lines)


def generated_source(parts) -> str:
    """The text of the kernel specialised to the plug-ins ``parts`` (a PluginParts, or one
    plug-in controller class)."""
    if isinstance(parts, type):
        parts = PluginParts(controller=parts)
    text = _kernel_source()
    begin, end = text.index(HOOK_BEGIN), text.index(HOOK_END)
    end = text.index("\n", end) + 1
    text = text[:begin] + _hook(parts) + "\n" + text[end:]
    # The copy lives outside the package: its relative imports become absolute.
    text = "\n".join(
        "from rotorsmc." + line[len("from .") :] if line.startswith("from .") else line
        for line in text.splitlines()
    )
    names = ", ".join(f"{c.__module__}:{c.__qualname__}" for c in parts.classes())
    header = (
        "# Generated by rotorsmc.kernel_variants from rotorsmc/kernel.py for the plug-ins\n"
        f"# {names}. Do not edit: a change of either writes a new copy under another name.\n"
    )
    return header + text + "\n"


def kernel_key(parts) -> str:
    """Hash naming the generated kernel of ``parts`` (module docstring)."""
    if isinstance(parts, type):
        parts = PluginParts(controller=parts)
    digest = hashlib.sha256()
    digest.update(source_stamp(str(PACKAGE_ROOT)).encode())
    for role, cls in (("controller", parts.controller), ("reference", parts.reference)):
        digest.update(role.encode())
        if cls is not None:
            digest.update(f"{cls.__module__}:{cls.__qualname__}".encode())
            digest.update(source_digest(cls).encode())
    for cls in parts.terms:
        digest.update(f"term {cls.__module__}:{cls.__qualname__}".encode())
        digest.update(source_digest(cls).encode())
    return digest.hexdigest()[:20]


def _write_once(path: Path, text: str) -> None:
    """Write ``path`` unless it already holds ``text`` (its mtime is numba's cache stamp)."""
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}")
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


def kernel_for(part) -> ModuleType:
    """The kernel module that flies a scenario (or a lone controller): :mod:`rotorsmc.kernel`
    when every part is built in, else one generated for its plug-ins."""
    parts = (
        plugin_parts(part)
        if hasattr(part, "disturbances")
        else PluginParts(controller=type(part) if isinstance(part, PluginController) else None)
    )
    if parts.empty:
        return kernel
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
    key = kernel_key(parts)
    with _lock:
        module = _loaded.get(key)
        if module is not None:
            return module
        name = f"rotorsmc_kernel_{key}"
        path = cache_dir() / f"{name}.py"
        _write_once(path, generated_source(parts))
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except Exception:
            del sys.modules[name]
            raise
        _loaded[key] = module
        return module
