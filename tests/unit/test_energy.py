"""Strain energy and elastic force (eqs. 8-16): rigid-body invariance, -dU/de, its Jacobian,
closed-form energies of homogeneous deformations for both material laws."""

import casadi as ca
import numpy as np
import pytest
import scipy.integrate

from casadi_models import CABLE, SHEAR, SHEAR_LOCKING_FREE, Material, Mesh, Section, build_beam

ELEMENTS = [SHEAR, CABLE, SHEAR_LOCKING_FREE]
LAWS = ["svk", "paper"]
E_MOD, NU, RHO = 1.0e7, 0.3, 1000.0  # Pa, -, kg/m^3; nu != 0 so that lambda enters
SECTION = Section(b=0.05, h=0.1)  # m
L_BEAM = 1.2  # m
SEED = 565

EA = E_MOD * SECTION.area
EV = E_MOD * SECTION.area * L_BEAM
RIGID_ENERGY = 1e-24  # U / (E V): strains of a rigid motion are rounding, ~1e-15, so U ~ 1e-30
RIGID_FORCE = 1e-12  # |Q| / (E A): forces are linear in rounding-level strains, ~1e-16 seen
CLOSED_FORM = 1e-10  # the Gauss rules integrate homogeneous strains exactly: rounding only
DEFORMED_ENERGY = 1e-6  # U / (E A l) of a 20 % change of curvature: ~1e-4 or more, far above rounding
ANISOTROPY_BOUND = 0.51  # paper law, E12-only vs principal-axes strain: 1/2 + O(g^2), 0.5008 at g = 0.05
RATIONAL_QUADRATURE = 1e-8  # 5 Gauss points on a smooth rational kappa^2, l = 0.3 m: 5e-14 seen
SUBTRACTION = 1e-8  # shear part as U - U_normal: the difference loses a few digits of CLOSED_FORM
SAME_CODE = 1e-14  # the cable's energy takes the same arithmetic for both laws: rounding only
SYMMETRY = 1e-9  # AD Hessian of a sum of per-element energies: symmetric up to rounding
FD_STEP = 1e-6  # central-difference step on e (m or -); O(step^2) truncation against rounding
FD_TOL = 1e-6  # relative to the largest entry: truncation ~1e-10, rounding ~1e-9 of the scale


def _model(element, law, n_elements=3, angle=0.0, nu=NU):
    mesh = Mesh(element, n_elements, L_BEAM, angle=angle, origin=(0.3, -0.2))
    return build_beam(mesh, SECTION, Material(E=E_MOD, nu=nu, rho=RHO, law=law))


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _affine(model, A, t=(0.0, 0.0)):
    """Nodal coordinates of the homogeneous motion r = c + A (X - c) + t of the reference, c the root."""
    p = model.mesh.element.coords_per_node
    c = np.asarray(model.mesh.origin, float)
    blocks = model.e0.reshape(-1, p // 2, 2).copy()  # (node, [r, r_x, (r_y)], xy)
    blocks[:, 0] = c + (blocks[:, 0] - c) @ A.T + np.asarray(t)
    blocks[:, 1:] = blocks[:, 1:] @ A.T
    return blocks.ravel()


def _deformed(model, seed=SEED, amplitude=0.03):
    """A random, moderately deformed configuration (strains of a few per cent)."""
    rng = np.random.default_rng(seed)
    e = _affine(model, _rotation(rng.uniform(-np.pi, np.pi)), rng.normal(size=2))
    return e + amplitude * rng.normal(size=e.size)


def _central_difference(f, e, step=FD_STEP):
    columns = []
    for i in range(e.size):
        d = np.zeros_like(e)
        d[i] = step
        columns.append((np.array(f(e + d), float) - np.array(f(e - d), float)).ravel() / (2 * step))
    return np.column_stack(columns)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("mesh_angle", [0.0, 0.9])
def test_rigid_motion_has_zero_strain_energy_and_force(element, law, mesh_angle):
    """Random rigid rotations + translations of the reference (straight or at an angle): U = 0 and
    Q_elastic = 0, through strain_energy / elastic_force and through functions()."""
    model = _model(element, law, angle=mesh_angle)
    f = model.functions()
    rng = np.random.default_rng(SEED)
    for angle, t in zip(rng.uniform(-np.pi, np.pi, 3), rng.normal(scale=2.0, size=(3, 2))):
        e = _affine(model, _rotation(angle), t)
        assert abs(float(f["U"](e))) < RIGID_ENERGY * EV
        assert np.abs(np.array(f["Q_elastic"](e))).max() < RIGID_FORCE * EA
        assert abs(float(model.strain_energy(ca.DM(e)))) < RIGID_ENERGY * EV
        assert np.abs(np.array(model.elastic_force(ca.DM(e)))).max() < RIGID_FORCE * EA


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("law", LAWS)
def test_elastic_force_is_minus_the_gradient_of_the_energy(element, law):
    """Q_elastic = -dU/de (ERRATA 9) against central differences of U, at a deformed state."""
    model = _model(element, law, angle=0.5)
    f = model.functions()
    e = _deformed(model)
    Q = np.array(f["Q_elastic"](e)).ravel()
    dU = _central_difference(f["U"], e).ravel()
    assert np.abs(Q).max() > 1e-3 * EA  # the configuration is really strained
    np.testing.assert_allclose(Q, -dU, rtol=0, atol=FD_TOL * np.abs(Q).max())


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("law", LAWS)
def test_jacobian_of_the_elastic_force_matches_finite_differences(element, law):
    """casadi.jacobian of the MX elastic force = central differences of the force (tangent stiffness)."""
    model = _model(element, law, angle=-0.4)
    e_sym = ca.MX.sym("e", model.n)
    Q = model.elastic_force(e_sym)
    jac = ca.Function("dQ", [e_sym], [ca.jacobian(Q, e_sym)])
    force = ca.Function("Q", [e_sym], [Q])
    e = _deformed(model, seed=SEED + 1)
    J = np.array(jac(e))
    np.testing.assert_allclose(J, J.T, rtol=0, atol=SYMMETRY * np.abs(J).max())  # a Hessian of -U
    np.testing.assert_allclose(J, _central_difference(force, e), rtol=0, atol=FD_TOL * np.abs(J).max())


def _lame(nu):
    """Lame constants of eq. 13, written out here so that the tests do not reuse the code's."""
    return E_MOD * nu / ((1 + nu) * (1 - 2 * nu)), E_MOD / (2 * (1 + nu))


def _svk_energy(E11, E22, E12, nu, law):
    """Energy density of eq. 14: normal part lambda/2 (E11+E22)^2 + mu (E11^2+E22^2), shear part
    2 mu E12^2 (St. Venant-Kirchhoff) or mu E12^2 (eq. 13 as printed: 2 mu on the tensor strain)."""
    lam, mu = _lame(nu)
    normal = lam / 2 * (E11 + E22) ** 2 + mu * (E11**2 + E22**2)
    return normal, (2.0 if law == "svk" else 1.0) * mu * E12**2


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("mesh_angle", [0.0, 2.3])
@pytest.mark.parametrize("lam_x, lam_y", [(1.1, 1.0), (0.93, 1.05), (1.2, 0.8)])
def test_shear_element_uniform_stretch(law, mesh_angle, lam_x, lam_y):
    """r = (lambda_x x, lambda_y y) in the beam's axes: U = V (lambda/2 (E11+E22)^2 + mu (E11^2 +
    E22^2)) with E11 = (lambda_x^2 - 1)/2, E22 = (lambda_y^2 - 1)/2, for both laws (no shear)."""
    model = _model(SHEAR, law, angle=mesh_angle)
    R = _rotation(mesh_angle)
    e = _affine(model, R @ np.diag([lam_x, lam_y]) @ R.T, t=(0.5, 0.1))
    normal, shear = _svk_energy((lam_x**2 - 1) / 2, (lam_y**2 - 1) / 2, 0.0, NU, law)
    expected = SECTION.area * L_BEAM * (normal + shear)
    assert float(model.strain_energy(ca.DM(e))) == pytest.approx(expected, rel=CLOSED_FORM)


@pytest.mark.parametrize("mesh_angle", [0.0, -1.2])
@pytest.mark.parametrize("gamma", [0.05, 0.3])
def test_pure_shear_distinguishes_the_laws(mesh_angle, gamma):
    """r = (x + gamma y, y): E11 = 0, E22 = gamma^2/2, E12 = gamma/2. The 'paper' law (eq. 13 as
    printed) carries exactly half the St. Venant-Kirchhoff shear energy."""
    R = _rotation(mesh_angle)
    A = R @ np.array([[1.0, gamma], [0.0, 1.0]]) @ R.T
    U = {}
    for law in LAWS:
        model = _model(SHEAR, law, angle=mesh_angle)
        U[law] = float(model.strain_energy(ca.DM(_affine(model, A))))
        normal, shear = _svk_energy(0.0, gamma**2 / 2, gamma / 2, NU, law)
        assert U[law] == pytest.approx(SECTION.area * L_BEAM * (normal + shear), rel=CLOSED_FORM)
    normal, _ = _svk_energy(0.0, gamma**2 / 2, 0.0, NU, "svk")
    U_normal = SECTION.area * L_BEAM * normal
    assert U["svk"] - U_normal == pytest.approx(2 * (U["paper"] - U_normal), rel=SUBTRACTION)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("mesh_angle", [0.0, 0.6])
@pytest.mark.parametrize("stretch", [1.05, 0.9, 1.5])
def test_cable_uniform_stretch(law, mesh_angle, stretch):
    """Cable: U = 1/2 E A eps^2 L with eps = (lambda^2 - 1)/2; the material law does not enter."""
    model = _model(CABLE, law, angle=mesh_angle)
    e = _affine(model, stretch * np.eye(2), t=(-1.0, 2.0))
    eps = (stretch**2 - 1) / 2
    assert float(model.strain_energy(ca.DM(e))) == pytest.approx(0.5 * EA * eps**2 * L_BEAM, rel=CLOSED_FORM)


def test_cable_energy_does_not_depend_on_the_law():
    """The cable has no shear strain and uses E only: 'svk' and 'paper' give the same U."""
    U = [float(_model(CABLE, law).strain_energy(ca.DM(_deformed(_model(CABLE, law))))) for law in LAWS]
    assert U[0] == pytest.approx(U[1], rel=SAME_CODE)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("stretch, c", [(1.0, 0.3), (1.04, 0.2), (0.97, -0.5)])
def test_cable_energy_of_a_stretched_parabola(law, stretch, c):
    """Cable in r = R lambda (x, c x^2) + t (exact in the Hermite basis): U = 1/2 int (E A eps^2 +
    E I kappa^2) dx with eps = (lambda^2 (1 + 4 c^2 x^2) - 1)/2 and the exact curvature
    kappa = 2 c / (lambda (1 + 4 c^2 x^2)^(3/2)), integrated adaptively (scipy quad)."""
    model = _model(CABLE, law, n_elements=4)
    R = _rotation(0.8)
    p = CABLE.coords_per_node
    e = np.zeros(model.n)
    for i, x in enumerate(np.linspace(0.0, L_BEAM, model.mesh.n_nodes)):
        e[i * p : i * p + 2] = R @ (stretch * np.array([x, c * x**2])) + np.array([0.4, 1.0])
        e[i * p + 2 : i * p + 4] = R @ (stretch * np.array([1.0, 2 * c * x]))
    EI = E_MOD * SECTION.second_moment

    def density(x):
        eps = (stretch**2 * (1 + 4 * c**2 * x**2) - 1) / 2
        kappa = 2 * c / (stretch * (1 + 4 * c**2 * x**2) ** 1.5)
        return 0.5 * (EA * eps**2 + EI * kappa**2)

    expected, _ = scipy.integrate.quad(density, 0.0, L_BEAM, epsabs=0, epsrel=1e-13)
    assert float(model.strain_energy(ca.DM(e))) == pytest.approx(expected, rel=RATIONAL_QUADRATURE)


@pytest.mark.parametrize("g", [0.01, 0.05])
def test_svk_is_isotropic_and_the_paper_law_is_not(g):
    """The same stretch with principal axes at 45 deg to the beam axis (U1) or along it (U2 = Q U1 Q'):
    St. Venant-Kirchhoff stores the same energy; eq. 13 as printed stores about half in U1, whose
    strain is pure E12 in the beam axes, i.e. the paper's law is not isotropic."""
    U1 = np.eye(2) + g * np.array([[0.0, 1.0], [1.0, 0.0]])
    U2 = np.eye(2) + g * np.array([[1.0, 0.0], [0.0, -1.0]])
    energy = {}
    for law in LAWS:
        model = _model(SHEAR, law)
        energy[law] = [float(model.strain_energy(ca.DM(_affine(model, U)))) for U in (U1, U2)]
    assert energy["svk"][0] == pytest.approx(energy["svk"][1], rel=CLOSED_FORM)
    assert energy["paper"][1] == pytest.approx(energy["svk"][1], rel=CLOSED_FORM)  # no E12 in U2
    assert energy["paper"][0] < ANISOTROPY_BOUND * energy["paper"][1]


def _curved_element(element, l, curvature, angle, t):
    """Element coordinates of a reference arc-like element: the parabola (x, curvature x^2 / 2)
    turned by ``angle`` and moved by ``t``, with r_y the unit normal (shear)."""
    R = _rotation(angle)
    nodes = []
    for x in (0.0, l):
        tangent = np.array([1.0, curvature * x])
        normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
        values = [R @ np.array([x, curvature * x**2 / 2]) + t, R @ tangent, R @ normal]
        nodes.append(np.concatenate(values)[: element.coords_per_node])
    return np.concatenate(nodes)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("law", LAWS)
def test_curved_reference_is_stress_free(element, law):
    """For a curved reference e0 (J0 not a rotation, kappa0 != 0), U(e0) = 0 and dU/de(e0) = 0,
    also after a rigid motion of e0; and U grows when e leaves e0. This exercises G = J0^-1 Q
    (ERRATA 6) and kappa - kappa0 (cable), which a straight Mesh cannot reach."""
    l = 0.4
    material = Material(E=E_MOD, nu=NU, rho=RHO, law=law)
    e0 = _curved_element(element, l, curvature=1.5, angle=0.3, t=np.array([0.1, 0.2]))
    ref = element.strain_reference(e0, l, SECTION)
    U_fun = element.energy_function(l, SECTION, material)
    e = ca.SX.sym("e", element.n_coords)
    grad = ca.Function("dU", [e], [ca.gradient(U_fun(e, ref), e)])
    scale = E_MOD * SECTION.area * l
    for angle, t in [(0.0, (0.0, 0.0)), (2.2, (-1.0, 0.5))]:
        R = _rotation(angle)
        moved = (e0.reshape(-1, 2) @ R.T).ravel()
        moved[0::element.coords_per_node] += t[0]
        moved[1::element.coords_per_node] += t[1]
        assert abs(float(U_fun(moved, ref))) < RIGID_ENERGY * scale
        assert np.abs(np.array(grad(moved))).max() < RIGID_FORCE * E_MOD * SECTION.area
    straightened = _curved_element(element, l, curvature=1.2, angle=0.3, t=np.array([0.1, 0.2]))
    assert float(U_fun(straightened, ref)) > DEFORMED_ENERGY * scale


def _independent_shear_energy(e, l, material, n_x=10, n_y=6):
    """U of one straight (J0 = I) shear element with a Gauss rule far above the needed order and
    the energy density written out here (eqs. 9, 10, 14 for either law)."""
    lam, mu = _lame(material.nu)
    shear_factor = 2.0 if material.law == "svk" else 1.0
    S_fun = SHEAR.shape_functions(l)
    gx, wx = np.polynomial.legendre.leggauss(n_x)
    gy, wy = np.polynomial.legendre.leggauss(n_y)
    U = 0.0
    for x, w1 in zip(l / 2 * (gx + 1), l / 2 * wx):
        for y, w2 in zip(SECTION.h / 2 * gy, SECTION.h / 2 * wy):
            _, S_x, S_y, _ = (np.array(A) for A in S_fun(x, y))
            r_x, r_y = S_x @ e, S_y @ e
            E11, E22, E12 = (r_x @ r_x - 1) / 2, (r_y @ r_y - 1) / 2, (r_x @ r_y) / 2
            psi = lam / 2 * (E11 + E22) ** 2 + mu * (E11**2 + E22**2) + shear_factor * mu * E12**2
            U += SECTION.b * w1 * w2 * psi
    return U


@pytest.mark.parametrize("law", LAWS)
def test_shear_gauss_rule_integrates_the_energy_exactly(law):
    """The 5 x 3 rule of the shear element integrates U exactly for a straight reference at a
    large, non-homogeneous deformation: same value as a 10 x 6 rule (exact to degree 19 x 11)."""
    l = 0.5
    material = Material(E=E_MOD, nu=NU, rho=RHO, law=law)
    e0 = np.concatenate([SHEAR.reference_nodal((0.0, 0.0), 0.0), SHEAR.reference_nodal((l, 0.0), 0.0)])
    e = e0 + 0.2 * np.random.default_rng(SEED + 2).normal(size=12)
    U = float(SHEAR.energy_function(l, SECTION, material)(e, SHEAR.strain_reference(e0, l, SECTION)))
    assert U == pytest.approx(_independent_shear_energy(e, l, material), rel=CLOSED_FORM)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("angle", [0.0, 0.7])
def test_straight_reference_data_are_exact_and_folded(element, angle):
    """On a straight mesh at any angle the snapped reference data are the straight values
    exactly (G = I, det J0 = 1; |X_x| = 1, kappa0 = 0), the same for every element, and the beam
    folds them into its element functions: its Q and U equal the per-element sums with the data
    passed in, to rounding."""
    model = _model(element, "svk", n_elements=4, angle=angle)
    ref = np.array(model._ref_all)
    assert np.all(ref == ref[:, :1]) and model._ref.size1() == 0
    l = model.mesh.element_length
    if element is SHEAR:  # per point [G11, G21, G12, G22, dV]
        G = ref[:, 0].reshape(-1, 5)[:, :4]
        assert np.all(G == [1.0, 0.0, 0.0, 1.0])
    elif element is SHEAR_LOCKING_FREE:  # per point [w, G1_0, G2_0, K_0, s_0]
        assert np.all(ref[:, 0].reshape(-1, 5)[:, 1:] == 0.0)
    else:  # per point [|X_x| dx, |X_x|^2, kappa0]
        assert np.all(ref[:, 0].reshape(-1, 3)[:, 1:] == [1.0, 0.0])
    e = _deformed(model)
    U_fun = element.energy_function(l, SECTION, Material(E=E_MOD, nu=NU, rho=RHO))
    x = ca.SX.sym("e", element.n_coords)
    grad = ca.Function("dU", [x], [ca.gradient(U_fun(x, ref[:, 0]), x)])
    Q, U = np.zeros(model.n), 0.0
    for dofs in model.mesh.element_dofs():
        Q[dofs] -= np.array(grad(e[dofs])).ravel()
        U += float(U_fun(e[dofs], ref[:, 0]))
    assert np.abs(np.array(model.elastic_force(ca.DM(e))).ravel() - Q).max() < CLOSED_FORM * np.abs(Q).max()
    assert float(model.strain_energy(ca.DM(e))) == pytest.approx(U, rel=CLOSED_FORM)


def test_differing_reference_data_are_not_folded():
    """Elements whose reference data differ (a curved mesh) keep them as a per-element input."""
    from casadi_models.beam import _fold_reference

    U_fun = SHEAR.energy_function(0.4, SECTION, Material(E=E_MOD, nu=NU, rho=RHO))
    straight = SHEAR.strain_reference(_curved_element(SHEAR, 0.4, 0.0, 0.0, np.zeros(2)), 0.4, SECTION)
    curved = SHEAR.strain_reference(_curved_element(SHEAR, 0.4, 1.5, 0.3, np.zeros(2)), 0.4, SECTION)
    ref = np.column_stack([straight, curved])
    same_U, same_ref = _fold_reference(U_fun, ref)
    assert same_U is U_fun and same_ref is ref
    assert not np.all(curved.reshape(-1, 5)[:, :4] == [1.0, 0.0, 0.0, 1.0])  # snap left it alone
