"""Scene validation beyond the key table: crank and slider joints by key and value, scenes
constructed in code, scene files (empty, byte-order mark, deep nesting), and the limits on what
a run may allocate."""

from __future__ import annotations

import dataclasses
import pickle
import tomllib
from pathlib import Path

import pytest

from ancf_core.scene import (
    BeamSpec, JointSpec, Scene, SceneError, default_scene, dump_scene, load_scene, parse_scene,
)

from .scene_problems import assert_reported, problems_of

ROOT = Path(__file__).resolve().parents[2]

# A float computed twice the same way is bit-identical; 1e-12 leaves room for one rounding order.
EXACT = 1e-12


# --- crank and slider joints ---------------------------------------------------------------------

SLIDER_CRANK = ROOT / "examples" / "scenes" / "slider_crank.toml"


def crank_problems(edit) -> list[str]:
    """The problems of the slider-crank scene mapping after ``edit(mapping)``."""
    return problems_of(edit, SLIDER_CRANK)


def joint_setter(i: int, **values):
    return lambda m: m["joints"][i].update(values)


CRANK_BAD = {
    "negative crank length": (joint_setter(0, length=-0.15),
                              ["joints[0].length = -0.15: must be > 0"]),
    "crank tip off the node": (joint_setter(0, length=0.2),
                               ["joints[0].length = 0.2", "0.15 m from joints[0].center = "
                                "[0.0, 0.0]", "the crank tip must start at the node"]),
    "crank centre moved": (joint_setter(0, center=[0.0, 0.1]),
                           ["joints[0].length = 0.15", "0.180277564 m from joints[0].center"]),
    "missing speed": (lambda m: m["joints"][0].pop("speed"),
                      ["missing required key 'joints[0].speed' (rad/s)", "'crank'"]),
    "zero ramp": (joint_setter(0, ramp_time=0), ["joints[0].ramp_time = 0: must be > 0"]),
    "speed is a string": (joint_setter(0, speed="fast"),
                          ["joints[0].speed = 'fast'", "expected a number"]),
    "direction on a crank": (joint_setter(0, direction=[1, 0]),
                             ["joints[0].direction = [1.0, 0.0]: only a slider has 'direction'"]),
    "centre on a pin": (lambda m: m["joints"].__setitem__(0, {"kind": "pin", "at": "root",
                                                              "center": [0, 0]}),
                        ["joints[0].center = [0.0, 0.0]: only a crank has 'center'"]),
    "missing direction": (lambda m: m["joints"][1].pop("direction"),
                          ["missing required key 'joints[1].direction'", "'slider'"]),
    "zero direction": (joint_setter(1, direction=[0, 0]),
                       ["joints[1].direction = [0, 0]: must not be the zero vector"]),
    "slider misspelt": (joint_setter(1, kind="slidder"),
                        ["joints[1].kind = 'slidder'", "'crank', 'slider'",
                         "did you mean 'slider'?"]),
    "pivot inputs on a crank": (lambda m: m.update(fmu={"inputs": ["pivot_ax"]}),
                                ["fmu.inputs = ['pivot_ax']", "a 'crank'", "pin or a clamp"]),
    "midspan is a number": (lambda m: m["outputs"].update(midspan_deflection=1),
                            ["outputs.midspan_deflection = 1", "expected true or false"]),
}


@pytest.mark.parametrize("name", CRANK_BAD)
def test_bad_crank_and_slider_input_is_reported_by_key_and_value(name):
    edit, parts = CRANK_BAD[name]
    assert_reported(crank_problems(edit), *parts)


def test_slider_crank_scene_is_simeons_mechanism_and_round_trips():
    scene = load_scene(SLIDER_CRANK)
    crank, guide = scene.joints
    assert (crank.kind, crank.at, crank.center, crank.length) == ("crank", "root", (0.0, 0.0), 0.15)
    assert (crank.speed, crank.ramp_time) == (150.0, 0.05)
    assert (guide.kind, guide.at, guide.direction) == ("slider", "tip", (1.0, 0.0))
    b, m = scene.beam, scene.material
    # Simeon (1996) / IVP Test Set: L2 = 0.30 m, BB = HH = 8 mm, EE = 2e11 Pa, RHO = 7870
    assert (b.length, b.width, b.height, m.E, m.nu, m.rho) == (0.3, 0.008, 0.008, 2e11, 0.3, 7870.0)
    assert m.rho * b.width * b.height * b.length == pytest.approx(0.151104, rel=EXACT)  # M2
    assert scene.outputs.midspan_deflection and scene.gravity.g == 0.0
    assert parse_scene(tomllib.loads(dump_scene(scene)), name=scene.name) == scene


def test_constructing_a_bad_scene_raises():
    s = default_scene()
    with pytest.raises(SceneError, match=r"beam\.elements = 0"):
        dataclasses.replace(s, beam=dataclasses.replace(s.beam, elements=0))
    with pytest.raises(SceneError, match=r"joints\[0\]\.at = 13"):
        Scene("x", BeamSpec(1.0, 0.1, 0.1, 4), s.material, joints=(JointSpec("pin", 13),))


def test_a_rectangle_that_contradicts_its_area_is_refused():
    beam = load_scene(ROOT / "examples" / "scenes" / "pendulum_printed_inertia.toml").beam
    with pytest.raises(SceneError, match=r"beam\.width = 0\.5.*equivalent rectangle"):
        dataclasses.replace(beam, width=0.5)


def test_scene_error_is_a_value_error_that_pickles():
    err = SceneError(["a", "b"], source="f.toml")
    again = pickle.loads(pickle.dumps(err))
    assert isinstance(again, ValueError)
    assert (again.problems, again.source) == (["a", "b"], "f.toml")
    assert str(again) == "f.toml:\n  - a\n  - b"


def test_file_problems_name_the_file(tmp_path):
    with pytest.raises(SceneError, match="cannot read") as info:
        load_scene(tmp_path / "missing.toml")
    assert info.value.source == str(tmp_path / "missing.toml")
    (tmp_path / "broken.toml").write_text("[beam\nlength = 1")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(tmp_path / "broken.toml")
    (tmp_path / "bad.toml").write_text(dump_scene(default_scene()).replace("E = 700000.0",
                                                                         "E = -1.0"))
    with pytest.raises(SceneError, match="material.E = -1.0") as info:
        load_scene(tmp_path / "bad.toml")
    assert str(info.value).splitlines()[0] == f"{tmp_path / 'bad.toml'}:"




def test_an_empty_file_says_it_is_empty(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("\n  \n")
    with pytest.raises(SceneError, match="the file is empty"):
        load_scene(path)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    scenes = Path(__file__).resolve().parents[2] / "examples" / "scenes"
    path.write_bytes(b"\xef\xbb\xbf" + (scenes / "pendulum_6el.toml").read_bytes())
    assert load_scene(path).beam.elements == 6


def test_deep_nesting_is_one_short_message(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert "nested too deeply" in str(err.value) and len(str(err.value)) < 300


def test_pivot_inputs_without_a_joint_are_a_scene_error():
    with pytest.raises(SceneError, match="has no joint"):
        load_scene(None, overrides=["joints=[]", "fmu.inputs=['pivot_ax']"])


def test_a_run_whose_results_would_not_fit_in_memory_is_refused_with_the_estimate():
    with pytest.raises(SceneError, match=r"about 1\.41e\+04 GB of results") as err:
        load_scene(None, overrides=["solver.t_end=1e8"])
    assert "solver.dt_out" in str(err.value)


def test_a_huge_array_is_a_short_message():
    values = "[" + ", ".join(["true"] * 200_000) + "]"
    with pytest.raises(SceneError) as err:
        load_scene(None, overrides=[f"outputs.ry_norm_at={values}"])
    text = str(err.value)
    assert len(text.splitlines()) <= SceneError.SHOWN + 2 and len(text) < 20_000
