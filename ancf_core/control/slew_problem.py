"""The rest-to-rest slew as an open ``casadi.Opti`` problem: the transcription of
:func:`ancf_core.control.rest_to_rest.rest_to_rest` as a building block (issue 32).

::

    prob = slew_problem(scene, angle, T)        # dynamics, rest start, terminal modes, bounds,
    prob.opti.subject_to(...)                   # scaling, guess and IPOPT options already set
    prob.opti.minimize(prob.opti.f + ...)       # prob.torque, prob.tip, prob.states: Opti MX
    r = prob.solve()                            # RestToRest, re-simulated by the project

:func:`slew_problem` builds what the module docstring of
:mod:`ancf_core.control.rest_to_rest` lists (every recipe and why) into ``prob.opti``; the user
adds objective terms and constraints in the Opti's own language. ``prob.solve()`` solves the
Opti as it then is, with the collocation constraints' exact derivatives assembled from one
interval (:mod:`ancf_core.control.collocation`) and CasADi's own derivatives of everything
else (the terminal conditions, the objective, the user's additions), restarts once from the
linear modal optimum if IPOPT fails, and re-simulates the optimum with the project's
integrator (:mod:`ancf_core.control.slew_check`). ``prob.opti.solve()`` also works (CasADi's
derivatives of the whole graph: the same NLP, slower per iteration).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ancf_core.control.grid import choose_intervals
from ancf_core.control.ocp import ocp_model, pin_inertia
from ancf_core.control.slew_check import RestToRest, check
from ancf_core.control.slew_torques import linear_optimum, rigid_optimum, sine_torque
from ancf_core.control.transcription import (DEGREE, INTERVALS, IPOPT, Transcription,
                                             initial_guess, transcribe)
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from casadi_models.elements import element_type

__all__ = ["RestToRest", "SlewProblem", "slew_problem"]


@dataclass(frozen=True)
class SlewProblem:
    """A rest-to-rest slew, transcribed and open for changes (module docstring).

    Attributes
    ----------
    opti : casadi.Opti
        Variables: the states at every collocation point (polar positions, rates over the rate
        scale) and the N - 1 interior grid torques over the torque scale. Constraints in this
        order: the collocation equations from the rest start, the terminal conditions on the
        held modes, |tau| <= torque_bound (when given). Objective ``opti.f``: int tau^2 dt over
        ``cost_scale`` (1.0 = the rigid optimum). Initial guess and IPOPT options set.
    t : numpy.ndarray
        Grid times (s), N + 1.
    torque : casadi.MX
        The torque at ``t`` (N m), (N + 1) x 1; zero at both ends, linear in between.
    tip : casadi.MX
        2 x (N + 1) tip positions (m) at ``t``.
    states : casadi.MX
        The model's states x = [q; w] (:func:`ancf_core.control.ocp.ocp_model`, Cartesian) at
        ``t``, n_x x (N + 1).
    held_modes : numpy.ndarray
        Frequencies (rad/s) of the modes held at rest at T (omega h below the cutoff).
    cost_scale : float
        int tau^2 dt of the rigid arm's optimum under the same bound (N^2 m^2 s).
    """

    opti: ca.Opti
    t: np.ndarray
    torque: ca.MX
    tip: ca.MX
    states: ca.MX
    held_modes: np.ndarray
    cost_scale: float
    _setup: dict = field(repr=False, compare=False)

    def solve(self) -> RestToRest:
        """Solve ``opti`` as it is now (IPOPT, the options set on the problem), from its
        initial guess, once more from the other start (:func:`first_start`) if that fails,
        and check the result by re-simulation (:class:`RestToRest`)."""
        s = self._setup
        start, cpu = time.perf_counter(), time.process_time()
        solver, bounds = _solver(self)
        x0 = np.array(self.opti.value(self.opti.x, self.opti.initial())).ravel()
        tr: Transcription = s["transcription"]
        starts = []
        order = (s["first"], "sine" if s["first"] == "linear" else "linear")
        for name in order:
            if name != s["first"]:
                x0[: tr.n_vars] = initial_guess(tr, s["stepper"],
                                                _guess(name, tr, self.t, s["angle"], s["bound"]))
            sol = solver(x0=x0, **bounds)
            stats = solver.stats()
            starts.append((name, int(stats["iter_count"]), stats["return_status"]))
            if stats["success"]:
                break
        x_opt = np.array(sol["x"]).ravel()
        return check(tr, s["stepper"], s["rigid"], s["scene"], s["angle"], x_opt[: tr.n_vars],
                     float(sol["f"]), stats, starts, start - s["build_wall"],
                     cpu - s["build_cpu"])


def slew_problem(scene, angle: float, duration: float, *, torque_bound: float | None = None,
                 intervals: int | None = None, degree: int | None = None,
                 ipopt: dict | None = None, form: str = "implicit",
                 options: SolverOptions | None = None) -> SlewProblem:
    """The transcribed slew of ``scene``'s beam by ``angle`` (rad, ccw) in ``duration`` (s) from
    rest to rest, min int tau^2 dt with |tau| <= ``torque_bound`` (N m, optional), as an open
    :class:`SlewProblem`; the arguments are those of
    :func:`ancf_core.control.rest_to_rest.rest_to_rest`.

    ``intervals=None``: :data:`INTERVALS`, refined until every mode the torque excites is held
    (:func:`ancf_core.control.grid.choose_intervals`). ``degree``: Radau IIA stages (default
    :data:`DEGREE`). ``ipopt`` adds or overrides options of :data:`IPOPT`. ``options``: the
    re-simulations' tolerances (default the scene's ``[solver]``, compiled when a C compiler is
    found). Raises ValueError for a task the rigid arm cannot do within the bound.
    """
    build_wall, build_cpu = time.perf_counter(), time.process_time()
    # The cross-section's thickness and shear modes (3.5e6 rad/s) held quasi-static: with them
    # IPOPT did not converge (docs/optimal_control.md, "The shear-deformable element")
    section = form == "implicit" and element_type(scene.beam.element).deformable_section
    ocp = ocp_model(scene, controls=["root_torque"], form=form, quasi_static_section=section)
    I_pin = pin_inertia(ocp)
    rigid = rigid_optimum(I_pin, angle, duration, torque_bound)
    N = intervals or choose_intervals(ocp, angle, duration, rigid, INTERVALS)
    opti = ca.Opti()
    tr = transcribe(ocp, opti, N, duration, angle, degree or DEGREE, torque_bound, rigid.cost)
    if options is None:
        from ancf_core.engine.codecache import compiler

        options = SolverOptions.of(scene, compiled=compiler() is not None)
    stepper = Stepper(ocp.model, options)
    t = np.linspace(0.0, duration, N + 1)
    first = first_start(scene.beam.element)
    opti.set_initial(ca.vertcat(tr.V, tr.U),
                     initial_guess(tr, stepper, _guess(first, tr, t, angle, torque_bound)))
    opti.solver("ipopt", {**IPOPT, **(ipopt or {})})
    setup = {"transcription": tr, "stepper": stepper, "rigid": rigid, "scene": scene,
             "angle": angle, "bound": torque_bound, "ipopt": {**IPOPT, **(ipopt or {})},
             "first": first,
             "build_wall": time.perf_counter() - build_wall,
             "build_cpu": time.process_time() - build_cpu}
    return SlewProblem(opti=opti, t=t, torque=tr.torque, tip=tr.tip, states=tr.states,
                       held_modes=tr.modes, cost_scale=rigid.cost, _setup=setup)


def first_start(element: str) -> str:
    """The torque IPOPT starts from for a beam of ``element``: ``"linear"``, the optimum of the
    linear modal model (:func:`ancf_core.control.slew_torques.linear_optimum`), for the cable, whose
    bending that model is; ``"sine"``, the rigid slew's sine torque, for the shear elements,
    whose sections it holds quasi-static. On the cable arm (90 degrees in 0.22 s) the linear
    start reached the same optimum in 7 iterations and 136 s CPU on 16 elements against 51 and
    2979 s from the sine (from its 1.6x the optimal cost the filter cut the Newton steps to
    1/128-1/64, and the watchdog's full step landed at infeasibility 5e2, the Hessian then
    regularised to 1e13-1e15), 25 s against 51 s on 8 elements; on the 2-element shear arm
    the linear guess costs less than the optimum (1.064 against 1.169) and took 137 iterations
    and 79 s against 28 and 17 s (``python -m benchmarks.ocp_scaling``; scratch runs of the
    same call with either start first)."""
    return "sine" if element_type(element).deformable_section else "linear"


def _guess(name: str, tr: Transcription, t: np.ndarray, angle: float, bound) -> np.ndarray:
    """The torque (N m) at the grid times ``t`` (s) of the start ``name`` ("sine" or
    "linear"), clipped to ``bound`` (N m) when there is one."""
    if name == "sine":
        guess = sine_torque(t, tr.T, pin_inertia(tr.ocp), angle)
    else:
        guess = linear_optimum(tr.ocp, angle, tr.T, tr.N)
    return guess if bound is None else np.clip(guess, -bound, bound)


def _solver(prob: SlewProblem):
    """IPOPT on ``prob.opti``'s NLP as it is now, with exact derivatives: the collocation rows'
    assembled from one interval, CasADi's for the rest. The torque bound's rows become variable
    bounds (as IPOPT treats simple bounds, not as inequality rows). Returns the solver and its
    bounds (lbx, ubx, lbg, ubg, p)."""
    opti, tr, s = prob.opti, prob._setup["transcription"], prob._setup
    x, p, g, f = opti.x, opti.p, opti.g, opti.f
    nx, ng = x.numel(), g.numel()
    n_dyn = tr.blocks.g.numel()
    rows = np.arange(ng)
    bound_rows = tr.bound_rows
    keep = np.setdiff1d(rows, bound_rows)
    rest = keep[keep >= n_dyn]
    # the other rows without the collocation node: their slice of opti.g still reaches it, and
    # CasADi's Hessian of them then swept through it (26 ms instead of 0.2 ms per evaluation,
    # 2 elements, 20 intervals of degree 3)
    g_rest = ca.graph_substitute(g[rest.tolist()], [tr.blocks.g], [ca.MX.zeros(n_dyn)])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(keep))
    pad = nx - tr.n_vars
    J_dyn = ca.horzcat(tr.blocks.jacobian, ca.MX(n_dyn, pad)) if pad else tr.blocks.jacobian
    # the assembled block as a call (a substitution of its multipliers doubled its cost)
    H_dyn = ca.Function("collocation_hessian", [tr.V, tr.U, tr.lam_dyn], [tr.blocks.hessian])(
        tr.V, tr.U, lam_g[:n_dyn])
    if pad:
        H_dyn = ca.diagcat(H_dyn, ca.MX(pad, pad))
    H = (H_dyn + lam_f * ca.triu(ca.hessian(f, x)[0])
         + ca.triu(ca.hessian(ca.dot(lam_g[n_dyn:], g_rest), x)[0]))
    g_kept = g[keep.tolist()]
    jac_g = ca.Function("nlp_jac_g", [x, p], [g_kept, ca.vertcat(J_dyn, ca.jacobian(g_rest, x))],
                        ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    solver = ca.nlpsol("slew", "ipopt", {"x": x, "p": p, "f": f, "g": g_kept},
                       {**s["ipopt"], "jac_g": jac_g, "hess_lag": hess_lag})
    p_value = np.array(opti.value(p)).ravel() if p.numel() else []
    limits = ca.Function("limits", [p], [opti.lbg, opti.ubg])(p_value)
    lbg, ubg = (np.array(v).ravel() for v in limits)
    lbx, ubx = -np.inf * np.ones(nx), np.inf * np.ones(nx)
    lbx[tr.n_free : tr.n_vars][: len(bound_rows)] = lbg[bound_rows]
    ubx[tr.n_free : tr.n_vars][: len(bound_rows)] = ubg[bound_rows]
    return solver, {"lbx": lbx, "ubx": ubx, "lbg": lbg[keep], "ubg": ubg[keep], "p": p_value}
