"""The OCP model in polar coordinates (issue 32, item 2; ``docs/optimal_control.md``): the ODE
is the Cartesian one in other coordinates, and another tool (rockit) converges on it.

::

          y
          ^    o  tip at rest at L (cos 60, sin 60) after T = 0.2 s
          |   /
     tau  |  /        the cable arm, 2 elements, min int tau^2, rest to rest
      ->  o===========o
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ancf_core.control.resimulation import residual_vibration, resimulate
from ancf_core.control.slew_torques import MODE_CUTOFF, rigid_optimum, sine_torque
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.ocp import ocp_model, pin_inertia, rigid_rotation

ANGLE, T = np.radians(60.0), 0.2


@pytest.fixture(scope="module")
def scene(cable_arm):  # tests/conftest.py's, shared with tests/unit/test_shooting.py
    return cable_arm


@pytest.fixture(scope="module")
def polar(cable_arm_polar):
    return cable_arm_polar


def test_the_polar_ode_is_the_cartesian_one_in_other_coordinates(polar, scene):
    """At a turning, deformed state: (dq/dp) p' = w (the rate form inverts the map exactly,
    round-off), w' equal to the Cartesian model's, the implicit residual zero on the explicit
    ODE (1e-9 of the force scale: the axial forces are 1e5 N), the turned rest state one of
    angles turned by the angle (also beyond pi) and the terminal modes zero there."""
    cart, nq = polar.cartesian, polar.x.numel() // 2
    x = rigid_rotation(polar, 0.3, 2.0) + 0.01 * np.random.default_rng(0).standard_normal(2 * nq)
    p = ca.MX.sym("p", nq)
    Q = ca.Function("Q", [p], [polar.polar.q(p), ca.jacobian(polar.polar.q(p), p)])
    q, J = (np.array(v) for v in Q(x[:nq]))
    xdot = np.array(polar.f(x, 3.0)).ravel()
    np.testing.assert_allclose(J @ xdot[:nq], x[nq:], atol=1e-12)
    cart_dot = np.array(cart.f(np.concatenate([q.ravel(), x[nq:]]), 3.0)).ravel()
    np.testing.assert_allclose(xdot[nq:], cart_dot[nq:], rtol=1e-12, atol=1e-9)
    implicit = ocp_model(scene, coordinates="polar", form="implicit")
    F = np.abs(np.array(implicit.force(x, 3.0))).max()
    assert np.abs(np.array(implicit.residual(x, xdot, 3.0))).max() < 1e-9 * F
    turned = rigid_rotation(polar, np.radians(200.0))
    np.testing.assert_allclose(turned[:nq][polar.polar.angles], np.radians(200.0), atol=1e-12)
    terminal, omega = polar.terminal(np.radians(200.0), 500.0)
    assert len(omega) == 3  # the rigid rotation, 114 and 410 rad/s
    assert np.abs(np.array(terminal(turned))).max() < 1e-12


def test_rockit_converges_on_the_polar_form(polar, scene):
    """rockit (Radau collocation, 20 intervals of degree 3, piecewise-constant torque) on the
    polar ODE with the model's state scales, terminal modes and a CVODES-simulated guess: the
    issue's task converges. Measured: 23 iterations, 6 s CPU, int tau^2 1.020 of the rigid
    optimum, residual 4.0e-3 m against 7.3e-2 m re-simulated by the project (18x; 40 intervals
    of degree 5: 65 iterations, 43x). With coordinates="cartesian" the same script did not
    finish in 10 minutes."""
    rockit = pytest.importorskip("rockit")
    N = 20
    h = T / N
    I = pin_inertia(polar.cartesian)
    u_scale, cost = 6 * I * ANGLE / T**2, 12 * I**2 * ANGLE**2 / T**3
    scale = polar.state_scale(ANGLE, T)
    # the guess: the sine torque, held over each interval, simulated by CVODES on the polar ODE
    tau = sine_torque((np.arange(N) + 0.5) * h, T, I, ANGLE)
    step = ca.integrator("step", "cvodes", {"x": polar.x, "u": polar.u, "ode": polar.ode},
                         0.0, h / 10, {"abstol": 1e-10, "reltol": 1e-8})
    X = [polar.x_rest]
    for k in range(N * 10):
        X.append(np.array(step(x0=X[-1], u=tau[k // 10])["xf"]).ravel())
    guess = ca.interpolant("guess", "linear", [np.linspace(0.0, T, N * 10 + 1)],
                           np.array(X).ravel())
    ocp = rockit.Ocp(T=T)
    ocp.register_state(polar.x, scale=ca.DM(scale))
    ocp.register_control(polar.u, scale=u_scale)
    ocp.set_der(polar.x, polar.ode)
    ocp.subject_to(ocp.at_t0(polar.x) == polar.x_rest)
    terminal, omega = polar.terminal(ANGLE, MODE_CUTOFF / h)
    modal_scale = np.concatenate([np.ones(len(omega)), scale[-1] * np.ones(len(omega))])
    ocp.subject_to(ocp.at_tf(terminal(polar.x) / modal_scale) == 0)
    ocp.add_objective(ocp.integral(polar.u**2) / cost)
    ocp.method(rockit.DirectCollocation(N=N, degree=3, scheme="radau"))
    ocp.set_initial(polar.x, guess(ocp.t))
    ocp.set_initial(polar.u, tau)
    ocp.solver("ipopt", {"ipopt.tol": 1e-8, "ipopt.theta_max_fact": 1.0,
                         "ipopt.mumps_pivtol": 1e-2, "ipopt.max_iter": 300,
                         "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False})
    sol = ocp.solve()  # raises if IPOPT fails
    _, u = sol.sample(polar.u, grid="control")
    u = np.array(u).ravel()[:N]
    stepper = Stepper(polar.model, SolverOptions.of(scene))
    target = np.array([np.cos(ANGLE), np.sin(ANGLE)])
    optimal = residual_vibration(resimulate(stepper, np.repeat(u, 10), h / 10), target)
    rigid = rigid_optimum(I, ANGLE, T).torque((np.arange(N * 10) + 0.5) * h / 10)
    rigid_residual = residual_vibration(resimulate(stepper, rigid, h / 10), target)
    # the criterion, ten times less; measured 18x
    assert rigid_residual > 10.0 * optimal
    # int tau^2 within 5 % of the rigid optimum (measured 1.020): a slew, not a detour
    assert 1.0 < h * np.sum(u**2) / cost < 1.05
