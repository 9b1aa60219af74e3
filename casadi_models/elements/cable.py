"""The planar Euler-Bernoulli ANCF cable element (Berzeri & Shabana 2000, ref. [9] of the paper).

Node A at x = 0, node B at x = l, each with e = [r1, r2, r1_x, r2_x]; the centreline is the cubic
Hermite interpolation r(x) = S(x) e. The cross-section stays rigid and normal to the centreline.

Strain energy (Berzeri & Shabana 2000, the continuum-mechanics axial strain with the exact
Frenet curvature; also Gerstmayr & Shabana 2006):

    U = 1/2 int_0^l (E A eps^2 + E I (kappa - kappa0)^2) |X_x| dx,
    eps   = 1/2 (r_x . r_x / |X_x|^2 - 1)          (Green-Lagrange axial strain),
    kappa = (r_x x r_xx) / |r_x|^3                   (signed curvature, + counter-clockwise).

Quadrature: 5 Gauss points along x. eps^2 is a polynomial of degree 8 (exact with 5 points);
kappa^2 is rational, and 5 points integrate its degree-6 numerator exactly for a straight
configuration, where |r_x| = 1.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from casadi_models.elements.base import STRAIGHT_TOL, ElementType, RefLayout, snap
from casadi_models.quadrature import gauss_legendre
from casadi_models.vocabulary import COORD_NAMES

N_X = 5  # Gauss points along the axis (see module docstring)


def shape(x, y, l):
    """Cubic Hermite shape matrix S(x), 2 x 8, for element length l (m); y is not used."""
    xi = x / l
    s1 = 1 - 3 * xi**2 + 2 * xi**3
    s2 = xi - 2 * xi**2 + xi**3
    s3 = 3 * xi**2 - 2 * xi**3
    s4 = -(xi**2) + xi**3
    row = [s1, l * s2, s3, l * s4]
    z = 0 * x + 0 * y
    top = ca.horzcat(*[v for s in row for v in (s, z)])
    bottom = ca.horzcat(*[v for s in row for v in (z, s)])
    return ca.vertcat(top, bottom)


def volume_rule(e0, l, section):
    """Gauss points along the centreline (y = 0) and volume weights A |X_x| dx (m^3)."""
    xs, wx = gauss_legendre(N_X, 0.0, l)
    S_fun = CABLE.shape_functions(l)
    dV = [w * section.area * np.linalg.norm(np.array(S_fun(x, 0.0)[1]) @ e0)
          for x, w in zip(xs, wx)]
    return xs, np.zeros_like(xs), np.array(dV)


REF = RefLayout((("ds", 1), ("norm0_sq", 1), ("kappa0", 1)))
"""Per point: |X_x| dx (m), |X_x|^2 (-) and the reference curvature kappa0 (1/m)."""


def strain_reference(e0, l, section):
    """Per Gauss point [|X_x| dx (m), |X_x|^2, kappa0 (1/m)] of the reference configuration."""
    xs, wx = gauss_legendre(N_X, 0.0, l)
    ref = []
    for x, w in zip(xs, wx):
        _, S_x, _, S_xx = CABLE.shape_values(l, x, 0.0)
        X_x = S_x @ e0
        X_xx = S_xx @ e0
        norm = float(snap(np.linalg.norm(X_x), 1.0))
        kappa0 = (X_x[0] * X_xx[1] - X_x[1] * X_xx[0]) / norm**3
        ref.extend(REF.pack(ds=w * norm, norm0_sq=norm**2,
                            kappa0=kappa0 if abs(kappa0 * l) > STRAIGHT_TOL else 0.0))
    return np.array(ref)


def strain_measures(e, ref, l, section):
    """Per Gauss point (|X_x| dx, (eps, kappa - kappa0)): axial strain and curvature change."""
    S_fun = CABLE.shape_functions(l)
    xs, _ = gauss_legendre(N_X, 0.0, l)
    points = []
    for q, x in enumerate(xs):
        _, S_x, _, S_xx = S_fun(x, 0.0)
        r_x = ca.mtimes(S_x, e)
        r_xx = ca.mtimes(S_xx, e)
        ds, norm0_sq, kappa0 = (REF.read(ref, q, name) for name in ("ds", "norm0_sq", "kappa0"))
        rx_sq = ca.dot(r_x, r_x)
        eps = 0.5 * (rx_sq / norm0_sq - 1)
        # |r_x|^3 as rx_sq sqrt(rx_sq): rx_sq**1.5 compiles to pow(), 12 % of a 48-element
        # run's CPU (perf), where sqrt is one instruction
        kappa = (r_x[0] * r_xx[1] - r_x[1] * r_xx[0]) / (rx_sq * ca.sqrt(rx_sq))
        points.append((ds, (eps, kappa - kappa0)))
    return points


def density(measures, section, material):
    """Energy per reference length (J/m): 1/2 (E A eps^2 + E I (kappa - kappa0)^2)."""
    eps, dkappa = measures
    return 0.5 * material.E * (section.area * eps**2 + section.second_moment * dkappa**2)


def material_point(e, x, y, l):
    """Position (m) of the point at height y on the rigid normal cross-section through r(x).

    ``x`` and ``y`` are numbers (m); the position is nonlinear in e when y != 0.
    """
    S, S_x, _, _ = CABLE.shape_functions(l)(x, 0.0)
    r = ca.mtimes(S, e)
    t = ca.mtimes(S_x, e)
    n = ca.vertcat(-t[1], t[0]) / ca.norm_2(t)
    return r + y * n


def section_angle(e_node):
    """Counter-clockwise angle (rad) of a node's cross-section: that of its tangent r_x."""
    return ca.atan2(e_node[3], e_node[2])


def clamp_orientation(e_node, t0, n0):
    """n0 . r_x = 0: the tangent stays along the reference axis."""
    return ca.dot(n0, e_node[2:4])


def clamp_moment(e_node, lam):
    """C3 = f sin(gamma - theta0), f = |r_x|: the moment is lam dC3/dgamma at gamma = theta0."""
    return lam * ca.norm_2(e_node[2:4])


CABLE = ElementType(
    name="cable",
    coord_names=COORD_NAMES["cable"],
    shape=shape,
    volume_rule=volume_rule,
    strain_reference=strain_reference,
    strain_measures=strain_measures,
    density=density,
    material_point=material_point,
    section_angle=section_angle,
    clamp_orientation=clamp_orientation,
    clamp_moment=clamp_moment,
)
