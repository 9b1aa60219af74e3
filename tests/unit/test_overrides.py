"""The command line's ``--set KEY=VALUE`` overrides of a scene mapping."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from ancf_core.scene import (
    JointSpec, LoadSpec, SceneError, apply_overrides, load_scene, load_scene_mapping, parse_scene,
)

ROOT = Path(__file__).resolve().parents[2]


def assert_reported(problems: list[str], *parts: str) -> None:
    """One of the problems contains every one of ``parts``."""
    assert any(all(p in problem for p in parts) for problem in problems), \
        f"no problem contains {parts!r}; got:\n" + "\n".join(problems)


def test_overrides_parse_toml_values():
    base = load_scene_mapping(None)
    kept = copy.deepcopy(base)
    m = apply_overrides(base, [
        "beam.elements=6", "material.E = 2.1e11", "beam.element=cable", "scene.name='x y'",
        'scene.description="quoted"', "solver.compiled=false", "beam.origin=[0, 1.5]",
        "outputs.ry_norm_at=[]", "joints[0].at=tip", "joints[1].kind=clamp",
        "joints[1].at=root", "loads[0]={kind = 'moment', at = 3, value = 2}", "gravity.g=-1",
    ])
    assert base == kept  # the input mapping is not changed
    s = parse_scene(m)
    assert (s.beam.elements, s.material.E, s.beam.element) == (6, 2.1e11, "cable")
    assert (s.name, s.description, s.solver.compiled) == ("x y", "quoted", False)
    assert (s.beam.origin, s.outputs.ry_norm_at, s.gravity.g) == ((0.0, 1.5), (), -1.0)
    assert s.joints == (JointSpec("pin", "tip"), JointSpec("clamp", "root"))
    assert s.loads == (LoadSpec("moment", 3, 2.0),)


def test_load_scene_with_overrides():
    s = load_scene(ROOT / "examples" / "scenes" / "pendulum_g50.toml",
                   overrides=["beam.elements=6", "outputs.ry_norm_at=[0.6]"])
    assert (s.gravity.g, s.beam.elements, s.outputs.ry_norm_at) == (50.0, 6, (0.6,))


def test_unknown_override_key_is_reported_with_a_suggestion():
    with pytest.raises(SceneError) as info:
        load_scene(None, overrides=["beam.elemnts=6", "solver.rtoll=1e-9"])
    assert_reported(info.value.problems, "'beam.elemnts' = 6", "did you mean 'beam.elements'?")
    assert_reported(info.value.problems, "'solver.rtoll' = 1e-09", "did you mean 'solver.rtol'?")


def test_malformed_overrides_are_all_reported():
    with pytest.raises(SceneError) as info:
        apply_overrides(load_scene_mapping(None), [
            "beam.elements", "=3", "beam..length=1", "joints[5].at=tip", "beam.length.x=1"])
    problems = info.value.problems
    assert len(problems) == 5
    assert_reported(problems, "'beam.elements'", "KEY=VALUE")
    assert_reported(problems, "'joints[5].at=tip'", "skips entries")
    assert_reported(problems, "'beam.length.x=1'", "'length' holds a float")
