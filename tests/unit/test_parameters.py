"""The parameter table: what a built model takes at run time, and the scene it stands for."""

import numpy as np

from ancf_core.model.build import build_model
from ancf_core.model.parameters import INPUT, NUMBER, PIVOT_STATE, parameter_table, with_numbers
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


def test_the_pivot_state_is_the_steppers_after_the_table():
    scene = load_scene(None, overrides=["fmu.inputs=['pivot_ax']"])
    model = build_model(scene)
    assert [p.name for p in model.parameters] == ["pivot_ax", "E", "g"]
    assert model.u_names == ("pivot_ax", "E", "g", *PIVOT_STATE)
    u = model.default_u()
    np.testing.assert_array_equal(u, [0.0, 7e5, 9.81, 0.0, 0.0, 0.0, 0.0, 0.0])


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
