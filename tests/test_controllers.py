"""Tests of the controllers: the general RC (eq 6-16), its pin to the hexarotor kernel, ISMC.

GIVEN/WHEN/THEN in the docstrings; the numbers come from the mathematics in
:mod:`rotorsmc.linear.rc` (closed loop = z1 poles + surface roots + zeros, eq 14's erratum).
Run with ``pytest -s`` to see the measured numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import rotorsmc
from rotorsmc.compiled.laws import controller_law
from rotorsmc.compiled.layout import RC_KIND
from rotorsmc.controllers import ISMC, PD, RCSubsystem, RobustController
from rotorsmc.conventions import SUBSYSTEMS, S
from rotorsmc.design.surface_filter import surface_gains
from rotorsmc.disturbance import Constant, Cosine, Disturbances
from rotorsmc.errors import ConfigError
from rotorsmc.linear.rc import DOUBLE_INTEGRATOR, LinearRC
from rotorsmc.linear.simulation import LinearDisturbance, simulate_linear
from rotorsmc.reference import Hover
from rotorsmc.scenario import Scenario
from rotorsmc.vehicle import Vehicle

H = 1e-3  # the paper's step, s
VEHICLE = Vehicle()
B_THETA = VEHICLE.input_gains["theta"]  # 1/Iyy


def theta_channel(law: str = "corrected", rho: float = 0.0) -> LinearRC:
    """A θ-like channel: z1 pole at -3 rad/s, surface ωn = 8 rad/s, ζ = 0.9, K3 = 1."""
    K = surface_gains(8.0, 0.9, 1.0)
    return LinearRC.build(
        DOUBLE_INTEGRATOR,
        [0.0, B_THETA],
        T=np.diag([-1.0, 1.0]),
        R=-3.0,
        K1=K.K1,
        K2=K.K2,
        K3=K.K3,
        rho=rho,
        law=law,
    )


def bs3_tolerance(duration: float, rate: float, scale: float, h: float) -> float:
    """10x the leading global error of BS3 on modes up to ``rate``: T |λ|⁴ h³ / 24 · scale."""
    return 10.0 * duration * rate**4 * h**3 / 24.0 * scale


# --------------------------------------------------------------------------------------------
# The linear closed loop for ρ = 0 (eq 14 corrected and printed)
# --------------------------------------------------------------------------------------------


def closed_form_from_poles(rc: LinearRC, x0: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """The corrected closed loop written with its poles only (double integrator, ρ = 0).

    Φ is conserved, so ``K3 φ̈ + K1 φ̇ + K2 φ = 0``: ``φ = c1 e^{s1 t} + c2 e^{s2 t}`` with the
    surface roots s1, s2 and c from φ(0), φ̇(0). Then ``ż1 = λ z1 + 𝒜12 φ`` with the z1 pole λ:
    ``z1 = e^{λt} z1(0) + 𝒜12 Σ c_i (e^{s_i t} - e^{λ t}) / (s_i - λ)``.
    """
    ts = rc.system
    s1, s2 = rc.surface_roots()[0]
    lam = rc.z1_poles()[0]
    z0 = rc.T @ x0
    phi0 = z0[1] + rc.R[0, 0] * z0[0]
    rate0 = rc.Q1[0, 0] * z0[0] + rc.Q2[0, 0] * z0[1]  # u(0) = 0
    c1 = (rate0 - s2 * phi0) / (s1 - s2)
    c2 = phi0 - c1
    e = {k: np.exp(k_s * t) for k, k_s in (("1", s1), ("2", s2), ("l", lam))}
    phi = c1 * e["1"] + c2 * e["2"]
    rate = c1 * s1 * e["1"] + c2 * s2 * e["2"]
    a12 = ts.A12[0, 0]
    z1 = e["l"] * z0[0] + a12 * (
        c1 * (e["1"] - e["l"]) / (s1 - lam) + c2 * (e["2"] - e["l"]) / (s2 - lam)
    )
    z2 = phi - rc.R[0, 0] * z1
    u = (rate - rc.Q1[0, 0] * z1 - rc.Q2[0, 0] * z2) / ts.B2[0, 0]
    integral = c1 * (e["1"] - 1.0) / s1 + c2 * (e["2"] - 1.0) / s2
    x = np.linalg.solve(rc.T, np.vstack([z1, z2])).T
    return {"x": x.real, "integral": integral.real, "u": u.real, "phi": phi.real}


def test_corrected_closed_loop_matches_the_closed_form_of_its_poles(capsys):
    """GIVEN the θ channel with ρ = 0 and no disturbance
    WHEN it is simulated with BS3 at h = 1 ms
    THEN the eigenvalues are the z1 pole, the surface roots and one zero (Φ is conserved), and
    the response equals both expm(A_cl t) and the closed form built from those poles, within
    BS3's O(h³) error (the error falls 8x when h halves)."""
    rc = theta_channel()
    eig = rc.closed_loop_eigenvalues()
    expected = np.sort_complex(np.concatenate([rc.z1_poles(), rc.surface_roots()[0], [0.0]]))
    np.testing.assert_allclose(np.sort_complex(eig), expected, atol=1e-9)
    x0 = np.array([0.1, -0.2])
    duration = 5.0
    errors = []
    for h in (H, H / 2):
        res = simulate_linear(rc, x0, duration, h)
        form = closed_form_from_poles(rc, x0, res.time)
        exact = rc.linear_response(x0, res.time[:: int(round(0.5 / h))])
        errors.append(
            max(
                np.abs(res.x - form["x"]).max(),
                np.abs(res.u[:, 0] - form["u"]).max(),
                np.abs(res.integral[:, 0] - form["integral"]).max(),
                np.abs(res.phi[:, 0] - form["phi"]).max(),
                np.abs(res.states[:: int(round(0.5 / h))] - exact).max(),
            )
        )
        # Φ is conserved by the corrected law (eq 14 with + K2 R): Φ̇ = 0.
        np.testing.assert_allclose(res.Phi[:, 0], res.Phi[0, 0], atol=1e-9)
        scale = max(np.abs(res.states).max(), 1.0)
        rate = float(np.max(np.abs(eig)))
        assert errors[-1] < bs3_tolerance(duration, rate, scale, h)
    ratio = errors[0] / errors[1]
    with capsys.disabled():
        print(
            f"\n[corrected law] closed form vs BS3: err(h) = {errors[0]:.3g}, "
            f"err(h/2) = {errors[1]:.3g}, ratio {ratio:.2f} (order 3 -> 8)"
        )
    assert 6.0 < ratio < 10.0
    assert abs(res.x[-1, 0]) < 1e-4 * abs(x0[0])  # converges with the slowest pole (-3 rad/s)


def test_printed_law_has_a_double_zero_and_does_not_converge(capsys):
    """GIVEN the same channel with eq 14 as printed (no + K2 R)
    THEN its closed loop has a double zero eigenvalue instead of the z1 pole: its polynomial is
    s² (K3 s² + (K1 + h K3) s + (K2 + h K1)) with h = 3 (derived in rotorsmc.linear.rc), the
    simulation still equals its own expm (the integrator is right, the law is wrong), and the
    response departs from the corrected closed form: e1 does not go to zero."""
    rc = theta_channel("printed")
    h = 3.0
    K1, K2, K3 = rc.K1[0], rc.K2[0], rc.K3[0]
    expected_poly = np.polymul([1.0, 0.0, 0.0], [K3, K1 + h * K3, K2 + h * K1]) / K3
    np.testing.assert_allclose(
        np.poly(rc.closed_loop_matrix()), expected_poly, rtol=1e-9, atol=1e-9
    )
    eig = rc.closed_loop_eigenvalues()
    assert np.sum(np.abs(eig) < 1e-6) == 2
    assert np.min(np.abs(eig - (-h))) > 1.0  # the z1 pole is gone
    corrected = theta_channel()
    assert np.sum(np.abs(corrected.closed_loop_eigenvalues()) < 1e-6) == 1

    x0 = np.array([0.1, -0.2])
    res = simulate_linear(rc, x0, 5.0, H)
    exact = rc.linear_response(x0, res.time[::500])
    assert np.abs(res.states[::500] - exact).max() < 1e-6
    form = closed_form_from_poles(corrected, x0, res.time)
    deviation = np.abs(res.x[:, 0] - form["x"][:, 0]).max()
    with capsys.disabled():
        print(
            f"\n[printed law] e1(5 s) = {res.x[-1, 0]:.4g} rad (corrected: "
            f"{form['x'][-1, 0]:.2g}); max |e1 - corrected closed form| = {deviation:.3g}"
        )
    assert abs(res.x[-1, 0]) > 0.1 * abs(x0[0])
    assert deviation > 0.1 * abs(x0[0])
    # A pure position error is an equilibrium of the printed law (C1 = 0 for these channels).
    still = simulate_linear(rc, np.array([0.1, 0.0]), 1.0, H)
    np.testing.assert_allclose(still.x[-1], [0.1, 0.0], atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(2, 4),
    m=st.integers(1, 2),
    seed=st.integers(0, 2**31 - 1),
)
def test_general_closed_loop_eigenvalues(n, m, seed):
    """GIVEN a random controllable-looking (A, B) with n states, m < n inputs, T from eq 6
    THEN the corrected closed loop's characteristic polynomial is
    det(sI - (𝒜11 - 𝒜12 R)) · Π (s² + K1/K3 s + K2/K3) · s^m."""
    assume(m < n)
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    R = rng.normal(size=(m, n - m))
    K1, K2, K3 = (rng.uniform(0.5, 3.0, m) for _ in range(3))
    rc = LinearRC.build(A, B, R=R, K1=K1, K2=K2, K3=K3)
    poly = np.poly(rc.system.A11 - rc.system.A12 @ R)
    for i in range(m):
        poly = np.polymul(poly, [1.0, K1[i] / K3[i], K2[i] / K3[i]])
    poly = np.polymul(poly, np.r_[1.0, np.zeros(m)])
    got = np.poly(rc.closed_loop_matrix())
    scale = np.maximum(1.0, np.abs(poly))
    assert np.all(np.abs(got - poly) / scale < 1e-6)


@pytest.mark.parametrize("law", ["corrected", "printed"])
@pytest.mark.parametrize("shape", [(2, 1), (3, 1), (4, 2)])
def test_surface_derivative_has_only_the_M4_disturbance_term(law, shape):
    """GIVEN the general law at a random state with a random ξ
    THEN Φ̇ (by the chain rule on the linear map Φ(x, ∫φ, u)) equals -ρ sw(Φ) + M4 T ξ
    (corrected) and additionally K2 R z1 (printed): no ξ̇ term, because φ̇ comes from the
    nominal model (the basis of the reaching condition in rotorsmc.design.pipeline)."""
    n, m = shape
    rng = np.random.default_rng(n * 10 + m)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    rc = LinearRC.build(
        A,
        B,
        R=rng.normal(size=(m, n - m)),
        K1=rng.uniform(1, 2, m),
        K2=rng.uniform(1, 2, m),
        K3=rng.uniform(1, 2, m),
        rho=rng.uniform(1, 2, m),
        law=law,
        switching="tanh",
        boundary_layer=0.7,
    )
    x, integral, u = rng.normal(size=n), rng.normal(size=m), rng.normal(size=m)
    xi = rng.normal(size=n)
    du, Phi, phi, _ = rc.law_terms(x, integral, u)
    # Φ is linear in s = [x, ∫φ, u]; its gradient from unit vectors (ρ does not enter Φ).
    N = n + 2 * m
    L = np.zeros((m, N))
    for k in range(N):
        e = np.zeros(N)
        e[k] = 1.0
        L[:, k] = rc.law_terms(e[:n], e[n : n + m], e[n + m :])[1]
    s_dot = np.concatenate([A @ x + B @ u + xi, phi, du])
    expected = -rc.rho * np.tanh(Phi / 0.7) + rc.M4 @ rc.T @ xi
    if law == "printed":
        expected = expected + np.diag(rc.K2) @ rc.R @ (rc.T @ x)[: n - m]
    np.testing.assert_allclose(L @ s_dot, expected, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------------------------
# One law: the hexarotor kernel's scalar law equals the general matrix law
# --------------------------------------------------------------------------------------------

_finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    subsystem=st.sampled_from(SUBSYSTEMS),
    law=st.sampled_from(["corrected", "printed"]),
    switching=st.sampled_from(["sign", "saturation", "tanh"]),
    e1=_finite,
    e2=_finite,
    integral=_finite,
    u=_finite,
    gains=st.tuples(
        st.floats(0.1, 10.0),
        st.floats(0.1, 10.0),
        st.floats(0.01, 2.0),
        st.floats(-50.0, -0.1),
        st.floats(0.0, 100.0),
    ),
)
def test_kernel_scalar_law_equals_general_law(
    subsystem, law, switching, e1, e2, integral, u, gains
):
    """GIVEN a RobustController (paper T, random R, K, ρ) and random (e, ∫φ, u)
    THEN rotorsmc.compiled.laws.controller_law (used by the hexarotor kernel) returns the same
    u̇, Φ and φ as the general matrix law of rotorsmc.linear.rc for n = 2, m = 1."""
    K1, K2, K3, R, rho = gains
    base = RobustController.paper()
    subs = dict(base.subsystems)
    subs[subsystem] = RCSubsystem(subs[subsystem].T, R, K1, K2, K3, rho)
    ctrl = RobustController(subsystems=subs, law=law, switching=switching, boundary_layer=0.3)
    cp = ctrl.to_array(VEHICLE)
    i = SUBSYSTEMS.index(subsystem)
    u_out, d_int, d_u, surf, adj = controller_law(RC_KIND, cp, i, e1, e2, 0.0, 0.0, integral, u)
    rc = LinearRC.for_subsystem(ctrl, subsystem, VEHICLE)
    du, Phi, phi, _ = rc.law_terms([e1, e2], [integral], [u])
    if switching == "sign":
        assume(abs(Phi[0]) > 1e-9 * (1.0 + abs(K1 * phi[0])))  # the sign of ~0 is rounding
    scale = 1.0 + abs(du[0]) + rho / (K3 * abs(rc.system.B2[0, 0]))
    assert u_out == u
    assert math.isclose(adj, phi[0], rel_tol=1e-12, abs_tol=1e-12 * (1 + abs(phi[0])))
    assert math.isclose(d_int, phi[0], rel_tol=1e-12, abs_tol=1e-12 * (1 + abs(phi[0])))
    assert math.isclose(surf, Phi[0], rel_tol=1e-10, abs_tol=1e-10 * (1 + abs(Phi[0])))
    assert math.isclose(d_u, du[0], rel_tol=1e-10, abs_tol=1e-10 * scale)


def test_linear_rc_validates_its_input():
    """Bad shapes, gains, law and switching raise ConfigError naming the field."""
    with pytest.raises(ConfigError, match="K3"):
        LinearRC.build(DOUBLE_INTEGRATOR, [0.0, 1.0], R=-1.0, K1=1.0, K2=1.0, K3=0.0)
    with pytest.raises(ConfigError, match="R"):
        LinearRC.build(DOUBLE_INTEGRATOR, [0.0, 1.0], R=[[1.0, 2.0]], K1=1.0, K2=1.0, K3=1.0)
    with pytest.raises(ConfigError, match="law"):
        LinearRC.build(DOUBLE_INTEGRATOR, [0.0, 1.0], R=-1.0, K1=1, K2=1, K3=1, law="eq14")
    with pytest.raises(ConfigError, match="switching"):
        LinearRC.build(DOUBLE_INTEGRATOR, [0.0, 1.0], R=-1.0, K1=1, K2=1, K3=1, switching="x")
    with pytest.raises(ConfigError, match="duration"):
        simulate_linear(theta_channel(), [0.0, 0.0], 1.0005, H)
    with pytest.raises(ConfigError, match="hold_frequency"):
        LinearDisturbance(E=[[0.0], [1.0]], hold_values=[[1.0]])


def test_eq6_transformation_is_the_default():
    """GIVEN no T THEN eq 6's T = [N_B B]^T is used: for B = [0, b]^T it is diag(-1, b)."""
    rc = LinearRC.build(DOUBLE_INTEGRATOR, [0.0, 2.0], R=-4.0, K1=1.0, K2=1.0, K3=1.0)
    np.testing.assert_allclose(rc.T, np.diag([-1.0, 2.0]), atol=1e-12)
    # z1 pole = 𝒜11 - 𝒜12 R with 𝒜12 = -1/b: -4/2 = -2.
    np.testing.assert_allclose(rc.z1_poles(), [-2.0], atol=1e-12)


# --------------------------------------------------------------------------------------------
# ISMC (eq 55-57) keeps the nominal trajectory under matched disturbances; PD does not
# --------------------------------------------------------------------------------------------

HOVER_X0 = (0.3, 0.0, -0.2, 0.0, 0.8, 0.0, 0.05, 0.0, -0.04, 0.0, 0.1, 0.0)
MATCHED = Disturbances(
    (
        Constant("control_tau_theta", 0.5),
        Cosine("control_tau_phi", 0.5, 6.0),
        Constant("control_uz_bar", 0.5),
        Cosine("control_tau_psi", 0.3, 2.0),
    )
)


def test_ismc_keeps_the_nominal_trajectory_under_matched_disturbances(capsys):
    """GIVEN a hover from an offset with matched disturbances on ū_z and the three torques
    (0.5 m/s², 0.5 N m constant and cosine terms, well below ISMC's switching amplitude
    G2 b ρ: 15 m/s² for z, 26.7 N m for θ)
    THEN ISMC's trajectory stays within 2 cm of its undisturbed one (and within 10 cm of the
    undisturbed PD one, the nominal u0 of eq 56), while PD's moves by more than 1 m: the
    invariance of integral sliding mode to matched disturbances, quantified."""
    base = Scenario(
        name="hover",
        duration=5.0,
        step=H,
        reference=Hover((0.0, 0.0, 1.0)),
        initial_state=HOVER_X0,
        log_every=1,
    )
    runs = {}
    for ctrl in (PD(), ISMC()):
        for label, dist in (("nominal", Disturbances()), ("disturbed", MATCHED)):
            r = rotorsmc.simulate(base.replace(controller=ctrl, disturbances=dist))
            assert r.status == "completed"
            runs[ctrl.name, label] = r.states

    def dev(a, b):
        d = runs[a] - runs[b]
        return float(np.abs(d[:, [S.X, S.Y, S.Z]]).max()), float(
            np.abs(d[:, [S.PHI, S.THETA, S.PSI]]).max()
        )

    pd_dev = dev(("pd", "disturbed"), ("pd", "nominal"))
    ismc_dev = dev(("ismc", "disturbed"), ("ismc", "nominal"))
    ismc_vs_u0 = dev(("ismc", "disturbed"), ("pd", "nominal"))
    with capsys.disabled():
        print(
            f"\n[matched disturbance, 5 s hover] max position / attitude deviation from the "
            f"undisturbed run: PD {pd_dev[0]:.3g} m / {pd_dev[1]:.3g} rad, ISMC "
            f"{ismc_dev[0]:.3g} m / {ismc_dev[1]:.3g} rad (ratio {ismc_dev[0] / pd_dev[0]:.3g});"
            f" ISMC vs undisturbed PD {ismc_vs_u0[0]:.3g} m"
        )
    assert pd_dev[0] > 1.0
    assert ismc_dev[0] < 0.02
    assert ismc_dev[0] / pd_dev[0] < 0.01
    assert ismc_vs_u0[0] < 0.1


# --------------------------------------------------------------------------------------------
# The paper's scenario: complete or diverged, reported honestly
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_20s():
    return rotorsmc.paper_scenario().replace(duration=20.0)


@pytest.mark.parametrize("name", ["ismc", "rc-paper", "rc-designed"])
def test_paper_scenario_status_is_honest(paper_20s, name, capsys):
    """GIVEN the paper's scenario (zoh random torques) cut to 20 s
    THEN a completed run reached the end with finite states and |φ|, |θ| < π/2, and a diverged
    run stopped early with its last logged (finite) state at the edge it reports. Measured:
    ISMC and the designed RC complete; the paper's RC diverges at t ≈ 8.2 s (its
    ρ_h = 0.0795 is far below the ±1.2 N m random torques)."""
    scenario = paper_20s.with_controller(name)
    r = rotorsmc.simulate(scenario)
    with capsys.disabled():
        print(f"\n[paper 20 s] {name}: {r.message}; IAE {r.metrics['iae']:.4g}")
    assert r.status in ("completed", "diverged")
    assert np.all(np.isfinite(r.states))
    if r.status == "completed":
        assert r.t_end == pytest.approx(scenario.duration)
        assert np.abs(r.states[:, [S.PHI, S.THETA]]).max() < math.pi / 2
        assert r.message.startswith("completed")
    else:
        assert r.t_end < scenario.duration
        assert r.message.startswith(f"diverged at t = {r.t_end + scenario.step:.6g} s")
        assert r.time[-1] == pytest.approx(r.t_end)
        assert np.abs(r.states[-1, [S.PHI, S.THETA]]).max() > 1.0  # close to π/2
    expected = {"ismc": "completed", "rc-paper": "diverged", "rc-designed": "completed"}
    assert r.status == expected[name]
    if name == "rc-paper":
        assert 7.0 < r.t_end < 10.0
        calm = rotorsmc.simulate(scenario.replace(disturbances=Disturbances()))
        assert calm.status == "completed"


@pytest.mark.parametrize(
    ("s", "expected"),
    [(2.5, 1.0), (1e-300, 1.0), (-1e-300, -1.0), (-7.0, -1.0), (0.0, 0.0), (-0.0, 0.0)],
)
def test_sign_switch_is_sign_with_zero_on_the_surface(s, expected):
    from rotorsmc.compiled.laws import switch

    assert switch(0, s, 0.1) == expected
    assert switch(0, math.nan, 0.1) == 0.0  # no push from an undefined surface
