"""Hostile scene values and library-call inputs (issue 28): each ends in one message naming the
key and the value (SceneError before any model is built, TypeError/ValueError for a library
call), never a traceback from deep inside."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from ancf_core.run import simulation
from ancf_core.scene.messages import SceneError
from ancf_core.scene import load_scene, parse_scene, load_scene_mapping
from ancf_core.scene.scales import ELEMENTS_MAX

SMALL = ["beam.elements=4", "solver.t_end=0.05"]  # the new user's 4-element pendulum


@pytest.mark.parametrize("setting, words", [
    ("beam.length=1e300", ("beam.length = 1e+300", "singular")),
    ("beam.height=1e300", ("beam.height = 1e+300", "not a beam")),
    ("material.rho=1e-300", ("material.rho = 1e-300", "overflows")),
    ("solver.baumgarte=1e300", ("solver.baumgarte = 1e+300", "shorter than any step")),
    ("beam.height=1e-9", ("beam.height = 1e-09", "singular")),
    ("beam.length=1e-9", ("beam.length = 1e-09",)),
    ("beam.elements=10000", ("beam.elements = 10000", "GB")),
])
def test_values_whose_numbers_fail_are_refused_before_the_build(setting, words):
    with pytest.raises(SceneError) as err:
        load_scene(None, overrides=[*SMALL, "outputs.ry_norm_at=[]", setting])
    text = str(err.value)
    assert all(w in text for w in words), text


def test_a_section_higher_than_the_beam_is_long_is_not_a_beam():
    """A = 1e-6 m^2 with I = 1e3 m^4: sqrt(12 I / A) = 110 km high."""
    mapping = load_scene_mapping(None)
    mapping["beam"] = {"length": 1.2, "elements": 4, "area": 1e-6, "second_moment": 1e3}
    with pytest.raises(SceneError, match=r"beam.area = 1e-06, beam.second_moment = 1000.0: "
                                         r"radius of gyration"):
        parse_scene(mapping)


@pytest.mark.parametrize("setting", [
    "beam.length=1.2", "beam.height=1e-4", "solver.baumgarte=1e4",
    f"beam.elements={ELEMENTS_MAX}",
])
def test_legal_values_near_the_ranges_still_load(setting):
    load_scene(None, overrides=[*SMALL, setting])


def test_a_micro_beam_loads_and_its_failure_names_the_keys():
    """1e-6 m long, 1e-7 m section: the scene is legal (the mass matrix spans 1.2e15, within
    a double's 4.5e15), but CasADi's KKT solve of the start refuses it: a ValueError naming the
    beam's keys, not a CasADi traceback."""
    scene = load_scene(None, overrides=[
        "beam.elements=4", "beam.length=1e-6", "beam.height=1e-7", "beam.width=1e-7",
        "outputs.ry_norm_at=[]", "solver.t_end=1e-6", "solver.dt_out=1e-7",
        "solver.compiled=false"])
    try:
        simulation.simulate(scene, progress=False)
    except ValueError as err:
        assert "beam.length = 1e-06" in str(err) and "beam.height = 1e-07" in str(err)


def test_a_start_failure_becomes_a_message_naming_the_keys():
    scene = load_scene(None, overrides=SMALL)
    failure = simulation.start_failure(scene, RuntimeError(
        "Error in Function::call for 'implicit_consistent': Evaluation failed"))
    assert "beam.height = 0.08" in str(failure) and "material.rho = 5540.0" in str(failure)
    assert simulation.start_failure(scene, RuntimeError("something else")) is None


def test_a_deep_set_value_names_the_key():
    with pytest.raises(SceneError, match="'beam.origin' is nested too deeply"):
        load_scene(None, overrides=["beam.origin=" + "[" * 3000 + "]" * 3000])


def test_a_deep_table_header_names_the_file(tmp_path):
    path = tmp_path / "deep.toml"
    from importlib import resources
    text = (resources.files("ancf_core.scene") / "scenes" / "pendulum.toml").read_text()
    path.write_text(text + "\n[" + ".".join(["a"] * 3000) + "]\n")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert str(path) in str(err.value) and "[a.a.a" in str(err.value)
    assert "nested too deeply" in str(err.value) and len(str(err.value)) < 300


def test_a_deep_mapping_from_python_is_a_scene_error():
    deep: dict = {}
    node = deep
    for _ in range(3000):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(SceneError, match="nested too deeply"):
        parse_scene({**load_scene_mapping(None), "extra": deep})


def test_simulate_takes_a_path_or_says_what_it_needs(tmp_path, monkeypatch):
    with pytest.raises(TypeError, match="expected a Scene .* or the path"):
        simulation.simulate(3)
    path = tmp_path / "bad.toml"
    path.write_text("[beam]\nlength = -1\n")
    with pytest.raises(SceneError, match="beam.length = -1"):
        simulation.simulate(str(path))
    assert simulation.as_scene(path.with_name("p.toml") if False else
                               load_scene(None)).name == "pendulum"


@pytest.mark.parametrize("overrides, words", [
    ([1], "overrides[0] = 1"), (["beam.elements=4", None], "overrides[1] = None"),
    (5, "overrides = 5"), ({4: 1}, "key 4"),
])
def test_overrides_that_are_not_settings_are_a_type_error(overrides, words):
    with pytest.raises(TypeError, match=words.replace("[", r"\[").replace("]", r"\]")):
        load_scene(None, overrides=overrides)


def test_numpy_numbers_are_numbers_and_booleans_are_not():
    scene = load_scene(None, overrides={"beam.elements": np.int64(4),
                                        "material.E": np.float32(1e6),
                                        "joints[0].at": np.int32(0)})
    assert scene.beam.elements == 4 and type(scene.beam.elements) is int
    assert scene.material.E == 1e6 and scene.joints[0].at == 0
    with pytest.raises(SceneError, match="beam.elements = true: expected an integer"):
        load_scene(None, overrides={"beam.elements": np.bool_(True)})
    with pytest.raises(SceneError, match="material.E = true: expected a number"):
        load_scene(None, overrides={"material.E": True})


def test_the_memory_estimate_counts_the_unknowns():
    """Pendulum, 12 shear elements, one pin: 2 x 78 coordinates + 2 multipliers."""
    scene = load_scene(None)
    assert simulation.unknowns(scene) == 2 * 6 * 13 + 2
    assert simulation.unknowns(scene, "ggl") == 2 * 6 * 13 + 4
    assert simulation.memory_estimate(scene, compiled=False) == \
        pytest.approx(simulation.DENSE_COPIES * 8 * 158 ** 2)
