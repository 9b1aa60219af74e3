"""Bathe with FMU inputs that are held: it steps past the communication points and
interpolates (ancf_core/engine/onestep_dense.py), and an input change at a point it stepped past
takes it back there on its own path first (``rewind``); the C driver against the Python
reference, the held run against one landed on every point.

    pin  o=====================================o  tip    examples/scenes/pendulum_root_torque.toml
      ^  root_torque held, or changed every 3rd 1 ms step      6 cable elements, damped
"""

from pathlib import Path

import numpy as np
import pytest

from ancf_core.engine import codecache
from ancf_core.engine.onestep import CONV_FAIL, ILL_INPUT
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene

pytestmark = pytest.mark.integration

ROOT_TORQUE = Path(__file__).resolve().parents[2] / "examples/scenes/pendulum_root_torque.toml"
H = 1e-3  # s, the communication step
TIP = slice(-4, -2)  # the tip node's position in e (cable element: x, y, x', y' per node)


@pytest.fixture(scope="module")
def arm():
    scene = load_scene(ROOT_TORQUE, overrides=["solver.t_end=1.0"])
    return scene, build_model(scene)


def _stepper(arm, compiled):
    scene, model = arm
    return Stepper(model, SolverOptions.of(scene).but(compiled=compiled))


def test_held_inputs_step_past_the_points_and_stay_within_the_accuracy_of_a_landed_run(arm):
    held, landed = _stepper(arm, False), _stepper(arm, False)
    gap = 0.0
    for k in range(300):
        held.step(H)
        landed.advance(landed.t + H, land=True)  # what every step did before
        gap = max(gap, np.abs(held.coordinates()[0][TIP] - landed.coordinates()[0][TIP]).max())
    assert held.stats()["nsteps"] < 0.9 * landed.stats()["nsteps"], (held.stats(),
                                                                       landed.stats())
    # two runs each within the scene's accuracy (1e-5 m) of the motion, on different steps:
    # measured 1.3e-7 m apart over 0.3 s
    assert gap < 1e-5 * 2, gap


def _every_third(stepper, n=150):
    for k in range(n):
        stepper.step(H, [2.0 * np.sin(40.0 * k * H)] if k % 3 == 0 else None)  # N m
    return stepper


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
def test_the_c_driver_rewinds_as_the_python_reference(arm):
    c, py = _every_third(_stepper(arm, True)), _every_third(_stepper(arm, False))
    assert c.compiled and not py.compiled
    # the same operations in the same order: round-off apart, and the same decisions
    ec, epy = c.coordinates()[0], py.coordinates()[0]
    np.testing.assert_allclose(ec, epy, rtol=0, atol=1e-11 * np.abs(epy).max())
    assert c.stats() == py.stats()


@pytest.mark.parametrize("compiled", [True, False], ids=["c", "python"])
def test_a_change_after_held_steps_starts_from_the_integrator_s_own_state(arm, compiled):
    if compiled and codecache.compiler() is None:
        pytest.skip("no C compiler")
    stepper = _stepper(arm, compiled)
    for _ in range(20):
        stepper.step(H)
    backend = stepper._ida
    assert stepper._past  # held: the integrator is beyond t, the state there interpolated
    e0, v0 = (a.copy() for a in stepper.coordinates())
    steps = stepper.stats()["nsteps"]
    stepper.set_inputs([1.0])  # N m
    assert not stepper._past
    # one step back from the last step's start to t: the positions and velocities (which the
    # jump keeps) are the integrator's, a step's error from the interpolant, not a copy of it
    assert stepper.stats()["nsteps"] == steps + 1
    e1, v1 = stepper.coordinates()
    print("rewound - interpolated:", np.abs(e1 - e0).max(), "m,", np.abs(v1 - v0).max(), "m/s")
    assert 0.0 < np.abs(e1 - e0).max() < 1e-6 and np.abs(v1 - v0).max() < 1e-3
    # a time before the last step's start cannot be reached: the backend says so
    assert backend.rewind(stepper.t - 1.0)[0] == ILL_INPUT


def test_a_failed_rewind_restarts_from_the_interpolated_state(arm, monkeypatch):
    """Should the step back onto the integrator's path fail, the change restarts the integrator
    from the interpolated state (exactly consistent with the new torque) and stepping goes on."""
    stepper = _stepper(arm, False)
    for _ in range(20):
        stepper.step(H)
    assert stepper._past
    e0 = stepper.coordinates()[0].copy()
    monkeypatch.setattr(stepper._ida, "rewind", lambda t: (CONV_FAIL, None, None))
    restarts = stepper.restarts
    stepper.set_inputs([1.0])  # N m
    np.testing.assert_array_equal(stepper.coordinates()[0], e0)  # the interpolated positions kept
    stepper.step(H)
    assert stepper.restarts == restarts + 1 and stepper.t == pytest.approx(21 * H)
    assert np.all(np.isfinite(stepper.x))
