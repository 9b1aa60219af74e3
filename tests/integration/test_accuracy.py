"""solver.accuracy on a run: the error reached is at most the one asked for, against a converged
run of the same model and mesh, and the a-posteriori check says so (docs/performance.md,
"Accuracy")."""

from __future__ import annotations

import numpy as np
import pytest

from ancf_core.engine.accuracy import fastest_frequency
from ancf_core.run.check import check_accuracy, node_positions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.options import SolverOptions

BASE = ["beam.elements=6", "solver.t_end=0.3", "outputs.ry_norm_at=[]", "solver.compiled=false"]


@pytest.fixture(scope="module")
def converged():
    scene = load_scene(None, overrides=[*BASE, "solver.rtol=1e-10", "solver.atol=1e-12"])
    model = build_model(scene)
    return model, node_positions(simulate(scene, progress=False, model=model), scene)


@pytest.mark.parametrize("accuracy", [1e-2, 1e-4, 1e-6])
def test_the_error_reached_is_within_the_accuracy(converged, accuracy):
    model, reference = converged
    scene = load_scene(None, overrides=[*BASE, f"solver.accuracy={accuracy}"])
    r = simulate(scene, SolverOptions.of(scene), progress=False, model=model)
    error = np.linalg.norm(node_positions(r, scene) - reference, axis=2).max()
    # the mapping's safety factors kept every scanned scene below its accuracy; they are set by
    # the hardest scenes (the damped steel cantilever, the steel pendulum's velocities), so this
    # gentle one gets 5e-4 of 1e-2 m (measured); below 1e-4 of it the mapping would pay far too
    # much
    assert 1e-4 * accuracy < error <= accuracy, error
    assert r.stats["accuracy"]["requested_m"] == accuracy and r.stats["accuracy"]["run_as_chosen"]
    # the mode the order was chosen on is reported with the choice
    assert r.stats["accuracy"]["fastest_mode_rad_s"] == fastest_frequency(scene.beam,
                                                                           scene.material)


@pytest.mark.expected_warning("the check's warning is what is tested; rtol 1e-2 also drifts")
def test_the_check_warns_when_explicit_tolerances_miss_the_accuracy():
    scene = load_scene(None, overrides=[*BASE, "solver.accuracy=1e-6", "solver.rtol=1e-2",
                                        "solver.atol=1e-2"])
    model = build_model(scene)
    r = simulate(scene, progress=False, model=model)
    check = check_accuracy(scene, r, model=model)
    assert check.within_request is False and check.error_max > 1e-6
    assert "exceeds solver.accuracy = 1e-06 m" in check.advice()
    assert "sets rtol, atol" in check.advice()  # the explicit keys are named


@pytest.mark.expected_warning("the slider-crank's rod is at l/h = 4.7: the locking warning is "
                              "right")
def test_a_stiff_undamped_scene_gets_order_two_and_reaches_its_accuracy():
    """The slider-crank (steel, fastest mode 2.6e6 rad/s) with its own tolerances removed: the
    accuracy chooses order 2 on the fastest mode, steps over it and reaches 1 mm against a run
    100x tighter. With the former switch on the element count it got BDF-5, whose step is held
    at 0.71 / omega_max: ~1e6 steps in 0.2 s (docs/performance.md, "Accuracy")."""
    from ancf_core.scene import load_scene_mapping, parse_scene

    mapping = load_scene_mapping("examples/scenes/slider_crank.toml")
    solver = {k: v for k, v in mapping["solver"].items()
              if k not in ("max_order", "rtol", "atol", "atol_v")}
    mapping["solver"] = {**solver, "accuracy": 1e-3, "t_end": 0.05, "compiled": False}
    scene = parse_scene(mapping, "slider_crank")
    assert SolverOptions.of(scene).max_order == 2
    model = build_model(scene)
    r = simulate(scene, progress=False, model=model)
    tight = simulate(scene, SolverOptions.of(scene).but(rtol=3e-8, atol=3e-9, atol_v=3e-8),
                     progress=False, model=model)
    error = np.linalg.norm(node_positions(r, scene) - node_positions(tight, scene), axis=2).max()
    assert error <= 1e-3
    # stepping over the fast modes: 8421 steps measured; BDF-5 took 0.8-1.1 million steps in the
    # scene's 0.2 s (docs/performance.md), ~2e5 per 0.05 s: the bound sits between, 2x and 1/10
    assert r.stats["nsteps"] < 18000
