"""Rotor-level realism in the closed loop: the ideal path changes nothing, limits hold, failures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import rotorsmc
from rotorsmc import ConfigError
from rotorsmc.batch import simulate_batch
from rotorsmc.conventions import Sig
from rotorsmc.rotors.allocation import Allocator
from rotorsmc.rotors.config import RotorConfig, realistic_rotors, rotor_config_from_dict
from rotorsmc.rotors.geometry import RotorFailure, hexa_plus, hexa_x

FAILURE_SCENARIO = "scenarios/rotor_failure.toml"


@pytest.mark.parametrize("controller", ["pd", "ismc", "rc"])
def test_ideal_actuators_through_the_rotor_path_leave_the_numbers_unchanged(paper, controller):
    sc = paper.with_controller(controller).replace(duration=10.0)
    direct = rotorsmc.simulate(sc, log_every=50)
    routed = rotorsmc.simulate(sc.replace(rotors=RotorConfig(hexa_x(), ideal=True)), log_every=50)
    assert routed.metrics["iae"] == direct.metrics["iae"]
    assert routed.metrics["energy_inputs"] == direct.metrics["energy_inputs"]
    np.testing.assert_array_equal(routed.states, direct.states)
    # the rotor path still reports the thrusts the allocator would command, within limits
    thrusts = routed.signals[:, Sig.F0 : Sig.F0 + 6]
    assert np.all(thrusts >= 0.0) and np.all(thrusts <= 10.0)


def test_realistic_rotors_respect_limits_and_reproduce_reachable_wrenches(paper):
    sc = paper.replace(
        duration=5.0, rotors=realistic_rotors(), disturbances=rotorsmc.disturbance.Disturbances()
    )
    r = rotorsmc.simulate(sc, log_every=1)
    assert r.status == "completed"
    thrusts = r.signals[:, Sig.F0 : Sig.F0 + 6]
    assert np.all(thrusts >= 0.0) and np.all(thrusts <= 10.0 + 1e-12)
    assert r.metrics["time_in_saturation"] == 0.0
    # the applied wrench is B f of the (lagged) rotor thrusts
    from rotorsmc.rotors.geometry import effectiveness_matrix

    wrench = thrusts @ effectiveness_matrix(hexa_x()).T
    np.testing.assert_allclose(wrench, r.inputs, atol=1e-9)
    assert r.metrics["peak_rotor_thrust_1"] == pytest.approx(thrusts[:, 0].max(), rel=1e-12)


def test_motor_lag_in_the_loop_has_the_configured_time_constant(hover_scenario):
    """Start 0.5 m below the hover point: the rotors start at hover thrust and lag the jump
    in the commanded thrust with the motor time constant (the loop itself is ~25x slower)."""
    tau = 0.04
    x0 = list(hover_scenario.initial_state)
    x0[4] = 0.5
    sc = hover_scenario.replace(
        duration=0.2,
        initial_state=tuple(x0),
        log_every=1,
        rotors=RotorConfig(hexa_x(motor_time_constant=tau)),
    )
    r = rotorsmc.simulate(sc)
    v = sc.vehicle
    uz_cmd = v.mass * (v.gravity + r.signals[0, Sig.UZ_BAR])
    f_cmd = Allocator(hexa_x()).allocate([uz_cmd, 0, 0, 0])[0]
    f0 = r.rotor_states[0, :6]
    k = int(round(tau / sc.step))
    reached = (r.rotor_states[k, :6] - f0) / (f_cmd - f0)
    print("fraction of the step reached at t = tau:", reached)
    np.testing.assert_allclose(reached, 1 - np.exp(-1), rtol=0.05)


def test_saturation_is_reported_when_the_wrench_is_out_of_reach(paper):
    weak = RotorConfig(hexa_x(max_thrust=5.3, motor_time_constant=0.0))
    r = rotorsmc.simulate(paper.replace(duration=3.0, rotors=weak), log_every=1)
    assert r.metrics["time_in_saturation"] > 0.0
    assert np.max(r.signals[:, Sig.F0 : Sig.F0 + 6]) <= 5.3 + 1e-12


def test_rotor_failure_zeroes_the_rotor_and_the_allocator_may_be_told():
    sc = rotorsmc.load_scenario(FAILURE_SCENARIO).replace(duration=52.0)
    told = rotorsmc.simulate(sc)
    after = told.time > 50.0 + 0.05
    assert np.all(told.signals[after, Sig.F0] == 0.0)
    assert np.all(told.signals[told.time < 50.0, Sig.F0] > 0.0)
    untold_cfg = dataclasses.replace(
        sc.rotors, failure=dataclasses.replace(sc.rotors.failure, allocator_informed=False)
    )
    untold = rotorsmc.simulate(sc.replace(rotors=untold_cfg))
    # Told, the five remaining rotors carry the vehicle past the failure; not told, the
    # allocator keeps commanding the dead rotor and the vehicle is lost within a second.
    assert told.status == "completed"
    assert untold.status == "diverged" and 50.0 < untold.t_end < 52.0


def test_batch_mixes_ideal_and_rotor_runs_bit_for_bit(paper):
    sc = paper.replace(duration=2.0)
    scs = [
        sc,
        sc.replace(rotors=realistic_rotors()),
        sc.replace(rotors=RotorConfig(hexa_plus(), failure=RotorFailure(2, 1.0, 0.3))),
    ]
    b = simulate_batch(scs, seed=5)
    seeds = rotorsmc.batch.spawn_seeds(5, 3)
    for i, s in enumerate(scs):
        alone = rotorsmc.simulate(s, seed=seeds[i], log_every=0)
        assert alone.metrics == b.metrics[i]


def test_rotor_section_validation():
    with pytest.raises(ConfigError, match="rotors.colour"):
        rotor_config_from_dict({"colour": "red"})
    with pytest.raises(ConfigError, match="rotors.failure.rotor"):
        rotor_config_from_dict({"failure": {"rotor": 7, "time": 1.0}})
    with pytest.raises(ConfigError, match="rotors.layout"):
        rotor_config_from_dict({"layout": "tricopter"})
    assert rotor_config_from_dict({"enabled": False}) is None
    cfg = rotor_config_from_dict({"layout": "hexa_plus", "failure": {"rotor": 2, "time": 3.0}})
    assert cfg.failure.rotor == 1 and cfg.geometry.n_rotors == 6


def test_study_actuator_variants():
    from rotorsmc.studies.paper.setup import actuator_text, study_scenario

    assert study_scenario(actuators="ideal").rotors is None
    real = study_scenario(actuators="realistic")
    assert real.rotors.failure is None and actuator_text(real) == "realistic"
    fail = study_scenario(actuators="rotor-failure")
    assert fail.rotors.failure.rotor == 0 and fail.rotors.failure.time == 50.0
    assert "rotor 1" in actuator_text(fail)
    with pytest.raises(ConfigError, match="actuators"):
        study_scenario(actuators="quantum")
