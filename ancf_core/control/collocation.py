"""Derivatives of a collocation NLP assembled from its intervals.

A collocation NLP's dynamics constraints are one small function D applied to every interval,
g_k = D(w_k), where w_k gathers the interval's own variables, those it shares with its
neighbours and constants. Left to CasADi's automatic differentiation of the whole MX graph, the
constraint Jacobian costs one sweep of the graph per colour of its columns (about the number of
variables per interval) and the Hessian as many forward-over-reverse sweeps: measured 0.23 s per
Jacobian on 4 cable elements, 20 intervals of Radau IIA(3), 100 times the constraints
themselves. Expanding the whole NLP to SX instead took 43 s to build there, growing with the
mesh and the grid.

:func:`interval_derivatives` differentiates D once, symbolically (SX: its Jacobian and the
upper triangle of the Hessian of lambda' D over its local variables), evaluates those on all
intervals with ``map`` and places the blocks into the NLP's sparse Jacobian and Hessian with
constant sparse maps (a sum where intervals share variables). Exact: the same numbers as
CasADi's own derivatives to round-off (``tests/unit/test_collocation.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


def radau_matrix(degree: int):
    """Radau IIA points tau (with 0 prepended) and C[j, r] = l_j'(tau_r) of their Lagrange basis."""
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    C = np.zeros((degree + 1, degree + 1))
    for j in range(degree + 1):
        basis = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        C[j] = np.polyder(basis)(tau)
    return tau, C


@dataclass(frozen=True)
class IntervalDerivatives:
    """g, its Jacobian and the upper triangle of the Hessian of lam' g, as MX expressions of
    the NLP variables ``x`` and the multipliers ``lam`` (rows of g interval after interval)."""

    g: ca.MX
    jacobian: ca.MX
    hessian: ca.MX


def interval_derivatives(D: ca.Function, gather: np.ndarray, constants, x: ca.MX,
                         lam: ca.MX) -> IntervalDerivatives:
    """The stacked constraints g = [D(w_0); D(w_1); ...] and their exact derivatives.

    ``D``: an SX Function of one input, the n_l local variables of an interval, with one output
    of n_r rows. ``gather``: (n_l, N) integer array, entry (i, k) the index of interval k's
    local variable i in z = [x; constants] (``constants``: a vector of numbers for the local
    inputs that are not NLP variables, e.g. a fixed initial state). ``x``: the NLP variables
    (MX symbol, n_x); ``lam``: multipliers of the N n_r rows (MX symbol).
    """
    gather = np.asarray(gather, int)
    n_l, N = gather.shape
    n_x = x.numel()
    constants = np.asarray(constants, float).ravel()
    if D.n_in() != 1 or D.numel_in(0) != n_l:
        raise ValueError(f"D takes one input of {n_l} local variables, not {D.name_in()}")
    w, = D.sx_in()
    r = D(w)
    n_r = r.numel()
    l = ca.SX.sym("l", n_r)
    JD = ca.Function("interval_jacobian", [w], [ca.jacobian(r, w)])
    HD = ca.Function("interval_hessian", [w, l], [ca.triu(ca.hessian(ca.dot(l, r), w)[0])])

    z = ca.vertcat(x, ca.DM(constants)) if constants.size else x
    W = ca.reshape(z[gather.ravel(order="F").tolist()], n_l, N)
    g = ca.vec(D.map(N)(W))
    L = ca.reshape(lam, n_r, N)

    # Jacobian: block k's nonzero (i, j) goes to row k n_r + i, column gather[j, k]
    sp = JD.sparsity_out(0)
    rows, cols = np.array(sp.get_triplet())
    block_rows = (rows[None, :] + n_r * np.arange(N)[:, None]).ravel()
    block_cols = gather[cols, :].T.ravel()
    J = _assemble(JD.map(N)(W), block_rows, block_cols, N * n_r, n_x)

    # Hessian: block k's nonzero (i, j) of its upper triangle goes to (gather[i, k], gather[j, k]),
    # summed where intervals share a variable (an interval's start is its predecessor's end)
    sp = HD.sparsity_out(0)
    rows, cols = np.array(sp.get_triplet())
    gi, gj = gather[rows, :].T.ravel(), gather[cols, :].T.ravel()
    H = _assemble(HD.map(N)(W, L), np.minimum(gi, gj), np.maximum(gi, gj), n_x, n_x)
    return IntervalDerivatives(g, J, H)


def _assemble(blocks: ca.MX, rows: np.ndarray, cols: np.ndarray, n_rows: int,
              n_cols: int) -> ca.MX:
    """Sparse MX matrix whose entries are the nonzeros of ``blocks`` (in their order) placed at
    (rows, cols), summed where they coincide; entries at a constant's index (>= n_rows or
    >= n_cols) are dropped."""
    values = blocks
    keep = np.flatnonzero((rows < n_rows) & (cols < n_cols))
    sp, mapping = ca.Sparsity.triplet(n_rows, n_cols, rows[keep].tolist(), cols[keep].tolist(),
                                      True)
    if sp.nnz() == 0:
        return ca.MX(n_rows, n_cols)
    S = ca.DM(ca.Sparsity.triplet(sp.nnz(), values.nnz(), list(mapping), keep.tolist()), 1.0)
    return ca.MX(sp, ca.mtimes(S, values.nz[:]))
