"""The FMU's interface: fmpy finds no problem, and every variable is described and has its unit.

Built from the embedded pendulum (12 shear elements, pinned, ry_norm at nodes 5 and 9) with all
five inputs, so that every kind of variable occurs; and from the clamped cantilever, whose
reactions include the clamp moment. Nothing is simulated here.
"""

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ancf_core.cli import main as ancf_main
from ancf_core.model.outputs import INPUTS, output_table
from fmu.ancf_beam_bundle import scene_parameters
from fmu.ancf_beam_bundle import load_parameters
from fmu_support import CANTILEVER, PENDULUM_6EL, build, scene_of

pytestmark = pytest.mark.fmu

ALL_INPUTS = tuple(d.name for d in INPUTS)
CASES = {
    "pendulum": (None, [f"fmu.inputs={list(ALL_INPUTS)}"]),
    "cantilever": (CANTILEVER, ["fmu.inputs=['tip_force_y']"]),
}
STRUCTURAL = {"elements": "Integer", "element": "String"}


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request, tmp_path_factory):
    scene_path, overrides = CASES[request.param]
    path = build(tmp_path_factory, request.param, scene_path, overrides)
    return path, scene_of(scene_path, overrides)


def test_fmpy_validation_finds_no_problem(built):
    path, _ = built
    assert validate_fmu(str(path)) == []


def test_variables_are_the_output_table_the_inputs_and_the_parameters(built):
    path, scene = built
    md = read_model_description(str(path))
    by_causality = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    assert by_causality["output"] == [d.name for d in output_table(scene) if d.name != "time"]
    assert by_causality.get("input", []) == [n for n in ALL_INPUTS if n in scene.fmu.inputs]
    loads = [p.name for p in load_parameters(scene)]
    assert by_causality["parameter"] == [p.key for p in scene_parameters(scene)] + loads + \
        list(STRUCTURAL)


def test_every_variable_is_described_and_every_real_has_a_declared_unit(built):
    path, scene = built
    md = read_model_description(str(path))
    declared = {u.name for u in md.unitDefinitions}
    expected = {d.name: d.unit for d in (*output_table(scene), *INPUTS)}
    expected.update({p.key: p.unit for p in scene_parameters(scene)})
    expected.update({p.name: p.unit for p in load_parameters(scene)})
    for v in md.modelVariables:
        assert v.description, v.name
        if v.name in STRUCTURAL:
            assert v.type == STRUCTURAL[v.name] and v.unit is None
            continue
        assert v.type == "Real", v.name
        assert v.unit == expected[v.name] and v.unit in declared, v.name


def test_parameters_are_fixed_with_the_scene_as_start_and_outputs_are_initial_unknowns(built):
    path, scene = built
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    for p in scene_parameters(scene):
        v = variables[p.key]
        assert v.variability == "fixed"
        assert float(v.start) == pytest.approx(getattr(getattr(scene, p.table), p.key), rel=1e-15)
    assert int(variables["elements"].start) == scene.beam.elements
    assert variables["element"].start == scene.beam.element
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.initialUnknowns] == outputs
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize


def test_default_experiment_is_the_scenes(built):
    path, scene = built
    ex = read_model_description(str(path)).defaultExperiment
    s = scene.solver
    assert np.allclose([float(ex.startTime), float(ex.stopTime), float(ex.stepSize),
                        float(ex.tolerance)], [0.0, s.t_end, s.dt_out, s.rtol], rtol=1e-15)


def test_cli_builds_a_valid_fmu(tmp_path):
    out = tmp_path / "pendulum_6el.fmu"
    assert ancf_main(["fmu", "build", str(PENDULUM_6EL), "--out", str(out)]) == 0
    assert validate_fmu(str(out)) == []
