"""Scene validation: bad input is refused before any model is built, each message naming the
offending key and value (the crank and slider joints', scene files' and the errors' pickling:
test_scene_joint_file_errors.py)."""

from __future__ import annotations

import math

import pytest

from ancf_core.scene import SceneError, load_scene_mapping, parse_scene

from .scene_problems import assert_reported, deleter, problems_of, setter, solver_setter

# --- bad input: each message names the key and the value -----------------------------------------

BAD = {
    # unknown keys and tables, with the close match
    "misspelt key": (setter("beam", "lenght", 1.2),
                     ["unknown key 'beam.lenght' = 1.2; did you mean 'beam.length'?"]),
    "key in the wrong table": (setter("beam", "E", 1.0), ["'beam.E' = 1.0", "'material.E'"]),
    "misspelt table": (lambda m: m.update(beem={"length": 1.0}),
                       ["unknown table [beem]; did you mean [beam]?"]),
    "key outside any table": (lambda m: m.update(elements=6),
                              ["'elements' = 6", "did you mean 'beam.elements'?"]),
    "misspelt joint key": (lambda m: m["joints"][0].update(att="tip"),
                           ["'joints[0].att' = 'tip'", "did you mean 'joints[0].at'?"]),
    # missing keys
    "missing length": (deleter("beam", "length"), ["missing required key 'beam.length'"]),
    "missing elements": (deleter("beam", "elements"), ["missing required key 'beam.elements'"]),
    "missing E": (deleter("material", "E"), ["missing required key 'material.E'"]),
    "missing nu": (deleter("material", "nu"), ["missing required key 'material.nu'"]),
    "missing rho": (deleter("material", "rho"), ["missing required key 'material.rho'"]),
    "missing section": (deleter("beam", "width", "height"), ["'beam.width'", "'beam.height'",
                                                             "'beam.area'"]),
    "missing height": (deleter("beam", "height"), ["missing required key 'beam.height'",
                                                   "'beam.width' = 0.02"]),
    "missing second_moment": (lambda m: m["beam"].update(area=0.0016) or deleter(
        "beam", "width", "height")(m), ["missing required key 'beam.second_moment'"]),
    "mixed section": (setter("beam", "area", 0.0016), ["not both", "'beam.area' = 0.0016",
                                                       "'beam.width' = 0.02"]),
    "missing joint kind": (lambda m: m["joints"][0].pop("kind"),
                           ["missing required key 'joints[0].kind'"]),
    "missing load value": (lambda m: m.update(loads=[{"kind": "force", "at": "tip"}]),
                           ["missing required key 'loads[0].value'"]),
    # wrong types
    "length is a string": (setter("beam", "length", "long"),
                           ["beam.length = 'long'", "expected a number", "a string"]),
    "elements is a float": (setter("beam", "elements", 6.0),
                            ["beam.elements = 6.0", "expected an integer", "write 6"]),
    "elements is a bool": (setter("beam", "elements", True),
                           ["beam.elements = true", "expected an integer", "a boolean"]),
    "E is a bool": (setter("material", "E", True), ["material.E = true", "expected a number"]),
    "law is a number": (setter("material", "law", 1), ["material.law = 1", "expected a string"]),
    "origin of one number": (setter("beam", "origin", [0.0]),
                             ["beam.origin = [0.0]", "two numbers"]),
    "compiled is yes": (setter("solver", "compiled", "yes"),
                        ["solver.compiled = 'yes'", "'auto', true or false"]),
    "max_steps is a float": (setter("solver", "max_steps", 1.5),
                             ["solver.max_steps = 1.5", "expected an integer"]),
    "length is infinite": (setter("beam", "length", math.inf), ["beam.length = inf", "finite"]),
    "node is a float": (lambda m: m["joints"][0].update(at=2.5),
                        ["joints[0].at = 2.5", "node index"]),
    "table is a number": (lambda m: m.update(gravity=9.81),
                          ["gravity = 9.81", "expected a table"]),
    "joints as one table": (lambda m: m.update(joints={"kind": "pin", "at": "root"}),
                            ["joints = {kind = 'pin', at = 'root'}", "array of tables"]),
    # values out of range
    "E zero": (setter("material", "E", 0.0), ["material.E = 0.0: must lie in (0, 1e+15] Pa"]),
    "E negative": (setter("material", "E", -7e5), ["material.E = -700000.0: must lie in (0"]),
    "E overflowing": (setter("material", "E", 1e300), ["material.E = 1e+300: must lie in (0"]),
    "nu next to 0.5": (setter("material", "nu", 0.5 - 1e-16),
                       ["material.nu = 0.4999999999999999: must lie in"]),
    "rho zero": (setter("material", "rho", 0), ["material.rho = 0: must lie in (0, 1e+06]"]),
    "nu one half": (setter("material", "nu", 0.5), ["material.nu = 0.5", "(-1, 0.5)"]),
    "nu minus one": (setter("material", "nu", -1.0), ["material.nu = -1.0", "(-1, 0.5)"]),
    "elements zero": (setter("beam", "elements", 0), ["beam.elements = 0: must be >= 1"]),
    "length zero": (setter("beam", "length", 0.0), ["beam.length = 0.0: must be > 0"]),
    "width negative": (setter("beam", "width", -0.02), ["beam.width = -0.02: must be > 0"]),
    "height zero": (setter("beam", "height", 0), ["beam.height = 0: must be > 0"]),
    "area zero": (lambda m: deleter("beam", "width", "height")(m) or m["beam"].update(
        area=0.0, second_moment=1e-7), ["beam.area = 0.0: must be > 0"]),
    "second moment negative": (lambda m: deleter("beam", "width", "height")(m) or m["beam"].update(
        area=0.0016, second_moment=-1e-7), ["beam.second_moment = -1e-07: must be > 0"]),
    "damping negative": (setter("material", "damping", -1e-3),
                         ["material.damping = -0.001: must be >= 0"]),
    "t_end zero": (setter("solver", "t_end", 0.0), ["solver.t_end = 0.0: must be > 0"]),
    "dt_out negative": (setter("solver", "dt_out", -0.01), ["solver.dt_out = -0.01: must be > 0"]),
    "dt_out beyond t_end": (setter("solver", "dt_out", 2.0),
                            ["solver.dt_out = 2.0", "solver.t_end = 1.0"]),
    "rtol zero": (setter("solver", "rtol", 0.0), ["solver.rtol = 0.0: must be > 0"]),
    "atol negative": (setter("solver", "atol", -1e-8), ["solver.atol = -1e-08: must be > 0"]),
    "baumgarte negative": (setter("solver", "baumgarte", -1.0),
                           ["solver.baumgarte = -1.0: must be >= 0"]),
    "max_order six": (setter("solver", "max_order", 6), ["solver.max_order = 6", "1..5"]),
    "max_steps zero": (setter("solver", "max_steps", 0), ["solver.max_steps = 0: must be >= 1"]),
    "rho_inf above one": (setter("solver", "rho_inf", 1.5),
                          ["solver.rho_inf = 1.5: must lie in [0, 1]"]),
    "rho_inf negative": (setter("solver", "rho_inf", -0.1),
                         ["solver.rho_inf = -0.1: must lie in [0, 1]"]),
    "rho_inf is a string": (setter("solver", "rho_inf", "0.6"),
                            ["solver.rho_inf = '0.6'", "expected a number"]),
    "rho_inf not a number": (setter("solver", "rho_inf", math.nan),
                             ["solver.rho_inf = nan", "finite"]),
    "step zero": (setter("solver", "step", 0.0), ["solver.step = 0.0: must be > 0"]),
    "step negative": (setter("solver", "step", -1e-3), ["solver.step = -0.001: must be > 0"]),
    "step is a bool": (setter("solver", "step", True), ["solver.step = true",
                                                        "expected a number"]),
    "integrator is a number": (setter("solver", "integrator", 2),
                               ["solver.integrator = 2", "expected a string"]),
    "empty name": (setter("scene", "name", " "), ["scene.name = ' '", "empty"]),
    # unknown choices, with the valid ones and the close match
    "element": (setter("beam", "element", "cabel"),
                ["beam.element = 'cabel'", "'shear', 'cable'", "did you mean 'cable'?"]),
    "law": (setter("material", "law", "svq"),
            ["material.law = 'svq'", "'svk', 'paper'", "did you mean 'svk'?"]),
    "method": (setter("solver", "method", "index-1"),
               ["solver.method = 'index-1'", "'ggl'", "did you mean 'index1'?"]),
    "integrator": (setter("solver", "integrator", "generalised_alpha"),
                   ["solver.integrator = 'generalised_alpha'", "'ida', 'bathe'",
                    "did you mean 'generalized_alpha'?"]),
    "integrator as before": (setter("solver", "integrator", "IDA"),
                             ["solver.integrator = 'IDA'", "did you mean 'ida'?"]),
    "joint kind": (lambda m: m["joints"][0].update(kind="pinn"),
                   ["joints[0].kind = 'pinn'", "'pin', 'clamp'", "did you mean 'pin'?"]),
    "load kind": (lambda m: m.update(loads=[{"kind": "forse", "at": "tip", "value": [0, 1]}]),
                  ["loads[0].kind = 'forse'", "'force', 'moment'", "did you mean 'force'?"]),
    # nodes that do not exist
    "joint node": (lambda m: m["joints"].append({"kind": "pin", "at": 13}),
                   ["joints[1].at = 13: node does not exist (the mesh has nodes 0..12, "
                    "'root', 'tip')"]),
    "negative node": (lambda m: m["joints"][0].update(at=-1),
                      ["joints[0].at = -1: node does not exist"]),
    "node name": (lambda m: m["joints"][0].update(at="tipp"),
                  ["joints[0].at = 'tipp'", "did you mean 'tip'?"]),
    "load node": (lambda m: m.update(loads=[{"kind": "moment", "at": 20, "value": 1.0}]),
                  ["loads[0].at = 20: node does not exist"]),
    "ry point off the beam": (setter("outputs", "ry_norm_at", [0.4, 1.3]),
                              ["outputs.ry_norm_at[1] = 1.3", "must lie on the beam", "1.2"]),
    "ry point twice": (setter("outputs", "ry_norm_at", [0.4, 0.4]),
                       ["outputs.ry_norm_at[1] = 0.4", "ry_norm_400mm is already listed"]),
    "ry point not a number": (setter("outputs", "ry_norm_at", [0.4, "tip"]),
                              ["outputs.ry_norm_at", "expected a number"]),
    "ry by node, as before": (setter("outputs", "ry_norm_nodes", [5, 9]),
                              ["'outputs.ry_norm_nodes' = [5, 9] is replaced by "
                               "'outputs.ry_norm_at'"]),
    # combinations
    "ry with cable": (setter("beam", "element", "cable"),
                      ["outputs.ry_norm_at = [0.4, 0.8]", "cable", "shear"]),
    "two joints at one node": (lambda m: m["joints"].append({"kind": "clamp", "at": 0}),
                               ["joints[1].at = 0", "node 0 already has a joint", "joints[0]"]),
    "force of one number": (lambda m: m.update(loads=[{"kind": "force", "at": 3, "value": 5.0}]),
                            ["loads[0].value = 5.0", "[Fx, Fy]"]),
    "moment of two numbers": (lambda m: m.update(loads=[{"kind": "moment", "at": 3,
                                                          "value": [1, 2]}]),
                              ["loads[0].value = [1.0, 2.0]", "one number"]),
    # the integrator's own keys with another integrator: both keys named
    "rho_inf with the default integrator": (
        setter("solver", "rho_inf", 0.8),
        ["solver.rho_inf = 0.8", "solver.integrator = 'generalized_alpha'",
         "solver.integrator left out is 'ida'"]),
    "rho_inf with bathe": (
        solver_setter(integrator="bathe", rho_inf=0.8),
        ["solver.rho_inf = 0.8", "not solver.integrator = 'bathe'"]),
    "rho_inf with ida": (
        solver_setter(integrator="ida", rho_inf=0.6),
        ["solver.rho_inf = 0.6", "not solver.integrator = 'ida'"]),
    "step with the default integrator": (
        setter("solver", "step", 1e-3),
        ["solver.step = 0.001", "'bathe' or 'generalized_alpha'",
         "solver.integrator left out is 'ida'"]),
    "step with ida": (solver_setter(integrator="ida", step=1e-3),
                      ["solver.step = 0.001", "not solver.integrator = 'ida'"]),
    "max_order with a one-step integrator": (
        solver_setter(integrator="generalized_alpha", max_order=2),
        ["solver.max_order = 2", "solver.integrator = 'ida'",
         "not solver.integrator = 'generalized_alpha'"]),
    "step too small for max_steps": (
        solver_setter(integrator="bathe", step=1e-300),
        ["solver.step = 1e-300", "solver.dt_out = 0.01", "solver.max_steps = 100000"]),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_input_is_reported_by_key_and_value(name):
    edit, parts = BAD[name]
    assert_reported(problems_of(edit), *parts)


def test_one_error_lists_every_problem():
    def edit(m):
        m["beam"].update(lenght=1.0, elements=0)
        m["material"].update(E=-1.0, law="svq")
        m["solver"]["rtol"] = 0
        m["joints"].append({"kind": "hinge", "at": "root"})
    problems = problems_of(edit)
    for part in ("beam.lenght", "beam.elements = 0", "material.E = -1.0", "material.law",
                 "solver.rtol", "joints[1].kind = 'hinge'"):
        assert_reported(problems, part)
    assert len(problems) >= 6
    with pytest.raises(SceneError) as info:
        parse_scene({"beam": {"length": -1}, "material": {}})
    lines = str(info.value).splitlines()
    assert lines == [f"  - {p}" for p in info.value.problems] and len(lines) >= 6


def test_a_misspelt_integrator_is_reported_once_and_blames_no_key_it_has():
    """rho_inf with a misspelt 'generalized_alpha': the misspelling and rho_inf are reported,
    rho_inf's message says what it needs without calling the integrator unset."""
    problems = problems_of(solver_setter(integrator="generalised_alpha", rho_inf=0.8))
    assert_reported(problems, "did you mean 'generalized_alpha'?")
    assert_reported(problems, "solver.rho_inf = 0.8", "solver.integrator = 'generalized_alpha'")
    assert len(problems) == 2, problems


@pytest.mark.parametrize("values", [
    {"integrator": "ida"}, {"integrator": "ida", "max_order": 2},
    {"integrator": "bathe"}, {"integrator": "bathe", "step": 2.5e-3},
    {"integrator": "generalized_alpha"},
    {"integrator": "generalized_alpha", "rho_inf": 0.0, "step": 2.5e-4},
    {"integrator": "generalized_alpha", "rho_inf": 1, "step": 1e-7},  # 1e5 steps per 0.01 s
])
def test_the_integrators_and_their_keys_load(values):
    scene = parse_scene({**load_scene_mapping(None), "solver": values})
    assert {k: getattr(scene.solver, k) for k in values} == values


def test_free_beam_without_joints_is_allowed():
    mapping = load_scene_mapping(None)
    del mapping["joints"]
    assert parse_scene(mapping).joints == ()
