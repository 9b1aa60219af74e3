"""The parameter table: what a built model takes at run time, and the scene it stands for."""

import numpy as np

from ancf_core.model.build import build_model
from ancf_core.model.outputs import INPUTS
from ancf_core.model.parameters import (FORCE, INPUT, INPUT_ACTIONS, MOMENT, NUMBER, PIVOT,
                                        PIVOT_STATE, Action, PivotSlots, parameter_table,
                                        structure_key, with_numbers)
from ancf_core.scene import load_scene

LOADS = "loads=[{kind='force', at='tip', value=[1.0, -2.0]}, {kind='moment', at=3, value=0.5}]"


def test_the_table_lists_inputs_then_the_scenes_numbers_with_their_values():
    scene = load_scene(None, overrides=[LOADS, "material.damping=1e-3"])
    table = parameter_table(scene, ("root_torque",))
    assert [(p.name, p.kind) for p in table] == [
        ("root_torque", INPUT), ("E", NUMBER), ("g", NUMBER), ("damping", NUMBER),
        ("load0_fx", NUMBER), ("load0_fy", NUMBER), ("load1_m", NUMBER)]
    assert [p.default for p in table] == [0.0, 7e5, 9.81, 1e-3, 1.0, -2.0, 0.5]
    assert [p.key for p in table][1:] == ["material.E", "gravity.g", "material.damping",
                                          "loads[0].value[0]", "loads[0].value[1]",
                                          "loads[1].value"]


def test_with_numbers_is_the_scene_whose_table_has_those_values():
    scene = load_scene(None, overrides=[LOADS])
    other = with_numbers(scene, {"E": 2e6, "g": 50.0, "load0_fy": 3.0, "load1_m": -1.0})
    assert other == load_scene(None, overrides=[
        "loads=[{kind='force', at='tip', value=[1.0, 3.0]}, {kind='moment', at=3, value=-1.0}]",
        "material.E=2e6", "gravity.g=50"])


def test_the_pivot_start_is_declared_after_the_numbers_at_rest_at_its_node():
    scene = load_scene(None, overrides=["fmu.inputs=['pivot_ax']", "beam.origin=[0.25, -0.5]"])
    model = build_model(scene)
    assert [(p.name, p.kind) for p in model.parameters] == [
        ("pivot_ax", INPUT), ("E", NUMBER), ("g", NUMBER), *[(n, PIVOT) for n in PIVOT_STATE]]
    assert model.u_names == ("pivot_ax", "E", "g", *PIVOT_STATE)
    # the pin at the root: its ground point starts at the beam's origin, at rest at t = 0
    np.testing.assert_array_equal(model.default_u(), [0.0, 7e5, 9.81, 0.25, -0.5, 0.0, 0.0, 0.0])
    assert model.pivot == PivotSlots(position=(3, 4), velocity=(5, 6), start=7,
                                     acceleration=(0, None))


def test_without_pivot_inputs_there_is_no_pivot_start():
    model = build_model(load_scene(None, overrides=["fmu.inputs=['tip_force_y']"]))
    assert model.pivot is None and not model.has_pivot
    assert PIVOT not in {p.kind for p in model.parameters}


def test_every_input_and_load_declares_what_it_acts_as():
    """The model applies inputs and loads by their declared action, never by their names."""
    assert set(INPUT_ACTIONS) == {d.name for d in INPUTS}
    scene = load_scene(None, overrides=[LOADS])
    table = parameter_table(scene, tuple(INPUT_ACTIONS))
    assert all(p.acts == INPUT_ACTIONS[p.name] for p in table if p.kind == INPUT)
    assert [p.acts for p in table if p.load] == [
        Action(FORCE, "tip", 0), Action(FORCE, "tip", 1), Action(MOMENT, 3)]
    assert [p.acts for p in table if p.kind == NUMBER and p.load is None] == [None, None]


def test_the_structure_key_leaves_out_the_numbers_not_the_inputs():
    """The key stored on a model is what its compiled code depends on: the scene without its
    parameter table's numbers and solver, and the inputs' names."""
    scene = load_scene(None, overrides=[LOADS])
    model = build_model(scene)
    assert model.key == structure_key(scene, ())
    assert model.key == structure_key(with_numbers(scene, {"E": 2e6, "load0_fx": -4.0}), ())
    assert model.key != structure_key(scene, ("root_torque",))
    assert model.key != structure_key(load_scene(None, overrides=[LOADS, "material.rho=2000"]),
                                      ())


def test_inputs_listed_in_any_order_act_on_their_own_terms():
    """fmu.inputs = ['root_torque', 'tip_force_y'] once put u in that order while the stepper and
    the FMU passed values in the order of model.inputs (tip force first): each input acted as the
    other. Now u's inputs are model.inputs in their order, whatever the scene lists."""
    import casadi as ca

    def Q(inputs, values):
        model = build_model(load_scene(None, overrides=[f"fmu.inputs={inputs}"]))
        u = model.default_u()
        for name, value in values.items():
            u[model.u_names.index(name)] = value
        assert [d.name for d in model.inputs] == list(model.u_names[: len(model.inputs)])
        s = model.system
        return np.array(ca.Function("Q", [s.e, s.v, s.t, s.u], [s.Q])(
            model.beam.e0, np.zeros(model.beam.n), 0.0, u)).ravel()

    np.testing.assert_array_equal(Q(["root_torque", "tip_force_y"], {"tip_force_y": 5.0}),
                                  Q(["tip_force_y"], {"tip_force_y": 5.0}))
    np.testing.assert_array_equal(Q(["tip_force_y", "root_torque"], {"root_torque": 2.0}),
                                  Q(["root_torque"], {"root_torque": 2.0}))


def test_the_scene_s_pivot_inputs_are_those_that_move_the_pivot():
    """scene/names.py declares them for the scene's checks (which may not import the model);
    the model's INPUT_ACTIONS says what each input acts as: both must agree."""
    from ancf_core.model.parameters import INPUT_ACTIONS, PIVOT_ACCELERATION
    from ancf_core.scene.names import PIVOT_INPUTS

    moving = {n for n, a in INPUT_ACTIONS.items() if a.kind == PIVOT_ACCELERATION}
    assert set(PIVOT_INPUTS) == moving
