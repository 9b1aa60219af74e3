"""Products with constant sparse matrices, generated as straight-line code."""

from __future__ import annotations

import casadi as ca


def constant_times(A, x: ca.MX) -> ca.MX:
    """A x for a matrix A that is constant: a DM, or an MX free of symbols (units: A's times x's).

    CasADi generates the MX product of a sparse constant as a walk over its pattern with a work
    vector, ~20 machine instructions per non-zero (callgrind, the mass matrix in the DAE
    residual); as an SX function of x the product is straight-line code with the non-zeros as
    literals and ones folded away. An A that depends on symbols stays a plain product.
    """
    if isinstance(A, ca.MX):
        if not A.is_empty() and ca.symvar(A):
            return ca.mtimes(A, x)
        A = ca.evalf(A)
    A = ca.DM(A)
    xs = ca.SX.sym("x", A.size2(), x.size2())
    return ca.Function("constant_times", [xs], [ca.mtimes(A, xs)])(x)
