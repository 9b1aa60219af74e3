"""The collocation grid of a slew: how many torque intervals hold the modes a torque excites,
and what the modes a grid leaves free are expected to leave behind after the slew.

::

    omega h < MODE_CUTOFF : held at rest at T by the terminal conditions
    omega h > MODE_CUTOFF : free; its residual after T is what the torque leaves in it

A free mode is harmless when the torque hardly excites it (far above the torque's spectrum, or
damped). Just above the cutoff it is neither: the issue's 3-element 45-degree slew at 30
intervals left mode 2 (372 rad/s, omega h = 3.1) free and 4.1x less vibration than the rigid
torque. :func:`modal_residuals` estimates each mode's residual from the linear modal model,
:func:`choose_intervals` refines the grid until the free modes' share is small, and
:func:`free_mode_report` is what the slew warns with when a forced grid leaves too much free.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg as sla

from ancf_core.control.ocp import elastic_modes, linearization, scene_parameters
from ancf_core.control.slew_torques import MODE_CUTOFF, linear_optimum

FREE_SHARE = 0.05  # a free mode's expected residual, over the rigid optimum's largest modal
# residual, above which a grid is refined (intervals=None) or a forced grid warned about: 20x
# below the rigid torque's leaves room for the 10x the call promises. Measured (linear modal
# model, cable arm): 2 elements, 90 degrees in 0.22 s, 40 intervals: mode 3 (996 rad/s) 5.6e-4 m
# against 9e-2 m (the call's re-simulated residual: 5.4e-4 m); 3 elements, 45 degrees in 0.25 s:
# at 30 intervals mode 2 (372 rad/s, omega h = 3.1) 3.9e-3 m against 1e-2 m (the 4.1x),
# at 40 mode 3 (850 rad/s) 2.1e-4 m
REFINE = 1.25  # factor between the grids tried by choose_intervals
MAX_INTERVALS = 160  # the largest grid choose_intervals tries (the NLP grows linearly with it)


def modal_residuals(ocp, grid_torques, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Each elastic mode's tip amplitude (m) after a slew of duration ``T`` (s) by the
    piecewise-linear torque through ``grid_torques`` (N + 1 values, N m, equal intervals).

    The linear modal model about the rest state (:func:`ancf_core.control.ocp.elastic_modes`),
    eta'' + c eta' + omega^2 eta = b tau, integrated exactly over each interval (the matrix
    exponential of [eta, eta', tau, tau'], tau' constant per interval); the amplitude after T is
    |J_tip phi| sqrt(eta^2 + (eta' / omega)^2). The rotation's own nonlinearity (centrifugal
    stiffening) is not in it: an estimate, not a bound. Returns (omega (rad/s), amplitude (m))
    of the elastic modes, the rigid rotation left out.
    """
    omega, shapes, b, c = _modal_model(ocp)
    nq = ocp.x.numel() // 2
    args = [ocp.x, ocp.u] + ([ocp.p] if ocp.parameters else [])
    tip = ca.vertcat(ocp.outputs["tip_x"], ocp.outputs["tip_y"])
    J = np.array(ca.Function("tip", args, [ca.jacobian(tip, ocp.x)[:, :nq]])(
        ocp.x_rest, np.zeros(ocp.u.numel()), *scene_parameters(ocp)))
    grid_torques = np.asarray(grid_torques, float)
    h = T / (len(grid_torques) - 1)
    slopes = np.diff(grid_torques) / h
    elastic = omega > 1e-6 * omega.max()
    amplitude = []
    for w, s, bi, ci in zip(omega[elastic], shapes.T[elastic], b[elastic], c[elastic]):
        A = np.zeros((4, 4))
        A[0, 1], A[1, 0], A[1, 1], A[1, 2], A[2, 3] = 1.0, -w**2, -ci, bi, 1.0
        E = sla.expm(A * h)
        z = np.array([0.0, 0.0, grid_torques[0], 0.0])
        for slope in slopes:
            z[3] = slope
            z = E @ z
        amplitude.append(np.linalg.norm(J @ s) * np.hypot(z[0], z[1] / w))
    return omega[elastic], np.array(amplitude)


def _modal_model(ocp):
    """omega, shapes and, per mode, b = phi' B / m and c = phi' D phi / m (m = phi' M phi)."""
    omega, shapes = elastic_modes(ocp, ocp.x_rest)
    _, _, D, B = linearization(ocp, ocp.x_rest)
    M = np.array(ocp.M)
    m = np.einsum("ij,ij->j", shapes, M @ shapes)
    m = np.where(m > 0, m, 1.0)
    return omega, shapes, shapes.T @ B[:, 0] / m, np.einsum("ij,ij->j", shapes, D @ shapes) / m


def free_modes(ocp, grid_torques, T: float, rigid_torques) -> list[tuple[float, float]]:
    """(omega (rad/s), expected tip residual (m)) of the modes a grid of len(grid_torques) - 1
    intervals leaves free (omega h >= MODE_CUTOFF) whose residual under ``grid_torques``
    exceeds :data:`FREE_SHARE` of the largest modal residual of ``rigid_torques`` (the rigid
    optimum on the same grid, N m)."""
    N = len(grid_torques) - 1
    omega, amplitude = modal_residuals(ocp, grid_torques, T)
    _, rigid = modal_residuals(ocp, rigid_torques, T)
    free = omega * T / N >= MODE_CUTOFF
    reference = FREE_SHARE * rigid.max()
    return [(float(w), float(a)) for w, a in zip(omega[free], amplitude[free]) if a > reference]


def choose_intervals(ocp, angle: float, T: float, rigid, start: int) -> int:
    """The torque intervals for a slew by ``angle`` (rad) in ``T`` (s): ``start``, refined by
    :data:`REFINE` until the torque optimal for the linear modal model of that grid
    (:func:`ancf_core.control.slew_torques.linear_optimum`, a proxy of the OCP's optimum)
    leaves no free mode above :data:`FREE_SHARE` (:func:`free_modes`), at most
    :data:`MAX_INTERVALS`. ``rigid``: the rigid optimum (its ``torque(t)``)."""
    N = start
    while True:
        t = np.linspace(0.0, T, N + 1)
        if N >= MAX_INTERVALS or not free_modes(ocp, linear_optimum(ocp, angle, T, N), T,
                                                rigid.torque(t)):
            return N
        N = min(MAX_INTERVALS, int(np.ceil(N * REFINE)))


def free_mode_report(modes) -> str:
    """The warning's text for :func:`free_modes`' list."""
    listed = ", ".join(f"{w:.0f} rad/s ({a:.2g} m)" for w, a in modes)
    return (f"the grid leaves modes free that the torque excites: {listed} expected tip "
            "residual after T (linear modal model); more intervals (or intervals=None) hold them")
