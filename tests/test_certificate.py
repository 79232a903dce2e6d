"""The certificate checked on flights: a linear double integrator in closed form.

GIVEN the double integrator ``ẍ = u + ξ`` (T = diag(-1, 1), z1 pole -p) under the RC, and a
disturbance in the direction that leaves the adjoint variable undisturbed
(``T ξ = [1, -R]ᵀ d``, so ``[R, I] T ξ = 0`` and ``ż1 = -p z1 + d`` exactly in the sliding
phase), the ellipsoid is known in closed form (the LMI's boundary ``X = 1/(ε p)``, ``α2 = p``:
``b = ζ̄/p``) and so is the reach time (``|Φ(0)|/α1`` with ``Φ(0) = K1(z2 - p z1) + K3 p z2``).
WHEN the disturbance stays within ζ̄ THEN the flight never leaves eq 31's envelope after the
reach time; a disturbance above ζ̄ is an assumption failure, not a broken bound; and a
certificate with its bound halved is broken on a flight where the right one holds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotorsmc.design.certificate import certificate_for_linear_rc
from rotorsmc.design.certificate_signals import linear_signals
from rotorsmc.design.certificate_verdict import verdict
from rotorsmc.design.pipeline import chattering_band, filter_l1_norm
from rotorsmc.design.surface_filter import surface_gains
from rotorsmc.linear.rc import DOUBLE_INTEGRATOR, LinearRC
from rotorsmc.linear.simulation import LinearDisturbance, simulate_linear

POLE = 2.0  # rad/s
EPS = 2.9e-5
D_BAR = 0.3  # bound of the planted disturbance d (z1 units per second)
H = 1e-3
T_MAT = np.diag([-1.0, 1.0])
R = -POLE  # z1 pole 𝒜11 - 𝒜12 R = 0 - (-1)(-p) = -p
E_DIR = np.linalg.inv(T_MAT) @ np.array([[1.0], [-R]])  # T E = [1, -R]: [R, I] T E = 0
GAINS = surface_gains(8.0, 0.9)
ALPHA1 = 20.0


def _rc(rho: float) -> LinearRC:
    return LinearRC.build(
        DOUBLE_INTEGRATOR,
        [[0.0], [1.0]],
        T=T_MAT,
        R=R,
        K1=GAINS.K1,
        K2=GAINS.K2,
        K3=GAINS.K3,
        rho=rho,
    )


CHI_BAR = GAINS.K3 * POLE**2 * D_BAR  # |M4 T E| d̄ = K3 |Q1 - Q2 R| d̄, Q1 = 0, Q2 = R 𝒜12
RC = _rc(ALPHA1 + 3.0 * CHI_BAR)  # margin for the planted 2 ζ̄ as well


def _certificate(x0=(0.0, 0.0)):
    return certificate_for_linear_rc(
        RC,
        X=[[1.0 / (EPS * POLE)]],
        alpha2=POLE,
        epsilon=EPS,
        E=E_DIR,
        w_bound=[D_BAR],
        step=H,
        x0=x0,
        name="double-integrator",
    )


def _zeta_bar_closed_form() -> float:
    band = chattering_band("sign", float(RC.rho[0]), CHI_BAR, H, 0.01, "bs3")
    l1 = filter_l1_norm(GAINS.K1, GAINS.K2, GAINS.K3)
    return D_BAR + 1.0 * (l1 / GAINS.K3) * band  # |𝒜12| = 1, ξ̄1 = d


def _fly(dist: LinearDisturbance, x0=(0.0, 0.0), duration=3.0, cert=None):
    cert = _certificate(x0) if cert is None else cert
    resp = simulate_linear(RC, np.array(x0, dtype=float), duration, H, dist)
    return verdict(linear_signals(resp, cert, dist), cert), resp


def test_closed_form_ellipsoid_and_reach_time():
    cert = _certificate((0.05, -0.1))
    zb = _zeta_bar_closed_form()
    assert cert.zeta_bar == pytest.approx(zb, rel=1e-12)
    assert cert.chi_bound == pytest.approx(CHI_BAR, rel=1e-12)
    assert cert.ultimate_bound == pytest.approx(zb / POLE, rel=1e-12)
    assert cert.level == pytest.approx(EPS * zb**2 / POLE, rel=1e-12)
    z1, z2 = -0.05, -0.1  # z = T x
    phi0 = GAINS.K1 * (z2 + R * z1) + GAINS.K3 * (R * -1.0) * z2
    assert cert.Phi0 == pytest.approx(abs(phi0), rel=1e-12)
    assert cert.reach_time == pytest.approx(abs(phi0) / (RC.rho[0] - CHI_BAR), rel=1e-12)


def test_lmi_design_finds_the_closed_form_point():
    from rotorsmc.design.ellipsoid_lmi import design_lmi

    ts = RC.system
    lmi = design_lmi(ts.A11, ts.A12, pole_bound=POLE, epsilon=EPS)
    assert float(lmi.R[0, 0]) == pytest.approx(R, rel=1e-4)
    assert lmi.alpha2 == pytest.approx(POLE, rel=1e-3)
    assert lmi.epsilon * float(lmi.X[0, 0]) == pytest.approx(1.0 / POLE, rel=1e-3)


disturbances = st.tuples(
    st.floats(0.0, 1.0),  # share of d̄ in the constant
    st.floats(0.0, 1.0),  # share in the cosine (the rest in held values)
    st.floats(0.1, 40.0),  # ω, rad/s
    st.floats(0.0, 2 * math.pi),
    st.integers(0, 2**31 - 1),
)


def _disturbance(params) -> LinearDisturbance:
    c_share, a_share, omega, phase, seed = params
    rng = np.random.default_rng(seed)
    c = D_BAR * c_share * rng.choice([-1.0, 1.0])
    a = (D_BAR - abs(c)) * a_share
    hold = (D_BAR - abs(c) - a) * rng.uniform(-1.0, 1.0, size=(13, 1))
    return LinearDisturbance(
        E=E_DIR,
        offset=[c],
        amplitude=[a],
        angular_frequency=[omega],
        phase=[phase],
        hold_values=hold,
        hold_frequency=4.0,
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disturbances)
def test_on_the_surface_inside_the_assumption_the_bound_holds(params):
    """From the origin (Φ(0) = 0, the surface filter at rest) every |d| <= d̄ keeps
    ||ζ|| <= ζ̄ (D11's argument), and the flight never leaves the envelope."""
    dist = _disturbance(params)
    v, _ = _fly(dist)
    assert v.assumption.held, v.summary
    assert v.bound.status == "held", v.summary
    assert v.bound.worst_ratio <= 1.0 + 1e-6
    assert v.reached_on_time


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disturbances, st.floats(-0.3, 0.3), st.floats(-0.5, 0.5))
def test_after_the_reach_inside_the_assumption_never_outside(params, x1, x2):
    """From any start: the surface is reached by the predicted time, and wherever the
    assumption held since the anchor the level is within eq 31's envelope (never broken)."""
    dist = _disturbance(params)
    v, _ = _fly(dist, x0=(x1, x2))
    assert v.reached_on_time, v.summary
    assert v.bound.status != "broken", v.summary
    if v.assumption.held:
        assert v.bound.status == "held"


def test_planted_disturbance_above_zeta_bar_is_an_assumption_failure():
    zb = _certificate().zeta_bar
    dist = LinearDisturbance(E=E_DIR, offset=[2.0 * zb])
    v, resp = _fly(dist, duration=4.0)
    # z1 settles at 2 ζ̄/p = twice the ultimate bound: outside the certified ellipsoid ...
    assert np.max(np.abs(resp.z[:, 0])) > 1.9 * _certificate().ultimate_bound
    assert v.bound.exceeded_without_assumption
    # ... reported as the assumption failing, not as a broken bound.
    assert not v.assumption.held
    assert v.assumption.worst_ratio == pytest.approx(2.0, rel=0.02)
    assert v.bound.status in ("held", "uncertified")
    assert "assumption failed" in v.summary and "BROKEN" not in v.summary


def test_halved_bound_is_broken_where_the_right_one_holds():
    dist = LinearDisturbance(E=E_DIR, offset=[0.95 * D_BAR])
    right = _certificate()
    v, _ = _fly(dist, duration=5.0, cert=right)
    assert v.assumption.held and v.bound.status == "held"
    assert 0.8 < v.bound.worst_ratio_settled <= 1.0
    wrong = right.with_bound_scaled(0.5)
    assert wrong.ultimate_bound == pytest.approx(0.5 * right.ultimate_bound)
    w, _ = _fly(dist, duration=5.0, cert=wrong)
    assert w.assumption.held  # same ζ̄: the flight is inside the assumption
    assert w.bound.status == "broken"
    assert w.bound.worst_ratio > 1.5 and w.bound.time_outside > 1.0
    assert "BROKEN" in w.summary
