"""The parameter table: the named numbers a built model takes at run time, besides its states.

Two kinds, each with name, unit, default and description:

- ``input``: an FMU input (tip force, root torque, pivot acceleration), held over a step,
  zero in a direct run; only those the scene lists in ``fmu.inputs`` exist.
- ``number``: a scene number that enters the equations linearly (Young's modulus, gravity, the
  damping time constant, the loads' values). As parameters they cost one product each, and one
  compiled library serves every value of them: a sweep of E, g or a load compiles once.

The table drives the model's parameter vector, its defaults, the code cache's key (the scene
without these numbers), the FMU's parameters and inputs. The moving pivot's start (position,
velocity, time of the current integrator call) is not a parameter: it is the stepper's state,
appended after the table (:data:`PIVOT_STATE`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ancf_core.model.outputs import INPUTS

INPUT, NUMBER = "input", "number"

PIVOT_STATE = ("pivot_x0", "pivot_y0", "pivot_vx0", "pivot_vy0", "pivot_t0")
"""The stepper's state of a moving pivot: ground point position (m) and velocity (m/s) at the
start time (s) of the current integrator call; the pivot acceleration inputs act from there."""


@dataclass(frozen=True)
class Parameter:
    """One runtime parameter of a model.

    Attributes
    ----------
    name : str
        Its name in the model and the FMU (``E``, ``g``, ``load0_fx``, ``root_torque``).
    key : str or None
        The scene key it comes from (``material.E``, ``loads[0].value[0]``); None for inputs.
    unit : str
        SI unit.
    default : float
        The scene's value (0 for an input).
    kind : str
        :data:`INPUT` or :data:`NUMBER`.
    description : str
        What it is.
    load : tuple of int or None
        For a load value: (load index, component index or None for a moment).
    """

    name: str
    key: str | None
    unit: str
    default: float
    kind: str
    description: str
    load: tuple[int, int | None] | None = None


def parameter_table(scene, inputs: tuple[str, ...]) -> tuple[Parameter, ...]:
    """The runtime parameters of a model of ``scene`` with the FMU inputs ``inputs``: the inputs
    in :data:`ancf_core.model.outputs.INPUTS` order, then the scene's numbers."""
    table = [Parameter(d.name, None, d.unit, 0.0, INPUT, d.description)
             for d in INPUTS if d.name in inputs]
    m = scene.material
    table.append(Parameter("E", "material.E", "Pa", m.E, NUMBER, "Young's modulus"))
    table.append(Parameter("g", "gravity.g", "m/s2", scene.gravity.g, NUMBER,
                           "gravity, acting along -y"))
    if m.damping > 0:  # its presence shapes the code (a dissipation term); its value does not
        table.append(Parameter("damping", "material.damping", "s", m.damping, NUMBER,
                               "Kelvin-Voigt damping time constant"))
    for k, load in enumerate(scene.loads):
        where = f"at {load.at}"
        if load.kind == "force":
            table += [Parameter(f"load{k}_f{axis}", f"loads[{k}].value[{i}]", "N",
                                float(load.value[i]), NUMBER, f"loads[{k}]: force {where}, {axis}",
                                (k, i))
                      for i, axis in enumerate("xy")]
        else:
            table.append(Parameter(f"load{k}_m", f"loads[{k}].value", "N.m", float(load.value),
                                   NUMBER, f"loads[{k}]: counter-clockwise moment {where}",
                                   (k, None)))
    return tuple(table)


def without_numbers(scene) -> dict:
    """The tables of ``scene`` (by name) with the numbers of its parameter table blanked (None),
    the damping's presence kept: what the generated code depends on (the code cache's key). A
    dict, not a Scene: a scene with blank numbers is not a valid scene."""
    replace = dataclasses.replace
    tables = {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene)}
    tables.update(material=replace(scene.material, E=None, damping=scene.material.damping > 0),
                  gravity=replace(scene.gravity, g=None),
                  loads=tuple(replace(load, value=None) for load in scene.loads))
    return tables


def with_numbers(scene, values: dict[str, float]):
    """``scene`` with parameter values by name (``E``, ``g``, ``damping``, ``load<k>_...``):
    the scene a model with those parameters simulates. Names not in its table are ignored."""
    replace = dataclasses.replace
    material, gravity, loads = scene.material, scene.gravity, list(scene.loads)
    for p in parameter_table(scene, ()):
        if p.name not in values:
            continue
        value = float(values[p.name])
        if p.load is not None:
            k, component = p.load
            if component is None:
                loads[k] = replace(loads[k], value=value)
            else:
                pair = list(loads[k].value)
                pair[component] = value
                loads[k] = replace(loads[k], value=tuple(pair))
        elif p.key == "gravity.g":
            gravity = replace(gravity, g=value)
        else:  # material.E, material.damping
            material = replace(material, **{p.key.partition(".")[2]: value})
    return replace(scene, material=material, gravity=gravity, loads=tuple(loads))
