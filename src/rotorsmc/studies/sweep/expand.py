"""A sweep's runs: deterministic expansion, stable run ids, seeds, and each run's scenario.

:func:`expand` turns a :class:`~rotorsmc.studies.sweep.spec.SweepSpec` into a deterministic list
of :class:`SweepRun`, each with a stable ``run_id`` (a hash of its parameters) and a
disturbance seed that is a pure function of the root seed and the run's replicate and sample
indices (:func:`run_seed`); :func:`build_scenario` applies a run's parameters to the base.

Common random numbers: the disturbance realisation of a run depends only on the root seed and
its ``(replicate, sample)`` indices, never on the controller, the disturbance scale or the
parameter errors, so every controller meets the same disturbances at every grid point and their
differences are paired, not noise.
"""

from __future__ import annotations

import dataclasses
import itertools
import zlib
from dataclasses import dataclass

import numpy as np

from ...compiled.layout import ISMC_KIND, PD_KIND, RC_KIND
from ...controllers import ISMC, PD, Controller, RobustController
from ...conventions import STATE_NAMES
from ...disturbance import Disturbances, Sawtooth, paper_disturbances
from ...errors import ConfigError
from ...scenario import Scenario, Uncertainty
from .spec import GAIN_PARAMETERS, SUBSYSTEM_GROUPS, SweepSpec, digest

_GAIN_KIND = {"pd": PD_KIND, "ismc": ISMC_KIND, "rc": RC_KIND}
"""Controller kind that the gain axes of each ``<kind>.`` prefix apply to."""


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep.

    ``params`` maps every swept parameter to its value (``None`` where a gain axis does not
    apply to the run's controller), plus ``controller``, ``replicate`` and, with random axes,
    ``sample``. ``run_id`` is the first 16 hex digits of the SHA-256 of ``params`` as canonical
    JSON (with a plug-in controller's code hash, :attr:`SweepSpec.controller_inputs`);
    ``index`` is the position in :func:`expand`'s list.
    """

    run_id: str
    index: int
    params: dict

    @property
    def replicate(self) -> int:
        return int(self.params.get("replicate", 0))

    @property
    def sample(self) -> int:
        return int(self.params.get("sample") or 0)


def _controller_label(c: Controller) -> str:
    if isinstance(c, RobustController):
        return f"rc-{c.preset}" if c.preset in ("paper", "designed") else "rc"
    return c.name


def _sample_values(spec: SweepSpec, j: int) -> dict[str, float]:
    """Values of the random axes in sample ``j``.

    Each axis has its own stream, ``SeedSequence(seed, spawn_key=(1, j, crc32(name)))``, so
    adding an axis to a sweep leaves the other axes' samples as they were.
    """
    out = {}
    for a in spec.random:
        key = (1, j, zlib.crc32(a.name.encode()))
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=key))
        out[a.name] = float(rng.uniform(a.low, a.high))
    return out


def _applies(axis: str, controller_kind: int) -> bool:
    head = axis.partition(".")[0]
    if axis == "sample_period":  # a plug-in samples itself (its own sample_period)
        from ...plugins import PLUGIN_KIND

        return controller_kind != PLUGIN_KIND
    return head not in _GAIN_KIND or _GAIN_KIND[head] == controller_kind


def _controller_kinds(spec: SweepSpec) -> dict[str, int]:
    names = next((a.values for a in spec.grid if a.name == "controller"), None)
    if names is None:
        return {_controller_label(spec.base.controller): spec.base.controller.kind}
    from ...plugins import PLUGIN_KIND
    from ..paper.setup import is_plugin_label

    kinds = {"pd": PD_KIND, "ismc": ISMC_KIND}
    return {n: PLUGIN_KIND if is_plugin_label(n) else kinds.get(n, RC_KIND) for n in names}


def expand(spec: SweepSpec) -> list[SweepRun]:
    """Every run of the sweep, in a deterministic order.

    The order is: random sample (outermost), the grid axes in file order, replicate
    (innermost). Gain axes that do not apply to a run's controller are ``None``, and the runs
    that then coincide are kept once.
    """
    kinds = _controller_kinds(spec)
    grid_names = [a.name for a in spec.grid]
    has_ctrl = "controller" in grid_names
    default_ctrl = next(iter(kinds))
    code = dict(spec.controller_inputs)  # a plug-in's code hash, part of its runs' ids
    runs: list[SweepRun] = []
    seen: set[str] = set()
    for j in range(spec.samples) if spec.samples else [None]:
        drawn = _sample_values(spec, j) if j is not None else {}
        for point in itertools.product(*(a.values for a in spec.grid)):
            values = dict(zip(grid_names, point, strict=True))
            ctrl = values["controller"] if has_ctrl else default_ctrl
            for r in range(spec.replicate):
                params: dict = {"controller": ctrl}
                for k, v in {**values, **drawn}.items():
                    if k != "controller":
                        params[k] = v if _applies(k, kinds[ctrl]) else None
                params["replicate"] = r
                if j is not None:
                    params["sample"] = j
                keyed = {k: v for k, v in params.items() if v is not None}
                if code.get(ctrl):
                    keyed["inputs"] = code[ctrl]
                rid = digest(keyed)
                if rid in seen:
                    continue
                seen.add(rid)
                runs.append(SweepRun(rid, len(runs), params))
    return runs


def run_seed(spec: SweepSpec, run: SweepRun) -> np.random.SeedSequence:
    """The disturbance seed of ``run``: a pure function of the root seed and its indices.

    ``SeedSequence(disturbance_seed)`` where the grid gives explicit seeds, else
    ``SeedSequence(spec.seed, spawn_key=(0, replicate, sample))``.
    """
    explicit = run.params.get("disturbance_seed")
    if explicit is not None:
        return np.random.SeedSequence(int(explicit))
    return np.random.SeedSequence(spec.seed, spawn_key=(0, run.replicate, run.sample))


def seed_text(ss: np.random.SeedSequence) -> str:
    """A run's seed as its ``seed`` column writes it."""
    if ss.spawn_key:
        return f"SeedSequence(entropy={ss.entropy}, spawn_key={tuple(ss.spawn_key)})"
    return f"SeedSequence(entropy={ss.entropy})"


def base_controllers(spec: SweepSpec) -> dict[str, Controller]:
    """The controller of each name in the sweep, built once for the base scenario.

    ``rc-designed`` is designed for the nominal base scenario; the sweep's perturbations are
    what the design then faces, not what it was designed for.
    """
    names = next((a.values for a in spec.grid if a.name == "controller"), None)
    if names is None:
        return {_controller_label(spec.base.controller): spec.base.controller}
    out = {}
    for n in names:
        try:
            out[n] = spec.base.with_controller(n).controller
        except ImportError as exc:
            raise ConfigError(
                "grid.controller", n, f"cannot be built in this installation ({exc})"
            ) from None
    return out


def _with_gain(c: Controller, axis: str, value: float) -> Controller:
    head, _, tail = axis.partition(".")
    param, _, group = tail.rpartition("_")
    for s in SUBSYSTEM_GROUPS[group]:
        if isinstance(c, PD):
            kp, kd = c.gains[s]
            new = (value, kd) if param == "kp" else (kp, value)
            c = PD(gains={**c.gains, s: new})
        elif isinstance(c, ISMC):
            if param in ("kp", "kd"):
                c = dataclasses.replace(c, pd=_with_gain(c.pd, f"pd.{param}_{s}", value))
            elif param == "rho":
                c = dataclasses.replace(c, rho={**c.rho, s: value})
            else:
                g1, g2 = c.G[s]
                c = dataclasses.replace(
                    c, G={**c.G, s: (value, g2) if param == "G1" else (g1, value)}
                )
        else:
            sub = dataclasses.replace(c.subsystems[s], **{param: value})
            c = dataclasses.replace(c, subsystems={**c.subsystems, s: sub})
    return c


def _with_reading(d: Disturbances, reading: str) -> Disturbances:
    """The paper's disturbances under another random-torque reading (docs/paper-notes.md, R6)."""
    n_paper = len(paper_disturbances("zoh").terms)
    saw = next((t for t in d.terms if isinstance(t, Sawtooth)), None)
    new = paper_disturbances(
        reading, bipolar_sawtooth=saw.bipolar if saw else True, scale=d.scale, seed=d.seed
    )
    return dataclasses.replace(new, terms=new.terms + d.terms[n_paper:])


def build_scenario(spec: SweepSpec, run: SweepRun, controllers: dict[str, Controller]) -> Scenario:
    """The scenario of ``run``: the base with the run's parameters applied.

    ``disturbance_scale`` multiplies the base's disturbance scale; ``mass_error`` and
    ``inertia_error`` replace the base's ``[uncertainty]``; ``initial_offset.<state>`` is added
    to the base's initial state; gain axes replace one gain of the run's controller.
    ``controllers`` comes from :func:`base_controllers`. Rerun one row alone with
    ``simulate(build_scenario(spec, run, controllers), seed=run_seed(spec, run))``.
    """
    base = spec.base
    p = run.params
    ctrl = controllers[p["controller"]]
    for axis in sorted(p):
        if axis.partition(".")[0] in GAIN_PARAMETERS and p[axis] is not None:
            ctrl = _with_gain(ctrl, axis, p[axis])
    unc = Uncertainty(
        mass=p.get("mass_error", base.uncertainty.mass),
        inertia=p.get("inertia_error", base.uncertainty.inertia),
    )
    x0 = list(base.initial_state)
    for i, s in enumerate(STATE_NAMES):
        x0[i] += p.get(f"initial_offset.{s}", 0.0)
    dist = base.disturbances
    if "disturbance_reading" in p:
        dist = _with_reading(dist, p["disturbance_reading"])
    if "disturbance_scale" in p:
        dist = dataclasses.replace(dist, scale=base.disturbances.scale * p["disturbance_scale"])
    if p.get("sample_period") is not None:  # None for a plug-in (it samples itself)
        ctrl = dataclasses.replace(ctrl, sample_period=p["sample_period"])
    return base.replace(
        controller=ctrl, uncertainty=unc, initial_state=tuple(x0), disturbances=dist, log_every=0,
        sensing=run_sensing(spec, run),
    )  # fmt: skip


def run_sensing(spec: SweepSpec, run: SweepRun):
    """The sensing of ``run``: the base's, or the ``sensing`` axis's preset; the noise scaled
    by ``sensing_noise_scale``, every sensor's latency set by ``sensing_latency``; its seed the
    ``sensing_seed`` axis's, else ``SeedSequence(spec.seed, spawn_key=(2, replicate, sample))``
    (independent of the run's disturbance seed)."""
    from ...sensing import sensing_preset

    p = run.params
    sensing = spec.base.sensing
    if p.get("sensing") is not None:
        sensing = sensing_preset(p["sensing"], sensing.seed)
    if p.get("sensing_noise_scale") is not None:
        sensing = sensing.with_noise_scaled(p["sensing_noise_scale"])
    if p.get("sensing_latency") is not None:
        sensing = sensing.with_latency(p["sensing_latency"])
    if p.get("sensing_seed") is not None:
        return sensing.replace(seed=int(p["sensing_seed"]))
    ss = np.random.SeedSequence(spec.seed, spawn_key=(2, run.replicate, run.sample))
    return sensing.replace(seed=int(ss.generate_state(1)[0]))
