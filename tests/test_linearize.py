"""rotorsmc.linearize: the Jacobians of the reference model against the hand-written hover
linearisation, an independent finite difference, the second-order remainder, and the closed
loop's poles against its nonlinear response.

Tolerances. A central difference with step h has truncation error h² |f'''|/6 and rounding
error about ε |f|/h (ε = 2.2e-16). With the default h = ε^(1/3) max(|v|, 1) ≈ 6e-6 and |f|,
|f'''| of order g ≈ 10 here (the thrust acceleration and its trigonometric derivatives), these
are 6e-11 and 4e-10: hence 1e-9 absolute on entries of order 1-10. The independent difference
uses h = 1e-4: truncation 1.7e-9 |f'''| ≈ 2e-8, rounding 2e-11, so 1e-6 relative to the
largest entry leaves a margin of about 50.
"""

from __future__ import annotations

import math
import sys

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import rotorsmc
from rotorsmc import ConfigError, Linearization, OperatingPoint, RotorsmcError, linearize
from rotorsmc.architecture import OuterLoop
from rotorsmc.controllers import ISMC, PD, RobustController
from rotorsmc.conventions import N_STATE, STATE_NAMES
from rotorsmc.disturbance import Disturbances
from rotorsmc.linear.linearize import DEFAULT_RELATIVE_STEP, hover_linearization
from rotorsmc.reference import Hover
from rotorsmc.reference_model import ClosedLoop
from rotorsmc.reference_model.plant import Attitude, Wrench, accelerations
from rotorsmc.vehicle import Vehicle

HOVER_TOLERANCE = 1e-9  # absolute, entries of order 1-10 (module docstring)
INDEPENDENT_TOLERANCE = 1e-6  # relative to the largest entry (module docstring)

CROSS_INERTIA = Vehicle(model="rigid_body", Ixy=0.021, Iyz=-0.017)
VEHICLES = {"paper": Vehicle(), "rigid_body": Vehicle(model="rigid_body"), "cross": CROSS_INERTIA}
TILTED = (0.3, -0.4, 1.2, 0.5, 2.0, -0.3, 0.25, 0.7, -0.35, -0.9, 0.6, 1.1)  # rad, rad/s
TILTED_INPUTS = {"virtual": (0.8, 0.12, -0.07, 0.05), "wrench": (33.0, 0.12, -0.07, 0.05)}


def rate_by_hand(vehicle: Vehicle, state, inputs, kind: str) -> np.ndarray:
    """dx̄/dt assembled here from the plant's accelerations (not linearize's plant_rate)."""
    x, vx, y, vy, z, vz, phi, p, theta, q, psi, r = state
    u0, tau_phi, tau_theta, tau_psi = inputs
    thrust = (
        vehicle.mass * (vehicle.gravity + u0) / (math.cos(phi) * math.cos(theta))
        if kind == "virtual"
        else u0
    )
    acc = accelerations(
        vehicle, Attitude(phi, theta, psi, p, q, r), Wrench(thrust, tau_phi, tau_theta, tau_psi)
    )
    return np.array([vx, acc[0], vy, acc[1], vz, acc[2], p, acc[3], q, acc[4], r, acc[5]])


def independent_jacobian(function, point, h=1e-4):
    point = np.asarray(point, dtype=float)
    out = []
    for j in range(point.size):
        e = np.zeros(point.size)
        e[j] = h
        out.append((function(point + e) - function(point - e)) / (2 * h))
    return np.column_stack(out)


# ------------------------------------------------------------------------------- plant


@pytest.mark.parametrize("kind", ["virtual", "wrench"])
@pytest.mark.parametrize("vehicle", VEHICLES.values(), ids=VEHICLES.keys())
@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_hover_jacobian_matches_the_written_out_hover_model(kind, vehicle, yaw):
    scenario = rotorsmc.Scenario(vehicle=vehicle, reference=Hover((1.0, -2.0, 3.0), yaw=yaw))
    numeric = linearize(scenario, inputs=kind)
    written = hover_linearization(vehicle, inputs=kind, yaw=yaw)
    assert numeric.operating_point.state[:6] == (1.0, 0.0, -2.0, 0.0, 3.0, 0.0)
    assert np.abs(numeric.A - written.A).max() <= HOVER_TOLERANCE
    assert np.abs(numeric.B - written.B).max() <= HOVER_TOLERANCE
    assert np.abs(numeric.rate_at_operating_point).max() <= 1e-12  # hover is an equilibrium


def test_hover_model_is_the_textbook_one():
    v = Vehicle()
    lin = hover_linearization(v)
    i = {n: k for k, n in enumerate(STATE_NAMES)}
    g = v.gravity
    assert lin.A[i["vx"], i["theta"]] == g and lin.A[i["vx"], i["phi"]] == 0.0
    assert lin.A[i["vy"], i["phi"]] == -g and lin.A[i["vy"], i["theta"]] == 0.0
    a1 = v.Ixx * v.Izz - v.Ixz**2
    angular = lin.B[[i["phi_dot"], i["theta_dot"], i["psi_dot"]], 1:]
    np.testing.assert_allclose(angular, np.linalg.inv(v.inertia_matrix), rtol=1e-14)
    assert angular[0, 2] == pytest.approx(-v.Ixz / a1) and angular[0, 2] > 0  # Ixz < 0
    assert lin.B[i["vz"], 0] == 1.0
    wrench = hover_linearization(v, inputs="wrench")
    assert wrench.B[i["vz"], 0] == pytest.approx(1.0 / v.mass)
    assert wrench.operating_point.inputs == (v.mass * g, 0.0, 0.0, 0.0)


def test_mass_uncertainty_trims_the_virtual_thrust():
    """The true plant 10 % heavier: ū_z = 0.1 g holds hover, and ∂z̈/∂ū_z = m_nom/m."""
    scenario = rotorsmc.Scenario(uncertainty=rotorsmc.scenario.Uncertainty(mass=0.1))
    lin = linearize(scenario)
    assert lin.operating_point.inputs[0] == pytest.approx(0.1 * 9.81)
    assert np.abs(lin.rate_at_operating_point).max() <= 1e-12
    assert lin.B[5, 0] == pytest.approx(1.0 / 1.1, rel=1e-9)


@pytest.mark.parametrize("kind", ["virtual", "wrench"])
@pytest.mark.parametrize("vehicle", VEHICLES.values(), ids=VEHICLES.keys())
def test_tilted_spinning_point_matches_an_independent_difference(kind, vehicle):
    scenario = rotorsmc.Scenario(vehicle=vehicle)
    point = OperatingPoint(TILTED, TILTED_INPUTS[kind])
    lin = linearize(scenario, point, inputs=kind)

    def f(v):
        return rate_by_hand(vehicle, v[:12], v[12:], kind)

    expected = independent_jacobian(f, np.concatenate([TILTED, TILTED_INPUTS[kind]]))
    got = np.hstack([lin.A, lin.B])
    scale = np.abs(expected).max()
    assert np.abs(got - expected).max() <= INDEPENDENT_TOLERANCE * scale
    np.testing.assert_allclose(lin.rate_at_operating_point, f(np.r_[TILTED, TILTED_INPUTS[kind]]))
    # the point is no equilibrium, and the rates make the angular rows depend on the rates
    assert np.abs(lin.A[7:12:2][:, 7:12:2]).max() > 0.01


def test_mapping_operating_point_and_hover_trim():
    scenario = rotorsmc.Scenario()
    lin = linearize(scenario, {"state": TILTED}, inputs="wrench")
    assert lin.operating_point.inputs == (scenario.vehicle.hover_thrust, 0.0, 0.0, 0.0)
    assert lin.operating_point.state == TILTED


def remainder(function, jacobian, point, direction, size):
    return np.linalg.norm(
        function(point + size * direction) - function(point) - size * jacobian @ direction
    )


@settings(max_examples=8, deadline=None)
@given(
    angles=st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3),
    rates=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
    torques=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    thrust=st.floats(-3.0, 3.0),
    signs=st.lists(st.sampled_from([-1.0, 1.0]), min_size=16, max_size=16),
    sizes=st.lists(st.floats(0.5, 1.0), min_size=16, max_size=16),
    model=st.sampled_from(["paper", "rigid_body"]),
    kind=st.sampled_from(["virtual", "wrench"]),
)
def test_jacobian_predicts_the_change_to_second_order(
    angles, rates, torques, thrust, signs, sizes, model, kind
):
    """|f(v0 + s d) − f(v0) − J s d| = O(s²): halving s quarters it."""
    vehicle = Vehicle(model=model)
    state = np.zeros(12)
    state[[6, 8, 10]] = angles
    state[[7, 9, 11]] = rates
    state[[1, 3, 5]] = rates[::-1]
    u0 = thrust if kind == "virtual" else vehicle.hover_thrust + 5.0 * thrust
    inputs = np.array([u0, *torques])
    lin = linearize(rotorsmc.Scenario(vehicle=vehicle), OperatingPoint(state, inputs), inputs=kind)
    jacobian = np.hstack([lin.A, lin.B])
    point = np.concatenate([state, inputs])
    direction = np.array(signs) * np.array(sizes)

    def f(v):
        return rate_by_hand(vehicle, v[:12], v[12:], kind)

    large = remainder(f, jacobian, point, direction, 1e-3)
    small = remainder(f, jacobian, point, direction, 5e-4)
    assert large > 1e-10  # the curvature along d is not negligible
    assert 3.8 <= large / small <= 4.2


# ------------------------------------------------------------------------- closed loop


def held_loop(scenario: Scenario, lin: Linearization) -> tuple[ClosedLoop, np.ndarray]:
    """The reference model's closed loop as linearize holds it, started at the point."""
    state = lin.operating_point.state
    held = scenario.replace(
        reference=Hover((state[0], state[2], state[4]), yaw=state[10]),
        disturbances=Disturbances(),
        initial_state=state,
    )
    loop = ClosedLoop(held)
    x0 = np.zeros(N_STATE)
    x0[:12] = state
    return loop, loop.start_up(x0)


def rk4(loop, x, h, n):
    f = lambda y: loop.derivative(0.0, y)[0]  # noqa: E731
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


Scenario = rotorsmc.Scenario


def test_pd_closed_loop_at_hover_is_stable_with_the_z_poles_of_its_gains(paper):
    lin = linearize(paper, controller="scenario")
    assert lin.system == "closed_loop" and lin.A.shape == (15, 15)
    assert lin.is_stable()
    assert lin.eigenvalues().real.max() < -0.3
    assert np.abs(lin.rate_at_operating_point).max() <= 1e-12
    # z decouples at hover: s² + kd s + kp with the paper's kpz = 2, kdz = 1
    kp, kd = paper.controller.gains["z"]
    z_poles = np.roots([1.0, kd, kp])
    for pole in z_poles:
        assert np.abs(lin.eigenvalues() - pole).min() <= 1e-8
    # the filters' pole -1/τ (three filters)
    tau = paper.architecture.filter_time_constant
    assert np.sum(np.abs(lin.eigenvalues() + 1 / tau) < 0.2) == 3


@pytest.mark.parametrize(
    ("controller", "h"),
    [(PD(), 1e-4), (ISMC(switching="tanh"), 1e-7)],
    ids=["pd", "ismc-tanh"],
)
def test_closed_loop_matches_an_independent_difference_of_the_reference_model(controller, h):
    """PD's rates vary on the SI scale (h = 1e-4 as for the plant). ISMC's tanh(σ/ε) bends
    within |σ| < ε = 0.01, and σ moves by G2/τ ≈ 5.5 per unit of a filter state: a width of
    1.8e-3, on which h = 1e-7 has relative truncation (h/1.8e-3)²/3 ≈ 1e-9 and rounding
    ε |f|/h ≈ 1e-5 absolute on entries of 3.6e4 (3e-10 relative)."""
    scenario = Scenario(controller=controller, reference=Hover((0.0, 0.0, 2.0)))
    lin = linearize(scenario, controller="scenario")
    loop, x0 = held_loop(scenario, lin)
    idx = list(lin.state_indices)

    def f(v):
        x = x0.copy()
        x[idx] = v
        return loop.derivative(0.0, x)[0][idx]

    expected = independent_jacobian(f, x0[idx], h=h)
    assert np.abs(lin.A - expected).max() <= INDEPENDENT_TOLERANCE * np.abs(expected).max()


def test_ismc_sliding_pole_is_its_boundary_layer_gain():
    """z decouples at hover (eq 41 makes z̈ = ū_z): with sat(σ/ε), σ̇ = −G2² b² ρ/ε σ, a pole
    at −0.15² · 100/0.01 = −225 1/s beside the PD pair."""
    controller = ISMC(switching="saturation")
    lin = linearize(Scenario(controller=controller), controller="scenario")
    g2, rho = controller.G["z"][1], controller.rho["z"]
    pole = -(g2**2) * rho / controller.boundary_layer
    assert np.abs(lin.eigenvalues() - pole).min() <= 1e-9 * abs(pole)
    assert lin.A.shape == (19, 19)  # ISMC integrates one state per subsystem


def test_rc_poles_do_not_depend_on_the_step():
    """The RC's Φ bends on 1e-5 of a filter state (linearize.switching_scales): its poles come
    out the same for relative steps from 1e-3 to 1e-7."""
    scenario = Scenario(controller=RobustController.paper(switching="tanh"))
    poles = [
        linearize(scenario, controller="scenario", step=step).eigenvalues()
        for step in (1e-3, 1e-5, 1e-7)
    ]
    for other in poles[1:]:
        assert np.abs(other - poles[0]).max() <= 1e-6 * np.abs(poles[0]).max()
    assert np.all(poles[0].real < 0)


def test_destabilising_outer_loop_gain_makes_the_closed_loop_unstable():
    """A fast outer loop (k1 = k3 = 4 s⁻², lightly damped) over the paper's PD attitude loops
    breaks the time-scale separation of docs/paper-notes.md A2."""
    fast = Scenario(architecture=OuterLoop(k1=4.0, k2=0.5, k3=4.0, k4=0.5))
    lin = linearize(fast, controller=PD())
    assert not lin.is_stable()
    assert lin.eigenvalues()[0].real > 0.3
    assert linearize(Scenario(), controller=PD()).is_stable()


@pytest.mark.parametrize(
    ("controller", "size"),
    [
        (PD(), 1e-4),
        (ISMC(switching="saturation"), 1e-4),
        (RobustController.paper(switching="tanh"), 1e-6),
    ],
    ids=["pd", "ismc", "rc"],
)
def test_linear_closed_loop_predicts_the_nonlinear_response(controller, size):
    """exp(A T) δ0 against the reference model integrated from x0 + δ0 (RK4, h = 2 ms; the
    stiffest pole, -795 1/s, times h is inside RK4's stability region). The relative
    difference is O(|δ0|) (measured 6e-5 PD, 1.4e-4 ISMC at 1e-4); the RC leaves its boundary
    layer beyond 1e-5 of a filter state, so it starts 1e-6 away (measured 3.3e-5)."""
    scenario = Scenario(controller=controller, reference=Hover((1.0, 2.0, 3.0), yaw=0.3))
    lin = linearize(scenario, controller="scenario")
    assert lin.is_stable()
    loop, x0 = held_loop(scenario, lin)
    idx = list(lin.state_indices)
    rng = np.random.default_rng(0)
    delta = size * rng.standard_normal(len(idx))
    start = x0.copy()
    start[idx] += delta
    duration, h = 1.0, 0.002
    nonlinear = rk4(loop, start, h, round(duration / h))[idx] - x0[idx]
    linear = scipy.linalg.expm(lin.A * duration) @ delta
    assert np.linalg.norm(nonlinear - linear) <= 1e-3 * np.linalg.norm(linear)


def test_closed_loop_b_is_the_plant_b_at_hover():
    """The closed loop's inputs are added to the controller's outputs: the plant rows of B
    are the plant's B, the filter rows zero."""
    cl = linearize(Scenario(), controller="pd")
    plant = linearize(Scenario())
    assert np.abs(cl.B[:12] - plant.B).max() <= HOVER_TOLERANCE
    assert np.abs(cl.B[12:]).max() == 0.0
    assert cl.operating_point.inputs == (0.0, 0.0, 0.0, 0.0)
    cl_wrench = linearize(Scenario(), controller="pd", inputs="wrench")
    plant_wrench = linearize(Scenario(), inputs="wrench")
    assert np.abs(cl_wrench.B[:12] - plant_wrench.B).max() <= HOVER_TOLERANCE
    assert cl_wrench.operating_point.inputs[0] == pytest.approx(Scenario().vehicle.hover_thrust)
    np.testing.assert_array_equal(cl_wrench.A, cl.A)


# ------------------------------------------------------------------- LQR, StateSpace


def test_lqr_on_the_hover_model_stabilises_the_plant_linearisation():
    lin = linearize(rotorsmc.paper_scenario("pd"))
    assert not lin.is_stable()  # the open-loop plant: chains of integrators
    Q = np.diag([1, 0.1, 1, 0.1, 10, 1, 1, 0.1, 1, 0.1, 1, 0.1])
    R = np.diag([0.1, 1.0, 1.0, 1.0])
    K, _, _ = control.lqr(lin.A, lin.B, Q, R)
    closed = np.linalg.eigvals(lin.A - lin.B @ K)
    assert closed.real.max() < -0.05


def test_to_statespace_has_our_matrices_and_names():
    lin = linearize(Scenario(), controller="pd")
    ss = lin.to_statespace()
    assert isinstance(ss, control.StateSpace)
    assert (ss.nstates, ss.ninputs, ss.noutputs) == (15, 4, 15)
    np.testing.assert_array_equal(ss.A, lin.A)
    np.testing.assert_array_equal(ss.B, lin.B)
    np.testing.assert_array_equal(ss.C, np.eye(15))
    np.testing.assert_array_equal(ss.D, np.zeros((15, 4)))
    assert tuple(ss.state_labels) == lin.state_names
    assert tuple(ss.input_labels) == ("uz_bar", "tau_phi", "tau_theta", "tau_psi")


def test_to_statespace_without_python_control_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)  # import control then fails
    with pytest.raises(RotorsmcError) as err:
        linearize(Scenario()).to_statespace()
    assert "pip install rotorsmc[control]" in str(err.value) and "\n" not in str(err.value)


def test_linearization_is_frozen_and_read_only():
    lin = linearize(Scenario())
    with pytest.raises(AttributeError):
        lin.A = np.zeros((12, 12))
    with pytest.raises(ValueError):
        lin.A[0, 0] = 1.0


def test_default_step_is_the_cube_root_of_epsilon():
    assert DEFAULT_RELATIVE_STEP == pytest.approx(6.055e-6, rel=1e-3)
    coarse = linearize(Scenario(), {"state": TILTED}, step=1e-3)
    fine = linearize(Scenario(), {"state": TILTED})
    assert 1e-9 < np.abs(coarse.A - fine.A).max() < 1e-4  # O(h²) with h = 1e-3


# -------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"at": {"state": [0.0] * 13}}, "operating_point.state"),
        ({"at": {"state": [0.0] * 12, "inputs": [0.0] * 3}}, "operating_point.inputs"),
        ({"at": {"state": [0.0] * 6 + [math.nan] + [0.0] * 5}}, "operating_point.state[6]"),
        ({"at": {"state": [0.0] * 12, "inputs": [0, math.inf, 0, 0]}}, "operating_point.inputs[1]"),
        ({"at": {"state": [0.0] * 8 + [1.6] + [0.0] * 3}}, "operating_point.state.theta"),
        ({"at": {"position": [0.0] * 12}}, "at.position"),
        ({"at": [0.0] * 12}, "at"),
        ({"inputs": "thrust"}, "inputs"),
        ({"step": 0.0}, "step"),
        ({"controller": ISMC()}, "controller.switching"),
        ({"controller": "rc"}, "controller.switching"),
        ({"controller": "no-such-controller"}, "controller"),
        ({"controller": 3}, "controller"),
    ],
)
def test_bad_input_is_a_one_line_config_error(kwargs, field):
    with pytest.raises(ConfigError) as err:
        linearize(Scenario(), **kwargs)
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_sign_switching_error_suggests_a_smooth_one():
    with pytest.raises(ConfigError, match="saturation.*tanh"):
        linearize(Scenario(controller=ISMC()), controller="scenario")


def test_rotors_are_refused_in_the_closed_loop():
    from rotorsmc.rotors.config import rotor_config_from_dict

    scenario = Scenario(rotors=rotor_config_from_dict({}))
    linearize(scenario)  # the plant takes the wrench: rotors do not matter
    with pytest.raises(ConfigError) as err:
        linearize(scenario, controller="pd")
    assert err.value.field == "rotors"


def test_docs_lqr_example_runs():
    """The example of docs/linearize.md designs a stabilising LQR on the hover model."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "linearize.md").read_text()
    (code,) = [b.split("\n", 1)[1] for b in text.split("```")[1::2] if b.startswith("python")]
    namespace: dict = {}
    exec(compile(code, "docs/linearize.md", "exec"), namespace)
    assert namespace["K"].shape == (4, 12)
    assert namespace["poles"].real.max() < 0


def test_import_rotorsmc_leaves_python_control_alone():
    import subprocess

    code = "import sys, rotorsmc\nassert 'control' not in sys.modules, 'control imported'"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
