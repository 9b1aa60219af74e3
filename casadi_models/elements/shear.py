"""The planar shear-deformable ANCF beam element of Omar & Shabana (2001).

Node A at x = 0, node B at x = l, each with e = [r1, r2, r1_x, r2_x, r1_y, r2_y] (eq. 4). The
cross-section vector r_y interpolates linearly along the element, so the cross-section stays
plane but may rotate against the centreline (shear) and stretch (Fig. 8).

Quadrature. In the parameter domain, r_x is of degree 2 in x and 1 in y, r_y of degree 1 in x
and 0 in y; the Green-Lagrange strains are of degree (4, 2) and the energy density of degree
(8, 4) in (x, y). Gauss rules with 5 points along x (exact to degree 9) and 3 points across the
height (exact to degree 5) integrate U exactly for a straight reference; the mass integrand
(degree (6, 2)) is exact too. For a curved reference the J0 terms make the integrand rational
and the rule is then an approximation of the same order.

Law ``"svk_split"`` (a remedy for Poisson locking, docs/theory.md section 14): the Poisson-free
part of the density is integrated with the same 5 x 3 rule, the Poisson part with the 5 points
along x on the centreline (y = 0, weight h: one Gauss point across the height).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from casadi_models.elements.base import ElementType, RefLayout, snap
from casadi_models.material import (energy_density, has_centreline_part, poisson_density,
                                    poisson_free_density)
from casadi_models.quadrature import gauss_legendre
from casadi_models.vocabulary import COORD_NAMES

N_X = 5  # Gauss points along the axis: exact for degree 8 (see module docstring)
N_Y = 3  # Gauss points across the height: exact for degree 4


def shape(x, y, l):
    """Shape matrix S(x, y), 2 x 12 (eq. 5 with ERRATA 1-3), for element length l (m)."""
    xi = x / l
    eta = y / l
    s1 = 1 - 3 * xi**2 + 2 * xi**3
    s2 = xi - 2 * xi**2 + xi**3
    s3 = eta - xi * eta
    s4 = 3 * xi**2 - 2 * xi**3
    s5 = -(xi**2) + xi**3
    s6 = xi * eta
    row = [s1, l * s2, l * s3, s4, l * s5, l * s6]
    z = 0 * x
    top = ca.horzcat(*[v for s in row for v in (s, z)])
    bottom = ca.horzcat(*[v for s in row for v in (z, s)])
    return ca.vertcat(top, bottom)


def volume_rule(e0, l, section):
    """Gauss points (x, y) in the parameter domain and reference volume weights dV (m^3)."""
    xs, wx = gauss_legendre(N_X, 0.0, l)
    ys, wy = gauss_legendre(N_Y, -section.h / 2, section.h / 2)
    X, Y, W = [], [], []
    for x, w1 in zip(xs, wx):
        for y, w2 in zip(ys, wy):
            F0 = _reference_gradient(l, e0, x, y)
            X.append(x)
            Y.append(y)
            W.append(w1 * w2 * section.b * straight_det(F0))
    return np.array(X), np.array(Y), np.array(W)


def centreline_rule(e0, l, section):
    """Points (x, 0) on the centreline and weights b h w_x det J0 (m^3): the N_X-point rule along
    x with one Gauss point (y = 0, weight h) across the height."""
    xs, wx = gauss_legendre(N_X, 0.0, l)
    W = [w * section.b * section.h * straight_det(_reference_gradient(l, e0, x, 0.0))
         for x, w in zip(xs, wx)]
    return xs, np.zeros_like(xs), np.array(W)


def straight_det(F0) -> float:
    """det J0 (-), exactly 1 where the reference is straight (a rotation, to round-off)."""
    return float(snap(np.linalg.det(F0), 1.0))


REF = RefLayout((("G", 4), ("dV", 1)))
"""Per point: G = J0^-1 Q by columns (G11, G21, G12, G22) and the volume weight dV (m^3)."""


def strain_reference(e0, l, section):
    """Per Gauss point [G11, G21, G12, G22, dV]: G = J0^-1 Q maps the parameter gradient to the
    strain in the reference axis frame Q = [t0, n0] (ERRATA 6); G = I for a straight beam.

    The N_X * N_Y points of :func:`volume_rule` come first, then the N_X points of
    :func:`centreline_rule` (read only by laws with a centreline part)."""
    ref = []
    for rule in (volume_rule, centreline_rule):
        for xq, yq, w in zip(*rule(e0, l, section)):
            F0 = _reference_gradient(l, e0, xq, yq)
            t0 = F0[:, 0] / np.linalg.norm(F0[:, 0])
            Q = np.array([[t0[0], -t0[1]], [t0[1], t0[0]]])
            G = snap(np.linalg.solve(F0, Q), np.eye(2))
            ref.extend(REF.pack(G=G.T.ravel(), dV=w))
    return np.array(ref)


def strain_measures(e, ref, l, section):
    """Per Gauss point (dV, (E11, E22, E12)): Green-Lagrange strain in the reference axis frame,
    eqs. 8-10 with J = [r_x r_y] J0^-1 (ERRATA 6); E12 is the tensor shear strain."""
    xs, _ = gauss_legendre(N_X, 0.0, l)
    ys, _ = gauss_legendre(N_Y, -section.h / 2, section.h / 2)
    return _green_lagrange(e, ref, l, [(x, y) for x in xs for y in ys], first=0)


def centreline_measures(e, ref, l, section):
    """Per centreline point (b h w_x det J0, (E11, E22, E12)): the strain at (x, 0), for the
    Poisson part of ``"svk_split"``; its reference data follow the volume points in ``ref``."""
    xs, _ = gauss_legendre(N_X, 0.0, l)
    return _green_lagrange(e, ref, l, [(x, 0.0) for x in xs], first=N_X * N_Y)


def _green_lagrange(e, ref, l, points, first):
    """(weight, (E11, E22, E12)) at parameter points whose reference data start at ``first``."""
    S_fun = SHEAR.shape_functions(l)
    out = []
    for k, (x, y) in enumerate(points):
        q = first + k
        _, S_x, S_y, _ = S_fun(x, y)
        F = ca.horzcat(ca.mtimes(S_x, e), ca.mtimes(S_y, e))
        J = ca.mtimes(F, ca.reshape(REF.read(ref, q, "G"), 2, 2))
        C = ca.mtimes(J.T, J)
        out.append((REF.read(ref, q, "dV"),
                    (0.5 * (C[0, 0] - 1), 0.5 * (C[1, 1] - 1), 0.5 * C[0, 1])))
    return out


def density(measures, section, material):
    """Strain-energy density (J/m^3) of (E11, E22, E12), eqs. 11-14, law by ``material.law``;
    for a split law only its Poisson-free part (the Poisson part is :func:`centreline_density`)."""
    if has_centreline_part(material):
        return poisson_free_density(*measures, material)
    return energy_density(*measures, material)


def centreline_density(measures, section, material):
    """Poisson part (J/m^3) of a split law, evaluated with the centreline strains."""
    E11, E22, _ = measures
    return poisson_density(E11, E22, material)


def material_point(e, x, y, l):
    """Position r = S(x, y) e (m) of the material point (x, y), eq. 3."""
    return ca.mtimes(shape(x, y, l), e)


def section_angle(e_node):
    """Counter-clockwise angle gamma (rad) of a node's cross-section from its r_y (eqs. 21-22).

    gamma = atan2(-r1_y, r2_y): 0 when r_y points along +y, i.e. for a beam along +x. ERRATA 10:
    the printed eq. 23 has the sign of a clockwise angle.
    """
    return ca.atan2(-e_node[4], e_node[5])


def _reference_gradient(l, e0, x, y):
    _, S_x, S_y, _ = SHEAR.shape_values(l, x, y)
    return np.column_stack([S_x @ e0, S_y @ e0])


def clamp_orientation(e_node, t0, n0):
    """t0 . r_y = 0: the cross-section gradient stays normal to the reference axis; the
    centreline slope r_x stays free, so the section may shear."""
    return ca.dot(t0, e_node[4:6])


def clamp_moment(e_node, lam):
    """C3 = f sin(theta0 - gamma), f = |r_y|: the moment is lam dC3/dgamma at gamma = theta0."""
    return -lam * ca.norm_2(e_node[4:6])


SHEAR = ElementType(
    name="shear",
    coord_names=COORD_NAMES["shear"],
    shape=shape,
    volume_rule=volume_rule,
    strain_reference=strain_reference,
    strain_measures=strain_measures,
    density=density,
    material_point=material_point,
    section_angle=section_angle,
    clamp_orientation=clamp_orientation,
    clamp_moment=clamp_moment,
    centreline_measures=centreline_measures,
    centreline_density=centreline_density,
    deformable_section=True,
)
