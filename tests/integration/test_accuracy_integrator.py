"""The integrator ``solver.accuracy`` chooses, on a run: a fine soft mesh gets Bathe's scheme,
which meets the accuracy against a converged IDA run of the same model and mesh in fewer steps
than IDA's BDF-5, whose step that mesh's fastest mode holds (docs/performance.md, "Accuracy
chooses the integrator")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ancf_core.model.build import build_model
from ancf_core.run.check import node_positions
from ancf_core.run.simulation import simulate
from ancf_core.scene import load_scene

CABLE = Path(__file__).parents[2] / "examples" / "scenes" / "pendulum_cable.toml"
BASE = ["beam.elements=24", "solver.t_end=0.3"]


@pytest.fixture(scope="module")
def runs():
    """The converged run, and the accuracy's own at 1e-3 m, of 24 cable elements (9520 rad/s)."""
    reference_scene = load_scene(CABLE, overrides=[*BASE, "solver.integrator='ida'",
                                                   "solver.rtol=1e-10", "solver.atol=1e-12"])
    model = build_model(reference_scene)
    reference = simulate(reference_scene, progress=False, model=model)
    scene = load_scene(CABLE, overrides=[*BASE, "solver.accuracy=1e-3"])
    chosen = simulate(scene, progress=False, model=model)
    ida_scene = load_scene(CABLE, overrides=[*BASE, "solver.accuracy=1e-3",
                                             "solver.integrator='ida'"])
    ida = simulate(ida_scene, progress=False, model=model)
    return scene, node_positions(reference, scene), chosen, ida


def test_a_fine_soft_mesh_runs_bathe_within_the_accuracy(runs):
    scene, reference, chosen, _ = runs
    assert chosen.stats["options"]["integrator"] == "bathe"
    assert chosen.stats["accuracy"]["chosen"]["integrator"] == "bathe"
    error = np.linalg.norm(node_positions(chosen, scene) - reference, axis=2).max()
    # K = 4 is the slender pendulum's; this mesh needed at most 1.8 over 1 s (benchmark), and
    # 0.3 s accumulates less: the error stays well inside, but not 100x inside
    assert 1e-3 * 1e-3 < error <= 1e-3, error


def test_bathe_takes_fewer_steps_than_bdf5_there(runs):
    _, _, chosen, ida = runs
    # BDF's steps at 1e-3 m on 24 cable elements: ~8000 per second held by the fastest mode
    # (h omega ~ 0.7, 9520 rad/s); Bathe's follow the motion: ~300 per second (benchmark)
    assert chosen.stats["nsteps"] * 5 < ida.stats["nsteps"]


ROOT_TORQUE = Path(__file__).parents[2] / "examples" / "scenes" / "pendulum_root_torque.toml"


@pytest.mark.parametrize("accuracy", [1e-3, 1e-5])
def test_the_damped_arm_runs_bathe_within_the_accuracy_over_its_3_s(accuracy):
    # The shipped scene adaptive Bathe weighs the damped modes' error on
    # (ancf_core/engine/onestep_damping.py): its 3 s swing, eta = 0.01 s, the longest run
    # (Bathe's error factor grows as t_end^1.5). Measured 8.3e-4 m at 1e-3 and 5.5e-6 m at
    # 1e-5 (5.8e-4 / 4.6e-6 m without the weights): within the accuracy, as promised
    scene = load_scene(ROOT_TORQUE, overrides=[f"solver.accuracy={accuracy}"])
    reference_scene = load_scene(ROOT_TORQUE, overrides=["solver.integrator='ida'",
                                                         "solver.rtol=1e-10", "solver.atol=1e-12",
                                                         "solver.max_steps=1000000"])
    model = build_model(scene)
    reference = node_positions(simulate(reference_scene, progress=False, model=model), scene)
    chosen = simulate(scene, progress=False, model=model)
    assert chosen.stats["options"]["integrator"] == "bathe"
    error = np.linalg.norm(node_positions(chosen, scene) - reference, axis=2).max()
    assert error <= accuracy, error
