"""Shared fixtures: small scenarios that compile once per session; hypothesis profiles."""

from __future__ import annotations

import os
import signal

import pytest
from hypothesis import settings

# The suite flies its many compositions of built-in parts in the general kernel (one compile
# for all of them; the differential tests hold it to the reference model). A user's run gets a
# kernel of its own composition: test_kernels.py holds those to the general kernel bit for
# bit and runs the CLI on them. Set before rotorsmc is used; subprocesses inherit it.
os.environ.setdefault("ROTORSMC_KERNEL", "general")

# The tests that stop a command by SIGINT model Ctrl-C in a terminal. A suite started as a
# background job of a non-interactive shell (`cmd &`) inherits SIGINT ignored, and so would
# every command it starts (Python installs no handler for an ignored SIGINT), which then
# never stops: the suite's processes take Ctrl-C as a terminal's do (a handled signal is
# reset to the default in a child, which then installs Python's handler).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import rotorsmc
from rotorsmc.disturbance import Disturbances
from rotorsmc.reference import Hover

# Property tests draw new examples on every run here; CI (`.ci/run` sets
# HYPOTHESIS_PROFILE=ci) draws the same ones every time, so that a landing does not hinge on
# a rare draw and a CI failure reproduces.
settings.register_profile("ci", derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def paper():
    return rotorsmc.paper_scenario("pd")


@pytest.fixture(scope="session")
def hover_scenario():
    """PD hovering at (0, 0, 1) m, starting there, no disturbances."""
    state = [0.0] * 12
    state[4] = 1.0
    return rotorsmc.Scenario(
        name="hover",
        duration=100.0,
        step=0.001,
        initial_state=tuple(state),
        reference=Hover(position=(0.0, 0.0, 1.0)),
        disturbances=Disturbances(),
        log_every=100,
    )


@pytest.fixture(autouse=True)
def _controller_presets_restored():
    """Every test leaves the controller-preset registry as it found it (a sweep or study with
    a plug-in on its controller axis registers the plug-in's name): the suite's outcome must
    not hang on which tests a process ran before."""
    from rotorsmc import scenario

    saved = dict(scenario._CONTROLLER_PRESETS)
    yield
    if scenario._CONTROLLER_PRESETS != saved:
        scenario._CONTROLLER_PRESETS.clear()
        scenario._CONTROLLER_PRESETS.update(saved)


def pytest_sessionstart(session):
    """With the whole suite spread over processes (pytest-xdist, ``-n N``), the controlling
    process first makes the general kernel and its batch entry point (~60 s cold, a load from
    the disk cache warm), so that the workers load them instead of each compiling them at
    once."""
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    if config.args_source != pytest.Config.ArgsSource.TESTPATHS:
        return  # chosen files or tests: they make what they need (maybe not this kernel)
    from rotorsmc.batch import simulate_batch

    short = rotorsmc.paper_scenario("pd").replace(duration=0.01)
    rotorsmc.simulate(short)
    simulate_batch([short, short], threads=2)
