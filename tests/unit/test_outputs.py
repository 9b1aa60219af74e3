"""The output table: one definition of each output's name, unit, description and expression.

Its expressions against their definitions: |r_y| at a material point (the shape functions'
S_y(x, 0) e of the element holding it) and the docs' output table against the table itself.
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ancf_core.model.build import build_model
from ancf_core.model.outputs import markdown_table, output_table, ry_norm_name
from ancf_core.scene import load_scene

DOCS = Path(__file__).resolve().parents[2] / "docs"
ROUND_OFF = 1e-14  # |r_y| is O(1): equal expressions agree to a few ulps


def _stretched(n_elements=4, seed=3):
    """A model whose ry outputs sit on node 1 (0.3 m), inside element 1 and at the tip, and a
    random configuration near the reference."""
    scene = load_scene(None, overrides=[f"beam.elements={n_elements}",
                                        "outputs.ry_norm_at=[0.3, 0.45, 1.2]"])
    model = build_model(scene)
    rng = np.random.default_rng(seed)
    e = model.beam.e0 + 0.05 * rng.standard_normal(model.beam.n)
    return model, e


def test_stretch_at_a_node_is_the_norm_of_its_nodal_gradient():
    model, e = _stretched()
    f = ca.Function("ry", [model.system.e], [model.beam.section_stretch(model.system.e, 0.3),
                                             model.beam.section_stretch(model.system.e, 1.2)])
    at_node_1, at_tip = (float(v) for v in f(e))
    dofs = model.beam.mesh.node_dofs(1)[4:6], model.beam.mesh.node_dofs(4)[4:6]
    assert at_node_1 == pytest.approx(np.linalg.norm(e[dofs[0]]), abs=ROUND_OFF)
    assert at_tip == pytest.approx(np.linalg.norm(e[dofs[1]]), abs=ROUND_OFF)


def test_stretch_inside_an_element_interpolates_its_nodes_gradients():
    """The shear element's r_y is linear in x (S_y has 1 - xi and xi on the r_y coordinates,
    eq. 5): in the middle of element 1 (0.3 .. 0.6 m) it is the mean of nodes 1 and 2's."""
    model, e = _stretched()
    value = float(ca.Function("ry", [model.system.e],
                              [model.beam.section_stretch(model.system.e, 0.45)])(e))
    mesh = model.beam.mesh
    ry = 0.5 * e[mesh.node_dofs(1)[4:6]] + 0.5 * e[mesh.node_dofs(2)[4:6]]
    assert value == pytest.approx(np.linalg.norm(ry), abs=ROUND_OFF)


def test_names_units_and_expressions_come_from_one_table():
    model, _ = _stretched()
    defs = output_table(model.scene)
    assert model.output_names == tuple(d.name for d in defs)
    assert model.output_function.size1_out(0) == len(defs) - 1  # all but time
    assert [ry_norm_name(x) for x in (0.3, 0.45, 1.2)] == \
        ["ry_norm_300mm", "ry_norm_450mm", "ry_norm_1200mm"]
    assert ry_norm_name(0.4125) == "ry_norm_412p5mm"  # no dot: FMI's structured names


def test_the_docs_output_table_is_the_generated_one():
    """docs/fmu.md shows the default scene's table as `ancf info --outputs` prints it."""
    table = markdown_table(output_table(load_scene(None))[1:])
    assert table in (DOCS / "fmu.md").read_text()


def test_the_table_builds_on_the_scenes_names():
    """Names, units and descriptions the scene validates are declared once
    (ancf_core.scene.names): the output table's inputs and stretch columns are those, and every
    output column is such a quantity with an expression (``time`` has none)."""
    from ancf_core.model import outputs
    from ancf_core.scene import names

    assert outputs.INPUTS is names.INPUTS and outputs.ry_norm_name is names.ry_norm_name
    defs = output_table(load_scene(None))
    assert all(isinstance(d, names.Quantity) for d in defs)
    assert [d.name for d in defs if d.value is None] == ["time"]
    assert [d.name for d in defs if d.name.startswith("ry_norm_")] == \
        [names.ry_norm_name(x) for x in load_scene(None).outputs.ry_norm_at]
