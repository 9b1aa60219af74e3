"""The slew as an open ``casadi.Opti`` (issue 32, ``docs/optimal_control.md``): the building
block ``ancf_core.ocp.slew_problem`` is what ``rest_to_rest`` solves, a user's own additions to
it converge and are re-simulated, and the grid holds the modes the torque excites or says which
it leaves free.

::

          y
          ^    o  tip at rest at L (cos a, sin a) after T
          |   /
     tau  |  /         rest-to-rest turn of the pinned aluminium cable arm, min int tau^2
      ->  o===========o  tip at rest along +x at t = 0           L = 1 m, g = 0
"""

from __future__ import annotations

import importlib.util
import sys
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ancf_core.ocp import slew_problem
from ancf_core.rest_to_rest import rest_to_rest
from ancf_core.scene import load_scene

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SCENE = EXAMPLES / "scenes" / "flexible_arm_cable.toml"


def load_example(name: str):
    """Import ``examples/<name>.py`` as a module (examples are not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def cable(elements: int):
    return load_scene(SCENE, overrides=[f"beam.elements={elements}"])


def test_the_problem_is_an_opti_with_the_transcription_set():
    """Built, not solved: the grid, the torque zero at both ends, the tip at the rest start, the
    initial guess dynamically feasible (the cable's first start: the linear modal optimum,
    polished) and the objective scaled by the rigid optimum (the linear optimum costs more than
    the rigid arm's, which ignores the modes it holds, and less than the sine's 2 pi^2 / 12 =
    1.645)."""
    prob = slew_problem(cable(2), np.pi / 2, 0.22, intervals=10, degree=3)
    opti = prob.opti
    assert isinstance(opti, ca.Opti) and isinstance(prob.torque, ca.MX)
    np.testing.assert_allclose(prob.t, np.linspace(0.0, 0.22, 11))
    assert prob.torque.shape == (11, 1) and prob.tip.shape == (2, 11)
    assert prob.states.shape[1] == 11 and len(prob.held_modes) >= 2
    guess = opti.initial()
    tau = np.array(opti.value(prob.torque, guess)).ravel()
    assert tau[0] == tau[-1] == 0.0
    # the tip at t = 0 is the scene's (L, 0) exactly; at T the linear guess has turned it near
    # the target (5.1e-2 m measured: the linear model's error on a 90 degree slew), not at it
    tip = np.array(opti.value(prob.tip, guess))
    np.testing.assert_allclose(tip[:, 0], [1.0, 0.0], atol=1e-12)
    assert np.hypot(tip[0, -1], tip[1, -1] - 1.0) < 0.1
    # 1e-6: the Newton polish's tolerance (1e-8 on scaled rows) and the terminal rows' share
    g = np.array(opti.value(opti.g, guess)).ravel()
    assert np.abs(g[: len(g) - 2 * len(prob.held_modes)]).max() < 1e-6
    # the linear optimum through 10 intervals: measured 1.234; above the rigid optimum (1),
    # below the sine's 1.645
    assert 1.0 < float(opti.value(opti.f, guess)) < 1.645


def test_rest_to_rest_is_the_problem_solved():
    """The same NLP, the same guess, the same derivatives: the same iterations and torque. Its
    grid leaves mode 2 (410 rad/s, omega h = 4.5) free, which the optimum excites less than the
    warning's threshold (expected 3.6e-3 m against 0.05 of the rigid torque's 9e-2 m; the
    re-simulated residual: 1.4e-3 m): no warning."""
    args = dict(intervals=20, degree=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = rest_to_rest(cable(2), np.pi / 2, 0.22, **args)
    s = slew_problem(cable(2), np.pi / 2, 0.22, **args).solve()
    assert r.converged and s.converged and r.iterations == s.iterations
    np.testing.assert_array_equal(r.torque, s.torque)
    assert r.residual_vibration == s.residual_vibration
    assert r.free_modes == ()


def test_a_users_script_with_rest_ends_and_smoothing_converges_and_is_resimulated():
    """examples/slew_problem_script.py on 20 intervals of Radau IIA(3): the torque at rest at
    both ends (its first and last interval values zero), a torque-rate term and a rate bound
    added in Opti's language. Measured: Solve_Succeeded after 84 iterations, the rate bound
    active (5.00 x the ramp), residual 9.9e-4 m against 7.3e-2 m (73x)."""
    out = load_example("slew_problem_script").main(intervals=20, degree=3)
    r, rates, ramp = out["result"], out["rates"], out["ramp"]
    assert r.converged
    peak = np.abs(r.torque).max()
    # IPOPT's constraint tolerance on scaled torques (1e-8) times the torque scale: 1e-6 of peak
    assert abs(r.torque[1]) < 1e-6 * peak and abs(r.torque[-2]) < 1e-6 * peak
    assert np.abs(rates).max() <= 5.0 * ramp * (1 + 1e-6)
    assert r.rigid_residual_vibration > 10.0 * r.residual_vibration
    assert r.runs["optimal"]["time"][-1] > 1.0  # re-simulated for 1 s after T


def test_a_grid_too_coarse_warns_naming_the_free_mode():
    """30 intervals of Radau IIA(3) for 90 degrees in 0.22 s: mode 2 (410 rad/s) has
    omega h = 3.01, just above the cutoff, so it is left free, and the optimum excites it.
    IPOPT converges; the warning names the mode and its expected residual, and the residual
    re-simulated is of that size (measured 1.1e-2 m expected, 5.4e-3 m re-simulated: 13x less
    than the rigid torque's, against 50x on 20 intervals, whose mode 2 is far above the cutoff
    and hardly excited)."""
    with pytest.warns(UserWarning, match=r"intervals=30: .* 410 rad/s") as caught:
        r = rest_to_rest(cable(2), np.pi / 2, 0.22, intervals=30, degree=3)
    assert caught[0].filename == __file__  # the warning names the user's call
    assert r.converged
    (omega, expected), = r.free_modes
    assert omega == pytest.approx(410.3, rel=1e-3)
    # the linear modal model against the full one's re-simulation: the same order
    assert 0.3 < r.residual_vibration / expected < 3.0


def test_the_chosen_grid_holds_the_modes_of_three_elements():
    """The issue's case: 3 cable elements, 45 degrees in 0.25 s. At 30 intervals mode 2 (372
    rad/s, omega h = 3.1) was free and the optimum left 4.1x less vibration than the rigid
    torque (measured again: 4.1x, with the warning); with intervals=None the call chooses 40,
    which hold it: measured 21 iterations, 1.5e-4 m against 1.4e-2 m (91x), no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = rest_to_rest(cable(3), np.pi / 4, 0.25)
    assert r.converged and r.free_modes == ()
    assert np.any(np.isclose(r.held_modes, 371.8, rtol=1e-3))
    assert r.rigid_residual_vibration > 10.0 * r.residual_vibration
