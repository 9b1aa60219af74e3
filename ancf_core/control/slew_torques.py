"""Torques for a rest-to-rest turn of a pinned arm by the angle a in the time T: the rigid arm's
optimum (the comparison :func:`ancf_core.control.rest_to_rest.rest_to_rest` measures against)
and the two initial guesses it starts IPOPT from.

::

    tau  o===========o     rigid optimum: tau = sat(c (1 - 2 t / T))
    pin                    sine guess: the rigid turn with sine-shaped acceleration
                           linear optimum: min int tau^2 for the linear modal model
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import trapezoid

from ancf_core.control.ocp import elastic_modes, linearization, modal_projection, rigid_rotation

MODE_CUTOFF = 3.0  # omega h below which a mode is held at rest at T. Per interval, on a free
# oscillation, Radau IIA(5) keeps amplitude and phase to 1e-4 and 1e-5 at omega h = 3 (degree 3:
# 5 % and 1.2 %); far above it damps (x 0.57 per interval at omega h = 6 for degree 3), and such
# modes the grid, and a torque linear over an interval, cannot shape: they are left free


@dataclass(frozen=True)
class RigidOptimum:
    """The rigid arm's minimum of int tau^2 for a rest-to-rest turn, |tau| <= bound:
    tau(t) = sat(c (1 - 2 t / T)) (Pontryagin: linear costate, saturated by the bound)."""

    c: float  # N m: the unsaturated torque at t = 0
    bound: float | None
    T: float
    cost: float  # int_0^T tau^2 dt (N^2 m^2 s)

    def torque(self, t) -> np.ndarray:
        """tau(t) (N m)."""
        tau = self.c * (1.0 - 2.0 * np.asarray(t, float) / self.T)
        return tau if self.bound is None else np.clip(tau, -self.bound, self.bound)


def rigid_optimum(I_pin: float, angle: float, T: float, bound: float | None = None,
                  samples: int = 20001) -> RigidOptimum:
    """The rigid arm's optimal torque (:class:`RigidOptimum`) for inertia ``I_pin`` (kg m^2).

    Unbounded: c = 6 I a / T^2 and int tau^2 = 12 I^2 a^2 / T^3. With a bound the turn
    int_0^T (T - t) tau / I dt = a fixes c (monotone in c; bisection on a fine grid, whose
    quadrature error of 1e-8 relative is far below the OCP's). ValueError when even the bang-bang
    torque (c -> inf) turns by less than ``angle``.
    """
    c0 = 6.0 * I_pin * angle / T**2
    t = np.linspace(0.0, T, samples)
    if bound is None or abs(c0) <= bound:
        return RigidOptimum(c0, bound, T, 12.0 * I_pin**2 * angle**2 / T**3)

    def turn(c):
        tau = np.clip(c * (1.0 - 2.0 * t / T), -bound, bound)
        return trapezoid((T - t) * tau, t) / I_pin

    bang = bound * T**2 / (4.0 * I_pin)
    if abs(angle) >= bang:
        raise ValueError(f"torque_bound={bound!r}: the rigid arm turns at most {bang:.4g} rad in "
                         f"{T:g} s with it (bang-bang), less than angle={angle!r}")
    lo, hi = abs(c0), abs(c0)
    while turn(np.sign(c0) * hi) < abs(angle):
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if turn(np.sign(c0) * mid) < abs(angle) else (lo, mid)
    c = np.sign(c0) * 0.5 * (lo + hi)
    tau = np.clip(c * (1.0 - 2.0 * t / T), -bound, bound)
    return RigidOptimum(float(c), bound, T, float(trapezoid(tau**2, t)))


def sine_torque(t, T: float, I_pin: float, angle: float):
    """tau(t) (N m) of the rigid turn theta(t) = a (t/T - sin(2 pi t/T) / (2 pi)): zero at both
    ends, the first initial guess."""
    return I_pin * angle * 2.0 * np.pi / T**2 * np.sin(2.0 * np.pi * np.asarray(t) / T)


def linear_optimum(ocp, angle: float, T: float, N: int, cutoff: float = MODE_CUTOFF,
                   samples: int = 64) -> np.ndarray:
    """Grid torques (N + 1 values, N m, zero at both ends) minimising int tau^2 dt for the arm's
    linear modal model: the modes about the rest state with omega T / N below ``cutoff``
    (those the terminal conditions hold), each eta'' + c eta' + omega^2 eta = b tau with
    c = phi' D phi and b = phi' B (D = -dF/dw, B the generalized force of a unit root torque),
    turned by ``angle`` (rad) and at rest at T in every such mode. The torque is linear between
    the grid points, as in the OCP.

    A rotating arm is not linear (centrifugal stiffening, large deflections), but the body-frame
    modal model is its first approximation; its torque, simulated, starts IPOPT far closer to
    the terminal conditions than a rigid-body torque, which rings the first mode.
    """
    nq = ocp.x.numel() // 2
    x0 = ocp.x_rest
    omega, shapes = elastic_modes(ocp, x0)
    held = omega * T / N < cutoff
    P = modal_projection(ocp, shapes)[held]
    _, _, D, B = linearization(ocp, x0)
    B = B[:, 0]  # the root torque is the OCP's only control
    Phi = shapes[:, held]
    m = np.einsum("ij,ij->j", Phi, np.array(ocp.M) @ Phi)
    b = Phi.T @ B / m
    c = np.einsum("ij,ij->j", Phi, D @ Phi) / m
    # target: the rigid mode turned by the angle, everything else at rest
    target = np.zeros(2 * held.sum())
    target[: held.sum()] = angle * (P @ rigid_rotation(ocp, 0.0, 1.0)[nq:])
    # responses at T to the hat function of each interior grid point (fine trapezoid sampling)
    h = T / N
    s = np.linspace(0.0, T, N * samples + 1)
    hats = np.clip(1.0 - np.abs(s[None, :] / h - np.arange(1, N)[:, None]), 0.0, None)
    A = np.zeros((2 * held.sum(), N - 1))
    for i, (w_i, c_i) in enumerate(zip(omega[held], c)):
        # exp(G (T - s)) [0, 1]: the displacement and rate responses to a unit impulse at s
        if w_i * T < 1e-6:  # the rigid rotation: a double root at 0
            E = np.array([T - s, np.ones_like(s)])
        else:
            lam, V = np.linalg.eig(np.array([[0.0, 1.0], [-w_i**2, -c_i]]))
            E = np.real(np.einsum("ij,js,j->is", V, np.exp(np.outer(lam, T - s)),
                                  np.linalg.solve(V, [0.0, 1.0])))
        A[i] = b[i] * trapezoid(E[0] * hats, s, axis=1)
        A[held.sum() + i] = b[i] * trapezoid(E[1] * hats, s, axis=1)
    W = h * (np.diag(np.full(N - 1, 2.0 / 3.0)) + np.diag(np.full(N - 2, 1.0 / 6.0), 1)
             + np.diag(np.full(N - 2, 1.0 / 6.0), -1))
    WA = np.linalg.solve(W, A.T)
    inner = WA @ np.linalg.lstsq(A @ WA, target, rcond=None)[0]
    return np.concatenate([[0.0], inner, [0.0]])
