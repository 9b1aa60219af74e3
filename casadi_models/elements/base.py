"""What every planar ANCF element declares, and the pieces derived from it.

An element has two nodes (x = 0 and x = l); each node carries ``coords_per_node`` nodal
coordinates. Its module supplies the shape matrix S(x, y) (r = S e, eq. 3), the quadrature rule
over its reference volume and its strain energy; mass matrix, gravity force and the symbolic
functions are derived here, identically for every element.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np

from casadi_models.material import has_centreline_part
from casadi_models.section import Section

STRAIGHT_TOL = 1e-12
"""Dimensionless round-off below which a reference quantity takes its straight-beam value."""


def snap(value, exact, tol: float = STRAIGHT_TOL):
    """``exact`` where the dimensionless ``value`` (float or array) is within ``tol`` of it.

    A straight reference has G = J0^-1 Q = I, det J0 = 1, |X_x| = 1 and kappa0 = 0 only to
    round-off (1e-15); snapped, every element of a uniform straight mesh has the same reference
    data, which then fold into the element code as constants (casadi_models/beam.py).
    """
    value = np.asarray(value, float)
    return np.where(np.abs(value - exact) <= tol, exact, value)


@dataclass(frozen=True)
class RefLayout:
    """The reference data an element keeps per quadrature point: named fields of given sizes,
    packed point after point into one flat array (``strain_reference`` writes it, the strain
    measures read it), so no formula indexes it at literal strides."""

    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        """Numbers per point."""
        return sum(n for _, n in self.fields)

    def pack(self, **values) -> list[float]:
        """One point's numbers in field order (each field a number or a sequence of its size)."""
        out: list[float] = []
        for name, n in self.fields:
            value = values[name]
            out.extend([float(value)] if n == 1 else [float(v) for v in value])
        return out

    def read(self, ref, q: int, name: str):
        """Field ``name`` of point ``q`` in ``ref`` (an entry, or a slice for a field of
        several)."""
        offset = q * self.size
        for field_name, n in self.fields:
            if field_name == name:
                return ref[offset] if n == 1 else ref[offset : offset + n]
            offset += n
        raise KeyError(f"no reference field {name!r} in {[f for f, _ in self.fields]}")


@dataclass(frozen=True)
class ElementType:
    """Declared facts and formulas of one planar ANCF element type.

    Attributes
    ----------
    name : str
        Registry name (``"shear"``, ``"cable"``).
    coord_names : tuple of str
        Names of one node's coordinates, in order
        (:data:`casadi_models.vocabulary.COORD_NAMES`).
    shape : callable
        ``shape(x, y, l) -> 2 x n`` casadi expression of the shape matrix S (eq. 5).
    volume_rule : callable
        ``volume_rule(e0, l, section) -> (x, y, dV)``: quadrature points in the element's
        parameter domain and their volume weights (m^3) in the reference configuration ``e0``.
    strain_reference : callable
        ``strain_reference(e0, l, section) -> ndarray``: per-point reference data the strain
        energy needs (J0 terms, weights), computed once from ``e0``.
    strain_measures : callable
        ``strain_measures(e, ref, l, section) -> [(weight, measures), ...]``: the strain
        measures at each quadrature point with its weight (m^3 or m).
    density : callable
        ``density(measures, section, material)``: the energy per weight unit, a quadratic form
        of the measures (J/m^3 or J/m).
    material_point : callable
        ``material_point(e, x, y, l) -> 2x1`` position (m) of the material point (x, y).
    section_angle : callable
        ``section_angle(e_node) -> SX`` counter-clockwise angle (rad) of a node's cross-section.
    clamp_orientation : callable
        ``clamp_orientation(e_node, t0, n0) -> SX``: the constraint (-) a clamp puts on a node's
        orientation, zero when its cross-section keeps the reference axis ``t0`` / normal ``n0``.
    clamp_moment : callable
        ``clamp_moment(e_node, lam) -> SX``: the clamp's counter-clockwise reaction moment (N m)
        from the multiplier ``lam`` of that constraint.
    centreline_measures : callable or None
        ``centreline_measures(e, ref, l, section) -> [(weight, measures), ...]``: strain measures
        at points on the centreline (y = 0) with weights that integrate across the height
        (m^3). Used only by laws with a centreline part (``"svk_split"``); None: the element has
        no such rule and every law integrates with ``strain_measures`` alone.
    centreline_density : callable or None
        ``centreline_density(measures, section, material)``: energy per weight unit (J/m^3) of the
        law's centreline part, a quadratic form of the centreline measures.
    deformable_section : bool
        Whether the cross-section deforms (r_y is a nodal coordinate: stretch outputs exist).
    """

    name: str
    coord_names: tuple[str, ...]
    shape: Callable
    volume_rule: Callable
    strain_reference: Callable
    strain_measures: Callable
    density: Callable
    material_point: Callable
    section_angle: Callable
    clamp_orientation: Callable
    clamp_moment: Callable
    centreline_measures: Callable | None = None
    centreline_density: Callable | None = None
    deformable_section: bool = False

    @property
    def coords_per_node(self) -> int:
        """Nodal coordinates per node."""
        return len(self.coord_names)

    @property
    def n_coords(self) -> int:
        """Nodal coordinates per element (two nodes)."""
        return 2 * self.coords_per_node

    def shape_functions(self, l: float) -> ca.Function:
        """``(x, y) -> (S, dS/dx, dS/dy, d2S/dx2)``, each 2 x n, for element length l (m)."""
        return _shape_functions(self, float(l))

    def shape_values(self, l: float, x: float, y: float) -> tuple[np.ndarray, ...]:
        """(S, dS/dx, dS/dy, d2S/dx2) at the point (x, y) (m) as read-only arrays, for element
        length l (m). Cached: the reference data evaluate the same Gauss points in every
        element (they were 2/3 of building a 12-element shear beam)."""
        return _shape_values(self, float(l), float(x), float(y))

    def reference_nodal(self, position, angle: float) -> np.ndarray:
        """Nodal coordinates of a node of a straight beam at ``position`` (m), axis ``angle``
        (rad)."""
        c, s = np.cos(angle), np.sin(angle)
        values = [position[0], position[1], c, s, -s, c]
        return np.asarray(values[: self.coords_per_node], dtype=float)

    def mass_matrix(self, e0, l: float, section: Section, rho: float) -> np.ndarray:
        """Constant element mass matrix M = int rho S'S dV (kg, kg m, kg m^2 blocks), eq. 7."""
        S_fun = self.shape_functions(l)
        M = np.zeros((self.n_coords, self.n_coords))
        for x, y, dV in zip(*self.volume_rule(np.asarray(e0, float), l, section)):
            S = np.array(S_fun(x, y)[0])
            M += rho * dV * S.T @ S
        return M

    def gravity_force(self, e0, l: float, section: Section, rho: float, g: float) -> np.ndarray:
        """Generalised gravity force int rho S' [0, -g] dV (N, N m), eqs. 18-19."""
        S_fun = self.shape_functions(l)
        Q = np.zeros(self.n_coords)
        for x, y, dV in zip(*self.volume_rule(np.asarray(e0, float), l, section)):
            S = np.array(S_fun(x, y)[0])
            Q += -rho * g * dV * S[1, :]
        return Q

    def quadrature_terms(self, e, ref, l: float, section: Section, material):
        """[(weight, measures, density), ...]: every term of U = sum w density(measures).

        The element's full rule with ``density``; for a law with a centreline part (and an element
        that declares one) also the centreline points with ``centreline_density``.
        """
        terms = [(w, m, self.density) for w, m in self.strain_measures(e, ref, l, section)]
        if self.centreline_measures is not None and has_centreline_part(material):
            terms += [(w, m, self.centreline_density)
                      for w, m in self.centreline_measures(e, ref, l, section)]
        return terms

    def strain_energy(self, e, ref, l: float, section: Section, material):
        """Strain energy U = sum_q w_q density(measures_q(e)) of one element (J)."""
        return sum(w * density(m, section, material)
                   for w, m, density in self.quadrature_terms(e, ref, l, section, material))

    def dissipation(self, e, e_dot, ref, l: float, section: Section, material, beta: float):
        """Rayleigh dissipation function R (W) of Kelvin-Voigt damping with time constant beta (s).

        R = beta sum_q w_q density(d measures_q / dt): the viscous stress is beta times the
        elastic law applied to the strain *rate*, so rigid-body motion dissipates nothing
        (unlike beta K(e) e_dot, which damps a stressed beam's rotation). Q_damping = -dR/de_dot.
        """
        R = 0
        for w, m, density in self.quadrature_terms(e, ref, l, section, material):
            rates = [ca.jtimes(mi, e, e_dot) for mi in m]
            R += w * density(rates, section, material)
        return beta * R

    def energy_function(self, l: float, section: Section, material) -> ca.Function:
        """SX Function ``(e, ref) -> U`` (J) of one element, for mapping over a mesh."""
        e = ca.SX.sym("e", self.n_coords)
        n_ref = len(self.strain_reference(self._straight_e0(l), l, section))
        ref = ca.SX.sym("ref", n_ref)
        U = self.strain_energy(e, ref, l, section, material)
        return ca.Function(f"U_{self.name}", [e, ref], [U], ["e", "ref"], ["U"])

    def _straight_e0(self, l: float) -> np.ndarray:
        return np.concatenate(
            [self.reference_nodal((0.0, 0.0), 0.0), self.reference_nodal((l, 0.0), 0.0)]
        )


@lru_cache(maxsize=4096)
def _shape_values(element: ElementType, l: float, x: float, y: float) -> tuple[np.ndarray, ...]:
    values = tuple(np.array(m) for m in _shape_functions(element, l)(x, y))
    for v in values:
        v.setflags(write=False)
    return values


@lru_cache(maxsize=64)
def _shape_functions(element: ElementType, l: float) -> ca.Function:
    x = ca.SX.sym("x")
    y = ca.SX.sym("y")
    S = element.shape(x, y, l)
    S_x = ca.jacobian(ca.vec(S), x).reshape(S.shape)
    S_y = ca.jacobian(ca.vec(S), y).reshape(S.shape)
    S_xx = ca.jacobian(ca.vec(S_x), x).reshape(S.shape)
    return ca.Function("S", [x, y], [S, S_x, S_y, S_xx], ["x", "y"], ["S", "S_x", "S_y", "S_xx"])
