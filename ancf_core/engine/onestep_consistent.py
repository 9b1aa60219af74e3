"""The consistency solve of :class:`ancf_core.engine.onestep.PythonOneStep` after an input
change (``onestep_driver.c``'s ``ancf_onestep_consistent``): functions of the integrator ``s``,
whose consistency matrix (``_lu_z``) and counters they use."""

from __future__ import annotations

import numpy as np

from ancf_core.engine.onestep_method import (CONV_FAIL, LSETUP_FAIL, MAX_ITERS, NEWTON_TOL,
                                             RATE_MAX, RATE_REFACTOR)


def consistent(s, t: float, y: np.ndarray, yp: np.ndarray):
    """(flag, y, yp) after an input change at t (s): y' of the differential unknowns and
    y of the algebraic ones (multipliers) consistent with F for the parameters set last,
    the positions and velocities kept (they do not jump); the integrator goes on from
    them with its Newton matrix and predictors, but measures the Newton rate again: the
    rate measured on the smooth motion's predictor errors (down to 1e-7) let stages
    after a jump stop after one iteration 1e5 tolerances short (the PD loop of
    benchmarks.fmu_loop at h = 1e-3 s ended 4e-4 m off; remeasured 3.5e-7 m, as restarted).

    Newton on z = (y' differential, y algebraic) with the consistency matrix, whose
    differential columns are dF/dy' = J(1) - J(0) and algebraic ones dF/dy = J(0),
    factored apart from the Newton matrix and reused from an earlier change while Newton
    contracts with it (two Newton matrices cost as much as ~27 residuals on the 6-element
    torque pendulum, measured). F is linear in z in the index-1 form: a fresh matrix
    converges in one iteration, which a second confirms; where the matrix is constant
    (``ImplicitDae.z_exact``: M and C_e constant, every joint the project has) the one
    iteration is exact, reused or not, and the second residual is not spent (1000 of the 7541
    residuals of benchmarks.fmu_loop's loop at a fixed 1 ms step). In the GGL form the
    constraint rows hold no z and the matrix is singular: LSETUP_FAIL (the caller then solves
    the KKT system)."""
    y, yp = np.array(y, float).ravel(), np.array(yp, float).ravel()
    yp[s._alg] = 0.0
    for _ in range(2):
        fresh = not s._z_ready
        if fresh and not factor_z(s, t, y, yp):
            return LSETUP_FAIL, y, yp
        flag, y1, yp1 = z_newton(s, t, y, yp)
        if flag == 0:
            s.t, s.y, s.yp = float(t), y1.copy(), yp1.copy()
            s._rate_j, s._jump, s._after_change = None, 1, True  # see the docstring
            return 0, y1, yp1
        if fresh:
            return CONV_FAIL, y, yp
        s._z_ready = False
    return CONV_FAIL, y, yp


def factor_z(s, t, y, yp) -> bool:
    """Factor the consistency matrix at (t, y, yp); False when it is singular."""
    j = s._jac.args
    j[0][0], j[1][:], j[2][:] = t, y, yp
    j[4][0] = 0.0
    j0 = s._jac().copy()
    j[4][0] = 1.0
    values = np.where(s._is_alg_nz, j0, s._jac() - j0)
    s._counts["ncsetups"] += 1
    s._z_ready = bool(np.all(np.isfinite(values))) and s._lu_z.factor(values)
    return s._z_ready


def z_newton(s, t, y, yp):
    """(flag, y, yp): Newton on z with the factored consistency matrix, IDA's test at
    NEWTON_TOL (an error in y'_n of that size moves the step's stages by h times it);
    flag 0 converged, 1 not."""
    r = s._res.args
    alg = s._alg_mask
    old = 0.0
    for k in range(MAX_ITERS):
        r[0][0], r[1][:], r[2][:] = t, y, yp
        F = s._res()
        s._counts["nfevals"] += 1
        if not np.all(np.isfinite(F)):
            return 1, y, yp
        delta = s._lu_z.solve(F)
        z = np.where(alg, y, yp)
        w = 1.0 / (s._rtol * np.abs(z) + s._atol)
        z = z - delta
        y, yp = np.where(alg, z, y), np.where(alg, yp, z)
        norm = float(np.sqrt(np.mean((delta * w) ** 2)))
        if k == 0:
            old = norm
            if norm <= 1e-4 * NEWTON_TOL or s._z_exact:  # exact: F affine in z, matrix constant
                return 0, y, yp
            continue
        rate = (norm / old) ** (1.0 / k)
        if rate > RATE_MAX:
            return 1, y, yp
        if rate / (1.0 - rate) * norm <= NEWTON_TOL:
            if rate > RATE_REFACTOR:
                s._z_ready = False
            return 0, y, yp
    return 1, y, yp
