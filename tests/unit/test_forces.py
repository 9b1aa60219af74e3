"""Generalised external forces: gravity (eqs. 18-19), moments (eqs. 20-24), point forces (eq. 17).

Sign convention pinned here: a positive moment is counter-clockwise, gamma = atan2(-r1_y, r2_y)
for the shear element (ERRATA 10/11) and the tangent angle atan2(r2_x, r1_x) for the cable.
"""

import casadi as ca
import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, SHEAR_LOCKING_FREE, Material, Mesh, Section, build_beam

ELEMENTS = [SHEAR, CABLE, SHEAR_LOCKING_FREE]
E_MOD, RHO, G = 2.0e8, 1200.0, 9.81  # Pa, kg/m^3, m/s^2
SECTION = Section(b=0.04, h=0.06)  # m
L_BEAM = 1.5  # m
N_EL = 3
SEED = 2001

EXACT = 1e-12  # polynomial integrands under exact Gauss rules, or exact AD: rounding only
FD_STEP = 1e-6  # central-difference step on e
FD_TOL = 1e-8  # relative: gamma and r are smooth, O(step^2) truncation ~1e-12 plus rounding
SMALL_ANGLE = 1e-4  # rad: virtual rotation for the sign checks
WORK_TOL = 1e-3  # W = M dgamma + O(dgamma^2): relative error ~ dgamma
LIFT_TOL = 1e-10  # V1 - V0 of two O(10 J) potentials: rounding ~1e-15 of V over dy
ANGLE_TOL = 1e-8  # difference of two O(1) atan2 values over SMALL_ANGLE: rounding ~1e-12
LINEAR_STATICS = 1e-8  # pure bending is exactly representable (nu = 0): solver rounding only


def _model(element, angle=0.0, nu=0.0, n_elements=N_EL):
    mesh = Mesh(element, n_elements, L_BEAM, angle=angle)
    return build_beam(mesh, SECTION, Material(E=E_MOD, nu=nu, rho=RHO))


def _deformed(model, seed=SEED, amplitude=0.05):
    return model.e0 + amplitude * np.random.default_rng(seed).normal(size=model.n)


def eq19(element, m, l):
    """Eq. 19 for one element (J1 = 0), and its cable analogue on [r1, r2, r1_x, r2_x] per node."""
    if element.deformable_section:
        pattern = [0, 1 / 2, 0, l / 12, 0, 0, 0, 1 / 2, 0, -l / 12, 0, 0]
    else:
        pattern = [0, 1 / 2, 0, l / 12, 0, 1 / 2, 0, -l / 12]
    return -m * G * np.array(pattern)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("angle", [0.0, 1.3])
def test_element_gravity_is_eq19(element, angle):
    """ElementType.gravity_force = -m g [0, 1/2, 0, l/12, ...] for any reference angle (S does not
    depend on the reference and det J0 = 1)."""
    l = L_BEAM / N_EL
    t0 = np.array([np.cos(angle), np.sin(angle)])
    e0 = np.concatenate([element.reference_nodal((0.0, 0.0), angle), element.reference_nodal(l * t0, angle)])
    Q = element.gravity_force(e0, l, SECTION, RHO, G)
    m = RHO * SECTION.area * l
    np.testing.assert_allclose(Q, eq19(element, m, l), rtol=0, atol=EXACT * m * G)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_assembled_gravity_is_eq19_summed(element):
    """BeamModel.gravity_force(g) is eq. 19 scattered over the elements; it scales with g."""
    model = _model(element, angle=-0.3)
    l = model.mesh.element_length
    expected = np.zeros(model.n)
    for dofs in model.mesh.element_dofs():
        expected[dofs] += eq19(element, RHO * SECTION.area * l, l)
    np.testing.assert_allclose(model.gravity_force(G), expected, rtol=0, atol=EXACT * RHO * SECTION.area * L_BEAM * G)
    np.testing.assert_allclose(model.gravity_force(2 * G), 2 * expected, rtol=0, atol=EXACT * RHO * SECTION.area * L_BEAM * G)


@pytest.mark.parametrize("offset", [0.015, -0.04])
def test_gravity_of_an_offset_section_carries_J1(offset):
    """ERRATA 12: for a section on y in [c - h/2, c + h/2] (J1 = m c), entries 6 and 12 of eq. 19
    are -g J1 / 2, the rest unchanged. Direct quadrature of -rho g S_2 with our own Gauss rule."""
    l = L_BEAM / N_EL
    S_fun = SHEAR.shape_functions(l)
    gx, wx = np.polynomial.legendre.leggauss(3)  # S is cubic in x, linear in y
    gy, wy = np.polynomial.legendre.leggauss(1)
    Q = np.zeros(12)
    for x, w1 in zip(l / 2 * (gx + 1), l / 2 * wx):
        for y, w2 in zip(offset + SECTION.h / 2 * gy, SECTION.h / 2 * wy):
            Q += -RHO * G * SECTION.b * w1 * w2 * np.array(S_fun(x, y)[0])[1]
    m = RHO * SECTION.area * l
    expected = eq19(SHEAR, m, l)
    expected[[5, 11]] = -G * m * offset / 2
    np.testing.assert_allclose(Q, expected, rtol=0, atol=EXACT * m * G)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_gravity_potential_changes_by_m_g_dy(element):
    """V = -Q_g' e rises by m g dy when a deformed beam is lifted rigidly by dy."""
    model = _model(element, angle=0.7)
    e = _deformed(model)
    dy = 0.37
    lift = np.zeros(model.n)
    lift[1 :: element.coords_per_node] = dy
    V0 = float(model.gravity_potential(ca.DM(e), G))
    V1 = float(model.gravity_potential(ca.DM(e + lift), G))
    assert V0 == pytest.approx(-model.gravity_force(G) @ e, rel=EXACT)
    assert V1 - V0 == pytest.approx(RHO * SECTION.area * L_BEAM * G * dy, rel=LIFT_TOL)


def _moment_function(model, node, moment):
    e = ca.MX.sym("e", model.n)
    return ca.Function("Q_M", [e], [model.node_moment(e, node, moment)])


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("node", ["root", 1, "tip"])
def test_moment_matches_corrected_eq24(element, node):
    """Corrected eq. 24 (ERRATA 10/11): at node A of the shear element, entries 5 and 6 are
    -M e6 / f^2 and +M e5 / f^2 (f^2 = e5^2 + e6^2), the rest zero; node B uses e11, e12. The cable
    analogue acts on r_x: -M e4 / f^2, +M e3 / f^2 with f^2 = e3^2 + e4^2."""
    model = _model(element)
    moment = 3.7
    e = _deformed(model)
    Q = np.array(_moment_function(model, node, moment)(e)).ravel()
    dofs = model.mesh.node_dofs(node)
    a, b = (dofs[4], dofs[5]) if element.deformable_section else (dofs[2], dofs[3])
    f2 = e[a] ** 2 + e[b] ** 2
    expected = np.zeros(model.n)
    expected[a], expected[b] = -moment * e[b] / f2, moment * e[a] / f2
    np.testing.assert_allclose(Q, expected, rtol=0, atol=EXACT * abs(moment))


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_moment_is_M_times_finite_difference_of_section_angle(element):
    """Q_M = M dgamma/de (eq. 20) against central differences of BeamModel.section_angle."""
    model = _model(element, angle=2.0)
    moment = -1.9
    e = _deformed(model, seed=SEED + 3)
    Q = np.array(_moment_function(model, "tip", moment)(e)).ravel()
    dgamma = np.zeros(model.n)
    for i in range(model.n):
        d = np.zeros(model.n)
        d[i] = FD_STEP
        up = float(model.section_angle(ca.DM(e + d), "tip"))
        down = float(model.section_angle(ca.DM(e - d), "tip"))
        dgamma[i] = (up - down) / (2 * FD_STEP)
    np.testing.assert_allclose(Q, moment * dgamma, rtol=0, atol=FD_TOL * abs(moment))


def _rotate_section(model, e, node, angle):
    """e with the cross-section vector of ``node`` (r_y shear, r_x cable) turned by ``angle``."""
    dofs = model.mesh.node_dofs(node)
    pick = dofs[4:6] if model.mesh.element.deformable_section else dofs[2:4]
    c, s = np.cos(angle), np.sin(angle)
    out = e.copy()
    out[pick] = np.array([[c, -s], [s, c]]) @ e[pick]
    return out


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("mesh_angle", [0.0, 2.5])
def test_positive_moment_is_counter_clockwise(element, mesh_angle):
    """A positive moment does positive virtual work M dgamma when the node's cross-section turns
    counter-clockwise by dgamma, and section_angle grows by dgamma."""
    model = _model(element, angle=mesh_angle)
    moment = 2.0
    e = _deformed(model, amplitude=0.01)
    e_turned = _rotate_section(model, e, "tip", SMALL_ANGLE)
    Q = np.array(_moment_function(model, "tip", moment)(e)).ravel()
    work = Q @ (e_turned - e)
    assert work > 0
    assert work == pytest.approx(moment * SMALL_ANGLE, rel=WORK_TOL)
    turned = float(model.section_angle(ca.DM(e_turned), "tip")) - float(model.section_angle(ca.DM(e), "tip"))
    assert turned == pytest.approx(SMALL_ANGLE, rel=ANGLE_TOL)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_tip_moment_curls_a_cantilever_counter_clockwise(element):
    """Linear statics of a cantilever along +x (nu = 0) under a positive tip moment M: the tip
    rises by M L^2 / (2 E I) and turns by M L / (E I) counter-clockwise (pure bending, exact)."""
    model = _model(element, n_elements=4)
    e = ca.MX.sym("e", model.n)
    K = -np.array(ca.Function("K", [e], [ca.jacobian(model.elastic_force(e), e)])(model.e0))
    moment = 0.5
    Q = np.array(_moment_function(model, "tip", moment)(model.e0)).ravel()
    clamped = [0, 1, 4] if element.deformable_section else [0, 1, 3]
    free = np.setdiff1d(np.arange(model.n), clamped)
    u = np.zeros(model.n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], Q[free])
    EI = E_MOD * SECTION.second_moment
    tip = model.mesh.node_dofs("tip")
    assert u[tip[1]] == pytest.approx(moment * L_BEAM**2 / (2 * EI), rel=LINEAR_STATICS)
    turned = float(model.section_angle(ca.DM(model.e0 + 1e-3 * u / np.abs(u).max()), "tip"))
    assert turned > 0
    slope = u[tip[3]] if element is CABLE else -u[tip[4]]  # rotation: d r2_x or -d r1_y
    assert slope == pytest.approx(moment * L_BEAM / EI, rel=LINEAR_STATICS)


@pytest.mark.parametrize("x_frac, y_frac", [(0.0, 0.0), (0.3, 0.5), (0.8, -0.25), (1.0, -0.5)])
def test_shear_point_force_is_S_transpose_F(x_frac, y_frac):
    """Eq. 17: the generalised force of F at the material point (x, y) is S(x, y)' F, for any e."""
    model = _model(SHEAR)
    l = model.mesh.element_length
    x, y, element_index = x_frac * l, y_frac * SECTION.h, 1
    F = np.array([3.0, -7.0])
    e = ca.MX.sym("e", model.n)
    Q = np.array(ca.Function("Q", [e], [model.point_force(e, element_index, x, y, ca.DM(F))])(_deformed(model))).ravel()
    expected = np.zeros(model.n)
    expected[model.mesh.element_dofs()[element_index]] = np.array(SHEAR.shape_functions(l)(x, y)[0]).T @ F
    np.testing.assert_allclose(Q, expected, rtol=0, atol=EXACT * np.abs(F).max())


@pytest.mark.parametrize("x_frac, y_frac", [(0.0, 0.5), (0.4, -0.5), (0.9, 0.2)])
def test_cable_point_force_matches_virtual_work(x_frac, y_frac):
    """Cable: Q' de = F' dr for the (nonlinear) material point off the centreline; central
    differences of material_point give dr/de."""
    model = _model(CABLE)
    l = model.mesh.element_length
    x, y, element_index = x_frac * l, y_frac * SECTION.h, 2
    F = np.array([-2.0, 5.0])
    e_num = _deformed(model, seed=SEED + 7)
    e = ca.MX.sym("e", model.n)
    Q = np.array(ca.Function("Q", [e], [model.point_force(e, element_index, x, y, ca.DM(F))])(e_num)).ravel()
    expected = np.zeros(model.n)
    for i in range(model.n):
        d = np.zeros(model.n)
        d[i] = FD_STEP
        dr = np.array(model.material_point(ca.DM(e_num + d), element_index, x, y)) - np.array(
            model.material_point(ca.DM(e_num - d), element_index, x, y))
        expected[i] = F @ dr.ravel() / (2 * FD_STEP)
    np.testing.assert_allclose(Q, expected, rtol=0, atol=FD_TOL * np.abs(F).max())
