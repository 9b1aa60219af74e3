"""solver.accuracy: the mapping from a position error (m) to BDF order and tolerances, and how a
scene's own solver keys override it (ancf_core/accuracy.py, docs/scenes.md)."""

from __future__ import annotations

import tomllib
from dataclasses import replace

import pytest

from ancf_core.accuracy import (CHOSEN_KEYS, DEFAULT_ACCURACY, LOW_ORDER_ABOVE, check_settings,
                                settings_for)
from ancf_core.scene import SceneError, default_scene, dump_scene, load_scene, parse_scene
from ancf_core.solver_options import SolverOptions

ACCURACIES = [10.0 ** -k for k in range(1, 10)]


@pytest.mark.parametrize("length", [0.3, 1.2, 10.0])
def test_tolerances_shrink_with_the_accuracy_asked_for(length):
    settings = [settings_for(a, length, 12) for a in ACCURACIES]
    rtols = [s["rtol"] for s in settings]
    assert rtols == sorted(rtols, reverse=True)
    # strictly smaller within one BDF order (order 2 is held 10x tighter, so its last rtol can
    # equal BDF-5's first)
    for order in (2, 5):
        same = [s["rtol"] for s in settings if s["max_order"] == order]
        assert len(set(same)) == len(same)
    for a, s in zip(ACCURACIES, settings):
        # a relative tolerance moves a node by about rtol L: never more than the accuracy
        assert s["rtol"] * length <= a
        assert s["atol"] <= a and s["atol_v"] >= s["atol"]


def test_order_two_for_loose_accuracies_and_five_for_tight_ones():
    length, elements = 1.0, 10
    assert settings_for(10 * LOW_ORDER_ABOVE / elements, length, elements)["max_order"] == 2
    assert settings_for(LOW_ORDER_ABOVE / elements / 10, length, elements)["max_order"] == 5


def test_a_finer_mesh_switches_to_order_two_at_tighter_accuracies():
    """BDF-5's step is held by the fast modes of a fine mesh: order 2 takes over earlier."""
    assert settings_for(1e-4, 1.2, 12)["max_order"] == 5
    assert settings_for(1e-4, 1.2, 192)["max_order"] == 2


def test_tolerances_scale_with_the_beam_length():
    """The same relative accuracy on a beam 10x longer gives the same relative tolerance."""
    same = settings_for(1e-4, 10.0, 12)["rtol"]
    assert settings_for(1e-5, 1.0, 12)["rtol"] == pytest.approx(same)


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf")])
def test_a_non_positive_accuracy_is_refused(bad):
    with pytest.raises(ValueError, match="accuracy"):
        settings_for(bad, 1.0, 12)


def test_scene_refuses_a_bad_accuracy_naming_the_key():
    with pytest.raises(SceneError, match=r"solver\.accuracy"):
        load_scene(None, overrides=["solver.accuracy=-1e-3"])


def test_keys_the_scene_leaves_out_come_from_the_accuracy():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3"])
    expected = settings_for(1e-3, scene.beam.length, scene.beam.elements)
    assert {k: getattr(scene.solver, k) for k in CHOSEN_KEYS} == expected
    assert dict(scene.solver.chosen) == expected


def test_an_explicit_key_overrides_the_accuracy_and_the_others_are_still_chosen():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.rtol=1e-9"])
    expected = settings_for(1e-3, scene.beam.length, scene.beam.elements)
    assert scene.solver.rtol == 1e-9
    assert scene.solver.max_order == expected["max_order"] and scene.solver.atol == expected["atol"]
    assert "rtol" not in dict(scene.solver.chosen)


def test_a_scene_that_sets_atol_holds_the_velocities_to_it():
    """atol_v = 0 (velocities at atol) when the scene sets atol but not atol_v, as before the
    accuracy existed: a looser velocity tolerance than the one asked for would surprise."""
    scene = load_scene(None, overrides=["solver.atol=1e-9"])
    assert scene.solver.atol == 1e-9 and scene.solver.atol_v == 0.0


def test_changing_the_accuracy_of_a_scene_chooses_again_only_what_was_chosen():
    scene = default_scene()
    loose = replace(scene, solver=replace(scene.solver, accuracy=1e-2))
    assert loose.solver.rtol == settings_for(1e-2, scene.beam.length, scene.beam.elements)["rtol"]
    mine = replace(loose, solver=replace(loose.solver, rtol=1e-9))
    again = replace(mine, solver=replace(mine.solver, accuracy=1e-6))
    assert again.solver.rtol == 1e-9  # the user's, kept
    assert again.solver.atol == settings_for(1e-6, scene.beam.length, scene.beam.elements)["atol"]


def test_the_written_scene_keeps_the_chosen_keys_chosen():
    """scene.toml of a run holds the accuracy, not the tolerances chosen from it: read back and
    given another accuracy, it chooses again."""
    scene = load_scene(None, overrides=["solver.accuracy=1e-4", "solver.max_order=3"])
    text = dump_scene(scene)
    solver = tomllib.loads(text)["solver"]
    assert solver["accuracy"] == 1e-4 and solver["max_order"] == 3 and "rtol" not in solver
    assert parse_scene(tomllib.loads(text), scene.name) == scene


def test_the_check_run_is_the_mapping_at_a_hundredth_of_the_accuracy():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3"])
    options = SolverOptions.of(scene.solver)
    tight = check_settings(scene.solver, options, scene.beam.length, scene.beam.elements,
                           100.0)
    expected = settings_for(1e-5, scene.beam.length, scene.beam.elements)
    assert {k: getattr(tight, k) for k in CHOSEN_KEYS} == expected


def test_the_check_keeps_an_order_the_scene_fixed():
    scene = load_scene(None, overrides=["solver.accuracy=1e-3", "solver.max_order=2"])
    tight = check_settings(scene.solver, SolverOptions.of(scene.solver), scene.beam.length,
                           scene.beam.elements, 100.0)
    expected = settings_for(1e-5, scene.beam.length, scene.beam.elements, order=2)
    assert tight.max_order == 2 and tight.rtol == expected["rtol"]


def test_the_check_divides_the_tolerances_the_scene_set():
    scene = load_scene(None, overrides=["solver.rtol=1e-4", "solver.atol=1e-6"])
    options = SolverOptions.of(scene.solver)
    tight = check_settings(scene.solver, options, scene.beam.length, scene.beam.elements,
                           100.0)
    assert tight.rtol == pytest.approx(1e-6) and tight.atol == pytest.approx(1e-8)


def test_default_accuracy_is_documented():
    from pathlib import Path
    text = (Path(__file__).parents[2] / "docs" / "scenes.md").read_text(encoding="utf-8")
    assert f"| `accuracy` | float | m | `{DEFAULT_ACCURACY:.0e}`".replace("e-0", "e-") in text
