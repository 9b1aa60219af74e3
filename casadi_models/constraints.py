"""Holonomic joint constraints C(e, t) = 0 and the reactions they carry.

With M e'' = Q + C_e' lambda, a constraint written as C = r_node - r_ground has multipliers equal
to the force (N) the ground exerts on the beam at the node. ``crank`` is rheonomic (C depends on
t): its C_t and C_tt enter the DAE forms through :meth:`MechanicalSystem.constraint_derivatives`.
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
        ``"pin"``, ``"clamp"``, ``"crank"`` or ``"slider"``.
    node : int
        Index of the constrained node.
    C : casadi.MX
        Constraint residuals (m), zero when satisfied.
    arm : casadi.MX or None
        Crank only: the vector from the crank centre to its tip (m), an expression of t.
    """

    kind: str
    node: int
    C: ca.MX
    arm: ca.MX | None = None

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
    orientation = beam.mesh.element.clamp_orientation(beam.node_coordinates(e, p.node), t0, n0)
    return Constraint("clamp", p.node, ca.vertcat(p.C, orientation))


def clamp_moment(beam: BeamModel, e, node, lam_orientation):
    """Reaction moment (N m, counter-clockwise) of a clamp from its orientation multiplier.

    The orientation constraint is C3 = f sin(theta0 - gamma) (shear) or f sin(gamma - theta0)
    (cable), f the length of r_y or r_x; the moment is lambda3 dC3/dgamma at gamma = theta0.
    """
    coords = beam.node_coordinates(e, beam.mesh.node_index(node))
    return beam.mesh.element.clamp_moment(coords, lam_orientation)


def crank_angle(t, theta0: float, speed: float, ramp_time: float):
    """Prescribed crank angle theta(t) (rad): a (1 - cos) start-up from rest to ``speed``.

    omega(t) = speed/2 (1 - cos(pi t/T)) for t < T and ``speed`` (rad/s) after, T = ``ramp_time``
    (s) > 0; so theta(t) = theta0 + speed/2 (t - T/pi sin(pi t/T)), then theta0 + speed (t - T/2).
    theta, omega and theta'' = speed pi/(2T) sin(pi t/T) are continuous (theta'' = 0 at 0 and T):
    the crank starts from rest, so a beam at rest is a consistent initial state, and the
    acceleration-level constraint has no jump.
    """
    T = ramp_time
    ramp = theta0 + 0.5 * speed * (t - T / np.pi * ca.sin(np.pi * t / T))
    steady = theta0 + speed * (t - 0.5 * T)
    return ca.if_else(t < T, ramp, steady)


def crank(beam: BeamModel, e, node, t, center, length: float, speed: float,
          ramp_time: float) -> Constraint:
    """Node pinned to the tip of a rigid, massless crank turning about ``center`` (m).

    C = r_node(e) - center - a (cos theta(t), sin theta(t)), a = ``length`` (m), theta from
    :func:`crank_angle`, starting at the angle of the node's reference position seen from the
    centre (which must lie ``length`` from it). The multipliers are the crank's force on the
    beam (N). Raises ValueError when the node's reference position is not at the crank tip.
    """
    i = beam.mesh.node_index(node)
    offset = beam.e0[beam.mesh.node_dofs(i)[:2]] - np.asarray(center, float)
    if not np.isclose(np.hypot(*offset), length, rtol=1e-9, atol=0.0):
        raise ValueError(f"node {i} lies {np.hypot(*offset)!r} m from the crank centre "
                         f"{tuple(center)!r}, not the crank length {length!r} m")
    theta = crank_angle(t, float(np.arctan2(offset[1], offset[0])), speed, ramp_time)
    arm = length * ca.vertcat(ca.cos(theta), ca.sin(theta))
    C = beam.node_position(e, i) - ca.DM(list(center)) - arm
    return Constraint("crank", i, C, arm)


def crank_torque(arm, lam):
    """Counter-clockwise torque (N m) that drives a massless crank with tip force ``lam`` (N).

    The beam pushes on the crank tip with -lam; the crank is in moment balance, so the drive
    supplies arm x lam, and its power (arm x lam) omega equals lam . r_tip', the power fed into
    the beam.
    """
    return arm[0] * lam[1] - arm[1] * lam[0]


def slider(beam: BeamModel, e, node, direction) -> Constraint:
    """Node slides on the fixed line through its reference position along ``direction``.

    C = n . (r_node(e) - r_node0) with n the unit normal, ``direction`` turned by +90 degrees.
    The multiplier lambda is the normal force (N): the guide pushes on the beam with lambda n.
    """
    i = beam.mesh.node_index(node)
    n = slider_normal(direction)
    r0 = beam.e0[beam.mesh.node_dofs(i)[:2]]
    C = ca.dot(ca.DM(n), beam.node_position(e, i) - ca.DM(r0))
    return Constraint("slider", i, C)


def slider_normal(direction) -> np.ndarray:
    """Unit normal (-) of a slider's line: ``direction`` turned counter-clockwise by 90 degrees."""
    d = np.asarray(direction, float)
    norm = np.hypot(*d)
    if not norm > 0:
        raise ValueError(f"direction={tuple(direction)!r} must not be the zero vector")
    return np.array([-d[1], d[0]]) / norm


JOINTS = {"pin": pin, "clamp": clamp}
"""Joints to a fixed (or input-driven) ground point: (beam, e, node, ground) -> Constraint."""
