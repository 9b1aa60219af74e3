"""Products with constant sparse matrices as straight-line code (casadi_models/linear_maps.py)."""

import casadi as ca
import numpy as np

from casadi_models.linear_maps import constant_times

EXACT = 1e-14  # the same sums of products in another order: rounding of O(1) numbers only


def test_constant_product_equals_the_sparse_product():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(7, 5)) * (rng.random((7, 5)) < 0.4)
    x = ca.MX.sym("x", 5)
    f = ca.Function("f", [x], [constant_times(ca.sparsify(ca.DM(A)), x)])
    for _ in range(3):
        xv = rng.normal(size=5)
        assert np.abs(np.array(f(xv)).ravel() - A @ xv).max() < EXACT
    # an MX free of symbols (a constraint Jacobian) is evaluated once and folded the same way
    g = ca.Function("g", [x], [constant_times(ca.jacobian(ca.MX(ca.DM(A)) @ x, x), x)])
    assert np.abs(np.array(g(xv)).ravel() - A @ xv).max() < EXACT


def test_a_matrix_of_symbols_stays_a_product():
    x = ca.MX.sym("x", 2)
    A = ca.diag(x)  # depends on x: cannot be folded into literals
    f = ca.Function("f", [x], [constant_times(A, x)])
    assert np.array(f([2.0, 3.0])).ravel().tolist() == [4.0, 9.0]


def test_empty_constraint_matrices():
    """A scene without joints has a 0 x n C_e: the products are empty, not an error."""
    x = ca.MX.sym("x", 4)
    lam = ca.MX.sym("lam", 0)
    out = ca.vertcat(constant_times(ca.DM(0, 4), x), constant_times(ca.DM(4, 0), lam))
    f = ca.Function("f", [x, lam], [out])
    assert np.array(f(np.ones(4), np.zeros(0))).ravel().tolist() == [0.0] * 4
