"""The one-step integrators' coefficients and numerical constants (the methods themselves in
:mod:`ancf_core.engine.onestep`, their reasons there and beside each constant), the step-size
ratio of the controller, and LAPACK's band LU the interpreted backend factors with. The C driver
(onestep_driver.c) repeats the constants as #defines; tests compare the two backends.

Newton stops at 0.33 of the error test's WRMS tolerance (IDA's share; 0.033 for
generalized-alpha, which has no error test). Its convergence test needs the contraction rate
before a second iteration can measure it: the factored matrix's own, measured at an earlier
stage, plus what a cj that moved since the factorisation adds (:meth:`PythonOneStep._newton`).
Trusting a rate measured at the factorisation's own cj (the first version) stopped Newton up
to 1e3 times short of its tolerance after h had moved, and the tip error did not follow rtol
(1.4e-5 / 2.2e-4 / 1.4e-5 m at rtol 1e-6 / 1e-7 / 1e-8 on the 4-element pendulum).
"""

from __future__ import annotations

import math

import numpy as np

BATHE, GENERALIZED_ALPHA = "bathe", "generalized_alpha"
ONE_STEP = (BATHE, GENERALIZED_ALPHA)
BATHE_GAMMA = 2.0 - math.sqrt(2.0)
# Newton stops when its estimated distance to the solution (rate/(1 - rate) |delta|, IDA's
# test) is below this share of the WRMS tolerance the error test uses (IDA's 0.33)
NEWTON_TOL = 0.33
# Generalized-alpha has no error test, and its Newton error stays in the pseudo-derivative it
# carries: at 0.33 its tip error on the 4-element pendulum grew from 2.0e-5 to 2.7e-5 m
# (h = 5e-4 s); at this share it is 2.1e-5 m (measured)
NEWTON_TOL_ALPHA = 0.033
MAX_ITERS = 4  # Newton iterations per stage (IDA's maxcor)
RATE_MAX = 0.9  # a contraction slower than this is a convergence failure (IDA's RATEMAX)
# Refactor for the next stage when the last one contracted slower: at 0.05 the next stage
# converges in one iteration from a predictor up to 6 tolerances away (0.33 / (0.05 / 0.95));
# IDA's 0.3 left 2-3 iterations per stage on the 4-element pendulum (measured)
RATE_REFACTOR = 0.05
# ... but within an input change's transient (until the solve call returns) only above this:
# there the rate measures the jump's stiff corrections, which a new Jacobian does not speed up
# (PD loop of benchmarks.fmu_loop: 1923 evaluations against 2808 at 0.05, the same residuals)
RATE_REFACTOR_JUMP = 0.3
# After an input change a new step size re-forms the Newton matrix (no evaluation) if it was
# evaluated in this solve call or this many before (PythonOneStep._stage): PD loop of
# benchmarks.fmu_loop 1615 evaluations at 0, 849 at 1 (583 at 2), 3369 steps either way; on 24
# elements 2521 at 0, 1733 at 1, 20 % less CPU
REFORM_CALLS = 1
CJ_REUSE = 0.25  # reuse a factorisation while |cj / cj_factored - 1| <= this (IDA's XRATE)
SS_FRESH = 20.0  # rate / (1 - rate) assumed right after a factorisation (IDA's value)
# A stage accepted after one iteration trusts the rate measured before; every this many steps
# it is measured again (a second iteration), so a matrix gone stale is seen and refactored
REMEASURE_STEPS = 20
MAX_FAILS = 10  # failed attempts of one step before giving up (IDA's maxnef, maxncf)
GROW, SHRINK, SAFETY = 2.0, 0.2, 0.9  # step controller limits and safety factor
# An accepted step's successor keeps its size unless the controller asks for at least this much
# more (IDA keeps h below 2x): h, hence cj, stays put, the factored matrix stays exact, and
# Newton converges in one iteration per stage
HOLD = 1.5
H_FIRST = 1e-5  # s, first step of an adaptive run; the controller doubles it per step
LANDING_SLACK = 1e-6  # a last step this much longer than planned lands instead of a sliver
# SUNDIALS' flags for the same failures (ancf_core.engine.backends.IDA_FLAGS and the advice)
TOO_MUCH_WORK, ERR_FAIL, CONV_FAIL, LSETUP_FAIL, RES_FAIL = -1, -3, -4, -6, -8
ILL_INPUT = -22  # a time outside the last step (PythonOneStep._rewind)


def coefficients(integrator: str, rho_inf: float) -> tuple[float, float, float]:
    """The method's constants: (gamma, 0, 0) of Bathe's scheme, (alpha_m, alpha_f, gamma) of
    generalized-alpha with spectral radius ``rho_inf`` at infinity (module docstring)."""
    if integrator == BATHE:
        return BATHE_GAMMA, 0.0, 0.0
    if integrator == GENERALIZED_ALPHA:
        am, af = (3.0 - rho_inf) / (2.0 * (1.0 + rho_inf)), 1.0 / (1.0 + rho_inf)
        return am, af, 0.5 + am - af
    raise ValueError(f"solver.integrator = {integrator!r}: not one of the one-step "
                     f"integrators {ONE_STEP}")


def error_constant(gamma: float) -> float:
    """TR-BDF2's local error constant C (exact - numerical = C h^3 y''', Hosea & Shampine)."""
    return (-3.0 * gamma**2 + 4.0 * gamma - 2.0) / (12.0 * (2.0 - gamma))


def _step_ratio(err: float) -> float:
    """The next step over this accepted one's for the WRMS error estimate ``err`` (<= 1):
    SAFETY err^(-1/3) within [SHRINK, GROW], 1 when that is in [1, HOLD)."""
    ratio = SAFETY * max(err, 1e-12) ** (-1.0 / 3.0)
    if 1.0 <= ratio < HOLD:
        return 1.0
    return min(GROW, max(SHRINK, ratio))


class _BandLu:
    """LAPACK's banded (or dense) LU of the Newton matrix from its CasADi triplets."""

    def __init__(self, n: int, rows, cols, band):
        from scipy.linalg import lapack

        self._lapack, self._n, self._band = lapack, n, band
        if band:
            kl, ku = band
            self._ab = np.zeros((2 * kl + ku + 1, n))  # dgbtrf's storage, kl rows for fill-in
            self._at = (kl + ku + np.asarray(rows) - np.asarray(cols), np.asarray(cols))
        else:
            self._ab = np.zeros((n, n))
            self._at = (np.asarray(rows), np.asarray(cols))

    def factor(self, values: np.ndarray) -> bool:
        """Factor the matrix with these nonzeros; False when it is singular."""
        self._ab[:] = 0.0
        self._ab[self._at] = values
        if self._band:
            self._lu, self._piv, info = self._lapack.dgbtrf(self._ab, *self._band)
        else:
            self._lu, self._piv, info = self._lapack.dgetrf(self._ab)
        return info == 0

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._band:
            x, _ = self._lapack.dgbtrs(self._lu, *self._band, b, self._piv)
        else:
            x, _ = self._lapack.dgetrs(self._lu, self._piv, b)
        return x


def _positive_step(value) -> float:
    """``value`` as a step size (s), or ValueError naming it: a positive, finite number."""
    h = float(value)
    if not (h > 0.0 and math.isfinite(h)):
        raise ValueError(f"step size {value!r}: must be a positive, finite number of seconds")
    return h
