"""The output table: each output's name, unit, description and expression, defined together.

One table drives ``results.csv``, the compiled outputs' function, the FMU's output variables and
the docs' output table (:func:`markdown_table`). Only the outputs a scene can produce are built:
reactions exist per joint, the constraint residual with joints only, stretch outputs for the
material points the scene requests (``ry_norm_<x>mm``), ``midspan_deflection`` only when asked
for. Names depend on the scene only, never on a built model, so the table is read before any
model exists. The inputs' names and the stretch columns' names are the scene's
(:mod:`ancf_core.scene.names`): the scene's checks read them without this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

# INPUTS and ry_norm_name are the scene's names, re-exported with the expressions built on them
from ancf_core.scene.names import INPUTS, Quantity, ry_norm_name  # noqa: F401

# casadi and the constraints are imported inside the expressions: the table of a scene is read
# (its names, units) without importing casadi.


@dataclass(frozen=True)
class OutputSymbols:
    """What the output expressions are written in (casadi MX).

    Attributes
    ----------
    beam : BeamModel
        The assembled beam (per unit Young's modulus).
    e, v : MX
        Nodal coordinates (m, -) and their velocities.
    lam : tuple of MX
        Lagrange multipliers of each joint, in scene order.
    joints : tuple of Constraint
        The built joints, in scene order.
    T, U, V : MX
        Kinetic, strain and potential energy (J).
    C : MX
        Constraint residuals (m).
    """

    beam: Any
    e: Any
    v: Any
    lam: tuple
    joints: tuple
    T: Any
    U: Any
    V: Any
    C: Any


Value = Callable[[OutputSymbols], Any]


@dataclass(frozen=True)
class OutputDef(Quantity):
    """One output column: a :class:`ancf_core.scene.names.Quantity` (name, unit, description)
    with its expression.

    Attributes
    ----------
    value : callable or None
        ``value(symbols) -> MX``: the output's expression in :class:`OutputSymbols`; None for
        ``time``.
    """

    value: Value | None = field(default=None, compare=False, repr=False)


def _tip(symbol: str, axis: int) -> Value:
    return lambda s: s.beam.node_position(getattr(s, symbol), "tip")[axis]


TIME = OutputDef("time", "s", "simulation time")
BASE_OUTPUTS = (
    OutputDef("tip_x", "m", "x position of the tip node", _tip("e", 0)),
    OutputDef("tip_y", "m", "y position of the tip node", _tip("e", 1)),
    OutputDef("tip_vx", "m/s", "x velocity of the tip node", _tip("v", 0)),
    OutputDef("tip_vy", "m/s", "y velocity of the tip node", _tip("v", 1)),
)
ENERGY_OUTPUTS = (
    OutputDef("energy_kinetic", "J", "kinetic energy T = 1/2 e_dot' M e_dot", lambda s: s.T),
    OutputDef("energy_strain", "J", "strain energy U", lambda s: s.U),
    OutputDef("energy_potential", "J", "potential of gravity (zero at y = 0) and of constant loads",
              lambda s: s.V),
    OutputDef("energy_total", "J", "T + U + V (constant for a conservative scene)",
              lambda s: s.T + s.U + s.V),
)


def _largest_residual(s: OutputSymbols):
    import casadi as ca
    return ca.mmax(ca.fabs(s.C))


RESIDUAL_OUTPUT = OutputDef(
    "constraint_residual", "m", "largest absolute constraint residual |C(e, t)|",
    _largest_residual,
)
MIDSPAN_OUTPUT = OutputDef(
    "midspan_deflection", "m", "deflection of the centreline mid-point from the root-tip chord, "
    "perpendicular to it, positive to the left seen from root to tip",
    lambda s: s.beam.midspan_deflection(s.e),
)



def output_table(scene) -> tuple[OutputDef, ...]:
    """The output columns of ``scene``, ``time`` first (no model is built).

    Reactions come per joint (a suffix ``_<node>`` when a kind occurs twice), the constraint
    residual only with joints, ``ry_norm_<x>mm`` only for the requested material points.
    """
    defs = [TIME, *BASE_OUTPUTS]
    kinds = [j.kind for j in scene.joints]
    for i, j in enumerate(scene.joints):
        node = scene.node_index(j.at)
        suffix = "" if kinds.count(j.kind) == 1 else f"_{node}"
        defs.extend(reaction_outputs(i, j, node, suffix))
    defs.extend(ENERGY_OUTPUTS)
    if scene.joints:
        defs.append(RESIDUAL_OUTPUT)
    defs.extend(ry_norm_output(x) for x in scene.outputs.ry_norm_at)
    if scene.outputs.midspan_deflection:
        defs.append(MIDSPAN_OUTPUT)
    return tuple(defs)


def output_expressions(defs: tuple[OutputDef, ...], symbols: OutputSymbols) -> list:
    """The expressions of ``defs`` after ``time``, in their order."""
    return [d.value(symbols) for d in defs if d.value is not None]


def reaction_outputs(index: int, joint, node: int, suffix: str) -> tuple[OutputDef, ...]:
    """Reaction columns of the scene's joint ``index`` (its spec ``joint``, at ``node``): the
    force (N) and moment (N m) the ground exerts on the beam.

    For a crank the force is the crank's on the beam and ``crank_m`` the torque that drives the
    (massless) crank; for a slider the force is the guide's normal force.
    """
    kind = joint.kind
    where = f"{kind} at node {node}"
    by = {"crank": "the crank", "slider": "the guide (normal to its line)"}.get(kind, "the ground")
    if kind == "slider":
        fx, fy = (lambda s: _slider_force(s, index, joint.direction, 0),
                  lambda s: _slider_force(s, index, joint.direction, 1))
    else:
        fx, fy = (lambda s: s.lam[index][0]), (lambda s: s.lam[index][1])
    defs = [
        OutputDef(f"{kind}{suffix}_fx", "N", f"x force of {by} on the beam, {where}", fx),
        OutputDef(f"{kind}{suffix}_fy", "N", f"y force of {by} on the beam, {where}", fy),
    ]
    if kind == "clamp":
        defs.append(OutputDef(
            f"clamp{suffix}_m", "N.m", f"counter-clockwise moment of the ground, {where}",
            lambda s: _clamp_moment(s, index, node)))
    if kind == "crank":
        defs.append(OutputDef(
            f"crank{suffix}_m", "N.m",
            f"counter-clockwise torque driving the massless crank, {where}",
            lambda s: _crank_torque(s, index)))
    return tuple(defs)


def _slider_force(s: OutputSymbols, index: int, direction, axis: int):
    from casadi_models.constraints import slider_normal
    return s.lam[index][0] * float(slider_normal(direction)[axis])


def _clamp_moment(s: OutputSymbols, index: int, node: int):
    from casadi_models.constraints import clamp_moment
    return clamp_moment(s.beam, s.e, node, s.lam[index][2])


def _crank_torque(s: OutputSymbols, index: int):
    from casadi_models.constraints import crank_torque
    return crank_torque(s.joints[index].arm, s.lam[index][0:2])


def ry_norm_output(x: float) -> OutputDef:
    """Cross-section stretch |r_y| (-) at the centreline point x (m) from the root (Fig. 8)."""
    return OutputDef(ry_norm_name(x), "1",
                     f"norm of the cross-section vector r_y at x = {x:g} m from the root "
                     "(1 = unstretched)",
                     lambda s: s.beam.section_stretch(s.e, x))


def markdown_table(defs: tuple[OutputDef, ...]) -> str:
    """``defs`` as a Markdown table (name, unit, description), for the docs."""
    rows = ["| name | unit | description |", "|---|---|---|"]
    escaped = [d.description.replace("|", "\\|") for d in defs]  # a | would end the cell
    rows += [f"| `{d.name}` | {d.unit} | {text} |" for d, text in zip(defs, escaped)]
    return "\n".join(rows)
