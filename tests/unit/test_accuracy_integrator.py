"""``solver.accuracy`` choosing the integrator (``ancf_core.engine.accuracy.integrator_for``) and
adaptive Bathe's tolerances (``bathe_settings``): the rules as stated in their docstrings; their
calibration is ``python -m benchmarks.onestep_accuracy`` (docs/performance.md)."""

import math

import pytest

from ancf_core.engine.accuracy import (BATHE_ERROR_FACTOR, ONE_STEP_ABOVE, SOFT_BELOW,
                                       bathe_settings, chosen_settings, fastest_frequency,
                                       integrator_for, report, slowest_bending)
from ancf_core.engine.options import SolverOptions
from ancf_core.scene import load_scene

CABLE = "examples/scenes/pendulum_cable.toml"


def cable(n: int, *more: str):
    from pathlib import Path
    return load_scene(Path(__file__).parents[2] / CABLE, overrides=[f"beam.elements={n}", *more])


def test_slowest_bending_is_the_clamped_beams_first_mode():
    """3.516 sqrt(EI / (rho A L^4)) with I / A = h^2 / 12, written out for the default beam."""
    scene = load_scene(None)
    b, m = scene.beam, scene.material
    EI, rhoA = m.E * b.width * b.height**3 / 12.0, m.rho * b.width * b.height
    assert slowest_bending(b, m) == pytest.approx(3.516 * math.sqrt(EI / (rhoA * b.length**4)),
                                                  rel=1e-12)


def test_fine_soft_meshes_get_bathe_and_coarse_ones_ida():
    # the fastest mode grows as n^2 on the cable: 2380 rad/s at 12 elements, 9520 at 24
    assert fastest_frequency(cable(12).beam, cable(12).material) < ONE_STEP_ABOVE
    assert fastest_frequency(cable(24).beam, cable(24).material) >= ONE_STEP_ABOVE
    assert integrator_for(cable(12)) == "ida" and integrator_for(cable(24)) == "bathe"
    assert SolverOptions.of(cable(96)).integrator == "bathe"


def test_a_nearly_rigid_beam_stays_with_ida():
    steel = load_scene(None, overrides=["material.E=2.1e11", "material.rho=7850",
                                        "beam.elements=24"])
    assert fastest_frequency(steel.beam, steel.material) >= ONE_STEP_ABOVE
    assert slowest_bending(steel.beam, steel.material) >= SOFT_BELOW
    assert integrator_for(steel) == "ida"


@pytest.mark.parametrize("override", ["solver.method=eliminate", "solver.rtol=1e-6",
                                      "solver.atol=1e-8", "solver.max_order=2"])
def test_what_a_scene_sets_for_ida_keeps_ida(override):
    """The eliminated form is CVODE's ODE; tolerances or an order a scene sets are IDA's."""
    assert integrator_for(cable(24, override)) == "ida"


def test_a_scene_that_names_its_integrator_keeps_it():
    assert integrator_for(cable(24, "solver.integrator=ida")) == "ida"
    assert integrator_for(cable(6, "solver.integrator=bathe")) == "bathe"
    assert "integrator" not in chosen_settings(cable(24, "solver.integrator=ida"))


def test_bathe_tolerances_follow_the_error_law():
    """rtol = (accuracy / (K L))^(3/2): the error K L rtol^(2/3) it stands for is the accuracy."""
    for accuracy in (1e-2, 1e-3, 1e-5):
        s = bathe_settings(accuracy, 1.2)
        assert BATHE_ERROR_FACTOR * 1.2 * s["rtol"] ** (2 / 3) == pytest.approx(accuracy)
        assert s["atol"] == s["rtol"] == s["atol_v"]
    short = bathe_settings(1e-3, 0.5)
    assert short["atol"] == pytest.approx(short["rtol"] * 0.5)
    with pytest.raises(ValueError, match="accuracy"):
        bathe_settings(-1.0, 1.0)


def test_chosen_bathe_runs_on_its_own_tolerances_and_reports_the_choice():
    scene = cable(24, "solver.accuracy=1e-3")
    options = SolverOptions.of(scene)
    assert (options.integrator, options.step) == ("bathe", None)
    assert options.rtol == pytest.approx(bathe_settings(1e-3, 1.2)["rtol"])
    out = report(scene, options)
    assert out["chosen"]["integrator"] == "bathe" and out["run_as_chosen"]
    assert out["fastest_mode_rad_s"] >= ONE_STEP_ABOVE


def test_sensitivities_ask_for_ida_and_get_its_tolerances():
    scene = cable(24, "solver.accuracy=1e-3")
    ida = SolverOptions.of(scene, integrator="ida")
    assert ida.integrator == "ida"
    assert ida.rtol == SolverOptions.of(cable(24, "solver.accuracy=1e-3",
                                              "solver.integrator=ida")).rtol
