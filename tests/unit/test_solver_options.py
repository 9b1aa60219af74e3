"""SolverOptions, the boundary between scene and engine: the integrator's fields (integrator,
rho_inf, step) filled from a scene's [solver] table, refused when inconsistent, written to
run.json, and kept out of the compiled library's key."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.scene import default_scene, load_scene
from ancf_core.scene.schema import INTEGRATOR_DEFAULT, INTEGRATOR_KEYS, RHO_INF_DEFAULT, SCHEMA
from casadi_models.vocabulary import INTEGRATORS

ONE_STEP = ["solver.integrator=generalized_alpha", "solver.rho_inf=0.8", "solver.step=1e-3"]


def test_a_scene_that_leaves_the_integrator_out_runs_ida_with_the_defaults():
    options = SolverOptions.of(default_scene())
    assert (options.integrator, options.rho_inf, options.step) == ("ida", 0.6, None)
    assert (INTEGRATOR_DEFAULT, RHO_INF_DEFAULT) == ("ida", 0.6)  # as docs/scenes.md says


def test_the_scene_s_integrator_keys_reach_the_options():
    options = SolverOptions.of(load_scene(None, overrides=ONE_STEP))
    assert (options.integrator, options.rho_inf, options.step) == ("generalized_alpha", 0.8,
                                                                    1e-3)
    bathe = SolverOptions.of(load_scene(None, overrides=["solver.integrator=bathe"]))
    assert (bathe.integrator, bathe.rho_inf, bathe.step) == ("bathe", 0.6, None)


def test_changes_apply_to_the_integrator_keys_too():
    options = SolverOptions.of(default_scene(), integrator="bathe", step=2.5e-3)
    assert (options.integrator, options.step) == ("bathe", 2.5e-3)
    assert options.but(step=None).step == 2.5e-3  # None changes nothing


def test_every_scene_key_of_the_options_is_a_field():
    """SolverOptions.of reads its fields from [solver] by name: each field is a key there."""
    assert {f.name for f in dataclasses.fields(SolverOptions)} <= set(SCHEMA["solver"])


@pytest.mark.parametrize("changes, words", [
    ({"integrator": "newmark"}, "integrator='newmark'"),
    ({"rho_inf": 1.5}, "rho_inf=1.5"),
    ({"rho_inf": -0.1}, "rho_inf=-0.1"),
    ({"rho_inf": math.nan}, "rho_inf=nan"),
    ({"integrator": "bathe", "step": 0.0}, "step=0.0"),
    ({"integrator": "bathe", "step": math.inf}, "step=inf"),
    ({"step": 1e-3}, "step=0.001 with integrator='ida'"),
])
def test_inconsistent_options_are_refused_naming_the_field(changes, words):
    with pytest.raises(ValueError, match=words.replace("(", r"\(")):
        SolverOptions.of(default_scene(), **changes)


def test_the_vocabulary_and_the_integrator_keys_agree():
    """Each integrator-only key names integrators that exist; a fixed step belongs to exactly
    the one-step integrators, the BDF order to IDA alone."""
    assert set(INTEGRATOR_KEYS) <= set(SCHEMA["solver"])
    assert all(set(owners) <= set(INTEGRATORS) for owners in INTEGRATOR_KEYS.values())
    assert set(INTEGRATOR_KEYS["step"]) == set(INTEGRATORS) - {"ida"}
    assert INTEGRATOR_KEYS["max_order"] == ("ida",) and INTEGRATOR_DEFAULT in INTEGRATORS


def test_run_json_gets_the_integrator_keys():
    """run.json's options are dataclasses.asdict(options) (ancf_core/run/simulation.py)."""
    written = json.loads(json.dumps(dataclasses.asdict(SolverOptions.of(
        load_scene(None, overrides=ONE_STEP)))))
    assert (written["integrator"], written["rho_inf"], written["step"]) == (
        "generalized_alpha", 0.8, 1e-3)
    assert json.loads(json.dumps(dataclasses.asdict(SolverOptions.of(default_scene()))))[
        "step"] is None


def test_the_integrator_keys_do_not_enter_the_library_key():
    """The compiled residual and Newton matrix do not depend on the integrator that calls
    them: a sweep over integrators or steps compiles nothing new."""
    from ancf_core.engine.stepper import engine_key
    from ancf_core.model.parameters import structure_key

    scene = default_scene()
    structure = structure_key(scene, ())
    ida = SolverOptions.of(scene)
    assert structure_key(load_scene(None, overrides=ONE_STEP), ()) == structure
    for other in (ida.but(rho_inf=0.2), ida.but(integrator="bathe", step=1e-3),
                  SolverOptions.of(load_scene(None, overrides=ONE_STEP))):
        assert engine_key(structure, other) == engine_key(structure, ida), other
    # and the key does see what the code depends on: it is not constant
    assert engine_key(structure, ida.but(method="ggl")) != engine_key(structure, ida)
