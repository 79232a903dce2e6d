"""Kernels made per composition of parts: the general kernel's numbers, holding only their parts.

The general kernel (every built-in kind, selected by kind codes) is what the differential tests
hold to the reference model over random configurations. A kernel made for a composition
(``rotorsmc.kernel_variants``) compiles the same functions with the run's parts bound to its
hooks and the other kinds' branches pruned; GIVEN a scenario, WHEN it flies in its own kernel
and in the general one, THEN the same code runs on the same numbers: the two agree to rounding
(LLVM may contract a multiply-add to an FMA in one kernel and not in the other, so a last bit
may differ; a change of any coefficient moves them far more), and the paper's anchors are
exact in both. The paper's four controllers are the regression anchors; one mixed
composition covers every role's other kinds (the rigid body, a reference evaluated stage by
stage, the constant, pulse, band-limited, cosine, sawtooth and held-random terms, the rotor
stage).
"""

from __future__ import annotations

import numpy as np
import pytest

import rotorsmc
from rotorsmc.compiled import disturbances, laws, layout, plant, signals
from rotorsmc.compiled import runner as kernel
from rotorsmc.controllers import ISMC, RobustController
from rotorsmc.disturbance import (
    BandLimitedNoise,
    Constant,
    Cosine,
    Disturbances,
    Dryden,
    Pulse,
    RandomHold,
    Sawtooth,
    paper_disturbances,
)
from rotorsmc.kernel_variants import (
    Composition,
    composition_of,
    kernel_for,
    kernel_key,
    kernels_for,
    shared_kernel,
)
from rotorsmc.reference import Lissajous
from rotorsmc.rotors.config import RotorConfig
from rotorsmc.rotors.geometry import RotorFailure, hexa_x
from rotorsmc.sensing import Estimator, sensing_preset
from rotorsmc.vehicle import Vehicle

ANCHORS = {  # scenarios/paper.toml, metrics only (docs/paper-notes.md)
    "pd": ("completed", 253.1262641037176),
    "ismc": ("completed", 19.992339139497712),
    "rc-designed": ("completed", 20.512793120368745),
}


def _fly(sc, policy):
    return rotorsmc.simulate(sc, kernel_module=kernel_for(sc, policy))


ROUNDING = 1e-11  # relative: the last bits of a few FMA contractions, grown over the run


def _same(a, b):
    assert (a.status, a.t_end) == (b.status, b.t_end)
    assert set(a.metrics) == set(b.metrics)
    for k, v in b.metrics.items():
        assert abs(a.metrics[k] - v) <= ROUNDING * max(abs(v), 1.0), k
    for x, y in ((a.states, b.states), (a.controller_states, b.controller_states),
                 (a.signals, b.signals)):  # fmt: skip
        scale = np.maximum(np.abs(y).max(axis=0), 1.0)
        assert np.all(np.abs(x - y) <= ROUNDING * scale)


@pytest.mark.parametrize("controller", ["pd", "ismc", "rc-designed", "rc-paper"])
def test_the_paper_controllers_fly_their_own_kernels_as_the_general_one(controller):
    sc = rotorsmc.paper_scenario(controller).replace(log_every=50)
    own = kernel_for(sc, "specialised")
    assert own is not kernel
    a, b = _fly(sc, "specialised"), _fly(sc, "general")
    _same(a, b)
    if controller in ANCHORS:
        assert (a.status, a.metrics["iae"]) == ANCHORS[controller]
    else:  # the paper's RC gains diverge (docs/paper-notes.md)
        assert a.status == "diverged" and round(a.t_end, 3) == 8.223


MIXED = {  # one kernel for the other kinds of every role (a compile costs ~15-30 s)
    "rigid-body-ismc-lissajous-rotors-every-term": dict(
        controller=ISMC(switching="tanh", boundary_layer=0.05),
        vehicle=Vehicle(model="rigid_body"),
        reference=Lissajous(),
        disturbances=Disturbances(
            (
                *paper_disturbances("per_step").terms,
                Constant("accel_x", 0.05),
                Pulse("control_tau_phi", 0.2, 0.3, 0.8),
                BandLimitedNoise("accel_z", 0.1, 2.0),
                Cosine("accel_y", 0.02, 1.0, 0.3, 0.01),
                Sawtooth("accel_psi", 0.1, 2.0),
                RandomHold("accel_x", 0.1, 5.0),
                Dryden(0.2, "moderate", 20.0, mean_wind=(3.0, 0.0, 0.0)),
            )
        ),
        rotors=RotorConfig(hexa_x(), failure=RotorFailure(2, 0.8, 0.5, True)),
    ),
    "ismc-imu-gnss-sensing-low-pass": dict(
        controller=ISMC(),
        sensing=sensing_preset("imu-gnss", seed=5).replace(
            estimator=Estimator("low-pass", (0.0, 0.02, 0.01, 0.005))
        ),
    ),
}


def test_the_printed_rc_law_flies_the_paper_rc_kernel_as_the_general_one():
    """Another law and switching function are parameters of the RC's compiled law, not parts:
    the paper RC's kernel flies them (no compile of its own), as the general kernel does."""
    rc = RobustController.paper(law="printed", switching="saturation")
    sc = rotorsmc.paper_scenario().replace(duration=1.5, log_every=1, controller=rc)
    assert kernel_for(sc, "specialised") is kernel_for(rotorsmc.paper_scenario("rc"), "specialised")
    _same(_fly(sc, "specialised"), _fly(sc, "general"))


@pytest.mark.parametrize("case", sorted(MIXED))
def test_other_kinds_of_every_role_fly_their_own_kernels_as_the_general_one(case):
    sc = rotorsmc.paper_scenario().replace(duration=1.5, log_every=1, **MIXED[case])
    _same(_fly(sc, "specialised"), _fly(sc, "general"))


def test_a_kernel_binds_only_the_parts_of_its_runs():
    """GIVEN the paper's PD scenario THEN its kernel binds the PD law, the paper plant, Table 2
    and no rotor stage, and only the disturbance kinds it has can be met."""
    sc = rotorsmc.paper_scenario("pd")
    k = kernel_for(sc, "specialised")
    loop = k.closed_loop_rhs.py_func.__globals__  # the kernel's copy of the closed loop's globals
    assert loop["builtin_law"] is laws.pd_law  # inlined into this kernel's closed loop
    assert loop["plant_accelerations"] is plant.paper_plant_accel
    assert k.reference_function is signals.table2_eval
    assert k.reference_stages is signals.table2_eval_stages
    assert loop["ROTORS"] is False
    assert loop["SENSING"] is False and k.SENSING is False  # the paper's controllers see the truth
    assert loop["HOLD"] is False and k.HOLD is False  # and run in continuous time
    terms = k.disturbance_eval_stages.py_func.__globals__
    present = {"COSINE_TERMS", "SAWTOOTH_TERMS", "RANDOM_HOLD_TERMS"}
    for flag in disturbances.TERM_FLAGS.values():
        assert terms[flag] is (flag in present), flag
    # the general kernel is the template itself, every kind of every role
    assert kernel_for(sc, "general") is kernel
    general = kernel.closed_loop_rhs.py_func.__globals__
    assert general["ROTORS"] is True and general["builtin_law"] is laws.controller_law


def test_a_batch_and_a_study_share_one_kernel_for_their_compositions():
    pd, ismc = rotorsmc.paper_scenario("pd"), rotorsmc.paper_scenario("ismc")
    band = pd.replace(disturbances=paper_disturbances("band_limited"))
    mods = kernels_for([pd, ismc, band], "specialised")
    assert mods[0] is mods[1] is mods[2]
    comp = mods[0].composition
    assert comp.controllers == {layout.PD_KIND, layout.ISMC_KIND}
    assert layout.BAND_LIMITED in comp.terms and layout.COSINE in comp.terms
    loop = mods[0].closed_loop_rhs.py_func.__globals__
    flags = loop["builtin_law"].py_func.__globals__
    assert (flags["PD_LAWS"], flags["ISMC_LAWS"], flags["RC_LAWS"]) == (True, True, False)
    # within a study's scope a run of any covered composition flies the shared kernel
    with shared_kernel([pd, ismc, band], "specialised"):
        assert kernel_for(ismc, "specialised") is mods[0]
    assert kernel_for(ismc, "specialised") is not mods[0]


def test_a_kernels_key_is_its_compiled_sources_its_composition_and_its_plugins():
    pd, ismc = rotorsmc.paper_scenario("pd"), rotorsmc.paper_scenario("ismc")
    a, b = composition_of(pd, "specialised"), composition_of(ismc, "specialised")
    assert kernel_key(a) == kernel_key(composition_of(pd, "specialised"))
    assert kernel_key(a) != kernel_key(b)
    assert kernel_key(a) != kernel_key(Composition())
    assert a.union(b).covers(a) and a.union(b).covers(b) and not a.covers(b)


def test_the_cli_flies_a_kernel_of_the_scenarios_own_composition(tmp_path):
    """GIVEN the default policy (what a user gets) WHEN ``rotorsmc simulate`` flies the paper's
    scenario THEN its metrics are the general kernel's, and the cache holds its kernel."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    paper = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"
    env = {**os.environ, "ROTORSMC_KERNEL": "specialised"}
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(paper), "--duration", "2",
         "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    sc = rotorsmc.load_scenario(paper).replace(duration=2.0)
    general = rotorsmc.simulate(sc, kernel_module=kernel)
    assert metrics["metrics"]["iae"] == general.metrics["iae"]
    listing = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "cache", "info"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert listing.returncode == 0
    assert kernel_for(sc, "specialised").key in listing.stdout


def test_a_kernel_without_a_writable_cache_folder_is_not_cached_anywhere_else(
    tmp_path, monkeypatch
):
    """GIVEN a cache folder that cannot be made (its parent is a file) THEN the kernel's
    functions are not cached (numba's other locators would put every kernel's copy of a
    function under one key beside the template, and load one composition's code for another)."""
    from numba.core import caching

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("ROTORSMC_CACHE_DIR", str(blocker / "cache"))
    from rotorsmc import kernel_variants

    monkeypatch.setattr(kernel_variants, "_built", {})  # made afresh, not this process's copy
    k = kernel_for(rotorsmc.paper_scenario("pd"), "specialised")
    assert isinstance(k.run_one._cache, caching.NullCache)
    assert isinstance(k.run_batch._cache, caching.NullCache)
