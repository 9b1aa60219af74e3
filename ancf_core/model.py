"""From a validated scene to the symbolic mechanical system and its outputs.

One step of the pipeline: scene -> :class:`SceneModel` (beam, forces, joints, inputs, outputs)
-> reduced DAE (:mod:`casadi_models.dae`) -> integrator (:mod:`ancf_core.integrate`).
Only what the scene uses is modelled: no multiplier without a joint, no input the caller did not
ask for, no damping term when the damping is zero, no output the scene does not request.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models import BeamModel, Material, Mesh, Section, build_beam, element_type
from casadi_models.constraints import JOINTS, Constraint, clamp_moment
from casadi_models.dae import MechanicalSystem
from ancf_core import outputs as out
from ancf_core.outputs import OutputDef

INPUTS = (
    OutputDef("tip_force_x", "N", "x force on the tip node, held over a step"),
    OutputDef("tip_force_y", "N", "y force on the tip node, held over a step"),
    OutputDef("root_torque", "N.m", "counter-clockwise moment on the root cross-section"),
)
INPUT_NAMES = tuple(d.name for d in INPUTS)


@dataclass(frozen=True)
class SceneModel:
    """The symbolic model of a scene.

    Attributes
    ----------
    scene : Scene
        The scene it was built from.
    beam : BeamModel
        The assembled beam.
    system : MechanicalSystem
        M e'' = Q + C_e' lambda, C = 0, with the scene's loads, joints and inputs.
    joints : tuple of Constraint
        One constraint block per scene joint, in scene order; lambda is their concatenation.
    inputs : tuple of OutputDef
        The inputs u, in order.
    outputs : tuple of OutputDef
        The output columns, ``time`` first.
    output_function : casadi.Function
        (e, v, t, u, lam) -> column of the outputs after ``time``.
    """

    scene: object
    beam: BeamModel
    system: MechanicalSystem
    joints: tuple[Constraint, ...]
    inputs: tuple[OutputDef, ...]
    outputs: tuple[OutputDef, ...]
    output_function: ca.Function

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the output columns, ``time`` first."""
        return tuple(d.name for d in self.outputs)


def build_beam_of(scene) -> BeamModel:
    """The assembled beam of a scene (mesh, rectangular section, material)."""
    b = scene.beam
    mesh = Mesh(element_type(b.element), b.elements, b.length, b.angle, tuple(b.origin))
    m = scene.material
    return build_beam(mesh, Section(b.width, b.height), Material(m.E, m.nu, m.rho, m.law))


def build_model(scene, inputs: tuple[str, ...] = ()) -> SceneModel:
    """Build the symbolic model of ``scene`` with the named ``inputs`` (see :data:`INPUTS`)."""
    unknown = [name for name in inputs if name not in INPUT_NAMES]
    if unknown:
        raise ValueError(f"inputs {unknown!r} are not among {INPUT_NAMES}")
    beam = build_beam_of(scene)
    n = beam.n
    e, v, t = ca.MX.sym("e", n), ca.MX.sym("v", n), ca.MX.sym("t")
    u = ca.MX.sym("u", len(inputs))
    Q, V_loads = _forces(scene, beam, e, v, u, inputs)
    joints = tuple(JOINTS[j.kind](beam, e, j.at) for j in scene.joints)
    C = ca.vertcat(*[j.C for j in joints]) if joints else ca.MX(0, 1)
    system = MechanicalSystem(e=e, v=v, t=t, u=u, M=beam.M, Q=Q, C=C)
    lam = ca.MX.sym("lam", system.m)
    defs, exprs = _outputs(scene, beam, joints, system, V_loads, lam)
    f = ca.Function("outputs", [e, v, t, u, lam], [ca.vertcat(*exprs)], ["e", "v", "t", "u", "lam"], ["y"])
    input_defs = tuple(d for d in INPUTS if d.name in inputs)
    return SceneModel(scene, beam, system, joints, input_defs, defs, f)


def _forces(scene, beam: BeamModel, e, v, u, inputs):
    """Generalised forces Q and the potential of the constant loads (J)."""
    Q = beam.elastic_force(e) + ca.DM(beam.gravity_force(scene.gravity.g))
    if scene.material.damping > 0:
        Q += beam.damping_force(e, v, scene.material.damping)
    V_loads = 0
    for load in scene.loads:
        if load.kind == "force":
            F = ca.DM(list(load.value))
            r = beam.node_position(e, load.at)
            Q += ca.mtimes(ca.jacobian(r, e).T, F)
            V_loads -= ca.dot(F, r)
        else:
            Q += beam.node_moment(e, load.at, load.value)
            V_loads -= load.value * beam.section_angle(e, load.at)
    given = dict(zip(inputs, ca.vertsplit(u))) if inputs else {}
    if "tip_force_x" in given or "tip_force_y" in given:
        F = ca.vertcat(given.get("tip_force_x", 0), given.get("tip_force_y", 0))
        Q += ca.mtimes(ca.jacobian(beam.node_position(e, "tip"), e).T, F)
    if "root_torque" in given:
        Q += beam.node_moment(e, "root", given["root_torque"])
    return Q, V_loads


def _outputs(scene, beam: BeamModel, joints, system: MechanicalSystem, V_loads, lam):
    """Output definitions (time first) and expressions of e, v, t, u, lam (after time)."""
    e, v = system.e, system.v
    tip, tip_v = beam.node_position(e, "tip"), beam.node_position(v, "tip")
    T, U = beam.kinetic_energy(v), beam.strain_energy(e)
    V = beam.gravity_potential(e, scene.gravity.g) + V_loads
    defs = list(out.BASE_OUTPUTS)
    exprs = [tip[0], tip[1], tip_v[0], tip_v[1]]
    kinds = [j.kind for j in joints]
    offset = 0
    for j in joints:
        suffix = "" if kinds.count(j.kind) == 1 else f"_{j.node}"
        defs.extend(out.reaction_outputs(j.kind, j.node, suffix))
        exprs.extend([lam[offset], lam[offset + 1]])
        if j.kind == "clamp":
            exprs.append(clamp_moment(beam, e, j.node, lam[offset + 2]))
        offset += j.size
    defs.extend(out.ENERGY_OUTPUTS)
    exprs.extend([T, U, V, T + U + V])
    if joints:
        defs.append(out.RESIDUAL_OUTPUT)
        exprs.append(ca.mmax(ca.fabs(system.C)))
    for node in scene.outputs.ry_norm_nodes:
        i = beam.mesh.node_index(node)
        defs.append(out.ry_norm_output(i))
        exprs.append(beam.section_stretch(e, i))
    return tuple(defs), exprs
