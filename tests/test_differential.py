"""The compiled kernel against the reference model (the source of truth).

GIVEN a configuration (plant kind x controller x law x switching function x reference x every
disturbance term, Dryden gusts included x outer-loop readings x rotors off/on with failure) and
a random state and time, WHEN both backends evaluate the closed loop's right-hand side, THEN the
state derivative, the control actions and the applied inputs agree to 1e-12 relative (the two
differ only in rounding: reciprocals, FMA contraction, fdlibm-style trigonometry). Closed loops
of a few seconds agree to 1e-9 in state, and the paper's 100 s runs give the same metrics to
1e-9.

A change of sign or coefficient in any term of either implementation moves some output by far
more than these tolerances, so it fails here.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rotorsmc
from rotorsmc.architecture import OuterLoop
from rotorsmc.compiled import runner
from rotorsmc.compiled.run_model import W_E0
from rotorsmc.controllers import ISMC, PD, RCSubsystem, RobustController
from rotorsmc.conventions import CONTROLLER_OFFSET, N_PLANT, N_STATE, ROTOR_OFFSET, S, Sig
from rotorsmc.disturbance import (
    BandLimitedNoise,
    Constant,
    Cosine,
    Disturbances,
    Dryden,
    Pulse,
    RandomHold,
    Sawtooth,
    Tabulated,
    paper_disturbances,
)
from rotorsmc.errors import ConfigError
from rotorsmc.reference import (
    Circle,
    Helix,
    Hover,
    Lissajous,
    PaperTrajectory,
    Step,
    TabulatedReference,
)
from rotorsmc.reference_model import ClosedLoop
from rotorsmc.reference_model.runner import initial_state, signal_vector
from rotorsmc.rotors.config import RotorConfig
from rotorsmc.rotors.geometry import RotorFailure, hexa_plus, hexa_x
from rotorsmc.scenario import Scenario
from rotorsmc.sensing import ESTIMATORS, SENSOR_GROUPS, Estimator, Sensing, Sensor, mocap_sensing
from rotorsmc.simulation import compile_run
from rotorsmc.vehicle import Vehicle

RHS_TOL = 1e-12
"""Relative agreement of one right-hand side (a few ulp of each term's largest operand)."""
ROTOR_RHS_TOL = 1e-9
"""With rotors, the allocator's iterative solve differs by its own tolerances (N)."""
RUN_TOL = 1e-9
"""State agreement of closed loops of a few seconds (rounding grows through the integrator)."""

CHECKED_SIGNALS = np.r_[Sig.UZ_BAR : Sig.TAU_PSI + 1, Sig.X_REF : Sig.AZ_REF + 1]
"""Control actions, applied inputs and references: compared beside dx/dt."""

# ----------------------------------------------------------------------------- strategies


def _tables() -> Path:
    """Recorded-signal tables for the strategies: irregular times over -1 .. 8 s (the runs'
    random times reach past both ends), columns for every reference output."""
    rng = np.random.default_rng(11)
    folder = Path(tempfile.mkdtemp(prefix="rotorsmc-differential-"))
    t = np.cumsum(np.r_[-1.0, rng.uniform(0.005, 0.2, 80)])
    names = ["x", "vx", "ax", "y", "vy", "ay", "z", "vz", "az", "yaw", "yaw_rate", "yaw_acc"]
    data = np.c_[t, rng.uniform(-2.0, 2.0, (t.size, len(names)))]
    lines = ["t," + ",".join(names)] + [",".join(repr(float(v)) for v in row) for row in data]
    (folder / "table.csv").write_text("\n".join(lines) + "\n")
    return folder / "table.csv"


TABLE = _tables()
TABLE_COLUMNS = ("x", "vx", "ax", "y", "vy", "ay", "z", "vz", "az", "yaw", "yaw_rate", "yaw_acc")


def _units_wired() -> bool:
    """True once runs are laid out with the plant (a force unit needs its mass)."""
    sc = Scenario(duration=0.01, disturbances=Disturbances((Constant("accel_x", 1.0, unit="N"),)))
    try:
        compile_run(sc)
    except ConfigError:
        return False
    return True


UNITS_WIRED = _units_wired()

finite = st.floats(-2.0, 2.0, allow_nan=False)
positive = st.floats(0.2, 5.0)


@st.composite
def vehicles(draw):
    model = draw(st.sampled_from(["paper", "rigid_body"]))
    cross = draw(st.floats(-0.12, 0.12))
    extra = {}
    if model == "rigid_body":
        extra = {"Ixy": draw(st.floats(-0.05, 0.05)), "Iyz": draw(st.floats(-0.05, 0.05))}
    return Vehicle(
        mass=draw(st.floats(1.0, 5.0)),
        Ixx=draw(st.floats(0.3, 0.8)),
        Iyy=draw(st.floats(0.3, 0.8)),
        Izz=draw(st.floats(0.5, 1.0)),
        Ixz=cross,
        model=model,
        **extra,
    )


def _gains(draw, width):
    return {s: tuple(draw(positive) for _ in range(width)) for s in ("z", "phi", "theta", "psi")}


@st.composite
def controllers(draw):
    kind = draw(st.sampled_from(["pd", "ismc", "rc"]))
    switching = draw(st.sampled_from(["sign", "saturation", "tanh"]))
    layer = draw(st.floats(0.005, 0.5))
    if kind == "pd":
        return PD(gains=_gains(draw, 2))
    if kind == "ismc":
        return ISMC(
            pd=PD(gains=_gains(draw, 2)),
            G=_gains(draw, 2),
            rho={s: draw(st.floats(0.0, 50.0)) for s in ("z", "phi", "theta", "psi")},
            switching=switching,
            boundary_layer=layer,
        )
    subs = {
        s: RCSubsystem(
            (draw(st.sampled_from([-1.0, 1.0])) * draw(positive), draw(positive) * 10.0),
            draw(st.floats(-5.0, -0.1)),
            draw(positive),
            draw(positive),
            draw(positive),
            draw(st.floats(0.0, 5.0)),
        )
        for s in ("z", "phi", "theta", "psi")
    }
    law = draw(st.sampled_from(["corrected", "printed"]))
    return RobustController(subsystems=subs, law=law, switching=switching, boundary_layer=layer)


def _vec(draw, lo=-3.0, hi=3.0):
    return tuple(draw(st.floats(lo, hi)) for _ in range(3))


@st.composite
def references(draw):
    kind = draw(
        st.sampled_from(["hover", "step", "circle", "helix", "lissajous", "paper", "tabulated"])
    )
    if kind == "tabulated":
        return _tabulated_reference(draw)
    yaw = draw(st.floats(-1.0, 1.0))
    if kind == "hover":
        return Hover(_vec(draw), yaw)
    if kind == "step":
        return Step(_vec(draw), _vec(draw), draw(st.floats(0.0, 10.0)), yaw)
    if kind in ("circle", "helix"):
        cls = Circle if kind == "circle" else Helix
        return cls(
            _vec(draw), draw(positive), draw(st.floats(-2.0, 2.0)), draw(finite), draw(finite), yaw
        )
    if kind == "lissajous":
        return Lissajous(
            _vec(draw), draw(positive), draw(positive), draw(positive), draw(positive),
            draw(finite), yaw,
        )  # fmt: skip
    return PaperTrajectory(z_transition=draw(st.sampled_from([0.0, 2.0])))


def _tabulated_reference(draw):
    optional = ("yaw", "vx", "ax", "vy", "ay", "vz", "az", "yaw_rate", "yaw_acceleration")
    columns = {"x": "x", "y": "y", "z": "z"}
    for name in optional:
        if draw(st.booleans()):
            columns[name] = "yaw_acc" if name == "yaw_acceleration" else name
    return TabulatedReference(
        str(TABLE),
        columns,
        interpolation=draw(st.sampled_from(["linear", "zoh"])),
        time_offset=draw(st.floats(-1.0, 1.0)),
    )


CHANNEL_NAMES = (
    "accel_x", "accel_y", "accel_z", "accel_phi", "accel_theta", "accel_psi",
    "control_uz_bar", "control_tau_phi", "control_tau_theta", "control_tau_psi",
)  # fmt: skip


@st.composite
def terms(draw):
    kind = draw(
        st.sampled_from(
            ["cosine", "sawtooth", "hold", "step_hold", "band", "const", "pulse", "tabulated",
             "dryden"]
        )
    )  # fmt: skip
    if kind == "dryden":  # on accel_x/y/z at once, in m/s² (no channel, no unit)
        return Dryden(
            draw(st.floats(0.0, 0.5)), draw(st.sampled_from(["light", "moderate", "severe"])),
            draw(st.floats(1.0, 400.0)), draw(st.floats(0.5, 30.0)), _vec(draw, -8.0, 8.0),
        )  # fmt: skip
    ch = draw(st.sampled_from(CHANNEL_NAMES))
    a = draw(st.floats(-1.5, 1.5))
    unit = None
    if UNITS_WIRED and ch.startswith("accel_") and draw(st.booleans()):
        unit = "N" if ch in ("accel_x", "accel_y", "accel_z") else "N m"
    if kind == "tabulated":
        return Tabulated(
            ch, str(TABLE), draw(st.sampled_from(TABLE_COLUMNS)),
            interpolation=draw(st.sampled_from(["linear", "zoh"])), scale=a,
            time_offset=draw(st.floats(-1.0, 1.0)),
            outside=draw(st.sampled_from(["hold", "zero"])), unit=unit,
        )  # fmt: skip
    term = _plain_term(draw, kind, ch, a)
    return dataclasses.replace(term, unit=unit) if unit else term


def _plain_term(draw, kind, ch, a):
    if kind == "cosine":
        return Cosine(ch, a, draw(st.floats(0.0, 20.0)), draw(finite), draw(finite))
    if kind == "sawtooth":
        return Sawtooth(ch, a, draw(positive), draw(st.booleans()))
    if kind == "hold":
        return RandomHold(ch, a, draw(positive))
    if kind == "step_hold":
        return RandomHold(ch, a, None)
    if kind == "band":
        return BandLimitedNoise(ch, a, draw(positive), draw(st.integers(1, 6)))
    if kind == "const":
        return Constant(ch, a)
    start = draw(st.floats(0.0, 5.0))
    return Pulse(ch, a, start, start + draw(st.floats(0.0, 5.0)))


@st.composite
def rotor_configs(draw):
    if not draw(st.booleans()):
        return None
    layout = draw(st.sampled_from([hexa_x, hexa_plus]))
    motor = draw(st.sampled_from([0.0, 0.04]))
    geometry = layout(motor_time_constant=motor, max_thrust=draw(st.floats(8.0, 15.0)))
    failure = None
    if draw(st.booleans()):
        failure = RotorFailure(
            draw(st.integers(0, 5)), draw(st.floats(0.0, 5.0)), draw(st.floats(0.0, 0.9)),
            draw(st.booleans()),
        )  # fmt: skip
    return RotorConfig(
        geometry,
        priority=draw(st.sampled_from(["thrust", "attitude"])),
        failure=failure,
        ideal=draw(st.booleans()),
    )


@st.composite
def scenarios(draw, rotors=True):
    vehicle = draw(vehicles())
    x0 = [0.0] * N_PLANT
    for i in range(N_PLANT):
        x0[i] = draw(st.floats(-0.3, 0.3))
    return Scenario(
        duration=10.0,
        step=0.001,
        vehicle=vehicle,
        initial_state=tuple(x0),
        reference=draw(references()),
        controller=draw(controllers()),
        architecture=OuterLoop(
            k1=draw(positive),
            k2=draw(positive),
            k3=draw(positive),
            k4=draw(positive),
            angle_rate_reference=draw(st.sampled_from(["filtered", "zero"])),
            virtual_thrust=draw(st.sampled_from(["filtered", "action"])),
            filter_time_constant=draw(st.floats(0.01, 0.1)),
        ),  # fmt: skip
        disturbances=Disturbances(
            tuple(
                # a body torque on an acceleration row is exact (and accepted) on the paper plant
                dataclasses.replace(t, unit=None)
                if t.unit == "N m" and t.channel.startswith("accel_") and vehicle.model != "paper"
                else t
                for t in draw(st.lists(terms(), max_size=6))
            ),
            scale=draw(st.floats(0.0, 2.0)),
            seed=draw(st.integers(0, 2**31)),
        ),
        rotors=draw(rotor_configs()) if rotors else None,
        sensing=draw(sensings()),
    )


@st.composite
def sensings(draw):
    """Ideal sensing half the time, else every sensor option drawn (docs/sensing.md)."""
    if draw(st.booleans()):
        return Sensing()

    def sensor(group):
        return Sensor(
            noise=draw(st.floats(0.0, 0.02)),
            bias=draw(st.floats(-0.02, 0.02)),
            bias_walk=draw(st.floats(0.0, 0.02)),
            quantisation=draw(st.sampled_from([0.0, 1e-3, 1e-2])),
            rate=draw(st.sampled_from([0.0, 400.0, 240.0, 50.0])),
            latency=draw(st.sampled_from([0.0, 0.001, 0.0042, 0.02])),
            name=group,
        )

    estimator = Estimator(
        draw(st.sampled_from(ESTIMATORS)), tuple(draw(st.floats(0.0, 0.05)) for _ in range(4))
    )
    sensors = {g: sensor(g) for g in SENSOR_GROUPS}
    return Sensing(**sensors, estimator=estimator, seed=draw(st.integers(0, 2**31)))


@st.composite
def closed_loop_states(draw, scenario):
    """A state of the closed loop: moderate angles, rates and errors, rotor thrusts in range."""
    x = np.zeros(N_STATE)
    for i in range(N_PLANT):
        span = 1.0 if i in (S.PHI, S.THETA) else 3.0
        x[i] = draw(st.floats(-span, span))
    for i in range(CONTROLLER_OFFSET, ROTOR_OFFSET):
        x[i] = draw(st.floats(-1.0, 1.0))
    if scenario.rotors is not None:
        for i in range(scenario.rotors.geometry.n_rotors):
            x[ROTOR_OFFSET + i] = draw(st.floats(0.0, 8.0))
    return x


# ---------------------------------------------------------------------------- comparisons


def _both_rhs(scenario: Scenario, x: np.ndarray, t: float):
    run = compile_run(scenario)
    x0 = run.x0.copy()
    _, ws = runner.initialise(x0, run.model)
    dx_c, sig_c = runner.rhs_and_signals(t, x.copy(), run.model, ws)
    loop = ClosedLoop(scenario)
    loop.sense(0, initial_state(scenario))  # the estimate the controllers read (as initialise)
    loop.start_up(initial_state(scenario))
    dx_r, sample = loop.derivative(t, x.copy())
    return dx_c, sig_c, dx_r, signal_vector(sample)


def assert_close(compiled, reference, tol, what):
    scale = max(float(np.max(np.abs(reference))), 1.0)
    err = np.abs(np.asarray(compiled) - np.asarray(reference))
    worst = int(np.argmax(err))
    assert err[worst] <= tol * scale, (
        f"{what}[{worst}]: compiled {compiled[worst]!r} vs reference {reference[worst]!r}"
    )


def _check_rhs(data, rotors):
    scenario = data.draw(scenarios(rotors=rotors))
    x = data.draw(closed_loop_states(scenario))
    t = data.draw(st.floats(0.0, 10.0))
    dx_c, sig_c, dx_r, sig_r = _both_rhs(scenario, x, t)
    tol = RHS_TOL if scenario.rotors is None else ROTOR_RHS_TOL
    assert_close(dx_c, dx_r, tol, "dx/dt")
    assert_close(sig_c[CHECKED_SIGNALS], sig_r[CHECKED_SIGNALS], tol, "signals")
    assert_close(sig_c, sig_r, tol, "all signals")


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_right_hand_sides_agree_at_random_states_and_times(data):
    _check_rhs(data, rotors=False)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_right_hand_sides_with_rotors_agree(data):
    _check_rhs(data, rotors=True)


@pytest.mark.parametrize("backend_state", ["filtered", "zero"])
def test_start_up_sets_the_same_initial_errors_and_filter_states(backend_state):
    sc = rotorsmc.paper_scenario("ismc").replace(
        architecture=OuterLoop(angle_rate_reference=backend_state)
    )
    run = compile_run(sc)
    x_c, ws = runner.initialise(run.x0.copy(), run.model)
    loop = ClosedLoop(sc)
    x_r = loop.start_up(initial_state(sc))
    np.testing.assert_allclose(x_c, x_r, rtol=RHS_TOL, atol=RHS_TOL)
    e0 = [ws[W_E0 + i] for i in range(8)]
    e0_r = [v for s in ("z", "phi", "theta", "psi") for v in loop.initial_errors[s]]
    np.testing.assert_allclose(e0, e0_r, rtol=RHS_TOL, atol=RHS_TOL)


# ------------------------------------------------------------------------------ closed loops


def _rc(law="corrected", switching="sign"):
    return RobustController.paper(law=law, switching=switching)


SHORT_RUNS = {
    "pd": dict(controller=PD()),
    "ismc-sign": dict(controller=ISMC()),
    "ismc-tanh": dict(controller=ISMC(switching="tanh", boundary_layer=0.05)),
    "rc-corrected-sign": dict(controller=_rc()),
    "rc-printed-saturation": dict(controller=_rc("printed", "saturation")),
    "rc-tanh": dict(controller=_rc("corrected", "tanh")),
    "rigid-body-ismc": dict(controller=ISMC(), vehicle=Vehicle(model="rigid_body")),
    "band-limited-pd": dict(disturbances=paper_disturbances("band_limited")),
    "per-step-ismc": dict(controller=ISMC(), disturbances=paper_disturbances("per_step")),
    "circle-rk4": dict(reference=Circle(radius=1.5), integrator="rk4"),
    "lissajous-euler": dict(reference=Lissajous(), integrator="euler"),
    "smoothed-table2-zero-rate": dict(
        reference=PaperTrajectory(z_transition=2.0),
        architecture=OuterLoop(angle_rate_reference="zero", virtual_thrust="action"),
    ),
    "rotors-failure": dict(
        rotors=RotorConfig(hexa_x(), failure=RotorFailure(2, 0.8, 0.3, True)),
    ),
    "tabulated-wind-ismc": dict(
        controller=ISMC(),
        disturbances=Disturbances(
            (
                *paper_disturbances().terms,
                Tabulated("accel_x", str(TABLE), "vx", scale=0.3),
                Tabulated("accel_z", str(TABLE), "ay", interpolation="zoh", scale=0.2),
                Tabulated("control_tau_theta", str(TABLE), "az", outside="zero", scale=0.1),
            )
        ),
    ),
    "dryden-ismc": dict(
        controller=ISMC(),
        disturbances=Disturbances(
            (
                *paper_disturbances().terms,
                Dryden(0.3, "severe", 10.0, mean_wind=(5.0, -2.0, 0.5)),
            )
        ),
    ),
    "mocap-rc": dict(controller=_rc(), sensing=mocap_sensing(seed=4)),
    "digital-rc-5-steps-mocap": dict(
        controller=dataclasses.replace(_rc(), sample_period=0.005), sensing=mocap_sensing()
    ),
    "digital-ismc-20-steps": dict(controller=ISMC(sample_period=0.02)),
    "imu-gnss-ismc": dict(controller=ISMC(), sensing=rotorsmc.sensing_preset("imu-gnss")),
    "every-sensor-option-low-pass-pd": dict(
        sensing=Sensing(
            position=Sensor(
                noise=0.002, bias=0.01, bias_walk=0.01, quantisation=1e-3, rate=100.0, latency=0.02
            ),
            velocity=Sensor(noise=0.01, rate=240.0, latency=0.0042),
            attitude=Sensor(noise=(1e-3, 1e-3, 3e-3), bias=(0.0, 0.002, -0.001), rate=400.0),
            rate=Sensor(noise=0.005, bias_walk=0.002, quantisation=1e-3),
            estimator=Estimator("low-pass", (0.01, 0.02, 0.0, 0.005)),
            seed=9,
        ),
    ),  # fmt: skip
    "tabulated-reference-pd": dict(
        reference=TabulatedReference(
            str(TABLE), {"x": "yaw", "y": "yaw_rate", "z": "yaw_acc", "vx": "vx"}
        ),
    ),
}
if UNITS_WIRED:
    SHORT_RUNS["wind-in-newtons-rc"] = dict(
        controller=_rc(),
        disturbances=Disturbances(
            (
                *paper_disturbances().terms,
                Tabulated("accel_y", str(TABLE), "vy", unit="N"),
                Tabulated("accel_phi", str(TABLE), "ax", unit="N m", scale=0.2),
                RandomHold("accel_psi", 0.1, 3.0, unit="N m"),
            )
        ),
    )


@pytest.mark.parametrize("case", sorted(SHORT_RUNS))
def test_closed_loops_of_a_few_seconds_agree(case):
    sc = rotorsmc.paper_scenario().replace(duration=2.0, log_every=1, **SHORT_RUNS[case])
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    assert (a.status, a.t_end) == (b.status, b.t_end)
    tol = RUN_TOL * (1e3 if sc.rotors is not None else 1.0)
    scale = np.maximum(np.abs(b.states).max(axis=0), 1.0)
    assert np.all(np.abs(a.states - b.states) <= tol * scale), case
    assert np.all(np.abs(a.controller_states - b.controller_states) <= tol * np.maximum(
        np.abs(b.controller_states).max(axis=0), 1.0)), case  # fmt: skip
    for k, v in b.metrics.items():
        assert math.isclose(a.metrics[k], v, rel_tol=1e3 * tol, abs_tol=1e3 * tol), k


@pytest.mark.parametrize("controller", ["pd", "ismc", "rc-paper", "rc-designed"])
def test_the_paper_scenario_gives_the_same_metrics_on_both_backends(controller):
    sc = rotorsmc.paper_scenario(controller).replace(log_every=0)
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    assert a.status == b.status
    assert round(a.t_end / sc.step) == round(b.t_end / sc.step)  # to the step
    assert set(a.metrics) == set(b.metrics)
    for k, v in a.metrics.items():
        assert math.isclose(b.metrics[k], v, rel_tol=1e-9, abs_tol=1e-12), (k, v, b.metrics[k])
