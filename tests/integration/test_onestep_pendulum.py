"""The one-step integrators (solver.integrator = "bathe" | "generalized_alpha") on the pendulum:
the tip against a tight IDA run, second order, the constraint at position level, and the C
driver (onestep_driver.c) against the Python reference (ancf_core/engine/onestep.py).

    pin  o=====o=====o=====o=====o  tip      the default pendulum (shear), 4 elements, 1 s
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ancf_core.engine import codecache
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene

pytestmark = pytest.mark.integration

FOUR = ["beam.elements=4", "outputs.ry_norm_at=[]"]
TWO = ["beam.elements=2", "outputs.ry_norm_at=[]"]
# Issue 30 measured a tip error of about 1e-5 m at h = 2.5e-4 s on the 1 s pendulum (6-96
# cable elements, both methods); measured here 2.1e-6 m (Bathe) and 5.3e-6 m (alpha)
TIP_AT_QUARTER_MS = 1e-5  # m
# The reference: IDA at rtol 1e-10 is ~1e-8 m from rtol 1e-11, far below the errors compared
REFERENCE = dict(integrator="ida", rtol=1e-10, atol=1e-12, max_steps=10**6)
# Halving h divides the error by 4 (measured 3.99 Bathe, 3.74 alpha at 5e-4 -> 2.5e-4 s);
# the next error term's share is ~h omega of the fastest mode the tip sees
ORDER_SLACK = 0.3


@pytest.fixture(scope="module")
def four():
    scene = load_scene(None, overrides=FOUR)
    return scene, build_model(scene)


def _tip(scene, model, t_end=1.0, **options):
    stepper = Stepper(model, SolverOptions.of(scene).but(**options))
    for k in range(1, round(t_end / 0.01) + 1):
        stepper.advance(k * 0.01)  # not landed: adaptive Bathe steps past and interpolates
    y = dict(zip(model.output_names, stepper.outputs()))
    return np.array([y["tip_x"], y["tip_y"]]), stepper


@pytest.fixture(scope="module")
def reference(four):
    return _tip(*four, **REFERENCE)[0]


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
def test_fixed_step_tip_error_and_second_order_on_the_4_element_pendulum(four, reference,
                                                                         integrator):
    errors = [np.linalg.norm(_tip(*four, integrator=integrator, step=h)[0] - reference)
              for h in (5e-4, 2.5e-4)]
    assert errors[1] < TIP_AT_QUARTER_MS, errors
    assert abs(np.log2(errors[0] / errors[1]) - 2) < ORDER_SLACK, errors


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
def test_the_ggl_form_keeps_the_pin_at_position_level(integrator):
    scene = load_scene(None, overrides=TWO)
    model = build_model(scene)
    s = model.system
    constraint = ca.Function("C", [s.e, s.t, s.u], [s.C])
    _, stepper = _tip(scene, model, t_end=0.3, method="ggl", integrator=integrator, step=1e-3,
                      compiled=False)
    e, _ = stepper.coordinates()
    # GGL solves C(e) = 0 itself at every stage, to Newton's tolerance (0.01 of atol 1e-7 m);
    # the pin's C is linear in e, so generalized-alpha's mid-point keeps it too
    assert np.abs(np.array(constraint(e, stepper.t, model.default_u()))).max() < 1e-9


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
@pytest.mark.parametrize("options", [dict(integrator="bathe"),
                                     dict(integrator="generalized_alpha", step=1e-3)],
                         ids=["bathe-adaptive", "alpha-fixed"])
@pytest.mark.parametrize("method", ["index1", "ggl"])
def test_the_c_driver_takes_the_python_reference_s_steps(options, method):
    scene = load_scene(None, overrides=TWO)
    model = build_model(scene)
    runs = [_tip(scene, model, t_end=0.3, method=method, compiled=compiled, **options)[1]
            for compiled in (True, False)]
    assert runs[0].compiled and not runs[1].compiled
    # the same operations in the same order: round-off apart (measured 1e-13 relative, the
    # sums of the WRMS norms are ordered differently), and the same decisions
    np.testing.assert_allclose(runs[0].x, runs[1].x, rtol=0, atol=1e-11 * np.abs(runs[1].x).max())
    assert runs[0].stats() == runs[1].stats()


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
def test_the_c_driver_takes_the_python_reference_s_steps_on_a_banded_reduced_matrix():
    # 24 cable elements: R (ancf_core/engine/onestep_reduced.py) has 102 unknowns in a band of
    # half-width 9, which the C driver solves with its own back-substitution (band_solve) on
    # SUNDIALS' band LU and the Python one with LAPACK's dgbtrs: round-off apart, growing with
    # the steps on this stiffer mesh (measured 3.5e-12 / 1.0e-11 / 1.4e-11 of max |x| after
    # 52 / 100 / 242 steps; 1e-10 bounds it), and the same decisions
    scene = load_scene(None, overrides=["beam.element=cable", "beam.elements=24",
                                        "outputs.ry_norm_at=[]"])
    model = build_model(scene)
    runs = [_tip(scene, model, t_end=0.05, integrator="bathe", compiled=compiled)[1]
            for compiled in (True, False)]
    assert runs[0].compiled and not runs[1].compiled
    np.testing.assert_allclose(runs[0].x, runs[1].x, rtol=0, atol=1e-10 * np.abs(runs[1].x).max())
    assert runs[0].stats() == runs[1].stats()


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
def test_the_adaptive_bathe_tip_error_falls_with_rtol(four, reference):
    # measured 5.8e-5 / 1.5e-5 / 3.3e-6 m (3.8x and 4.5x per decade; per-step control of a
    # local error ~h^3 gives rtol^(2/3), 4.6x). A controller that ignores rtol (before the
    # Newton test saw a stale cj: 1.4e-5 / 2.2e-4 / 1.4e-5 m) fails the 2x per decade asked
    errors = [np.linalg.norm(_tip(*four, integrator="bathe", rtol=rtol, atol=rtol)[0]
                             - reference) for rtol in (1e-6, 1e-7, 1e-8)]
    gains = np.divide(errors[:-1], errors[1:])
    assert np.all((gains > 2) & (gains < 12)), (errors, gains)


ROOT_TORQUE = Path(__file__).resolve().parents[2] / "examples/scenes/pendulum_root_torque.toml"


def _torque_loop(compiled: bool, n: int = 50):
    """The root-torque arm (6 cable elements, Kelvin-Voigt damping 0.01 s) with its torque
    changed at every 1 ms step for n steps: (stepper, last state)."""
    scene = load_scene(ROOT_TORQUE, overrides=["solver.t_end=1.0"])
    model = build_model(scene)
    stepper = Stepper(model, SolverOptions.of(scene).but(compiled=compiled))
    for k in range(n):
        stepper.step(1e-3, [2.0 * np.sin(40.0 * k * 1e-3)])  # N m
    return stepper, stepper.coordinates()[0]


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
def test_the_c_driver_takes_the_python_reference_s_steps_with_a_changing_torque():
    # adaptive Bathe (the accuracy's choice with inputs) re-forms its Newton matrix within each
    # change's transient and weighs the damped modes' error (onestep_damping): both backends
    # make the same decisions, the states equal to round-off (as above)
    (c, ec), (py, epy) = _torque_loop(True), _torque_loop(False)
    assert c.compiled and not py.compiled
    np.testing.assert_allclose(ec, epy, rtol=0, atol=1e-11 * np.abs(epy).max())
    assert c.stats() == py.stats()
    stats = py.stats()
    # re-formed for new step sizes without evaluating: fewer evaluations than factorisations
    assert stats["njevals"] < stats["nlinsetups"], stats
    # the first step after a change starts from what the last change's first step proposed:
    # measured 0 rejected attempts in these 50 changes (1 in 1000 on benchmarks.fmu_loop's PD
    # loop); tried at the planned step instead, 1.2 per change
    assert stats["netfails"] <= 5, stats
