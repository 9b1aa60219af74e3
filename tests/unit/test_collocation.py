"""The interval-assembled derivatives of a collocation NLP against CasADi's own AD of the whole
NLP (ancf_core.control.collocation)."""

import casadi as ca
import numpy as np

from ancf_core.control.collocation import interval_derivatives, radau_matrix


def test_assembled_jacobian_and_hessian_are_casadis_own():
    """A chain of nonlinear intervals sharing their end variables, with a constant start:
    g, dg/dx and triu(d2 lam'g / dx2) equal CasADi's derivatives of the stacked g. Round-off
    only: the same operations summed in another order (1e-13 of entries of order 1-10)."""
    n, N = 3, 5
    w = ca.SX.sym("w", 2 * n)  # [start; end] of an interval
    a, b = w[:n], w[n:]
    D = ca.Function("D", [w], [ca.vertcat(b - a - 0.1 * ca.sin(a * b[::-1]), ca.sum1(b**3))])
    x = ca.MX.sym("x", n * N)
    start = np.array([0.3, -0.2, 0.5])
    # interval k: start = previous end (the constant for k = 0), end = x[k n : (k + 1) n]
    gather = np.zeros((2 * n, N), int)
    for k in range(N):
        gather[:n, k] = n * N + np.arange(n) if k == 0 else np.arange((k - 1) * n, k * n)
        gather[n:, k] = np.arange(k * n, (k + 1) * n)
    lam = ca.MX.sym("lam", N * (n + 1))
    d = interval_derivatives(D, gather, start, x, lam)
    stacked = ca.vertcat(*[D(ca.vertcat(start if k == 0 else x[(k - 1) * n:k * n],
                                        x[k * n:(k + 1) * n])) for k in range(N)])
    f = ca.Function("f", [x, lam], [d.g, d.jacobian, d.hessian])
    ref = ca.Function("ref", [x, lam], [stacked, ca.jacobian(stacked, x),
                                        ca.triu(ca.hessian(ca.dot(lam, stacked), x)[0])])
    rng = np.random.default_rng(1)
    xv, lv = rng.normal(size=n * N), rng.normal(size=N * (n + 1))
    for mine, theirs in zip(f(xv, lv), ref(xv, lv)):
        np.testing.assert_allclose(np.array(ca.densify(mine)), np.array(ca.densify(theirs)),
                                   rtol=1e-12, atol=1e-13)


def test_radau_differentiation_matrix_is_exact_on_polynomials():
    """sum_j C[j, r] p(tau_j) = p'(tau_r) for every polynomial of degree <= d."""
    tau, C = radau_matrix(3)
    for k in range(4):
        np.testing.assert_allclose(tau**k @ C, k * tau ** max(k - 1, 0) * (k > 0), atol=1e-12)
