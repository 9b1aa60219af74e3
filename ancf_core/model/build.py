"""From a validated scene to the symbolic mechanical system and its outputs.

One step of the pipeline: scene -> :class:`SceneModel` (beam, forces, joints, inputs, outputs)
-> reduced DAE (:mod:`casadi_models.dae`) -> integrator (:mod:`ancf_core.engine.integrate`).
Only what the scene uses is modelled: no multiplier without a joint, no input the caller did not
ask for, no damping term when the damping is zero, no output the scene does not request.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models import BeamModel, Material, Mesh, Section, build_beam, element_type
from casadi_models.constraints import JOINTS, Constraint, crank, slider
from casadi_models.dae import MechanicalSystem
from ancf_core.model.outputs import (INPUTS, OutputDef, OutputSymbols, output_expressions,
                                     output_table)
from ancf_core.model.parameters import (FORCE, INPUT, INPUT_ACTIONS, MOMENT, NUMBER,
                                        PIVOT_ACCELERATION, Parameter, PivotSlots,
                                        parameter_table, pivot_slots, structure_key)

INPUT_NAMES = tuple(d.name for d in INPUTS)


@dataclass(frozen=True)
class SceneModel:
    """The symbolic model of a scene.

    Attributes
    ----------
    scene : Scene
        The scene it was built from.
    beam : BeamModel
        The assembled beam, per unit Young's modulus (E is an entry of the inputs u): its
        elastic force and energy times E are the scene's; use ``system`` for the full forces.
    system : MechanicalSystem
        M e'' = Q + C_e' lambda, C = 0, with the scene's loads, joints and inputs.
    joints : tuple of Constraint
        One constraint block per scene joint, in scene order; lambda is their concatenation.
    inputs : tuple of OutputDef
        The user inputs, first entries of u, in order.
    parameters : tuple of Parameter
        The parameter table (:mod:`ancf_core.model.parameters`), one entry per entry of u: the
        inputs, the scene's numbers that enter the equations linearly (so that the generated
        code depends on the model's structure only), then a moving pivot's start.
    pivot : PivotSlots or None
        Where a moving pivot's motion is in u (the stepper advances it), or None.
    key : str
        The model's structure key (:func:`ancf_core.model.parameters.structure_key`), computed
        once at build: the code cache's libraries of this model are keyed on it.
    elastic_force : casadi.MX
        Q_elastic (N, N m) as an expression of e and u (Young's modulus is an entry of u).
    outputs : tuple of OutputDef
        The output columns, ``time`` first (:func:`ancf_core.model.outputs.output_table`).
    output_function : casadi.Function
        (e, v, t, u, lam) -> column of the outputs after ``time``.
    """

    scene: object
    beam: BeamModel
    system: MechanicalSystem
    joints: tuple[Constraint, ...]
    inputs: tuple[OutputDef, ...]
    parameters: tuple[Parameter, ...]
    pivot: PivotSlots | None
    key: str
    outputs: tuple[OutputDef, ...]
    output_function: ca.Function
    elastic_force: ca.MX

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the output columns, ``time`` first."""
        return tuple(d.name for d in self.outputs)

    @property
    def u_names(self) -> tuple[str, ...]:
        """Names of the entries of u: the parameter table's."""
        return tuple(p.name for p in self.parameters)

    def default_u(self) -> np.ndarray:
        """u with the table's defaults: zero inputs, the scene's numbers and, for a moving
        pivot, its ground point at rest at its node at t = 0 (units of the table)."""
        return np.array([p.default for p in self.parameters], float)

    @property
    def has_pivot(self) -> bool:
        """Whether the first joint's ground point moves (pivot acceleration inputs)."""
        return self.pivot is not None


def build_beam_of(scene, E: float | None = None) -> BeamModel:
    """The assembled beam of a scene (mesh, rectangular section, material); ``E`` (Pa) replaces
    the scene's Young's modulus."""
    b = scene.beam
    mesh = Mesh(element_type(b.element), b.elements, b.length, b.angle, tuple(b.origin))
    m = scene.material
    return build_beam(mesh, Section(b.width, b.height),
                      Material(m.E if E is None else E, m.nu, m.rho, m.law))


def build_model(scene, inputs: tuple[str, ...] | None = None) -> SceneModel:
    """Build the symbolic model of ``scene``.

    ``inputs`` names the inputs u (see :data:`ancf_core.model.outputs.INPUTS`); default: the scene's
    ``fmu.inputs``, which are zero in a direct simulation.
    """
    inputs = tuple(scene.fmu.inputs if inputs is None else inputs)
    unknown = [name for name in inputs if name not in INPUT_NAMES]
    if unknown:
        raise ValueError(f"inputs {unknown!r} are not among {INPUT_NAMES}")
    pivot = any(INPUT_ACTIONS[name].kind == PIVOT_ACCELERATION for name in inputs)
    if pivot and not scene.joints:
        raise ValueError(f"inputs {inputs!r}: a moving pivot needs a joint")
    if pivot and scene.joints[0].kind not in JOINTS:
        raise ValueError(f"inputs {inputs!r}: a moving pivot needs joints[0] to be a pin or a "
                         f"clamp, not a {scene.joints[0].kind!r}")
    beam = build_beam_of(scene, E=1.0)  # forces and energies per unit E: E is an entry of u
    table = _pivot_at_rest(parameter_table(scene, inputs), scene, beam)
    e, v, t = ca.MX.sym("e", beam.n), ca.MX.sym("v", beam.n), ca.MX.sym("t")
    u = ca.MX.sym("u", len(table))
    given = dict(zip((p.name for p in table), ca.vertsplit(u)))
    Q_elastic = given["E"] * beam.elastic_force(e)
    Q, V_loads = _forces(scene, beam, e, v, given, Q_elastic, _acting(scene, table, given, t))
    slots = pivot_slots(table)
    joints = _joints(scene, beam, e, t, None if slots is None else [u[i] for i in (
        *slots.position, *slots.velocity, slots.start)] + [
        0 if i is None else u[i] for i in slots.acceleration])
    C = ca.vertcat(*[j.C for j in joints]) if joints else ca.MX(0, 1)
    system = MechanicalSystem(e=e, v=v, t=t, u=u, M=beam.M, Q=Q, C=C)
    lam = ca.MX.sym("lam", system.m)
    defs = output_table(scene)
    exprs = output_expressions(defs, _output_symbols(beam, joints, system, V_loads, lam, given))
    f = ca.Function("outputs", [e, v, t, u, lam], [ca.vertcat(*exprs)],
                    ["e", "v", "t", "u", "lam"], ["y"])
    input_defs = tuple(d for d in INPUTS if d.name in inputs)
    return SceneModel(scene, beam, system, joints, input_defs, table, slots,
                      structure_key(scene, inputs), defs, f, Q_elastic)


def _pivot_at_rest(table: tuple[Parameter, ...], scene, beam: BeamModel):
    """``table`` with a moving pivot's start at rest at its joint's node at t = 0."""
    slots = pivot_slots(table)
    if slots is None:
        return table
    at = beam.e0[beam.mesh.node_dofs(scene.node_index(scene.joints[0].at))[:2]]
    table = list(table)
    for i, x in zip(slots.position, at):
        table[i] = dataclasses.replace(table[i], default=float(x))
    return tuple(table)


SPECIAL_JOINTS = {
    "crank": lambda beam, e, t, j: crank(beam, e, j.at, t, j.center, j.length, j.speed,
                                         j.ramp_time),
    "slider": lambda beam, e, t, j: slider(beam, e, j.at, j.direction),
}
"""Joints with data of their own (scene keys beyond ``kind`` and ``at``); the others are
:data:`casadi_models.constraints.JOINTS` to a ground point that the pivot inputs may move."""


def signal(t, times, values):
    """The piecewise-linear signal through (times (s), values) as an expression of ``t`` (s),
    held at its first value before ``times[0]`` and at its last after ``times[-1]``."""
    if len(times) == 1:
        return ca.MX(float(values[0]))
    held = ca.fmin(ca.fmax(t, float(times[0])), float(times[-1]))
    # v0 + sum_k (s_k - s_k-1) max(t - t_k, 0): each kink adds its change of slope
    slopes = np.diff(values) / np.diff(times)
    changes = np.diff(np.concatenate([[0.0], slopes]))
    out = ca.MX(float(values[0]))
    for t_k, change in zip(times[:-1], changes):
        out += float(change) * ca.fmax(held - float(t_k), 0.0)
    return out


def _joints(scene, beam: BeamModel, e, t, pivot) -> tuple[Constraint, ...]:
    """The scene's joints; ``pivot``: None, or the moving ground point's start position (x, y,
    m), velocity (x, y, m/s), start time (s) and acceleration (x, y, m/s2) as expressions."""
    joints = []
    for k, j in enumerate(scene.joints):
        if j.kind in SPECIAL_JOINTS:
            joints.append(SPECIAL_JOINTS[j.kind](beam, e, t, j))
            continue
        ground = None
        if k == 0 and pivot is not None:
            x0, y0, vx0, vy0, t0, ax, ay = pivot
            tau = t - t0
            ground = (ca.vertcat(x0, y0) + ca.vertcat(vx0, vy0) * tau
                      + 0.5 * ca.vertcat(ax, ay) * tau**2)
        joints.append(JOINTS[j.kind](beam, e, j.at, ground))
    return tuple(joints)


def _acting(scene, table: tuple[Parameter, ...], given, t) -> list[tuple]:
    """What acts on the beam besides its weight, found by what each parameter acts as: (Action,
    value, load index or None) for the scene's loads (in scene order), then the inputs, from u
    or from the scene's signals (in :data:`INPUT_ACTIONS` order)."""
    loads = [(p.acts, given[p.name], p.load[0]) for p in table
             if p.kind == NUMBER and p.acts is not None]
    inputs = {p.name: given[p.name] for p in table if p.kind == INPUT}
    inputs.update({s.name: signal(t, s.t, s.value) for s in scene.inputs})
    return loads + [(INPUT_ACTIONS[name], inputs[name], None)
                    for name in INPUT_ACTIONS if name in inputs]


def _forces(scene, beam: BeamModel, e, v, given, Q_elastic, acting):
    """Generalised forces Q and the potential of the constant loads (J); the beam is per unit E
    and the scene's numbers are the entries ``given`` of u (:mod:`ancf_core.model.parameters`).
    ``acting``: :func:`_acting`; the scene's loads (a load index) have a potential."""
    Q = Q_elastic + given["g"] * ca.DM(beam.gravity_force(1.0))
    if scene.material.damping > 0:
        # the dissipation is that of the strain rate, per unit E and per unit time constant
        Q += given["damping"] * given["E"] * beam.damping_force(e, v, 1.0)
    V_loads = 0
    for kind, at, value, load in _terms(acting):
        if kind == FORCE:
            r = beam.node_position(e, at)
            Q += ca.mtimes(ca.jacobian(r, e).T, value)
            if load is not None:
                V_loads -= ca.dot(value, r)
        else:
            Q += beam.node_moment(e, at, value)
            if load is not None:
                # -M gamma with gamma from atan2: continuous while |gamma| < pi
                V_loads -= value * beam.section_angle(e, at)
    return Q, V_loads


def _terms(acting) -> list[tuple]:
    """(kind, node, value, load index or None) per force vector (N) and moment (N m) of
    ``acting``, in order of first appearance: a load's two components are one force, and so
    are the x and y inputs on one node."""
    terms, forces = [], {}
    for action, value, load in acting:
        if action.kind == MOMENT:
            terms.append((MOMENT, action.at, value, load))
        elif action.kind == FORCE:
            key = (action.at, load)
            if key not in forces:
                forces[key] = [0, 0]
                terms.append((FORCE, action.at, forces[key], load))
            forces[key][action.axis] = value
    return [(kind, at, ca.vertcat(*value) if kind == FORCE else value, load)
            for kind, at, value, load in terms]


def _output_symbols(beam: BeamModel, joints, system: MechanicalSystem, V_loads, lam,
                   given) -> OutputSymbols:
    """The symbols the output table's expressions are written in; the strain energy and the
    potential carry the runtime numbers E and g of ``given``."""
    e, v = system.e, system.v
    sizes = [0]
    for j in joints:
        sizes.append(sizes[-1] + j.size)
    return OutputSymbols(
        beam=beam, e=e, v=v, lam=tuple(lam[a:b] for a, b in zip(sizes, sizes[1:])),
        joints=tuple(joints), T=beam.kinetic_energy(v),
        U=given["E"] * beam.strain_energy(e),
        V=given["g"] * beam.gravity_potential(e, 1.0) + V_loads, C=system.C)
