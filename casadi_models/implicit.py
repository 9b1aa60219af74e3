"""The equations of motion as a fully implicit DAE F(t, y, y', p) = 0, for a stepping IDA.

The same three forms as :mod:`casadi_models.dae` (one name per form: ``"index1"``, ``"ggl"``,
``"eliminate"``), written the way IDA takes them: the accelerations are y' of the velocities,
not unknowns of their own, so the Newton matrix dF/dy + c_j dF/dy' has 2n + m rows in the
index-1 form instead of 3n + m.

- ``index1``: y = [v, e, lambda]; M v' - Q - C_e' lambda = 0, e' - v = 0,
  C_e v' + (C'' - C_e e'') (+ 2 alpha C' + alpha^2 C) = 0.
- ``ggl``: y = [v, e, lambda, mu]; M v' - Q - C_e' lambda = 0, e' - v - C_e' mu = 0, C = 0,
  C' = 0 (Gear, Gupta & Leimkuhler 1985).
- ``eliminate``: the explicit ODE x' = f(x) of :func:`casadi_models.dae.eliminated`, for
  CVODE, not IDA: on the slider-crank both IDA versions measured (CasADi's and
  scikit-sundae's SUNDIALS 7.9) fail the error test on ~half their steps with this ODE in any
  form (187 289 steps, 52 s, against CVODE's 40 543 steps, 4 s; IDA on the explicit form to
  0.03 s: 243 361 residuals against CVODE's 4 695).

The unknowns are then renumbered by reverse Cuthill-McKee so that the Newton matrix is a narrow
band, whatever the mesh size: a banded LU is the cheapest direct solve for a chain of elements.
In the index-1 form the order is that of the one-step integrators' reduced matrix R (the positions
eliminated, ``ancf_core/engine/onestep_reduced.py``), each position just before its velocity: R's
half-bandwidth is then a chain's least, 7 for the cable element and 11 for the shear element, and
J's (15, 13) and (23, 21); the GGL form's J is ordered on its own, (19, 19) and (27, 27) on the
pendulums.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models.dae import FORMS, MechanicalSystem, build_dae
from casadi_models.linear_maps import constant_times


POSITION, VELOCITY, MULTIPLIER, CORRECTION = 0, 1, 2, 3
"""Kinds of unknowns: e (m, 1), v, lambda (N, N m) and GGL's velocity-level multiplier mu."""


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
    explicit : bool
        An ODE for CVODE: ``residual`` is (t, x, p) -> x' and ``newton_matrix`` (t, x, p) ->
        dx'/dx.
    rows : (numpy.ndarray, numpy.ndarray) or None
        Where e and v are in y when y holds them (index-1, GGL): ``e = y[rows[0]]``,
        ``v = y[rows[1]]``; None when they are computed (eliminated: use ``coordinates``).
    band : (int, int)
        Lower and upper half-bandwidths of the Newton matrix.
    z_exact : bool
        The consistency matrix (dF/dy' in the differential columns, dF/dy in the algebraic
        ones) of the index-1 form is constant: F is affine in those unknowns with constant
        coefficients, so one Newton step with that matrix, factored at any state, solves for
        them exactly. It holds where C_e is constant: every joint the project has (pin,
        clamp, crank, slider are linear in e); a joint between rotating bodies would not.
    """

    form: str
    residual: ca.Function
    newton_matrix: ca.Function
    coordinates: ca.Function
    consistent: ca.Function
    kinds: np.ndarray
    explicit: bool
    rows: tuple[np.ndarray, np.ndarray] | None
    band: tuple[int, int]
    z_exact: bool = False

    @property
    def algebraic(self) -> np.ndarray:
        """Indices of the algebraic unknowns of y."""
        return np.flatnonzero((self.kinds == MULTIPLIER) | (self.kinds == CORRECTION))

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
    return system.memo.get(("implicit", *key), lambda: _build(system, form, key[1]))


def _build(s: MechanicalSystem, form: str, baumgarte: float) -> ImplicitDae:
    if form == "eliminate":
        return _explicit_ode(s)
    n, m = s.n, s.m
    vd, ed = ca.MX.sym("vd", n), ca.MX.sym("ed", n)
    e, v = ca.MX.sym("e0", n), ca.MX.sym("v0", n)
    a, lam = s.accelerations_function()(e, v, s.t, s.u)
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
        y0, yp0, n_alg = [v, e, lam, ca.MX.zeros(m)], [a, v, ca.MX.zeros(2 * m)], m
    coords = (s.e, s.v)
    y, yp, F = ca.vertcat(*y), ca.vertcat(*yp), ca.vertcat(*F)
    N = y.numel()
    kinds = np.array([VELOCITY] * n + [POSITION] * n + [MULTIPLIER] * m
                     + [CORRECTION] * (m if form == "ggl" else 0))
    pattern = ca.jacobian(F, y).sparsity() + ca.jacobian(F, yp).sparsity()
    order = _reduced_banded_order(pattern, n, m) if form == "index1" else _banded_order(pattern)
    inverse = np.argsort(order)
    yb, ypb = ca.MX.sym("y", N), ca.MX.sym("yp", N)
    Fb, eb, vb = ca.substitute([F[order.tolist()], *coords], [y, yp],
                               [yb[inverse.tolist()], ypb[inverse.tolist()]])
    cj = ca.MX.sym("cj")
    J = ca.jacobian(Fb, yb) + cj * ca.jacobian(Fb, ypb)
    # index-1: dF/dz = [M 0 -C_e'; 0 I 0; C_e 0 0] by construction (Q and C''_rest are of e, v,
    # t, u only), constant with M (a DM) when C_e is: asked of C_e, as CasADi's MX Jacobian of F
    # depends on y structurally where its values do not (the M rows of the mass products)
    z_exact = form == "index1" and not ca.depends_on(Ce, ca.vertcat(s.e, s.v, s.t, s.u))
    rows, cols = J.sparsity().get_triplet()
    band = (max(0, int(np.max(np.subtract(rows, cols)))),
            max(0, int(np.max(np.subtract(cols, rows)))))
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
        explicit=False,
        rows=(inverse[n : 2 * n], inverse[:n]),
        band=band,
        z_exact=z_exact,
    )


def _explicit_ode(s: MechanicalSystem) -> ImplicitDae:
    d = build_dae(s, "eliminate")
    k = d.x.numel() // 2
    e, v = ca.MX.sym("e0", s.n), ca.MX.sym("v0", s.n)
    x0 = d.state(e, v)
    xdot0 = ca.substitute(d.ode, ca.vertcat(d.x), x0)
    J = ca.jacobian(d.ode, d.x)
    return ImplicitDae(
        form="eliminate",
        residual=ca.Function("explicit_rhs", [d.t, d.x, d.p], [d.ode], ["t", "x", "p"], ["ode"]),
        newton_matrix=ca.Function("explicit_jacobian", [d.t, d.x, d.p], [J],
                                  ["t", "x", "p"], ["J"]),
        coordinates=ca.Function("explicit_coordinates", [d.x, d.t, d.p],
                                list(d.coordinates(d.x, d.t, d.p)), ["y", "t", "p"], ["e", "v"]),
        consistent=ca.Function("explicit_consistent", [e, v, d.t, d.p], [x0, xdot0],
                               ["e", "v", "t", "p"], ["y", "yp"]),
        kinds=np.array([POSITION] * k + [VELOCITY] * k),
        explicit=True,
        rows=None,
        band=(2 * k - 1, 2 * k - 1),  # dense: the reduced mass matrix's inverse couples all
    )


def _banded_order(pattern: ca.Sparsity) -> np.ndarray:
    """Reverse Cuthill-McKee order of a square pattern's symmetrised graph (:func:`_rcm`),
    each component from a vertex of least degree: the GGL form's. From the narrower end
    (:func:`_rcm`'s ``ends``) its band narrows (32 to 28 on the shipped tip-moment
    cantilever), but scikit-sundae's IDA then failed the first step of the stiff steel shear
    cantilever of ``tests/integration/test_methods_agree.py`` (h 4.8e-20 s): not taken."""
    rows, cols = pattern.get_triplet()
    return _rcm(_neighbours(pattern.size1(), rows, cols), ends=False)


def _reduced_banded_order(pattern: ca.Sparsity, n: int, m: int) -> np.ndarray:
    """An order of the index-1 form's y = [v, e, lambda] (``pattern``: its Newton matrix's,
    n coordinates, m multipliers) whose one-step Newton solve on R, the positions eliminated
    through their kinematic rows (``ancf_core/engine/onestep_reduced.py``), is a narrow band:
    reverse Cuthill-McKee on R's own graph (velocities and multipliers, each position's
    couplings on its velocity), each position placed just before its velocity. R's band is
    then its own RCM's, not what is left of J's: half-bandwidth 7 on the cable element's
    meshes against 9, 11 on the shear element's against 15; J's is at most 2 R's + 1 (15 and
    23 against 15 and 22)."""
    rows, cols = pattern.get_triplet()
    fold = lambda k: k if k < n else k - n  # noqa: E731 - e_j on v_j, lambda_k at n + k
    kept = [(fold(i), fold(j)) for i, j in zip(rows, cols) if not n <= i < 2 * n]
    order = []
    for u in _rcm(_neighbours(n + m, *zip(*kept))):
        order.extend((n + u, u) if u < n else (u + n,))
    return np.array(order, int)


def _neighbours(size: int, rows, cols) -> list[set]:
    """The symmetrised graph of a pattern's off-diagonal nonzeros (``rows``, ``cols``)."""
    neighbours = [set() for _ in range(size)]
    for i, j in zip(rows, cols):
        if i != j:
            neighbours[i].add(j)
            neighbours[j].add(i)
    return neighbours


def _levels(neighbours: list[set], start: int) -> dict:
    """Breadth-first depth of each vertex reached from ``start``."""
    depth, queue = {start: 0}, [start]
    for vertex in queue:
        for w in neighbours[vertex]:
            if w not in depth:
                depth[w] = depth[vertex] + 1
                queue.append(w)
    return depth


def _peripheral(neighbours: list[set], degree: list, start: int) -> tuple[int, int]:
    """Two pseudo-peripheral vertices of ``start``'s component, the ends of its longest
    breadth-first level structure (George & Liu 1979): from its deepest level the vertex of
    least degree, while that deepens it."""
    depth = _levels(neighbours, start)
    while True:
        deepest = max(depth.values())
        far = min((v for v, k in depth.items() if k == deepest), key=degree.__getitem__)
        far_depth = _levels(neighbours, far)
        if max(far_depth.values()) <= deepest:
            return start, far
        start, depth = far, far_depth


def _cuthill_mckee(neighbours: list[set], degree: list, start: int, seen: list) -> list:
    """Breadth first from ``start`` over the unseen vertices, neighbours by increasing degree
    (``seen`` marked on the way)."""
    seen[start] = True
    queue = [start]
    for vertex in queue:
        for w in sorted(neighbours[vertex], key=degree.__getitem__):
            if not seen[w]:
                seen[w] = True
                queue.append(w)
    return queue


def _width(neighbours: list[set], part: list) -> int:
    """The largest |i - j| over the edges within ``part`` in its order."""
    at = {v: k for k, v in enumerate(part)}
    return max((abs(at[v] - at[w]) for v in part for w in neighbours[v] if w in at), default=0)


def _rcm(neighbours: list[set], ends: bool = True) -> np.ndarray:
    """Reverse Cuthill-McKee order of a graph: per component breadth first, with ``ends``
    from the one of its two pseudo-peripheral vertices (:func:`_peripheral`) whose order is
    the narrower, else from a vertex of least degree; neighbours by increasing degree;
    reversed. From a vertex of least degree a cable mesh's R got half-bandwidth 9, from the
    free end 8, from the pinned end 7 (its multipliers next to the pin's velocities).
    (Written out: SciPy's csgraph would load SciPy's sparse module into every model's process
    for 40 lines.)"""
    n = len(neighbours)
    degree = [len(s) for s in neighbours]
    seen, order = [False] * n, []
    for first in sorted(range(n), key=degree.__getitem__):
        if seen[first]:
            continue
        parts = []
        starts = _peripheral(neighbours, degree, first) if ends else (first,)
        for start in dict.fromkeys(starts):
            trial = list(seen)
            parts.append(_cuthill_mckee(neighbours, degree, start, trial))
        best = min(parts, key=lambda part: _width(neighbours, part))
        for v in best:
            seen[v] = True
        order.extend(best)
    return np.array(order[::-1], int)
