"""Integrators: tableau identities and measured orders of accuracy on the closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rotorsmc
from rotorsmc import ConfigError
from rotorsmc.conventions import N_PLANT
from rotorsmc.disturbance import Disturbances
from rotorsmc.integrator import BOGACKI_SHAMPINE, EULER, INTEGRATORS, RK4, ButcherTableau
from rotorsmc.reference import Circle
from rotorsmc.simulation import closed_loop_derivative


@pytest.mark.parametrize("tab", list(INTEGRATORS.values()), ids=list(INTEGRATORS))
def test_tableau_identities(tab):
    a, b, c = tab.arrays()
    np.testing.assert_allclose(a.sum(axis=1), c, atol=1e-15)
    assert b.sum() == pytest.approx(1.0, abs=1e-15)
    if tab.order >= 2:
        assert b @ c == pytest.approx(0.5, abs=1e-15)
    if tab.order >= 3:
        assert b @ c**2 == pytest.approx(1 / 3, abs=1e-15)
        assert b @ a @ c == pytest.approx(1 / 6, abs=1e-15)


def test_bogacki_shampine_matches_scipy_rk23():
    from scipy.integrate._ivp.rk import RK23

    np.testing.assert_allclose(BOGACKI_SHAMPINE.arrays()[0], RK23.A, atol=1e-16)
    np.testing.assert_allclose(BOGACKI_SHAMPINE.arrays()[1], RK23.B, atol=1e-16)
    np.testing.assert_allclose(BOGACKI_SHAMPINE.arrays()[2], RK23.C, atol=1e-16)


def test_bad_tableau_rejected():
    with pytest.raises(ConfigError):
        ButcherTableau("bad", a=((0.0, 0.0), (0.3, 0.0)), b=(0.5, 0.5), c=(0.0, 0.5), order=2)


def _smooth_scenario(integrator: str, step: float) -> rotorsmc.Scenario:
    x0 = [0.3, 0.0, 0.2, 0.1, 1.2, 0.0, 0.05, 0.0, -0.04, 0.0, 0.1, 0.0]
    return rotorsmc.Scenario(
        name="smooth",
        duration=2.0,
        step=step,
        integrator=integrator,
        initial_state=tuple(x0),
        reference=Circle(center=(0.0, 0.0, 1.0), radius=0.5, angular_rate=0.8),
        disturbances=Disturbances(),
        log_every=0,
    )


@pytest.fixture(scope="module")
def reference_solution():
    f, x0 = closed_loop_derivative(_smooth_scenario("bs3", 0.001))
    sol = solve_ivp(f, (0.0, 2.0), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def _final_error(integrator, step, reference):
    sc = _smooth_scenario(integrator, step).replace(log_every=round(2.0 / step))
    r = rotorsmc.simulate(sc)
    return np.max(np.abs(r.states[-1] - reference[:N_PLANT]))


@pytest.mark.parametrize(("name", "order"), [("bs3", 3), ("rk4", 4), ("euler", 1)])
def test_order_of_accuracy(name, order, reference_solution):
    steps = (0.008, 0.004, 0.002) if name != "euler" else (0.002, 0.001, 0.0005)
    errors = [_final_error(name, h, reference_solution) for h in steps]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    print(name, "errors", errors, "ratios", ratios)
    expected = 2.0**order
    for r in ratios:
        assert 0.7 * expected < r < 1.3 * expected, (name, errors)


def test_registered_orders():
    assert (BOGACKI_SHAMPINE.order, RK4.order, EULER.order) == (3, 4, 1)
