"""The direct collocation of a rest-to-rest slew into a ``casadi.Opti``
(:mod:`ancf_core.control.slew_problem`; the recipes and why each is needed:
:mod:`ancf_core.control.rest_to_rest` and ``docs/optimal_control.md``).

::

    |-- h --|-- h --| ... N intervals of Radau IIA(d): states at d points each (polar form)
    tau_0 = 0, tau_1 ... tau_(N-1), tau_N = 0: the torque linear in between
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ancf_core.control.collocation import IntervalDerivatives, interval_derivatives, radau_matrix
from ancf_core.control.ocp import (elastic_modes, modal_projection, pin_inertia, rigid_rotation,
                                   stiffness)
from ancf_core.control.polar import PolarCoordinates
from ancf_core.control.slew_torques import MODE_CUTOFF
from ancf_core.engine.stepper import Stepper

DEGREE = 5  # Radau IIA stages: order 9 at the interval ends, L-stable
INTERVALS = 40  # torque intervals, the start of the grid choice (ancf_core.control.grid)
IPOPT = {
    "ipopt.tol": 1e-8,
    # The filter may accept up to theta_max_fact times the initial infeasibility (default 1e4).
    # Newton steps that turn nodal vectors stretch the stiff axial springs to second order; at 1e4
    # IPOPT accepted steps to infeasibility 1e3 and took 150-300 iterations to recover, at 1 it
    # took 40-120 (2 cable elements, N = 40).
    "ipopt.theta_max_fact": 1.0,
    # MUMPS pivot tolerance (default 1e-6): the collocation rows of the stiff axial modes make
    # the KKT matrix badly scaled, and with small pivots MUMPS miscounts its negative
    # eigenvalues by 1-4 whatever the Hessian's regularisation, so IPOPT raised delta_w to 1e13
    # in 14 trial factorisations per iteration and crawled. Measured, 90 degrees in 0.22 s:
    # 8 cable elements 75 iterations and 697 s CPU at 1e-4, 27 iterations and 57 s at 1e-2
    # (no regularisation; 0.5 s per iteration in MUMPS instead of 14 s); 2 elements 55
    # iterations at both (at 1e-6: 300, unconverged).
    "ipopt.mumps_pivtol": 1e-2,
    "ipopt.max_iter": 500,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",  # no banner
    "print_time": False,
}


@dataclass
class Transcription:
    """One task's collocation in an Opti: its variables, scales and the maps to the model."""

    ocp: object
    polar: PolarCoordinates
    N: int
    degree: int
    T: float
    h: float
    tau: np.ndarray
    x_scale: np.ndarray  # states x = [q; w]: 1 and 1.5 angle / T (the peak rigid rate)
    u_scale: float  # 6 I_pin angle / T^2, the peak unbounded rigid-optimal torque (N m)
    modes: np.ndarray  # omega (rad/s) of the modes held at rest at T
    defects: ca.Function  # (Z_k, x_k, u_k, u_k+1) -> collocation residuals of one interval
    blocks: IntervalDerivatives  # the collocation rows and their assembled derivatives
    lam_dyn: ca.MX  # the multipliers symbol of blocks.hessian
    V: ca.MX  # Opti variable: polar q and w / rate at every collocation point
    U: ca.MX  # Opti variable: the interior grid torques / u_scale
    bound_rows: np.ndarray  # rows of opti.g that are the torque bound
    torque: ca.MX
    tip: ca.MX
    states: ca.MX

    @property
    def n_free(self) -> int:
        """Number of state variables (all collocation points)."""
        return self.V.numel()

    @property
    def n_vars(self) -> int:
        """Number of the transcription's own variables, [V; U]: the first of ``opti.x``."""
        return self.V.numel() + self.U.numel()


def _interval(ocp, polar, d: int, h: float, x_scale, u_scale: float):
    """(defects, interval): one interval's collocation residuals in model variables (SX), and
    in its NLP variables [vec(V_k); V_start; U_a; U_b]."""
    nx = ocp.x.numel()
    nq, rate = nx // 2, x_scale[-1]
    tau, C = radau_matrix(d)
    Z, xk = ca.MX.sym("Z", nx * d), ca.MX.sym("x_k", nx)
    ua, ub = ca.MX.sym("u_a"), ca.MX.sym("u_b")  # torques at the interval's ends (N m)
    X = ca.horzcat(xk, ca.reshape(Z, nx, d))
    row_scale = _row_scales(ocp, x_scale, h)
    res = []
    for r in range(1, d + 1):
        slope, u_r = ca.mtimes(X, ca.DM(C[:, r])), ua + tau[r] * (ub - ua)
        if ocp.form == "implicit":  # h (q' - w) and h (M w' - F): sparse rows
            res.append(ocp.residual(X[:, r], slope / h, u_r) * h / row_scale)
        else:
            res.append((slope - h * ocp.f(X[:, r], u_r)) / row_scale)
    # SX, and differentiated through its full symbolic Jacobian (jac_penalty 0) rather than by
    # directional sweeps through the NLP's graph
    defects = ca.Function("defects", [Z, xk, ua, ub], [ca.vertcat(*res)]).expand(
        "defects", {"jac_penalty": 0})
    Vk, Vs = ca.SX.sym("V", nx, d), ca.SX.sym("V_start", nx)
    Ua, Ub = ca.SX.sym("U_a"), ca.SX.sym("U_b")

    def cartesian(v):
        return ca.vertcat(polar.q(v[:nq]), v[nq:] * rate)

    local = ca.vertcat(ca.vec(Vk), Vs, Ua, Ub)
    interval = ca.Function("interval", [local], [defects(
        ca.vertcat(*[cartesian(Vk[:, r]) for r in range(d)]), cartesian(Vs),
        u_scale * Ua, u_scale * Ub)])
    return tau, defects, interval


def _gather(N: int, nx: int, d: int) -> np.ndarray:
    """Local variable -> index in [V; U; constants] per interval; the constants are the start's
    polar form (nx) and a zero torque (at t = 0 and T)."""
    n_free = nx * N * d
    zero_torque = n_free + N - 1 + nx
    gather = np.zeros((nx * d + nx + 2, N), int)
    for k in range(N):
        gather[: nx * d, k] = np.arange(k * nx * d, (k + 1) * nx * d)
        gather[nx * d : nx * d + nx, k] = (n_free + N - 1 + np.arange(nx) if k == 0 else
                                           np.arange((k * d - 1) * nx, k * d * nx))
        gather[-2, k] = n_free + k - 1 if k > 0 else zero_torque
        gather[-1, k] = n_free + k if k < N - 1 else zero_torque
    return gather


def transcribe(ocp, opti: ca.Opti, N: int, T: float, angle: float, d: int,
               bound: float | None, rigid_cost: float) -> Transcription:
    """Direct Radau collocation of the slew into ``opti``: variables, the collocation rows from
    the rest start, the terminal conditions on the modes with omega h < MODE_CUTOFF, the torque
    bound, the objective int tau^2 / ``rigid_cost``."""
    nx = ocp.x.numel()
    nq, h = nx // 2, T / N
    u_scale, rate = abs(6.0 * pin_inertia(ocp) * angle / T**2), 1.5 * abs(angle) / T
    x_scale = np.concatenate([np.ones(nq), rate * np.ones(nq)])
    x0, xf = ocp.x_rest, rigid_rotation(ocp, angle)
    polar = PolarCoordinates.of(ocp)
    tau, defects, interval = _interval(ocp, polar, d, h, x_scale, u_scale)
    V, U = opti.variable(nx * N * d), opti.variable(N - 1)
    constants = np.concatenate([polar.of_q(x0[:nq]), x0[nq:] / rate, [0.0]])
    lam_dyn = ca.MX.sym("lam_dyn", nx * d * N)
    blocks = interval_derivatives(interval, _gather(N, nx, d), constants, ca.vertcat(V, U),
                                  lam_dyn)
    opti.subject_to(blocks.g == 0)
    omega, shapes = elastic_modes(ocp, xf)
    held = omega * h < MODE_CUTOFF
    P = ca.DM(modal_projection(ocp, shapes)[held, :])  # modal coordinates of the held modes
    V_T = V[nx * N * d - nx :]
    opti.subject_to(ca.vertcat(ca.mtimes(P, polar.q(V_T[:nq]) - xf[:nq]),
                               ca.mtimes(P, V_T[nq:] * rate) / rate) == 0)
    n_before = opti.ng
    if bound is not None:
        opti.subject_to(opti.bounded(-bound / u_scale, U, bound / u_scale))
    torque = u_scale * ca.vertcat(0, U, 0)
    a, b = u_scale * ca.vertcat(0, U), u_scale * ca.vertcat(U, 0)  # each interval's end torques
    # int tau^2, tau linear (written as before issue 32: IPOPT's path on the bounded tasks
    # follows round-off, 121 against 183 iterations with the same terms summed otherwise)
    opti.minimize(T / N / 3.0 * ca.sum1(a**2 + a * b + b**2) / rigid_cost)
    ends = ca.reshape(V, nx, N * d)[:, d - 1 :: d]  # each interval's last point: t_1 ... t_N
    states = ca.horzcat(ca.DM(x0), *[ca.vertcat(polar.q(ends[:nq, k]), ends[nq:, k] * rate)
                                     for k in range(N)])
    tips = ocp.output_function(["tip_x", "tip_y"]).map(N + 1)(states, ca.DM.zeros(1, N + 1))
    return Transcription(ocp, polar, N, d, T, h, tau, x_scale, u_scale, omega[held], defects,
                         blocks, lam_dyn, V, U, np.arange(n_before, opti.ng), torque,
                         ca.vertcat(*tips), states)


def _row_scales(ocp, x_scale: np.ndarray, h: float) -> np.ndarray:
    """Scales of the collocation residuals (same units as the residual rows).

    Explicit form: the state scales (the rows are x-differences). Implicit form: the q rows the
    same; a w row i of M w' = F scaled by sum_j |M_ij| times the rate scale (so that it reads
    about as the explicit form's w' - M^-1 F does), a quasi-static row (M_ii = 0) by h K_ii, so
    that its derivative by its own coordinate is 1. Measured on the bounded 2-element task of
    ``tests/test_ocp.py``: scaled by M_ii instead (the consistent mass matrix of the gradient
    coordinates is far from diagonal), IPOPT stopped at 500 iterations; by the row sums it
    converged in 115 (the explicit form: 140).
    """
    if ocp.form != "implicit":
        return x_scale
    nq = len(x_scale) // 2
    mass = np.abs(np.array(ocp.M)).sum(axis=1)
    stiff = np.abs(np.diag(stiffness(ocp, ocp.x_rest)))
    rows = np.where(ocp.quasi_static, h * stiff, mass * x_scale[nq:])
    return np.concatenate([x_scale[:nq], rows])


def initial_guess(tr: Transcription, stepper: Stepper, grid_torques) -> np.ndarray:
    """The values of [V; U] for ``grid_torques`` (N + 1 values, N m) and their motion.

    The motion at the collocation points comes from the project's integrator (the torque held at
    each sub-step's midpoint value) and is then polished by Newton on each interval's collocation
    equations, so that the guess satisfies the discrete dynamics: IPOPT starts with the terminal
    conditions as its only infeasibility.
    """
    nx, d = tr.ocp.x.numel(), tr.degree
    nq = nx // 2
    newton = ca.rootfinder("polish", "newton", tr.defects, {
        "abstol": 1e-8, "abstolStep": 1e-11, "line_search": False, "max_iter": 30,
        "error_on_fail": False})  # full steps: the line search rejects the step that first
    # overshoots the stiff axial springs, from which plain Newton converges in 3-4 iterations
    stepper.reset()
    x, columns = np.array(stepper.x), []
    for k in range(tr.N):
        ua, ub = grid_torques[k], grid_torques[k + 1]
        Z = []
        for r in range(1, d + 1):
            mid = 0.5 * (tr.tau[r] + tr.tau[r - 1])
            stepper.step((tr.tau[r] - tr.tau[r - 1]) * tr.h, [ua + mid * (ub - ua)])
            Z.append(stepper.x.copy())
        Z = np.concatenate(Z)
        polished = np.array(newton(Z, x, ua, ub)).ravel()
        if np.abs(np.array(tr.defects(polished, x, ua, ub))).max() < 1e-6:
            Z = polished
        columns.append(Z.reshape(d, nx).T)
        x = columns[-1][:, -1]
    X = np.hstack(columns)
    P = np.unwrap(np.column_stack([tr.polar.of_q(q) for q in X[:nq].T]), axis=1)
    V = np.vstack([P, X[nq:] / tr.x_scale[nq:, None]])
    inner = np.asarray(grid_torques)[1:-1] / tr.u_scale
    return np.concatenate([V.ravel(order="F"), inner])
