"""The law "svk_split": St. Venant-Kirchhoff with the Poisson part on the centreline only.

psi_svk = psi_0 + psi_nu with psi_0 = E/2 (E11^2 + E22^2) + 2 mu E12^2 (full 5 x 3 rule) and
psi_nu = lambda/2 (E11 + E22)^2 - nu mu (E11^2 + E22^2) (5 points on y = 0, weight h), after the
D = D0 + Dv split of Nachbagauer, Gruber & Gerstmayr (2013); docs/theory.md section 14.

    clamp |=====================o tip  <- P (linear deflection) or M (linear rotation)
"""

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from ancf_core.scene import SceneError, load_scene
from casadi_models import CABLE, SHEAR, Material, Mesh, Section, build_beam, lame_parameters
from casadi_models.material import energy_density, poisson_density, poisson_free_density

E_MOD, NU, RHO = 2.1e11, 0.3, 7850.0  # Pa, -, kg/m^3: steel, where Poisson locking shows
L_BEAM = 1.0  # m
SEED = 2013

SPLIT_IS_EXACT = 1e-13  # psi_0 + psi_nu - psi_svk: one rounding of terms of the same size
RIGID_ENERGY = 1e-24  # U / (E V) of a rigid motion: rounding-level strains squared (1e-31 seen)
RIGID_FORCE = 1e-12  # |Q| / (E A): linear in rounding-level strains (~1e-16 seen)
UNIFORM_STRAIN = 1e-12  # the centreline rule integrates a y-independent strain exactly: rounding
SAME_AT_NU_0 = 1e-14  # at nu = 0, psi_nu = 0 and psi_0 = psi_svk: the same sums, rounding only
EXACT_BENDING = 1e-8  # linear tip moment: constant curvature is in the element's space; measured
# 2e-13 (L/h = 20) and 1.7e-10 (L/h = 500: K's conditioning grows with (L/h)^2) relative
RICHARDSON = 1e-7  # (4 w_16 - w_8)/3 against the beam formula: the error is O(h^2) with rate
# 2.000, so the extrapolation removes it; measured <= 9e-12 (L/h = 20) and <= 5e-9 (L/h = 500),
# for svk_split against Timoshenko and for svk against the locked beam
NULL_TOL = 1e-9  # rigid modes: |omega^2| relative to the first elastic one (as test_frequencies)
FREQUENCY_TOL = 1e-3  # mode 1 at 16 elements, h/L = 1/100, against Euler-Bernoulli: measured
# +6.9e-4, the element's O(h^2) error (7.6e-4 at nu = 0, docs/theory.md section 12)
LOCKED_FREQUENCY_TOL = 2e-3  # svk against the locked beam sqrt((lambda + 2 mu)/E) omega_EB:
# measured +6.7e-4


def _beam(law, nu=NU, n=2, h=0.1, angle=0.0, element=SHEAR):
    mesh = Mesh(element, n, L_BEAM, angle=angle, origin=(0.2, -0.1))
    return build_beam(mesh, Section(b=h, h=h), Material(E=E_MOD, nu=nu, rho=RHO, law=law))


def _rigid(model, angle, t):
    """Nodal coordinates of the reference rotated by ``angle`` about the root and moved by t."""
    p = model.mesh.element.coords_per_node
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s], [s, c]])
    blocks = model.e0.reshape(-1, p // 2, 2).copy()
    root = blocks[0, 0].copy()
    blocks[:, 0] = root + (blocks[:, 0] - root) @ R.T + np.asarray(t)
    blocks[:, 1:] = blocks[:, 1:] @ R.T
    return blocks.ravel()


def _energy_and_force(model):
    e = ca.MX.sym("e", model.n)
    return ca.Function("UQ", [e], [model.strain_energy(e), model.elastic_force(e)])


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.3, 0.45])
def test_the_two_parts_add_up_to_the_svk_density(nu):
    """psi_0 + psi_nu = psi_svk pointwise (E/2 - nu mu = mu), for any strain."""
    material = Material(E=E_MOD, nu=nu, rho=RHO, law="svk_split")
    svk = Material(E=E_MOD, nu=nu, rho=RHO, law="svk")
    for E11, E22, E12 in np.random.default_rng(SEED).normal(scale=0.05, size=(20, 3)):
        total = poisson_free_density(E11, E22, E12, material) + poisson_density(E11, E22, material)
        assert total == pytest.approx(energy_density(E11, E22, E12, svk), rel=SPLIT_IS_EXACT)


@pytest.mark.parametrize("mesh_angle", [0.0, 0.9])
def test_rigid_motion_has_zero_energy_and_force(mesh_angle):
    model = _beam("svk_split", angle=mesh_angle)
    UQ = _energy_and_force(model)
    V, A = L_BEAM * 0.1 * 0.1, 0.1 * 0.1
    for angle, t in [(0.7, (0.3, -1.0)), (-2.4, (0.0, 0.5)), (np.pi, (1.0, 1.0))]:
        U, Q = UQ(_rigid(model, angle, t))
        assert abs(float(U)) < RIGID_ENERGY * E_MOD * V
        assert np.abs(np.array(Q)).max() < RIGID_FORCE * E_MOD * A


def test_rigid_velocity_dissipates_nothing():
    """Kelvin-Voigt damping uses the same split: a rigid spin of a deformed beam is not damped."""
    model = _beam("svk_split")
    rng = np.random.default_rng(SEED)
    e = model.e0 + 0.02 * rng.normal(size=model.n)
    blocks = e.reshape(-1, 3, 2)
    omega = 2.0  # rad/s about the root: v = omega x (r - r_root) and omega x r_x, omega x r_y
    v = blocks.copy()
    v[:, 0] = blocks[:, 0] - blocks[0, 0]
    v = (v @ np.array([[0.0, 1.0], [-1.0, 0.0]]) * omega).ravel()
    x, xd = ca.MX.sym("e", model.n), ca.MX.sym("v", model.n)
    f = ca.Function("d", [x, xd], [model.damping_force(x, xd, 1e-3)])
    assert np.abs(np.array(f(e, v))).max() < RIGID_FORCE * E_MOD * 0.01 * 1e-3 * omega


@pytest.mark.parametrize("stretch", [(1.05, 0.98), (0.9, 1.1)])
def test_uniform_strain_stores_the_svk_energy(stretch):
    """With strains constant across the height, the centreline rule is exact: U_split = U_svk."""
    values = []
    for law in ("svk", "svk_split"):
        model = _beam(law)
        e = model.e0.reshape(-1, 3, 2).copy()
        e[:, 0, 0] = model.mesh.origin[0] + stretch[0] * (e[:, 0, 0] - model.mesh.origin[0])
        e[:, 1] *= stretch[0]
        e[:, 2] *= stretch[1]
        values.append(float(_energy_and_force(model)(e.ravel())[0]))
    assert values[1] == pytest.approx(values[0], rel=UNIFORM_STRAIN)


def test_split_law_is_the_svk_law_at_zero_poisson_ratio():
    """nu = 0: lambda = 0, psi_nu = 0 and psi_0 = psi_svk, so the two laws store the same energy."""
    models = [_beam(law, nu=0.0, n=3) for law in ("svk", "svk_split")]
    e = models[0].e0 + 0.05 * np.random.default_rng(SEED + 1).normal(size=models[0].n)
    U = [float(_energy_and_force(model)(e)[0]) for model in models]
    assert U[1] == pytest.approx(U[0], rel=SAME_AT_NU_0)


def test_cable_ignores_the_split():
    """The cable's energy uses E alone: the same for every law."""
    e = _beam("svk", element=CABLE).e0 + 0.01 * np.random.default_rng(SEED).normal(size=12)
    U = [float(_energy_and_force(_beam(law, element=CABLE))(e)[0]) for law in ("svk", "svk_split")]
    assert U[1] == U[0]


def _linear_tip(n, h, law, load):
    """Linear cantilever response (K at rest, root clamped): tip deflection under a unit tip force
    along +y, or the tip rotation under a unit counter-clockwise tip moment."""
    model = _beam(law, n=n, h=h)
    e = ca.MX.sym("e", model.n)
    K = -np.array(ca.Function("K", [e], [ca.jacobian(model.elastic_force(e), e)])(model.e0))
    root, tip = model.mesh.node_dofs("root"), model.mesh.node_dofs("tip")
    free = np.setdiff1d(np.arange(model.n), root[[0, 1, 4]])
    if load == "force":
        F = np.zeros(model.n)
        F[tip[1]] = 1.0
    else:
        F = np.array(ca.Function("Q", [e], [model.node_moment(e, "tip", 1.0)])(model.e0)).ravel()
    u = np.zeros(model.n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], F[free])
    return u[tip[1]] if load == "force" else -u[tip[4]]  # r1_y = -sin(theta)


@pytest.mark.parametrize("slenderness", [20, 500])
def test_split_law_bends_with_E_I(slenderness):
    """nu = 0.3: a tip moment turns the tip by M L/(E I), not M L/((lambda + 2 mu) I)."""
    h = L_BEAM / slenderness
    rotation = _linear_tip(4, h, "svk_split", "moment")
    assert rotation == pytest.approx(L_BEAM / (E_MOD * h**4 / 12), rel=EXACT_BENDING)


@pytest.mark.parametrize("slenderness", [20, 500])
def test_split_law_converges_to_timoshenko_with_poisson_ratio(slenderness):
    """nu = 0.3, tip force: O(h^2) to P L^3/(3 E I) + P L/(G A) (k = 1, G = mu), while svk
    converges to the locked beam with (lambda + 2 mu) I."""
    h = L_BEAM / slenderness
    I, A = h**4 / 12, h * h
    lam, mu = lame_parameters(E_MOD, NU)
    w = {law: [_linear_tip(n, h, law, "force") for n in (8, 16)] for law in ("svk", "svk_split")}
    ref = L_BEAM**3 / (3 * E_MOD * I) + L_BEAM / (mu * A)
    locked = L_BEAM**3 / (3 * (lam + 2 * mu) * I) + L_BEAM / (mu * A)
    split = w["svk_split"]
    assert np.log2((split[0] - ref) / (split[1] - ref)) == pytest.approx(2.0, abs=0.05)
    assert (4 * split[1] - split[0]) / 3 == pytest.approx(ref, rel=RICHARDSON)
    assert (4 * w["svk"][1] - w["svk"][0]) / 3 == pytest.approx(locked, rel=RICHARDSON)


def test_scenes_accept_the_split_law():
    scene = load_scene(None, overrides=["material.law=svk_split"])
    assert scene.material.law == "svk_split"
    with pytest.raises(SceneError, match="svk_split"):
        load_scene(None, overrides=["material.law=svk_splt"])


def _stiffness_and_mass(model):
    e = ca.MX.sym("e", model.n)
    K = -np.array(ca.Function("K", [e], [ca.jacobian(model.elastic_force(e), e)])(model.e0))
    return K, np.array(ca.densify(model.M))


def test_free_beam_keeps_exactly_three_rigid_modes():
    """psi_nu alone is indefinite; the sum must still leave only the two translations and the
    rotation without stiffness (linearised at rest: the centreline strain is the height mean)."""
    K, M = _stiffness_and_mass(_beam("svk_split", n=4, h=0.05))
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert np.all(np.abs(w2[:3]) < NULL_TOL * w2[3])
    assert w2[3] > 0


def test_first_bending_frequency_is_not_locked():
    """nu = 0.3, h/L = 1/100, 16 elements: omega_1 = (1.87510)^2 sqrt(E I/(rho A L^4)), where
    svk gives sqrt((lambda + 2 mu)/E) = 1.160 times that."""
    h = 0.01
    omega = {}
    for law in ("svk", "svk_split"):
        model = _beam(law, n=16, h=h)
        K, M = _stiffness_and_mass(model)
        free = np.setdiff1d(np.arange(model.n), model.mesh.node_dofs("root")[[0, 1, 4]])
        w2 = scipy.linalg.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True)
        omega[law] = np.sqrt(w2[0])
    euler_bernoulli = 1.8751040687**2 * np.sqrt(E_MOD * h**4 / 12 / (RHO * h * h * L_BEAM**4))
    lam, mu = lame_parameters(E_MOD, NU)
    assert omega["svk_split"] == pytest.approx(euler_bernoulli, rel=FREQUENCY_TOL)
    assert omega["svk"] == pytest.approx(np.sqrt((lam + 2 * mu) / E_MOD) * euler_bernoulli,
                                         rel=LOCKED_FREQUENCY_TOL)
