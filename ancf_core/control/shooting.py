"""Multiple shooting on the OCP model with CasADi's own integrators (issue 32, item 2): the
interval map and the IPOPT options with which a user's shooting NLP converges on the polar ODE
(``docs/optimal_control.md``, "Which CasADi integrators suit this ODE").

::

    x_0 = rest    x_{k+1} = Phi(x_k, u_k)  k = 0 .. N-1   (Phi: CVODES over h = T / N)
    min h sum u_k^2    terminal modes of x_N = 0

The stiff axial and stretch modes (8e3-1e5 rad/s) rule out explicit integrators; CVODES (BDF,
variable step) takes them, at about 170 steps per 10 ms interval. What the NLP then sees is the
integrator's tolerance: its continuity rows cannot be met better than about the integration
error (the constraint violation stalled at 1.4e-5, scaled, with reltol 1e-6), so IPOPT stops at
its acceptable level (:data:`SHOOTING_IPOPT`), which the re-simulation by the project's own
integrator then checks.
"""

from __future__ import annotations

import casadi as ca

SHOOTING_RELTOL = 1e-6
"""CVODES' relative tolerance of :func:`shooting_integrator`. Measured on the 2-element cable
arm (60 degrees in 0.2 s): the Jacobian (21 states, 1 control) of a 10 ms interval by forward
sensitivities costs 0.31 s at this tolerance and abstol 1e-8 (0.43 s for 20 ms), staggered or
simultaneous alike; 0.46-0.67 s at abstol 1e-10; about 0.2 s at reltol 1e-4, abstol 1e-6 (least
of 3 CPU timings beside another job; benchmarks.ocp_multiple_shooting times the whole solve)."""

SHOOTING_ABSTOL = 1e-8
"""CVODES' absolute tolerance (units of the state: m and rad for the positions, m/s for the
rates) of :func:`shooting_integrator`."""

SHOOTING_IPOPT = {"hessian_approximation": "limited-memory", "tol": 1e-6,
                  "acceptable_tol": 1e-4, "acceptable_iter": 3,
                  "theta_max_fact": 1.0, "mumps_pivtol": 1e-2, "max_iter": 300}
"""IPOPT options for a shooting NLP on :func:`shooting_integrator`: L-BFGS (an exact Hessian
needs the integrator's second-order sensitivities), the acceptable level at 1e-4 because the
continuity rows carry the integration error, and the filter and pivot settings the library's
collocation needs as well (``ancf_core.control.transcription``). Measured on the issue's task:
without the acceptable level IPOPT stopped at its 40-iteration cap at a constraint violation
of 1.4e-5 (the line search backtracking up to 10 times; ``--strict``); with these options
"Solved To Acceptable Level" after 31 iterations, the same optimum to 4 digits
(``python -m benchmarks.ocp_multiple_shooting``)."""


def shooting_integrator(m, h: float, *, reltol: float = SHOOTING_RELTOL,
                        abstol: float = SHOOTING_ABSTOL) -> ca.Function:
    """CVODES over one interval of ``h`` (s) on ``m.ode`` (an :class:`OcpModel` of the explicit
    form, Cartesian or polar; u held over the interval): a Function (x0, u) -> xf whose
    Jacobian is CasADi's forward sensitivity, as ``casadi.integrator`` gives it.

    The ODE is expanded to SX first (through MX the sensitivities cost about 3x); the
    sensitivities are staggered (corrected after the state; as fast as simultaneous at these
    tolerances, :data:`SHOOTING_RELTOL`). Raises ValueError for the implicit form (no ODE), a
    model with symbolic parameters or h <= 0.
    """
    if m.ode is None:
        raise ValueError("shooting_integrator needs the explicit form: ocp_model(..., "
                         "form='explicit') (the implicit form has no ODE)")
    if not h > 0:
        raise ValueError(f"h={h!r} must be a positive interval in seconds")
    if m.parameters:
        raise ValueError(f"shooting_integrator takes a model without parameters, not "
                         f"{list(m.parameters)}")
    f = ca.Function("f", [m.x, m.u], [m.ode]).expand()
    x, u = ca.SX.sym("x", m.x.numel()), ca.SX.sym("u", m.u.numel())
    return ca.integrator("shooting", "cvodes", {"x": x, "u": u, "ode": f(x, u)}, 0.0, h,
                         {"reltol": reltol, "abstol": abstol,
                          "sensitivity_method": "staggered"})
