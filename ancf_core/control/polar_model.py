"""The OCP model in polar coordinates (``ocp_model(..., coordinates="polar")``): the ODE other
tools can take (rockit, a user's multiple shooting with ``casadi.integrator``) in the
coordinates in which the slew's NLP converges (``docs/optimal_control.md``).

::

    x = [p; w]     p: the free nodal vectors as (length, angle), chords node to node
                   w: the Cartesian rates of the free coordinates q (as in the Cartesian model)
    p' = G(p) w    the rate form of PolarCoordinates (G = (dq/dp)^-1, pair by pair)
    M w' = F(Q(p), w, u)

Only the positions change coordinates: the rates stay Cartesian, so M stays the constant
reduced mass matrix and the stiff axial springs stay one coordinate each. A Newton step that
turns the beam changes angles only (in Cartesian positions it stretches every element by the
angle squared over 2, which the axial stiffness turns into huge residuals).
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from ancf_core.control.polar import PolarCoordinates


def polar_form(cart):
    """The :class:`ancf_core.control.ocp.OcpModel` ``cart`` (Cartesian) with its positions in
    polar form: the same fields, as functions of x = [p; w]; ``cart`` kept as ``.cartesian``."""
    polar = PolarCoordinates.of(cart)
    nq = cart.x.numel() // 2
    x = ca.MX.sym("x", 2 * nq)
    p, w = x[:nq], x[nq:]
    x_cart = ca.vertcat(polar.q(p), w)
    extra = [cart.p] if cart.parameters else []
    labels = ["x", "u"] + (["p"] if cart.parameters else [])
    args = [x, cart.u] + extra

    def in_polar(expressions):
        return ca.substitute(list(expressions), [cart.x], [x_cart])

    names = list(cart.outputs)
    outputs = dict(zip(names, in_polar(cart.outputs[n] for n in names)))
    rates = polar.rates(p, w)
    F = cart.force(x_cart, cart.u, *extra)
    xdot = ca.MX.sym("xdot", 2 * nq)
    residual = ca.vertcat(xdot[:nq] - rates, ca.mtimes(cart.M, xdot[nq:]) - F)
    e, v = cart.coordinates(x_cart, cart.u, *extra)
    ev, vv = ca.MX.sym("e", cart.model.system.n), ca.MX.sym("v", cart.model.system.n)
    q_cart = cart.state(ev, vv)
    state = ca.Function("state", [ev, vv], [ca.vertcat(polar.of_q_symbolic(q_cart[:nq]),
                                                       q_cart[nq:])], ["e", "v"], ["x"])
    x_rest = polar_state(polar, cart.x_rest, np.zeros(nq))
    ode = f = wdot = None
    if cart.form == "explicit":
        wdot = in_polar([cart.ode[nq:]])[0]
        ode = ca.vertcat(rates, wdot)
        f = ca.Function("f", args, [ode], labels, ["ode"])
    own = ca.vertcat(cart.q, cart.w)  # the states as two symbols of their own
    return replace(
        cart, x=x, ode=ode, f=f, outputs=outputs, x_rest=x_rest, state=state,
        coordinates=ca.Function("coordinates", args, [e, v], labels, ["e", "v"]),
        qdot=ca.substitute(rates, x, own), wdot=None if wdot is None else ca.substitute(
            wdot, x, own),
        force=ca.Function("force", args, [F], labels, ["F"]),
        residual=ca.Function("residual", [x, xdot] + args[1:], [residual],
                             ["x", "xdot"] + labels[1:], ["residual"]),
        polar=polar, cartesian=cart)


def polar_state(polar: PolarCoordinates, x_cart, near) -> np.ndarray:
    """The polar state of the Cartesian state ``x_cart`` (numpy), each angle taken within pi of
    the angle of ``near`` (polar variables, n_q), so that a turn by more than pi stays one."""
    x_cart = np.asarray(x_cart, float)
    nq = len(x_cart) // 2
    p = polar.of_q(x_cart[:nq])
    a = polar.angles
    near = np.asarray(near, float)
    p[a] = near[a] + np.remainder(p[a] - near[a] + np.pi, 2.0 * np.pi) - np.pi
    return np.concatenate([p, x_cart[nq:]])
