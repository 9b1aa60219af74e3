"""Linearised natural frequencies of a straight beam: K = d2U/de2 at rest, M of eq. 7.

Cantilever along +x, clamped at the root: r = 0 and the cross-section orientation held, i.e.
r1_y = 0 (shear) or r2_x = 0 (cable). References:

- Euler-Bernoulli: omega_n = (beta_n L)^2 sqrt(E I / (rho A L^4)), 1 + cos(bL) cosh(bL) = 0.
- Timoshenko with rotary inertia rho I and shear stiffness k G A, G = mu: the continuum limit of
  the shear element with nu = 0. Its shear strain is uniform over the height (r_y does not vary
  with y), so k = 1 for the St. Venant-Kirchhoff law and k = 1/2 for the paper's eq. 13, which
  halves the shear energy.
"""

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from casadi_models import CABLE, SHEAR, Material, Mesh, Section, build_beam

E_MOD, RHO = 2.1e11, 7850.0  # Pa, kg/m^3 (steel)
L_BEAM = 1.0  # m
SLENDER = Section(b=0.01, h=0.01)  # h/L = 1/100: Euler-Bernoulli regime
THICK = Section(b=0.05, h=0.05)  # h/L = 1/20: shear and rotary inertia at the per cent level
MESHES = (2, 4, 8, 16)
N_MODES = 3

CABLE_TOL = 5e-3  # converged cable, 16 elements: the brief's 0.5 %; measured 4e-5 on mode 3
SHEAR_MODE1_TOL = 5e-3  # shear element, 16 elements, mode 1 against Timoshenko; measured 7.6e-4
CABLE_ORDER = 3.5  # Hermite cubics: frequency error O(h^4); measured 3.67 to 3.99 (4 -> 8 -> 16)
SHEAR_ORDER = 1.9  # linear r_y: frequency error O(h^2); measured 2.00 to 2.28 (4 -> 8 -> 16)
NULL_TOL = 1e-9  # rigid modes: |omega^2| relative to the first elastic omega^2; rounding, 2e-12 seen
LAW_RATIO_TOL = 1e-3  # discretisation errors of the two laws nearly cancel; 4e-4 seen on mode 3
BEAM_THEORY_TOL = 1e-2  # a beam element at 16 elements should be this close to Euler-Bernoulli
LOCKING_TOL = 5e-3  # measured ratio / sqrt((lambda + 2 mu)/E) - 1: 7e-4 at 16 elements


def _model(element, section, n_elements, law="svk", nu=0.0):
    return build_beam(Mesh(element, n_elements, L_BEAM), section, Material(E=E_MOD, nu=nu, rho=RHO, law=law))


def _stiffness(model):
    e = ca.MX.sym("e", model.n)
    return -np.array(ca.Function("K", [e], [ca.jacobian(model.elastic_force(e), e)])(model.e0))


def _clamped(model):
    """Root r1, r2 and the orientation coordinate: r1_y (shear) or r2_x (cable), beam along +x."""
    root = model.mesh.node_dofs("root")
    return [root[0], root[1], root[4] if model.mesh.element is SHEAR else root[3]]


def cantilever_frequencies(element, section, n_elements, law="svk", nu=0.0):
    """Lowest N_MODES angular frequencies (rad/s) of the clamped beam."""
    model = _model(element, section, n_elements, law, nu)
    K, M = _stiffness(model), np.array(ca.densify(model.M))
    free = np.setdiff1d(np.arange(model.n), _clamped(model))
    # eigenvalues 1/omega^2 of (M, K): the low modes are the large, well-resolved ones
    inv_w2 = scipy.linalg.eigh(M[np.ix_(free, free)], K[np.ix_(free, free)], eigvals_only=True)
    return 1.0 / np.sqrt(inv_w2[::-1][:N_MODES])


def euler_bernoulli(section):
    """Cantilever omega_n (rad/s), beta_n L the roots of 1 + cos(x) cosh(x) = 0."""
    roots = [scipy.optimize.brentq(lambda x: 1 + np.cos(x) * np.cosh(x), a, a + 1.0, xtol=1e-15)
             for a in (1.3, 4.2, 7.3)]
    EI, rhoA = E_MOD * section.second_moment, RHO * section.area
    return np.array(roots) ** 2 * np.sqrt(EI / (rhoA * L_BEAM**4))


def _timoshenko_determinant(omega, section, kGA):
    """Boundary determinant of the clamped-free Timoshenko beam with rotary inertia.

    EI th'' + kGA (w' - th) + rho I omega^2 th = 0, kGA (w'' - th') + rho A omega^2 w = 0; below
    the cut-off the solutions are cos, sin(beta x) and exp(-alpha x), exp(alpha (x - L)), all
    bounded on [0, L], so the determinant is well conditioned even for slender beams.
    """
    EI, rhoA, rhoI, L = E_MOD * section.second_moment, RHO * section.area, RHO * section.second_moment, L_BEAM
    w2 = omega**2
    a2, a1, a0 = EI * kGA, (EI * rhoA + rhoI * kGA) * w2, (rhoI * w2 - kGA) * rhoA * w2
    disc = np.sqrt(a1**2 - 4 * a2 * a0)
    alpha, beta = np.sqrt((disc - a1) / (2 * a2)), np.sqrt((disc + a1) / (2 * a2))
    c = (rhoA * w2 - kGA * beta**2) / (kGA * beta)  # th = c sin(bx) for w = cos(bx)
    d = (kGA * alpha**2 + rhoA * w2) / (kGA * alpha)  # th = -d exp(-ax) for w = exp(-ax)
    q, cb, sb = np.exp(-alpha * L), np.cos(beta * L), np.sin(beta * L)
    B = np.array([
        [1, 0, 1, q],  # w(0) = 0
        [0, -c, -d, d * q],  # th(0) = 0
        [c * beta * cb, c * beta * sb, alpha * d * q, alpha * d],  # th'(L) = 0: no moment
        [-(beta + c) * sb, (beta + c) * cb, (d - alpha) * q, alpha - d],  # w'(L) - th(L) = 0: no shear
    ])
    return np.linalg.det(B)


def timoshenko(section, k):
    """Cantilever omega_n (rad/s) of the Timoshenko beam, shear coefficient k, G = mu = E/2 (nu = 0)."""
    G = E_MOD / 2  # mu at nu = 0
    kGA = k * G * section.area
    out = []
    for guess in euler_bernoulli(section):  # shear and rotary inertia only lower the frequency
        grid = np.linspace(0.7 * guess, 1.001 * guess, 200)
        values = [_timoshenko_determinant(w, section, kGA) for w in grid]
        i = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[-1]
        out.append(scipy.optimize.brentq(_timoshenko_determinant, grid[i], grid[i + 1], args=(section, kGA),
                                         xtol=1e-13, rtol=1e-14))
    return np.array(out)


def _errors(element, section, reference, law="svk"):
    """(len(MESHES), N_MODES) relative frequency errors against ``reference``."""
    return np.array([np.abs(cantilever_frequencies(element, section, n, law) / reference - 1) for n in MESHES])


@pytest.mark.parametrize("element", [SHEAR, CABLE], ids=lambda el: el.name)
@pytest.mark.parametrize("law", ["svk", "paper"])
def test_free_beam_has_exactly_three_rigid_modes(element, law):
    """At rest, K of a free beam (nu > 0) has a null space of dimension 3: two translations and
    the rotation, which the reference configuration must carry without strain."""
    model = _model(element, THICK, 4, law, nu=0.3)
    w2 = scipy.linalg.eigh(_stiffness(model), np.array(ca.densify(model.M)), eigvals_only=True)
    scale = w2[3]
    assert np.all(np.abs(w2[:3]) < NULL_TOL * scale)
    assert w2[3] > 0


@pytest.mark.parametrize("law", ["svk", "paper"])
def test_cable_cantilever_converges_to_euler_bernoulli(law):
    """Slender cable cantilever (h/L = 1/100, nu = 0): errors fall 2 -> 4 -> 8 -> 16 elements at
    the O(h^4) rate of the Hermite element and are within 0.5 % at 16 elements."""
    err = _errors(CABLE, SLENDER, euler_bernoulli(SLENDER), law)
    assert np.all(np.diff(err, axis=0) < 0)
    assert np.all(np.log2(err[1:-1] / err[2:]) > CABLE_ORDER)
    assert np.all(err[-1] < CABLE_TOL)


@pytest.mark.parametrize("law, k", [("svk", 1.0), ("paper", 0.5)])
def test_shear_cantilever_converges_to_timoshenko(law, k):
    """Thick shear cantilever (h/L = 1/20, nu = 0) against Timoshenko with k = 1 (svk) or 1/2
    (paper): monotone, at the O(h^2) rate, and mode 1 within 0.5 % at 16 elements. The observed
    rate holding to 16 elements also confirms the reference."""
    err = _errors(SHEAR, THICK, timoshenko(THICK, k), law)
    assert np.all(np.diff(err, axis=0) < 0)
    assert np.all(np.log2(err[1:-1] / err[2:]) > SHEAR_ORDER)
    assert err[-1, 0] < SHEAR_MODE1_TOL


def test_shear_law_changes_the_converged_shear_stiffness():
    """At 16 elements the paper law lies below svk by what halving k does to Timoshenko."""
    svk = cantilever_frequencies(SHEAR, THICK, 16, "svk")
    paper = cantilever_frequencies(SHEAR, THICK, 16, "paper")
    expected = timoshenko(THICK, 0.5) / timoshenko(THICK, 1.0)
    np.testing.assert_allclose(paper / svk, expected, rtol=LAW_RATIO_TOL)
    assert np.all(paper < svk)


@pytest.mark.xfail(strict=True, reason="second-order element: at 16 elements (h/L = 1/20) the "
                   "errors against Timoshenko are 0.08 %, 0.52 %, 1.23 % for modes 1-3")
def test_shear_cantilever_meets_the_cable_tolerance_on_three_modes():
    """The tolerance the cable meets (0.5 % on modes 1-3 at 16 elements) is not met by the shear
    element, whose r_y is linear along the element (convergence O(h^2), not O(h^4))."""
    err = np.abs(cantilever_frequencies(SHEAR, THICK, 16) / timoshenko(THICK, 1.0) - 1)
    assert np.all(err < CABLE_TOL)


@pytest.mark.xfail(strict=True, reason="Poisson locking: plane-strain Lame constants with a "
                   "cross-section that stretches only uniformly; bending stiffness (lambda + 2 mu) I")
def test_shear_cantilever_with_poisson_ratio_matches_beam_theory():
    """nu = 0.3, slender (h/L = 1/100), 16 elements: should be within 1 % of Euler-Bernoulli with E."""
    w = cantilever_frequencies(SHEAR, SLENDER, 16, nu=0.3)
    np.testing.assert_allclose(w, euler_bernoulli(SLENDER), rtol=BEAM_THEORY_TOL)


def test_poisson_locking_stiffens_bending_by_lambda_plus_two_mu():
    """The locked bending stiffness is (lambda + 2 mu) I instead of E I: frequencies rise by
    sqrt((lambda + 2 mu) / E) (1.160 for nu = 0.3), which quantifies the xfail above."""
    nu = 0.3
    lam, mu = E_MOD * nu / ((1 + nu) * (1 - 2 * nu)), E_MOD / (2 * (1 + nu))  # eq. 13, written out
    ratio = cantilever_frequencies(SHEAR, SLENDER, 16, nu=nu) / euler_bernoulli(SLENDER)
    assert ratio[0] == pytest.approx(np.sqrt((lam + 2 * mu) / E_MOD), rel=LOCKING_TOL)
    cable = cantilever_frequencies(CABLE, SLENDER, 16, nu=nu) / euler_bernoulli(SLENDER)
    np.testing.assert_allclose(cable, 1.0, rtol=CABLE_TOL)  # the cable uses E alone: no locking
