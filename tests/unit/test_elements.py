"""Shape functions of every element: nodal interpolation, derivatives, rigid-body modes (eqs. 3-5).

The checks follow scikit-fem's ``tests/test_elements.py``: the same properties for every element
in a loop.
"""

import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, SHEAR_LOCKING_FREE

ELEMENTS = [SHEAR, CABLE, SHEAR_LOCKING_FREE]
L_EL = 0.7  # element length (m); not 1, so that a missing factor l in S cannot cancel
H = 0.1  # section height (m) spanned by the sample points
SEED = 20010565

EXACT = 1e-13  # S is a polynomial evaluated in double precision: only rounding remains
FD_STEP = 1e-5 * L_EL  # central-difference step (m)
FD_TOL = 1e-8  # central differences: O(step^2) ~ 1e-10 truncation plus ~1e-11 rounding
FD2_STEP = 1e-3 * L_EL  # second difference: step^2 in the denominator, so a larger step
FD2_TOL = 1e-7  # S is cubic: truncation vanishes, rounding ~ eps / step^2 ~ 1e-10


def _S(element, x, y):
    return np.array(element.shape(x, y, L_EL), dtype=float)


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _rigid_element(element, angle, t):
    """Element coordinates of the straight reference element rotated by ``angle``, moved by ``t``."""
    R = _rotation(angle)
    nodes = []
    for x in (0.0, L_EL):
        position = R @ np.array([x, 0.0]) + t
        nodes.append(element.reference_nodal(position, angle))
    return np.concatenate(nodes)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_nodal_interpolation(element):
    """S e, S_x e (and S_y e for the shear element) return the nodal coordinates at the nodes."""
    e = np.random.default_rng(SEED).normal(size=element.n_coords)
    p = element.coords_per_node
    S_fun = element.shape_functions(L_EL)
    for node, x in enumerate((0.0, L_EL)):
        e_node = e[node * p : (node + 1) * p]
        S, S_x, S_y, _ = (np.array(A) for A in S_fun(x, 0.0))
        np.testing.assert_allclose(S @ e, e_node[0:2], atol=EXACT)
        np.testing.assert_allclose(S_x @ e, e_node[2:4], atol=EXACT)
        if element.deformable_section:
            np.testing.assert_allclose(S_y @ e, e_node[4:6], atol=EXACT)
            # eq. 2: the whole cross-section through a node is r + y r_y
            y = 0.3 * H
            np.testing.assert_allclose(_S(element, x, y) @ e, e_node[0:2] + y * e_node[4:6], atol=EXACT)
        else:
            np.testing.assert_allclose(S_y, 0.0, atol=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("x, y", [(0.0, 0.0), (0.13 * L_EL, -0.4 * H), (0.61 * L_EL, 0.25 * H), (L_EL, 0.5 * H)])
def test_derivatives_match_finite_differences(element, x, y):
    """dS/dx, dS/dy and d2S/dx2 of ``shape_functions`` against central differences of ``shape``."""
    _, S_x, S_y, S_xx = (np.array(A) for A in element.shape_functions(L_EL)(x, y))
    d, d2 = FD_STEP, FD2_STEP
    fd_x = (_S(element, x + d, y) - _S(element, x - d, y)) / (2 * d)
    fd_y = (_S(element, x, y + d) - _S(element, x, y - d)) / (2 * d)
    fd_xx = (_S(element, x + d2, y) - 2 * _S(element, x, y) + _S(element, x - d2, y)) / d2**2
    np.testing.assert_allclose(S_x, fd_x, atol=FD_TOL)
    np.testing.assert_allclose(S_y, fd_y, atol=FD_TOL)
    np.testing.assert_allclose(S_xx, fd_xx, atol=FD2_TOL * np.abs(S_xx).max())


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_partition_of_unity(element):
    """A unit translation of every node (slopes zero) moves every material point by exactly 1."""
    p = element.coords_per_node
    for direction in (0, 1):
        e = np.zeros(element.n_coords)
        e[[direction, p + direction]] = 1.0
        for x in np.linspace(0.0, L_EL, 7):
            for y in (-0.5 * H, 0.0, 0.3 * H):
                np.testing.assert_allclose(_S(element, x, y) @ e, np.eye(2)[direction], atol=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_rigid_body_motion_is_reproduced(element):
    """A rigidly rotated and translated reference element puts every interior point where the
    rigid motion does: r(x, y) = R [x, y] + t (eq. 5 contains the complete rigid-body modes)."""
    rng = np.random.default_rng(SEED)
    for angle, t in zip(rng.uniform(-np.pi, np.pi, 4), rng.normal(size=(4, 2))):
        e = _rigid_element(element, angle, t)
        R = _rotation(angle)
        for x in rng.uniform(0.0, L_EL, 5):
            for y in rng.uniform(-H / 2, H / 2, 3):
                expected = R @ np.array([x, y]) + t
                # the cable's section is rigid and normal: its points come from material_point
                if element.deformable_section:
                    np.testing.assert_allclose(_S(element, x, y) @ e, expected, atol=EXACT)
                r = np.array(element.material_point(e, x, y, L_EL), dtype=float).ravel()
                np.testing.assert_allclose(r, expected, atol=EXACT)
                np.testing.assert_allclose(_S(element, x, 0.0) @ e, R @ np.array([x, 0.0]) + t, atol=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_reference_nodal_is_the_rigid_frame(element):
    """reference_nodal gives r, r_x = t0 and (shear) r_y = n0 of a straight beam at an angle."""
    angle = 0.83
    e = element.reference_nodal((1.5, -2.0), angle)
    t0 = np.array([np.cos(angle), np.sin(angle)])
    np.testing.assert_allclose(e[:2], [1.5, -2.0], atol=EXACT)
    np.testing.assert_allclose(e[2:4], t0, atol=EXACT)
    if element.deformable_section:
        np.testing.assert_allclose(e[4:6], [-t0[1], t0[0]], atol=EXACT)
