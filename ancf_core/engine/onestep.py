"""One-step implicit integrators of the implicit DAE F(t, y, y', p) = 0: Bathe's composite
scheme (a TR-BDF2) and first-order generalized-alpha, beside IDA in the engine.

Both take the residual and the Newton matrix J(cj) = dF/dy + cj dF/dy' the IDA backends take
(:mod:`casadi_models.implicit`), and keep nothing between steps but (y, y') at t_n: a restart at
an input change is the consistent (y, y') the :class:`ancf_core.engine.stepper.Stepper`
computes anyway. :class:`PythonOneStep` runs them with NumPy/LAPACK on CasADi Functions (the
fallback without a compiler, and the reference ``onestep_driver.c`` is tested against);
:class:`ancf_core.engine.onestep_compiled.CompiledOneStep` runs the same algorithm in C.

**Bathe's scheme as TR-BDF2** (Bank et al. 1985; Hosea & Shampine 1996; Bathe & Baig 2005 use
the split gamma = 1/2): a trapezoidal stage to t_n + gamma h,
y'_g = (2 / (gamma h)) (y_g - y_n) - y'_n, then the BDF2 stage to t_n + h through the three
points t_n, t_n + gamma h, t_n + h (derivative of the quadratic interpolant at t_n + h):
y'_{n+1} = [(1 - gamma)/gamma y_n - 1/(gamma (1 - gamma)) y_g + (2 - gamma)/(1 - gamma) y_{n+1}]
/ h. With gamma = 2 - sqrt 2 both stages have cj = (2 + sqrt 2)/h, so one factorisation serves
both. L-stable, second order. Local error (Hosea & Shampine): exact - numerical =
C h^3 y''' with C = (-3 gamma^2 + 4 gamma - 2) / (12 (2 - gamma)) = -0.0404 (checked on
y' = lambda y: -0.04026 at h lambda = -5e-3); y''' is estimated as 2 y'[t_n, t_g, t_{n+1}], the
second divided difference of y'.

**Generalized-alpha, first-order form** (Jansen, Whiting & Hulbert 2000; Arnold & Bruels 2007
for constrained systems): alpha_m = (3 - rho)/(2 (1 + rho)), alpha_f = 1/(1 + rho),
gamma = 1/2 + alpha_m - alpha_f; y_{n+1} = y_n + h y'_n + h gamma (y'_{n+1} - y'_n); F = 0 at
(t_n + alpha_f h, y_n + alpha_f (y_{n+1} - y_n), y'_n + alpha_m (y'_{n+1} - y'_n)), Newton matrix
alpha_f J(cj) with cj = alpha_m / (alpha_f gamma h). Its y'_n is a pseudo-derivative, history:
issue 30 measured it first order across input jumps (1.5e-4 / 7.2e-5 / 3.5e-5 m at 1 / 2 / 4
steps per ms with the torque changed every 1 ms), reset or not. It runs at a fixed step only
(``solver.step``): no error estimate is implemented for it.

The algebraic unknowns (multipliers) enter F without their y', so their y' is set to 0 after
each stage (the formulas would give meaningless values that only spoil the predictors).
Error control measures the positions only (what users ask for is the tip), WRMS with
rtol |y_n| + atol; h_new = h min(2, max(0.2, 0.9 err^(-1/3))), held at h while that ratio is in
[1, 1.5) (cj, hence the factored matrix, stays exact), steps equal up to each output time; a step
with err > 1 is repeated; after an input change the first step starts from what the previous
change's first step proposed (:meth:`PythonOneStep._one_step`). With Kelvin-Voigt damping the
error of the modes it makes aperiodic is weighted by how briefly it lasts
(:mod:`ancf_core.engine.onestep_damping`). The estimate is the local error: per step it is
0.95-1.06 (10th-90th percentile) of the position error of the same step against 32 substeps
on the 4-element pendulum at rtol 1e-6 and 1e-7, 1.000 on the linear oscillator
(tests/unit/test_onestep.py).
The tip error after a run follows about k rtol^(2/3) (local errors of a step h ~ rtol^(1/3)
add up), with atol = rtol, against IDA at rtol 1e-11 (the arm: CVODE, solver.method =
'eliminate'): k = 0.52 / 0.70 / 0.75 m at rtol 1e-6 / 1e-7 / 1e-8 on the 4-element default
pendulum (1 s; tip 5.2e-5 / 1.5e-5 / 3.5e-6 m), 0.55 / 0.34 / 0.33 m on 12 elements (5.5e-5 /
7.2e-6 / 1.5e-6 m), 0.92 / 0.51 / 0.46 / 0.51 m on examples/scenes/flexible_arm.toml as
solver.method = 'index1' with a torque of 0.5, -0.5, 0 N m over 0.1 s each (0.5 s; rtol 1e-6 ...
1e-9: 9.2e-5 / 1.1e-5 / 2.2e-6 / 5.1e-7 m).
Newton's stopping test and its reasons: :mod:`ancf_core.engine.onestep_method`.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ancf_core.engine.backends import Call
from ancf_core.engine.onestep_consistent import consistent
from ancf_core.engine.onestep_damping import DampedModes
from ancf_core.engine.onestep_dense import dense
from ancf_core.engine.onestep_method import (  # noqa: F401 (public names of the methods)
    BATHE, BATHE_GAMMA, CJ_REUSE, CONV_FAIL, ERR_FAIL, GENERALIZED_ALPHA, H_FIRST, LANDING_SLACK,
    ILL_INPUT, LSETUP_FAIL, MAX_FAILS, MAX_ITERS, NEWTON_TOL, NEWTON_TOL_ALPHA, ONE_STEP, RATE_MAX,
    RATE_REFACTOR, RATE_REFACTOR_JUMP, REFORM_CALLS, REMEASURE_STEPS, SAFETY, SHRINK, SS_FRESH,
    TOO_MUCH_WORK, _BandLu, _positive_step, _step_ratio, coefficients, error_constant)
from ancf_core.engine.onestep_reduced import newton_lu


class PythonOneStep:
    """A one-step integrator (``settings.integrator``) with the residual and Newton matrix as
    CasADi Functions, LAPACK's band LU (:mod:`ancf_core.engine.onestep_reduced`): the IDA
    backends' calls (``set_p``, ``init``, ``solve``, ``stats``)."""

    def __init__(self, residual: ca.Function, newton: ca.Function, settings):
        self._res, self._jac = Call(residual), Call(newton)
        n = residual.size1_in(1)
        rows, cols = newton.sparsity_out(0).get_triplet()
        self._lu = newton_lu(n, rows, cols, settings)  # positions eliminated where it can
        self._lu_z = _BandLu(n, rows, cols, settings.band)  # the consistency matrix's own
        self._damped = None  # the error estimate's weights of the damped modes, if any
        if (settings.integrator == BATHE and settings.step is None
                and settings.damping_slot >= 0 and len(settings.velocities)):
            self._damped = DampedModes(rows, cols, settings.velocities, settings.damping_slot,
                                       settings.horizon)
        self._is_alg_nz = np.isin(cols, settings.algebraic)  # nonzeros in algebraic columns
        self._alg_mask = np.zeros(n, bool)
        self._alg_mask[settings.algebraic] = True
        self._z_ready, self._z_exact = False, bool(settings.z_exact)  # see onestep_consistent
        self._integrator = settings.integrator
        self._c = coefficients(settings.integrator, settings.rho_inf)
        self._rtol, self._atol = settings.rtol, np.asarray(settings.atol, float)
        self._alg = np.asarray(settings.algebraic, int)
        self._pos = np.asarray(settings.positions, int)
        self._vel = np.asarray(settings.velocities, int)
        self._fixed, self._max_steps = settings.step, settings.max_steps
        self._h = settings.step or H_FIRST
        self._cj_f, self._refactor = 0.0, True
        # the last Newton matrix evaluated (at cj_f), its arguments and parts, the solve calls
        # ended then (_j_call) and now; _jump: an input change in this call (_stage)
        self._j_values, self._j_args, self._j_parts, self._jump = None, None, None, 0
        self._calls, self._j_call = 0, -10
        # the first step after an input change starts from the step the previous change's first
        # step proposed (_one_step); _after_change until that step is taken
        self._after_change, self._h_change = False, 0.0
        # the contraction of the factored matrix itself, cj apart (None: not measured since it
        # was factored), and the last step's size and first stage for the predictors
        self._rate_j, self._h_prev, self._yg_prev, self._taken = None, 0.0, np.zeros(n), 0
        self._yg = self._yg_prev
        self._counts = dict(nsteps=0, nfevals=0, nlinsetups=0, netfails=0, nncfails=0,
                            nniters=0, ncsetups=0, njevals=0)
        self.t, self.y, self.yp = 0.0, np.zeros(n), np.zeros(n)
        # the last accepted step's start (t, y, y') and the predictor's (h_prev, yg_prev)
        # then: what rewind goes back to, and dense interpolates from
        self._start = (0.0, self.y, self.yp, 0.0, self._yg_prev)

    def set_p(self, u: np.ndarray) -> None:
        """The model's parameter vector u from now on."""
        self._res.args[3][:] = u
        self._jac.args[3][:] = u

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        """(Re)start at t (s) from consistent (y, y'): nothing else is kept but the step size
        (:attr:`step_size`, which a state capture carries), so a restart repeats a run."""
        self.t, self.y, self.yp = float(t), np.array(y, float), np.array(yp, float)
        self.yp[self._alg] = 0.0
        self._refactor, self._h_prev, self._z_ready, self._jump = True, 0.0, False, 0
        self._after_change, self._h_change, self._rate_j, self._taken = False, 0.0, None, 0
        self._start = (self.t, self.y, self.yp, 0.0, self._yg_prev)
        return 0

    @property
    def step_size(self) -> float:
        """The step (s) the controller plans next; settable (> 0)."""
        return self._h

    @step_size.setter
    def step_size(self, value: float) -> None:
        self._h = _positive_step(value)

    def consistent(self, t: float, y: np.ndarray, yp: np.ndarray):
        """(flag, y, yp) after an input change at t (s): y' of the differential unknowns and
        y of the algebraic ones consistent with F for the parameters set last
        (:func:`ancf_core.engine.onestep_consistent.consistent`)."""
        return consistent(self, t, y, yp)

    def stats(self) -> dict:
        """Steps, residuals, factorisations, error-test and Newton failures, Newton iterations,
        factorisations of the consistency matrix."""
        return dict(self._counts)

    def solve(self, tout: float, land: bool = True):
        """(flag, tout, y, yp) at ``tout`` (s). With ``land`` (always for generalized-alpha,
        whose y' is a pseudo-derivative no interpolant can use) the last step ends on
        ``tout``; else Bathe steps past it and interpolates (:mod:`.onestep_dense`)."""
        lands = land or self._integrator != BATHE
        rewound = self.t > tout and (lands or tout < self._start[0])
        flag = self.rewind(tout)[0] if rewound else self._steps_to(tout, lands)
        self._jump = 0  # an input change's transient ends with the call (_stage)
        self._calls += 1
        if flag == 0 and self.t > tout:
            ts, ys, yps = self._start[:3]
            return (0, tout, *dense(tout, ts, ys, yps, self.t, self.y, self.yp,
                                    self._yg_prev, self._c[0], self._alg_mask))
        return flag, self.t, self.y.copy(), self.yp.copy()

    def rewind(self, tout: float):
        """(flag, y, yp) at ``tout`` (s) on the integrator's own path after a solve stepped
        past it (for an input change there): from the last step's start to ``tout`` exactly
        with the parameters set now; flag ILL_INPUT for a ``tout`` outside that step."""
        flag = 0 if self.t <= tout else ILL_INPUT if tout < self._start[0] else None
        if flag is None:
            self.t, self.y, self.yp, self._h_prev, self._yg_prev = self._start
            flag = self._steps_to(tout, True)
        return flag, self.y.copy(), self.yp.copy()

    def _steps_to(self, tout: float, lands: bool) -> int:
        taken, flag = 0, 0
        while self.t < tout and flag >= 0:
            flag = (TOO_MUCH_WORK if taken == self._max_steps
                    else self._one_step(tout if lands else math.inf))
            taken += 1
        return min(flag, 0)

    def _one_step(self, tout: float) -> int:
        """One accepted step towards ``tout``, retried smaller on failure; a flag. The first
        step after an input change is tried at most at the step the controller proposed after
        the previous change's first step: the change's transient holds that step far below the
        smooth motion's (PD loop of benchmarks.fmu_loop: 1204 rejections in 1000 changes when
        tried at the planned step, 1 this way; 36 % fewer residuals, 3711 steps against 3369)."""
        if self._after_change and self._h_change > 0.0:
            self._h = min(self._h, self._h_change)
        planned = self._fixed or self._h
        h, fails = planned, 0
        if self._fixed is None and math.isfinite(tout):  # equal steps: no short last one
            h = (tout - self.t) / max(1.0, math.ceil((tout - self.t) / planned - LANDING_SLACK))
        while True:
            landing = tout - self.t <= h * (1.0 + LANDING_SLACK)
            if landing:
                h = tout - self.t
            flag, y, yp, err = self._attempt(h)
            if flag < 0:
                return flag
            if flag == 0 and not (self._fixed is None and err > 1.0):
                break
            fails += 1
            if flag > 0:
                self._counts["nncfails"] += 1
                h *= 0.25
                self._refactor = True
            else:  # the Jacobian at t_n still holds; the new cj re-forms the matrix
                self._counts["netfails"] += 1
                h *= max(SHRINK, SAFETY * err ** (-1.0 / 3.0))
            if fails == MAX_FAILS or h < 1e-12 * max(1.0, abs(self.t)):
                return CONV_FAIL if flag > 0 else ERR_FAIL
        self._start = (self.t, self.y, self.yp, self._h_prev, self._yg_prev)
        self.t = tout if landing else self.t + h
        self.y, self.yp = y, yp
        self._h_prev, self._yg_prev = h, self._yg
        self._counts["nsteps"] += 1
        self._taken += 1  # since the (re)start: a restart from a state repeats the run
        if self._taken % REMEASURE_STEPS == 0:
            self._rate_j = None
        if self._fixed is None:
            grown = h * _step_ratio(err)
            self._h = max(grown, planned) if landing and fails == 0 else grown
        if self._after_change:
            self._after_change, self._h_change = False, self._h
        return 0

    def _attempt(self, h: float):
        """(flag, y, yp, err) of one step of size h from (t, y, yp): flag 0, 1 for a Newton
        failure (retry smaller), < 0 fatal; err the WRMS error estimate of the positions."""
        t, yn, ypn = self.t, self.y, self.yp
        w = 1.0 / (self._rtol * np.abs(yn) + self._atol)
        if self._integrator == GENERALIZED_ALPHA:
            am, af, gm = self._c
            cj = am / (af * gm * h)
            a = (1.0 - af) * yn
            b = ypn - am * (yn + h * ypn) / (gm * h)
            flag, y = self._stage(t + af * h, a, b, af, cj, yn + h * ypn, w)
            if flag:
                return flag, None, None, 0.0
            yp = ypn + (y - yn - h * ypn) / (gm * h)
            yp[self._alg] = 0.0
            return 0, y, yp, 0.0
        g = self._c[0]
        cj = (2.0 + math.sqrt(2.0)) / h  # 2/(g h) = (2 - g)/((1 - g) h) at g = 2 - sqrt 2
        b1 = -cj * yn - ypn
        flag, yg = self._stage(t + g * h, 0.0, b1, 1.0, cj, self._predict_first(h), w)
        if flag:
            return flag, None, None, 0.0
        ypg = b1 + cj * yg
        ypg[self._alg] = 0.0
        b2 = ((1.0 - g) / g * yn - yg / (g * (1.0 - g))) / h
        # the quadratic through y_n, y'_n and y_g; the multipliers (no y') on the line
        y0 = yn + h * ypn + (yg - yn - g * h * ypn) / g**2
        y0[self._alg] = (yn + (yg - yn) / g)[self._alg]
        flag, y = self._stage(t + h, 0.0, b2, 1.0, cj, y0, w)
        if flag:
            return flag, None, None, 0.0
        yp = b2 + cj * y
        yp[self._alg] = 0.0
        self._yg = yg
        p, v = self._pos, self._vel
        r = np.zeros_like(y)
        r[p] = 2.0 * error_constant(g) * h * self._cj_f * ((y[v] - yg[v]) / (1.0 - g)
                                                             - (yg[v] - yn[v]) / g)
        est = self._lu.solve(r)[p]
        if self._damped is not None:
            est = self._damped.weigh(est, self._res.args[3])
            if est is None:
                return LSETUP_FAIL, None, None, 0.0
        return 0, y, yp, float(np.sqrt(np.mean((est * w[p]) ** 2)))

    def _predict_first(self, h: float) -> np.ndarray:
        """The first stage's predictor at t_n + gamma h: the quadratic through the last step's
        y_g, y_n and y'_n (the line through y_g and y_n for the multipliers), y_n + gamma h y'_n
        right after a (re)start. A predictor only: it changes how far Newton starts, not the
        solution, and a restart (an input change) forgets it."""
        yn, ypn, tau = self.y, self.yp, self._c[0] * h
        if self._h_prev <= 0.0:
            return yn + tau * ypn
        d = (1.0 - self._c[0]) * self._h_prev
        y0 = yn + tau * ypn + (self._yg_prev - yn + d * ypn) * (tau / d) ** 2
        y0[self._alg] = (yn + (yn - self._yg_prev) * (tau / d))[self._alg]
        return y0

    def _stage(self, t: float, a, b, s: float, cj: float, y0: np.ndarray, w: np.ndarray):
        """Solve F(t, a + s y, b + s cj y) = 0 for y by modified Newton from ``y0``: (flag, y),
        flag 0, 1 (not converged with a fresh matrix) or < 0 (residual or matrix failed). A cj
        moved beyond CJ_REUSE re-forms the matrix after an input change, while the solve call
        lasts, if it was evaluated in it or the REFORM_CALLS before; else evaluates a new one:
        the error estimate is filtered through it, and a stale one (the beam turned since)
        lets the stiff modes' error through (96 cable elements at 1e-3 m: 222 rejections)."""
        for _ in range(2):
            moved = not self._refactor and abs(cj / self._cj_f - 1.0) > CJ_REUSE
            fresh = self._refactor or (moved and not (
                self._jump and self._calls - self._j_call <= REFORM_CALLS))
            if fresh:
                flag = self._factor(t, a + s * y0, b + s * cj * y0, cj)
            elif moved:
                flag = self._reform(cj)
            else:
                flag = 0
            if flag:
                return flag, None
            flag, y = self._newton(t, a, b, s, cj, y0.copy(), w)
            if flag <= 0:
                return flag, y
            if fresh:
                return 1, None
            self._refactor = True
        return 1, None

    def _factor(self, t, y, yp, cj) -> int:
        """Evaluate J(cj) at (t, y, yp) and factor it: 0 or LSETUP_FAIL."""
        j = self._jac.args
        j[0][0], j[1][:], j[2][:], j[4][0] = t, y, yp, cj
        values = np.array(self._jac())
        self._counts["njevals"] += 1
        self._j_values, self._j_args, self._j_parts = values, (t, y.copy(), yp.copy()), None
        self._refactor, self._rate_j, self._j_call = False, None, self._calls
        if self._damped is not None:
            if self._damped.needs_mass:
                self._reform_parts(cj)
            self._damped.update(values, cj, self._j_parts[0] if self._j_parts else None)
        return self._factor_values(values, cj)

    def _reform(self, cj) -> int:
        """Factor J(cj) = dF/dy + cj dF/dy' of the last evaluated state without evaluating it
        again (its parts split once, by an evaluation at cj = 0): only cj moved, so the Newton
        rate measured without the stale cj's share (:meth:`_newton`) holds. 0 or LSETUP_FAIL."""
        if self._j_parts is None:
            self._reform_parts(self._cj_f)
        dy, dyp = self._j_parts
        return self._factor_values(dy + cj * dyp, cj)

    def _reform_parts(self, cj: float) -> None:
        """Split the last evaluated matrix (at cj) into dF/dy, by an evaluation at cj = 0,
        and dF/dy'."""
        j = self._jac.args
        (j[0][0], j[1][:], j[2][:]), j[4][0] = self._j_args, 0.0
        dy = np.array(self._jac())
        self._counts["njevals"] += 1
        self._j_parts = dy, (self._j_values - dy) / cj

    def _factor_values(self, values, cj) -> int:
        self._counts["nlinsetups"] += 1
        if not np.all(np.isfinite(values)) or not self._lu.factor(values):
            return LSETUP_FAIL
        self._cj_f = cj
        return 0

    def _newton(self, t, a, b, s, cj, y, w):
        """Modified Newton iterations with IDA's convergence test: (flag, y). The rate that
        test needs before a second iteration has measured it is the factored matrix's own
        (``_rate_j``, measured at an earlier stage) plus what the stale cj adds: with IDA's
        scaling 2/(1 + r) of the correction, r = cj / cj_factored, an error in the mass or
        in the stiffness terms alike is multiplied by |r - 1| / (r + 1) per iteration."""
        r = self._res.args
        r[0][0] = t
        ratio = cj / self._cj_f
        scale = 2.0 / (1.0 + ratio)  # IDA's correction for a stale cj
        q = abs(ratio - 1.0) / (ratio + 1.0)
        old = rate = 0.0
        tol = NEWTON_TOL_ALPHA if self._integrator == GENERALIZED_ALPHA else NEWTON_TOL
        for k in range(MAX_ITERS):
            r[1][:] = a + s * y
            r[2][:] = b + s * cj * y
            F = self._res()
            self._counts["nfevals"] += 1
            self._counts["nniters"] += 1
            if not np.all(np.isfinite(F)):
                return 1, None
            delta = self._lu.solve(F) * (-scale / s)
            y = y + delta
            norm = float(np.sqrt(np.mean((delta * w) ** 2)))
            if k == 0:
                old = norm
                if norm <= 1e-4 * tol:
                    return 0, y
                if self._rate_j is None:
                    ss = SS_FRESH
                else:
                    rate = min(self._rate_j + q, RATE_MAX)
                    ss = rate / (1.0 - rate)
            else:
                rate = (norm / old) ** (1.0 / k)
                if rate > RATE_MAX:
                    return 1, None
                ss = rate / (1.0 - rate)
                self._rate_j = max(rate - q, 0.0)
            if ss * norm <= tol:
                if rate > (RATE_REFACTOR_JUMP if self._jump else RATE_REFACTOR):
                    self._refactor = True
                return 0, y
        return 1, None
