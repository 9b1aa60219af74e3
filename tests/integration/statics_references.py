"""Analytic and semi-analytic references for the static tests and the tables of docs/verification.md.

All lengths are relative to the beam length L; loads enter through their beam-theory parameters.

    clamp |==============================o tip      cantilever along +x, clamped at the root
    (0, 0)                               |          tip force P down (elastica), or
                                         v P        tip moment M counter-clockwise (circle)
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.integrate import IntegrationWarning, quad, solve_bvp
from scipy.optimize import brentq

BVP_TOL = 1e-10  # solve_bvp residual tolerance: tip within 3e-14 of the elliptic-integral form (measured)
MATTIASSON_1981 = {  # P L^2/(E I): (horizontal shortening u/L, vertical deflection w/L)
    1.0: (0.05643, 0.30172),
    3.0: (0.25442, 0.60325),
    10.0: (0.55500, 0.81061),
}
"""Inextensible elastica of a cantilever under a dead transverse tip load, five digits, as tabulated
from elliptic integrals by Mattiasson (Int. J. Numer. Meth. Eng. 17 (1981) 145-153); checked
against :func:`elastica` in ``test_statics.py``."""


def circle_tip(phi: float) -> np.ndarray:
    """Tip (x, y)/L of an inextensible cantilever bent by a tip moment into an arc of angle phi.

    phi = M L / (E I); the arc has radius L/phi and the tip section is turned by phi.
    """
    if phi == 0:
        return np.array([1.0, 0.0])
    return np.array([np.sin(phi) / phi, (1.0 - np.cos(phi)) / phi])


def extensible_circle_tip(phi: float, h_over_L: float) -> tuple[np.ndarray, float]:
    """Tip (x, y)/L and tip rotation of the cable element's own continuum model under a tip moment.

    The cable energy 1/2 int (E A eps^2 + E I kappa^2) dX, eps = (lambda^2 - 1)/2, kappa per
    current length, with the moment's work M theta, theta = kappa lambda L, is stationary for a
    uniform state with kappa = M lambda/(E I) and E A eps lambda = M kappa, i.e.
    eps = (M/(E I))^2 I/A = phi^2 (h/L)^2 / 12: the beam lengthens under pure bending (rectangle,
    I/A = h^2/12). theta = phi lambda^2, radius 1/kappa.
    """
    eps = phi**2 * h_over_L**2 / 12.0
    lam = np.sqrt(1.0 + 2.0 * eps)
    kappa = phi * lam
    theta = kappa * lam
    return np.array([np.sin(theta), 1.0 - np.cos(theta)]) / kappa, theta


def elastica(alpha: float, nodes: int = 201):
    """Inextensible elastica under a dead tip load P along -y, alpha = P L^2/(E I).

    With theta the counter-clockwise tangent angle and s the arc length over L, the bending
    moment at s is E I theta' = (r_tip - r(s)) x (0, -P) = -P L (x_tip - x(s)); differentiating,

        theta'' = alpha cos(theta),   theta(0) = 0,   theta'(1) = 0 (free end),
        x' = cos(theta), y' = sin(theta),   x(0) = y(0) = 0.

    theta < 0: the beam bends down. Solved by scipy's solve_bvp with continuation in alpha from
    the linear solution. Returns (x_tip, y_tip, theta_tip) relative to L (rad).
    """
    s = np.linspace(0.0, 1.0, nodes)
    a0 = min(alpha, 0.5)
    guess = np.vstack([-a0 * (s - s**2 / 2), -a0 * (1 - s), s, -a0 * (s**2 / 2 - s**3 / 6)])
    for a in np.linspace(a0, alpha, max(2, int(np.ceil(alpha / 0.5)) + 1)):
        sol = solve_bvp(
            lambda t, y, a=a: np.vstack([y[1], a * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]),
            lambda ya, yb: np.array([ya[0], yb[1], ya[2], ya[3]]),
            s, guess, tol=BVP_TOL, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"elastica alpha={a}: {sol.message}")
        guess = sol.sol(s)
    theta, _, x, y = sol.sol(1.0)
    return float(x), float(y), float(theta)


def elastica_elliptic(alpha: float) -> tuple[float, float]:
    """(x_tip/L, tip rotation) of the same elastica from its first integral, independently of
    :func:`elastica`.

    With t = -theta >= 0, t'' = -alpha cos t and t'(1) = 0 integrate to
    t'^2 / 2 = alpha (sin t0 - sin t), t0 the tip rotation. The arc length fixes t0:
    1 = int_0^t0 dt / sqrt(2 alpha (sin t0 - sin t)); and x_tip = int cos t ds = sqrt(2 sin t0 / alpha).
    """
    def arc(t0):
        # sin t0 - sin t = cos((t0 + t)/2) d sinc(d/(2 pi)), d = t0 - t: the d^(-1/2) singularity
        # goes to the quadrature weight, the rest is smooth up to t = t0
        g = lambda t: 1.0 / np.sqrt(2.0 * alpha * np.cos((t0 + t) / 2) * np.sinc((t0 - t) / (2 * np.pi)))
        return quad(g, 0.0, t0, weight="alg", wvar=(0.0, -0.5))[0] - 1.0

    with warnings.catch_warnings():  # near pi/2 the integral diverges (log): only the bracket end
        warnings.simplefilter("ignore", IntegrationWarning)
        t0 = brentq(arc, 1e-9, np.pi / 2 - 1e-9, xtol=1e-14)
    arc(t0)  # the root itself is integrated without warnings
    return float(np.sqrt(2.0 * np.sin(t0) / alpha)), float(-t0)


def timoshenko_tip(P: float, L: float, E: float, I: float, G: float, A: float, k: float) -> float:
    """Linear cantilever tip deflection P L^3/(3 E I) + P L/(k G A) (m); k = inf: Euler-Bernoulli."""
    return P * L**3 / (3 * E * I) + P * L / (k * G * A)


# --- the cantilever cases, as scenes -------------------------------------------------------------

E_STEEL, RHO_STEEL = 2.1e11, 7850.0  # Pa, kg/m^3
LENGTH = 1.0  # m


def cantilever(element: str, elements: int, *, law: str = "svk", nu: float = 0.0,
               h_over_L: float = 0.01, load: str = "force", value: float = 1.0):
    """Scene of a steel cantilever (square section h x h, g = 0) clamped at the root.

    ``load`` ``"force"``: tip force (0, -value E I / L^2), i.e. value = P L^2/(E I);
    ``"moment"``: tip moment value E I / L (counter-clockwise), i.e. value = phi = M L/(E I).
    """
    from ancf_core.scene import parse_scene

    h = h_over_L * LENGTH
    EI = E_STEEL * h**4 / 12
    load_value = [0.0, -value * EI / LENGTH**2] if load == "force" else value * EI / LENGTH
    return parse_scene({
        "beam": {"length": LENGTH, "width": h, "height": h, "elements": elements,
                 "element": element},
        "material": {"E": E_STEEL, "nu": nu, "rho": RHO_STEEL, "law": law},
        "gravity": {"g": 0.0},
        "joints": [{"kind": "clamp", "at": "root"}],
        "loads": [{"kind": load, "at": "tip", "value": load_value}],
    }, name=f"cantilever_{load}")


def node_positions(result) -> np.ndarray:
    """(nodes, 2) node positions (m) of a StaticResult's last step."""
    from casadi_models import element_type

    p = element_type(result.scene.beam.element).coords_per_node
    return result.e.reshape(-1, p)[:, :2]


def section_rotations(result) -> np.ndarray:
    """Counter-clockwise cross-section angle (rad) of every node, unwrapped along the beam from the
    clamped root (0), so that a beam rolled into a full circle ends at 2 pi, not 0."""
    import casadi as ca

    from casadi_models import element_type

    element = element_type(result.scene.beam.element)
    nodes = result.e.reshape(-1, element.coords_per_node)
    angles = [float(element.section_angle(ca.DM(node))) for node in nodes]
    return np.unwrap(angles)
