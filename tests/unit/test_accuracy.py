"""solver.accuracy: the mapping from a position error (m) to BDF order and tolerances, and how a
scene's own solver keys override it (ancf_core/engine/accuracy.py, docs/scenes.md)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from ancf_core.engine.accuracy import (bathe_settings, CHOSEN_KEYS, DEFAULT_ACCURACY, DAMPED_SECTOR,
                                       LOW_ORDER_ABOVE, bdf_growth, check_settings,
                                       chosen_settings, fastest_frequency, report, settings_for)
from ancf_core.scene import SceneError, default_scene, dump_scene, load_scene, parse_scene
from ancf_core.engine.options import SolverOptions

ACCURACIES = [10.0 ** -k for k in range(1, 10)]
PENDULUM_FASTEST = 1705.0  # rad/s: the bound of the default pendulum's 12 elements


def fastest(scene) -> float:
    """The fastest mode (rad/s) the mapping sees on ``scene``."""
    return fastest_frequency(scene.beam, scene.material)


@pytest.mark.parametrize("length", [0.3, 1.2, 10.0])
def test_tolerances_shrink_with_the_accuracy_asked_for(length):
    settings = [settings_for(a, length, PENDULUM_FASTEST) for a in ACCURACIES]
    # strictly smaller within one BDF order; across the switch rtol rises, since order 2 is
    # held 30x tighter for the same accuracy (its error per rtol is larger on stiff scenes)
    for order in (2, 5):
        same = [s["rtol"] for s in settings if s["max_order"] == order]
        assert same == sorted(same, reverse=True) and len(set(same)) == len(same)
    for a, s in zip(ACCURACIES, settings):
        # a relative tolerance moves a node by about rtol L: never more than the accuracy
        assert s["rtol"] * length <= a
        assert s["atol"] <= a and s["atol_v"] >= s["atol"]


def test_order_two_for_loose_accuracies_and_five_for_tight_ones():
    length, omega = 1.0, 1000.0
    assert settings_for(10 * LOW_ORDER_ABOVE / omega, length, omega)["max_order"] == 2
    assert settings_for(LOW_ORDER_ABOVE / omega / 10, length, omega)["max_order"] == 5


def test_a_finer_mesh_switches_to_order_two_at_tighter_accuracies():
    """BDF-5's step is held by the fast modes of a fine mesh: order 2 takes over earlier (when
    IDA is asked for: left to the accuracy, the fine mesh gets Bathe's scheme,
    tests/unit/test_accuracy_integrator.py)."""
    coarse = load_scene(None, overrides=["solver.accuracy=1e-3"])
    fine = load_scene(None, overrides=["solver.accuracy=1e-3", "beam.elements=96"])
    assert SolverOptions.of(coarse).max_order == 5
    assert SolverOptions.of(fine, integrator="ida").max_order == 2


def test_a_stiffer_material_switches_to_order_two_at_tighter_accuracies():
    """Steel's fastest modes are 460x the soft pendulum's (sqrt(E / rho)): at 1e-5 m BDF-5 would
    take ~1e6 steps on the steel pendulum (docs/performance.md, "Accuracy")."""
    soft = load_scene(None, overrides=["solver.accuracy=1e-5"])
    steel = load_scene(None, overrides=["solver.accuracy=1e-5", "material.E=2.1e11",
                                        "material.rho=7850"])
    wave_speeds = math.sqrt(2.1e11 / 7850 / (0.7e6 / 5540))
    assert fastest(steel) / fastest(soft) == pytest.approx(wave_speeds, rel=1e-6)
    assert SolverOptions.of(soft).max_order == 5 and SolverOptions.of(steel).max_order == 2


def test_damping_caps_the_frequency_bdf5_must_resolve():
    """Kelvin-Voigt damping beta gives mode omega the damping ratio beta omega / 2: above
    2 cos(alpha) / beta the modes lie in BDF-5's stable sector and need no resolving."""
    steel = load_scene(None, overrides=["material.E=2.1e11", "material.rho=7850"])
    damped = load_scene(None, overrides=["material.E=2.1e11", "material.rho=7850",
                                         "material.damping=2e-3"])
    assert fastest(damped) == pytest.approx(2 * math.cos(DAMPED_SECTOR) / 2e-3)
    assert fastest(damped) < fastest(steel)


def test_bdf_growth_of_backward_euler_is_its_amplification_factor():
    """BDF-1: y_{n+1} = y_n / (1 - h lambda), one root."""
    for z in (-1.0, 0.5j, -3 + 2j, 0.3):
        assert bdf_growth(1, z) == pytest.approx(1 / abs(1 - z))


def test_bdf5_stability_where_the_mapping_assumes_it():
    """The stability facts the mapping rests on, from BDF-5's characteristic polynomial:
    unstable on an undamped mode (h lambda = i h omega) for 0.71 < h omega < 9.4, stable above
    and below; stable on every ray within DAMPED_SECTOR of the negative real axis, not beyond
    it; BDF-2 stable on the whole imaginary axis."""
    assert bdf_growth(5, 0.70j) <= 1 + 1e-12 and bdf_growth(5, 9.5j) <= 1 + 1e-12
    assert all(bdf_growth(5, 1j * w) > 1 for w in np.linspace(0.72, 9.38, 200))
    radii = np.geomspace(1e-3, 1e3, 400)
    inside = np.exp(1j * (math.pi - DAMPED_SECTOR + 1e-3))
    outside = np.exp(1j * (math.pi - DAMPED_SECTOR - 1e-2))
    assert max(bdf_growth(5, r * inside) for r in radii) <= 1 + 1e-9
    assert max(bdf_growth(5, r * outside) for r in radii) > 1
    assert max(bdf_growth(2, 1j * w) for w in radii) <= 1 + 1e-12


def test_tolerances_scale_with_the_beam_length():
    """The same relative accuracy on a beam 10x longer gives the same relative tolerance."""
    same = settings_for(1e-4, 10.0, PENDULUM_FASTEST)["rtol"]
    assert settings_for(1e-5, 1.0, PENDULUM_FASTEST)["rtol"] == pytest.approx(same)


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf")])
def test_a_non_positive_accuracy_is_refused(bad):
    with pytest.raises(ValueError, match="accuracy"):
        settings_for(bad, 1.0, PENDULUM_FASTEST)


def test_scene_refuses_a_bad_accuracy_naming_the_key():
    with pytest.raises(SceneError, match=r"solver\.accuracy"):
        load_scene(None, overrides=["solver.accuracy=-1e-3"])


def test_keys_the_scene_leaves_out_come_from_the_accuracy():
    # 1e-4 m: IDA's mapping on 12 shear elements (at 1e-3 m the accuracy chooses Bathe there)
    scene = load_scene(None, overrides=["solver.accuracy=1e-4"])
    expected = settings_for(1e-4, scene.beam.length, fastest(scene))
    assert {k: getattr(SolverOptions.of(scene), k) for k in CHOSEN_KEYS} == expected
    assert chosen_settings(scene) == {"integrator": "ida", **expected}


def test_the_scene_keeps_what_its_file_says():
    """The accuracy is resolved where the engine's options are made, not in the scene: a key
    the scene leaves out stays None there."""
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.rtol=1e-9"])
    assert scene.solver.rtol == 1e-9
    assert all(getattr(scene.solver, k) is None for k in CHOSEN_KEYS if k != "rtol")


def test_an_explicit_key_overrides_the_accuracy_and_the_others_are_still_chosen():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.rtol=1e-9"])
    expected = settings_for(1e-3, scene.beam.length, fastest(scene))
    options = SolverOptions.of(scene)
    assert options.rtol == 1e-9
    assert options.max_order == expected["max_order"] and options.atol == expected["atol"]
    assert "rtol" not in chosen_settings(scene)


def test_a_scene_that_sets_every_key_chooses_nothing():
    scene = load_scene(None, overrides=["solver.max_order=3", "solver.rtol=1e-6",
                                        "solver.atol=1e-8", "solver.atol_v=1e-7",
                                        "solver.integrator=ida"])
    assert chosen_settings(scene) == {}
    options = SolverOptions.of(scene)
    assert (options.max_order, options.rtol, options.atol, options.atol_v) == (3, 1e-6, 1e-8,
                                                                               1e-7)


def test_a_scene_that_sets_atol_holds_the_velocities_to_it():
    """atol_v = 0 (velocities at atol) when the scene sets atol but not atol_v, as before the
    accuracy existed: a looser velocity tolerance than the one asked for would surprise."""
    options = SolverOptions.of(load_scene(None, overrides=["solver.atol=1e-9"]))
    assert options.atol == 1e-9 and options.atol_v == 0.0


def test_changes_to_the_options_apply_after_the_choice():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3"])
    options = SolverOptions.of(scene, rtol=1e-9, compiled=False)
    assert options.rtol == 1e-9 and options.compiled is False
    assert options.atol == chosen_settings(scene)["atol"]


def test_changing_the_accuracy_of_a_scene_chooses_again_only_what_it_leaves_out():
    scene = default_scene()
    loose = replace(scene, solver=replace(scene.solver, accuracy=1e-2))
    assert SolverOptions.of(loose, integrator="ida").rtol == \
        settings_for(1e-2, scene.beam.length, fastest(scene))["rtol"]
    # at 1e-2 m the default pendulum gets Bathe's scheme (test_accuracy_integrator.py)
    assert SolverOptions.of(loose).rtol == bathe_settings(1e-2, scene.beam.length)["rtol"]
    mine = replace(loose, solver=replace(loose.solver, rtol=1e-9))
    again = SolverOptions.of(replace(mine, solver=replace(mine.solver, accuracy=1e-6)))
    assert again.rtol == 1e-9  # the user's, kept
    assert again.atol == settings_for(1e-6, scene.beam.length, fastest(scene))["atol"]


def test_the_report_tells_what_was_chosen_and_whether_the_run_used_it():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.rtol=1e-9"])
    options = SolverOptions.of(scene)
    out = report(scene, options)
    assert out["requested_m"] == 1e-3 and out["chosen"] == chosen_settings(scene)
    assert out["set_by_scene"] == ["rtol"] and out["run_as_chosen"] is True
    assert out["fastest_mode_rad_s"] == fastest(scene)  # the order was chosen on it
    assert report(scene, options.but(atol=1.0))["run_as_chosen"] is False
    fixed = load_scene(None, overrides=["solver.max_order=2", "solver.integrator=ida"])
    assert "fastest_mode_rad_s" not in report(fixed, SolverOptions.of(fixed))


def test_the_written_scene_keeps_the_chosen_keys_chosen():
    """scene.toml of a run holds the accuracy, not the tolerances chosen from it: read back and
    given another accuracy, it chooses again."""
    scene = load_scene(None, overrides=["solver.accuracy=1e-4", "solver.max_order=3"])
    text = dump_scene(scene)
    solver = tomllib.loads(text)["solver"]
    assert solver["accuracy"] == 1e-4 and solver["max_order"] == 3 and "rtol" not in solver
    assert parse_scene(tomllib.loads(text), scene.name) == scene


def test_the_check_run_is_the_mapping_at_a_hundredth_of_the_accuracy():
    scene = load_scene(None, overrides=["solver.accuracy=1e-4"])  # IDA's mapping (above)
    options = SolverOptions.of(scene)
    tight = check_settings(scene, options, 100.0)
    expected = settings_for(1e-6, scene.beam.length, fastest(scene))
    assert {k: getattr(tight, k) for k in CHOSEN_KEYS} == expected


def test_the_check_keeps_an_order_the_scene_fixed():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.max_order=2"])
    tight = check_settings(scene, SolverOptions.of(scene), 100.0)
    expected = settings_for(1e-5, scene.beam.length, fastest(scene), order=2)
    assert tight.max_order == 2 and tight.rtol == expected["rtol"]


def test_the_check_divides_the_tolerances_the_scene_set():
    scene = load_scene(None, overrides=["solver.rtol=1e-4", "solver.atol=1e-6"])
    options = SolverOptions.of(scene)
    tight = check_settings(scene, options, 100.0)
    assert tight.rtol == pytest.approx(1e-6) and tight.atol == pytest.approx(1e-8)


def test_the_check_shrinks_a_fixed_step_by_the_square_root_of_the_factor():
    """Both one-step integrators are of second order: step / 10 is 100x more accurate. A check
    that kept the step would rerun the same steps and report no error at all."""
    scene = load_scene(None, overrides=["solver.integrator=bathe", "solver.step=2.5e-3"])
    options = SolverOptions.of(scene)
    tight = check_settings(scene, options, 100.0)
    assert tight.step == pytest.approx(2.5e-4) and tight.integrator == "bathe"
    assert check_settings(default_scene(), SolverOptions.of(default_scene()), 100.0).step is None


def test_the_mapping_chooses_the_same_with_a_one_step_integrator():
    """Generalized-alpha runs at a fixed step (no error estimate): its Newton test takes the
    tolerances the accuracy gives IDA. Adaptive Bathe has its own (test_accuracy_integrator)."""
    one_step = load_scene(None, overrides=["solver.integrator=generalized_alpha"])
    ida = chosen_settings(default_scene())
    assert ida.pop("integrator") == "ida"
    assert chosen_settings(one_step) == ida


def test_default_accuracy_is_documented():
    from pathlib import Path
    text = (Path(__file__).parents[2] / "docs" / "scenes.md").read_text(encoding="utf-8")
    assert f"| `accuracy` | float | m | `{DEFAULT_ACCURACY:.0e}`".replace("e-0", "e-") in text


def test_the_rtol_factors_are_documented():
    """docs/scenes.md's `rtol` row states both factors of RTOL_PER_ACCURACY (it once said 0.003
    for order 2 while the code used 0.001)."""
    from pathlib import Path
    from ancf_core.engine.accuracy import RTOL_PER_ACCURACY
    text = (Path(__file__).parents[2] / "docs" / "scenes.md").read_text(encoding="utf-8")
    row = next(line for line in text.splitlines() if line.startswith("| `rtol` |"))
    assert (f"{RTOL_PER_ACCURACY[5]:g} `accuracy / beam.length` at BDF-5, "
            f"{RTOL_PER_ACCURACY[2]:g} of it at order 2") in row
