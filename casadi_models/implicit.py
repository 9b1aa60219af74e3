"""The equations of motion as a fully implicit DAE F(t, y, y', p) = 0, for a stepping IDA.

The same three forms as :mod:`casadi_models.dae` (one name per form: ``"index1"``, ``"ggl"``,
``"eliminated"``), written the way IDA takes them: the accelerations are y' of the velocities,
not unknowns of their own, so the Newton matrix dF/dy + c_j dF/dy' has 2n + m rows in the
index-1 form instead of 3n + m, and the eliminated form keeps the sparse reduced mass matrix
N'MN on the left instead of its dense inverse on the right.

- ``index1``: y = [v, e, lambda]; M v' - Q - C_e' lambda = 0, e' - v = 0,
  C_e v' + (C'' - C_e e'') (+ 2 alpha C' + alpha^2 C) = 0.
- ``ggl``: y = [v, e, lambda, mu]; M v' - Q - C_e' lambda = 0, e' - v - C_e' mu = 0, C = 0,
  C' = 0 (Gear, Gupta & Leimkuhler 1985).
- ``eliminated``: y = [w, q]; N'MN w' - N'(Q - M e_p'') = 0, q' - w = 0
  (:class:`casadi_models.dae.Partition`).

The unknowns are then renumbered by reverse Cuthill-McKee so that the Newton matrix is a narrow
band (half-bandwidth about 22 for 12 shear elements, whatever the mesh size): a banded LU is the
cheapest direct solve for a chain of elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models.dae import FORMS, MechanicalSystem, partition
from casadi_models.linear_maps import constant_times


POSITION, VELOCITY, MULTIPLIER = 0, 1, 2


@dataclass(frozen=True)
class ImplicitDae:
    """F(t, y, y', p) = 0 with its Newton matrix, in banded unknown order.

    Attributes
    ----------
    form : str
        One of :data:`casadi_models.dae.FORMS`.
    residual : casadi.Function
        (t, y, yp, p) -> F.
    newton_matrix : casadi.Function
        (t, y, yp, p, cj) -> dF/dy + cj dF/dy' (sparse, pattern ``band`` wide).
    coordinates : casadi.Function
        (y, t, p) -> (e, v): nodal coordinates (m, 1) and velocities.
    consistent : casadi.Function
        (e, v, t, p) -> (y, yp): exactly consistent values from the KKT system of the exact
        constraints (e, v must satisfy C = 0, C' = 0).
    kinds : numpy.ndarray
        What each unknown of y is: :data:`POSITION` (m, 1), :data:`VELOCITY` or
        :data:`MULTIPLIER` (N, ...; algebraic, to keep out of IDA's error test).
    rows : (numpy.ndarray, numpy.ndarray) or None
        Where e and v are in y when y holds them (index-1, GGL): ``e = y[rows[0]]``,
        ``v = y[rows[1]]``; None when they are computed (eliminated: use ``coordinates``).
    band : (int, int)
        Lower and upper half-bandwidths of the Newton matrix.
    """

    form: str
    residual: ca.Function
    newton_matrix: ca.Function
    coordinates: ca.Function
    consistent: ca.Function
    kinds: np.ndarray
    rows: tuple[np.ndarray, np.ndarray] | None
    band: tuple[int, int]

    @property
    def algebraic(self) -> np.ndarray:
        """Indices of the algebraic unknowns of y."""
        return np.flatnonzero(self.kinds == MULTIPLIER)

    @property
    def size(self) -> int:
        """Number of unknowns of y."""
        return self.residual.size1_in(1)


def implicit_dae(system: MechanicalSystem, form: str, baumgarte: float = 0.0) -> ImplicitDae:
    """The implicit DAE of ``system`` in the named form (Baumgarte rate in 1/s, index-1 only),
    built once per system, form and rate."""
    if form not in FORMS:
        raise ValueError(f"form={form!r} is not one of {FORMS}")
    key = (form, float(baumgarte) if form == "index1" else 0.0)
    cache = system.__dict__.setdefault("_implicit", {})  # a cache, not a field of the frozen system
    if key not in cache:
        cache[key] = _build(system, form, key[1])
    return cache[key]


def _build(s: MechanicalSystem, form: str, baumgarte: float) -> ImplicitDae:
    n, m = s.n, s.m
    vd, ed = ca.MX.sym("vd", n), ca.MX.sym("ed", n)
    e, v = ca.MX.sym("e0", n), ca.MX.sym("v0", n)
    a, lam = s.accelerations_function()(e, v, s.t, s.u)
    if form == "eliminated":
        y, yp, F, coords, y0, yp0, n_alg = _eliminated(s, e, v, a)
        n_pos = y[1].numel()
    else:
        Ce, Cd, Cdd_rest = s.constraint_derivatives()
        lam_s = ca.MX.sym("lam", m)
        y, yp = [s.v, s.e, lam_s], [vd, ed, ca.MX.sym("lamd", m)]
        dynamics = constant_times(s.M, vd) - s.Q - constant_times(Ce.T, lam_s)
        if form == "index1":
            accel = constant_times(Ce, vd) + Cdd_rest
            if baumgarte > 0:
                accel = accel + 2 * baumgarte * Cd + baumgarte**2 * s.C
            F = [dynamics, ed - s.v, accel]
            y0, yp0, n_alg = [v, e, lam], [a, v, ca.MX.zeros(m)], m
        else:
            mu = ca.MX.sym("mu", m)
            y.append(mu)
            yp.append(ca.MX.sym("mud", m))
            F = [dynamics, ed - s.v - constant_times(Ce.T, mu), s.C, Cd]
            y0, yp0, n_alg = [v, e, lam, ca.MX.zeros(m)], [a, v, ca.MX.zeros(2 * m)], 2 * m
        coords = (s.e, s.v)
        n_pos = n
    y, yp, F = ca.vertcat(*y), ca.vertcat(*yp), ca.vertcat(*F)
    N = y.numel()
    kinds = np.array([VELOCITY] * n_pos + [POSITION] * n_pos + [MULTIPLIER] * n_alg)
    order = _banded_order(ca.jacobian(F, y).sparsity() + ca.jacobian(F, yp).sparsity())
    inverse = np.argsort(order)
    yb, ypb = ca.MX.sym("y", N), ca.MX.sym("yp", N)
    Fb, eb, vb = ca.substitute([F[order.tolist()], *coords], [y, yp],
                               [yb[inverse.tolist()], ypb[inverse.tolist()]])
    cj = ca.MX.sym("cj")
    J = ca.jacobian(Fb, yb) + cj * ca.jacobian(Fb, ypb)
    rows, cols = J.sparsity().get_triplet()
    band = (max(0, int(np.max(np.subtract(rows, cols)))), max(0, int(np.max(np.subtract(cols, rows)))))
    p = s.u
    return ImplicitDae(
        form=form,
        residual=ca.Function("implicit_residual", [s.t, yb, ypb, p], [Fb],
                             ["t", "y", "yp", "p"], ["F"]),
        newton_matrix=ca.Function("implicit_newton", [s.t, yb, ypb, p, cj], [J],
                                  ["t", "y", "yp", "p", "cj"], ["J"]),
        coordinates=ca.Function("implicit_coordinates", [yb, s.t, p], [eb, vb],
                                ["y", "t", "p"], ["e", "v"]),
        consistent=ca.Function("implicit_consistent", [e, v, s.t, p],
                               [ca.vertcat(*y0)[order.tolist()], ca.vertcat(*yp0)[order.tolist()]],
                               ["e", "v", "t", "p"], ["y", "yp"]),
        kinds=kinds[order],
        rows=None if form == "eliminated" else (inverse[n : 2 * n], inverse[:n]),
        band=band,
    )


def _eliminated(s: MechanicalSystem, e, v, a):
    part = partition(s)
    ind, Nd = part.ind.tolist(), part.N
    k = len(ind)
    q, w = ca.MX.sym("q", k), ca.MX.sym("w", k)
    qd, wd = ca.MX.sym("qd", k), ca.MX.sym("wd", k)
    e_of_q = part.e_p + ca.mtimes(Nd, q)
    v_of_w = part.e_p_dot + ca.mtimes(Nd, w)
    Q = ca.substitute([s.Q], [s.e, s.v], [e_of_q, v_of_w])[0]
    Mr = ca.DM(ca.sparsify(ca.DM(part.reduced_mass(s.M))))
    rhs = ca.mtimes(Nd.T, Q - ca.mtimes(s.M, part.e_p_ddot))
    F = [constant_times(Mr, wd) - rhs, qd - w]
    # e_p is zero in the independent rows (it lives in the dependent ones), so q = e[ind] and
    # w' = e''[ind]
    return ([w, q], [wd, qd], F, (e_of_q, v_of_w), [v[ind], e[ind]], [a[ind], v[ind]], 0)


def _banded_order(pattern: ca.Sparsity) -> np.ndarray:
    """Reverse Cuthill-McKee order of a square pattern's symmetrised graph."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    rows, cols = pattern.get_triplet()
    A = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(pattern.size1(), pattern.size2()))
    return np.asarray(reverse_cuthill_mckee((A + A.T).tocsr(), symmetric_mode=True), int)
