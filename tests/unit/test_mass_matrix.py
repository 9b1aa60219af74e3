"""Constant mass matrix (eqs. 6-7): properties, the corrected eq. 7, the cable's Hermite mass.

Eq. 7 is written out below by hand from the printed matrix, with ERRATA 4 (M(5,11) = J2/6) and
ERRATA 5 (row 9: M(9,1) = -13/420 m l, M(9,7) = -11/210 m l).
"""

import casadi as ca
import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, Material, Mesh, Section, build_beam

ELEMENTS = [SHEAR, CABLE]
RHO = 2700.0  # kg/m^3
B, H = 0.03, 0.08  # m
L_EL = 0.45  # element length (m)
L_BEAM = 1.3  # beam length (m)
MATERIAL = Material(E=7.0e10, nu=0.0, rho=RHO)

EXACT = 1e-12  # Gauss rules integrate the polynomial mass integrand exactly: rounding only


def eq7(m, l, J1, J2):
    """Eq. 7 of the paper, corrected: 12 x 12 element mass matrix of the shear element (kg, kg m, kg m^2).

    The printed matrix has the pattern M = M6 (x) I2: its even rows repeat the odd rows shifted by
    one column. M6 below holds the odd rows 1, 3, 5, 7, 9, 11 at the odd columns, as printed,
    with ERRATA 4 and 5 applied where marked.
    """
    M6 = np.array([
        [13 / 35 * m, 11 / 210 * m * l, 7 / 20 * J1, 9 / 70 * m, -13 / 420 * m * l, 3 / 20 * J1],
        [11 / 210 * m * l, 1 / 105 * m * l**2, 1 / 20 * J1 * l, 13 / 420 * m * l, -1 / 140 * m * l**2, 1 / 30 * J1 * l],
        # row 5: printed last entry "1/6 J1"; ERRATA 4: J2/6 (row 6 prints 1/6 J2 at column 12)
        [7 / 20 * J1, 1 / 20 * J1 * l, 1 / 3 * J2, 3 / 20 * J1, -1 / 30 * J1 * l, 1 / 6 * J2],
        [9 / 70 * m, 13 / 420 * m * l, 3 / 20 * J1, 13 / 35 * m, -11 / 210 * m * l, 7 / 20 * J1],
        # row 9: first entry garbled in print, M(9,7) printed -1/210 m l; ERRATA 5 (symmetry with
        # row 10 and column 9): -13/420 m l and -11/210 m l
        [-13 / 420 * m * l, -1 / 140 * m * l**2, -1 / 30 * J1 * l, -11 / 210 * m * l, 1 / 105 * m * l**2, -1 / 20 * J1 * l],
        [3 / 20 * J1, 1 / 30 * J1 * l, 1 / 6 * J2, 7 / 20 * J1, -1 / 20 * J1 * l, 1 / 3 * J2],
    ])
    return np.kron(M6, np.eye(2))


def hermite_mass(m, l):
    """Classic consistent mass of the cubic Hermite beam, m/420 [156, 22l, 54, -13l; ...], per axis."""
    M4 = m / 420 * np.array([
        [156, 22 * l, 54, -13 * l],
        [22 * l, 4 * l**2, 13 * l, -3 * l**2],
        [54, 13 * l, 156, -22 * l],
        [-13 * l, -3 * l**2, -22 * l, 4 * l**2],
    ])
    return np.kron(M4, np.eye(2))


def _straight_e0(element, l, angle=0.0):
    t0 = np.array([np.cos(angle), np.sin(angle)])
    return np.concatenate([element.reference_nodal((0.0, 0.0), angle), element.reference_nodal(l * t0, angle)])


def _element_mass(element, angle=0.0):
    return element.mass_matrix(_straight_e0(element, L_EL, angle), L_EL, Section(B, H), RHO)


def _translation(mesh, direction):
    T = np.zeros(mesh.n_coords)
    T[direction :: mesh.element.coords_per_node] = 1.0
    return T


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("angle", [0.0, 2.1])
def test_symmetric_positive_definite(element, angle):
    """The element mass matrix is symmetric and positive definite, for any reference angle."""
    M = _element_mass(element, angle)
    np.testing.assert_allclose(M, M.T, rtol=0, atol=EXACT * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_mass_matrix_does_not_depend_on_the_reference_angle(element):
    """det(J0) = 1 for a rigidly rotated reference, so M is the same (it is invariant)."""
    np.testing.assert_allclose(_element_mass(element, 1.1), _element_mass(element, 0.0), rtol=0,
                               atol=EXACT * RHO * B * H * L_EL)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("angle", [0.0, -0.7])
def test_total_mass_of_the_assembled_beam(element, angle):
    """T' M T = rho b h L for a unit translation T along x and along y (sum of the translational block)."""
    mesh = Mesh(element, 5, L_BEAM, angle=angle, origin=(0.4, -1.0))
    model = build_beam(mesh, Section(B, H), MATERIAL)
    M = np.array(ca.densify(model.M))
    np.testing.assert_allclose(M, M.T, atol=EXACT * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0
    for direction in (0, 1):
        T = _translation(mesh, direction)
        assert T @ M @ T == pytest.approx(RHO * B * H * L_BEAM, rel=EXACT)


def test_shear_mass_matrix_matches_corrected_eq7():
    """Entry by entry: ElementType.mass_matrix = eq. 7 with m = rho b h l, J1 = 0, J2 = rho b l h^3/12."""
    m = RHO * B * H * L_EL
    J2 = RHO * B * L_EL * H**3 / 12
    expected = eq7(m, L_EL, 0.0, J2)
    np.testing.assert_allclose(_element_mass(SHEAR), expected, rtol=0, atol=EXACT * m)
    # the two corrected entries (1-based indices of the paper): ERRATA 4 and 5
    M = _element_mass(SHEAR)
    assert M[4, 10] == pytest.approx(J2 / 6, rel=EXACT)
    assert M[8, 0] == pytest.approx(-13 / 420 * m * L_EL, rel=EXACT)
    assert M[8, 6] == pytest.approx(-11 / 210 * m * L_EL, rel=EXACT)


@pytest.mark.parametrize("offset", [0.0, 0.02, -0.05])
def test_eq7_first_moment_terms_with_an_offset_section(offset):
    """The J1 entries of eq. 7: a section spanning y in [c - h/2, c + h/2] has J1 = m c and
    J2 = m (h^2/12 + c^2). Integrate rho S'S directly with our own Gauss rule on that range (the
    element's S, not its volume rule) and compare with eq. 7 with J1 != 0."""
    S_fun = SHEAR.shape_functions(L_EL)
    gx, wx = np.polynomial.legendre.leggauss(4)  # S'S is of degree 6 in x: 4 points are exact
    gy, wy = np.polynomial.legendre.leggauss(2)  # and of degree 2 in y: 2 points are exact
    xs, wxs = L_EL / 2 * (gx + 1), L_EL / 2 * wx
    ys, wys = offset + H / 2 * gy, H / 2 * wy
    M = np.zeros((12, 12))
    for x, w1 in zip(xs, wxs):
        for y, w2 in zip(ys, wys):
            S = np.array(S_fun(x, y)[0])
            M += RHO * B * w1 * w2 * S.T @ S
    m = RHO * B * H * L_EL
    expected = eq7(m, L_EL, m * offset, m * (H**2 / 12 + offset**2))
    np.testing.assert_allclose(M, expected, rtol=0, atol=EXACT * m)


def test_cable_mass_matches_the_hermite_consistent_mass():
    """The cable's mass matrix is the classic cubic-Hermite consistent mass, on both axes."""
    m = RHO * B * H * L_EL
    np.testing.assert_allclose(_element_mass(CABLE), hermite_mass(m, L_EL), rtol=0, atol=EXACT * m)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_kinetic_energy_of_a_rigid_rotation(element):
    """T = 1/2 omega^2 I_c for a spin about the beam's centre: I_c = m (L^2 + h^2)/12 for the shear
    element (the J2 rotary inertia of its cross-section), m L^2 / 12 for the cable (no rotary
    inertia, as the Hermite mass). Exercises BeamModel.functions()['T'] and eq. 6."""
    angle, omega = 0.4, 3.0
    mesh = Mesh(element, 4, L_BEAM, angle=angle, origin=(0.2, 0.5))
    model = build_beam(mesh, Section(B, H), MATERIAL)
    centre = mesh.node_positions().mean(axis=0)
    p = element.coords_per_node
    e_dot = np.zeros(mesh.n_coords)
    for i, position in enumerate(mesh.node_positions()):
        node = model.e0[i * p : (i + 1) * p].reshape(-1, 2).copy()
        node[0] = position - centre  # velocity omega k x (r - c); slopes rotate: omega k x r_x
        e_dot[i * p : (i + 1) * p] = omega * np.column_stack([-node[:, 1], node[:, 0]]).ravel()
    m = RHO * B * H * L_BEAM
    inertia = m * (L_BEAM**2 + (H**2 if element is SHEAR else 0.0)) / 12
    T = float(model.functions()["T"](e_dot))
    assert T == pytest.approx(0.5 * omega**2 * inertia, rel=EXACT)
    assert float(model.kinetic_energy(ca.DM(e_dot))) == pytest.approx(T, rel=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_mass_uses_the_reference_volume(element, scale):
    """ERRATA 6: the volume element is det(J0) dx dy (|X_x| dx A for the cable). A reference whose
    axis is ``scale`` times longer than the parameter length l carries ``scale`` times the mass."""
    e0 = _straight_e0(element, L_EL).reshape(2, -1)
    e0[1, 0] *= scale  # node B at x = scale l
    e0[:, 2] *= scale  # r_x = (scale, 0) at both nodes
    M = element.mass_matrix(e0.ravel(), L_EL, Section(B, H), RHO)
    p = element.coords_per_node
    T = np.zeros(2 * p)
    T[[1, p + 1]] = 1.0
    assert T @ M @ T == pytest.approx(RHO * B * H * scale * L_EL, rel=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("angle", [0.0, 0.7])
def test_assembled_mass_keeps_every_true_entry_and_no_round_off(element, angle):
    """The assembly drops entries below 1e-12 sqrt(M_ii M_jj) (zeros by the section's symmetry and
    by neighbours cancelling, left as round-off by quadrature): every dropped entry was round-off
    (<= 1e-15 of its scale) and every kept one is of order one of it."""
    mesh = Mesh(element, 3, L_BEAM, angle=angle)
    M = np.array(ca.densify(build_beam(mesh, Section(B, H), MATERIAL).M))
    full = np.zeros_like(M)
    e0 = mesh.reference_coordinates()
    for d in mesh.element_dofs():
        full[np.ix_(d, d)] += element.mass_matrix(e0[d], mesh.element_length, Section(B, H), RHO)
    scale = np.sqrt(np.outer(np.diag(full), np.diag(full)))
    dropped = (M == 0) & (full != 0)
    assert np.abs(full[dropped] / scale[dropped]).max(initial=0.0) <= 1e-15
    assert np.abs(M[M != 0] / scale[M != 0]).min() > 1e-3
    assert np.abs(M - full).max() <= 1e-15 * scale.max()
