"""Rest-to-rest slewing of a pinned flexible beam by optimal control: one call that converges.

::

          y
          ^    o  tip: at rest at L (cos a, sin a) after time T, stress free
          |   /
     tau  |  /            tau(t): torque on the root cross-section (counter-clockwise)
      ->  o=============================o  tip: at rest along the reference axis at t = 0

:func:`rest_to_rest` turns the beam of a scene (pinned at its root, input ``root_torque``) by the
angle a in the time T from rest to rest, minimising int_0^T tau^2 dt, optionally with
|tau| <= a bound. The recipes that make the NLP converge live here, not in a script
(``docs/optimal_control.md`` says why each is needed):

- direct collocation, Radau IIA (degree 5 by default) on N intervals of the ODE of
  :func:`ancf_core.control.ocp.ocp_model`; the torque continuous and piecewise linear between
  the N + 1 grid times and zero at t = 0 and T;
- the free nodal vectors in magnitude-angle form
  (:class:`ancf_core.control.polar.PolarCoordinates`), the velocities scaled by the peak rigid
  rate, the torque by the peak rigid-optimal torque;
- terminal conditions on the rigid rotation and the elastic modes the grid resolves
  (omega h < :data:`MODE_CUTOFF`), about the rigidly turned rest state;
- an initial guess: the rigid sine-acceleration torque
  (:func:`ancf_core.control.slew_torques.sine_torque`, clipped to the bound) simulated by the
  project's integrator and polished by Newton on each interval's
  collocation equations; if IPOPT fails from it, one restart from the torque that is optimal for
  the arm's linear modal model (:func:`ancf_core.control.slew_torques.linear_optimum`);
- IPOPT with the exact Hessian and the options of :data:`IPOPT`.

The result is checked the way a user would: both the optimal torque and the rigid-body optimum
under the same bound are re-simulated by the project's own integrator
(:class:`ancf_core.engine.stepper.Stepper`), and the residual vibration after T is measured.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ancf_core.control.ocp import (elastic_modes, modal_projection, ocp_model, pin_inertia,
                                   rigid_rotation, stiffness)
from ancf_core.control.polar import PolarCoordinates
from casadi_models.elements import element_type
from ancf_core.control.collocation import interval_derivatives, radau_matrix
# rigid_optimum and linear_optimum are also used from here (tests, benchmarks)
from ancf_core.control.slew_torques import MODE_CUTOFF, linear_optimum, rigid_optimum, sine_torque
from ancf_core.control.resimulation import (midpoint_torques, residual_vibration, resimulate,
                                            tip_deviation)
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper

__all__ = ["RestToRest", "midpoint_torques", "residual_vibration", "resimulate", "rest_to_rest",
           "tip_deviation"]  # the re-simulation's helpers as well: their former place

DEGREE = 5  # Radau IIA stages: order 9 at the interval ends, L-stable
INTERVALS = 40  # torque intervals
SUBSTEPS = 10  # re-simulation steps per OCP interval, the torque held at each step's midpoint
# value: a piecewise-linear torque so applied gives the same residual vibration to 1 % as 40 do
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


@dataclass(frozen=True)
class RestToRest:
    """The solved task and its check by re-simulation.

    Attributes
    ----------
    converged : bool
        IPOPT reported success.
    status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations of the call (all starts).
    starts : tuple
        (guess, iterations, IPOPT status) of each start: ``"sine"``, then ``"linear"`` only if
        IPOPT failed from the first.
    objective : float
        int tau^2 dt over that of the rigid arm's optimum under the same bound (-).
    t, torque : numpy.ndarray
        Grid times (s) and torques (N m); the torque is linear in between, zero at both ends.
    residual_vibration : float
        Largest tip distance (m) from the target over
        :data:`ancf_core.control.resimulation.AFTER` s after T, the optimal torque
        re-simulated with the full model.
    rigid_residual_vibration : float
        The same for the rigid arm's optimal torque.
    prediction_error : float
        Largest tip distance (m) over the grid times between the OCP's own motion and the
        re-simulation with the full model: the transcription's error, plus, for a shear-deformable
        element, that of its quasi-static cross-sections.
    held_modes : numpy.ndarray
        Frequencies (rad/s) of the modes held at rest at T.
    wall_time : float
        Wall time (s) of the whole call: transcription, guess, IPOPT, re-simulations.
    cpu_time : float
        CPU time (s) of this process over the call (on a loaded machine, what the call cost).
    runs : dict
        The two re-simulations (``"optimal"``, ``"rigid"``) as :func:`resimulate` returns them:
        time (s), tip_x, tip_y (m), torque (N m per step), for plots.
    """

    converged: bool
    status: str
    iterations: int
    objective: float
    t: np.ndarray
    torque: np.ndarray
    residual_vibration: float
    rigid_residual_vibration: float
    held_modes: np.ndarray
    wall_time: float
    prediction_error: float = float("nan")
    cpu_time: float = float("nan")
    starts: tuple = ()
    runs: dict = field(default_factory=dict, compare=False, repr=False)


def rest_to_rest(scene, angle: float, duration: float, *, torque_bound: float | None = None,
                 intervals: int | None = None, degree: int | None = None,
                 ipopt: dict | None = None, form: str = "implicit",
                 options: SolverOptions | None = None) -> RestToRest:
    """Turn the beam of ``scene`` by ``angle`` (rad, counter-clockwise) in ``duration`` (s) from
    rest to rest, minimising int tau^2 dt with |tau| <= ``torque_bound`` (N m, optional).

    ``scene`` must pin the beam at its root (its first joint); its ``fmu.inputs`` are replaced by
    ``root_torque``. ``intervals`` (default :data:`INTERVALS`) torque intervals of Radau IIA of
    ``degree`` (default :data:`DEGREE`); ``ipopt`` adds or overrides options of :data:`IPOPT`
    (for both starts: if IPOPT fails from the sine guess, it starts once more from
    :func:`linear_optimum`; ``RestToRest.starts`` says which ran).
    ``options``: tolerances and order of the re-simulations that check the result (default
    the scene's ``[solver]``, compiled when a C compiler is found).
    Raises ValueError for a task the rigid arm cannot do within the bound.
    """
    start, cpu = time.perf_counter(), time.process_time()
    N, degree = intervals or INTERVALS, degree or DEGREE
    # The cross-section's thickness and shear modes (3.5e6 rad/s) held quasi-static: with them
    # IPOPT did not converge (docs/optimal_control.md, "The shear-deformable element")
    section = form == "implicit" and element_type(scene.beam.element).deformable_section
    ocp = ocp_model(scene, controls=["root_torque"], form=form, quasi_static_section=section)
    I_pin = pin_inertia(ocp)
    rigid = rigid_optimum(I_pin, angle, duration, torque_bound)
    tr = _transcribe(ocp, N, duration, angle, degree, torque_bound, ipopt, rigid.cost)
    if options is None:
        from ancf_core.engine.codecache import compiler

        options = SolverOptions.of(scene, compiled=compiler() is not None)
    stepper = Stepper(ocp.model, options)
    t_grid = np.linspace(0.0, duration, N + 1)
    # Two starts, measured on the tasks of benchmarks/ocp_tasks.py and the shear element (MUMPS
    # pivtol 1e-2): from the smooth sine torque every task converged but 90 degrees in 2 periods
    # with the bound (500 iterations); from the linear optimum that one converged (252) and 90
    # degrees in 4 periods took 9 iterations instead of 54, but 2 shear elements on 20 intervals
    # of degree 5 failed (the linear optimum's ramp to 22 N m in the first interval rings the
    # unresolved modes) and on degree 3 ended in a worse optimum. So the sine first, the linear
    # optimum only as the restart.
    starts = []
    for name, make in (("sine", lambda: sine_torque(t_grid, duration, I_pin, angle)),
                       ("linear", lambda: linear_optimum(ocp, angle, duration, N))):
        guess = make()
        if torque_bound is not None:
            guess = np.clip(guess, -torque_bound, torque_bound)
        sol = tr.solver(x0=_initial_guess(tr, stepper, guess), lbg=0.0, ubg=0.0,
                        lbx=tr.lbx, ubx=tr.ubx)
        stats = tr.solver.stats()
        starts.append((name, int(stats["iter_count"]), stats["return_status"]))
        if stats["success"]:
            break
    inner = tr.u_scale * np.array(sol["x"][-(N - 1):]).ravel()
    torque = np.concatenate([[0.0], inner, [0.0]])
    h = duration / N
    fine = (np.arange(N * SUBSTEPS) + 0.5) * h / SUBSTEPS
    target = scene.beam.length * np.array([np.cos(angle), np.sin(angle)])
    runs = {"optimal": resimulate(stepper, midpoint_torques(torque, duration, SUBSTEPS),
                                  h / SUBSTEPS),
            "rigid": resimulate(stepper, rigid.torque(fine), h / SUBSTEPS)}
    residual = {name: residual_vibration(run, target) for name, run in runs.items()}
    predicted = _grid_tips(tr, np.array(sol["x"]).ravel())
    resimulated = np.column_stack([runs["optimal"][k][: N * SUBSTEPS + 1 : SUBSTEPS]
                                   for k in ("tip_x", "tip_y")])
    return RestToRest(
        converged=bool(stats["success"]), status=stats["return_status"],
        iterations=sum(n for _, n, _ in starts), objective=float(sol["f"]), t=t_grid,
        torque=torque, starts=tuple(starts),
        residual_vibration=residual["optimal"], rigid_residual_vibration=residual["rigid"],
        prediction_error=float(np.hypot(*(predicted - resimulated).T).max()),
        held_modes=tr.modes, wall_time=time.perf_counter() - start,
        cpu_time=time.process_time() - cpu, runs=runs)


@dataclass
class _Transcription:
    """The NLP of one task: solver, bounds, scales and the maps between NLP and model variables."""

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
    solver: ca.Function
    defects: ca.Function  # (Z_k, x_k, u_k, u_k+1) -> collocation residuals of one interval
    lbx: np.ndarray
    ubx: np.ndarray


def _transcribe(ocp, N: int, T: float, angle: float, degree: int, bound: float | None,
                ipopt: dict | None, rigid_cost: float) -> _Transcription:
    """Direct Radau collocation (module docstring). NLP variables: per collocation point the
    polar form of q and w / rate; the N - 1 interior grid torques / u_scale."""
    nx = ocp.x.numel()
    nq, d = nx // 2, degree
    h, (tau, C) = T / N, radau_matrix(degree)
    I_pin = pin_inertia(ocp)
    u_scale, rate = abs(6.0 * I_pin * angle / T**2), 1.5 * abs(angle) / T
    x_scale = np.concatenate([np.ones(nq), rate * np.ones(nq)])
    x0, xf = ocp.x_rest, rigid_rotation(ocp, angle)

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

    polar = PolarCoordinates.of(ocp)
    # One interval's constraints in its NLP variables: the polar form of q and w / rate at its
    # d points and at its start (the previous interval's last point), the end torques / u_scale
    Vk, Vs = ca.SX.sym("V", nx, d), ca.SX.sym("V_start", nx)
    Ua, Ub = ca.SX.sym("U_a"), ca.SX.sym("U_b")

    def cartesian(v):
        return ca.vertcat(polar.q(v[:nq]), v[nq:] * rate)

    local = ca.vertcat(ca.vec(Vk), Vs, Ua, Ub)
    interval = ca.Function("interval", [local], [defects(
        ca.vertcat(*[cartesian(Vk[:, r]) for r in range(d)]), cartesian(Vs),
        u_scale * Ua, u_scale * Ub)])

    n_free = nx * N * d
    x = ca.MX.sym("x", n_free + N - 1)  # [vec(V); U]: V per point, U the interior torques
    # local variable -> index in [x; constants]: the constants are the start's polar form and a
    # zero torque (at t = 0 and T)
    start = polar.of_q(x0[:nq])
    constants = np.concatenate([start, x0[nq:] / rate, [0.0]])
    zero_torque = n_free + N - 1 + nx
    gather = np.zeros((nx * d + nx + 2, N), int)
    for k in range(N):
        gather[: nx * d, k] = np.arange(k * nx * d, (k + 1) * nx * d)
        gather[nx * d : nx * d + nx, k] = (n_free + N - 1 + np.arange(nx) if k == 0 else
                                           np.arange((k * d - 1) * nx, k * d * nx))
        gather[-2, k] = n_free + k - 1 if k > 0 else zero_torque
        gather[-1, k] = n_free + k if k < N - 1 else zero_torque
    n_dyn = nx * d * N

    omega, shapes = elastic_modes(ocp, xf)
    held = omega * h < MODE_CUTOFF
    P = ca.DM(modal_projection(ocp, shapes)[held, :])  # modal coordinates of the held modes
    V_T = x[n_free - nx : n_free]
    terminal = ca.vertcat(ca.mtimes(P, polar.q(V_T[:nq]) - xf[:nq]),
                          ca.mtimes(P, V_T[nq:] * rate) / rate)
    U = x[n_free:]
    a, b = u_scale * ca.vertcat(0, U), u_scale * ca.vertcat(U, 0)  # each interval's end torques
    J = T / N / 3.0 * ca.sum1(a**2 + a * b + b**2) / rigid_cost  # int tau^2, tau linear

    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_dyn + terminal.numel())
    blocks = interval_derivatives(interval, gather, constants, x, lam_g[:n_dyn])
    g = ca.vertcat(blocks.g, terminal)
    p = ca.MX.sym("p", 0)
    jac_g = ca.Function("nlp_jac_g", [x, p], [g, ca.vertcat(blocks.jacobian,
                                                           ca.jacobian(terminal, x))],
                        ["x", "p"], ["g", "jac_g_x"])
    lam_T = lam_g[n_dyn:]
    hessian = (blocks.hessian + ca.triu(ca.hessian(ca.dot(lam_T, terminal), x)[0])
               + lam_f * ca.triu(ca.hessian(J, x)[0]))
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hessian],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    nlp = {"x": x, "f": J, "g": g}
    limit = np.inf if bound is None else bound / u_scale
    lbx = np.concatenate([-np.inf * np.ones(n_free), -limit * np.ones(N - 1)])
    solver = ca.nlpsol("rest_to_rest", "ipopt", nlp, {**IPOPT, "jac_g": jac_g,
                                                      "hess_lag": hess_lag, **(ipopt or {})})
    return _Transcription(ocp, polar, N, d, T, h, tau, x_scale, u_scale, omega[held], solver,
                          defects, lbx, -lbx)


def _grid_tips(tr: _Transcription, x_nlp: np.ndarray) -> np.ndarray:
    """(N + 1, 2) tip positions (m) of the NLP solution ``x_nlp`` at the grid times."""
    ocp, nx, d = tr.ocp, tr.ocp.x.numel(), tr.degree
    nq = nx // 2
    V = x_nlp[: nx * tr.N * d].reshape(tr.N * d, nx).T[:, d - 1 :: d]
    p = ca.MX.sym("p", nq)
    to_q = ca.Function("to_q", [p], [tr.polar.q(p)])
    tip = ocp.output_function(["tip_x", "tip_y"])
    states = [ocp.x_rest] + [np.concatenate([np.array(to_q(v[:nq])).ravel(),
                                             v[nq:] * tr.x_scale[nq:]]) for v in V.T]
    return np.array([[float(c) for c in tip(x, 0.0)] for x in states])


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


def _initial_guess(tr: _Transcription, stepper: Stepper, grid_torques) -> np.ndarray:
    """NLP vector of ``grid_torques`` (N + 1 values, N m) and their motion.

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
