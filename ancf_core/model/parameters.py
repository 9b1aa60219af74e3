"""The parameter table: the named numbers a built model takes at run time, besides its states.

Each has a name, a unit, a default, a description and two declared facts:

- its **kind**, who sets it: :data:`INPUT`, an FMU input (tip force, root torque, pivot
  acceleration) held over a step, zero in a direct run, only those the scene lists in
  ``fmu.inputs``; :data:`NUMBER`, a scene number that enters the equations linearly (Young's
  modulus, gravity, the damping time constant, the loads' values: as parameters they cost one
  product each, and one compiled library serves every value of them, so a sweep of E, g or a
  load compiles once); :data:`PIVOT`, the stepper's record of a moving pivot's start (position,
  velocity, time of the current integrator call), present with the pivot inputs;
- what it **acts** as (:class:`Action`): a force component or a moment on a node, or a part of
  the motion of the first joint's ground point. The model applies parameters by these facts,
  never by their names.

The table drives the model's parameter vector u (inputs, numbers, pivot start, in that order),
its defaults, the code cache's key (:func:`structure_key`: the scene without these numbers),
the FMU's parameters and inputs.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from dataclasses import dataclass

from ancf_core.model.outputs import INPUTS

INPUT, NUMBER, PIVOT = "input", "number", "pivot"
"""Kinds of parameter: who sets it (the caller at every step, the scene, the stepper)."""

FORCE, MOMENT = "force", "moment"
PIVOT_ACCELERATION, PIVOT_POSITION, PIVOT_VELOCITY, PIVOT_START = (
    "pivot_acceleration", "pivot_position", "pivot_velocity", "pivot_start")
"""What a parameter acts as (:attr:`Action.kind`): a force component (N) or a moment (N m) on
a node; the acceleration (m/s2) of the first joint's ground point, its position (m) and
velocity (m/s) at the start (s) of the current integrator call."""


@dataclass(frozen=True)
class Action:
    """What a parameter is in the equations.

    Attributes
    ----------
    kind : str
        :data:`FORCE`, :data:`MOMENT`, or one of the pivot's :data:`PIVOT_ACCELERATION`,
        :data:`PIVOT_POSITION`, :data:`PIVOT_VELOCITY`, :data:`PIVOT_START`.
    at : str or int or None
        The node a force or moment acts on (``"tip"``, ``"root"``, an index); None for the
        pivot (always the first joint's ground point).
    axis : int or None
        0 for x, 1 for y; None for a moment and the pivot's start time.
    """

    kind: str
    at: str | int | None = None
    axis: int | None = None


INPUT_ACTIONS = {
    "tip_force_x": Action(FORCE, "tip", 0),
    "tip_force_y": Action(FORCE, "tip", 1),
    "root_torque": Action(MOMENT, "root"),
    "pivot_ax": Action(PIVOT_ACCELERATION, axis=0),
    "pivot_ay": Action(PIVOT_ACCELERATION, axis=1),
}
"""What each input of :data:`ancf_core.model.outputs.INPUTS` acts as (tests/unit/test_parameters.py
checks that every input is here)."""

PIVOT_STATE = ("pivot_x0", "pivot_y0", "pivot_vx0", "pivot_vy0", "pivot_t0")
"""Names of the stepper's record of a moving pivot (:data:`PIVOT` parameters): ground point
position (m) and velocity (m/s) at the start time (s) of the current integrator call; the pivot
acceleration inputs act from there."""
_PIVOT_ACTIONS = (Action(PIVOT_POSITION, axis=0), Action(PIVOT_POSITION, axis=1),
                  Action(PIVOT_VELOCITY, axis=0), Action(PIVOT_VELOCITY, axis=1),
                  Action(PIVOT_START))
_PIVOT_FACTS = (("m", "x"), ("m", "y"), ("m/s", "x velocity"), ("m/s", "y velocity"),
                ("s", "time"))


@dataclass(frozen=True)
class Parameter:
    """One runtime parameter of a model.

    Attributes
    ----------
    name : str
        Its name in the model and the FMU (``E``, ``g``, ``load0_fx``, ``root_torque``).
    key : str or None
        The scene key it comes from (``material.E``, ``loads[0].value[0]``); None for inputs
        and the pivot's start.
    unit : str
        SI unit.
    default : float
        The scene's value (0 for an input; the pivot at rest at its joint's node at t = 0 s).
    kind : str
        :data:`INPUT`, :data:`NUMBER` or :data:`PIVOT`.
    description : str
        What it is.
    load : tuple of int or None
        For a load value: (load index, component index or None for a moment).
    acts : Action or None
        What it acts as; None for Young's modulus, gravity and damping (they scale terms).
    """

    name: str
    key: str | None
    unit: str
    default: float
    kind: str
    description: str
    load: tuple[int, int | None] | None = None
    acts: Action | None = None


@dataclass(frozen=True)
class PivotSlots:
    """Where a moving pivot's motion is in u (indices): its start position (x, y), velocity
    (x, y) and time, and its acceleration inputs (x, y; None for one the scene does not list)."""

    position: tuple[int, int]
    velocity: tuple[int, int]
    start: int
    acceleration: tuple[int | None, int | None]


def pivot_slots(table: tuple[Parameter, ...]) -> PivotSlots | None:
    """The :class:`PivotSlots` of a parameter table, found by what its entries act as; None
    without pivot inputs."""
    index = {p.acts: i for i, p in enumerate(table) if p.acts is not None}
    if Action(PIVOT_START) not in index:
        return None
    at = [index[Action(kind, axis=axis)] for kind in (PIVOT_POSITION, PIVOT_VELOCITY)
          for axis in (0, 1)]
    return PivotSlots((at[0], at[1]), (at[2], at[3]), index[Action(PIVOT_START)],
                      tuple(index.get(Action(PIVOT_ACCELERATION, axis=a)) for a in (0, 1)))


def parameter_table(scene, inputs: tuple[str, ...]) -> tuple[Parameter, ...]:
    """The runtime parameters of a model of ``scene`` with the FMU inputs ``inputs``: the inputs
    in :data:`ancf_core.model.outputs.INPUTS` order, then the scene's numbers, then, with a
    pivot input, the pivot's start (at rest at the origin: the model puts it at its node)."""
    table = [Parameter(d.name, None, d.unit, 0.0, INPUT, d.description,
                       acts=INPUT_ACTIONS[d.name])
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
                                (k, i), Action(FORCE, load.at, i))
                      for i, axis in enumerate("xy")]
        else:
            table.append(Parameter(f"load{k}_m", f"loads[{k}].value", "N.m", float(load.value),
                                   NUMBER, f"loads[{k}]: counter-clockwise moment {where}",
                                   (k, None), Action(MOMENT, load.at)))
    if any(p.acts.kind == PIVOT_ACCELERATION for p in table if p.acts):
        table += [Parameter(name, None, unit, 0.0, PIVOT, f"the moving pivot's {what} at the "
                            f"start of the current integrator call (set by the stepper)",
                            acts=acts)
                  for name, (unit, what), acts in zip(PIVOT_STATE, _PIVOT_FACTS, _PIVOT_ACTIONS)]
    return tuple(table)


def structure_key(scene, inputs: tuple[str, ...]) -> str:
    """The key (hex) of a model's structure: what of ``scene`` its generated code depends on
    (:func:`structure`) and the names of its parameters with the inputs ``inputs``. Two models
    with one key share their compiled libraries; the model stores it
    (:attr:`ancf_core.model.build.SceneModel.key`) and the code cache keys on it."""
    names = tuple(p.name for p in parameter_table(scene, tuple(inputs)))
    h = hashlib.sha256(structure(scene).encode())
    h.update(b"\0" + repr(names).encode())
    return h.hexdigest()[:32]


def structure(scene) -> str:
    """What of ``scene`` the generated code depends on: the repr of every table but its name,
    description and solver (the solver's tolerances and output grid are not in the code; what
    of it is, the form and the Baumgarte rate, each use of a model adds to its library's key),
    without the parameter table's numbers."""
    try:
        return _structure_of(scene)
    except TypeError:  # a scene with an unhashable field (a list passed in by hand)
        return _structure_of.__wrapped__(scene)


@functools.lru_cache(maxsize=64)
def _structure_of(scene) -> str:
    # once per scene: the repr of a whole scene costs 0.1-0.3 ms, and sweeps ask per point
    code = without_numbers(scene)  # the parameter table's numbers are not in the code
    return repr({name: table for name, table in code.items()
                 if name not in ("name", "description", "solver")})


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
