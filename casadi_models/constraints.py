"""Holonomic joint constraints C(e, t) = 0 and the reactions they carry.

With M e'' = Q + C_e' lambda, a constraint written as C = r_node - r_ground has multipliers equal
to the force (N) the ground exerts on the beam at the node.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models.beam import BeamModel


@dataclass(frozen=True)
class Constraint:
    """A block of constraint equations.

    Attributes
    ----------
    kind : str
        ``"pin"`` or ``"clamp"``.
    node : int
        Index of the constrained node.
    C : casadi.MX
        Constraint residuals (m), zero when satisfied.
    """

    kind: str
    node: int
    C: ca.MX

    @property
    def size(self) -> int:
        """Number of equations."""
        return self.C.numel()


def pin(beam: BeamModel, e, node, ground=None) -> Constraint:
    """Pin joint: the node's position equals ``ground`` (m; default its reference position).

    C = r_node(e) - r_ground; the two multipliers are the ground's force on the beam (N).
    """
    i = beam.mesh.node_index(node)
    if ground is None:
        ground = beam.e0[beam.mesh.node_dofs(i)[:2]]
    return Constraint("pin", i, beam.node_position(e, i) - ground)


def clamp(beam: BeamModel, e, node, ground=None) -> Constraint:
    """Clamp: pin plus a fixed cross-section orientation (the node's reference orientation).

    Shear element: t0 . r_y = 0 (the cross-section vector stays along the reference normal, it
    may still stretch, and the centreline slope r_x stays free so the section may shear).
    Cable element: n0 . r_x = 0 (the tangent stays along the reference axis).
    t0, n0 are the reference axis and normal directions at the node.
    """
    p = pin(beam, e, node, ground)
    angle = float(beam.mesh.angle)
    t0 = ca.DM([np.cos(angle), np.sin(angle)])
    n0 = ca.DM([-np.sin(angle), np.cos(angle)])
    coords = beam.node_coordinates(e, p.node)
    if beam.mesh.element.name == "shear":
        orientation = ca.dot(t0, coords[4:6])
    else:
        orientation = ca.dot(n0, coords[2:4])
    return Constraint("clamp", p.node, ca.vertcat(p.C, orientation))


def clamp_moment(beam: BeamModel, e, node, lam_orientation):
    """Reaction moment (N m, counter-clockwise) of a clamp from its orientation multiplier.

    The orientation constraint is C3 = f sin(theta0 - gamma) (shear) or f sin(gamma - theta0)
    (cable), f the length of r_y or r_x; the moment is lambda3 dC3/dgamma at gamma = theta0.
    """
    coords = beam.node_coordinates(e, beam.mesh.node_index(node))
    if beam.mesh.element.name == "shear":
        return -lam_orientation * ca.norm_2(coords[4:6])
    return lam_orientation * ca.norm_2(coords[2:4])


JOINTS = {"pin": pin, "clamp": clamp}
