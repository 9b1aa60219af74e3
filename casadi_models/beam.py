"""The assembled beam: constant mass matrix, energies and generalised forces of a whole mesh.

Element formulas are built once as SX Functions and mapped over the elements, so the symbolic
graph of an n-element beam has the same size for every n; element vectors are gathered from and
scattered into the global coordinates with constant index maps.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from casadi_models.linear_maps import constant_times
from casadi_models.material import Material
from casadi_models.mesh import Mesh
from casadi_models.section import Section


@dataclass(frozen=True)
class BeamModel:
    """Symbolic model of one beam. Build it with :func:`build_beam`.

    Methods take casadi expressions (MX, SX or DM) of the global nodal coordinates ``e`` (m, -)
    and return expressions; :meth:`functions` packs the main ones as ``casadi.Function``.

    Attributes
    ----------
    mesh, section, material
        The description the model was built from.
    e0 : numpy.ndarray
        Reference (stress-free) nodal coordinates.
    M : casadi.DM
        Constant, sparse, symmetric positive definite mass matrix (eq. 7, assembled).
    q_gravity_unit : numpy.ndarray
        Generalised gravity force for g = 1 m/s^2 along -y (eq. 19, assembled); scales with g.
    """

    mesh: Mesh
    section: Section
    material: Material
    e0: np.ndarray
    M: ca.DM
    q_gravity_unit: np.ndarray
    _U_map: ca.Function
    _Q_elastic: ca.Function
    _ref: ca.DM
    _ref_all: ca.DM
    _gather: np.ndarray
    _scatter: ca.DM

    @property
    def n(self) -> int:
        """Number of global nodal coordinates."""
        return self.mesh.n_coords

    def element_coordinates(self, e):
        """(n_el_coords, n_elements) matrix of the element coordinate vectors."""
        return ca.reshape(e[self._gather.ravel().tolist()], self.mesh.element.n_coords,
                          self.mesh.n_elements)

    def strain_energy(self, e):
        """Total strain energy U(e) (J), eq. 14 summed over the elements."""
        return ca.sum2(self._U_map(self.element_coordinates(e), self._ref))

    def elastic_force(self, e):
        """Generalised elastic force Q_elastic = -dU/de (N, N m); ERRATA 9: it opposes motion."""
        return self._Q_elastic(e)

    def damping_force(self, e, e_dot, beta: float):
        """Kelvin-Voigt material damping force -dR/de_dot (N, N m), time constant beta (s).

        Built on demand (only scenes with damping pay for it); see
        :meth:`ElementType.dissipation`. Zero for rigid-body velocities.
        """
        element, l = self.mesh.element, self.mesh.element_length
        p = element.n_coords
        e_el, v_el = ca.SX.sym("e", p), ca.SX.sym("v", p)
        ref = ca.SX.sym("ref", self._ref_all.size1())
        R = element.dissipation(e_el, v_el, ref, l, self.section, self.material, beta)
        dR = ca.Function(f"dR_{element.name}", [e_el, v_el, ref], [ca.gradient(R, v_el)])
        grads = dR.map(self.mesh.n_elements)(
            self.element_coordinates(e), self.element_coordinates(e_dot), self._ref_all)
        return -constant_times(self._scatter, ca.vec(grads))

    def kinetic_energy(self, e_dot):
        """Kinetic energy T = 1/2 e_dot' M e_dot (J), eq. 6."""
        return 0.5 * ca.dot(e_dot, constant_times(self.M, e_dot))

    def gravity_force(self, g: float) -> np.ndarray:
        """Generalised force of gravity g (m/s^2) acting along -y (N, N m), eq. 19."""
        return g * self.q_gravity_unit

    def gravity_potential(self, e, g: float):
        """Gravity potential V = int rho g r2 dV = -Q_gravity' e (J), zero at y = 0 (eq. 26)."""
        return -ca.dot(ca.DM(self.gravity_force(g)), e)

    def node_position(self, e, node):
        """Position r (m) of ``node`` (name or index)."""
        return e[self.mesh.node_dofs(node)[:2].tolist()]

    def node_coordinates(self, e, node):
        """All nodal coordinates of ``node``."""
        return e[self.mesh.node_dofs(node).tolist()]

    def material_point(self, e, element: int, x: float, y: float):
        """Position (m) of the material point (x, y) of ``element`` (x in [0, l], y across)."""
        e_el = e[self._gather[element].tolist()]
        return self.mesh.element.material_point(e_el, x, y, self.mesh.element_length)

    def point_force(self, e, element: int, x: float, y: float, F):
        """Generalised force (N, N m) of a force F (N, global axes) at a material point (eq. 17)."""
        r = self.material_point(e, element, x, y)
        return ca.mtimes(ca.jacobian(r, e).T, F)

    def section_angle(self, e, node):
        """Counter-clockwise angle (rad) of the cross-section at ``node`` (eqs. 21-22)."""
        return self.mesh.element.section_angle(self.node_coordinates(e, node))

    def node_moment(self, e, node, moment):
        """Generalised force of a moment (N m, counter-clockwise positive) on a node's
        cross-section.

        Q_M = M d gamma / d e (eqs. 20-24, ERRATA 10-11), by exact differentiation of gamma(e).
        """
        return moment * ca.gradient(self.section_angle(e, node), e)

    def section_stretch(self, e, s: float):
        """||r_y|| (-) at the centreline point at arc length ``s`` (m) of the reference from the
        root: the cross-section stretch of Fig. 8, interpolated by the element's shape functions
        between nodes (elements with a deformable cross-section only)."""
        element = self.mesh.element
        if not element.deformable_section:
            raise ValueError(f"section stretch needs an element with a deformable cross-section; "
                             f"element={element.name!r} keeps the cross-section rigid")
        k, x = self.mesh.locate(s)
        S_y = element.shape_values(self.mesh.element_length, x, 0.0)[2]
        return ca.norm_2(ca.mtimes(ca.DM(S_y), e[self._gather[k].tolist()]))

    def largest_strain(self, e: np.ndarray, points: int = 5) -> tuple[float, float]:
        """(strain, s): the largest engineering strain (-) on the centreline of configuration
        ``e`` and the arc length s (m) of the reference where it occurs, sampled at ``points``
        per element (ends included). At each point the strain is the largest of the axial
        stretch |r_x| - 1 plus or minus the outer fibre's bending strain kappa h / 2 (kappa =
        r_x x r_xx / |r_x|^3) and, for a deformable section, |r_y| - 1."""
        mesh, l, h = self.mesh, self.mesh.element_length, self.section.h
        e = np.asarray(e, float)
        best = (0.0, 0.0)
        for k in range(mesh.n_elements):
            e_el = e[self._gather[k]]
            for x in np.linspace(0.0, l, points):
                _, S_x, S_y, S_xx = mesh.element.shape_values(l, float(x), 0.0)
                r_x, r_xx = S_x @ e_el, S_xx @ e_el
                stretch = float(np.hypot(*r_x))
                kappa = float(r_x[0] * r_xx[1] - r_x[1] * r_xx[0]) / stretch**3
                strain = abs(stretch - 1.0) + abs(kappa) * h / 2
                if mesh.element.deformable_section:
                    strain = max(strain, abs(float(np.hypot(*(S_y @ e_el))) - 1.0))
                if strain > best[0]:
                    best = (strain, k * l + float(x))
        return best

    def midspan_deflection(self, e):
        """Deflection (m) of the centreline mid-point from the root-tip chord, across the chord.

        w = (c x (r(L/2) - r_root)) / |c|, c = r_tip - r_root: positive to the left of the chord
        seen from root to tip. r(L/2) is the centreline point at arc length L/2 of the
        reference, interpolated by the element's shape functions when no node lies there.
        """
        k, x = self.mesh.locate(0.5 * self.mesh.length)
        r_root, r_tip = self.node_position(e, "root"), self.node_position(e, "tip")
        c, d = r_tip - r_root, self.material_point(e, k, x, 0.0) - r_root
        return (c[0] * d[1] - c[1] * d[0]) / ca.norm_2(c)

    def functions(self) -> dict[str, ca.Function]:
        """The model as casadi Functions: U, Q_elastic, T, tip_position, tip_velocity (SI units)."""
        e = ca.MX.sym("e", self.n)
        v = ca.MX.sym("v", self.n)
        return {
            "U": ca.Function("U", [e], [self.strain_energy(e)], ["e"], ["U"]),
            "Q_elastic": ca.Function("Q_elastic", [e], [self.elastic_force(e)], ["e"], ["Q"]),
            "T": ca.Function("T", [v], [self.kinetic_energy(v)], ["e_dot"], ["T"]),
            "tip_position": ca.Function("tip_position", [e], [self.node_position(e, "tip")],
                                        ["e"], ["r"]),
            "tip_velocity": ca.Function("tip_velocity", [v], [self.node_position(v, "tip")],
                                        ["e_dot"], ["v"]),
        }


def build_beam(mesh: Mesh, section: Section, material: Material) -> BeamModel:
    """Assemble the symbolic model of a beam (mesh, rectangular section, material)."""
    element = mesh.element
    l = mesh.element_length
    e0 = mesh.reference_coordinates()
    dofs = mesh.element_dofs()
    n_el, p = dofs.shape

    e_el = ca.SX.sym("e", p)
    ref_all = np.column_stack([element.strain_reference(e0[d], l, section) for d in dofs])
    U_el, ref = _fold_reference(element.energy_function(l, section, material), ref_all)
    ref_sym = ca.SX.sym("ref", ref.shape[0])
    grad_el = ca.Function(
        f"dU_{element.name}", [e_el, ref_sym], [ca.gradient(U_el(e_el, ref_sym), e_el)]
    )

    rows, cols, vals = [], [], []
    q_unit = np.zeros(mesh.n_coords)
    for d in dofs:
        Me = element.mass_matrix(e0[d], l, section, material.rho)
        r, c = np.meshgrid(d, d, indexing="ij")
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(Me.ravel())
        q_unit[d] += element.gravity_force(e0[d], l, section, material.rho, 1.0)
    M = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(mesh.n_coords, mesh.n_coords),
    ).tocsc()
    M = _without_round_off(M)

    # column k p + i of the element vectors, stacked, adds into global coordinate dofs[k, i]
    scatter = _to_dm(sp.csc_matrix(
        (np.ones(n_el * p), (dofs.ravel(), np.arange(n_el * p))), shape=(mesh.n_coords, n_el * p)
    ))
    return BeamModel(
        mesh=mesh,
        section=section,
        material=material,
        e0=e0,
        M=_to_dm(M),
        q_gravity_unit=q_unit,
        _U_map=U_el.map(n_el),
        _ref_all=ca.DM(ref_all),
        _Q_elastic=_elastic_force_function(mesh, grad_el, ca.DM(ref), scatter),
        _ref=ca.DM(ref),
        _gather=dofs,
        _scatter=scatter,
    )


def _fold_reference(U_el: ca.Function, ref: np.ndarray) -> tuple[ca.Function, np.ndarray]:
    """U_el(e, ref) and the per-element reference data ``ref`` (k, n_el) to map it over.

    When every element has the same reference data (a uniform straight mesh, its data snapped
    to the straight values: ``casadi_models.elements.base.snap``) they are folded into U_el as
    constants and ``ref`` has no rows: G = I and det J0 = 1 then simplify away in the SX graph
    (shear element, 12 elements: the element gradient 1934 -> 1441 instructions, its Hessian
    16382 -> 10212).
    """
    if ref.shape[1] == 0 or np.any(ref != ref[:, :1]):
        return U_el, ref
    e, r = ca.SX.sym("e", U_el.size1_in(0)), ca.SX.sym("ref", 0)
    folded = ca.Function(U_el.name(), [e, r], [U_el(e, ca.DM(ref[:, 0]))])
    return folded, ref[:0]


def _elastic_force_function(mesh: Mesh, grad_el: ca.Function, ref: ca.DM,
                            scatter: ca.DM) -> ca.Function:
    """Q_elastic(e) = -dU/de, mapped over the elements and added into the global coordinates by
    ``scatter`` (n_coords x n_el p), with an assembled exact Jacobian.

    CasADi would differentiate the mapped gradient by directional sweeps (one per colour of the
    banded Jacobian, each through every element). The element Hessians are instead computed
    once per evaluation by an SX function and scattered into the global sparse stiffness
    matrix; ``jac_penalty = 0`` makes every derivative of Q use this Jacobian.
    """
    dofs = mesh.element_dofs()
    n_el, p = dofs.shape
    e_el, r = ca.SX.sym("e", p), ca.SX.sym("ref", ref.size1())
    H_el = ca.Function("H_el", [e_el, r], [ca.jacobian(grad_el(e_el, r), e_el)])
    # element k, entry (i, j): global (dofs[k,i], dofs[k,j])
    rows = np.repeat(dofs, p, axis=1).ravel()
    cols = np.tile(dofs, (1, p)).ravel()
    # vec(H_all) is column-major over the p x (p n_el) block row: entry (i, k p + j)
    k, i, j = np.meshgrid(np.arange(n_el), np.arange(p), np.arange(p), indexing="ij")
    src = ((k * p + j) * p + i).ravel()
    K = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(mesh.n_coords,) * 2).tocsc()
    K.sum_duplicates()
    lookup = sp.csc_matrix((np.arange(K.nnz) + 1.0, K.indices, K.indptr), shape=K.shape)
    target = np.asarray(lookup[rows, cols]).ravel().astype(int) - 1
    T = sp.csc_matrix((np.ones(src.size), (target, src)), shape=(K.nnz, n_el * p * p))
    sparsity = ca.Sparsity(K.shape[0], K.shape[1], K.indptr.tolist(), K.indices.tolist())

    e = ca.MX.sym("e", mesh.n_coords)
    E_el = ca.reshape(e[dofs.ravel().tolist()], p, n_el)
    Q = -constant_times(scatter, ca.vec(grad_el.map(n_el)(E_el, ref)))
    nz = -ca.mtimes(_to_dm(T), ca.vec(H_el.map(n_el)(E_el, ref)))
    J = ca.MX(sparsity, nz)
    jac = ca.Function("jac_Q_elastic", [e, ca.MX.sym("out_Q", mesh.n_coords)], [J],
                      ["e", "out_Q"], ["jac_Q_e"])
    return ca.Function("Q_elastic", [e], [Q], ["e"], ["Q"],
                       {"custom_jacobian": jac, "jac_penalty": 0})


def _without_round_off(M: sp.csc_matrix, tol: float = 1e-12) -> sp.csc_matrix:
    """M without the entries below ``tol`` sqrt(M_ii M_jj): zeros to round-off.

    By the symmetry of the cross-section (int y dA = 0 couples r to r_y) and the cancellation of
    neighbouring elements at a shared node, 340 of the 666 entries of the 12-shear-element M
    are 1e-16 of their diagonal scale at most, the smallest true one 0.17: kept, they doubled
    the work of M a in every residual and widened the Newton matrix.
    """
    M = M.tocoo()
    scale = np.sqrt(np.abs(M.diagonal()))
    keep = np.abs(M.data) > tol * scale[M.row] * scale[M.col]
    return sp.csc_matrix((M.data[keep], (M.row[keep], M.col[keep])), shape=M.shape)


def _to_dm(A: sp.spmatrix) -> ca.DM:
    """Sparse scipy matrix -> sparse casadi DM with the same structural non-zeros."""
    A = sp.csc_matrix(A)
    sparsity = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
    return ca.DM(sparsity, A.data.tolist())
