"""Baseline integrators on the same equations: scipy's implicit Runge-Kutta and BDF.

The reference for the method-agreement tests (rockit's habit: one problem, several methods that
must agree) and for the speed-against-error studies, which import it as
``tests.integration.scipy_baseline`` (benchmarks/references.py says why the shared references
live with the tests); it is not part of the shipped package. The joint constraints are
eliminated (:func:`casadi_models.dae.eliminated`), which leaves an ODE x' = f(t, x) in the
independent coordinates and velocities, x = [q; w]; scipy's
``solve_ivp`` integrates it with the CasADi right-hand side and its exact, sparse CasADi Jacobian.
The outputs are evaluated by :func:`ancf_core.run.simulation.evaluate_outputs`, so they carry
the same names, units and reactions as :func:`ancf_core.run.simulation.simulate`.

Expect it to be much slower than IDAS (every right-hand side is a Python call into CasADi's
virtual machine); it is a check, not a production path.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
import scipy.integrate

from casadi_models.dae import eliminated
from ancf_core.engine.integrate import IntegrationError
from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import SceneModel, build_model
from ancf_core.run.results import Results
from ancf_core.run.simulation import evaluate_outputs

METHODS = ("Radau", "BDF")
"""The ``solve_ivp`` methods offered: both implicit and able to use the Jacobian."""


def output_times(solver) -> np.ndarray:
    """Output times (s) of a scene's ``[solver]`` table, those of
    :func:`ancf_core.engine.integrate.integrate`
    (:func:`ancf_core.engine.integrate.output_times`)."""
    from ancf_core.engine.integrate import output_times as times

    return times(solver)


def ode_functions(model: SceneModel):
    """The eliminated ODE x' = f(t, x, u) of a model, its right-hand side and exact Jacobian.

    Returns
    -------
    dae : casadi_models.dae.Dae
        The eliminated form: x = [q; w], the independent nodal coordinates (m, -) and their
        rates (m/s, 1/s); ``dae.coordinates`` maps x back to the full e, v.
    rhs : casadi.Function
        (t (s), x, u) -> x'.
    jac : casadi.Function
        (t (s), x, u) -> dx'/dx, sparse, the exact CasADi Jacobian.
    """
    dae = eliminated(model.system)
    args = [dae.t, dae.x, dae.p]
    rhs = ca.Function("rhs", args, [dae.ode], ["t", "x", "u"], ["x_dot"])
    jac = ca.Function("rhs_jacobian", args, [ca.jacobian(dae.ode, dae.x)], ["t", "x", "u"], ["J"])
    return dae, rhs, jac


def rest_state(dae, model: SceneModel) -> np.ndarray:
    """x0 = [q; w] of the eliminated ODE ``dae`` (:func:`ode_functions`) for ``model`` at rest in
    its reference configuration (m, -; m/s, 1/s)."""
    return np.array(dae.state(model.beam.e0, np.zeros(model.system.n))).ravel()


def compiled_ode_functions(model: SceneModel):
    """:func:`ode_functions` with rhs and Jacobian from the code cache (compiled C)."""
    from ancf_core.engine import codecache

    dae, rhs, jac = ode_functions(model)
    request = codecache.Request(codecache.model_key(model, "scipy-eliminated"),
                                ("rhs", "rhs_jacobian"), lambda: [rhs, jac])
    f = codecache.load(request)[0]
    return dae, f["rhs"], f["rhs_jacobian"]


def simulate_scipy(scene, method: str = "Radau", rtol: float | None = None,
                   atol: float | None = None, *, model: SceneModel | None = None,
                   compiled: bool = False) -> Results:
    """Simulate ``scene`` from rest with :func:`scipy.integrate.solve_ivp` on the eliminated ODE.

    Parameters
    ----------
    scene : Scene
        A validated scene; its joints must be linear and time-independent (pins, clamps), as for
        ``solver.method = "eliminate"``. Its loads are applied; inputs take their defaults
        (:meth:`ancf_core.model.build.SceneModel.default_u`: zero forces, a pivot at rest).
    method : {"Radau", "BDF"}
        The ``solve_ivp`` method.
    rtol : float, optional
        Relative tolerance (-); default the scene's (``SolverOptions.of(scene).rtol``).
    atol : float, optional
        Absolute tolerance (units of the states: m, -, m/s, 1/s); default the scene's.
    model : SceneModel, optional
        A model already built from ``scene``.
    compiled : bool
        Evaluate the right-hand side and the Jacobian as compiled C from the code cache
        (:mod:`ancf_core.engine.codecache`), as the compiled IDAS paths do: scipy's own work is then
        what separates it from IDAS.

    Returns
    -------
    Results
        Outputs on the scene's output grid (``dt_out`` apart, s), with the same names as
        :func:`ancf_core.run.simulation.simulate`. ``stats`` holds ``nfev``, ``njev``, ``nlu``,
        ``cpu_time`` and ``wall_time`` (s, the integration only), ``build_cpu_time`` (s, building
        the Functions), ``method``, ``form`` (``"eliminate"``) and ``solver`` (``"scipy"``).

    Raises
    ------
    ValueError
        For an unknown ``method``, or joints that cannot be eliminated.
    IntegrationError
        When ``solve_ivp`` stops early; its ``results`` hold the outputs computed before that.
    """
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not one of {METHODS}")
    solver, options = scene.solver, SolverOptions.of(scene)
    rtol = options.rtol if rtol is None else float(rtol)
    atol = options.atol if atol is None else float(atol)
    cpu0 = time.process_time()
    model = model or build_model(scene)
    dae, rhs, jac = compiled_ode_functions(model) if compiled else ode_functions(model)
    build_cpu = time.process_time() - cpu0
    u = model.default_u()
    x0 = rest_state(dae, model)
    times = output_times(solver)

    def fun(t, x):
        return np.array(rhs(t, x, u)).ravel()

    def jacobian(t, x):
        return jac(t, x, u).sparse()

    cpu1, wall1 = time.process_time(), time.perf_counter()
    sol = scipy.integrate.solve_ivp(fun, (0.0, float(times[-1])), x0, method=method,
                                    t_eval=times, rtol=rtol, atol=atol, jac=jacobian)
    stats = {"nfev": int(sol.nfev), "njev": int(sol.njev), "nlu": int(sol.nlu),
             "cpu_time": time.process_time() - cpu1, "wall_time": time.perf_counter() - wall1,
             "build_cpu_time": build_cpu, "method": method, "form": "eliminate",
             "solver": "scipy", "rtol": rtol, "atol": atol, "compiled": compiled}
    X = np.atleast_2d(sol.y)  # t_eval starts at 0, so there is at least the initial state
    N = X.shape[1]
    e, v = dae.split(X, np.asarray(sol.t), u)
    failure = None if sol.status == 0 else sol.message
    results = evaluate_outputs(model, np.asarray(sol.t), e, v, stats,
                               failure, u, compiled=compiled)
    if failure is not None:
        t_reached = float(sol.t[-1]) if len(sol.t) else 0.0
        raise IntegrationError(
            f"scipy {method} failed after t = {t_reached:.6g} s of {solver.t_end:g} s: {failure}",
            t_reached, failure, results)
    return results
