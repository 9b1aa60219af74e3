"""Equations of motion of a constrained beam and their index-reduced DAE forms.

The mechanical system is

    M e'' = Q(e, e', t, u) + C_e(e, t)' lambda,        C(e, t) = 0,

with constant M (eq. 25 with the joints' reactions). Three forms are offered to the integrator:

- ``index1``: z = [e'', lambda]; the constraints at acceleration level, optionally with
  Baumgarte terms C'' + 2 alpha C' + alpha^2 C = 0 (a critically damped drift correction).
- ``ggl``: the stabilised index-2 form of Gear, Gupta & Leimkuhler (1985): z = [e'', lambda, mu],
  e' = v + C_e' mu, with C = 0 and C' = 0 both enforced; its algebraic variables must be kept
  out of the error test.
- ``eliminate``: linear, time-independent constraints A e = b solved for dependent coordinates
  (coordinate partitioning with pivoting), leaving the ODE of the independent ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from casadi_models.linear_maps import constant_times
from casadi_models.memo import Memo
from casadi_models.vocabulary import FORMS


@dataclass(frozen=True)
class MechanicalSystem:
    """M e'' = Q + C_e' lambda, C = 0, in casadi MX symbols.

    Attributes
    ----------
    e, v : casadi.MX
        Nodal coordinates and their velocities (n x 1).
    t : casadi.MX
        Time (s), scalar.
    u : casadi.MX
        Inputs held constant by the integrator (possibly 0 x 1).
    M : casadi.DM
        Constant mass matrix (n x n).
    Q : casadi.MX
        Generalised forces (elastic, gravity, loads, damping), expression of e, v, t, u.
    C : casadi.MX
        Constraint residuals (m x 1, possibly 0 x 1), expression of e, t (and u).
    memo : Memo
        What is built once per system (DAE forms, KKT Functions, partition): every run of a
        model asks for them, and building costs milliseconds to seconds.
    """

    e: ca.MX
    v: ca.MX
    t: ca.MX
    u: ca.MX
    M: ca.DM
    Q: ca.MX
    C: ca.MX
    memo: Memo = field(default_factory=Memo, repr=False, compare=False)

    @property
    def n(self) -> int:
        """Number of nodal coordinates."""
        return self.e.numel()

    @property
    def m(self) -> int:
        """Number of constraint equations."""
        return self.C.numel()

    def constraint_derivatives(self):
        """(C_e, C', C'' - C_e e'') : Jacobian, velocity residual and acceleration remainder."""
        Ce = ca.jacobian(self.C, self.e)
        Cd = ca.jtimes(self.C, self.e, self.v) + ca.jacobian(self.C, self.t)
        Cdd_rest = ca.jtimes(Cd, self.e, self.v) + ca.jacobian(Cd, self.t)
        return Ce, Cd, Cdd_rest

    def accelerations_function(self) -> ca.Function:
        """Function (e, v, t, u) -> (a, lambda) solving the KKT system of the exact constraints.

        [M  -C_e'; C_e  0] [a; lambda] = [Q; -(C'' - C_e a)]. Used for consistent initial values
        and for the reactions of every form (lambda in N for pins). Built once per system: every
        integrator restart and every output evaluation asks for it (1.5 ms to build, 12 elements).
        """
        return self.memo.get("accelerations", self._build_accelerations_function)

    def multipliers_function(self) -> ca.Function:
        """Function (e, v, t, u) -> lambda: the KKT system's multipliers alone (N for pins).

        From M a - C_e' lambda = Q and C_e a = -(C'' - C_e a): lambda = -S^-1 ((C'' - C_e a)
        + C_e M^-1 Q), S = C_e M^-1 C_e'. For a constant C_e (every joint here) S^-1 and
        S^-1 C_e M^-1 (m x n) are computed once and lambda is two products, instead of a KKT
        factorisation per call (the outputs ask at every output time); otherwise it is the
        KKT solve of :meth:`accelerations_function`.
        """
        return self.memo.get("multipliers", self._build_multipliers_function)

    def _build_multipliers_function(self) -> ca.Function:
        args = [self.e, self.v, self.t, self.u]
        Ce, _, Cdd_rest = self.constraint_derivatives()
        if not self.m or ca.symvar(Ce):
            return ca.Function("multipliers", args, [self.accelerations_function()(*args)[1]],
                               ["e", "v", "t", "u"], ["lam"])
        Ce = np.array(ca.evalf(Ce))
        # sparse LU: casadi's default dense solve of a DM took 50 s at 200 elements (1206
        # coordinates) and was 100x less accurate (residual 1e-13 against 1e-15, measured)
        Minv_CeT = np.array(ca.solve(self.M, ca.DM(Ce.T), "csparse"))
        S_inv = np.linalg.inv(Ce @ Minv_CeT)
        R = S_inv @ Minv_CeT.T  # S^-1 C_e M^-1, M being symmetric
        lam = -(constant_times(ca.DM(S_inv), Cdd_rest) + constant_times(ca.DM(R), self.Q))
        return ca.Function("multipliers", args, [lam], ["e", "v", "t", "u"], ["lam"])

    def projection_function(self) -> ca.Function:
        """Function (e, v, t, u) -> (e_proj, v_proj) onto C = 0 and C' = 0, in the metric of M.

        e+ = e - M^-1 C_e' S^-1 C(e), then v+ = v - M^-1 C_e' S^-1 C'(e+, v), S = C_e M^-1 C_e':
        the smallest correction in kinetic-energy norm; exact in one step for constraints linear
        in e (all joints here), one Gauss-Newton step otherwise. The index-1 form holds the
        constraints only at acceleration level, so its positions drift (1.6e-8 m in 0.2 s on the
        accelerating pivot, measured); a stepper projects at every communication point.
        """
        return self.memo.get("projection", self._build_projection_function)

    def _build_projection_function(self) -> ca.Function:
        Ce, Cd, _ = self.constraint_derivatives()
        MinvCt = ca.solve(ca.MX(self.M), Ce.T)
        S = ca.mtimes(Ce, MinvCt)
        e_new = self.e - ca.mtimes(MinvCt, ca.solve(S, self.C))
        Ce_new, Cd_new = ca.substitute([Ce, Cd], [self.e], [e_new])
        MinvCt_new = ca.solve(ca.MX(self.M), Ce_new.T)
        v_new = self.v - ca.mtimes(MinvCt_new, ca.solve(ca.mtimes(Ce_new, MinvCt_new), Cd_new))
        return ca.Function("projection", [self.e, self.v, self.t, self.u], [e_new, v_new],
                           ["e", "v", "t", "u"], ["e_proj", "v_proj"])

    def _build_accelerations_function(self) -> ca.Function:
        Ce, _, Cdd_rest = self.constraint_derivatives()
        K = ca.blockcat([[ca.MX(self.M), -Ce.T], [Ce, ca.MX(self.m, self.m)]])
        sol = ca.solve(K, ca.vertcat(self.Q, -Cdd_rest))
        args = [self.e, self.v, self.t, self.u]
        return ca.Function(
            "accelerations", args, [sol[: self.n], sol[self.n :]], ["e", "v", "t", "u"],
            ["a", "lam"]
        )


@dataclass(frozen=True)
class Dae:
    """A semi-explicit DAE x' = ode(x, z, t, p), 0 = alg(x, z, t, p) for ``casadi.integrator``.

    Attributes
    ----------
    form : str
        One of :data:`FORMS`.
    x, z, t, p : casadi.MX
        Differential states, algebraic variables, time, inputs. The layout of x is the form's
        own (index-1 and GGL: [v; e]); read and make states with ``coordinates`` and ``state``.
    ode, alg : casadi.MX
        Right-hand sides.
    coordinates : casadi.Function
        (x, t, p) -> (e, v): the full nodal coordinates and velocities of a state.
    state : casadi.Function
        (e, v) -> x: the state of given coordinates (which must satisfy the constraints).
    rows : (range, range) or None
        The rows of x that hold e and v when ``coordinates`` only selects them (index-1, GGL);
        None when it computes them (eliminated).
    """

    form: str
    x: ca.MX
    z: ca.MX
    t: ca.MX
    p: ca.MX
    ode: ca.MX
    alg: ca.MX
    coordinates: ca.Function
    state: ca.Function
    rows: tuple[range, range] | None = None

    def split(self, X, t, u) -> tuple[np.ndarray, np.ndarray]:
        """(e, v), each (N, n), of the states X (nx, N) at times t (N,) s with inputs u.

        A plain selection is sliced in NumPy: the mapped Function costs 2 ms per 101 outputs of
        the default pendulum, almost all of it converting between NumPy and CasADi.
        """
        if self.rows is not None:
            X = np.asarray(X)
            return X[self.rows[0]].T, X[self.rows[1]].T
        N = np.shape(X)[1]
        u = np.asarray(u, float).reshape(-1, 1)
        e, v = self.coordinates.map(N)(X, np.reshape(t, (1, N)), np.tile(u, (1, N)))
        return np.array(e).T, np.array(v).T

    def casadi_dict(self) -> dict:
        """The dict ``casadi.integrator`` takes."""
        d = {"x": self.x, "t": self.t, "p": self.p, "ode": self.ode}
        if self.z.numel():
            d.update(z=self.z, alg=self.alg)
        return d

    def initial_algebraic(self, system: MechanicalSystem, e, v, t, u) -> np.ndarray:
        """Consistent algebraic variables at (e, v, t, u), from the exact KKT system."""
        if not self.z.numel():
            return np.zeros(0)
        a, lam = system.accelerations_function()(e, v, t, u)
        parts = [np.array(a).ravel(), np.array(lam).ravel()]
        if self.form == "ggl":
            parts.append(np.zeros(system.m))
        return np.concatenate(parts)



def index1(system: MechanicalSystem, baumgarte: float = 0.0) -> Dae:
    """Index-1 form: z = [e'', lambda], constraints at acceleration level (+ Baumgarte, 1/s)."""
    s = system
    a = ca.MX.sym("a", s.n)
    lam = ca.MX.sym("lam", s.m)
    Ce, Cd, Cdd_rest = s.constraint_derivatives()
    accel = constant_times(Ce, a) + Cdd_rest
    if baumgarte > 0:
        accel = accel + 2 * baumgarte * Cd + baumgarte**2 * s.C
    alg = ca.vertcat(constant_times(s.M, a) - s.Q - constant_times(Ce.T, lam), accel)
    return _full_dae("index1", s, ca.vertcat(a, lam), s.v, a, alg)


def ggl(system: MechanicalSystem) -> Dae:
    """Stabilised index-2 (GGL) form: z = [e'', lambda, mu], e' = v + C_e' mu, C = 0, C' = 0."""
    s = system
    a = ca.MX.sym("a", s.n)
    lam = ca.MX.sym("lam", s.m)
    mu = ca.MX.sym("mu", s.m)
    Ce, Cd, _ = s.constraint_derivatives()
    alg = ca.vertcat(constant_times(s.M, a) - s.Q - constant_times(Ce.T, lam), s.C, Cd)
    return _full_dae("ggl", s, ca.vertcat(a, lam, mu), s.v + constant_times(Ce.T, mu), a, alg)


def _full_dae(form, s: MechanicalSystem, z, ode_e, ode_v, alg) -> Dae:
    # x = [v; e], velocities first: CasADi's CSparse LU factors IDAS's Newton matrix in the
    # natural order, and eliminating each v before its e leaves the stiffness pattern in L once
    # instead of twice (L + U 3604 against 4858 nonzeros, 12 shear elements; docs/theory.md).
    x = ca.vertcat(s.v, s.e)
    ode = ca.vertcat(ode_v, ode_e)
    e, v = ca.MX.sym("e", s.n), ca.MX.sym("v", s.n)
    return Dae(
        form=form, x=x, z=z, t=s.t, p=s.u, ode=ode, alg=alg,
        coordinates=ca.Function("coordinates", [x, s.t, s.u], [s.e, s.v], ["x", "t", "p"],
                                ["e", "v"]),
        state=ca.Function("state", [e, v], [ca.vertcat(v, e)], ["e", "v"], ["x"]),
        rows=(range(s.n, 2 * s.n), range(s.n)),
    )


@dataclass(frozen=True)
class Partition:
    """Coordinate partitioning of constraints linear in e, A e = b(t, u), with constant A.

    e = e_p(t, u) + N q and v = e_p' + N w: q are the independent nodal coordinates ``ind``, the
    dependent ones (one per equation, the best-conditioned pivots of a QR with column pivoting)
    follow from them. N = [I; -A_d^-1 A_i] (permuted) keeps M's sparsity.
    """

    ind: np.ndarray
    N: ca.DM
    e_p: ca.MX
    e_p_dot: ca.MX
    e_p_ddot: ca.MX

    def reduced_mass(self, M) -> np.ndarray:
        """N' M N (kg, kg m, ...): the constant mass matrix of the independent coordinates."""
        N = np.array(self.N)
        return N.T @ np.array(M) @ N


def partition(system: MechanicalSystem) -> Partition:
    """The :class:`Partition` of ``system``'s constraints, built once per system.

    Raises ValueError when the constraints are not linear in e with a constant Jacobian.
    """
    return system.memo.get("partition", lambda: _build_partition(system))


def _build_partition(s: MechanicalSystem) -> Partition:
    import scipy.linalg as sla  # only this form needs it (0.14 s to import)

    A, b = _linear_constraints(s)
    n, m = s.n, s.m
    if m:
        _, _, piv = sla.qr(A, pivoting=True)
        dep, ind = np.sort(piv[:m]), np.sort(piv[m:])
        Ad_inv = np.linalg.inv(A[:, dep])
    else:
        dep, ind, Ad_inv = np.array([], int), np.arange(n), np.zeros((0, 0))
    N = np.zeros((n, len(ind)))
    N[ind, np.arange(len(ind))] = 1.0
    P = np.zeros((n, m))
    if m:
        N[dep, :] = -Ad_inv @ A[:, ind]
        P[dep, :] = Ad_inv
    Nd, Pd = ca.DM(ca.sparsify(ca.DM(N))), ca.DM(ca.sparsify(ca.DM(P)))
    e_p = ca.mtimes(Pd, b) if m else ca.MX.zeros(n)
    e_p_dot = ca.jacobian(e_p, s.t)
    return Partition(ind, Nd, e_p, e_p_dot, ca.jacobian(e_p_dot, s.t))


def eliminated(system: MechanicalSystem) -> Dae:
    """Reduced ODE of the independent coordinates for constraints linear in e: A e = b(t, u).

    A must be constant; b may depend on time and inputs (a moving pivot); see
    :class:`Partition`. N'MN w' = N'(Q - M e_p''); the reduced mass matrix N'MN is constant and
    inverted once.
    """
    s = system
    part = partition(s)
    ind, Nd, n = part.ind, part.N, s.n
    Mr_inv = np.linalg.inv(part.reduced_mass(s.M))
    q, w = ca.MX.sym("q", len(ind)), ca.MX.sym("w", len(ind))
    e_of_q = part.e_p + ca.mtimes(Nd, q)
    v_of_w = part.e_p_dot + ca.mtimes(Nd, w)
    Q = ca.substitute([s.Q], [s.e, s.v], [e_of_q, v_of_w])[0]
    rhs = ca.mtimes(Nd.T, Q - ca.mtimes(s.M, part.e_p_ddot))
    x = ca.vertcat(q, w)
    ode = _ode_with_jacobian(x, s, ca.DM(Mr_inv), rhs, e_of_q, v_of_w, Nd)
    e, v = ca.MX.sym("e", n), ca.MX.sym("v", n)
    return Dae(
        form="eliminate", x=x, z=ca.MX(0, 1), t=s.t, p=s.u, ode=ode, alg=ca.MX(0, 1),
        coordinates=ca.Function("coordinates", [x, s.t, s.u], [e_of_q, v_of_w],
                                ["x", "t", "p"], ["e", "v"]),
        state=ca.Function("state", [e, v], [ca.vertcat(e[ind.tolist()], v[ind.tolist()])],
                          ["e", "v"], ["x"]),
    )


def _ode_with_jacobian(x, s: MechanicalSystem, Mr_inv, rhs, e_of_q, v_of_w, Nd):
    """ode = [w; Mr^-1 rhs] as a call to a Function whose Jacobian is written out.

    Differentiated as a whole, the dense Mr^-1 makes CasADi sweep once per state; written as
    Mr^-1 (N' dQ/de N) with the sparse dQ/de, the Jacobian costs one sparse stiffness matrix
    and one dense-times-sparse product.
    """
    nq = x.numel() // 2
    ode = ca.vertcat(x[nq:], ca.mtimes(Mr_inv, rhs))
    dQ = [ca.substitute(ca.jacobian(s.Q, y), ca.vertcat(s.e, s.v), ca.vertcat(e_of_q, v_of_w))
          for y in (s.e, s.v)]
    jac_x = ca.vertcat(
        ca.horzcat(ca.MX(nq, nq), ca.MX.eye(nq)),
        ca.horzcat(*[ca.mtimes(Mr_inv, ca.mtimes(Nd.T, ca.mtimes(d, Nd))) for d in dQ]))
    args = [x, s.t, s.u]
    jac = ca.Function("jac_eliminated_ode", args + [ca.MX.sym("out_ode", ode.sparsity())],
                      [jac_x, ca.jacobian(ode, s.t), ca.jacobian(ode, s.u)],
                      ["x", "t", "p", "out_ode"], ["jac_ode_x", "jac_ode_t", "jac_ode_p"])
    f = ca.Function("eliminated_ode", args, [ode], ["x", "t", "p"], ["ode"],
                    {"custom_jacobian": jac, "jac_penalty": 0})
    return f(*args)


def _linear_constraints(s: MechanicalSystem):
    """(A, b) of C = A e - b(t, u) with constant A (numpy) and b an MX expression.

    Raises ValueError when C is not linear in e with a constant Jacobian.
    """
    if not s.m:
        return np.zeros((0, s.n)), ca.MX(0, 1)
    Ce = ca.jacobian(s.C, s.e)
    if ca.depends_on(Ce, ca.vertcat(s.e, s.t, s.u)):
        raise ValueError("form='eliminate' needs constraints linear in e with a constant "
                         "Jacobian; use 'index1' or 'ggl'")
    A = np.array(ca.Function("A", [], [Ce])()["o0"])
    b = -ca.substitute(s.C, s.e, ca.MX.zeros(s.n))
    return A, b


def build_dae(system: MechanicalSystem, form: str, baumgarte: float = 0.0) -> Dae:
    """The DAE of ``system`` in the named form (see :data:`FORMS`), built once per system, form
    and Baumgarte rate (1/s): every run of a model asks for it (2-3 ms for 12 elements)."""
    if form not in FORMS:
        raise ValueError(f"form={form!r} is not one of {FORMS}")
    key = (form, float(baumgarte) if form == "index1" else 0.0)
    build = {"index1": lambda: index1(system, baumgarte), "ggl": lambda: ggl(system),
             "eliminate": lambda: eliminated(system)}[form]
    return system.memo.get(("dae", *key), build)
