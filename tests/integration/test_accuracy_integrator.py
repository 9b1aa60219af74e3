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
