"""Bathe's solution inside its last step, for a communication or output point it stepped past
(``onestep_driver.c``'s ``os_dense`` is the same formula).

The differential unknowns take the cubic Hermite interpolant of y and y' at the step's ends:
Bathe's y' at t_n + h is the derivative of the BDF2 stage's quadratic, a second-order
derivative, so the interpolant's error is the step's own order or smaller (the cubic alone
would be O(h^4)). The algebraic unknowns (multipliers) have no y': the quadratic through their
values at t_n, t_n + gamma h (the trapezoidal stage) and t_n + h, their y' 0 as after any stage.
"""

from __future__ import annotations

import numpy as np


def dense(t: float, ts: float, ys: np.ndarray, yps: np.ndarray, t1: float, y1: np.ndarray,
          yp1: np.ndarray, yg: np.ndarray, gamma: float, alg: np.ndarray):
    """(y, y') at ``t`` (s) in the step from ``ts`` (y_s, y'_s) to ``t1`` (y_1, y'_1) whose
    first stage ended at ts + gamma (t1 - ts) with ``yg``; ``alg``: a mask of the algebraic
    unknowns. Units those of y (m, m/s, N ...)."""
    H = t1 - ts
    s = (t - ts) / H
    h00, h10 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s), s * (1.0 - s) * (1.0 - s)
    h01, h11 = s * s * (3.0 - 2.0 * s), s * s * (s - 1.0)
    d00, d10, d11 = 6.0 * s * (s - 1.0), (1.0 - s) * (1.0 - 3.0 * s), s * (3.0 * s - 2.0)
    y = h00 * ys + h10 * H * yps + h01 * y1 + h11 * H * yp1
    yp = d00 * (ys - y1) / H + d10 * yps + d11 * yp1
    g = gamma
    lagrange = ((s - g) * (s - 1.0) / g, s * (s - 1.0) / (g * (g - 1.0)), s * (s - g) / (1.0 - g))
    y[alg] = (lagrange[0] * ys + lagrange[1] * yg + lagrange[2] * y1)[alg]
    yp[alg] = 0.0
    return y, yp
