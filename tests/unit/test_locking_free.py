"""The locking-free element's energy (docs/theory.md section 16): what each locking was, gone.

    node A o~~~~~~~~~~~~~~~o node B     one element bent into a circular arc of angle dphi:
    r_x = t, r_y = n, unit, at both nodes (the exact arc's nodal values)

The paper's element stores the thickness strain of its linearly interpolated r_y in this state
(curvature-thickness locking, growing as (dphi l / h)^2); the locking-free element stores the
bending energy E I dphi^2 / (2 l) and, like the cable, the axial energy of a cubic centreline
that is not exactly the arc: membrane locking, of order (dphi^2 l / h)^2, which the two elements
share to the digit (the element's centreline energy is the cable's).
"""

import casadi as ca
import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, SHEAR_LOCKING_FREE, Material, Mesh, Section, build_beam

L_EL = 0.1  # m
STEEL = Material(E=2.1e11, nu=0.0, rho=7850.0)
ARC_ENERGY = 1e-2  # U / (E I dphi^2 / (2 l)) - 1 at dphi = 0.5 rad: measured 4.3e-3, 4.2e-7 at
# 0.1 rad: the cubic centreline through the exact nodal values is not quite the arc (O(dphi^2))
MEMBRANE_SHARED = 1e-3  # |ratio - cable's ratio| at l/h = 1000, dphi = 0.5, where both are
# 1.425 (measured 1.4250 and 1.4252 with unit tangents): the cable's own membrane locking
PAPER_LOCKED = 10.0  # the paper's element in the same state at l/h = 100: measured 242 (0.5 rad)
ZERO_MODE = 1e-9  # eigenvalues of K at rest below this fraction of the largest: rigid motions
# (the next one is 6e-7 of it for 3 elements of l/h = 33, measured)


def _arc_element(dphi: float) -> np.ndarray:
    R = L_EL / dphi

    def node(phi):
        t = np.array([np.cos(phi), np.sin(phi)])
        return np.concatenate([R * np.array([np.sin(phi), 1 - np.cos(phi)]), t, [-t[1], t[0]]])

    return np.concatenate([node(0.0), node(dphi)])


def _energy_ratio(element, dphi: float, h: float) -> float:
    section = Section(b=h, h=h)
    e0 = np.concatenate([element.reference_nodal((0, 0), 0), element.reference_nodal((L_EL, 0), 0)])
    e = _arc_element(dphi)
    if element is CABLE:
        e = np.concatenate([e[:4], e[6:10]])  # r, r_x of each node
    U = float(element.energy_function(L_EL, section, STEEL)(
        e, element.strain_reference(e0, L_EL, section)))
    return U / (STEEL.E * section.second_moment * dphi**2 / (2 * L_EL))


@pytest.mark.parametrize("h", [1e-2, 1e-3])
def test_an_arc_stores_its_bending_energy(h):
    """l/h = 10 and 100 (the circle test's 16 elements at h/L = 1/1000 have l/h = 62.5)."""
    assert _energy_ratio(SHEAR_LOCKING_FREE, 0.5, h) == pytest.approx(1.0, abs=ARC_ENERGY)


def test_what_remains_at_extreme_slenderness_is_the_cables_membrane_locking():
    ratio = _energy_ratio(SHEAR_LOCKING_FREE, 0.5, 1e-4)
    assert ratio > 1.0 + ARC_ENERGY  # present, and not the thickness locking (cable: no r_y)
    assert ratio == pytest.approx(_energy_ratio(CABLE, 0.5, 1e-4), abs=MEMBRANE_SHARED)


def test_the_paper_element_locks_in_the_same_arc():
    assert _energy_ratio(SHEAR, 0.5, 1e-3) > PAPER_LOCKED


@pytest.mark.parametrize("law", ["svk", "paper", "svk_split"])
def test_a_free_beam_has_exactly_the_three_rigid_modes(law):
    """No spurious zero-energy mode despite the nodal shear and stretch rules, for every law
    (the law does not enter this element: the energies agree)."""
    mesh = Mesh(element=SHEAR_LOCKING_FREE, n_elements=3, length=1.0)
    beam = build_beam(mesh, Section(b=0.03, h=0.03), Material(E=STEEL.E, nu=0.3, rho=STEEL.rho,
                                                                  law=law))
    e = ca.SX.sym("e", beam.n)
    K = np.array(ca.Function("K", [e], [ca.hessian(beam.strain_energy(e), e)[0]])(beam.e0))
    w = np.abs(np.linalg.eigvalsh(K))
    assert int(np.sum(w < ZERO_MODE * w.max())) == 3
