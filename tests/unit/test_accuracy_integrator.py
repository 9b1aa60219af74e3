"""``solver.accuracy`` choosing the integrator (``ancf_core.engine.accuracy.integrator_for``) and
adaptive Bathe's tolerances (``bathe_settings``): the rules as stated in their docstrings; their
calibration is ``python -m benchmarks.onestep_accuracy`` (docs/performance.md)."""

import math
from dataclasses import replace

import pytest

from ancf_core.engine.accuracy import (BATHE_ERROR_FACTOR, BATHE_STEP_PER_CBRT_RTOL,
                                       BATHE_VELOCITY_STEPS, ONE_STEP_ABOVE, SOFT_BELOW,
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


def test_bathe_where_bdf5s_step_would_be_far_shorter_than_bathes():
    """omega rtol_B^(1/3) >= 22 rad/s, rtol_B^(1/3) proportional to Bathe's step: the fine
    cable mesh at 1e-5 m; the finer the accuracy, the finer the mesh it takes."""
    def product(scene):
        rtol = bathe_settings(scene.solver.accuracy, scene.beam.length)["rtol"]
        return fastest_frequency(scene.beam, scene.material) * rtol ** (1 / 3)

    for scene, expected in [(cable(24), "ida"), (cable(96), "bathe"),  # 13.7, 219 rad/s
                            (cable(6, "solver.accuracy=1e-3"), "ida"),  # 10.6
                            (cable(12, "solver.accuracy=1e-3"), "bathe"),  # 34
                            (load_scene(None, overrides=["beam.elements=96"]), "ida"),  # 19.6
                            (load_scene(None, overrides=["solver.accuracy=1e-3"]), "bathe")]:  # 24.6
        assert (product(scene) >= ONE_STEP_ABOVE) == (expected == "bathe")
        assert integrator_for(scene) == expected
    assert SolverOptions.of(cable(96)).integrator == "bathe"


def test_a_nearly_rigid_beam_stays_with_ida():
    steel = load_scene(None, overrides=["material.E=2.1e11", "material.rho=7850",
                                        "beam.elements=24"])
    assert fastest_frequency(steel.beam, steel.material) > 1e5  # 12x the soft 96-element mesh
    assert slowest_bending(steel.beam, steel.material) >= SOFT_BELOW
    assert integrator_for(steel) == "ida"


@pytest.mark.parametrize("override", ["solver.method=eliminate", "solver.rtol=1e-6",
                                      "solver.atol=1e-8", "solver.max_order=2"])
def test_what_a_scene_sets_for_ida_keeps_ida(override):
    """The eliminated form is CVODE's ODE; tolerances or an order a scene sets are IDA's."""
    assert integrator_for(cable(96)) == "bathe"
    assert integrator_for(cable(96, override)) == "ida"


def test_a_scene_that_names_its_integrator_keeps_it():
    assert integrator_for(cable(24, "solver.integrator=ida")) == "ida"
    assert integrator_for(cable(6, "solver.integrator=bathe")) == "bathe"
    assert "integrator" not in chosen_settings(cable(24, "solver.integrator=ida"))


def test_bathe_tolerances_follow_the_error_law():
    """rtol = (accuracy / (K L))^(3/2): the error K L rtol^(2/3) it stands for is the accuracy."""
    for accuracy in (1e-2, 1e-3, 1e-5):
        s = bathe_settings(accuracy, 1.2)
        assert BATHE_ERROR_FACTOR * 1.2 * s["rtol"] ** (2 / 3) == pytest.approx(accuracy)
        h_b = BATHE_STEP_PER_CBRT_RTOL * s["rtol"] ** (1 / 3)  # s
        assert s["atol"] == s["rtol"]
        assert s["atol_v"] == pytest.approx(s["atol"] / (BATHE_VELOCITY_STEPS * h_b))
    short = bathe_settings(1e-3, 0.5)
    assert short["atol"] == pytest.approx(short["rtol"] * 0.5)
    with pytest.raises(ValueError, match="accuracy"):
        bathe_settings(-1.0, 1.0)


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
def test_a_fixed_step_holds_the_velocities_to_what_moves_a_step_by_a_tenth_of_atol(integrator):
    """At a fixed step h the velocities enter Newton's test only, and a velocity error dv moves
    a step's positions by about h dv: atol_v = atol / (10 h), as adaptive Bathe's with its h_B.
    The positions keep the accuracy's BDF tolerances; a scene's own atol_v is kept."""
    h = 2.5e-4
    scene = cable(24, f"solver.integrator={integrator}", f"solver.step={h}")
    s = chosen_settings(scene)
    ida = chosen_settings(cable(24, "solver.integrator=ida"))
    assert (s["rtol"], s["atol"]) == (ida["rtol"], ida["atol"])
    assert s["atol_v"] == pytest.approx(s["atol"] / (BATHE_VELOCITY_STEPS * h))
    own = chosen_settings(cable(24, f"solver.integrator={integrator}", f"solver.step={h}",
                                "solver.atol_v=1e-6"))
    assert "atol_v" not in own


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


def test_fmu_inputs_get_bathe_on_any_mesh():
    """A master sets FMU inputs every communication step, and each change restarts IDA."""
    from pathlib import Path
    scene = load_scene(Path(__file__).parents[2] / "examples/scenes/pendulum_root_torque.toml")
    assert integrator_for(replace(scene, fmu=replace(scene.fmu, inputs=()))) == "ida"
    assert scene.fmu.inputs and integrator_for(scene) == "bathe"


def test_longer_runs_get_tighter_bathe_tolerances():
    """The local and phase errors add up over the run: the error factor grows as T^p beyond
    1 s (p = BATHE_DURATION_EXPONENT), rtol falls as T^(-3 p / 2)."""
    from ancf_core.engine.accuracy import BATHE_DURATION_EXPONENT
    one, three = bathe_settings(1e-5, 1.2, 1.0), bathe_settings(1e-5, 1.2, 3.0)
    assert three["rtol"] == pytest.approx(one["rtol"] / 3.0 ** (1.5 * BATHE_DURATION_EXPONENT))
    assert bathe_settings(1e-5, 1.2, 0.2) == one  # never looser than a 1 s run's
    long_run = cable(96, "solver.t_end=3.0")
    assert SolverOptions.of(long_run).rtol == pytest.approx(three["rtol"])


def test_a_beam_bent_far_by_its_weight_stays_with_ida():
    """g = 50 on a fine mesh: the bending group is 5.1x the default's, where Bathe needed K = 38."""
    from ancf_core.engine.accuracy import GRAVITY_GROUP_BELOW, gravity_group
    soft, heavy = cable(48), cable(48, "gravity.g=50")
    assert gravity_group(soft) == pytest.approx(
        12 * 5540 * 9.81 * 1.2**3 / (0.7e6 * 0.08**2), rel=1e-12)  # 251
    assert gravity_group(heavy) >= GRAVITY_GROUP_BELOW > gravity_group(soft)
    assert (integrator_for(soft), integrator_for(heavy)) == ("bathe", "ida")
