"""The one-step integrators (ancf_core/engine/onestep.py) on a linear oscillator written as the
engine's implicit DAE, y = [v, x]: F = [v' + omega^2 x - p, x' - v] = 0, against its analytic
solution: order, damping at infinity, second order across input jumps.

    wall |--/\\/\\/\\--[m]      x'' = -omega^2 x + p, p an input (force over mass)
"""

import casadi as ca
import numpy as np
import pytest

from ancf_core.engine.backends import Settings
from ancf_core.engine.onestep import (BATHE, BATHE_GAMMA, GENERALIZED_ALPHA, PythonOneStep,
                                      error_constant)
from ancf_core.engine.stepper import _one_step_problem

pytestmark = pytest.mark.unit

OMEGA = 2 * np.pi  # rad/s, one period per second
# Second order: the error ratio of two runs at h and h/2 is 4, order log2 of it; 0.15 allows
# the next error term (h omega = 0.06 ... 0.03 here: its share is about h omega)
ORDER_SLACK = 0.15


def _oscillator():
    t, p, cj = ca.SX.sym("t"), ca.SX.sym("p"), ca.SX.sym("cj")
    y, yp = ca.SX.sym("y", 2), ca.SX.sym("yp", 2)
    F = ca.vertcat(yp[0] + OMEGA**2 * y[1] - p, yp[1] - y[0])
    J = ca.jacobian(F, y) + cj * ca.jacobian(F, yp)
    return (ca.Function("r", [t, y, yp, p], [F]),
            ca.Function("j", [t, y, yp, p, cj], [ca.densify(J)]))


def _integrator(integrator, step, rho_inf=0.6, rtol=1e-9, z_exact=False):
    residual, newton = _oscillator()
    settings = Settings(rtol, np.full(2, rtol), np.zeros(0, int), 2, 10**6, None,
                        integrator=integrator, rho_inf=rho_inf, step=step,
                        positions=np.array([1]), velocities=np.array([0]), z_exact=z_exact)
    solver = PythonOneStep(residual, newton, settings)
    solver.set_p(np.zeros(1))
    return solver


def _consistent(x, v, p):
    return np.array([v, x]), np.array([p - OMEGA**2 * x, v])


def _exact(x, v, p, t):
    """x(t), v(t) from (x, v) under a constant p."""
    xs = p / OMEGA**2
    c, s = np.cos(OMEGA * t), np.sin(OMEGA * t)
    return xs + (x - xs) * c + v / OMEGA * s, -(x - xs) * OMEGA * s + v * c


def _error(integrator, h, t_end=1.0):
    solver = _integrator(integrator, h)
    solver.init(0.0, *_consistent(1.0, 0.0, 0.0))
    flag, t, y, _ = solver.solve(t_end)
    assert flag == 0 and t == t_end
    x, v = _exact(1.0, 0.0, 0.0, t_end)
    return np.hypot(y[1] - x, (y[0] - v) / OMEGA)  # amplitude and phase both count


def test_the_error_constant_is_tr_bdf2_s_on_y_prime_is_lambda_y():
    # one step of the TR-BDF2 formulas (module docstring) on y' = lambda y from y = 1
    g, z = BATHE_GAMMA, -5e-3  # z = h lambda
    yg = (1 + g * z / 2) / (1 - g * z / 2)
    y = ((1 - g) / g - yg / (g * (1 - g))) / (z - (2 - g) / (1 - g))
    # exact - numerical = C z^3 + O(z^4): z = 5e-3 leaves 0.5 % of C in the next term
    assert (np.exp(z) - y) / z**3 == pytest.approx(error_constant(g), rel=1e-2)


@pytest.mark.parametrize("integrator", [BATHE, GENERALIZED_ALPHA])
def test_second_order_on_the_linear_oscillator(integrator):
    errors = [_error(integrator, h) for h in (1 / 100, 1 / 200, 1 / 400)]
    orders = np.log2(np.divide(errors[:-1], errors[1:]))
    assert np.all(np.abs(orders - 2) < ORDER_SLACK), (errors, orders)


def _spectral_radius(integrator, h_omega, rho_inf=0.6):
    """Largest |eigenvalue| of one step's map of (y, y') (linear here: Newton is exact)."""
    h = h_omega / OMEGA
    columns = []
    for k in range(4):
        solver = _integrator(integrator, h, rho_inf)
        z = np.eye(4)[k]
        solver.init(0.0, z[:2], z[2:])
        flag, _, y, yp = solver.solve(h)
        assert flag == 0
        columns.append(np.concatenate([y, yp]))
    return np.abs(np.linalg.eigvals(np.array(columns).T)).max()


def test_bathe_damps_the_highest_frequencies_out():
    # L-stable: the amplification falls as 1/(h omega) (TR-BDF2's R(z) ~ c/z at infinity,
    # measured 4.8 / (h omega)); a factor 100 in h omega must give nearly 100 in the radius
    radii = [_spectral_radius(BATHE, h_omega) for h_omega in (1e2, 1e4)]
    assert radii[1] < 1e-3 and radii[1] < 0.02 * radii[0], radii


@pytest.mark.parametrize("rho_inf", [0.0, 0.6, 1.0])
def test_generalized_alpha_damps_the_highest_frequencies_to_rho_inf(rho_inf):
    # alpha_m, alpha_f make the two eigenvalues at infinity coincide (a Jordan block), so they
    # approach rho_inf as (h omega)^(-1/2): measured 0.7 / sqrt(h omega) at rho_inf = 0
    assert _spectral_radius(GENERALIZED_ALPHA, 1e8, rho_inf) == pytest.approx(rho_inf, abs=1e-3)


def _jumping_input_error(steps_per_jump, in_place, n_jumps=50, H=0.02):
    """Bathe from the consistent y' at each of n_jumps input changes, H s apart (restarted,
    or made consistent in place by the driver: ``in_place``), steps_per_jump fixed steps per
    interval, against the exact piecewise solution."""
    rng = np.random.default_rng(7)
    solver = _integrator(BATHE, H / steps_per_jump)
    x, v, exact = 1.0, 0.0, (1.0, 0.0)
    y, yp = _consistent(x, v, 0.0)
    for k in range(n_jumps):
        p = OMEGA**2 * rng.uniform(-1, 1)  # a new static offset every H
        solver.set_p(np.array([p]))
        if in_place and k:
            assert solver.consistent(k * H, y, yp)[0] == 0
        else:
            solver.init(k * H, *_consistent(x, v, p))
        flag, _, y, yp = solver.solve((k + 1) * H)
        assert flag == 0
        v, x = y
        exact = _exact(*exact, p, H)
    return abs(x - exact[0])


def test_an_input_change_in_place_gives_the_exact_y_prime_and_keeps_y():
    solver = _integrator(BATHE, 0.01)
    solver.init(0.0, *_consistent(1.0, 0.0, 0.0))
    _, t, y, yp = solver.solve(0.05)
    p = 3.0 * OMEGA**2
    solver.set_p(np.array([p]))
    flag, y1, yp1 = solver.consistent(t, y, yp)
    assert flag == 0
    np.testing.assert_array_equal(y1, y)
    # F is linear in y': one correction is exact, to round-off of omega^2 x ~ 40
    np.testing.assert_allclose(yp1, _consistent(y[1], y[0], p)[1], rtol=0, atol=1e-12)
    assert solver.stats()["ncsetups"] == 1


@pytest.mark.parametrize("z_exact", [False, True])
def test_a_constant_consistency_matrix_takes_one_residual_per_input_change(z_exact):
    """The oscillator's dF/dz = [1 0; 0 1] is constant (its z: v', x'): with ``z_exact`` the
    one Newton step is the solution and its confirming residual is not spent."""
    solver = _integrator(BATHE, 0.01, z_exact=z_exact)
    solver.init(0.0, *_consistent(1.0, 0.0, 0.0))
    _, t, y, yp = solver.solve(0.05)
    p = 3.0 * OMEGA**2
    solver.set_p(np.array([p]))
    before = solver.stats()["nfevals"]
    flag, _, yp1 = solver.consistent(t, y, yp)
    assert flag == 0
    assert solver.stats()["nfevals"] - before == (1 if z_exact else 2)
    np.testing.assert_allclose(yp1, _consistent(y[1], y[0], p)[1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("in_place", [False, True], ids=["restarted", "in-place"])
def test_bathe_stays_second_order_with_an_input_that_jumps_at_every_step(in_place):
    errors = [_jumping_input_error(m, in_place) for m in (1, 2, 4)]
    orders = np.log2(np.divide(errors[:-1], errors[1:]))
    assert np.all(np.abs(orders - 2) < ORDER_SLACK), (errors, orders)


def test_the_adaptive_step_lands_on_every_output_time():
    solver = _integrator(BATHE, None, rtol=1e-6)
    solver.init(0.0, *_consistent(1.0, 0.0, 0.0))
    for t_out in (0.013, 0.5, 0.5001, 1.0):
        flag, t, y, _ = solver.solve(t_out)
        assert flag == 0 and t == t_out
    # local error 1e-6 per step over ~100 steps: the global error stays within 1e-3 of the
    # amplitude 1 (measured 2e-5)
    assert abs(y[1] - _exact(1.0, 0.0, 0.0, 1.0)[0]) < 1e-3
    assert solver.stats()["nsteps"] < 1000  # not the first step's 1e-5 s all along


def _settings(integrator, step):
    return Settings(1e-6, np.ones(2), np.zeros(0, int), 2, 10, None, integrator=integrator,
                    step=step)


def test_the_eliminated_form_and_an_adaptive_generalized_alpha_are_refused_by_name():
    assert "solver.method" in _one_step_problem(_settings(BATHE, None), "eliminate")
    assert "solver.step" in _one_step_problem(_settings(GENERALIZED_ALPHA, None), "ggl")
    assert _one_step_problem(_settings(GENERALIZED_ALPHA, 1e-3), "ggl") is None
    assert _one_step_problem(_settings("ida", None), "eliminate") is None


def test_bathe_s_error_estimate_is_the_local_error_of_order_three():
    # one step from (x, v) = (0, omega), where x''' = -omega^3 (from x = 1 it is 0 and the
    # local error of order four): the estimate (WRMS of the positions, Hosea & Shampine's
    # filtered divided difference) against the exact local error in the same norm
    rtol = 1e-9  # atol = rtol, x_n = 0: the weight is 1 / rtol
    estimates, ratios = [], []
    for h in (1e-2, 5e-3):
        solver = _integrator(BATHE, None, rtol=rtol)
        solver.init(0.0, *_consistent(0.0, OMEGA, 0.0))
        flag, y, _, err = solver._attempt(h)
        assert flag == 0
        true = abs(y[1] - _exact(0.0, OMEGA, 0.0, h)[0]) / rtol
        estimates.append(err)
        ratios.append(err / true)
    # local error C h^3 x''': halving h divides it by 8; the next term's share is ~h omega
    assert abs(np.log2(estimates[0] / estimates[1]) - 3) < ORDER_SLACK, estimates
    # the estimate is the error, not a bound: measured 1.0006 and 1.0001 of it; 1 % leaves
    # the next term (h omega = 0.03-0.06 here) room, a wrong constant or order fails it
    assert np.allclose(ratios, 1.0, atol=0.01), ratios


def test_the_adaptive_error_falls_with_rtol_as_rtol_to_the_two_thirds():
    # Per-step control of a local error C h^3 y''': h ~ rtol^(1/3), so local errors that add
    # up give h^2 ~ rtol^(2/3) (4.6x per decade), errors that partly cancel up to rtol (10x).
    # Measured 8.5x and 9.3x here, 3.4-8.4x on the pendulum and the flexible arm; each decade
    # must gain 2x to 12x, a controller that ignores rtol (the bug this guards) gains ~1x
    errors = []
    for rtol in (1e-5, 1e-6, 1e-7):
        solver = _integrator(BATHE, None, rtol=rtol)
        solver.init(0.0, *_consistent(1.0, 0.0, 0.0))
        flag, _, y, _ = solver.solve(1.0)
        assert flag == 0
        errors.append(abs(y[1] - _exact(1.0, 0.0, 0.0, 1.0)[0]))
    gains = np.divide(errors[:-1], errors[1:])
    assert np.all((gains > 2) & (gains < 12)), (errors, gains)
