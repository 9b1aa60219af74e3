"""Adaptive Bathe's error estimate weighted by what the Kelvin-Voigt damping lets an error do.

The local error test and the accuracy's rtol (:func:`ancf_core.engine.accuracy.bathe_settings`,
error = K L rtol^(2/3)) assume that a step's error stays and adds up over the run's T / h steps.
An error in a mode the damping makes aperiodic does not: with damping time eta
(``material.damping``, stress E (eps + eta eps')), a position error in a mode of frequency
omega relaxes at 1/eta once eta omega >= 2 (omega^2 / (2 / eta) below), so it adds up over
eta / h steps only, not T / h. Such errors are what a torque changed at every 1 ms step starts
(benchmarks.fmu_loop: on the 6-element arm, E = 1e8 Pa, eta = 0.01 s, the transient after
each change decays in ~1.5e-4 s, the overdamped third and fourth bending modes), and the local
test resolved them at 3e-9 while the tip needed 1e-5 m.

The estimate e (already filtered by the Newton matrix, Hosea & Shampine) is tested as W e,

    W = (4 M + eta D)^-1 (4 M + (eta^2 / T) D),

M, D the mass and damping matrices (dF/dv', dF/dv of the dynamics rows: D = eta times the
material stiffness). On a mode with x = eta omega (= 2 zeta) W is (4 + (eta / T) x^2) /
(4 + x^2): 1 on the undamped and rigid modes (D has the rigid motions in its null space),
0.97 on the arm's first bending mode (x = 0.33), 0.5 at critical damping, eta / T far above it.
That never weights an error less than the linear theory does (1 / (1 + r T), r the mode's
slowest decay rate), and leaves the underdamped modes alone: weighting them as the linear
theory says (0.16 on the first bending mode) made the 3 s root-torque pendulum miss 1e-3 m
by 1.9x (their errors pass into the swing, which keeps them). Measured on the PD loop
(Python integrator, counts): 6500 steps and 2953 rejections without it, 3369 and 1202 with it.

M is constant (the ANCF mass matrix), taken once from an evaluation at cj = 0; D is taken from
every new Newton matrix, J(cj) = D + cj M on the velocity block. ``onestep_driver.c`` does the
same (``os_damped``).
"""

from __future__ import annotations

import numpy as np

from ancf_core.engine.onestep_method import _BandLu

SHAPE = 4.0
"""x^2 = (eta omega)^2 at which W is 1/2 (critical damping: zeta = 1)."""


class DampedModes:
    """W of the module docstring on the npos x npos velocity block of the Newton matrix whose
    nonzeros are at (``rows``, ``cols``); ``vel`` the velocities' unknowns in coordinate order,
    ``slot`` the damping time's entry of the parameter vector, ``horizon`` T (s)."""

    def __init__(self, rows, cols, vel, slot: int, horizon: float):
        where = np.full(max(int(np.max(rows)), int(np.max(cols))) + 1, -1)
        where[np.asarray(vel)] = np.arange(len(vel))
        i, j = where[np.asarray(rows)], where[np.asarray(cols)]
        self._k = np.flatnonzero((i >= 0) & (j >= 0))  # block nonzeros among J's
        self._i, self._j = i[self._k], j[self._k]
        band = (int(np.max(self._i - self._j)), int(np.max(self._j - self._i)))
        self._lu = _BandLu(len(vel), self._i, self._j, band)
        self._slot, self._horizon = slot, max(1.0, float(horizon))
        self._m = self._d = None
        self._factored = None  # the eta the LU holds, None: to be factored

    @property
    def needs_mass(self) -> bool:
        """Whether :meth:`update` needs J(0) besides J(cj) (the first time only)."""
        return self._m is None

    def update(self, values: np.ndarray, cj: float, values0: np.ndarray | None = None):
        """D (and M, from ``values0`` = J(0) at the same point) from J(cj)'s nonzeros."""
        if values0 is not None:
            self._m = (values[self._k] - values0[self._k]) / cj
        self._d = values[self._k] - cj * self._m
        self._factored = None

    def weigh(self, est: np.ndarray, p: np.ndarray) -> np.ndarray | None:
        """W est for the positions' estimate ``est`` (coordinate order), eta = p[slot]; None
        when 4 M + eta D is singular (the driver's LSETUP_FAIL, as ``os_damped``'s)."""
        eta = float(p[self._slot])
        if not eta > 0:
            return est
        if self._factored != eta:
            if not self._lu.factor(SHAPE * self._m + eta * self._d):
                return None
            self._factored = eta
        b = SHAPE * self._m + eta**2 / self._horizon * self._d
        rhs = np.zeros_like(est)
        np.add.at(rhs, self._i, b * est[self._j])
        return self._lu.solve(rhs)


def damped_modes(model) -> dict:
    """The :class:`ancf_core.engine.backends.Settings` fields for ``model``'s damping:
    ``damping_slot`` (its entry of the parameter vector, -1 undamped) and ``horizon`` (the
    scene's t_end, s)."""
    slots = [k for k, p in enumerate(model.parameters) if p.name == "damping"]
    return {"damping_slot": slots[0] if slots else -1,
            "horizon": float(model.scene.solver.t_end)}
