"""From a validated scene to the symbolic mechanical system and its outputs.

One step of the pipeline: scene -> :class:`SceneModel` (beam, forces, joints, inputs, outputs)
-> reduced DAE (:mod:`casadi_models.dae`) -> integrator (:mod:`ancf_core.engine.integrate`).
Only what the scene uses is modelled: no multiplier without a joint, no input the caller did not
ask for, no damping term when the damping is zero, no output the scene does not request.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models import BeamModel, Material, Mesh, Section, build_beam, element_type
from casadi_models.constraints import JOINTS, Constraint, crank, slider
from casadi_models.dae import MechanicalSystem
from ancf_core.model.outputs import INPUTS, OutputDef, OutputSymbols, output_expressions, output_table
from ancf_core.model.parameters import PIVOT_STATE, Parameter, parameter_table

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
        The parameter table (:mod:`ancf_core.model.parameters`): the inputs, then the scene's numbers
        that enter the equations linearly, so that the generated code depends on the model's
        structure only. They are the first entries of u.
    pivot_state : tuple of str
        Names of the entries of u after the table that a moving pivot's stepper sets
        (:data:`ancf_core.model.parameters.PIVOT_STATE`), or ().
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
    pivot_state: tuple[str, ...]
    outputs: tuple[OutputDef, ...]
    output_function: ca.Function
    elastic_force: ca.MX

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the output columns, ``time`` first."""
        return tuple(d.name for d in self.outputs)

    @property
    def u_names(self) -> tuple[str, ...]:
        """Names of the entries of u: the parameter table's, then the pivot's state."""
        return tuple(p.name for p in self.parameters) + self.pivot_state

    def default_u(self):
        """u with the table's defaults (zero inputs, the scene's numbers) and, for a moving
        pivot, its ground point at rest at t = 0."""
        import numpy as np

        u = np.zeros(len(self.u_names))
        u[: len(self.parameters)] = [p.default for p in self.parameters]
        if self.has_pivot:
            node = self.joints[0].node
            i = len(self.parameters)
            u[i : i + 2] = self.beam.e0[self.beam.mesh.node_dofs(node)[:2]]
        return u

    @property
    def has_pivot(self) -> bool:
        """Whether the first joint's ground point moves (pivot acceleration inputs)."""
        return bool(self.pivot_state)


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
    pivot = any(name.startswith("pivot_") for name in inputs)
    if pivot and not scene.joints:
        raise ValueError(f"inputs {inputs!r}: a moving pivot needs a joint")
    if pivot and scene.joints[0].kind not in JOINTS:
        raise ValueError(f"inputs {inputs!r}: a moving pivot needs joints[0] to be a pin or a "
                         f"clamp, not a {scene.joints[0].kind!r}")
    table = parameter_table(scene, inputs)
    pivot_state = PIVOT_STATE if pivot else ()
    names = tuple(p.name for p in table) + pivot_state
    beam = build_beam_of(scene, E=1.0)  # forces and energies per unit E: E is an entry of u
    e, v, t = ca.MX.sym("e", beam.n), ca.MX.sym("v", beam.n), ca.MX.sym("t")
    u = ca.MX.sym("u", len(names))
    given = dict(zip(names, ca.vertsplit(u)))
    given.update({s.name: signal(t, s.t, s.value) for s in scene.inputs})
    Q_elastic = given["E"] * beam.elastic_force(e)
    Q, V_loads = _forces(scene, beam, e, v, given, Q_elastic)
    joints = _joints(scene, beam, e, t, given)
    C = ca.vertcat(*[j.C for j in joints]) if joints else ca.MX(0, 1)
    system = MechanicalSystem(e=e, v=v, t=t, u=u, M=beam.M, Q=Q, C=C)
    lam = ca.MX.sym("lam", system.m)
    defs = output_table(scene)
    exprs = output_expressions(defs, _output_symbols(beam, joints, system, V_loads, lam, given))
    f = ca.Function("outputs", [e, v, t, u, lam], [ca.vertcat(*exprs)],
                    ["e", "v", "t", "u", "lam"], ["y"])
    input_defs = tuple(d for d in INPUTS if d.name in inputs)
    return SceneModel(scene, beam, system, joints, input_defs, table, pivot_state, defs, f,
                      Q_elastic)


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


def _joints(scene, beam: BeamModel, e, t, given) -> tuple[Constraint, ...]:
    joints = []
    for k, j in enumerate(scene.joints):
        if j.kind in SPECIAL_JOINTS:
            joints.append(SPECIAL_JOINTS[j.kind](beam, e, t, j))
            continue
        ground = None
        if k == 0 and "pivot_x0" in given:
            tau = t - given["pivot_t0"]
            a = ca.vertcat(given.get("pivot_ax", 0), given.get("pivot_ay", 0))
            ground = (ca.vertcat(given["pivot_x0"], given["pivot_y0"])
                      + ca.vertcat(given["pivot_vx0"], given["pivot_vy0"]) * tau + 0.5 * a * tau**2)
        joints.append(JOINTS[j.kind](beam, e, j.at, ground))
    return tuple(joints)


def _forces(scene, beam: BeamModel, e, v, given, Q_elastic):
    """Generalised forces Q and the potential of the constant loads (J); the beam is per unit E
    and the scene's numbers are the entries ``given`` of u (:mod:`ancf_core.model.parameters`)."""
    Q = Q_elastic + given["g"] * ca.DM(beam.gravity_force(1.0))
    if scene.material.damping > 0:
        # the dissipation is that of the strain rate, per unit E and per unit time constant
        Q += given["damping"] * given["E"] * beam.damping_force(e, v, 1.0)
    V_loads = 0
    for k, load in enumerate(scene.loads):
        if load.kind == "force":
            F = ca.vertcat(given[f"load{k}_fx"], given[f"load{k}_fy"])
            r = beam.node_position(e, load.at)
            Q += ca.mtimes(ca.jacobian(r, e).T, F)
            V_loads -= ca.dot(F, r)
        else:
            moment = given[f"load{k}_m"]
            Q += beam.node_moment(e, load.at, moment)
            # -M gamma with gamma from atan2: continuous while |gamma| < pi
            V_loads -= moment * beam.section_angle(e, load.at)
    if "tip_force_x" in given or "tip_force_y" in given:
        F = ca.vertcat(given.get("tip_force_x", 0), given.get("tip_force_y", 0))
        Q += ca.mtimes(ca.jacobian(beam.node_position(e, "tip"), e).T, F)
    if "root_torque" in given:
        Q += beam.node_moment(e, "root", given["root_torque"])
    return Q, V_loads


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
