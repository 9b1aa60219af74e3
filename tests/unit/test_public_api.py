"""The public API (docs/architecture.md, "Public API"): each name importable at its documented
path and the very object of the room that holds its code, so a move inside a room cannot drop
or shadow a path users' scripts import."""

import importlib
import inspect
import re
from pathlib import Path

import pytest

import ancf_core

REPO = Path(__file__).resolve().parents[2]
DOC = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
SECTION = DOC.split("\n## Public API\n", 1)[1].split("\n## ", 1)[0]

ROOMS = {  # documented path -> the module of the room that defines it
    "ancf_core.scene.load_scene": "ancf_core.scene.load",
    "ancf_core.ocp.ocp_model": "ancf_core.control.ocp",
    "ancf_core.rest_to_rest.rest_to_rest": "ancf_core.control.rest_to_rest",
    "ancf_core.ocp.slew_problem": "ancf_core.control.slew_problem",
}
SIGNATURES = {  # the functions defined at their public path: their documented parameters
    "ancf_core.simulation.simulate": "(scene, options=None, *, progress=None, model=None, "
                                     "on_output=None, stop=None, sensitivities=())",
    "ancf_core.scene.load_scene": "(path=None, *, overrides=())",
    "fmu.build.build_fmu": "(scene_path=None, out='ancf_beam.fmu', overrides=())",
}
LAZY = {  # from ancf_core import <name>: the documented object it is
    "load_scene": "ancf_core.scene.load_scene",
    "simulate": "ancf_core.simulation.simulate",
    "ocp_model": "ancf_core.ocp.ocp_model",
    "solve_static": "ancf_core.run.statics.solve_static",
}


def public(path: str):
    """The object at a dotted path, imported as a user's script would (``from module import
    name``)."""
    module, name = path.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def test_the_documented_list_is_the_tested_one():
    documented = set(re.findall(r"^- `([\w.]+)\(", SECTION, flags=re.M))
    assert documented == set(ROOMS) | set(SIGNATURES)
    lazy = re.search(r"`from ancf_core import ([\w, ]+)`", SECTION).group(1).split(", ")
    assert set(lazy) == set(LAZY) == set(ancf_core._PUBLIC)


@pytest.mark.parametrize("path", ROOMS)
def test_public_name_is_the_rooms_object(path):
    name = path.rsplit(".", 1)[1]
    assert public(path) is getattr(importlib.import_module(ROOMS[path]), name)


@pytest.mark.parametrize("path", SIGNATURES)
def test_public_function_takes_its_documented_parameters(path):
    function = public(path)
    assert callable(function)
    # the annotations are the code's business; names, kinds and defaults are the promise
    plain = inspect.signature(function).replace(return_annotation=inspect.Signature.empty)
    plain = plain.replace(parameters=[p.replace(annotation=inspect.Parameter.empty)
                                      for p in plain.parameters.values()])
    assert str(plain) == SIGNATURES[path]


@pytest.mark.parametrize("name", LAZY)
def test_lazy_top_level_name_is_the_documented_object(name):
    # as in a program that has imported every public path already, whatever the tests' order
    for path in [*ROOMS, *SIGNATURES, *LAZY.values()]:
        public(path)
    assert getattr(ancf_core, name) is public(LAZY[name])
