"""A locking-free planar shear-deformable ANCF element: the paper's kinematics, Reissner's strains.

Kinematics as the shear element (Omar & Shabana 2001, :mod:`casadi_models.elements.shear`): node
A at x = 0, node B at x = l, each with e = [r1, r2, r1_x, r2_x, r1_y, r2_y]; the centreline r(x)
is the cubic Hermite interpolation of r and r_x, the cross-section vector r_y interpolates
linearly. Mass, gravity, loads, joints and outputs are therefore those of the shear element.

Strain energy: a structural (beam-theory) energy per reference length instead of the continuum
energy, after Gerstmayr, Matikainen & Mikkola (Multibody Syst. Dyn. 20 (2008) 359-384, the
geometrically exact element on these coordinates) with the strain interpolation from nodal
values that Nachbagauer, Pechstein, Irschik & Gerstmayr (Multibody Syst. Dyn. 26 (2011) 245-263)
use against shear and thickness locking (docs/theory.md section 16 says what was read)::

    U = 1/2 int_0^l (E A G1^2 + k G A G2^2 + E I K^2) dx + 1/2 (l/2) E A (s_A^2 + s_B^2)

    d  = r_y / |r_y|                    cross-section direction
    G1 = (|r_x|^2 - 1) / 2              axial strain of the centreline (the cable's), 5 Gauss points
    G2 = linear between the nodes' d . r_x     shear strain (Reissner's), from the nodes
    K  = k_c - mean(k_c) + dtheta / l   curvature: its element mean is the cross-sections'
                                        relative rotation dtheta (from the nodes' r_y), its
                                        variation the centreline's, k_c = (r_x x r_xx)/|r_x|^2
    s  = |r_y| - 1 at each node         cross-section stretch, at the nodes only

k = 10 (1 + nu) / (12 + 11 nu) (Cowper's rectangle, 5/6 at nu = 0), G = E / (2 (1 + nu)). The
energy reads r_y at the nodes only (direction and length): the shrinkage of a linearly
interpolated r_y between turned sections, which locks the paper's element
(curvature-thickness locking), stores no energy. The axial strain is the centreline's own
Green-Lagrange strain, as the cable's (so that at large stretch the axial law is the project's
St. Venant-Kirchhoff one), not Reissner's t . r_x - 1 with t normal to the interpolated
section: with the shear strain taken from the nodes, the projection left a wiggle of the
centreline inside an element free of axial energy, which buckled under compression (the
default pendulum's whip at 0.6 s, 12 against 24 elements 0.3 m apart; with the centreline's
strain 4e-4 m). No continuum Poisson coupling exists
(Poisson locking). The shear strain is zero at both nodes in pure bending and interpolated
between them, so a bent slender beam carries no parasitic shear (shear locking). The material
law (``"svk"``, ``"paper"``, ``"svk_split"``) does not enter, as for the cable. Derivation,
quadrature and checks: docs/theory.md, section 16.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from casadi_models.elements import shear
from casadi_models.elements.base import STRAIGHT_TOL, ElementType, RefLayout, snap
from casadi_models.quadrature import gauss_legendre
from casadi_models.vocabulary import COORD_NAMES

N_X = 5  # Gauss points along the axis for G1 and K (rational in x; the cable's rule)
SHEAR_POINTS = 2  # Gauss points for G2^2: exact for the square of a linear interpolant

MEASURES = ("G1", "G2", "K", "s")
"""The strain measures of every point, in this order: axial strain, shear strain, curvature
(1/m) and cross-section stretch (-); a point carries zeros for the measures its rule does not
integrate."""


def shear_correction(nu: float) -> float:
    """Cowper's shear coefficient of a rectangle (-), 10 (1 + nu)/(12 + 11 nu); 5/6 at nu = 0."""
    return 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)


def _points(l: float) -> list[tuple[str, float, float]]:
    """(rule, x (m), weight (m)) of every point: 5 Gauss points for G1 and K, 2 for G2, the two
    nodes (weight l/2 each) for s."""
    xs, wx = gauss_legendre(N_X, 0.0, l)
    xg, wg = gauss_legendre(SHEAR_POINTS, 0.0, l)
    return ([("bending", x, w) for x, w in zip(xs, wx)]
            + [("shear", x, w) for x, w in zip(xg, wg)]
            + [("node", 0.0, l / 2), ("node", l, l / 2)])


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _measures(e, l: float) -> list[tuple]:
    """(G1, G2, K, s) at every point of :func:`_points` for element coordinates e (SX or DM)."""
    S_fun = SHEAR_LOCKING_FREE.shape_functions(l)
    ry_A, ry_B = e[4:6], e[10:12]
    # nodal shear strain: the cross-section direction against the centreline slope
    g2_A = ca.dot(ry_A, e[2:4]) / ca.norm_2(ry_A)
    g2_B = ca.dot(ry_B, e[8:10]) / ca.norm_2(ry_B)
    dtheta = ca.atan2(_cross(ry_A, ry_B), ca.dot(ry_A, ry_B))  # relative rotation, |.| < pi
    bending = []
    for rule, x, w in _points(l):
        if rule != "bending":
            continue
        _, S_x, _, S_xx = S_fun(x, 0.0)
        r_x, r_xx = ca.mtimes(S_x, e), ca.mtimes(S_xx, e)
        rx_sq = ca.dot(r_x, r_x)
        bending.append((w, 0.5 * (rx_sq - 1), _cross(r_x, r_xx) / rx_sq))
    k_mean = sum(w * k for w, _, k in bending) / l  # the same rule as the energy's: var >= 0
    out = [(g1, 0, k - k_mean + dtheta / l, 0) for _, g1, k in bending]
    for rule, x, _ in _points(l):
        if rule == "shear":
            out.append((0, (1 - x / l) * g2_A + (x / l) * g2_B, 0, 0))
        elif rule == "node":
            ry = ry_A if x == 0.0 else ry_B
            out.append((0, 0, 0, ca.norm_2(ry) - 1))
    return out


REF = RefLayout((("w", 1), ("m0", len(MEASURES))))
"""Per point: weight w (m, the reference arc length it stands for) and the reference values of
the measures (G1, G2, K, s), subtracted so that the reference configuration is stress-free."""


def strain_reference(e0, l, section):
    """Per point [w (m), G1_0, G2_0, K_0 (1/m), s_0] of the reference configuration ``e0``.

    The weights carry |X_x|, the reference arc length per unit x; for a straight reference
    |X_x| = 1 and every reference measure is 0 (snapped, so that they fold into constants). A
    curved reference is stress-free through the subtraction; its strains are then differences
    of the measures (per unit x), which agree with strains relative to the curved reference to
    first order (``Mesh`` builds straight references only)."""
    e0 = np.asarray(e0, float)
    ref = []
    for (rule, x, w), m0 in zip(_points(l), _measures(ca.DM(e0), l)):
        _, S_x, _, _ = SHEAR_LOCKING_FREE.shape_values(l, x, 0.0)
        stretch = float(snap(np.linalg.norm(S_x @ e0), 1.0))
        values = [float(ca.DM(v)) for v in m0]
        values[2] *= l  # snap K l, a dimensionless number
        values = [float(v) if abs(v) > STRAIGHT_TOL else 0.0 for v in values]
        values[2] /= l
        ref.extend(REF.pack(w=w * stretch, m0=values))
    return np.array(ref)


def strain_measures(e, ref, l, section):
    """Per point (w, (G1, G2, K, s) - reference values): the structural strains of the module
    docstring, each point carrying zeros for the measures its rule does not integrate."""
    out = []
    for q, m in enumerate(_measures(e, l)):
        m0 = REF.read(ref, q, "m0")
        out.append((REF.read(ref, q, "w"),
                    tuple(mi - m0[i] if not _is_zero(mi) else 0 for i, mi in enumerate(m))))
    return out


def _is_zero(value) -> bool:
    return isinstance(value, (int, float)) and value == 0


def density(measures, section, material):
    """Energy per reference length (J/m): 1/2 (E A G1^2 + k G A G2^2 + E I K^2 + E A s^2)."""
    G1, G2, K, s = measures
    A, I = section.area, section.second_moment
    k = shear_correction(material.nu)
    G = material.E / (2.0 * (1.0 + material.nu))
    return 0.5 * (material.E * A * (G1**2 + s**2) + k * G * A * G2**2 + material.E * I * K**2)


SHEAR_LOCKING_FREE = ElementType(
    name="shear_locking_free",
    coord_names=COORD_NAMES["shear_locking_free"],
    shape=shear.shape,
    volume_rule=shear.volume_rule,
    strain_reference=strain_reference,
    strain_measures=strain_measures,
    density=density,
    material_point=shear.material_point,
    section_angle=shear.section_angle,
    clamp_orientation=shear.clamp_orientation,
    clamp_moment=shear.clamp_moment,
    deformable_section=True,
)
