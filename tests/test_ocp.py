"""Optimal control on the project's own CasADi model (issue 5, ``docs/optimal_control.md``).

::

          y
          ^    o  tip at rest at (0, L) after T
          |    |
     tau  |    |        rest-to-rest 90 degree turn of a pinned aluminium arm, min int tau^2
      ->  o===========o  tip at rest along +x at t = 0          L = 1 m, g = 0, 2 cable elements

The helpers of :mod:`ancf_core.control.ocp` are checked against their definitions; a small version of
``examples/ocp_flexible_arm.py`` (2 elements, 20 torque intervals of Radau IIA degree 3) is solved
and its torque re-simulated with the project's own integrator.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import ancf_core
from ancf_core.ocp import (PolarCoordinates, elastic_modes, modal_projection, ocp_model,
                           pin_inertia, rigid_rotation)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load_example(name: str):
    """Import ``examples/<name>.py`` as a module (examples are not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


arm = load_example("ocp_flexible_arm")


@pytest.fixture(scope="module", params=["cable", "shear", "shear_locking_free"])
def model(request):
    return ocp_model(arm.arm_scene(request.param, 2), controls=["root_torque"])


def test_ocp_model_is_plain_casadi(model):
    assert ancf_core.ocp_model is ocp_model
    assert isinstance(model.x, ca.MX) and isinstance(model.u, ca.MX)
    assert isinstance(model.f, ca.Function) and isinstance(model.ode, ca.MX)
    assert model.controls == ("root_torque",)
    assert {"tip_x", "tip_y", "energy_kinetic", "root_angle"} <= set(model.outputs)
    # The ODE is a function of x and u only: a user can differentiate and transcribe it directly.
    allowed = {v.name() for v in ca.symvar(ca.vertcat(model.x, model.u))}
    assert {v.name() for v in ca.symvar(model.ode)} <= allowed


@pytest.mark.parametrize("angle", [0.0, 0.3, np.pi / 2])
def test_rigidly_turned_rest_states_are_equilibria(model, angle):
    x = rigid_rotation(model, angle)
    rate = np.array(model.f(x, 0.0)).ravel()
    # ANCF energies are invariant under rigid motion: the accelerations are round-off only, the
    # stiffest mode's omega^2 (1e10 s^-2 cable, 1e12 shear) times a coordinate error of 1e-16.
    omega_max = elastic_modes(model, model.x_rest)[0][-1]
    assert np.abs(rate).max() < omega_max**2 * 1e-15
    tip = model.output_function(["tip_x", "tip_y", "root_angle"])(x, 0.0)
    L = 1.0
    assert float(tip[0]) == pytest.approx(L * np.cos(angle), abs=1e-12)
    assert float(tip[1]) == pytest.approx(L * np.sin(angle), abs=1e-12)
    assert float(tip[2]) == pytest.approx(angle, abs=1e-12)


def test_pin_inertia_is_that_of_a_rigid_rod(model):
    b, m = model.model.scene.beam, model.model.scene.material
    mass = m.rho * b.width * b.height * b.length
    expected = mass * b.length**2 / 3.0
    if b.element != "cable":  # the deformable cross-section's own rotary inertia, m h^2 / 12
        expected += mass * b.height**2 / 12.0
    assert pin_inertia(model) == pytest.approx(expected, rel=1e-12)


def test_first_elastic_mode_is_the_pinned_free_bending_mode(model):
    omega, shapes = elastic_modes(model, model.x_rest)
    # Rigid rotation about the pin: zero to the round-off of an eigenproblem whose largest
    # eigenvalue is omega_max^2 (1e12 s^-2 for the shear element's cross-section modes).
    assert omega[0] < 1e-6 * omega[-1]
    assert shapes.shape == (model.x.numel() // 2,) * 2
    exact = arm.first_bending_frequency(model.model.scene)
    if model.model.scene.beam.element != "shear":
        # Two cubic elements: measured +0.62 % (cable, nu = 0), +0.62 % (shear_locking_free,
        # whose centreline is the cable's). 2 % admits that and catches a wrong mass or
        # stiffness (E I x 1.04 is +2 %).
        assert omega[1] == pytest.approx(exact, rel=0.02)


def test_shear_element_bending_frequency_converges_at_second_order():
    # Measured +13.3 %, +3.0 %, +0.74 % at 2, 4, 8 elements: the shear-deformable element's
    # linear-in-x cross-section vector makes its bending converge as l^2 (docs/optimal_control.md);
    # the order from 4 to 8 elements measured 2.02, and [1.8, 2.3] separates it from l^1 and l^4.
    exact = arm.first_bending_frequency(arm.arm_scene("shear", 2))
    errors = []
    for n in (4, 8):
        m = ocp_model(arm.arm_scene("shear", n), controls=["root_torque"])
        errors.append(elastic_modes(m, m.x_rest)[0][1] / exact - 1.0)
    assert errors[1] > 0.0  # stiffer than beam theory, converging from above
    assert 1.8 < np.log2(errors[0] / errors[1]) < 2.3


@pytest.fixture(scope="module")
def small_ocp(tmp_path_factory):
    """The example on a small grid: 2 cable elements, 20 intervals of Radau IIA(3)."""
    return arm.main(out_dir=tmp_path_factory.mktemp("ocp"), element="cable", elements=2, N=20,
                    T=0.22, degree=3)


def test_small_ocp_converges(small_ocp):
    r = small_ocp["result"]
    assert r.converged and r.status == "Solve_Succeeded"
    # For a linear arm the inertia-weighted mean rotation obeys I theta'' = tau, so the rigid
    # optimum is a lower bound; geometric nonlinearity and the grid move it by far less than 1 %
    # (measured 1.05-1.13 at N = 20-40).
    assert r.objective > 0.99
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(0.22) and r.torque[0] == r.torque[-1] == 0.0


def test_resimulated_optimal_torque_reaches_the_target_at_rest(small_ocp):
    r = small_ocp["result"]
    # Measured with this grid (h = 11 ms): tip angle error 1.4e-3 rad and residual 1.4e-3 m,
    # discretisation error of the 20 Radau IIA(3) intervals. 5e-3 rad / 5e-3 m give room for
    # platform differences; the rigid-optimal torque misses by 7e-2 m.
    assert abs(small_ocp["angle_error"]) < 5e-3
    assert r.residual_vibration < 5e-3
    assert r.rigid_residual_vibration > 5e-2
    # The criterion: at least ten times less residual tip vibration (measured 50x).
    assert small_ocp["residual_ratio"] > 10.0
    assert Path(small_ocp["figure"]).stat().st_size > 10_000


def test_a_torque_bound_is_held_and_the_rigid_comparison_obeys_it():
    """|tau| <= 0.8 of the unbounded rigid optimum's peak: the optimal torque touches the bound
    (measured 1 + 1e-9: IPOPT's bound tolerance) and still leaves >= 10x less vibration than the
    rigid arm's bounded optimum (measured 1.7e-3 against 6.0e-2 m)."""
    from ancf_core.control.rest_to_rest import rest_to_rest, rigid_optimum

    scene = arm.arm_scene("cable", 2)
    I_pin = pin_inertia(ocp_model(scene, controls=["root_torque"]))
    bound = 0.8 * 6.0 * I_pin * (np.pi / 2) / 0.22**2
    r = rest_to_rest(scene, np.pi / 2, 0.22, torque_bound=bound, intervals=20, degree=3)
    assert r.converged
    assert np.abs(r.torque).max() == pytest.approx(bound, rel=1e-6)
    assert r.rigid_residual_vibration > 10.0 * r.residual_vibration
    rigid = rigid_optimum(I_pin, np.pi / 2, 0.22, bound)
    assert np.abs(rigid.torque(np.linspace(0, 0.22, 101))).max() == pytest.approx(bound)


def test_the_rigid_optimum_turns_by_the_angle_and_bounds_are_checked():
    """theta(T) = int_0^T (T - t) tau / I dt = angle for the unbounded and bounded optimum; a
    bound below the bang-bang limit 4 I angle / T^2 is refused."""
    from ancf_core.control.rest_to_rest import rigid_optimum

    I, a, T = 0.09, np.pi / 2, 0.22
    t = np.linspace(0.0, T, 200001)
    for bound in (None, 0.7 * 6 * I * a / T**2):
        r = rigid_optimum(I, a, T, bound)
        turn = np.sum(((T - t) * r.torque(t))[:-1] + ((T - t) * r.torque(t))[1:]) / 2 * (t[1] - t[0]) / I
        assert turn == pytest.approx(a, rel=1e-6)
    with pytest.raises(ValueError, match="torque_bound"):
        rigid_optimum(I, a, T, 0.99 * 4 * I * a / T**2)


def test_states_as_two_symbols_and_parameters_as_symbols():
    """m.q, m.w are symbols of their own whose qdot, wdot are the ODE; E and g asked for as
    parameters are symbols m.p, and at the scene's values the ODE is the plain model's."""
    scene = arm.arm_scene("cable", 2)
    plain = ocp_model(scene)
    m = ocp_model(scene, parameters=["material.E", "gravity.g"])
    assert m.q.is_symbolic() and m.w.is_symbolic() and m.p.numel() == 2
    x = rigid_rotation(plain, 0.3, rate=2.0) + 1e-3
    nq = len(x) // 2
    split = ca.Function("s", [m.q, m.w, m.u, m.p], [ca.vertcat(m.qdot, m.wdot)])
    values = [scene.material.E, scene.gravity.g]
    np.testing.assert_allclose(np.array(split(x[:nq], x[nq:], 1.5, values)).ravel(),
                               np.array(plain.f(x, 1.5)).ravel(), rtol=1e-12, atol=1e-9)
    stiffer = np.array(m.f(x, 1.5, [2 * values[0], values[1]])).ravel()
    assert not np.allclose(stiffer, np.array(plain.f(x, 1.5)).ravel())
    with pytest.raises(ValueError, match="material.rho"):
        ocp_model(scene, parameters=["material.rho"])


@pytest.mark.parametrize("element", ["cable", "shear"])
def test_polar_coordinates_of_a_parameterised_model_are_those_of_the_plain_one(element):
    """Symbolic parameters change no coordinate: the polar form of a model with E and g as
    parameters is the plain model's, and its q(p) gives the same coordinates."""
    scene = arm.arm_scene(element, 2)
    plain = PolarCoordinates.of(ocp_model(scene))
    with_p = PolarCoordinates.of(ocp_model(scene, parameters=["material.E", "gravity.g"]))
    assert with_p == plain
    x = rigid_rotation(ocp_model(scene), 0.3) + 1e-3  # turned, then every coordinate moved
    q = x[: len(x) // 2]
    polar = plain.of_q(q)
    p = ca.MX.sym("p", plain.size)
    back = ca.Function("q", [p], [with_p.q(p)])
    # of_q then q: hypot, arctan2, cos and sin, a few ulps of the 1 m coordinates
    np.testing.assert_allclose(np.array(back(polar)).ravel(), q, rtol=0, atol=1e-14)


def test_a_rigidly_turning_state_has_the_rigid_velocities(model):
    """At rate omega every material point moves at omega x (r - r_root): the tip at angle a has
    velocity omega L (-sin a, cos a)."""
    x = rigid_rotation(model, 0.4, rate=3.0)
    e, v = model.coordinates(x, 0.0)
    tip = model.model.beam.mesh.node_dofs("tip")[:2]
    L = 1.0
    np.testing.assert_allclose(np.array(v).ravel()[tip], 3.0 * L * np.array([-np.sin(0.4),
                                                                         np.cos(0.4)]), atol=1e-12)


@pytest.mark.parametrize("element", ["cable", "shear"])
def test_the_implicit_form_holds_on_the_explicit_solution(element):
    """M w' - F = 0 and q' = w at x' = f(x, u) of the explicit form, at a turning, deformed
    state; the implicit form builds no ODE and its M is the sparse N' M N."""
    scene = arm.arm_scene(element, 2)
    explicit = ocp_model(scene)
    implicit = ocp_model(scene, form="implicit")
    assert implicit.f is None and implicit.ode is None
    x = rigid_rotation(explicit, 0.3, rate=2.0) + 1e-4 * np.sin(np.arange(explicit.x.numel()))
    xdot = np.array(explicit.f(x, 1.5)).ravel()
    force = np.array(implicit.force(x, 1.5)).ravel()
    # Round-off of F (forces up to E A 1e-4 = 7e2 N at this strain) through Mr^-1 and back.
    residual = np.array(implicit.residual(x, xdot, 1.5)).ravel()
    assert np.abs(residual).max() < 1e-9 * np.abs(force).max() + 1e-9
    nq = len(x) // 2
    assert implicit.M.nnz() < nq * nq  # sparse: only neighbouring nodes couple
    with pytest.raises(ValueError, match="form='sideways'"):
        ocp_model(scene, form="sideways")


def test_quasi_static_section_drops_only_the_rotary_inertia():
    """With the cross-section vectors quasi-static, M has no r_y rows, the thickness and shear
    modes (3.5e6 rad/s) are gone, and the bending modes move by the rotary inertia's share,
    about (h / L_mode)^2: measured 8e-5 for mode 1 of 2 elements, 5 mm in 1 m."""
    scene = arm.arm_scene("shear", 2)
    full = ocp_model(scene)
    quasi = ocp_model(scene, form="implicit", quasi_static_section=True)
    rows = quasi.quasi_static
    assert rows.sum() == 3 * 2  # r_y at all three nodes: a pin leaves the root's section free
    M = np.array(quasi.M)
    assert not M[rows].any() and not M[:, rows].any()
    omega_full, _ = elastic_modes(full, full.x_rest)
    omega, shapes = elastic_modes(quasi, quasi.x_rest)
    assert omega[-1] < 0.1 * omega_full[-1]
    np.testing.assert_allclose(omega[1:3], omega_full[1:3], rtol=1e-3)
    P = modal_projection(quasi, shapes)
    np.testing.assert_allclose(P @ shapes, np.eye(shapes.shape[1]), atol=1e-9)
    with pytest.raises(ValueError, match="quasi_static_section"):
        ocp_model(arm.arm_scene("cable", 2), form="implicit", quasi_static_section=True)


@pytest.mark.parametrize("element", ["shear"])
def test_the_shear_element_converges_with_quasi_static_sections(element):
    """2 shear-deformable elements on the small grid (20 intervals of Radau IIA(3)): with the
    cross-sections quasi-static IPOPT converges (measured 48 iterations; with them dynamic it
    stopped at 500) and the torque, re-simulated with the full model, leaves less vibration
    than the rigid optimum. Measured 3.5e-3 against 1.9e-2 m (ratio 5.5): on this grid the
    discretisation error dominates (the OCP's own motion is 2.4e-3 m from the full model's; the
    cable on the same grid: 1.7e-3 m); on the default grid the ratio is 205
    (docs/optimal_control.md). A ratio of 3 and a prediction error of 5e-3 m leave room for
    platform differences and catch a wrong reduced model (the full model's prediction error
    would then be of the vibration's size, 1e-2 m)."""
    from ancf_core.control.rest_to_rest import rest_to_rest

    r = rest_to_rest(arm.arm_scene(element, 2), np.pi / 2, 0.22, intervals=20, degree=3)
    assert r.converged
    assert r.rigid_residual_vibration > 3.0 * r.residual_vibration
    assert r.prediction_error < 5e-3


def test_the_linear_optimum_brings_the_modal_model_to_rest_at_the_target():
    """The restart guess: integrated independently (each held mode's eta'' + c eta' + w^2 eta =
    b tau by scipy's Radau, the torque linear between grid points), the torque turns the rigid
    mode by the target and leaves every held mode at rest; and it is the minimum of int tau^2:
    adding a torque that keeps the terminal state raises the cost. 1e-6 of the rigid turn:
    the hat responses are sampled by 64-point trapezoids per interval (error ~ (h/64)^2 w^2 /12,
    1e-7 for the 410 rad/s mode), the integration runs at rtol 1e-10."""
    from scipy.integrate import solve_ivp

    from ancf_core.control.rest_to_rest import linear_optimum

    ocp = ocp_model(arm.arm_scene("cable", 2), controls=["root_torque"])
    T, N, angle = 0.22, 20, np.pi / 2
    tau = linear_optimum(ocp, angle, T, N)
    t = np.linspace(0.0, T, N + 1)
    assert tau[0] == tau[-1] == 0.0 and len(tau) == N + 1
    nq = ocp.x.numel() // 2
    omega, shapes = elastic_modes(ocp, ocp.x_rest)
    held = omega * T / N < 3.0
    Phi = shapes[:, held]
    M = np.array(ocp.M)
    m = np.einsum("ij,ij->j", Phi, M @ Phi)
    F = ocp.force(ocp.x, ocp.u)
    dF = ca.Function("dF", [ocp.x, ocp.u], [F, ca.jacobian(F, ocp.x)[:, nq:]])
    F0, D = (np.array(v) for v in dF(ocp.x_rest, 0.0))
    b = Phi.T @ (np.array(dF(ocp.x_rest, 1.0)[0]) - F0).ravel() / m
    c = np.einsum("ij,ij->j", Phi, -D @ Phi) / m
    w = omega[held]
    k = len(w)

    def rhs(s, y):
        u = np.interp(s, t, tau)
        return np.concatenate([y[k:], b * u - c * y[k:] - w**2 * y[:k]])

    end = solve_ivp(rhs, (0.0, T), np.zeros(2 * k), method="Radau", rtol=1e-10, atol=1e-12,
                    max_step=T / N / 4).y[:, -1]
    rigid_turn = angle * (modal_projection(ocp, shapes)[held] @ rigid_rotation(ocp, 0.0, 1.0)[nq:])
    scale = abs(rigid_turn[0])
    np.testing.assert_allclose(end[:k], rigid_turn, atol=1e-6 * scale)
    np.testing.assert_allclose(end[k:] * T, 0.0, atol=1e-6 * scale)
    # Minimal: along any torque change that leaves the terminal state alone (the null space of
    # the terminal map, each hat's response integrated as above) the cost, a fine trapezoid of
    # the piecewise-linear torque, is stationary. 1e-6: the terminal map's integration error.
    from scipy.linalg import null_space

    def terminal(u_grid):
        sol = solve_ivp(lambda s, y: np.concatenate([y[k:], b * np.interp(s, t, u_grid)
                                                     - c * y[k:] - w**2 * y[:k]]),
                        (0.0, T), np.zeros(2 * k), method="Radau", rtol=1e-10, atol=1e-12,
                        max_step=T / N / 4)
        return sol.y[:, -1]

    A = np.column_stack([terminal(np.eye(N + 1)[i]) for i in range(1, N)])
    Z = null_space(A)
    fine = np.linspace(0.0, T, 20001)

    def cost(inner):
        return np.trapezoid(np.interp(fine, t, np.concatenate([[0.0], inner, [0.0]])) ** 2, fine)

    slopes = [(cost(tau[1:-1] + z) - cost(tau[1:-1] - z)) / 2.0 for z in Z.T]
    assert np.max(np.abs(slopes)) < 1e-6 * np.linalg.norm(tau) * np.sqrt(T)


def test_a_failed_start_is_restarted_from_the_other_guess_and_reported():
    """With 3 IPOPT iterations allowed neither start can converge: the call says so, reports
    both starts in order (the cable's: the linear modal optimum, then the sine), counts the
    iterations of both, and still returns a re-simulated result."""
    from ancf_core.control.rest_to_rest import rest_to_rest

    r = rest_to_rest(arm.arm_scene("cable", 2), np.pi / 2, 0.22, intervals=10, degree=3,
                     ipopt={"ipopt.max_iter": 3})
    assert not r.converged and r.status == "Maximum_Iterations_Exceeded"
    assert [s[0] for s in r.starts] == ["linear", "sine"]
    assert r.iterations == sum(s[1] for s in r.starts) == 6
    assert np.isfinite(r.residual_vibration)
