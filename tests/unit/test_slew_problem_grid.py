"""The grid of a slew (:mod:`ancf_core.control.grid`): the modal residual estimate against an
independent integration, and the choice that holds the modes the torque excites."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ancf_core.control.grid import _modal_model, choose_intervals, free_modes, modal_residuals
from ancf_core.control.slew_torques import MODE_CUTOFF, linear_optimum, rigid_optimum
from ancf_core.ocp import ocp_model, pin_inertia
from ancf_core.scene import load_scene

SCENE = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "flexible_arm_cable.toml"


def arm(elements: int):
    return ocp_model(load_scene(SCENE, overrides=[f"beam.elements={elements}"]), form="implicit")


def test_modal_residuals_are_the_modal_equations_integrated():
    """Modes 1 and 2 of 2 cable elements under the rigid-optimal torque on 20 intervals (ends
    set to zero: jumps, as a user's torque may have): the exact piecewise-linear propagation
    against scipy's Radau at rtol 1e-10, the tip factor |J phi| by central differences of the
    model's tip output. 1e-6 relative: the difference quotient's error (eps^2 ~ 1e-12 times
    the tip's curvature) and the integration's tolerance are far below it."""
    ocp, T, N = arm(2), 0.22, 20
    t = np.linspace(0.0, T, N + 1)
    tau = rigid_optimum(pin_inertia(ocp), np.pi / 2, T).torque(t)
    tau[0] = tau[-1] = 0.0
    omega, amplitude = modal_residuals(ocp, tau, T)
    w_all, shapes, b, c = _modal_model(ocp)
    tip = ocp.output_function(["tip_x", "tip_y"])
    nq = ocp.x.numel() // 2
    for i in (1, 2):  # w_all[0] is the rigid rotation
        def rhs(s, y, i=i):
            return [y[1], b[i] * np.interp(s, t, tau) - c[i] * y[1] - w_all[i] ** 2 * y[0]]

        eta, rate = solve_ivp(rhs, (0.0, T), [0.0, 0.0], method="Radau", rtol=1e-10,
                              atol=1e-14, max_step=T / N / 8).y[:, -1]
        eps, dx = 1e-6, np.zeros(2 * nq)
        dx[:nq] = shapes[:, i]
        ends = [np.array([float(v) for v in tip(ocp.x_rest + s * eps * dx, 0.0)])
                for s in (1, -1)]
        factor = np.linalg.norm(ends[0] - ends[1]) / (2 * eps)
        assert omega[i - 1] == w_all[i]
        np.testing.assert_allclose(amplitude[i - 1], factor * np.hypot(eta, rate / w_all[i]),
                                   rtol=1e-6)


def test_a_grid_that_leaves_an_excited_mode_just_above_the_cutoff_is_refined():
    """3 cable elements, 45 degrees in 0.25 s: at 30 intervals mode 2 (372 rad/s, omega h =
    3.1) is free and the linear modal optimum excites it (measured 3.9e-3 m against the rigid
    torque's 1e-2 m in mode 1); from 30 the choice refines until it is held."""
    ocp, T, angle = arm(3), 0.25, np.pi / 4
    rigid = rigid_optimum(pin_inertia(ocp), angle, T)
    free = free_modes(ocp, linear_optimum(ocp, angle, T, 30), T,
                      rigid.torque(np.linspace(0, T, 31)))
    assert [round(w) for w, _ in free] == [372]
    N = choose_intervals(ocp, angle, T, rigid, 30)
    assert N > 30 and free[0][0] * T / N < MODE_CUTOFF
